"""Compiled kernels of the 3-D tracer and of the separated 3-D placement (numba).

Q is interpolated trilinearly from its five components (xx, xy, yy, xz, yz; stored
(nz, ny, nx, 5), a node's components side by side: tracing is bound by memory), its
major eigenvector computed by the closed-form solver and its sign aligned with the
previous step and, within a step, with the first stage (Heun's RK2): n and -n are the
same direction, so lines never reverse. Lines stop on leaving the domain, the mask or
the region, where c_l is small, within ``r_core`` of a disclination line (a distance
field), on a sharp turn, at the maximum length, when they close on their own seed, or,
in the separated placement, within ``d_test`` of a line already placed (a linked-list
voxel hash of samples).

The packed settings ``cfg`` and the lattice ``geo`` are read by slot name (layouts
:data:`~.layout.SETTINGS3` and :data:`~.layout.LATTICE3`): step length, max steps, c_l
stop, cos(max turn), r_core, d_test, d_sep, own-line lag (arc length), closing
distance, minimum line length, fill flag, candidate stride (samples between fill
candidates); the lattice's origin, inverse spacings, period, node counts and periodic
flag.

numba inlines (``inline="always"``, at the level of its own IR) only the two stages of a
step, the domain test and the hash's query and insert, and leaves the helpers below them
(interpolation, power iteration, eigenvalues, node lookup) to LLVM.
Inlining at every level copied each helper's IR into every caller, level by level: the
placement kernel took 50-80 s to compile, and takes about 20 s now, tracing as fast and
drawing the same lines to the bit (measured A/B).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit, parallel_for, prefetch
from ..field.eigen import _eig_lanes
from .hash3d import _near, _push
from .layout import (
    CL_STOP,
    COS_MAX,
    COUNT,
    D_CLOSE,
    D_TEST,
    INV_SPACING,
    LAG,
    LATTICE3_SIZE,
    MAX_STEPS,
    ORIGIN,
    PERIOD,
    PERIODIC,
    R_CORE,
    STEP,
)
from .settings import StopReason

LENGTH, STEPS, BOUNDARY = int(StopReason.LENGTH), int(StopReason.STEPS), int(StopReason.BOUNDARY)
DEGENERATE, DEFECT, ANGLE = (
    int(StopReason.DEGENERATE),
    int(StopReason.DEFECT),
    int(StopReason.ANGLE),
)
CLOSED, PROXIMITY, SEED = int(StopReason.CLOSED), int(StopReason.PROXIMITY), int(StopReason.SEED)
ONE = np.int64(1)  # (the column count: an int64, as the eigen-analysis passes it)


@njit(cache=True)
def _cell(p, a, geo):  # pragma: no cover - compiled
    """(index, fraction) of coordinate p along axis a (x=0, y=1, z=2) of the lattice."""
    n = int(geo[COUNT + a])
    u = (p - geo[ORIGIN + a]) * geo[INV_SPACING + a]
    if geo[PERIODIC] > 0:
        u = u % n
        i = int(math.floor(u))
        if i >= n:
            i = n - 1
        return i, u - i, (i + 1) % n
    i = int(math.floor(u))
    if i > n - 2:
        i = n - 2
    if i < 0:
        i = 0
    return i, u - i, i + 1


@njit(cache=True)
def _prefetch_cell(q, p0, p1, p2, geo):  # pragma: no cover - compiled
    """Start loading the cell holding p, a line of q per corner pair along x (a hint: a
    line asks two steps ahead; q of 128^3 is larger than the cache, and its lookups
    waited on memory). Prefetching the other node of each pair too gained nothing."""
    i, _, _ = _cell(p0, 0, geo)
    j, _, j1 = _cell(p1, 1, geo)
    k, _, k1 = _cell(p2, 2, geo)
    prefetch(q, (k, j, i))
    prefetch(q, (k, j1, i))
    prefetch(q, (k1, j, i))
    prefetch(q, (k1, j1, i))


@njit(cache=True)
def _trilinear(q, p0, p1, p2, geo):  # pragma: no cover - compiled
    """The five components at (p0, p1, p2); q is (nz, ny, nx, 5): a node's components
    side by side, so the eight corners touch a few cache lines. No allocation: a tuple."""
    i, tx, i1 = _cell(p0, 0, geo)
    j, ty, j1 = _cell(p1, 1, geo)
    k, tz, k1 = _cell(p2, 2, geo)
    w000 = (1 - tx) * (1 - ty) * (1 - tz)
    w001 = tx * (1 - ty) * (1 - tz)
    w010 = (1 - tx) * ty * (1 - tz)
    w011 = tx * ty * (1 - tz)
    w100 = (1 - tx) * (1 - ty) * tz
    w101 = tx * (1 - ty) * tz
    w110 = (1 - tx) * ty * tz
    w111 = tx * ty * tz
    a = q[k, j, i]
    b = q[k, j, i1]
    c = q[k, j1, i]
    d = q[k, j1, i1]
    e = q[k1, j, i]
    f = q[k1, j, i1]
    g = q[k1, j1, i]
    h = q[k1, j1, i1]
    out0 = w000 * a[0] + w001 * b[0] + w010 * c[0] + w011 * d[0]
    out0 += w100 * e[0] + w101 * f[0] + w110 * g[0] + w111 * h[0]
    out1 = w000 * a[1] + w001 * b[1] + w010 * c[1] + w011 * d[1]
    out1 += w100 * e[1] + w101 * f[1] + w110 * g[1] + w111 * h[1]
    out2 = w000 * a[2] + w001 * b[2] + w010 * c[2] + w011 * d[2]
    out2 += w100 * e[2] + w101 * f[2] + w110 * g[2] + w111 * h[2]
    out3 = w000 * a[3] + w001 * b[3] + w010 * c[3] + w011 * d[3]
    out3 += w100 * e[3] + w101 * f[3] + w110 * g[3] + w111 * h[3]
    out4 = w000 * a[4] + w001 * b[4] + w010 * c[4] + w011 * d[4]
    out4 += w100 * e[4] + w101 * f[4] + w110 * g[4] + w111 * h[4]
    return out0, out1, out2, out3, out4


@njit(cache=True)
def _nearest(p, a, geo):  # pragma: no cover - compiled
    """Nearest node index of coordinate p along axis a, or -1 outside a non-periodic box."""
    n = int(geo[COUNT + a])
    u = (p - geo[ORIGIN + a]) * geo[INV_SPACING + a]
    if geo[PERIODIC] > 0:
        return int(math.floor(u + 0.5)) % n
    if u < -1e-9 or u > n - 1 + 1e-9:
        return -1
    return min(max(int(math.floor(u + 0.5)), 0), n - 1)


@njit(cache=True)
def _direction(q, p0, p1, p2, r0, r1, r2, geo, cl_stop):  # pragma: no cover
    """Major direction at p, sign-aligned with r; (ok, n, m, eigenvalues of Q).

    Once a line, at its seed (the steps take power iterations): through eigh3's column
    solver on a (15, 1) work array, the solver the eigen-analysis compiles anyway (an
    inlined scalar copy of it took 3 s of a cold start)."""
    xx, xy, yy, xz, yz = _trilinear(q, p0, p1, p2, geo)
    w = np.empty((15, 1))
    w[0, 0], w[1, 0], w[2, 0], w[3, 0], w[4, 0], w[5, 0] = xx, xy, xz, yy, yz, -xx - yy
    _eig_lanes(w, ONE)
    l0, l1, l2, n0, n1, n2, m0, m1, m2 = (
        w[6, 0], w[7, 0], w[8, 0], w[9, 0], w[10, 0], w[11, 0], w[12, 0], w[13, 0], w[14, 0]
    )  # fmt: skip
    if n0 * r0 + n1 * r1 + n2 * r2 < 0:
        n0, n1, n2 = -n0, -n1, -n2
    return (l0 - l1) >= cl_stop, n0, n1, n2, m0, m1, m2, l0, l1, l2


@njit(cache=True)
def _power(xx, xy, yy, xz, yz, r0, r1, r2, iters):  # pragma: no cover - compiled
    """The major eigenvector of D = Q + I/3 by ``iters`` power iterations from the unit
    vector r. D is positive semi-definite, so the result keeps r's sign: the sign
    alignment comes free. (0, 0, 0) when D^iters r vanishes.

    Normalised once, at the end: D's eigenvalues lie in [0, 1] (trace 1), so a few
    products neither overflow nor, for a nematic, underflow, and each square root and
    division saved is off the step's critical path."""
    a, b, c = xx + 1.0 / 3.0, yy + 1.0 / 3.0, 1.0 / 3.0 - xx - yy
    v0, v1, v2 = r0, r1, r2
    for _ in range(iters):
        w0 = a * v0 + xy * v1 + xz * v2
        w1 = xy * v0 + b * v1 + yz * v2
        w2 = xz * v0 + yz * v1 + c * v2
        v0, v1, v2 = w0, w1, w2
    nw = v0 * v0 + v1 * v1 + v2 * v2
    if not (nw > 1e-280):  # (also NaN)
        return 0.0, 0.0, 0.0
    inv = 1.0 / math.sqrt(nw)
    return v0 * inv, v1 * inv, v2 * inv


