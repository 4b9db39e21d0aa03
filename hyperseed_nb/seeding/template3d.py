"""The 3-D topological template: rings around the disclination lines, segments joining
nearby lines, and their seeds by the paper's weight w = 1 - |t . n|."""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..field.eigen import eigh3
from ..field.interpolate import sample_q3d

RING_SAMPLES = 96


@dataclass(frozen=True, eq=False)
class Template3D:
    """Seeds of the 3-D template, in priority order (rings first, then segments).

    Attributes
    ----------
    seeds : ndarray (S, 3)
    sign : ndarray (S,)
        +1 / -1: trace one way, along +-n (ring seeds, away from their line); 0: both ways.
    kind : ndarray (S,)
        0 for ring seeds, 1 for segment seeds.
    rings : ndarray (R, 2, 3)
        Centre and unit normal (the line's tangent) of every ring.
    segments : ndarray (E, 2, 3)
        End points of the segments joining nearby lines (trimmed at the rings).
    radius : float
        The ring radius r_v.
    """

    seeds: np.ndarray
    sign: np.ndarray
    kind: np.ndarray
    rings: np.ndarray
    segments: np.ndarray
    radius: float
    settings: Any = None
    context: Any = None

    def __len__(self) -> int:
        return int(self.seeds.shape[0])

    def __repr__(self) -> str:
        return (
            f"Template3D({len(self.rings)} rings, {len(self.segments)} segments, "
            f"{len(self)} seeds, r_v={self.radius:.3g})"
        )


def _weighted(points: np.ndarray, w: np.ndarray, ds: float, spacing: float, closed: bool):
    """Indices into ``points`` of alpha = S'/l_s + 1 seeds at equal increments of int w."""
    cw = np.cumsum(w * ds)
    total = float(cw[-1]) if cw.size else 0.0
    count = int(total / spacing) + 1
    targets = (np.arange(count) + 0.5) * total / count if total > 0 else np.zeros(1)
    idx = np.searchsorted(cw, targets)
    return np.clip(idx, 0, len(points) - 1)


def _director(Q: np.ndarray, ctx, pts: np.ndarray) -> np.ndarray:
    q = sample_q3d(Q, ctx, pts)
    bad = ~np.isfinite(q).all(axis=(1, 2))
    q[bad] = 0.0
    _, vec = eigh3(q)
    n = vec[:, 0, :]
    n[bad] = np.nan
    return n


