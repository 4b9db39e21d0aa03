"""The tracer's public interface: batches of seeds, single lines for placements, CSR assembly.

Placement strategies that trace while they place (the evenly-spaced method, the
fill) use :class:`~hyperseed_nb.tracing.separation.SeparatedTracer`; everything
else traces seed arrays with :func:`trace_arrays`. Nothing here knows about defects or seeding:
defect cores come in as ``(K, 3)`` disks ``(x, y, radius)``.
"""

from __future__ import annotations

import numpy as np

from .._numba import SCRATCH_KEEP, pooled, scratch
from ..field.eigen import eigh3
from .field import TraceField
from .kernels import frames_kernel, join
from .lanes import trace_batch
from .layout import MAX_STEPS
from .result import Hyperstreamlines
from .settings import TraceSettings

BUFFER_BYTES = SCRATCH_KEEP  # the trace buffers of one chunk of seeds (reused)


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
    lam, n, m, l = (pooled((P, 3)) for _ in range(4))
    frames_kernel(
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
    buf = int(cfg[MAX_STEPS]) + 2
    # seeds in chunks, so the trace buffers never pass BUFFER_BYTES whatever N is
    chunk = max(1, BUFFER_BYTES // (32 * buf))
    parts, kept_all, rb_all, rf_all = [], [], [], []
    for c0 in range(0, N, chunk):
        sl = slice(c0, min(c0 + chunk, N))
        pts_c, kept_c, rb_c, rf_c = _trace_chunk(
            field, cfg, _disks(cores), seeds[sl], starts[sl], dirs[sl], buf
        )
        parts.append(pts_c)
        kept_all.append(kept_c + c0)
        rb_all.append(rb_c)
        rf_all.append(rf_c)
    if parts:
        counts = np.concatenate([np.diff(o) for _, o in parts])
        pts = parts[0][0] if len(parts) == 1 else np.vstack([p for p, _ in parts])
        kept, rb, rf = (np.concatenate(a) for a in (kept_all, rb_all, rf_all))
    else:
        counts, pts = np.zeros(0, np.int64), np.zeros((0, 3))
        kept = rb = rf = np.zeros(0, np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    lam, n, m, l = frames(field, pts, offsets)
    return Hyperstreamlines(pts, offsets, lam, n, m, l, kept, rb, rf, float(st.step), time)


def locality_order(points: np.ndarray, lo, span, bits: int = 10) -> np.ndarray:
    """A permutation of points (N, d) that puts near points together: their Z-order
    (Morton) codes on a 2^bits grid over the box ``lo`` to ``lo + span``.

    Lines traced side by side from near seeds read the same cells of the field, so
    the batch tracers take seeds in this order (2-D: 1.1-1.2x faster on random seeds).
    """
    d = points.shape[1]
    side = 1 << bits
    with np.errstate(invalid="ignore", divide="ignore"):
        u = (points - np.asarray(lo)) / np.maximum(np.asarray(span, float), 1e-300) * side
        g = np.clip(np.nan_to_num(u), 0, side - 1).astype(np.int64)
    code = np.zeros(len(points), np.int64)
    for b in range(bits):
        for a in range(d):
            code |= ((g[:, a] >> b) & 1) << (d * b + a)
    return np.argsort(code, kind="stable")


def _trace_chunk(field, cfg, cores, seeds, starts, dirs, buf):
    """Trace one chunk of seeds: (points, offsets) of its lines, the kept seed indices
    and the stop codes at both ends."""
    N = seeds.shape[0]
    n_pts = np.zeros((2, N), np.int64)
    codes = np.zeros((2, N), np.int64)
    x0, x1, y0, y1 = field.bounds
    with scratch((2, N, buf, 2)) as tr:  # forward and backward traces
        trace_batch(
            field.q, field.trace_mask, field.geom, cfg, cores, np.ascontiguousarray(seeds),
            np.ascontiguousarray(starts), np.ascontiguousarray(dirs),
            locality_order(seeds, (x0, y0), (x1 - x0, y1 - y0)), tr,
            n_pts, codes,
        )  # fmt: skip
        (nf, nb), (rf, rb), (fwd, bwd) = n_pts, codes, tr
        # lines of a single point (seeds in a core or a degenerate spot) are dropped
        kept = np.nonzero((nf + nb - 1) >= 2)[0]
        counts = (nf + nb - 1)[kept]
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        pts = pooled((int(offsets[-1]), 3))
        # join: reversed backward part (without its seed point) + forward part, z = 0
        join(fwd, bwd, nf, nb, kept, offsets, pts)
    return (pts, offsets), kept, rb[kept], rf[kept]
