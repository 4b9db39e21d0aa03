"""Compiled kernels of the tracer (numba; plain Python without it).

The tensor is interpolated bilinearly from its five components (xx, xy, yy, xz,
yz), its major eigenvector computed by the closed-form solver, and its sign
aligned with the previous step and, within a Runge-Kutta step, with the first
stage: n and -n are the same direction, so lines never reverse. The packed settings
``cfg`` and grid ``geom`` are read by slot name (:mod:`.layout`).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit, parallel_for
from ..field.eigen import EIG_BLOCK, IN_PLANE_MIN, _eig_lanes
from .layout import (
    CL_STOP,
    COS_MAX,
    INV_DX,
    INV_DY,
    MAX_LENGTH,
    MAX_STEPS,
    RK4,
    STEP,
    XMAX,
    XMIN,
    YMAX,
    YMIN,
)
from .lookup import _bilinear, _bilinear3, _bilinear5, _inside, _prefetch_cell
from .samples import (
    D_TEST,
    ENABLED,
    LAG,
    OWN,
    PUSH_START,
    SIGN,
    hash_near,
    hash_push,
    test_distance,
)
from .settings import StopReason

AHEAD = 24  # points ahead along a line whose cells the eigen-data pass prefetches

# the stop codes as plain integers: numba folds module globals into constants
LENGTH, STEPS, BOUNDARY = int(StopReason.LENGTH), int(StopReason.STEPS), int(StopReason.BOUNDARY)
DEGENERATE, DEFECT, ANGLE = (
    int(StopReason.DEGENERATE),
    int(StopReason.DEFECT),
    int(StopReason.ANGLE),
)
CLOSED, PROXIMITY, SEED = (
    int(StopReason.CLOSED),
    int(StopReason.PROXIMITY),
    int(StopReason.SEED),
)


@njit(cache=True, inline="always")
def _inplane(xx, xy, yy):  # pragma: no cover - compiled
    """Eigen-pairs of an in-plane Q in closed form: (lambda+, lambda-, lambda_z, v) with
    v the unit eigenvector of lambda+ in the plane. Selects only, so loops over lanes
    calling it become vector code."""
    half = 0.5 * (xx - yy)
    r = math.sqrt(half * half + xy * xy)
    mid = 0.5 * (xx + yy)
    lp, lm, lz = mid + r, mid - r, -xx - yy
    ge = xx >= yy
    v0 = (lp - yy) if ge else xy
    v1 = xy if ge else (lp - xx)
    nv = math.sqrt(v0 * v0 + v1 * v1)
    zero = nv == 0.0
    v0 = 1.0 if zero else v0 / nv
    v1 = 0.0 if zero else v1 / nv
    return lp, lm, lz, v0, v1


@njit(cache=True, inline="always")
def _inplane_sorted(xx, xy, yy):  # pragma: no cover - compiled
    """Sorted eigen-pairs (l0, l1, l2, n, m) of an in-plane Q: (lp, v), (lm, v_perp) and
    (lz, z) ordered, with selects (vector code in a loop over lanes)."""
    lp, lm, lz, v0, v1 = _inplane(xx, xy, yy)
    top = lz >= lp  # n along z
    mid_z = (not top) and lz >= lm  # m along z
    return (
        lz if top else lp,
        lp if top else (lz if mid_z else lm),
        lm if (top or mid_z) else lz,
        0.0 if top else v0,
        0.0 if top else v1,
        1.0 if top else 0.0,
        v0 if top else (0.0 if mid_z else -v1),
        v1 if top else (0.0 if mid_z else v0),
        0.0 if top else (1.0 if mid_z else 0.0),
    )


@njit(cache=True)
def _orient(xx, xy, yy, xz, yz, rx, ry, cl_stop, ew):  # pragma: no cover - compiled
    """The in-plane major direction of Q, sign-aligned with (rx, ry); code 0 when fine.

    An in-plane tensor takes the closed form; one with out-of-plane parts goes through
    eigh3's column solver on the work array ``ew`` (15, 1), the solver the eigen-analysis
    compiles anyway: an inlined scalar copy of it took 3 s of every cold start."""
    if xz != 0.0 or yz != 0.0:
        ew[0, 0], ew[1, 0], ew[2, 0] = xx, xy, xz
        ew[3, 0], ew[4, 0], ew[5, 0] = yy, yz, -xx - yy
        _eig_lanes(ew, ONE)
        return _oriented(ew[6, 0] - ew[7, 0], ew[9, 0], ew[10, 0], rx, ry, cl_stop)
    l0, l1, _l2, n0, n1, _n2, _m0, _m1, _m2 = _inplane_sorted(xx, xy, yy)
    return _oriented(l0 - l1, n0, n1, rx, ry, cl_stop)


ONE = np.int64(1)  # (the column count: an int64, as the eigen-analysis passes it)


@njit(cache=True, inline="always")
def _oriented(gap, n0, n1, rx, ry, cl_stop):  # pragma: no cover - compiled
    """:func:`_orient` from the major pair's gap and n's in-plane part."""
    if not (gap >= cl_stop):
        return DEGENERATE, 0.0, 0.0
    norm = math.sqrt(n0 * n0 + n1 * n1)
    if norm < IN_PLANE_MIN:  # n points out of the plane: no in-plane direction
        return DEGENERATE, 0.0, 0.0
    n0 /= norm
    n1 /= norm
    # a select, not a branch: the sign is a coin toss
    sgn = 1.0 - 2.0 * (n0 * rx + n1 * ry < 0.0)
    return 0, sgn * n0, sgn * n1


@njit(cache=True)
def _direction(q, px, py, x0, y0, idx, idy, rx, ry, cl_stop, ew):  # pragma: no cover
    """In-plane major direction at (px, py), sign-aligned with (rx, ry); code 0 when fine
    (``ew``: :func:`_orient`'s work array)."""
    xx, xy, yy, xz, yz = _bilinear(q, px, py, x0, y0, idx, idy)
    return _orient(xx, xy, yy, xz, yz, rx, ry, cl_stop, ew)


@njit(cache=True)
def _close(out, npts, sx, sy):  # pragma: no cover - compiled
    """Close a loop at its seed (sx, sy): points that ran past the seed are dropped
    first, so the closing segment never points backwards. Returns the new count."""
    while npts > 2:
        tx = out[npts - 1, 0] - out[npts - 2, 0]
        ty = out[npts - 1, 1] - out[npts - 2, 1]
        if tx * (sx - out[npts - 1, 0]) + ty * (sy - out[npts - 1, 1]) > 0.0:
            break
        npts -= 1
    if npts < out.shape[0]:
        out[npts, 0] = sx
        out[npts, 1] = sy
        npts += 1
    return npts


@njit(cache=True)
def _trace_one(
    q, inside, geom, cfg, cores, head, si, sf, cnt, hc, px, py, vx, vy, out
):  # pragma: no cover
    """Trace from (px, py) starting along (vx, vy); points into out; (count, reason).

    ``cfg`` is :meth:`TraceSettings.kernel_config`. With the sample hash enabled
    (``hc[ENABLED]``, see :mod:`~hyperseed_nb.tracing.samples`) every accepted point
    becomes a sample of line ``hc[OWN]``, and the line stops before a point within
    ``hc[D_TEST]`` of another line (PROXIMITY) or of its own samples more than
    ``hc[LAG]`` back along it: CLOSED (the loop closed at its seed) when that sample
    lies within d_test of the seed on a forward trace, PROXIMITY otherwise.
    """
    x0, x1, y0, y1 = geom[XMIN], geom[XMAX], geom[YMIN], geom[YMAX]
    idx, idy = geom[INV_DX], geom[INV_DY]
    h, max_steps, max_len = cfg[STEP], int(cfg[MAX_STEPS]), cfg[MAX_LENGTH]
    cl_stop, cos_max, rk4 = cfg[CL_STOP], cfg[COS_MAX], cfg[RK4] != 0.0
    use_hash = hc[ENABLED] != 0.0
    own, sign = int(hc[OWN]), hc[SIGN]
    d_test, lag = hc[D_TEST], hc[LAG]
    sx, sy = px, py
    out[0, 0] = px
    out[0, 1] = py
    # an int64 from the start: a literal 1 made numba compile _advance and _close a
    # second time, for Literal[int](1)
    npts = np.int64(1)
    length = 0.0
    loop_tol = 0.75 * h
    closing = -1.0  # squared distance to the seed while closing a loop
    ew = np.empty((15, 1))  # the general eigen-solver's column (out-of-plane tensors)
    for c in range(cores.shape[0]):  # a seed inside a core gives no line
        if (px - cores[c, 0]) ** 2 + (py - cores[c, 1]) ** 2 < cores[c, 2] * cores[c, 2]:
            return 1, DEFECT
    if use_hash and hc[PUSH_START] != 0.0:
        hash_push(head, si, sf, cnt, hc, px, py, 0.0, own)  # the seed: arc 0
    for _ in range(max_steps):
        c1, k1x, k1y = _direction(q, px, py, x0, y0, idx, idy, vx, vy, cl_stop, ew)
        if c1 != 0:
            return npts, c1
        if rk4:
            ax, ay = px + 0.5 * h * k1x, py + 0.5 * h * k1y
            if not _inside(inside, ax, ay, x0, x1, y0, y1, idx, idy):
                return npts, BOUNDARY
            c2, k2x, k2y = _direction(q, ax, ay, x0, y0, idx, idy, k1x, k1y, cl_stop, ew)
            ax, ay = px + 0.5 * h * k2x, py + 0.5 * h * k2y
            if c2 != 0 or not _inside(inside, ax, ay, x0, x1, y0, y1, idx, idy):
                return npts, BOUNDARY if c2 == 0 else c2
            c3, k3x, k3y = _direction(q, ax, ay, x0, y0, idx, idy, k1x, k1y, cl_stop, ew)
            ax, ay = px + h * k3x, py + h * k3y
            if c3 != 0 or not _inside(inside, ax, ay, x0, x1, y0, y1, idx, idy):
                return npts, BOUNDARY if c3 == 0 else c3
            c4, k4x, k4y = _direction(q, ax, ay, x0, y0, idx, idy, k1x, k1y, cl_stop, ew)
            if c4 != 0:
                return npts, c4
            dx = (k1x + 2 * k2x + 2 * k3x + k4x) / 6.0
            dy = (k1y + 2 * k2y + 2 * k3y + k4y) / 6.0
        else:
            ax, ay = px + h * k1x, py + h * k1y
            if not _inside(inside, ax, ay, x0, x1, y0, y1, idx, idy):
                return npts, BOUNDARY
            c2, k2x, k2y = _direction(q, ax, ay, x0, y0, idx, idy, k1x, k1y, cl_stop, ew)
            if c2 != 0:
                return npts, c2
            dx = 0.5 * (k1x + k2x)
            dy = 0.5 * (k1y + k2y)
        code, nx_, ny_, dn = _advance(
            inside, cores, px, py, vx, vy, dx, dy, npts, h, cos_max, x0, x1, y0, y1, idx, idy
        )
        if code != 0:
            return npts, code
        step_len = h * dn
        if use_hash:
            arc = sign * (length + step_len)  # forward > 0, backward < 0
            if closing < 0.0:
                d_here = test_distance(hc, cores, nx_, ny_)
                code, hit = hash_near(head, si, sf, hc, nx_, ny_, d_here, own, arc, lag)
                if code == 1:
                    return npts, PROXIMITY
                if code == 2:
                    if not (sign > 0.0 and abs(hit) < d_test):
                        return npts, PROXIMITY
                    closing = (px - sx) ** 2 + (py - sy) ** 2  # back at the seed: close
            if closing >= 0.0:  # run on to the closest approach, then join the seed
                d2 = (nx_ - sx) ** 2 + (ny_ - sy) ** 2
                if d2 >= closing:
                    return _close(out, npts, sx, sy), CLOSED
                closing = d2
            hash_push(head, si, sf, cnt, hc, nx_, ny_, arc, own)
        px, py = nx_, ny_
        out[npts, 0] = px
        out[npts, 1] = py
        npts += 1
        length += step_len
        vx, vy = dx / dn, dy / dn
        if length > 4 * loop_tol and (px - sx) ** 2 + (py - sy) ** 2 < loop_tol * loop_tol:
            return _close(out, npts, sx, sy), CLOSED
        if length >= max_len:
            return npts, LENGTH
        if npts >= out.shape[0]:
            return npts, STEPS
    return npts, STEPS


@njit(cache=True)
def _advance(
    inside, cores, px, py, vx, vy, dx, dy, npts, h, cos_max, x0, x1, y0, y1, idx, idy
):  # pragma: no cover - compiled
    """The end of a step along (dx, dy) from (px, py): (code, x, y, |d|); code 0 when
    the new point is fine (no sharp turn, inside the domain, outside every core)."""
    dn = math.sqrt(dx * dx + dy * dy)
    if dn < 1e-12:
        return DEGENERATE, px, py, dn
    if npts > 1 and (dx * vx + dy * vy) / dn < cos_max:
        return ANGLE, px, py, dn
    nx_, ny_ = px + h * dx, py + h * dy
    if not _inside(inside, nx_, ny_, x0, x1, y0, y1, idx, idy):
        return BOUNDARY, px, py, dn
    for c in range(cores.shape[0]):
        ddx = nx_ - cores[c, 0]
        ddy = ny_ - cores[c, 1]
        if ddx * ddx + ddy * ddy < cores[c, 2] * cores[c, 2]:
            return DEFECT, px, py, dn
    return 0, nx_, ny_, dn


@njit(cache=True)
def _eig2_lanes(w, cnt):  # pragma: no cover - compiled
    """The in-plane closed form (:func:`_inplane_sorted`) for columns 0 to cnt of ``w``
    (rows XX, XY, YY in, eigen-data to rows 15-23), with selects: vector code."""
    for j in range(cnt):
        (
            w[15, j], w[16, j], w[17, j], w[18, j], w[19, j], w[20, j], w[21, j], w[22, j],
            w[23, j],
        ) = _inplane_sorted(w[0, j], w[1, j], w[3, j])  # fmt: skip


def frames_kernel(q, geom, pts, offsets, lam, n, m, l) -> None:
    """:func:`_frames_lines` over every line, in parallel."""
    parallel_for(_frames_lines, offsets.size - 1, q, geom, pts, offsets, lam, n, m, l, grain=16)


@njit(cache=True)
def _frames_lines(q, geom, pts, offsets, lam, n, m, l, i0, i1):  # pragma: no cover
    """Eigen-data along each line: n along the travel direction, m continuous, l = n x m.

    A line's points go through in blocks of EIG_BLOCK: interpolated into one work array,
    solved across the block as vector code (the in-plane closed form, and the general
    solver where a block has out-of-plane parts: :func:`_orient`'s choice, per point),
    then signed in order along the line."""
    in_plane = q.shape[2] == 3
    g = (geom[XMIN], geom[YMIN], geom[INV_DX], geom[INV_DY])
    for li in range(i0, i1):
        a, b = offsets[li], offsets[li + 1]
        w = np.empty((24, EIG_BLOCK))
        pm0, pm1, pm2 = 0.0, 0.0, 0.0
        for a0 in range(a, b, EIG_BLOCK):
            cnt = min(EIG_BLOCK, b - a0)
            out_of_plane = False
            if in_plane:
                for j in range(cnt):
                    k = a0 + j
                    if k + AHEAD < b:  # the points are known: load their cells early
                        _prefetch_cell(q, pts[k + AHEAD, 0], pts[k + AHEAD, 1], *g)
                    xx, xy, yy, _, _ = _bilinear3(q, pts[k, 0], pts[k, 1], *g)
                    w[0, j], w[1, j], w[2, j], w[3, j], w[4, j], w[5, j] = (
                        xx, xy, 0.0, yy, 0.0, -xx - yy
                    )  # fmt: skip
            else:
                for j in range(cnt):
                    k = a0 + j
                    if k + AHEAD < b:
                        _prefetch_cell(q, pts[k + AHEAD, 0], pts[k + AHEAD, 1], *g)
                    xx, xy, yy, xz, yz = _bilinear5(q, pts[k, 0], pts[k, 1], *g)
                    w[0, j], w[1, j], w[2, j], w[3, j], w[4, j], w[5, j] = (
                        xx, xy, xz, yy, yz, -xx - yy
                    )  # fmt: skip
                    out_of_plane |= xz != 0.0 or yz != 0.0
            _eig2_lanes(w, cnt)
            if out_of_plane:
                _eig_lanes(w, cnt)  # (rows 6-14)
            for j in range(cnt):
                k = a0 + j
                r = 6 if w[2, j] != 0.0 or w[4, j] != 0.0 else 15
                l0, l1, l2 = w[r, j], w[r + 1, j], w[r + 2, j]
                n0, n1, n2 = w[r + 3, j], w[r + 4, j], w[r + 5, j]
                m0, m1, m2 = w[r + 6, j], w[r + 7, j], w[r + 8, j]
                if k + 1 < b:
                    t0, t1 = pts[k + 1, 0] - pts[k, 0], pts[k + 1, 1] - pts[k, 1]
                elif k > a:
                    t0, t1 = pts[k, 0] - pts[k - 1, 0], pts[k, 1] - pts[k - 1, 1]
                else:
                    t0, t1 = n0, n1
                if n0 * t0 + n1 * t1 < 0.0:
                    n0, n1, n2 = -n0, -n1, -n2
                if k > a and m0 * pm0 + m1 * pm1 + m2 * pm2 < 0.0:
                    m0, m1, m2 = -m0, -m1, -m2
                pm0, pm1, pm2 = m0, m1, m2
                lam[k, 0] = l0 + 1.0 / 3.0
                lam[k, 1] = l1 + 1.0 / 3.0
                lam[k, 2] = l2 + 1.0 / 3.0
                n[k, 0], n[k, 1], n[k, 2] = n0, n1, n2
                m[k, 0], m[k, 1], m[k, 2] = m0, m1, m2
                l[k, 0] = n1 * m2 - n2 * m1
                l[k, 1] = n2 * m0 - n0 * m2
                l[k, 2] = n0 * m1 - n1 * m0


def join(fwd, bwd, nf, nb, kept, offsets, pts) -> None:
    """Line k = reversed backward trace (without the seed) + forward trace, at z = 0 (in
    parallel: the result's fresh pages are faulted in by both cores)."""
    parallel_for(_join, kept.size, fwd, bwd, nf, nb, kept, offsets, pts, grain=64)


@njit(cache=True)
def _join(fwd, bwd, nf, nb, kept, offsets, pts, j0, j1):  # pragma: no cover - compiled
    for j in range(j0, j1):
        k = kept[j]
        o = offsets[j]
        b = nb[k] - 1
        for i in range(b):
            pts[o + i, 0] = bwd[k, b - i, 0]
            pts[o + i, 1] = bwd[k, b - i, 1]
            pts[o + i, 2] = 0.0
        for i in range(nf[k]):
            pts[o + b + i, 0] = fwd[k, i, 0]
            pts[o + b + i, 1] = fwd[k, i, 1]
            pts[o + b + i, 2] = 0.0


def sample_points(q, geom, pts, out) -> None:
    """``out[k]``: Q (3, 3) bilinearly interpolated at ``pts[k]``, in parallel."""
    parallel_for(_sample_points, pts.shape[0], q, geom, pts, out, grain=8192)


@njit(cache=True)
def _sample_points(q, geom, pts, out, k0, k1):  # pragma: no cover - compiled
    for k in range(k0, k1):
        c0, c1, c2, c3, c4 = _bilinear(
            q, pts[k, 0], pts[k, 1], geom[XMIN], geom[YMIN], geom[INV_DX], geom[INV_DY]
        )
        out[k, 0, 0] = c0
        out[k, 0, 1] = c1
        out[k, 0, 2] = c3
        out[k, 1, 0] = c1
        out[k, 1, 1] = c2
        out[k, 1, 2] = c4
        out[k, 2, 0] = c3
        out[k, 2, 1] = c4
        out[k, 2, 2] = -c0 - c2


@njit(cache=True)
def _major_point(q, geom, px, py):  # pragma: no cover - compiled
    """n (its x and y) at one point, exactly as ``eigh3`` of the sampled tensor gives it:
    one seed's start direction without two parallel-kernel launches for one tensor.

    The solve is eigh3's own compiled column solver on a one-column work array, not
    another inlined copy of the solver (that copy took 3-4 s of a cold start to
    compile; the allocation is nothing next to a Python call per seed)."""
    c0, c1, c2, c3, c4 = _bilinear(q, px, py, geom[XMIN], geom[YMIN], geom[INV_DX], geom[INV_DY])
    w = np.empty((15, 1))
    w[0, 0], w[1, 0], w[2, 0], w[3, 0], w[4, 0], w[5, 0] = c0, c1, c3, c2, c4, -c0 - c2
    _eig_lanes(w, w.shape[1])  # (a count typed int64, as eigh3 passes it)
    return w[9, 0], w[10, 0]
