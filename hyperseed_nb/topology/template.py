"""The topological template: Delaunay graph of the defects, circles, edges, boundary.

Step 1 of Fu & Abukhdeir: the defects are the vertices of an undirected graph
whose edges come from a Delaunay triangulation; the template curves are circles
of radius ``vertex_radius`` around the vertices and the graph edges between the
circles. Without defects the domain boundary is the template.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import check_positive
from ..errors import ParameterError
from .defects import Defects
from .domain import Domain

KINDS = ("circle", "edge", "boundary")
_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)


@dataclass(frozen=True, eq=False)
class Curve:
    """A template curve with a cubic-spline parametrisation by arc length.

    Attributes
    ----------
    points : ndarray (m, 2)
        The polyline the spline interpolates (closed curves do not repeat the start).
    kind : {"circle", "edge", "boundary"}
    defects : tuple of int
        The defect(s) (vertex indices) the curve belongs to.
    closed : bool
    """

    points: np.ndarray
    kind: str
    defects: tuple[int, ...] = ()
    closed: bool = False
    _spline: Any = field(default=None, repr=False)
    _table: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        from scipy.interpolate import CubicSpline

        pts = np.asarray(self.points, dtype=float).reshape(-1, 2)
        if self.kind not in KINDS:
            raise ParameterError(f"Unknown curve kind {self.kind!r}; expected one of {KINDS}.")
        if pts.shape[0] < 2:
            raise ParameterError(f"A curve needs at least 2 points; got {pts.shape[0]}.")
        object.__setattr__(self, "points", pts)
        knots = np.vstack([pts, pts[:1]]) if self.closed else pts
        chord = np.linalg.norm(np.diff(knots, axis=0), axis=1)
        keep = np.concatenate([[True], chord > 1e-14])
        knots = knots[keep]
        u = np.concatenate([[0.0], np.cumsum(chord[chord > 1e-14])])
        if self.closed:
            knots[-1] = knots[0]
            bc = "periodic" if knots.shape[0] >= 4 else "not-a-knot"
        else:
            bc = "not-a-knot" if knots.shape[0] >= 4 else "natural"
        spline = CubicSpline(u, knots, bc_type=bc, axis=0)
        # arc length s(u) on a dense table: 8 sub-intervals per knot interval, 5-point Gauss
        sub = np.linspace(0.0, 1.0, 9)
        uu = (u[:-1, None] + np.diff(u)[:, None] * sub[None, :-1]).ravel()
        uu = np.concatenate([uu, u[-1:]])
        a, b = uu[:-1], uu[1:]
        mid, half = 0.5 * (a + b), 0.5 * (b - a)
        nodes = mid[:, None] + half[:, None] * _GL_X[None, :]
        speed = np.linalg.norm(spline(nodes, 1), axis=-1)
        ds = half * (speed * _GL_W[None, :]).sum(axis=1)
        s = np.concatenate([[0.0], np.cumsum(ds)])
        object.__setattr__(self, "_spline", spline)
        object.__setattr__(self, "_table", (s, uu))

    def __repr__(self) -> str:
        shape = "closed" if self.closed else "open"
        return (
            f"Curve({self.kind}, {shape}, {len(self.points)} points, length={self.length:.4g}, "
            f"defects={self.defects})"
        )

    @property
    def length(self) -> float:
        """Arc length of the spline."""
        return float(self._table[0][-1])

    def _u(self, s: np.ndarray) -> np.ndarray:
        st, ut = self._table
        s = np.asarray(s, dtype=float)
        if self.closed:
            s = np.mod(s, st[-1])
        return np.interp(s, st, ut)

    def point(self, s: Any) -> np.ndarray:
        """Points (..., 2) at arc lengths ``s``."""
        return self._spline(self._u(s))

    def tangent(self, s: Any) -> np.ndarray:
        """Unit tangents (..., 2) at arc lengths ``s``."""
        d = self._spline(self._u(s), 1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def point_tangent(self, s: Any) -> tuple[np.ndarray, np.ndarray]:
        """Points and unit tangents at arc lengths ``s`` (one parameter lookup)."""
        u = self._u(s)
        d = self._spline(u, 1)
        return self._spline(u), d / np.linalg.norm(d, axis=-1, keepdims=True)

    def sample(self, step: float) -> tuple[np.ndarray, np.ndarray]:
        """Arc lengths and points every ``step`` (at least 2 samples)."""
        n = max(int(np.ceil(self.length / step)), 1)
        s = np.linspace(0.0, self.length, n + (0 if self.closed else 1), endpoint=not self.closed)
        return s, self.point(s)


@dataclass(frozen=True, eq=False)
class Template:
    """The topological template of one snapshot.

    Attributes
    ----------
    vertices : ndarray (k, 2)
        Defect positions.
    charges : ndarray (k,)
    edges : ndarray (e, 2)
        Index pairs of the graph (Delaunay, or the chain of collinear defects).
    curves : list of Curve
    vertex_radius : float
    domain : Domain
    """

    vertices: np.ndarray
    charges: np.ndarray
    edges: np.ndarray
    curves: list
    vertex_radius: float
    domain: Domain
    settings: Any = None
    context: Any = None

    def curves_of(self, kind: str) -> list[Curve]:
        """The curves of one kind."""
        return [c for c in self.curves if c.kind == kind]

    def __repr__(self) -> str:
        kinds = ", ".join(f"{k}: {len(self.curves_of(k))}" for k in KINDS if self.curves_of(k))
        return (
            f"Template(vertices={len(self.vertices)}, edges={len(self.edges)}, "
            f"curves={len(self.curves)} ({kinds or 'none'}), r_v={self.vertex_radius:g})"
        )


def graph_edges(vertices: np.ndarray) -> np.ndarray:
    """Undirected edges of the defect graph: Delaunay, or a chain when degenerate."""
    from scipy.spatial import Delaunay, QhullError

    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    k = v.shape[0]
    if k < 2:
        return np.zeros((0, 2), dtype=int)
    if k == 2:
        return np.array([[0, 1]])
    centred = v - v.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv[-1] <= 1e-9 * max(sv[0], 1e-300):
        order = np.argsort(centred @ np.linalg.svd(centred)[2][0])
        return np.sort(np.column_stack([order[:-1], order[1:]]), axis=1)
    try:
        tri = Delaunay(v)
    except QhullError:  # pragma: no cover - guarded by the collinearity test
        order = np.argsort(v[:, 0])
        return np.sort(np.column_stack([order[:-1], order[1:]]), axis=1)
    s = tri.simplices
    e = np.vstack([s[:, [0, 1]], s[:, [1, 2]], s[:, [0, 2]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def _runs(keep: np.ndarray, closed: bool) -> list[np.ndarray]:
    """Index runs of consecutive True values (wrapping around for closed curves)."""
    idx = np.nonzero(keep)[0]
    if idx.size == 0:
        return []
    if closed and keep.all():
        return [idx]
    breaks = np.nonzero(np.diff(idx) > 1)[0]
    runs = np.split(idx, breaks + 1)
    if closed and len(runs) > 1 and keep[0] and keep[-1]:
        runs[0] = np.concatenate([runs[-1], runs[0]])
        runs = runs[:-1]
    return runs


def build_template(
    defects: Defects,
    domain: Domain,
    *,
    vertex_radius: float,
    include_boundary: bool = False,
) -> Template:
    """Build the template from defects and a domain; see :func:`template`."""
    from scipy.spatial import cKDTree

    r = check_positive(vertex_radius, name="vertex_radius")
    h = domain.h
    V = defects.positions
    k = len(V)
    curves: list[Curve] = []
    step = min(h / 2, r / 8)

    tree = cKDTree(V) if k else None

    def clear_of_disks(p: np.ndarray, own: tuple[int, ...]) -> np.ndarray:
        """Inside the domain and outside the disks of the other vertices."""
        ok = domain.inside(p)
        if k > len(own):
            nq = min(k, len(own) + 1)
            dist, idx = tree.query(p, k=nq)
            dist = dist.reshape(len(p), nq)
            idx = idx.reshape(len(p), nq)
            other = ~np.isin(idx, own)
            near_other = np.where(other, dist, np.inf).min(axis=1)
            ok &= near_other >= r * (1 - 1e-9)
        return ok

    # circles: dropped where they leave the domain or enter another defect's disk
    n_c = min(max(64, int(np.ceil(2 * np.pi * r / step))), 256)
    phi = np.linspace(0, 2 * np.pi, n_c, endpoint=False)
    ring = np.column_stack([np.cos(phi), np.sin(phi)]) * r
    for m in range(k):
        pts = V[m] + ring
        keep = clear_of_disks(pts, (m,))
        if keep.all():
            curves.append(Curve(pts, "circle", (m,), closed=True))
            continue
        for run in _runs(keep, closed=True):
            if run.size >= 3:
                curves.append(Curve(pts[run], "circle", (m,), closed=False))

    edges = graph_edges(V)
    for i, j in edges:
        d = V[j] - V[i]
        L = float(np.linalg.norm(d))
        if L <= 2 * r:  # overlapping circles: the edge lies inside them
            continue
        u = d / L
        n_e = max(int(np.ceil((L - 2 * r) / step)), 2)
        tt = np.linspace(r, L - r, n_e + 1)
        pts = V[i] + tt[:, None] * u
        keep = clear_of_disks(pts, (int(i), int(j)))
        for run in _runs(keep, closed=False):
            if run.size >= 2 and tt[run[-1]] - tt[run[0]] > h:
                # a straight segment: a few points carry the spline exactly
                sub = run[np.unique(np.linspace(0, run.size - 1, min(run.size, 8)).astype(int))]
                curves.append(Curve(pts[sub], "edge", (int(i), int(j))))

    if include_boundary or k == 0:
        for pts, closed in domain.boundary_curves():
            curves.append(Curve(pts, "boundary", (), closed=closed))
    return Template(V.copy(), defects.charges.copy(), edges, curves, r, domain)