@njit(cache=True)
def _rayleigh(xx, xy, yy, xz, yz, v0, v1, v2):  # pragma: no cover - compiled
    """(lambda1, disc) of Q given its major eigenvector v: lambda1 by the Rayleigh
    quotient; lambda2,3 = (-lambda1 +- sqrt(disc)) / 2 from the invariants (trace 0,
    the sum of the 2x2 minors)."""
    zz = -xx - yy
    l1 = (
        xx * v0 * v0 + yy * v1 * v1 + zz * v2 * v2
        + 2.0 * (xy * v0 * v1 + xz * v0 * v2 + yz * v1 * v2)
    )  # fmt: skip
    p2q = -0.5 * (xx * xx + yy * yy + zz * zz + 2.0 * (xy * xy + xz * xz + yz * yz))
    return l1, l1 * l1 - 4.0 * (p2q + l1 * l1)


@njit(cache=True)
def _eigenvalues(xx, xy, yy, xz, yz, v0, v1, v2):  # pragma: no cover - compiled
    """Eigenvalues of Q given its major eigenvector v (:func:`_rayleigh`)."""
    l1, disc = _rayleigh(xx, xy, yy, xz, yz, v0, v1, v2)
    root = math.sqrt(disc) if disc > 0.0 else 0.0
    return l1, 0.5 * (-l1 + root), 0.5 * (-l1 - root)


