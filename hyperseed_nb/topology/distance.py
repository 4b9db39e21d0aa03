"""Distance of every lattice node to the nearest disclination line (an exact EDT)."""

from __future__ import annotations

import math

import numpy as np

from ..field.context import FieldContext
from .disclinations import DisclinationLines


def _dense(lines: DisclinationLines, step: float) -> np.ndarray:
    """Points every ``step`` or closer along the lines (closing segments included)."""
    out = [lines.points]
    for k in range(len(lines)):
        p = lines.line(k)
        if lines.closed[k] and lines.kind[k] == "loop" and len(p) > 2:
            p = np.vstack([p, p[:1]])
        if len(p) < 2:
            continue
        d = np.linalg.norm(np.diff(p, axis=0), axis=1)
        m = np.maximum(1, np.ceil(d / step)).astype(int)
        t = np.concatenate([np.arange(c) / c for c in m])
        a = np.repeat(np.arange(len(d)), m)
        out.append(p[a] + t[:, None] * (p[a + 1] - p[a]))
    return np.vstack(out)


def distance_to_lines(
    lines: DisclinationLines, ctx: FieldContext, *, reach: float | None = None
) -> np.ndarray:
    """(nz, ny, nx) float32: the distance of each node to the nearest line (inf without
    lines), in the field's units. Exact up to ``reach`` (default 10 l_n); beyond it a
    periodic field's nodes may get any value above ``reach`` (its images are padded by
    ``reach`` only, so memory stays near the field's).

    The lines are sampled every half cell and each sample marks its nearest node; the
    Euclidean distance transform of the marks (scipy, exact, anisotropic spacing) is the
    distance to the sampled line within half a cell.
    """
    from scipy import ndimage

    shape = ctx.shape
    if not len(lines):
        return np.full(shape, np.inf, np.float32)
    step = np.array([ctx.dx, ctx.dy, ctx.dz])
    origin = np.array([ctx.x[0], ctx.y[0], ctx.z[0]])
    pts = _dense(lines, 0.5 * ctx.h)
    idx = np.rint((pts - origin) / step).astype(int)[:, ::-1]  # (k, j, i)
    n = np.array(shape)
    if ctx.periodic:
        idx %= n
    else:
        idx = np.clip(idx, 0, n - 1)
    free = np.ones(shape, bool)
    free[idx[:, 0], idx[:, 1], idx[:, 2]] = False
    sampling = (ctx.dz, ctx.dy, ctx.dx)
    if not ctx.periodic:
        return ndimage.distance_transform_edt(free, sampling=sampling).astype(np.float32)
    reach = 10.0 * ctx.l_n if reach is None else float(reach)
    pad = [min(s, int(math.ceil(reach / h)) + 1) for s, h in zip(shape, sampling)]
    wide = np.pad(free, [(p, p) for p in pad], mode="wrap")
    d = ndimage.distance_transform_edt(wide, sampling=sampling)
    return d[tuple(slice(p, p + s) for p, s in zip(pad, shape))].astype(np.float32)
