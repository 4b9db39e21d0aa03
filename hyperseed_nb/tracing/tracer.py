"""The tracer's public interface: batches of seeds, single lines for placements, CSR assembly.

Placement strategies that trace while they place (the evenly-spaced method, the
fill) use :class:`LineTracer` and :class:`Occupancy`; everything else traces seed
arrays with :func:`trace_arrays`. Nothing here knows about defects or seeding:
defect cores come in as ``(K, 3)`` disks ``(x, y, radius)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..field.eigen import eigh3
from .field import TraceField
from .kernels import _frames_kernel, _join, _trace_batch, _trace_one
from .result import Hyperstreamlines
from .settings import StopReason, TraceSettings


def settings_from(settings: TraceSettings | None, options: dict) -> TraceSettings:
    """``settings``, or TraceSettings built (and validated) from keyword options."""
    if settings is not None and options:
        raise TypeError(f"give settings= or trace options, not both; got {sorted(options)}.")
    if settings is not None:
        return settings
    unknown = set(options) - set(TraceSettings.fields())
    if unknown:
        raise TypeError(
            f"unknown trace option(s) {sorted(unknown)}; valid: {list(TraceSettings.fields())}."
        )
    return TraceSettings(**options)


def _disks(cores: np.ndarray | None) -> np.ndarray:
    return np.zeros((0, 3)) if cores is None else np.ascontiguousarray(cores, dtype=float)


def frames(field: TraceField, points: np.ndarray, offsets: np.ndarray):
    """Eigen-data along lines: eigenvalues of D, n along the travel direction, m
    continuous along each line, l = n x m (each (P, 3))."""
    P = len(points)
    if not P:
        return (np.zeros((0, 3)),) * 4
    lam, n, m, l = (np.empty((P, 3)) for _ in range(4))
    _frames_kernel(
        field.q,
        field.geom,
        np.ascontiguousarray(points),
        np.asarray(offsets, np.int64),
        lam,
        n,
        m,
        l,
    )
    return lam, n, m, l


def assemble(
    field: TraceField,
    polylines: list[np.ndarray],
    stops: np.ndarray,
    *,
    seed: np.ndarray | None = None,
    step: float = 0.5,
    time: float | None = None,
) -> Hyperstreamlines:
    """Hyperstreamlines from a list of (n_k, 2) polylines and their (L, 2) stop codes
    (start, end); the eigen-data come from ``field``."""
    counts = np.array([len(p) for p in polylines], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    pts = np.zeros((int(offsets[-1]), 3))
    if polylines:
        pts[:, :2] = np.vstack(polylines)
    lam, n, m, l = frames(field, pts, offsets)
    st = np.asarray(stops, dtype=np.int64).reshape(-1, 2)
    seed = np.arange(len(polylines)) if seed is None else np.asarray(seed)
    return Hyperstreamlines(pts, offsets, lam, n, m, l, seed, st[:, 0], st[:, 1], step, time)


def trace_arrays(
    field: TraceField,
    seeds: np.ndarray,
    starts: np.ndarray | None = None,
    directions: np.ndarray | None = None,
    *,
    settings: TraceSettings | None = None,
    cores: np.ndarray | None = None,
    time: float | None = None,
    **options,
) -> Hyperstreamlines:
    """Trace lines from seed points on a prepared :class:`TraceField`.

    Parameters
    ----------
    field : TraceField
    seeds : ndarray (N, 2)
    starts : ndarray (N, 2), optional
        Initial direction per seed (default: n at the seed).
    directions : ndarray (N,), optional
        1: along ``starts`` only; 0: both ways (default).
    settings : TraceSettings, optional
        Or its fields as keyword options (``step``, ``max_length``, ``integrator``,
        ``cl_stop``, ``max_angle``, ``max_steps``).
    cores : ndarray (K, 3), optional
        (x, y, radius) of defect cores to stop in.
    time : float, optional
        Stored in the result.
    """
    st = settings_from(settings, options)
    cfg = st.kernel_config(field.h, field.diagonal, field.cl_bulk)
    seeds = np.ascontiguousarray(np.asarray(seeds, float).reshape(-1, 2))
    N = seeds.shape[0]
    if starts is None:
        starts = eigh3(field.tensor(seeds))[1][:, 0, :2]
    starts = np.ascontiguousarray(np.asarray(starts, float).reshape(-1, 2))
    dirs = np.zeros(N, np.int64) if directions is None else np.asarray(directions, np.int64)
    buf = int(cfg[1]) + 2
    fwd = np.empty((N, buf, 2))
    bwd = np.empty((N, buf, 2))
    nf, nb, rf, rb = (np.zeros(N, np.int64) for _ in range(4))
    if N:
        _trace_batch(
            field.q, field.inside, field.geom, cfg, _disks(cores), seeds, starts, dirs,
            fwd, bwd, nf, nb, rf, rb,
        )  # fmt: skip
    # lines of a single point (seeds in a core or a degenerate spot) are dropped
    kept = np.nonzero((nf + nb - 1) >= 2)[0]
    counts = (nf + nb - 1)[kept]
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    pts = np.zeros((int(offsets[-1]), 3))
    # join: reversed backward part (without its seed point) + forward part
    _join(fwd, bwd, nf, nb, kept, offsets, pts)
    lam, n, m, l = frames(field, pts, offsets)
    return Hyperstreamlines(
        pts, offsets, lam, n, m, l, kept, rb[kept], rf[kept], float(st.step), time
    )


class Occupancy:
    """A raster of line ids (cell ``cell``) over the field's rectangle: which line
    passes where, for separation-based placement. 0 is free."""

    def __init__(self, field: TraceField, cell: float) -> None:
        x0, y0, x1, y1 = field.geom[:4]
        self.cell = float(cell)
        self.inv = 1.0 / self.cell
        shape = (int(math.ceil((y1 - y0) / cell)) + 1, int(math.ceil((x1 - x0) / cell)) + 1)
        self.ids = np.zeros(shape, dtype=np.int32)
        self.origin = (float(x0), float(y0))

    def config(self, own: int, radius: int) -> np.ndarray:
        """The kernel's view: stop next to (within ``radius`` cells of) a cell held by a
        line other than ``own``."""
        return np.array([self.origin[0], self.origin[1], self.inv, own, radius], float)

    def mark(self, pts: np.ndarray, line_id: int) -> None:
        """Write ``line_id`` into the cells the polyline crosses."""
        c = self.cell
        if len(pts) > 1:
            seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
            sub = np.maximum(np.ceil(seg / (0.5 * c)).astype(int), 1)
            t = np.concatenate([np.linspace(0, 1, s, endpoint=False) for s in sub] + [[1.0]])
            base = np.concatenate([np.repeat(np.arange(len(seg)), sub), [len(seg) - 1]])
            P = pts[base] + t[:, None] * (pts[np.minimum(base + 1, len(pts) - 1)] - pts[base])
        else:
            P = pts
        i = np.clip(((P[:, 1] - self.origin[1]) * self.inv).astype(int), 0, self.ids.shape[0] - 1)
        j = np.clip(((P[:, 0] - self.origin[0]) * self.inv).astype(int), 0, self.ids.shape[1] - 1)
        self.ids[i, j] = line_id

    def free(self, p: np.ndarray, radius: int) -> bool:
        """No line within ``radius`` cells of point ``p``."""
        i = int((p[1] - self.origin[1]) * self.inv)
        j = int((p[0] - self.origin[0]) * self.inv)
        a0, a1 = max(i - radius, 0), min(i + radius + 1, self.ids.shape[0])
        b0, b1 = max(j - radius, 0), min(j + radius + 1, self.ids.shape[1])
        return not self.ids[a0:a1, b0:b1].any()


class LineTracer:
    """Traces one line at a time through both directions of a seed, stopping next to
    the lines of an :class:`Occupancy` (for placements that trace while they place)."""

    def __init__(
        self,
        field: TraceField,
        settings: TraceSettings,
        *,
        cores: np.ndarray | None = None,
        occupancy: Occupancy | None = None,
        test_radius: int = 2,
    ) -> None:
        self.field = field
        self.settings = settings
        self.cfg = settings.kernel_config(field.h, field.diagonal, field.cl_bulk)
        self.cores = _disks(cores)
        self.occupancy = occupancy
        self.test_radius = int(test_radius)
        n = int(self.cfg[1]) + 2
        self._fwd = np.empty((n, 2))
        self._bwd = np.empty((n, 2))

    def _one_way(self, p: np.ndarray, v: np.ndarray, own: int, buf: np.ndarray):
        f = self.field
        occ = self.occupancy
        ids = occ.ids if occ is not None else np.zeros((1, 1), np.int32)
        occ_cfg = occ.config(own, self.test_radius) if occ is not None else np.zeros(5)
        return _trace_one(
            f.q, f.inside, f.geom, self.cfg, self.cores, ids, occ_cfg, p[0], p[1], v[0], v[1], buf
        )

    def both_ways(self, p: np.ndarray, line_id: int):
        """``(points (n, 2), stop at start, stop at end)`` of the line through ``p``
        (traced along n and -n), or None where n has no in-plane direction."""
        v = eigh3(self.field.tensor(np.asarray(p, float)[None]))[1][0, 0, :2]
        nv = np.linalg.norm(v)
        if nv < 0.1:
            return None
        v = v / nv
        nf, rf = self._one_way(p, v, line_id, self._fwd)
        if rf != StopReason.LOOP:
            nb, rb = self._one_way(p, -v, line_id, self._bwd)
        else:
            nb, rb = 1, int(StopReason.LOOP)
        pts = np.vstack([self._bwd[1:nb][::-1], self._fwd[:nf]])
        return pts, rb, rf