@njit(cache=True, inline="always")
def _predict(q, p0, p1, p2, r0, r1, r2, geo, cl_stop):  # pragma: no cover - compiled
    """The major direction at p near the unit vector r (the previous direction), for the
    Euler stage of a step; and whether c_l = lambda1 - lambda2 passes the stop.

    With lambda2 = (-lambda1 + sqrt(disc)) / 2, c_l >= cl_stop reads
    sqrt(disc) <= 3 lambda1 - 2 cl_stop: compared squared, no square root."""
    xx, xy, yy, xz, yz = _trilinear(q, p0, p1, p2, geo)
    v0, v1, v2 = _power(xx, xy, yy, xz, yz, r0, r1, r2, 2)
    l1, disc = _rayleigh(xx, xy, yy, xz, yz, v0, v1, v2)
    rhs = 3.0 * l1 - 2.0 * cl_stop
    ok = rhs >= 0.0 and (disc <= 0.0 or disc <= rhs * rhs)
    return ok and (v0 != 0.0 or v1 != 0.0 or v2 != 0.0), v0, v1, v2


@njit(cache=True, inline="always")
def _frame(q, p0, p1, p2, n0, n1, n2, m0, m1, m2, geo, cl_stop):  # pragma: no cover
    """The frame at p from the previous one: n (power iterations of D from the direction
    of travel, so its sign follows), m (power iterations of D with n projected out, from
    the previous m: continuous along the line), and the eigenvalues of Q. Returns
    (c_l passes, n, m, l0, l1, l2)."""
    xx, xy, yy, xz, yz = _trilinear(q, p0, p1, p2, geo)
    v0, v1, v2 = _power(xx, xy, yy, xz, yz, n0, n1, n2, 2)
    if v0 == 0.0 and v1 == 0.0 and v2 == 0.0:
        return False, n0, n1, n2, m0, m1, m2, 0.0, 0.0, 0.0
    l1, l2, l3 = _eigenvalues(xx, xy, yy, xz, yz, v0, v1, v2)
    a, b, c = xx + 1.0 / 3.0, yy + 1.0 / 3.0, 1.0 / 3.0 - xx - yy
    # (normalised once, at the end, as in _power: D's eigenvalues are at most 1)
    d = m0 * v0 + m1 * v1 + m2 * v2
    u0, u1, u2 = m0 - d * v0, m1 - d * v1, m2 - d * v2
    for _ in range(2):
        w0 = a * u0 + xy * u1 + xz * u2
        w1 = xy * u0 + b * u1 + yz * u2
        w2 = xz * u0 + yz * u1 + c * u2
        d = w0 * v0 + w1 * v1 + w2 * v2
        u0, u1, u2 = w0 - d * v0, w1 - d * v1, w2 - d * v2
    nw = u0 * u0 + u1 * u1 + u2 * u2
    if nw < 1e-30:  # m along n: any normal of n
        u0, u1, u2 = -v1, v0, 0.0
        nw = u0 * u0 + u1 * u1
        if nw < 1e-30:
            u0, u1, u2, nw = 0.0, -v2, v1, v1 * v1 + v2 * v2
    inv = 1.0 / math.sqrt(nw)
    u0, u1, u2 = u0 * inv, u1 * inv, u2 * inv
    return (l1 - l2) >= cl_stop, v0, v1, v2, u0, u1, u2, l1, l2, l3


