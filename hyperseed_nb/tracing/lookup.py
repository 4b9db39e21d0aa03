"""Lookups in a 2-D trace field: Q's components interpolated bilinearly, and the
nearest-node inside test (compiled; plain Python without numba).

A field's ``q`` is (ny, nx, 5), the components (xx, xy, yy, xz, yz) node by node, or
(ny, nx, 3) when xz = yz = 0 everywhere. Loops over many points pick
:func:`_bilinear3` or :func:`_bilinear5` once, outside the loop: a choice per lookup
cost the lanes their whole gain from the smaller field (measured).
"""

from __future__ import annotations

import math

from .._numba import njit, prefetch


@njit(cache=True, inline="always")
def _cell(q, px, py, x0, y0, idx, idy):  # pragma: no cover - compiled
    """The cell (i, j) holding (px, py) (the caller checked it is in the rectangle) and
    the bilinear weights of its four nodes."""
    ny, nx = q.shape[0], q.shape[1]
    fx = (px - x0) * idx
    fy = (py - y0) * idy
    j = int(math.floor(fx))
    i = int(math.floor(fy))
    if j >= nx - 1:
        j = nx - 2
    if i >= ny - 1:
        i = ny - 2
    if j < 0:
        j = 0
    if i < 0:
        i = 0
    tx = fx - j
    ty = fy - i
    return i, j, (1 - tx) * (1 - ty), tx * (1 - ty), (1 - tx) * ty, tx * ty


@njit(cache=True, inline="always")
def _mix(q, cell, c):  # pragma: no cover - compiled
    """Component c of q at a :func:`_cell`'s four nodes and weights."""
    i, j, w00, w01, w10, w11 = cell
    return w00 * q[i, j, c] + w01 * q[i, j + 1, c] + w10 * q[i + 1, j, c] + w11 * q[i + 1, j + 1, c]


@njit(cache=True)
def _bilinear3(q, px, py, x0, y0, idx, idy):  # pragma: no cover - compiled
    """:func:`_bilinear` of an in-plane field, q (ny, nx, 3)."""
    c = _cell(q, px, py, x0, y0, idx, idy)
    return _mix(q, c, 0), _mix(q, c, 1), _mix(q, c, 2), 0.0, 0.0


@njit(cache=True)
def _bilinear5(q, px, py, x0, y0, idx, idy):  # pragma: no cover - compiled
    """:func:`_bilinear` of a field with out-of-plane parts, q (ny, nx, 5)."""
    c = _cell(q, px, py, x0, y0, idx, idy)
    return _mix(q, c, 0), _mix(q, c, 1), _mix(q, c, 2), _mix(q, c, 3), _mix(q, c, 4)


@njit(cache=True)
def _bilinear(q, px, py, x0, y0, idx, idy):  # pragma: no cover - compiled
    """The five components (xx, xy, yy, xz, yz) at (px, py), inside the rectangle."""
    if q.shape[2] == 3:
        return _bilinear3(q, px, py, x0, y0, idx, idy)
    return _bilinear5(q, px, py, x0, y0, idx, idy)


@njit(cache=True)
def _prefetch_cell(q, px, py, x0, y0, idx, idy):  # pragma: no cover - compiled
    """Start loading the four nodes of the cell holding (px, py) (a hint: the tracer
    asks one step ahead, and its lookups had waited on memory 40 % of the time)."""
    i, j, _, _, _, _ = _cell(q, px, py, x0, y0, idx, idy)
    prefetch(q, (i, j))
    prefetch(q, (i, j + 1))  # (two nodes may straddle a cache line)
    prefetch(q, (i + 1, j))
    prefetch(q, (i + 1, j + 1))


@njit(cache=True)
def _inside(inside, px, py, x0, x1, y0, y1, idx, idy):  # pragma: no cover - compiled
    """(px, py) is in the rectangle (x0, x1, y0, y1), the package's (xmin, xmax, ymin,
    ymax) order, and its nearest node inside the domain; an empty ``inside`` means every
    node is (:attr:`TraceField.trace_mask`)."""
    if not (px >= x0 and px <= x1 and py >= y0 and py <= y1):
        return False
    if inside.size == 0:
        return True
    j = int(math.floor((px - x0) * idx + 0.5))
    i = int(math.floor((py - y0) * idy + 0.5))
    return inside[i, j]