def build_template3d(
    lines,
    Q: np.ndarray,
    ctx,
    valid: np.ndarray,
    *,
    spacing: float,
    vertex_radius: float,
    edge_ratio: float = 2.0,
    max_gap: float | None = None,
) -> Template3D:
    """Rings of radius ``vertex_radius`` around every line, one every ``spacing`` of arc, in
    the plane normal to the tangent, seeded by w = 1 - |t . n| (t the ring's tangent) and
    traced away from the line; then segments joining the closest points of every two lines
    less than ``max_gap`` apart (default 8 r_v), trimmed at the rings and seeded by the same
    weight at ``edge_ratio * spacing``. ``Q`` (nz, ny, nx, 3, 3) holds no NaN (0 where
    the field is masked)."""
    seeds, signs, kinds, segments = [], [], [], []
    theta = np.linspace(0.0, 2 * np.pi, RING_SAMPLES, endpoint=False)
    r = float(vertex_radius)
    centres, normals = _ring_centres(lines, spacing)
    rings = np.stack([centres, normals], axis=1) if len(centres) else np.zeros((0, 2, 3))
    if len(centres):
        # every ring at once: one interpolation and one eigen-solve for all ring points
        e1 = np.cross(normals, [0.0, 0.0, 1.0])
        flat = np.linalg.norm(e1, axis=1) < 1e-6
        e1[flat] = np.cross(normals[flat], [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
        e2 = np.cross(normals, e1)
        c, s_ = np.cos(theta)[None, :, None], np.sin(theta)[None, :, None]
        radial = c * e1[:, None, :] + s_ * e2[:, None, :]  # (R, T, 3)
        tang = -s_ * e1[:, None, :] + c * e2[:, None, :]
        ring_pts = centres[:, None, :] + r * radial
        flat_pts = ring_pts.reshape(-1, 3)
        n = _director(Q, ctx, flat_pts).reshape(ring_pts.shape)
        ok = np.isfinite(n).all(axis=2) & _inside(flat_pts, ctx, valid).reshape(n.shape[:2])
        w = np.where(ok, 1.0 - np.abs(np.einsum("rtk,rtk->rt", np.nan_to_num(n), tang)), 0.0)
        cw = np.cumsum(w, axis=1) * r * (theta[1] - theta[0])
        total = cw[:, -1]
        count = (total / spacing).astype(int) + 1
        # every ring's seeds at once (a loop over thousands of rings took 0.1 s): seed k
        # of ring i sits at the first sample whose cumulative weight reaches its target
        rows = np.flatnonzero(ok.any(axis=1))
        per = count[rows]
        ring = np.repeat(rows, per)
        k = np.arange(ring.size) - np.repeat(np.cumsum(per) - per, per)
        targets = (k + 0.5) * total[ring] / count[ring]
        pick = np.minimum((cw[ring] < targets[:, None]).sum(axis=1), RING_SAMPLES - 1)
        keep = ok[ring, pick]
        ring, pick = ring[keep], pick[keep]
        along = np.einsum("ij,ij->i", n[ring, pick], radial[ring, pick])
        seeds.append(ring_pts[ring, pick])
        signs.append(np.where(np.abs(along) > 0.3, np.sign(along), 0).astype(np.int64))
        kinds.append(np.zeros(len(pick), np.int64))
    # segments between lines, at their closest approach
    gap = 8.0 * r if max_gap is None else float(max_gap)
    for d, pa, pb in _closest_approaches(lines):
        if not 2 * r < d < gap:
            continue
        u = (pb - pa) / d
        a, b = pa + r * u, pb - r * u
        segments.append((a, b))
        L = float(np.linalg.norm(b - a))
        ss = np.linspace(0.0, L, max(8, int(L / (0.1 * spacing)) + 1))
        pts = a + ss[:, None] * u
        n = _director(Q, ctx, pts)
        ok = np.isfinite(n).all(axis=1) & _inside(pts, ctx, valid)
        w = np.where(ok, 1.0 - np.abs(np.nan_to_num(n) @ u), 0.0)
        pick = _weighted(pts, w, ss[1] - ss[0], edge_ratio * spacing, False)
        pick = pick[ok[pick]]
        seeds.append(pts[pick])
        signs.append(np.zeros(len(pick), np.int64))
        kinds.append(np.ones(len(pick), np.int64))
    cat = lambda v, shape: np.concatenate(v) if v else np.zeros(shape)  # noqa: E731
    return Template3D(
        cat(seeds, (0, 3)),
        cat(signs, (0,)).astype(np.int64),
        cat(kinds, (0,)).astype(np.int64),
        rings,
        np.array([np.stack(x) for x in segments]).reshape(-1, 2, 3),
        r,
    )


# per set of lines, the closest approach of every two: it depends on neither the spacing
# nor the ring radius (measured: 0.3 s of each 3-D spacing change on 16 lines)
_APPROACHES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _closest_approaches(lines) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(distance, point on line i, point on line j) for every two lines i < j at their
    closest approach (between their polyline points), computed once per lines object."""
    from scipy.spatial import cKDTree

    hit = _APPROACHES.get(lines)
    if hit is None:
        trees = [cKDTree(lines.line(k)) for k in range(len(lines))]
        hit = []
        for i in range(len(lines)):
            for j in range(i + 1, len(lines)):
                d, idx = trees[j].query(lines.line(i))
                m = int(np.argmin(d))
                hit.append((float(d[m]), lines.line(i)[m], lines.line(j)[idx[m]]))
        _APPROACHES[lines] = hit
    return hit


def _ring_centres(lines, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres and unit normals (the line's tangent) of rings every ``spacing`` of arc."""
    centres, normals = [], []
    for k in range(len(lines)):
        a, b = lines.offsets[k], lines.offsets[k + 1]
        p, t = lines.points[a:b], lines.tangent[a:b]
        if len(p) < 2:
            continue
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        count = max(1, int(round(arc[-1] / spacing)))
        at = (np.arange(count) + 0.5) * arc[-1] / count
        i = np.minimum(np.searchsorted(arc, at), len(p) - 1)
        centres.append(p[i])
        normals.append(t[i])
    if not centres:
        return np.zeros((0, 3)), np.zeros((0, 3))
    return np.concatenate(centres), np.concatenate(normals)


def _inside(pts: np.ndarray, ctx, valid: np.ndarray) -> np.ndarray:
    """Points whose nearest node is valid (wrapping periodic fields)."""
    u = np.rint((pts - [ctx.x[0], ctx.y[0], ctx.z[0]]) / [ctx.dx, ctx.dy, ctx.dz]).astype(int)
    u = u[:, ::-1]
    n = np.array(ctx.shape)
    if ctx.periodic:
        u %= n
        inside = np.ones(len(pts), bool)
    else:
        inside = np.all((u >= 0) & (u < n), axis=1)
        u = np.clip(u, 0, n - 1)
    return inside & valid[u[:, 0], u[:, 1], u[:, 2]]