@njit(cache=True, inline="always")
def _allowed(p0, p1, p2, geo, valid, core, cfg):  # pragma: no cover - compiled
    """0 when p may be on a line, else the stop code (boundary/mask/region, line core)."""
    i = _nearest(p0, 0, geo)
    j = _nearest(p1, 1, geo)
    k = _nearest(p2, 2, geo)
    if i < 0 or j < 0 or k < 0 or not valid[k, j, i]:
        return BOUNDARY
    if core[k, j, i] < cfg[R_CORE]:
        return DEFECT
    return 0


# ------------------------------------------------------------------ one direction
@njit(cache=True)
def _trace_dir(
    q,
    valid,
    core,
    geo,
    cfg,
    s0,
    s1,
    s2,
    sign,
    line,
    out,
    start,
    cap,
    hashed,
    hs,
    h,
):  # pragma: no cover - compiled
    """Trace from the seed along ``sign`` n; write rows (x y z l0 l1 l2 n m) into out from
    ``start``; with ``hashed`` push every point into the hash ``hs`` (``h`` samples in it)
    and stop near its samples. Returns (points written, stop code, hash count)."""
    period = geo[PERIOD : PERIOD + 3]
    hlen = cfg[STEP]
    ok, n0, n1, n2, m0, m1, m2, l0, l1, l2 = _direction(q, s0, s1, s2, 1.0, 0.0, 0.0, geo, -1e300)
    if sign < 0:
        n0, n1, n2 = -n0, -n1, -n2
    p0, p1, p2 = s0, s1, s2
    k = 0
    arc = 0.0
    code = STEPS
    max_steps = int(cfg[MAX_STEPS])
    while True:
        if start + k >= cap:
            return k, STEPS, h
        row = out[start + k]
        row[0], row[1], row[2] = p0, p1, p2
        row[3], row[4], row[5] = l0, l1, l2
        row[6], row[7], row[8] = n0, n1, n2
        row[9], row[10], row[11] = m0, m1, m2
        k += 1
        if hashed:
            h = _push(h, p0, p1, p2, line, sign * arc, hs)
            if h < 0:
                return k, STEPS, -1
        if k > max_steps:
            code = STEPS
            break
        # Heun: n is the direction at p; the Euler point's, aligned with it, the second
        e0, e1, e2 = p0 + hlen * n0, p1 + hlen * n1, p2 + hlen * n2
        okd, b0, b1, b2 = _predict(q, e0, e1, e2, n0, n1, n2, geo, cfg[CL_STOP])
        if not okd:
            code = DEGENERATE
            break
        d0, d1, d2 = 0.5 * (n0 + b0), 0.5 * (n1 + b1), 0.5 * (n2 + b2)
        dn = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if dn == 0.0:
            code = DEGENERATE
            break
        d0, d1, d2 = d0 / dn, d1 / dn, d2 / dn
        if d0 * n0 + d1 * n1 + d2 * n2 < cfg[COS_MAX]:
            code = ANGLE
            break
        p0, p1, p2 = p0 + hlen * d0, p1 + hlen * d1, p2 + hlen * d2
        stop = _allowed(p0, p1, p2, geo, valid, core, cfg)
        if stop != 0:
            code = stop
            break
        # (masked nodes hold Q = 0: an Euler point in them stops the line as degenerate)
        okd, b0, b1, b2, m0, m1, m2, l0, l1, l2 = _frame(
            q, p0, p1, p2, d0, d1, d2, m0, m1, m2, geo, cfg[CL_STOP]
        )
        if not okd:
            code = DEGENERATE
            break
        n0, n1, n2 = b0, b1, b2
        arc += hlen
        _prefetch_cell(q, p0 + 2 * hlen * n0, p1 + 2 * hlen * n1, p2 + 2 * hlen * n2, geo)
        # closing on the own seed (a loop): only forward, once far enough along
        if sign > 0 and arc > cfg[LAG]:
            c0, c1, c2 = p0 - s0, p1 - s1, p2 - s2
            if geo[PERIODIC] > 0:
                c0 -= period[0] * round(c0 / period[0])
                c1 -= period[1] * round(c1 / period[1])
                c2 -= period[2] * round(c2 / period[2])
            if c0 * c0 + c1 * c1 + c2 * c2 < cfg[D_CLOSE] * cfg[D_CLOSE]:
                code = CLOSED
                break
        if hashed and _near(p0, p1, p2, cfg[D_TEST], line, sign * arc, cfg[LAG], hs):
            code = PROXIMITY
            break
    if code == CLOSED and start + k < cap:  # close the loop on the seed itself
        for c in range(12):
            out[start + k, c] = out[start, c]
        k += 1
    return k, code, h


