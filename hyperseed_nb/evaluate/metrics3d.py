"""Placement measures of 3-D hyperstreamlines over a region (the 2-D measures, in 3-D).

=====================  ======================================================
measure                meaning (better)
=====================  ======================================================
``coverage``           fraction of the region's volume within l_s of a line (higher)
``coverage_half``      fraction within l_s / 2 (higher)
``clutter``            fraction of line length closer than l_s / 4 to another line (lower)
``spacing_cv``         coefficient of variation of the distance to the nearest other line
``mean_spacing``       its mean (near l_s is the target)
``lines_in_cores``     lines coming within l_n of a disclination line (0)
``interior_ends``      line ends away from the region's boundary and from the
                       disclination cores: early terminations (lower)
``alignment_error``    length-weighted mean of 1 - abs(t . n) (lower)
``reversals``          consecutive segments pointing backwards (0)
``lines``, ``total_length``
=====================  ======================================================
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import check_positive
from ..field.context import snapshot
from ..field.eigen import eigh3
from ..field.interpolate import sample_q3d
from ..seeding.region3d import Region
from .metrics import _clutter, _spacing, nearest_other_line, resample, reversals


def measure3d(
    lines: Any, pipeline: Any, k: int, spacing: float, region: Region | None = None
) -> dict[str, float]:
    """The measures of 3-D ``lines`` of snapshot ``k`` over ``region`` at spacing l_s."""
    from scipy.spatial import cKDTree

    spacing = check_positive(spacing, name="spacing")
    ctx = pipeline.ctx
    region = region or Region()
    dist = pipeline.line_distance(k, region.reach(ctx) if region.kind == "near-lines" else None)
    Q = snapshot(pipeline.ds, k)  # (the nodes with a value)
    inside = ctx.inside & np.isfinite(Q).all(axis=(-1, -2))
    mask = inside & region.mask(ctx, dist)
    pts, off = lines.points, lines.offsets
    out: dict[str, float] = {"lines": float(len(lines))}
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1) if len(pts) > 1 else np.zeros(0)
    line = np.repeat(np.arange(off.size - 1), np.diff(off))
    within = line[1:] == line[:-1] if len(pts) > 1 else np.zeros(0, bool)
    out["total_length"] = float(seg[within].sum())
    Z, Y, X = np.meshgrid(ctx.z, ctx.y, ctx.x, indexing="ij")
    nodes = np.column_stack([X[mask], Y[mask], Z[mask]])
    s, lid, w = resample(pts, off, spacing / 10, dims=3)
    if len(s) and len(nodes):
        d, _ = cKDTree(s).query(nodes, distance_upper_bound=spacing, workers=-1)
        out["coverage"] = float(np.mean(np.isfinite(d)))
        out["coverage_half"] = float(np.mean(d < 0.5 * spacing))
    else:
        out["coverage"] = out["coverage_half"] = 0.0
    near = nearest_other_line(s, lid)
    out["clutter"] = _clutter(near, w, 0.25 * spacing)
    out["mean_spacing"], out["spacing_cv"] = _spacing(near, w)
    # lines within l_n of a disclination line (trilinear distance at the points)
    dl = _sample(dist, ctx, pts) if len(pts) else np.zeros(0)
    out["lines_in_cores"] = float(np.unique(line[dl < ctx.l_n]).size)
    out["interior_ends"] = float(_interior_ends(pts, off, mask, ctx, dl, spacing, pipeline))
    if within.any():
        mid = 0.5 * (pts[1:] + pts[:-1])[within]
        t = np.diff(pts, axis=0)[within]
        length = np.linalg.norm(t, axis=1)
        q = sample_q3d(pipeline.finite_q(k), ctx, mid)
        ok = np.isfinite(q).all(axis=(1, 2))
        _, vec = eigh3(np.where(ok[:, None, None], q, 0.0))
        err = 1.0 - np.abs(
            np.einsum("ij,ij->i", t / np.maximum(length, 1e-300)[:, None], vec[:, 0])
        )
        out["alignment_error"] = float(np.sum((err * length)[ok]) / max(length[ok].sum(), 1e-300))
    else:
        out["alignment_error"] = 0.0
    out["reversals"] = float(reversals(pts, off))
    return out


def _sample(grid: np.ndarray, ctx, pts: np.ndarray) -> np.ndarray:
    from scipy import ndimage

    u = np.stack(
        [
            (pts[:, 2] - ctx.z[0]) / ctx.dz,
            (pts[:, 1] - ctx.y[0]) / ctx.dy,
            (pts[:, 0] - ctx.x[0]) / ctx.dx,
        ]
    )
    mode = "grid-wrap" if ctx.periodic else "nearest"
    g = np.where(np.isfinite(grid), grid, 1e30).astype(float)
    return ndimage.map_coordinates(g, u, order=1, mode=mode)


def _interior_ends(pts, off, mask, ctx, dl, spacing, pipeline) -> int:
    """Ends farther than l_s / 2 from the region's boundary and from the line cores
    (r_core + l_s / 2); closed loops have none."""
    from scipy import ndimage

    ends = []
    for k in range(off.size - 1):
        a, b = off[k], off[k + 1]
        if b - a < 2 or np.linalg.norm(pts[b - 1] - pts[a]) < 1e-9:
            continue
        ends += [a, b - 1]
    if not ends:
        return 0
    ends = np.asarray(ends)
    edge = ndimage.distance_transform_edt(
        np.pad(mask, 1, constant_values=False), sampling=(ctx.dz, ctx.dy, ctx.dx)
    )[1:-1, 1:-1, 1:-1]
    margin = 0.5 * spacing
    free = _sample(edge, ctx, pts[ends]) > margin
    free &= dl[ends] > pipeline.r_core() + margin
    return int(np.sum(free))
