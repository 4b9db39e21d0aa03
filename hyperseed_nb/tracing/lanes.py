"""The batch tracer's kernel: lines advanced in lanes, several per thread.

Each thread advances LANES lines at once, stage by stage across the lanes, and a
lane whose line ends takes the next trace. What that buys (measured on 1M points):
the direction solve of all lanes runs as one vector loop (19.5 ns an evaluation
instead of 37), the lanes' independent steps overlap, and new points are staged per
lane and copied out in runs (stores straight into the lanes' far-apart line buffers
cost a third of the time). Two more things keep the lanes from waiting on memory (a
profile showed 40 % of an evaluation stalled on its first load of the field): seeds
are taken in Z-order, so a block's lanes start near each other and share cached
cells, and each lane prefetches the cell of its next predictor point. Every line is
the one :func:`~hyperseed_nb.tracing.kernels._trace_one` draws, to the bit (tested).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit, parallel_for
from ..field.eigen import IN_PLANE_MIN, _eig_lanes
from .kernels import (
    BOUNDARY,
    CLOSED,
    DEFECT,
    DEGENERATE,
    LENGTH,
    SEED,
    STEPS,
    _advance,
    _close,
    _inplane,
    _oriented,
)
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
from .lookup import _bilinear3, _bilinear5, _inside, _prefetch_cell

# lines one thread advances together: their steps are independent chains (8 lanes
# were 1.08x slower once the field's cells were prefetched; 32 about the same as 16)
LANES = 16
_IDLE, _RUN, _ENDED = 0, 1, 2  # a lane's state
KS, PH, NPTS, NSTEP, SB0 = range(5)  # rows of the lanes' integer state: seed, phase,
# points so far, steps so far, index of the first staged point
STAGED = 32  # points staged per lane
SEEDS_PER_BLOCK = 4 * LANES  # a block: the seeds one kernel call runs on its lanes


@njit(cache=True)
def _flush(tr, p, k, sbuf, ln, li, n):  # pragma: no cover - compiled
    """Copy lane ln's staged points (trace indices li[SB0, ln] to n) into tr[p, k]."""
    a = li[SB0, ln]
    for j in range(n - a):
        tr[p, k, a + j, 0] = sbuf[ln, j, 0]
        tr[p, k, a + j, 1] = sbuf[ln, j, 1]
    li[SB0, ln] = n


# rows of a lane work array (one column per lane): the five components, the direction
# to align with, the result (direction and a DEGENERATE flag), the evaluation point
XX, XY, YY, XZ, YZ, RX, RY, KX, KY, BAD, EX, EY = range(12)
LANE_ROWS = 12


