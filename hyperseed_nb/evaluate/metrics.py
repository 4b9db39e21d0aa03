"""Numbers for the quality of a hyperstreamline placement at a target spacing l_s.

The paper argues qualitatively that topological seeding is "uncluttered",
"avoids defects" and is "approximately optimal"; these measures make the claims
checkable. Every function takes plain arrays: ``points`` (P, 2 or 3) and CSR
``offsets`` (L + 1,) as in :class:`~hyperseed_nb.tracing.Hyperstreamlines`.
Distances between lines are measured between samples taken every ``l_s / 10``
of arc length (so they are exact to ``l_s / 20``).

=====================  ======================================================
measure                meaning (better)
=====================  ======================================================
``coverage``           fraction of the domain within l_s of a line (higher)
``coverage_half``      fraction of the domain within l_s / 2 of a line (higher:
                       1 when no gap between lines is wider than l_s)
``clutter``            fraction of line length closer than l_s / 4 to another
                       line (lower)
``spacing_cv``         coefficient of variation of the distance from a line
                       point to the nearest other line (lower: more even)
``mean_spacing``       mean of that distance (near l_s is the target)
``lines_in_cores``     lines entering a defect core (lower)
``interior_ends``      line ends away from the boundary and from every defect:
                       early terminations (lower)
``alignment_error``    length-weighted mean of 1 - abs(t . n) (lower)
``reversals``          consecutive segments pointing backwards (0)
``lines``              number of lines
``total_length``       summed arc length
=====================  ======================================================
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._numba import HAVE_NUMBA, njit, parallel_for
from .._validation import check_positive
from ..errors import ParameterError
from ..field.eigen import eigh3
from .nearest import covered_fraction_2d, nearest_other_2d

METRICS = (
    "lines",
    "total_length",
    "coverage",
    "coverage_half",
    "clutter",
    "spacing_cv",
    "mean_spacing",
    "lines_in_cores",
    "interior_ends",
    "alignment_error",
    "reversals",
)


def _csr(points: Any, offsets: Any, dims: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Checked points (their first ``dims`` coordinates) and offsets."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ParameterError(f"points must have shape (P, 2) or (P, 3); got {pts.shape}.")
    if not np.isfinite(pts).all():
        bad = int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])
        raise ParameterError(f"points must be finite; point {bad} is {pts[bad].tolist()}.")
    off = np.asarray(offsets, dtype=np.int64).reshape(-1)
    if off.size < 1 or off[0] != 0 or off[-1] != len(pts) or np.any(np.diff(off) < 0):
        raise ParameterError(
            f"offsets must rise from 0 to len(points) = {len(pts)}; got "
            f"{off[:3].tolist()}...{off[-2:].tolist()} ({off.size} values)."
        )
    return pts[:, :dims], off


def line_lengths(points: Any, offsets: Any) -> np.ndarray:
    """Arc length of every line."""
    pts, off = _csr(points, offsets)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cs = np.concatenate([[0.0], np.cumsum(seg)])
    if off.size == 1:
        return np.zeros(0)
    ends = np.maximum(off[1:] - 1, off[:-1])
    return np.where(off[1:] > off[:-1], cs[np.minimum(ends, len(cs) - 1)] - cs[off[:-1]], 0.0)


def resample(
    points: Any, offsets: Any, step: float, *, dims: int = 2
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples every ``step`` (at most) of arc length along each line (the first ``dims``
    coordinates: 2 for the 2-D measures, 3 in volume).

    Returns
    -------
    samples : (M, dims)
        The sample points.
    line : (M,) int
        The line of each sample.
    weight : (M,)
        Arc length each sample stands for (they sum to each line's length).
    """
    pts, off = _csr(points, offsets, dims)
    step = check_positive(step, name="step")
    empty = np.zeros((0, pts.shape[1])), np.zeros(0, np.int64), np.zeros(0)
    if len(pts) < 2:
        return empty
    # one cumulative arc length over all lines (segments across line breaks count 0), so
    # every sample is located by one searchsorted instead of a loop over lines
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    breaks = off[1:-1]
    seg[breaks[(breaks > 0) & (breaks < len(pts))] - 1] = 0.0
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    top = len(pts) - 1  # (empty lines at the end point past the last point)
    first, last = np.minimum(off[:-1], top), np.clip(off[1:] - 1, off[:-1], top)
    total = arc[last] - arc[first]
    live = (np.diff(off) >= 2) & (total > 0)
    k = np.flatnonzero(live)
    if k.size == 0:
        return empty
    n = np.maximum(np.ceil(total[k] / step).astype(np.int64), 1)
    if HAVE_NUMBA:  # the same numbers, without six arrays of every sample's size
        start = np.concatenate([[0], np.cumsum(n)])
        samples = np.empty((int(start[-1]), pts.shape[1]))
        lid = np.empty(int(start[-1]), np.int64)
        per = np.empty(int(start[-1]))
        parallel_for(
            _resample_lines, n.size, np.ascontiguousarray(pts), arc, first[k], last[k],
            total[k], n, start, k.astype(np.int64), samples, lid, per, grain=64,
        )  # fmt: skip
        return samples, lid, per
    lid = np.repeat(k, n)
    i = np.arange(lid.size) - np.repeat(np.cumsum(n) - n, n)
    per = np.repeat(total[k] / n, n)
    u = arc[first[lid]] + (i + 0.5) * per  # sample centres
    j = np.clip(np.searchsorted(arc, u, side="right") - 1, first[lid], last[lid] - 1)
    ds = arc[j + 1] - arc[j]
    frac = np.divide(u - arc[j], ds, out=np.zeros_like(u), where=ds > 0)
    samples = pts[j] + frac[:, None] * (pts[j + 1] - pts[j])
    return samples, lid, per


