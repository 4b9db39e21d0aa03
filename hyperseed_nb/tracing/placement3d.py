"""The separated 3-D placement kernel: template seeds, then the fill queue (numba).

Lines are placed one at a time with the tracer of :mod:`.kernels3d`; each stops within
d_test of the lines before it (the voxel hash of :mod:`.hash3d`).
"""

from __future__ import annotations

import numpy as np

from .._numba import njit
from .hash3d import _near, _pop_line
from .kernels3d import CLOSED, SEED, _allowed, _trace_dir
from .layout import D_SEP, D_TEST, FILL, MIN_LENGTH, STEP, STRIDE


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
    hs,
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
    minimum length are dropped. ``hs`` is the (empty) voxel hash of samples. Returns
    (lines, points, samples, overflow)."""
    half = tmp.shape[0] // 2
    # counters start as int64, not literal 0s: a literal argument compiles a callee
    # (_trace_dir, 3 s each) once more for that literal type
    zero = np.int64(0)
    nl = zero
    npt = zero
    h = zero
    qhead = zero
    qtail = zero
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
            radius = cfg[D_TEST]
        elif cfg[FILL] > 0 and qhead < qtail:
            s0, s1, s2 = queue[qhead, 0], queue[qhead, 1], queue[qhead, 2]
            qhead += 1
            sgn = 0
            radius = cfg[D_SEP] * 0.99
        elif cfg[FILL] > 0 and next_extra < extra.shape[0]:
            s0, s1, s2 = extra[next_extra, 0], extra[next_extra, 1], extra[next_extra, 2]
            next_extra += 1
            sgn = 0
            radius = cfg[D_SEP] * 0.99
        else:
            break
        if _allowed(s0, s1, s2, geo, valid, core, cfg) != 0:
            continue
        if _near(s0, s1, s2, radius, -1, 0.0, 0.0, hs):
            continue
        kf, cf, h = _trace_dir(
            q, valid, core, geo, cfg, s0, s1, s2, np.int64(1 if sgn >= 0 else -1), idx, tmp,
            zero, half, True, hs, h,
        )  # fmt: skip
        if h < 0:
            overflow = True
            break
        kb, cb = 0, SEED
        if sgn == 0 and cf != CLOSED:
            kb, cb, h = _trace_dir(
                q, valid, core, geo, cfg, s0, s1, s2, np.int64(-1), idx, tmp, half, 2 * half,
                True, hs, h,
            )  # fmt: skip
            if h < 0:
                overflow = True
                break
        total = kf + max(kb - 1, 0)
        if (total - 1) * hlen < cfg[MIN_LENGTH] or npt + total > cap_pts:
            h = _pop_line(h, hs, idx)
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
            qtail, full = _accept_candidates(
                out, a, npt, int(cfg[STRIDE]), cfg[D_SEP], queue, qtail
            )
            overflow = overflow or full
    return nl, npt, h, overflow