@njit(cache=True)
def _lanes_direction(q, geom, w, ew, cl_stop):  # pragma: no cover - compiled
    """:func:`_direction` for every lane (column of ``w``) at once, with the same results.

    The eigen-solve runs across the lanes with selects instead of branches, on one
    array, so the compiler turns it into vector instructions; an in-plane tensor takes
    the 2x2 closed form, one with out-of-plane parts (rare in 2-D fields) the general
    solver afterwards: eigh3's column solver on the work array ``ew`` (15, lanes), as
    :func:`_orient` does, so this kernel does not compile a copy of its own (4 s of a
    cold start).
    """
    x0, y0, idx, idy = geom[XMIN], geom[YMIN], geom[INV_DX], geom[INV_DY]
    lanes = w.shape[1]
    in_plane = q.shape[2] == 3
    if in_plane:
        for ln in range(lanes):
            w[XX, ln], w[XY, ln], w[YY, ln], w[XZ, ln], w[YZ, ln] = _bilinear3(
                q, w[EX, ln], w[EY, ln], x0, y0, idx, idy
            )
    else:
        for ln in range(lanes):
            w[XX, ln], w[XY, ln], w[YY, ln], w[XZ, ln], w[YZ, ln] = _bilinear5(
                q, w[EX, ln], w[EY, ln], x0, y0, idx, idy
            )
    for ln in range(lanes):
        # (lp, v) is the major pair unless lz >= lp (n along z: no in-plane direction)
        lp, lm, lz, v0, v1 = _inplane(w[XX, ln], w[XY, ln], w[YY, ln])
        gap = lp - (lz if lz >= lm else lm)
        norm = math.sqrt(v0 * v0 + v1 * v1)
        n0 = v0 / norm
        n1 = v1 / norm
        sgn = 1.0 - 2.0 * (n0 * w[RX, ln] + n1 * w[RY, ln] < 0.0)
        bad = (lz >= lp) | (not (gap >= cl_stop)) | (norm < IN_PLANE_MIN)
        w[KX, ln] = 0.0 if bad else sgn * n0
        w[KY, ln] = 0.0 if bad else sgn * n1
        w[BAD, ln] = 1.0 if bad else 0.0
    if in_plane:  # the in-plane field has none
        return
    cnt = np.int64(0)  # (a literal 0 compiles _eig_lanes a second time: 3.5 s cold)
    for ln in range(lanes):
        if w[XZ, ln] != 0.0 or w[YZ, ln] != 0.0:
            xx, yy = w[XX, ln], w[YY, ln]
            ew[0, cnt], ew[1, cnt], ew[2, cnt] = xx, w[XY, ln], w[XZ, ln]
            ew[3, cnt], ew[4, cnt], ew[5, cnt] = yy, w[YZ, ln], -xx - yy
            cnt += 1
    if cnt == 0:
        return
    _eig_lanes(ew, cnt)
    j = 0
    for ln in range(lanes):
        if w[XZ, ln] != 0.0 or w[YZ, ln] != 0.0:
            c, w[KX, ln], w[KY, ln] = _oriented(
                ew[6, j] - ew[7, j], ew[9, j], ew[10, j], w[RX, ln], w[RY, ln], cl_stop
            )
            w[BAD, ln] = 1.0 if c != 0 else 0.0
            j += 1


@njit(cache=True)
def _begin(
    seeds, starts, cores, max_steps, li, lp, lv, tr, counts, codes, k, phase, ln
):  # pragma: no cover - compiled
    """Start lane ln on seed k (phase 0 along starts[k], 1 against it); False, with the
    trace's end recorded, when it ends at once (a seed in a core, no steps allowed)."""
    li[KS, ln], li[PH, ln], li[NPTS, ln], li[NSTEP, ln], li[SB0, ln] = k, phase, 1, 0, 1
    px, py = seeds[k, 0], seeds[k, 1]
    sgn = 1.0 if phase == 0 else -1.0
    lp[ln, 0], lp[ln, 1], lp[ln, 2], lp[ln, 3] = px, py, px, py  # point, seed
    lv[ln, 0], lv[ln, 1] = sgn * starts[k, 0], sgn * starts[k, 1]
    lv[ln, 2] = 0.0  # length
    tr[phase, k, 0, 0] = px
    tr[phase, k, 0, 1] = py
    inside_core = False
    for c in range(cores.shape[0]):
        if (px - cores[c, 0]) ** 2 + (py - cores[c, 1]) ** 2 < cores[c, 2] * cores[c, 2]:
            inside_core = True
    if inside_core or max_steps <= 0:
        counts[phase, k] = 1
        codes[phase, k] = DEFECT if inside_core else STEPS
        return False
    return True


def trace_batch(q, inside, geom, cfg, cores, seeds, starts, dirs, order, tr, counts, codes):
    """Every seed both ways (or one way along ``starts`` where ``dirs != 0``), into
    ``tr[0, k]`` (forward) and ``tr[1, k]`` (backward), with ``counts`` and ``codes``
    (2, N).

    Blocks of seeds, taken in ``order`` (a permutation of the seeds: near seeds
    together, so a block's lanes share cached cells of q), go to the threads; each block
    runs on LANES lanes (:func:`_trace_block`). Every line takes exactly the steps
    :func:`_trace_one` would take.
    """
    per = SEEDS_PER_BLOCK
    blocks = (seeds.shape[0] + per - 1) // per
    parallel_for(
        _trace_blocks, blocks, q, inside, geom, cfg, cores, seeds, starts, dirs, order, tr,
        counts, codes,
    )  # fmt: skip


