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

from ._validation import check_positive
from .eigen import eigh3
from .tracing import Hyperstreamlines, TraceField, _frames, _trace_one


def _mark(occ, pts, geom, line_id, c):
    """Write line_id into the raster cells crossed by the polyline."""
    ox0, oy0, inv = geom
    if len(pts) > 1:
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        sub = np.maximum(np.ceil(seg / (0.5 * c)).astype(int), 1)
        t = np.concatenate([np.linspace(0, 1, s, endpoint=False) for s in sub] + [[1.0]])
        base = np.concatenate([np.repeat(np.arange(len(seg)), sub), [len(seg) - 1]])
        P = pts[base] + t[:, None] * (pts[np.minimum(base + 1, len(pts) - 1)] - pts[base])
    else:
        P = pts
    i = np.clip(((P[:, 1] - oy0) * inv).astype(int), 0, occ.shape[0] - 1)
    j = np.clip(((P[:, 0] - ox0) * inv).astype(int), 0, occ.shape[1] - 1)
    occ[i, j] = line_id


def _free(occ, p, geom, radius):
    ox0, oy0, inv = geom
    i = int((p[1] - oy0) * inv)
    j = int((p[0] - ox0) * inv)
    a0, a1 = max(i - radius, 0), min(i + radius + 1, occ.shape[0])
    b0, b1 = max(j - radius, 0), min(j + radius + 1, occ.shape[1])
    return not occ[a0:a1, b0:b1].any()


def evenly_spaced(
    field: TraceField,
    spacing: float,
    *,
    test_ratio: float = 0.5,
    step: float = 0.5,
    max_length: float | None = None,
    integrator: str = "rk2",
    cl_stop: float = 0.3,
    max_angle: float = 45.0,
    min_length: float | None = None,
    max_lines: int = 20000,
    cores: np.ndarray | None = None,
    time: float | None = None,
) -> Hyperstreamlines:
    """Jobard-Lefer evenly-spaced placement on a prepared field.

    Parameters
    ----------
    spacing : float
        d_sep = l_s, the distance between neighbouring lines.
    test_ratio : float
        d_test / d_sep: lines stop when closer than this fraction of l_s to another.
    min_length : float, optional
        Shorter lines are discarded (default l_s).
    cores : ndarray (K, 3), optional
        (x, y, radius) of defect cores lines stop in (see :func:`tracing.core_stops`).
    """
    spacing = check_positive(spacing, name="spacing")
    x0, y0, x1, y1 = field.geom[:4]
    d_test = test_ratio * spacing
    c = d_test / 2.0
    shape = (int(math.ceil((y1 - y0) / c)) + 1, int(math.ceil((x1 - x0) / c)) + 1)
    occ = np.zeros(shape, dtype=np.int32)
    geom = np.array([x0, y0, 1.0 / c])
    r_test = 2
    r_sep = max(int(math.ceil(0.9 * spacing / c)) - 1, 1)
    hlen = step * field.h
    diag = float(np.hypot(x1 - x0, y1 - y0))
    max_length = max_length or diag
    max_steps = int(math.ceil(max_length / hlen)) + 1
    min_length = spacing if min_length is None else min_length
    cos_max = math.cos(math.radians(max_angle))
    cl_abs = cl_stop * field.cl_bulk
    cores = np.zeros((0, 3)) if cores is None else np.ascontiguousarray(cores, dtype=float)
    buf_f = np.empty((max_steps + 2, 2))
    buf_b = np.empty((max_steps + 2, 2))
    rk4 = integrator == "rk4"

    def trace(p, line_id):
        _, vec = eigh3(field.tensor(p[None]))
        v = vec[0, 0, :2]
        nv = np.linalg.norm(v)
        if nv < 0.1:
            return None
        v = v / nv

        def one_way(vx, vy, buf):
            return _trace_one(
                field.q,
                field.inside,
                field.geom,
                p[0],
                p[1],
                vx,
                vy,
                hlen,
                max_steps,
                max_length,
                cl_abs,
                cos_max,
                cores,
                rk4,
                buf,
                occ,
                geom,
                line_id,
                r_test,
            )

        nf, rf = one_way(v[0], v[1], buf_f)
        nb, rb = one_way(-v[0], -v[1], buf_b) if rf != 6 else (1, 6)
        pts = np.vstack([buf_b[1:nb][::-1], buf_f[:nf]])
        return pts, rb, rf

    lines, stops = [], []

    def accept(cand):
        """Trace from cand; keep the line if long enough. Returns True if kept."""
        new_id = len(lines) + 1
        res = trace(cand, new_id)
        if res is None:
            return False
        new, rb, rf = res
        if len(new) < 2 or np.sum(np.linalg.norm(np.diff(new, axis=0), axis=1)) < min_length:
            return False
        lines.append(new)
        stops.append((rb, rf))
        _mark(occ, new, geom, new_id, c)
        queue.append(len(lines) - 1)
        return True

    # fallback seeds, used whenever the queue runs dry (the first one included): a lattice
    # of pitch l_s, nearest the centre first, so separate regions get lines too
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    gx = np.arange(x0 + 0.5 * spacing, x1, spacing)
    gy = np.arange(y0 + 0.5 * spacing, y1, spacing)
    GX, GY = np.meshgrid(gx, gy)
    lattice = np.column_stack([GX.ravel(), GY.ravel()])
    lattice = lattice[field.inside_points(lattice)]
    lattice = lattice[np.argsort((lattice[:, 0] - cx) ** 2 + (lattice[:, 1] - cy) ** 2)]
    next_lattice = 0
    queue: deque = deque()
    while len(lines) < max_lines:
        if not queue:
            while next_lattice < len(lattice):
                cand = lattice[next_lattice]
                next_lattice += 1
                if _free(occ, cand, geom, r_sep) and accept(cand):
                    break
            if not queue:
                break
        k = queue.popleft()
        pts = lines[k]
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        for sc in np.arange(0.0, s[-1] + 1e-12, 0.5 * spacing):
            q = int(np.clip(np.searchsorted(s, sc), 1, len(pts) - 1))
            t = pts[q] - pts[q - 1]
            t /= max(np.linalg.norm(t), 1e-300)
            normal = np.array([-t[1], t[0]])
            base = pts[q - 1] + (sc - s[q - 1]) * t
            for side in (1.0, -1.0):
                cand = base + side * spacing * normal
                if field.inside_points(cand[None])[0] and _free(occ, cand, geom, r_sep):
                    accept(cand)
    counts = np.array([len(p) for p in lines], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    pts3 = np.zeros((int(offsets[-1]), 3))
    if lines:
        pts3[:, :2] = np.vstack(lines)
    lam, n, m, l = _frames(field, pts3, offsets) if len(pts3) else (np.zeros((0, 3)),) * 4
    st = np.array(stops, dtype=np.int64).reshape(-1, 2)
    return Hyperstreamlines(
        pts3, offsets, lam, n, m, l, np.arange(len(lines)), st[:, 0], st[:, 1], float(step), time
    )