def _trace_batch(q, valid, core, geo, cfg, seeds, signs, order, out, counts, codes) -> None:
    """:func:`_trace_batch_rows` over ``range(seeds.shape[0])``, in parallel."""
    parallel_for(
        _trace_batch_rows, seeds.shape[0], q, valid, core, geo, cfg, seeds, signs, order,
        out, counts, codes, grain=4,
    )  # fmt: skip


@njit(cache=True)
def _trace_batch_rows(
    q, valid, core, geo, cfg, seeds, signs, order, out, counts, codes, i0, i1
):  # pragma: no cover
    """Independent lines (no separation), in parallel: seed s writes rows of out[s]; the
    seeds are taken in ``order`` (near seeds together: their lines share cached cells)."""
    # (no separation: an empty hash of one cell, never read)
    hs = (
        np.zeros(LATTICE3_SIZE),
        np.full(1, -1, np.int64),
        np.zeros(1, np.int64),
        np.zeros((1, 3)),
        np.zeros(1, np.int64),
        np.zeros(1),
    )
    cap = out.shape[1]
    zero = np.int64(0)  # (the placement kernel's argument types: one compile for both)
    for si in range(i0, i1):
        s = order[si]
        if _allowed(seeds[s, 0], seeds[s, 1], seeds[s, 2], geo, valid, core, cfg) != 0:
            counts[s] = 0
            codes[s] = BOUNDARY
            continue
        p0, p1, p2 = seeds[s, 0], seeds[s, 1], seeds[s, 2]
        k, code, _h = _trace_dir(
            q, valid, core, geo, cfg, p0, p1, p2, signs[s], s, out[s], zero, cap, False, hs, zero
        )
        counts[s] = k
        codes[s] = code


def _gather(out, counts, m, kept, off, points, lam, n, mm, ll) -> None:
    """:func:`_gather_rows` over ``range(kept.size)``, in parallel."""
    parallel_for(
        _gather_rows, kept.size, out, counts, m, kept, off, points, lam, n, mm, ll, grain=64
    )  # fmt: skip


@njit(cache=True)
def _gather_rows(out, counts, m, kept, off, points, lam, n, mm, ll, i0, i1):  # pragma: no cover
    """Final arrays of a batch: line r (seed kept[r]) is its backward rows ``out[m + s]``
    reversed without the seed's copy (n flipped to the direction of travel), then its
    forward rows ``out[s]``; eigenvalues of D; l = n x m."""
    for r in range(i0, i1):
        s = kept[r]
        kb = counts[m + s]
        kf = counts[s]
        w = off[r]
        for t in range(kb - 1, 0, -1):
            _put(out[m + s, t], -1.0, w, points, lam, n, mm, ll)
            w += 1
        for t in range(kf):
            _put(out[s, t], 1.0, w, points, lam, n, mm, ll)
            w += 1


@njit(cache=True)
def _put(row, sgn, w, points, lam, n, mm, ll):  # pragma: no cover - compiled
    points[w, 0], points[w, 1], points[w, 2] = row[0], row[1], row[2]
    third = 1.0 / 3.0
    lam[w, 0], lam[w, 1], lam[w, 2] = row[3] + third, row[4] + third, row[5] + third
    n0, n1, n2 = sgn * row[6], sgn * row[7], sgn * row[8]
    m0, m1, m2 = row[9], row[10], row[11]
    n[w, 0], n[w, 1], n[w, 2] = n0, n1, n2
    mm[w, 0], mm[w, 1], mm[w, 2] = m0, m1, m2
    ll[w, 0] = n1 * m2 - n2 * m1
    ll[w, 1] = n2 * m0 - n0 * m2
    ll[w, 2] = n0 * m1 - n1 * m0