@njit(cache=True)
def _trace_blocks(
    q, inside, geom, cfg, cores, seeds, starts, dirs, order, tr, counts, codes, b0, b1
):  # pragma: no cover - compiled
    """Blocks b0 to b1 of :func:`trace_batch`."""
    N = seeds.shape[0]
    per = SEEDS_PER_BLOCK
    for b in range(b0, b1):
        _trace_block(
            q, inside, geom, cfg, cores, seeds, starts, dirs, order, tr, counts, codes,
            b * per, min(N, (b + 1) * per),
        )  # fmt: skip


@njit(cache=True)
def _trace_block(
    q, inside, geom, cfg, cores, seeds, starts, dirs, order, tr, counts, codes, s0, s1
):  # pragma: no cover - compiled
    """Seeds order[s0:s1] of :func:`trace_batch` on LANES lanes."""
    x0, x1, y0, y1 = geom[XMIN], geom[XMAX], geom[YMIN], geom[YMAX]
    idx, idy = geom[INV_DX], geom[INV_DY]
    h, max_steps, max_len = cfg[STEP], int(cfg[MAX_STEPS]), cfg[MAX_LENGTH]
    cl_stop, cos_max, rk4 = cfg[CL_STOP], cfg[COS_MAX], cfg[RK4] != 0.0
    n_st = 4 if rk4 else 2
    cap = tr.shape[2]
    loop_tol = 0.75 * h
    nxt = s0
    state = np.zeros(LANES, np.int64)
    li = np.zeros((5, LANES), np.int64)
    lp = np.zeros((LANES, 4))  # x, y, seed x, seed y
    lv = np.zeros((LANES, 3))  # previous direction, length
    w = np.zeros((LANE_ROWS, LANES))
    ew = np.empty((15, LANES))  # the general solver's columns (out-of-plane tensors)
    # new points are staged per lane and copied out in runs: stores straight into
    # the lanes' far-apart line buffers miss the cache and cost a third of the time
    sbuf = np.empty((LANES, STAGED, 2))
    w[EX], w[EY] = x0, y0
    kk = np.zeros((LANES, 4, 2))  # the stages' directions
    running = 0
    lane = (seeds, starts, cores, max_steps, li, lp, lv, tr, counts, codes)
    while True:
        # ends, and lanes taking new traces
        for ln in range(LANES):
            while state[ln] != _RUN:
                if state[ln] == _ENDED:  # a trace ended: start what follows
                    state[ln] = _IDLE
                    k = li[KS, ln]
                    if li[PH, ln] == 0:
                        if dirs[k] == 0 and codes[0, k] != CLOSED:
                            if _begin(*lane, k, 1, ln):
                                state[ln] = _RUN
                                running += 1
                            continue
                        counts[1, k] = 1
                        codes[1, k] = SEED if dirs[k] != 0 else CLOSED
                    continue
                if nxt >= s1:
                    break
                nxt += 1
                if _begin(*lane, order[nxt - 1], 0, ln):
                    state[ln] = _RUN
                    running += 1
                else:
                    state[ln] = _ENDED
        if running == 0:
            break
        # the Runge-Kutta stages, each for all lanes at once
        for s in range(n_st):
            for ln in range(LANES):
                if s == 0:
                    w[EX, ln], w[EY, ln] = lp[ln, 0], lp[ln, 1]
                    w[RX, ln], w[RY, ln] = lv[ln, 0], lv[ln, 1]
                else:
                    w[RX, ln], w[RY, ln] = kk[ln, 0, 0], kk[ln, 0, 1]
            _lanes_direction(q, geom, w, ew, cl_stop)
            for ln in range(LANES):
                if state[ln] != _RUN:
                    continue
                c = DEGENERATE if w[BAD, ln] != 0.0 else 0
                kx, ky = w[KX, ln], w[KY, ln]
                if c == 0 and s < n_st - 1:
                    f = h if (s == n_st - 2) else 0.5 * h
                    ex, ey = lp[ln, 0] + f * kx, lp[ln, 1] + f * ky
                    w[EX, ln], w[EY, ln] = ex, ey
                    if not _inside(inside, ex, ey, x0, x1, y0, y1, idx, idy):
                        c = BOUNDARY
                if c != 0:
                    _flush(tr, li[PH, ln], li[KS, ln], sbuf, ln, li, li[NPTS, ln])
                    codes[li[PH, ln], li[KS, ln]] = c
                    counts[li[PH, ln], li[KS, ln]] = li[NPTS, ln]
                    state[ln] = _ENDED
                    running -= 1
                    continue
                kk[ln, s, 0], kk[ln, s, 1] = kx, ky
        # the steps' ends
        for ln in range(LANES):
            if state[ln] != _RUN:
                continue
            k, p = li[KS, ln], li[PH, ln]
            px, py, vx, vy = lp[ln, 0], lp[ln, 1], lv[ln, 0], lv[ln, 1]
            if rk4:
                dx = (kk[ln, 0, 0] + 2 * kk[ln, 1, 0] + 2 * kk[ln, 2, 0] + kk[ln, 3, 0]) / 6.0
                dy = (kk[ln, 0, 1] + 2 * kk[ln, 1, 1] + 2 * kk[ln, 2, 1] + kk[ln, 3, 1]) / 6.0
            else:
                dx = 0.5 * (kk[ln, 0, 0] + kk[ln, 1, 0])
                dy = 0.5 * (kk[ln, 0, 1] + kk[ln, 1, 1])
            n = li[NPTS, ln]
            c, nx_, ny_, dn = _advance(
                inside, cores, px, py, vx, vy, dx, dy, n, h, cos_max, x0, x1, y0, y1, idx, idy
            )
            stop = c != 0  # (c = 0 is also LENGTH's code)
            if not stop:
                j = n - li[SB0, ln]
                sbuf[ln, j, 0] = nx_
                sbuf[ln, j, 1] = ny_
                n += 1
                if j + 1 == STAGED:
                    _flush(tr, p, k, sbuf, ln, li, n)
                li[NPTS, ln] = n
                li[NSTEP, ln] += 1
                length = lv[ln, 2] + h * dn
                lp[ln, 0], lp[ln, 1] = nx_, ny_
                lv[ln, 0], lv[ln, 1], lv[ln, 2] = dx / dn, dy / dn, length
                # the next step's predictor point: its cell is loaded while the lanes work
                _prefetch_cell(q, nx_ + h * lv[ln, 0], ny_ + h * lv[ln, 1], x0, y0, idx, idy)
                sx, sy = lp[ln, 2], lp[ln, 3]
                if length > 4 * loop_tol and (nx_ - sx) ** 2 + (ny_ - sy) ** 2 < (
                    loop_tol * loop_tol
                ):
                    _flush(tr, p, k, sbuf, ln, li, n)
                    n = _close(tr[p, k], n, sx, sy)
                    li[SB0, ln] = n  # written in place: nothing staged
                    c, stop = CLOSED, True
                elif length >= max_len:
                    c, stop = LENGTH, True
                elif n >= cap or li[NSTEP, ln] >= max_steps:
                    c, stop = STEPS, True
            if stop:
                _flush(tr, p, k, sbuf, ln, li, n)
                codes[p, k] = c
                counts[p, k] = n
                state[ln] = _ENDED
                running -= 1