@njit(cache=True)
def _resample_lines(
    pts, arc, first, last, total, n, start, lines, samples, lid, per, i0, i1
):  # pragma: no cover - compiled
    """:func:`resample`'s samples line by line: the sample centres walk the arc length
    forward, so each finds its segment where the last one stopped (the numpy path's
    searchsorted gives the same segment, and the same arithmetic the same numbers)."""
    d = pts.shape[1]
    for q in range(i0, i1):
        a, b, m = first[q], last[q], n[q]
        w = total[q] / m
        j = a
        for i in range(m):
            r = start[q] + i
            u = arc[a] + (i + 0.5) * w
            while j < b - 1 and arc[j + 1] <= u:
                j += 1
            ds = arc[j + 1] - arc[j]
            frac = (u - arc[j]) / ds if ds > 0 else 0.0
            for c in range(d):
                samples[r, c] = pts[j, c] + frac * (pts[j + 1, c] - pts[j, c])
            lid[r] = lines[q]
            per[r] = w


def nearest_other_line(samples: np.ndarray, line: np.ndarray, tree: Any = None) -> np.ndarray:
    """Distance from every sample to the nearest sample of another line (inf if none);
    ``tree``: a ``cKDTree`` of the samples, when the caller has one (3-D samples; 2-D
    ones take the compiled grid search of :mod:`~hyperseed_nb.evaluate.nearest`)."""
    from scipy.spatial import cKDTree

    if HAVE_NUMBA and samples.ndim == 2 and samples.shape[1] == 2:
        return nearest_other_2d(samples, line)
    M = len(samples)
    d_out = np.full(M, np.inf)
    if M == 0 or np.unique(line).size < 2:
        return d_out
    tree = cKDTree(samples) if tree is None else tree
    todo = np.arange(M)
    # samples l_s/10 apart on lines about l_s apart: some 20 of a sample's neighbours
    # are its own line's, so a first query of 8 settled 1 % of them (measured); 24
    # settles most, and the answer does not depend on it
    k = 24
    while todo.size:
        kk = min(k, M)
        d, j = tree.query(samples[todo], k=kk, workers=-1)
        other = line[j] != line[todo, None]
        hit = other.any(axis=1)
        first = np.argmax(other, axis=1)
        d_out[todo[hit]] = d[hit, first[hit]]
        todo = todo[~hit]
        if kk == M:
            break
        k *= 4
    return d_out


def coverage(points: Any, offsets: Any, domain_points: Any, spacing: float) -> float:
    """Fraction of ``domain_points`` (a sampling of the domain) within ``spacing`` of a line."""
    spacing = check_positive(spacing, name="spacing")
    dom = np.asarray(domain_points, dtype=float).reshape(-1, 2)
    if len(dom) == 0:
        raise ParameterError("domain_points is empty: give points that sample the domain.")
    s, _, _ = resample(points, offsets, spacing / 10)
    return covered_fraction_2d(s, dom, spacing)


def clutter(points: Any, offsets: Any, spacing: float, fraction: float = 0.25) -> float:
    """Fraction of line length closer than ``fraction * spacing`` to another line."""
    spacing = check_positive(spacing, name="spacing")
    s, lid, w = resample(points, offsets, spacing / 10)
    return _clutter(nearest_other_line(s, lid), w, fraction * spacing)


def _clutter(d: np.ndarray, w: np.ndarray, threshold: float) -> float:
    return float(np.sum(w[d < threshold]) / np.sum(w)) if w.sum() > 0 else 0.0


