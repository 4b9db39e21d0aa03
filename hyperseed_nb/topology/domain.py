"""The domain of a field: inside tests and boundary curves (rectangle or mask contour)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..field.context import FieldContext, inside_points


@dataclass(frozen=True)
class Domain:
    """Rectangle ``bounds`` = (xmin, xmax, ymin, ymax), optionally restricted by a mask."""

    x: np.ndarray
    y: np.ndarray
    mask: np.ndarray | None = None
    periodic: bool = False

    @classmethod
    def from_context(cls, ctx: FieldContext) -> Domain:
        """The domain of a field."""
        return cls(ctx.x, ctx.y, ctx.mask, ctx.periodic)

    @classmethod
    def from_dataset(cls, ds: xr.Dataset) -> Domain:
        """The domain of a validated field (through its :class:`FieldContext`)."""
        return cls.from_context(FieldContext.from_dataset(ds))

    def __repr__(self) -> str:
        frac = "" if self.mask is None else f", inside {self.mask.mean():.0%}"
        return f"Domain({self.x.size}x{self.y.size}{frac}, periodic={self.periodic})"

    @property
    def h(self) -> float:
        return float(min(self.x[1] - self.x[0], self.y[1] - self.y[0]))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1])

    def inside(self, points: np.ndarray) -> np.ndarray:
        """Boolean (N,): the points lie in the rectangle and, with a mask, in a masked cell.

        A point belongs to the cell of its nearest grid node (the tracer's rule).
        """
        return inside_points(points, self.x, self.y, self.mask)

    def boundary_curves(self) -> list[tuple[np.ndarray, bool]]:
        """Boundary polylines ``(points (m, 2), closed)``.

        Without a mask: the four sides of the rectangle (open). With a mask: the
        contours of the mask, smoothed (Gaussian, one cell) and set half a cell to
        one cell inside it, so that points on them are inside the domain.
        """
        from scipy import ndimage

        x0, x1, y0, y1 = self.bounds
        if self.mask is None:
            c = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
            return [(np.array([c[k], c[(k + 1) % 4]], dtype=float), False) for k in range(4)]
        inner = ndimage.binary_erosion(self.mask, border_value=0)
        if not inner.any():
            inner = self.mask
        F = ndimage.gaussian_filter(inner.astype(float), 1.0, mode="constant")
        out = []
        for line, closed in contour(F, 0.5):
            pts = np.column_stack(
                [
                    x0 + line[:, 1] * (x1 - x0) / (self.x.size - 1),
                    y0 + line[:, 0] * (y1 - y0) / (self.y.size - 1),
                ]
            )
            if pts.shape[0] >= 4:
                out.append((_smooth_resample(pts, closed, 1.5 * self.h), closed))
        return out


def _smooth_resample(pts: np.ndarray, closed: bool, spacing: float) -> np.ndarray:
    """Remove the marching-squares jitter: a 5-point moving average, then even spacing."""
    from scipy import ndimage

    k = 5
    if pts.shape[0] > 2 * k:
        mode = "wrap" if closed else "nearest"
        pts = ndimage.uniform_filter1d(pts, k, axis=0, mode=mode)
    ring = np.vstack([pts, pts[:1]]) if closed else pts
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ring, axis=0), axis=1))])
    n = max(int(np.ceil(s[-1] / spacing)), 4)
    t = np.linspace(0.0, s[-1], n, endpoint=not closed)
    return np.column_stack([np.interp(t, s, ring[:, 0]), np.interp(t, s, ring[:, 1])])


def contour(F: np.ndarray, level: float) -> list[tuple[np.ndarray, bool]]:
    """Marching squares: polylines (in fractional (row, col) indices) where F == level.

    Returns a list of ``(points (m, 2), closed)``; closed polylines do not repeat
    their first point. Saddle cells are resolved by the cell-centre average.
    """
    G = np.asarray(F, dtype=float) - level
    ny, nx = G.shape
    above = G > 0
    # edge points: horizontal edge (i, j)-(i, j+1) and vertical edge (i, j)-(i+1, j)
    segs: list[tuple[tuple, tuple]] = []
    a = above[:-1, :-1]
    b = above[:-1, 1:]
    c = above[1:, 1:]
    d = above[1:, :-1]
    case = a * 1 + b * 2 + c * 4 + d * 8
    ii, jj = np.nonzero((case > 0) & (case < 15))
    # edges of cell (i, j): bottom (h,i,j), right (v,i,j+1), top (h,i+1,j), left (v,i,j)
    table = {
        1: [("L", "B")],
        2: [("B", "R")],
        3: [("L", "R")],
        4: [("R", "T")],
        6: [("B", "T")],
        7: [("L", "T")],
        8: [("T", "L")],
        9: [("T", "B")],
        11: [("T", "R")],
        12: [("R", "L")],
        13: [("R", "B")],
        14: [("B", "L")],
    }
    for i, j in zip(ii.tolist(), jj.tolist()):
        k = int(case[i, j])
        edge = {"B": ("h", i, j), "R": ("v", i, j + 1), "T": ("h", i + 1, j), "L": ("v", i, j)}
        if k in (5, 10):
            centre = 0.25 * (G[i, j] + G[i, j + 1] + G[i + 1, j + 1] + G[i + 1, j])
            if (centre > 0) == (k == 5):
                pairs = [("L", "T"), ("R", "B")] if k == 5 else [("B", "L"), ("T", "R")]
            else:
                pairs = [("L", "B"), ("R", "T")] if k == 5 else [("B", "R"), ("T", "L")]
        else:
            pairs = table[k]
        for p, q in pairs:
            segs.append((edge[p], edge[q]))

    def point(e):
        kind, i, j = e
        if kind == "h":
            g0, g1 = G[i, j], G[i, j + 1]
            t = g0 / (g0 - g1)
            return (i, j + t)
        g0, g1 = G[i, j], G[i + 1, j]
        t = g0 / (g0 - g1)
        return (i + t, j)

    nxt: dict = {}
    prv: dict = {}
    for s, e in segs:
        nxt[s] = e
        prv[e] = s
    used: set = set()
    lines = []
    for start in list(nxt):
        if start in used:
            continue
        # walk back to the beginning of an open chain
        s = start
        while s in prv and prv[s] not in used and prv[s] != start:
            s = prv[s]
        chain = [s]
        used.add(s)
        cur = s
        closed = False
        while cur in nxt:
            cur = nxt[cur]
            if cur == s:
                closed = True
                break
            if cur in used:
                break
            chain.append(cur)
            used.add(cur)
        lines.append((np.array([point(e) for e in chain], dtype=float), closed))
    return lines
