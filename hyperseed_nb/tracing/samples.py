"""Compiled kernels of the line-sample hash (see :mod:`hyperseed_nb.tracing.separation`).

Samples are rows of ``si`` (next in cell, cell, line id; int64) and ``sf`` (x, y,
arc coordinate along their line); ``head`` holds each cell's newest sample, ``cnt``
the number of samples and ``hc`` the configuration (slots below).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit

# hash configuration slots (float array ``hc``)
X0, Y0, INV, NCX, NCY, D_TEST, LAG, OWN, SIGN, ENABLED, PUSH_START = range(11)
# near defects d_test shrinks linearly from D_TEST (at NEAR_FAR from a core centre) to
# D_NEAR (at NEAR_CLOSE), so lines converging on a defect reach it (NEAR_FAR = 0: off)
NEAR_CLOSE, NEAR_FAR, D_NEAR = range(11, 14)
HC_SIZE = 14


@njit(cache=True)
def _cell_of(hc, x, y):  # pragma: no cover - compiled
    ncx, ncy = int(hc[NCX]), int(hc[NCY])
    cj = int((x - hc[X0]) * hc[INV])
    ci = int((y - hc[Y0]) * hc[INV])
    cj = min(max(cj, 0), ncx - 1)
    ci = min(max(ci, 0), ncy - 1)
    return ci, cj


@njit(cache=True)
def test_distance(hc, cores, x, y):  # pragma: no cover - compiled
    """The separation a line keeps at (x, y): d_test, smaller near defect cores."""
    d_test = hc[D_TEST]
    far = hc[NEAR_FAR]
    if far <= 0.0 or cores.shape[0] == 0:
        return d_test
    best = far * far
    for c in range(cores.shape[0]):
        d2 = (x - cores[c, 0]) ** 2 + (y - cores[c, 1]) ** 2
        if d2 < best:
            best = d2
    d = math.sqrt(best)
    if d >= far:
        return d_test
    close = hc[NEAR_CLOSE]
    if d <= close:
        return hc[D_NEAR]
    return hc[D_NEAR] + (d_test - hc[D_NEAR]) * (d - close) / (far - close)


@njit(cache=True)
def hash_push(head, si, sf, cnt, hc, x, y, arc, lid):  # pragma: no cover - compiled
    """Add a sample (x, y) of line ``lid`` at arc coordinate ``arc``."""
    k = cnt[0]
    ci, cj = _cell_of(hc, x, y)
    cell = ci * int(hc[NCX]) + cj
    si[k, 0] = head[cell]
    si[k, 1] = cell
    si[k, 2] = lid
    sf[k, 0] = x
    sf[k, 1] = y
    sf[k, 2] = arc
    head[cell] = k
    cnt[0] = k + 1


@njit(cache=True)
def hash_near(head, si, sf, hc, x, y, radius, own, arc, lag):  # pragma: no cover - compiled
    """What lies within ``radius`` of (x, y): (0, 0.0) nothing; (1, 0.0) another line;
    (2, arc of the sample) a sample of line ``own`` more than ``lag`` back along it."""
    ncx, ncy = int(hc[NCX]), int(hc[NCY])
    ci, cj = _cell_of(hc, x, y)
    ring = int(math.ceil(radius * hc[INV]))
    r2 = radius * radius
    found, found_arc = 0, 0.0
    for a in range(max(ci - ring, 0), min(ci + ring + 1, ncy)):
        for b in range(max(cj - ring, 0), min(cj + ring + 1, ncx)):
            k = head[a * ncx + b]
            while k >= 0:
                dx = sf[k, 0] - x
                dy = sf[k, 1] - y
                if dx * dx + dy * dy < r2:
                    if si[k, 2] != own:
                        return 1, 0.0
                    if abs(sf[k, 2] - arc) > lag and found == 0:
                        found, found_arc = 2, sf[k, 2]
                k = si[k, 0]
    return found, found_arc


@njit(cache=True)
def _hash_free(head, si, sf, hc, x, y, radius):  # pragma: no cover - compiled
    code, _ = hash_near(head, si, sf, hc, x, y, radius, np.int64(-1), 0.0, 0.0)
    return code == 0


@njit(cache=True)
def _hash_first_free(head, si, sf, hc, pts, radius, start):  # pragma: no cover - compiled
    """Index of the first of ``pts[start:]`` with no sample within ``radius`` (len(pts)
    when none is): a line's candidate seeds tested in one call."""
    for k in range(start, pts.shape[0]):
        code, _ = hash_near(head, si, sf, hc, pts[k, 0], pts[k, 1], radius, np.int64(-1), 0.0, 0.0)
        if code == 0:
            return k
    return pts.shape[0]


@njit(cache=True)
def _hash_pop(head, si, cnt, keep):  # pragma: no cover - compiled
    """Remove the samples added after the first ``keep`` (newest first)."""
    for k in range(cnt[0] - 1, keep - 1, -1):
        head[si[k, 1]] = si[k, 0]
    cnt[0] = keep