def spacing_stats(points: Any, offsets: Any, spacing: float) -> tuple[float, float]:
    """(mean, coefficient of variation) of the distance to the nearest other line.

    Both are NaN with fewer than two lines.
    """
    spacing = check_positive(spacing, name="spacing")
    s, lid, w = resample(points, offsets, spacing / 10)
    return _spacing(nearest_other_line(s, lid), w)


def _spacing(d: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    ok = np.isfinite(d)
    if not ok.any():
        return float("nan"), float("nan")
    d, w = d[ok], w[ok]
    mean = float(np.average(d, weights=w))
    std = float(np.sqrt(np.average((d - mean) ** 2, weights=w)))
    return mean, std / mean if mean > 0 else float("nan")


def lines_in_cores(points: Any, offsets: Any, cores: Any) -> int:
    """Lines with a point inside a core; ``cores`` rows are (x, y, radius)."""
    pts, off = _csr(points, offsets)
    from scipy.spatial import cKDTree

    c = np.asarray(cores, dtype=float).reshape(-1, 3)
    if len(c) == 0 or len(pts) == 0:
        return 0
    # the ball query is inclusive; a point exactly on a core's rim is not inside it
    hits = cKDTree(pts).query_ball_point(c[:, :2], np.nextafter(c[:, 2], 0.0))
    inside = np.unique(np.concatenate([np.asarray(h, np.int64) for h in hits]))
    line = np.repeat(np.arange(off.size - 1), np.diff(off))
    return int(np.unique(line[inside]).size)


def interior_ends(
    points: Any,
    offsets: Any,
    boundary_distance: Any,
    *,
    margin: float,
    defects: Any = None,
    defect_radius: float = 0.0,
) -> int:
    """Line ends farther than ``margin`` from the boundary and from every defect
    (closed loops, whose last point is their first, have none).

    Parameters
    ----------
    boundary_distance : callable
        (N, 2) points -> (N,) distance to the domain boundary.
    margin : float
        How close to the boundary an end may stop and still count as "at" it.
    defects : (K, 2) array, optional
        Defect positions; ends within ``defect_radius + margin`` are at a defect.
    """
    pts, off = _csr(points, offsets)
    margin = check_positive(margin, name="margin")
    nonempty = np.flatnonzero(np.diff(off) > 1)
    # a closed loop (last point back on the first) has no ends
    gap = np.linalg.norm(pts[off[nonempty + 1] - 1] - pts[off[nonempty]], axis=1)
    nonempty = nonempty[gap > 1e-9 * margin]
    if nonempty.size == 0:
        return 0
    ends = np.vstack([pts[off[nonempty]], pts[off[nonempty + 1] - 1]])
    free = np.asarray(boundary_distance(ends), dtype=float) > margin
    dp = np.asarray(defects if defects is not None else np.zeros((0, 2)), float).reshape(-1, 2)
    if len(dp):
        dd = np.min(np.linalg.norm(ends[:, None, :] - dp[None], axis=2), axis=1)
        free &= dd > defect_radius + margin
    return int(np.sum(free))


def alignment_error(points: Any, offsets: Any, directors: Any) -> float:
    """Length-weighted mean of ``1 - |t.n|`` over the segments.

    ``directors`` holds the director at every segment's midpoint: (S, 2 or 3)
    for the ``S = P - L`` segments in line order (see :func:`segment_midpoints`).
    """
    pts, off = _csr(points, offsets)
    seg, length = _segments(pts, off)
    n = np.asarray(directors, dtype=float)
    if n.shape[0] != len(seg):
        raise ParameterError(
            f"directors must have one row per segment ({len(seg)}); got {n.shape[0]}."
        )
    if len(seg) == 0:
        return 0.0
    nn = n[:, :2] / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    t = seg / np.maximum(length[:, None], 1e-300)
    err = 1.0 - np.abs(np.sum(t * nn, axis=1))
    return float(np.sum(err * length) / max(np.sum(length), 1e-300))


def _within(off: np.ndarray) -> np.ndarray:
    """(P - 1,) True where points i and i + 1 belong to the same line."""
    line = np.repeat(np.arange(off.size - 1), np.diff(off))
    return line[1:] == line[:-1]


def _segments(pts: np.ndarray, off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.diff(pts, axis=0)[_within(off)] if len(pts) > 1 else np.zeros((0, 2))
    return d, np.linalg.norm(d, axis=1)


def segment_midpoints(points: Any, offsets: Any) -> np.ndarray:
    """Midpoints (S, 2) of the segments, in the order :func:`alignment_error` expects."""
    pts, off = _csr(points, offsets)
    if len(pts) < 2:
        return np.zeros((0, 2))
    return (0.5 * (pts[1:] + pts[:-1]))[_within(off)]


def reversals(points: Any, offsets: Any) -> int:
    """Consecutive segment pairs of a line with a negative dot product (zigzags), in 2-D
    or 3-D."""
    pts, off = _csr(points, offsets, 3)
    if len(pts) < 3:
        return 0
    # all lines at once: the segments inside lines, without the zero-length ones, and
    # the pairs of consecutive ones on the same line
    inside = _within(off)
    d = np.diff(pts, axis=0)
    line = np.searchsorted(off, np.arange(len(d)), side="right") - 1
    keep = inside & (np.linalg.norm(d, axis=1) > 0)
    d, line = d[keep], line[keep]
    pair = line[1:] == line[:-1]
    return int(np.sum(np.einsum("ij,ij->i", d[1:], d[:-1])[pair] < 0))


# ------------------------------------------------------------------ from a field


def boundary_distance_of(x: np.ndarray, y: np.ndarray, mask: np.ndarray | None):
    """A function: points -> distance to the domain boundary (mask edge or rectangle)."""
    from scipy import ndimage

    x, y = np.asarray(x, float), np.asarray(y, float)
    h = float(min(x[1] - x[0], y[1] - y[0]))
    x0, x1, y0, y1 = x[0], x[-1], y[0], y[-1]
    dist = None
    if mask is not None and not np.all(mask):
        dist = ndimage.distance_transform_edt(np.pad(mask, 1, constant_values=False))[1:-1, 1:-1]
        dist = dist * h

    def f(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, float).reshape(-1, 2)
        rect = np.minimum.reduce([p[:, 0] - x0, x1 - p[:, 0], p[:, 1] - y0, y1 - p[:, 1]])
        if dist is None:
            return rect
        j = np.clip(np.rint((p[:, 0] - x0) / (x[1] - x[0])).astype(int), 0, len(x) - 1)
        i = np.clip(np.rint((p[:, 1] - y0) / (y[1] - y[0])).astype(int), 0, len(y) - 1)
        return np.minimum(rect, dist[i, j])

    return f


def measure(lines: Any, pipeline: Any, k: int, spacing: float) -> dict[str, float]:
    """The measures of :data:`METRICS` of lines traced on snapshot ``k`` of a 2-D field's
    stages (:class:`~hyperseed_nb.pipeline.PlanarStages`), with their cached defects and
    interpolation, at the target spacing l_s.

    A defect core is a disk of radius ``max(core_radius, l_n)``, where lines stop. A line
    end is "at a defect" within the core, the template circle (``2.5 l_n``) and ``l_s / 2``
    of a defect, and "at the boundary" within ``l_s / 2`` of it; all other ends are
    interior terminations.
    """

    spacing = check_positive(spacing, name="spacing")
    pipe = pipeline
    ctx = pipe.ctx
    d = pipe.defects(k)
    cores = pipe.cores(k)
    pts, off = np.asarray(lines.points), np.asarray(lines.offsets)
    x, y, mask = ctx.x, ctx.y, ctx.inside
    stride = max(1, int(spacing / (4 * ctx.h)))
    X, Y = np.meshgrid(x[::stride], y[::stride])
    dom = np.column_stack([X[mask[::stride, ::stride]], Y[mask[::stride, ::stride]]])
    samples, lid, w = resample(pts, off, spacing / 10)
    near = nearest_other_line(samples, lid)
    mean_sp, cv = _spacing(near, w)
    mid = segment_midpoints(pts, off)
    if len(mid):
        _, vec = eigh3(pipe.trace_field(k).tensor(mid))
        n = vec[:, 0, :]
    else:
        n = np.zeros((0, 3))
    core_r = 0.0 if cores is None else float(np.max(cores[:, 2]))
    return {
        "lines": int(off.size - 1),
        "total_length": float(np.sum(line_lengths(pts, off))),
        "coverage": covered_fraction_2d(samples, dom, spacing),
        "coverage_half": coverage(pts, off, dom, spacing / 2),  # (its own, finer samples)
        "clutter": _clutter(near, w, 0.25 * spacing),
        "spacing_cv": cv,
        "mean_spacing": mean_sp,
        "lines_in_cores": lines_in_cores(
            pts, off, cores if cores is not None else np.zeros((0, 3))
        ),
        "interior_ends": interior_ends(
            pts,
            off,
            boundary_distance_of(x, y, mask),
            margin=spacing / 2,
            defects=d.positions if len(d) else None,
            defect_radius=core_r + ctx.default_vertex_radius,
        ),
        "alignment_error": alignment_error(pts, off, n),
        "reversals": reversals(pts, off),
    }


def __getattr__(name: str) -> Any:
    if name == "placement_metrics":
        raise AttributeError(
            "hs.metrics.placement_metrics moved: the lines know their spacing now. Use "
            "ds.hyperseed.metrics(lines), or hs.pipeline.placement_metrics(lines, ds)."
        )
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
