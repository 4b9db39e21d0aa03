"""Compiled kernels of the 3-D tracer and of the separated 3-D placement (numba).

Q is interpolated trilinearly from its five components (xx, xy, yy, xz, yz), its
major eigenvector computed by the closed-form solver and its sign aligned with the
previous step and, within a step, with the first stage (Heun's RK2): n and -n are the
same direction, so lines never reverse. Lines stop on leaving the domain, the mask or
the region, where c_l is small, within ``r_core`` of a disclination line (a distance
field), on a sharp turn, at the maximum length, when they close on their own seed, or,
in the separated placement, within ``d_test`` of a line already placed (a linked-list
voxel hash of samples).

Packed settings ``cfg``: step length, max steps, c_l stop, cos(max turn), r_core,
d_test, d_sep, own-line lag (arc length), closing distance, minimum line length, fill
flag, candidate stride (samples between fill candidates).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit, pjit, prange
from ..field.eigen import _eig3_fast
from .hash3d import _near, _pop_line, _push
from .settings import StopReason

LENGTH, STEPS, BOUNDARY = int(StopReason.LENGTH), int(StopReason.STEPS), int(StopReason.BOUNDARY)
DEGENERATE, DEFECT, ANGLE = (
    int(StopReason.DEGENERATE),
    int(StopReason.DEFECT),
    int(StopReason.ANGLE),
)
CLOSED, PROXIMITY, SEED = int(StopReason.CLOSED), int(StopReason.PROXIMITY), int(StopReason.SEED)
STEP, MAXSTEPS, CLSTOP, COSMAX, RCORE, DTEST, DSEP, LAG, DCLOSE, MINLEN, FILL, STRIDE = range(12)


@njit(cache=True, inline="always")
def _cell(p, a, geo):  # pragma: no cover - compiled
    """(index, fraction) of coordinate p along axis a (x=0, y=1, z=2) of the lattice."""
    n = int(geo[9 + a])
    u = (p - geo[a]) * geo[3 + a]
    if geo[12] > 0:  # periodic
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
def _trilinear(q, p0, p1, p2, geo):  # pragma: no cover - compiled
    """The five components at (p0, p1, p2); q is (5, nz, ny, nx)."""
    i, tx, i1 = _cell(p0, 0, geo)
    j, ty, j1 = _cell(p1, 1, geo)
    k, tz, k1 = _cell(p2, 2, geo)
    out = np.empty(5)
    for c in range(5):
        c00 = q[c, k, j, i] * (1 - tx) + q[c, k, j, i1] * tx
        c01 = q[c, k, j1, i] * (1 - tx) + q[c, k, j1, i1] * tx
        c10 = q[c, k1, j, i] * (1 - tx) + q[c, k1, j, i1] * tx
        c11 = q[c, k1, j1, i] * (1 - tx) + q[c, k1, j1, i1] * tx
        out[c] = (c00 * (1 - ty) + c01 * ty) * (1 - tz) + (c10 * (1 - ty) + c11 * ty) * tz
    return out


@njit(cache=True)
def _node(p0, p1, p2, geo):  # pragma: no cover - compiled
    """Nearest node (k, j, i), or k = -1 outside a non-periodic box."""
    idx = np.empty(3, np.int64)
    for a, p in enumerate((p0, p1, p2)):
        n = int(geo[9 + a])
        u = (p - geo[a]) * geo[3 + a]
        if geo[12] > 0:
            idx[a] = int(math.floor(u + 0.5)) % n
        else:
            lo = -1e-9
            if u < lo or u > n - 1 + 1e-9:
                idx[0] = -1
                return idx
            idx[a] = min(max(int(math.floor(u + 0.5)), 0), n - 1)
    return idx


@njit(cache=True)
def _direction(q, p0, p1, p2, r0, r1, r2, geo, cl_stop):  # pragma: no cover
    """Major direction at p, sign-aligned with r; (ok, n, m, eigenvalues of Q)."""
    c = _trilinear(q, p0, p1, p2, geo)
    xx, xy, yy, xz, yz = c[0], c[1], c[2], c[3], c[4]
    l0, l1, l2, n0, n1, n2, m0, m1, m2 = _eig3_fast(xx, xy, xz, yy, yz, -xx - yy)
    if n0 * r0 + n1 * r1 + n2 * r2 < 0:
        n0, n1, n2 = -n0, -n1, -n2
    return (l0 - l1) >= cl_stop, n0, n1, n2, m0, m1, m2, l0, l1, l2


@njit(cache=True)
def _allowed(p0, p1, p2, geo, valid, core, cfg):  # pragma: no cover - compiled
    """0 when p may be on a line, else the stop code (boundary/mask/region, line core)."""
    idx = _node(p0, p1, p2, geo)
    if idx[0] < 0:
        return BOUNDARY
    k, j, i = idx[2], idx[1], idx[0]
    if not valid[k, j, i]:
        return BOUNDARY
    if core[k, j, i] < cfg[RCORE]:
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
    hg,
    head,
    nxt,
    pos,
    owner,
    arcs,
    h,
    period,
):  # pragma: no cover - compiled
    """Trace from the seed along ``sign`` n; write rows (x y z l0 l1 l2 n m) into out from
    ``start``. Returns (points written, stop code, hash count)."""
    hlen = cfg[STEP]
    ok, n0, n1, n2, m0, m1, m2, l0, l1, l2 = _direction(q, s0, s1, s2, 1.0, 0.0, 0.0, geo, -1e300)
    if sign < 0:
        n0, n1, n2 = -n0, -n1, -n2
    p0, p1, p2 = s0, s1, s2
    k = 0
    arc = 0.0
    code = STEPS
    max_steps = int(cfg[MAXSTEPS])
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
            h = _push(h, p0, p1, p2, line, sign * arc, hg, head, nxt, pos, owner, arcs)
            if h < 0:
                return k, STEPS, -1
        if k > max_steps:
            code = STEPS
            break
        # Heun: the first stage fixes the sign of the second
        okd, a0, a1, a2, _m0, _m1, _m2, _l0, _l1, _l2 = _direction(
            q, p0, p1, p2, n0, n1, n2, geo, cfg[CLSTOP]
        )
        if not okd:
            code = DEGENERATE
            break
        e0, e1, e2 = p0 + hlen * a0, p1 + hlen * a1, p2 + hlen * a2
        if _allowed(e0, e1, e2, geo, valid, core, cfg) != 0:
            code = _allowed(e0, e1, e2, geo, valid, core, cfg)
            break
        okd, b0, b1, b2, m0, m1, m2, l0, l1, l2 = _direction(
            q, e0, e1, e2, a0, a1, a2, geo, cfg[CLSTOP]
        )
        if not okd:
            code = DEGENERATE
            break
        d0, d1, d2 = 0.5 * (a0 + b0), 0.5 * (a1 + b1), 0.5 * (a2 + b2)
        dn = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if dn == 0.0:
            code = DEGENERATE
            break
        d0, d1, d2 = d0 / dn, d1 / dn, d2 / dn
        if d0 * n0 + d1 * n1 + d2 * n2 < cfg[COSMAX]:
            code = ANGLE
            break
        p0, p1, p2 = p0 + hlen * d0, p1 + hlen * d1, p2 + hlen * d2
        stop = _allowed(p0, p1, p2, geo, valid, core, cfg)
        if stop != 0:
            code = stop
            break
        n0, n1, n2 = b0, b1, b2
        arc += hlen
        # closing on the own seed (a loop): only forward, once far enough along
        if sign > 0 and arc > cfg[LAG]:
            c0, c1, c2 = p0 - s0, p1 - s1, p2 - s2
            if geo[12] > 0:
                c0 -= period[0] * round(c0 / period[0])
                c1 -= period[1] * round(c1 / period[1])
                c2 -= period[2] * round(c2 / period[2])
            if c0 * c0 + c1 * c1 + c2 * c2 < cfg[DCLOSE] * cfg[DCLOSE]:
                code = CLOSED
                break
        if hashed and _near(
            p0,
            p1,
            p2,
            cfg[DTEST],
            line,
            sign * arc,
            cfg[LAG],
            hg,
            head,
            nxt,
            pos,
            owner,
            arcs,
            period,
        ):
            code = PROXIMITY
            break
    if code == CLOSED and start + k < cap:  # close the loop on the seed itself
        for c in range(12):
            out[start + k, c] = out[start, c]
        k += 1
    return k, code, h


@pjit(cache=True)
def _trace_batch(q, valid, core, geo, cfg, seeds, signs, out, counts, codes):  # pragma: no cover
    """Independent lines (no separation), in parallel: seed s writes rows of out[s]."""
    hg = np.zeros(10)
    head = np.zeros(1, np.int64)
    nxt = np.zeros(1, np.int64)
    pos = np.zeros((1, 3))
    owner = np.zeros(1, np.int64)
    arcs = np.zeros(1)
    period = np.ones(3)
    cap = out.shape[1]
    for s in prange(seeds.shape[0]):
        if _allowed(seeds[s, 0], seeds[s, 1], seeds[s, 2], geo, valid, core, cfg) != 0:
            counts[s] = 0
            codes[s] = BOUNDARY
            continue
        k, code, _h = _trace_dir(
            q,
            valid,
            core,
            geo,
            cfg,
            seeds[s, 0],
            seeds[s, 1],
            seeds[s, 2],
            signs[s],
            s,
            out[s],
            0,
            cap,
            False,
            hg,
            head,
            nxt,
            pos,
            owner,
            arcs,
            0,
            period,
        )
        counts[s] = k
        codes[s] = code


# ------------------------------------------------------------------ separated placement
@njit(cache=True)
def _accept_candidates(out, a, b, stride, dsep, queue, qtail):  # pragma: no cover
    """Queue candidate seeds d_sep from the new line along m and l, every ``stride`` points."""
    cap = queue.shape[0]
    overflow = False
    for r in range(a, b, stride):
        n0, n1, n2 = out[r, 6], out[r, 7], out[r, 8]
        m0, m1, m2 = out[r, 9], out[r, 10], out[r, 11]
        l0 = n1 * m2 - n2 * m1
        l1 = n2 * m0 - n0 * m2
        l2 = n0 * m1 - n1 * m0
        for e0, e1, e2 in ((m0, m1, m2), (-m0, -m1, -m2), (l0, l1, l2), (-l0, -l1, -l2)):
            if qtail >= cap:
                overflow = True
                continue
            queue[qtail, 0] = out[r, 0] + dsep * e0
            queue[qtail, 1] = out[r, 1] + dsep * e1
            queue[qtail, 2] = out[r, 2] + dsep * e2
            qtail += 1
    return qtail, overflow


@njit(cache=True)
def _place(
    q,
    valid,
    core,
    geo,
    cfg,
    seeds,
    seed_sign,
    extra,
    hg,
    head,
    nxt,
    pos,
    owner,
    arcs,
    out,
    line_off,
    line_seed,
    line_codes,
    tmp,
    queue,
):  # pragma: no cover - compiled
    """Place lines one at a time: the seeds in order, then (with the fill flag) the queued
    candidates d_sep from placed lines, first in first out, and when the queue runs dry
    the next of the ``extra`` seeds (a coarse lattice over the region, so that parts no
    line reaches get lines too). Every line stops within d_test
    of the lines placed before it (and of itself, ``lag`` of arc away); a seed closer than
    d_test (template) or d_sep (fill) to a placed line is skipped; lines shorter than the
    minimum length are dropped. Returns (lines, points, samples, overflow)."""
    period = geo[6:9]
    half = tmp.shape[0] // 2
    nl = 0
    npt = 0
    h = 0
    qhead = 0
    qtail = 0
    next_seed = 0
    next_extra = 0
    overflow = False
    hlen = cfg[STEP]
    cap_pts = out.shape[0]
    cap_lines = line_seed.shape[0]
    while True:
        if nl >= cap_lines:
            overflow = True
            break
        idx = nl  # the id of the line being traced
        # the next candidate: the seeds in order, then the queue
        src = -1
        if next_seed < seeds.shape[0]:
            src = next_seed
            next_seed += 1
            s0, s1, s2 = seeds[src, 0], seeds[src, 1], seeds[src, 2]
            sgn = seed_sign[src]
            radius = cfg[DTEST]
        elif cfg[FILL] > 0 and qhead < qtail:
            s0, s1, s2 = queue[qhead, 0], queue[qhead, 1], queue[qhead, 2]
            qhead += 1
            sgn = 0
            radius = cfg[DSEP] * 0.99
        elif cfg[FILL] > 0 and next_extra < extra.shape[0]:
            s0, s1, s2 = extra[next_extra, 0], extra[next_extra, 1], extra[next_extra, 2]
            next_extra += 1
            sgn = 0
            radius = cfg[DSEP] * 0.99
        else:
            break
        if _allowed(s0, s1, s2, geo, valid, core, cfg) != 0:
            continue
        if _near(s0, s1, s2, radius, -1, 0.0, 0.0, hg, head, nxt, pos, owner, arcs, period):
            continue
        kf, cf, h = _trace_dir(
            q,
            valid,
            core,
            geo,
            cfg,
            s0,
            s1,
            s2,
            1 if sgn >= 0 else -1,
            idx,
            tmp,
            0,
            half,
            True,
            hg,
            head,
            nxt,
            pos,
            owner,
            arcs,
            h,
            period,
        )
        if h < 0:
            overflow = True
            break
        kb, cb = 0, SEED
        if sgn == 0 and cf != CLOSED:
            kb, cb, h = _trace_dir(
                q,
                valid,
                core,
                geo,
                cfg,
                s0,
                s1,
                s2,
                -1,
                idx,
                tmp,
                half,
                2 * half,
                True,
                hg,
                head,
                nxt,
                pos,
                owner,
                arcs,
                h,
                period,
            )
            if h < 0:
                overflow = True
                break
        total = kf + max(kb - 1, 0)
        if (total - 1) * hlen < cfg[MINLEN] or npt + total > cap_pts:
            h = _pop_line(h, hg, head, nxt, pos, owner, idx)
            if npt + total > cap_pts:
                overflow = True
                break
            continue
        # backward part reversed (without its copy of the seed), then the forward part
        r = npt
        for t in range(half + kb - 1, half, -1):
            for c in range(12):
                out[r, c] = tmp[t, c]
            for c in range(6, 9):
                out[r, c] = -tmp[t, c]
            r += 1
        for t in range(kf):
            for c in range(12):
                out[r, c] = tmp[t, c]
            r += 1
        line_seed[nl] = src
        line_codes[nl, 0] = cb if sgn == 0 else SEED
        line_codes[nl, 1] = cf
        line_off[nl + 1] = r
        nl += 1
        a = npt
        npt = r
        if cfg[FILL] > 0:
            qtail, full = _accept_candidates(out, a, npt, int(cfg[STRIDE]), cfg[DSEP], queue, qtail)
            overflow = overflow or full
    return nl, npt, h, overflow
