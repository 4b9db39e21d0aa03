"""Orientation-aware evenly-spaced hyperstreamlines (Jobard & Lefer 1997).

The classic iterative placement, used as the quality reference the topological
method is compared with: new seeds are placed at distance ``d_sep = l_s`` beside
accepted lines, and a line stops when it comes closer than ``d_test = ratio *
d_sep`` to another one. Distances are tested on an occupancy raster of cell
``d_test / 2``. The tracing is the orientation-aware compiled tracer.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .._validation import check_positive
from ..tracing import Hyperstreamlines, LineTracer, Occupancy, TraceField, TraceSettings, assemble


def evenly_spaced(
    field: TraceField,
    spacing: float,
    *,
    settings: TraceSettings | None = None,
    cores: np.ndarray | None = None,
    time: float | None = None,
    test_ratio: float = 0.5,
    min_length: float | None = None,
    max_lines: int = 20000,
) -> Hyperstreamlines:
    """Jobard-Lefer evenly-spaced placement on a prepared field.

    Parameters
    ----------
    field : TraceField
    spacing : float
        d_sep = l_s, the distance between neighbouring lines.
    settings : TraceSettings, optional
        How lines are integrated (step, stops).
    cores : ndarray (K, 3), optional
        (x, y, radius) of defect cores lines stop in.
    time : float, optional
        Stored in the result.
    test_ratio : float
        d_test / d_sep: lines stop when closer than this fraction of l_s to another.
    min_length : float, optional
        Shorter lines are discarded (default l_s).
    max_lines : int
        Stop after this many lines.
    """
    spacing = check_positive(spacing, name="spacing")
    settings = settings or TraceSettings()
    cell = test_ratio * spacing / 2.0
    occ = Occupancy(field, cell)
    r_sep = max(int(math.ceil(0.9 * spacing / cell)) - 1, 1)
    tracer = LineTracer(field, settings, cores=cores, occupancy=occ, test_radius=2)
    min_length = spacing if min_length is None else min_length
    lines: list[np.ndarray] = []
    stops: list[tuple[int, int]] = []
    queue: deque = deque()

    def accept(cand: np.ndarray) -> bool:
        """Trace from cand; keep the line if long enough."""
        new_id = len(lines) + 1
        res = tracer.both_ways(cand, new_id)
        if res is None:
            return False
        new, rb, rf = res
        if len(new) < 2 or np.sum(np.linalg.norm(np.diff(new, axis=0), axis=1)) < min_length:
            return False
        lines.append(new)
        stops.append((rb, rf))
        occ.mark(new, new_id)
        queue.append(len(lines) - 1)
        return True

    # fallback seeds, used whenever the queue runs dry (the first one included): a lattice
    # of pitch l_s, nearest the centre first, so separate regions get lines too
    lattice = _fallback_lattice(field, spacing)
    next_lattice = 0
    while len(lines) < max_lines:
        if not queue:
            while next_lattice < len(lattice):
                cand = lattice[next_lattice]
                next_lattice += 1
                if occ.free(cand, r_sep) and accept(cand):
                    break
            if not queue:
                break
        for cand in _side_candidates(lines[queue.popleft()], spacing):
            if field.inside_points(cand[None])[0] and occ.free(cand, r_sep):
                accept(cand)
    return assemble(field, lines, np.array(stops).reshape(-1, 2), step=settings.step, time=time)


def _fallback_lattice(field: TraceField, spacing: float) -> np.ndarray:
    x0, y0, x1, y1 = field.geom[:4]
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    gx = np.arange(x0 + 0.5 * spacing, x1, spacing)
    gy = np.arange(y0 + 0.5 * spacing, y1, spacing)
    GX, GY = np.meshgrid(gx, gy)
    lattice = np.column_stack([GX.ravel(), GY.ravel()])
    lattice = lattice[field.inside_points(lattice)]
    return lattice[np.argsort((lattice[:, 0] - cx) ** 2 + (lattice[:, 1] - cy) ** 2)]


def _side_candidates(pts: np.ndarray, spacing: float):
    """Points l_s to either side of a line, every l_s/2 of its arc length."""
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    for sc in np.arange(0.0, s[-1] + 1e-12, 0.5 * spacing):
        q = int(np.clip(np.searchsorted(s, sc), 1, len(pts) - 1))
        t = pts[q] - pts[q - 1]
        t /= max(np.linalg.norm(t), 1e-300)
        normal = np.array([-t[1], t[0]])
        base = pts[q - 1] + (sc - s[q - 1]) * t
        for side in (1.0, -1.0):
            yield base + side * spacing * normal
