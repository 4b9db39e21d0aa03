"""Compiled grid searches for the 2-D placement measures, with a k-d tree's answers.

:func:`nearest_other_2d`: the distance from every line sample to the nearest sample
of another line. A k-nearest-neighbour query has to step over a sample's own line
first, and how far depends on the placement: on well-separated lines some 20
neighbours are the sample's own, on a cluttered one (the uniform baseline: 3,661
lines, 1.5 M samples on the many-defect square) the other lines are next to it. A
grid of cells about four sample steps wide (smaller where the samples crowd),
searched ring by ring out from each sample's cell until no unsearched cell can hold
anything closer, finds the exact nearest other-line sample either way.

:func:`covered_fraction_2d`: the fraction of domain points with a sample strictly
closer than a radius (the coverage measures), from the 3x3 cells of a radius-wide
grid around each point.
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import HAVE_NUMBA, njit, parallel_for


def nearest_other_2d(samples: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance from every sample (M, 2) to the nearest sample of another line (inf when
    there is none), exactly."""
    M = len(samples)
    out = np.full(M, np.inf)
    if M == 0 or np.unique(line).size < 2:
        return out
    pts = np.ascontiguousarray(samples[:, :2], dtype=float)
    line = np.ascontiguousarray(line, dtype=np.int64)
    same = line[1:] == line[:-1]
    steps = np.hypot(*np.diff(pts, axis=0)[same].T)
    steps = steps[steps > 0]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    extent = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-300))
    # cells about four sample steps wide (a ring or two reaches the next line), but
    # holding some 16 samples on average where the lines crowd (then the nearest other
    # line is close, and a ring of small cells is enough)
    area = float(max(hi[0] - lo[0], 1e-300) * max(hi[1] - lo[1], 1e-300))
    cell = 4.0 * float(np.median(steps)) if steps.size else extent
    cell = max(min(cell, math.sqrt(16.0 * area / M)), extent / max(1.0, 2.0 * math.sqrt(M)))
    cell = max(cell, 1e-300)
    ncx = int((hi[0] - lo[0]) / cell) + 1
    ncy = int((hi[1] - lo[1]) / cell) + 1
    cx = np.minimum(((pts[:, 0] - lo[0]) / cell).astype(np.int64), ncx - 1)
    cy = np.minimum(((pts[:, 1] - lo[1]) / cell).astype(np.int64), ncy - 1)
    key = cy * ncx + cx
    order = np.argsort(key, kind="stable")
    start = np.searchsorted(key[order], np.arange(ncx * ncy + 1))
    parallel_for(_search, len(pts), pts, line, cx, cy, order, start, ncx, ncy, cell, out, grain=256)
    return out


@njit(cache=True)
def _search(pts, line, cx, cy, order, start, ncx, ncy, cell, out, i0, i1):  # pragma: no cover
    for i in range(i0, i1):
        out[i] = _one(pts, line, cx[i], cy[i], i, order, start, ncx, ncy, cell)


@njit(cache=True)
def _one(pts, line, ci, cj, i, order, start, ncx, ncy, cell):  # pragma: no cover
    """Sample i's nearest other-line distance: rings of cells (ring r: Chebyshev
    distance r from its cell) until every cell left is farther than the best found."""
    px, py, own = pts[i, 0], pts[i, 1], line[i]
    best = np.inf
    rmax = max(ncx, ncy)
    for r in range(rmax + 1):
        for dj in range(-r, r + 1):
            y = cj + dj
            if y < 0 or y >= ncy:
                continue
            edge = dj == -r or dj == r
            step = 1 if edge else 2 * r
            for x in range(ci - r, ci + r + 1, max(step, 1)):
                if x < 0 or x >= ncx:
                    continue
                c = y * ncx + x
                for t in range(start[c], start[c + 1]):
                    s = order[t]
                    if line[s] != own:
                        dx = pts[s, 0] - px
                        dy = pts[s, 1] - py
                        d2 = dx * dx + dy * dy
                        if d2 < best:
                            best = d2
        # everything beyond ring r is at least r cells away (less a margin for the
        # rounding of the cell indices)
        reach = r * cell * (1.0 - 1e-9)
        if best <= reach * reach:
            break
    return math.sqrt(best)


def covered_fraction_2d(samples: np.ndarray, points: np.ndarray, radius: float) -> float:
    """Fraction of ``points`` (N, 2) with a sample (M, 2) closer than ``radius`` (strictly,
    as a k-d tree's ``distance_upper_bound``): a grid of cells ``radius`` wide, so a
    point's neighbours all lie in its own cell and the eight around it."""
    pts = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    s = np.ascontiguousarray(samples, dtype=float).reshape(-1, 2)
    if len(pts) == 0 or len(s) == 0:
        return 0.0
    if not HAVE_NUMBA:  # (the grid search as plain Python would be far slower)
        from scipy.spatial import cKDTree

        d, _ = cKDTree(s).query(pts, distance_upper_bound=radius)
        return float(np.mean(np.isfinite(d)))
    lo = s.min(axis=0)
    # a hair wider than the radius: the cell indices of a sample and a point less than
    # a radius apart then differ by at most one, whatever the divisions round to
    cell = float(radius) * (1.0 + 1e-6)
    ncx = int((s[:, 0].max() - lo[0]) / cell) + 1
    ncy = int((s[:, 1].max() - lo[1]) / cell) + 1
    cx = np.minimum(((s[:, 0] - lo[0]) / cell).astype(np.int64), ncx - 1)
    cy = np.minimum(((s[:, 1] - lo[1]) / cell).astype(np.int64), ncy - 1)
    key = cy * ncx + cx
    order = np.argsort(key, kind="stable")
    start = np.searchsorted(key[order], np.arange(ncx * ncy + 1))
    hit = np.zeros(len(pts), np.bool_)
    r2 = float(radius) * float(radius)
    parallel_for(_within, len(pts), s, order, start, lo, cell, ncx, ncy, r2, pts, hit, grain=256)
    return float(np.mean(hit))


@njit(cache=True)
def _within(s, order, start, lo, cell, ncx, ncy, r2, pts, hit, i0, i1):  # pragma: no cover
    for i in range(i0, i1):
        px, py = pts[i, 0], pts[i, 1]
        fx = (px - lo[0]) / cell
        fy = (py - lo[1]) / cell
        if fx < -1.0 or fy < -1.0 or fx >= ncx + 1.0 or fy >= ncy + 1.0:
            continue  # more than a cell outside the samples' box: nothing within reach
        ci, cj = int(math.floor(fx)), int(math.floor(fy))
        found = False
        for y in range(max(cj - 1, 0), min(cj + 2, ncy)):
            for x in range(max(ci - 1, 0), min(ci + 2, ncx)):
                c = y * ncx + x
                for t in range(start[c], start[c + 1]):
                    k = order[t]
                    dx = s[k, 0] - px
                    dy = s[k, 1] - py
                    if dx * dx + dy * dy < r2:
                        found = True
                        break
                if found:
                    break
            if found:
                break
        hit[i] = found
