"""A linked-list voxel hash of line samples for the 3-D separated placement (numba).

A hash is one tuple ``(hg, head, nxt, pos, owner, arcs)``: ``hg`` packs the grid of
cells as a lattice (:data:`~.layout.LATTICE3`: origin, inverse cell size, period, cells
per axis, periodic flag), ``head`` the newest sample of every cell, ``nxt`` the next
sample of the same cell, and ``pos``, ``owner`` (line id) and ``arcs`` (signed arc
length from the seed) every sample's data.
Cells are about d_test wide, so the tracer's query (radius d_test, every step) looks at
the 27 cells around a point, each holding few samples.
"""

from __future__ import annotations

import math

from .._numba import njit
from .layout import COUNT, INV_SPACING, LATTICE3, ORIGIN, PERIOD, PERIODIC


@njit(cache=True, inline="always")
def _hcell(p0, p1, p2, hg):  # pragma: no cover - compiled
    """Linear index of the hash cell of p."""
    lin = 0
    for a, p in enumerate((p0, p1, p2)):
        n = int(hg[COUNT + a])
        c = int(math.floor((p - hg[ORIGIN + a]) * hg[INV_SPACING + a]))
        if hg[PERIODIC] > 0:
            c %= n
        else:
            c = min(max(c, 0), n - 1)
        lin = lin * n + c if a else c
    return lin


@njit(cache=True, inline="always")
def _push(h, p0, p1, p2, line, arc, hs):  # pragma: no cover - compiled
    """Insert sample number h (the caller keeps the count); returns h + 1 or -1 when full."""
    hg, head, nxt, pos, owner, arcs = hs
    if h >= pos.shape[0]:
        return -1
    c = _hcell(p0, p1, p2, hg)
    pos[h, 0], pos[h, 1], pos[h, 2] = p0, p1, p2
    owner[h] = line
    arcs[h] = arc
    nxt[h] = head[c]
    head[c] = h
    return h + 1


@njit(cache=True)
def _pop_line(h, hs, line):  # pragma: no cover - compiled
    """Remove the newest samples while they belong to ``line``; returns the new count."""
    hg, head, nxt, pos, owner, _arcs = hs
    while h > 0 and owner[h - 1] == line:
        h -= 1
        c = _hcell(pos[h, 0], pos[h, 1], pos[h, 2], hg)
        head[c] = nxt[h]
    return h


@njit(cache=True, inline="always")
def _wrap(v, n, periodic):  # pragma: no cover - compiled
    """Cell index v along an axis of n cells: wrapped, or -1 outside a bounded box."""
    if periodic:
        return v % n
    return v if 0 <= v < n else -1


@njit(cache=True, inline="always")
def _near(p0, p1, p2, radius, line, arc, lag, hs):  # pragma: no cover - compiled
    """Is a sample of another line (or of this one, more than ``lag`` of arc away)
    within ``radius`` of p? Looks at the cells within ``radius`` (the 27 around p when the
    cells are ``radius`` wide: the tracer's d_test; the seeds' d_sep reaches two)."""
    hg, head, nxt, pos, owner, arcs = hs
    periodic = hg[PERIODIC] > 0
    r2 = radius * radius
    nx, ny, nz = int(hg[COUNT]), int(hg[COUNT + 1]), int(hg[COUNT + 2])
    cx = int(math.floor((p0 - hg[ORIGIN]) * hg[INV_SPACING]))
    cy = int(math.floor((p1 - hg[ORIGIN + 1]) * hg[INV_SPACING + 1]))
    cz = int(math.floor((p2 - hg[ORIGIN + 2]) * hg[INV_SPACING + 2]))
    rx = int(math.ceil(radius * hg[INV_SPACING] - 1e-9))
    ry = int(math.ceil(radius * hg[INV_SPACING + 1] - 1e-9))
    rz = int(math.ceil(radius * hg[INV_SPACING + 2] - 1e-9))
    # (cells are numbered x-major, as in _hcell)
    for dx in range(-rx, rx + 1):
        vx = _wrap(cx + dx, nx, periodic)
        if vx < 0:
            continue
        for dy in range(-ry, ry + 1):
            vy = _wrap(cy + dy, ny, periodic)
            if vy < 0:
                continue
            row = (vx * ny + vy) * nz
            for dz in range(-rz, rz + 1):
                vz = _wrap(cz + dz, nz, periodic)
                if vz < 0:
                    continue
                s = head[row + vz]
                while s >= 0:
                    if owner[s] != line or abs(arcs[s] - arc) > lag:
                        d0 = pos[s, 0] - p0
                        d1 = pos[s, 1] - p1
                        d2 = pos[s, 2] - p2
                        if periodic:
                            d0 -= hg[PERIOD] * round(d0 / hg[PERIOD])
                            d1 -= hg[PERIOD + 1] * round(d1 / hg[PERIOD + 1])
                            d2 -= hg[PERIOD + 2] * round(d2 / hg[PERIOD + 2])
                        if d0 * d0 + d1 * d1 + d2 * d2 < r2:
                            return True
                    s = nxt[s]
    return False


def new_hash(origin, period, cell: float, periodic: bool, capacity: int):
    """An empty hash over the box ``origin + [0, period)`` with cells at least ``cell`` wide
    (periodic: they tile the period) for ``capacity`` samples."""
    import numpy as np

    dims = np.maximum(1, np.floor(np.asarray(period) / cell)).astype(np.int64)
    hg = LATTICE3.pack(
        origin=origin, inv_spacing=dims / period, period=period, count=dims, periodic=periodic
    )
    return (
        hg,
        np.full(int(np.prod(dims)), -1, np.int64),
        np.empty(capacity, np.int64),
        np.empty((capacity, 3)),
        np.empty(capacity, np.int64),
        np.empty(capacity),
    )
