"""Seed points: the paper's weighted distribution along template curves, and baselines.

On a curve r(s) with unit tangent t(s), the weight ``w(s) = 1 - |t(s) . n(s)|``
(n: major eigenvector of the field at r(s)) and the renormalised arc length
``S' = int w ds`` decide the seeds (Fu & Abukhdeir, "Seed Distribution"):

* open curves get ``alpha = floor(S'/l_s) + 1`` seeds with ``int w = l_s``
  between consecutive seeds; the fraction of ``S'/l_s`` is dropped and the
  leftover weighted length is split evenly between the two ends (the seeds are
  centred). ``S' = 0`` (a curve along a hyperstreamline) gives one seed at the
  middle of the curve;
* closed curves get ``round(S'/l_s)`` seeds (at least one) at equal weighted
  spacing ``S'/alpha``, the first one at the point of largest weight.

``w`` comes from a cubic B-spline interpolation of Q; the integral is computed by
7-point Gauss-Legendre quadrature on pieces no longer than half a grid cell,
split where ``t . n`` changes sign (the kinks of ``|t.n|``); seeds are the roots
of the cumulative integral, found by bisection to round-off.

Spacing along the topological template (our reading of the paper's parameter
paragraph): ``l_s`` on the circles around defects and on the domain boundary,
``edge_ratio * l_s`` (default 2) along the graph edges between defects.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from ._validation import check_choice, check_positive
from .domain import Domain
from .errors import ParameterError
from .field import check_time_dims, domain_mask, grid_of
from .interpolate import TensorInterpolator
from .template import Curve, Template, build_template

METHODS = ("topological", "uniform", "boundary", "random")
KIND_CODES = ("circle", "edge", "boundary", "lattice", "random", "user")
_GL_X, _GL_W = np.polynomial.legendre.leggauss(7)


@dataclass(frozen=True, eq=False)
class Seeds:
    """Seed points and how to trace from them. ``N`` seeds.

    Attributes
    ----------
    points : ndarray (N, 2)
    direction : ndarray (N,) of int8
        +1: trace along ``start_vector`` only; -1 never occurs after
        normalisation (the sign is folded into ``start_vector``); 0: both ways.
    start_vector : ndarray (N, 2)
        The in-plane direction to leave the seed in (unit); for ``direction == 0``
        just the local n.
    curve : ndarray (N,) of int
        Index into ``template.curves`` (-1 for lattice, random and user seeds).
    kind : ndarray (N,) of str
        "circle", "edge", "boundary", "lattice", "random" or "user".
    defect : ndarray (N,) of int
        The defect a circle seed surrounds (-1 otherwise).
    spacing : float
    method : str
    template : Template or None
    """

    points: np.ndarray
    direction: np.ndarray
    start_vector: np.ndarray
    curve: np.ndarray
    kind: np.ndarray
    defect: np.ndarray
    spacing: float
    method: str
    template: Template | None = None
    time: float | None = None

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def __repr__(self) -> str:
        kinds, counts = np.unique(self.kind, return_counts=True)
        parts = ", ".join(f"{k}: {c}" for k, c in zip(kinds, counts))
        return f"Seeds(method={self.method!r}, N={len(self)}, l_s={self.spacing:g}; {parts})"

    def to_xarray(self) -> xr.Dataset:
        """Dataset with dim ``seed``."""
        return xr.Dataset(
            {
                "x": ("seed", self.points[:, 0]),
                "y": ("seed", self.points[:, 1]),
                "direction": ("seed", self.direction),
                "kind": ("seed", self.kind.astype(str)),
                "curve": ("seed", self.curve),
                "defect": ("seed", self.defect),
            },
            attrs={"spacing": self.spacing, "method": self.method},
        )


# ---------------------------------------------------------------- one curve


def _eval(curves, cid, s):
    """Points and unit tangents of curves[cid[k]] at s[k] (batched by curve)."""
    p = np.empty((len(s), 2))
    t = np.empty((len(s), 2))
    for c in np.unique(cid):
        sel = cid == c
        p[sel], t[sel] = curves[c].point_tangent(s[sel])
    return p, t


def _weights(curves, interp, cid, s):
    """(w, g, n) at (curve, arc length) pairs: w = 1 - |t.n|, g = t.n, n in-plane major."""
    p, t = _eval(curves, cid, s)
    n = interp.major(p)[:, :2]
    g = np.einsum("ij,ij->i", t, n)
    return 1.0 - np.abs(g), g, n


def _kinks(curves, interp, cid, edges):
    """(curve ids, arc lengths) where t.n changes sign, n made continuous along each curve."""
    _, g, n = _weights(curves, interp, cid, edges)
    same_curve = cid[1:] == cid[:-1]
    flip = np.where(np.einsum("ij,ij->i", n[1:], n[:-1]) >= 0, 1.0, -1.0)
    flip = np.where(same_curve, flip, 1.0)
    # cumulative product restarted at each curve: signs relative to each curve's first sample
    sign = np.ones(len(n))
    sign[1:] = np.cumprod(flip)
    first = np.concatenate([[True], ~same_curve])
    sign = sign * np.repeat(sign[first], np.diff(np.append(np.nonzero(first)[0], len(n))))
    g = g * sign
    n = n * sign[:, None]
    br = np.nonzero((g[:-1] * g[1:] < 0) & same_curve)[0]
    if br.size == 0:
        return np.zeros(0, int), np.zeros(0)
    a, b = edges[br].copy(), edges[br + 1].copy()
    bc = cid[br]
    ga, na = g[br], n[br]
    for _ in range(26):  # brackets of half a cell -> 1e-8 cells: the O(delta^2) error vanishes
        m = 0.5 * (a + b)
        _, gm, nm = _weights(curves, interp, bc, m)
        gm = gm * np.where(np.einsum("ij,ij->i", nm, na) >= 0, 1.0, -1.0)
        left = np.sign(gm) == np.sign(ga)
        a = np.where(left, m, a)
        b = np.where(left, b, m)
    return bc, 0.5 * (a + b)


@dataclass(frozen=True)
class _Cumulative:
    """Cumulative weights of several curves laid end to end.

    Piece ``p`` covers the global coordinate ``[a[p], b[p])`` (a curve's arc length
    plus the total length of the curves before it); within it W is a Legendre
    antiderivative polynomial ``coef[p]`` on [-1, 1], plus ``W0[p]``. W is
    non-decreasing across all curves, so one bisection serves every target.
    """

    a: np.ndarray
    b: np.ndarray
    W0: np.ndarray
    coef: np.ndarray
    offset: np.ndarray  # (curves + 1,) start of each curve in the global coordinate
    W_offset: np.ndarray  # (curves + 1,) W at the start of each curve

    def total(self, k: int) -> float:
        """S' of curve k."""
        return float(self.W_offset[k + 1] - self.W_offset[k])

    def __call__(self, sig: np.ndarray) -> np.ndarray:
        sig = np.asarray(sig, dtype=float)
        p = np.clip(np.searchsorted(self.a, sig, side="right") - 1, 0, len(self.a) - 1)
        x = np.clip(2.0 * (sig - self.a[p]) / (self.b[p] - self.a[p]) - 1.0, -1.0, 1.0)
        V = np.polynomial.legendre.legvander(x, self.coef.shape[1] - 1)
        return self.W0[p] + 0.5 * (self.b[p] - self.a[p]) * np.einsum("ij,ij->i", V, self.coef[p])

    def invert(self, k: np.ndarray, targets: np.ndarray, tol: np.ndarray) -> np.ndarray:
        """Arc length on curve k[i] of the middle of {s : W_k(s) = targets[i]}."""
        k = np.asarray(k, dtype=int)
        T = self.W_offset[k] + np.asarray(targets, dtype=float)

        def bisect(pred):
            lo = self.offset[k].astype(float)
            hi = self.offset[k + 1].astype(float)
            for _ in range(60):
                m = 0.5 * (lo + hi)
                go = pred(self(m))
                lo = np.where(go, m, lo)
                hi = np.where(go, hi, m)
            return 0.5 * (lo + hi)

        s_lo = bisect(lambda Wm: Wm < T - tol)
        s_hi = bisect(lambda Wm: Wm <= T + tol)
        return 0.5 * (s_lo + s_hi) - self.offset[k]


def cumulative_weights(curves, interp: TensorInterpolator, h: float) -> _Cumulative:
    """The cumulative weights W(s) = int_0^s w of curves, accurate to round-off."""
    curves = list(curves)
    grids = []
    for c in curves:
        n = max(int(np.ceil(c.length / (0.5 * h))), 8)
        grids.append(np.linspace(0.0, c.length, n + 1))
    cid = np.concatenate([np.full(len(gr), k) for k, gr in enumerate(grids)])
    kc, ks = _kinks(curves, interp, cid, np.concatenate(grids))
    pieces = []
    for k, gr in enumerate(grids):
        e = np.unique(np.concatenate([gr, ks[kc == k]])) if kc.size else gr
        e = e[np.concatenate([[True], np.diff(e) > 1e-12 * max(gr[-1], 1e-300)])]
        pieces.append(e)
    a = np.concatenate([e[:-1] for e in pieces])
    b = np.concatenate([e[1:] for e in pieces])
    pc = np.concatenate([np.full(len(e) - 1, k) for k, e in enumerate(pieces)])
    half = 0.5 * (b - a)
    nodes = (0.5 * (a + b))[:, None] + half[:, None] * _GL_X[None, :]
    w, _, _ = _weights(curves, interp, np.repeat(pc, len(_GL_X)), nodes.ravel())
    w = w.reshape(nodes.shape)
    deg = len(_GL_X) - 1
    P = np.polynomial.legendre.legvander(_GL_X, deg)
    # Legendre coefficients by Gauss projection: c_k = (2k+1)/2 sum_i w_i P_k(x_i) W_i
    c = (w * _GL_W[None, :]) @ P * ((2 * np.arange(deg + 1) + 1) / 2.0)[None, :]
    A = np.polynomial.legendre.legint(c, lbnd=-1, axis=1)
    at_one = np.polynomial.legendre.legvander(np.ones(1), deg + 1)[0]
    piece_total = half * (A @ at_one)
    lengths = np.array([e[-1] for e in pieces])
    offset = np.concatenate([[0.0], np.cumsum(lengths)])
    W0 = np.concatenate([[0.0], np.cumsum(piece_total)[:-1]])
    W_offset = np.concatenate([[0.0], np.cumsum(np.bincount(pc, piece_total, len(curves)))])
    return _Cumulative(a + offset[pc], b + offset[pc], W0, A, offset, W_offset)


def weighted_length(curve: Curve, interp: TensorInterpolator, h: float) -> float:
    """The renormalised arc length S' = int w ds of one curve."""
    return cumulative_weights([curve], interp, h).total(0)


def distribute_many(curves, spacings, interp: TensorInterpolator, h: float) -> list[np.ndarray]:
    """Seed arc lengths on each curve (the rule is in the module docstring)."""
    curves = list(curves)
    if not curves:
        return []
    W = cumulative_weights(curves, interp, h)
    # closed curves start at their point of largest weight
    closed = [k for k, c in enumerate(curves) if c.closed]
    start = {}
    if closed:
        dense = [
            np.linspace(
                0.0, curves[k].length, 8 * max(int(curves[k].length / h), 8), endpoint=False
            )
            for k in closed
        ]
        cid = np.concatenate([np.full(len(d), k) for k, d in zip(closed, dense)])
        wd, _, _ = _weights(curves, interp, cid, np.concatenate(dense))
        off = 0
        for k, d in zip(closed, dense):
            s_max = d[int(np.argmax(wd[off : off + len(d)]))]
            start[k] = float(W(np.array([s_max + W.offset[k]]))[0] - W.W_offset[k])
            off += len(d)
    ks, targets, tols = [], [], []
    for k, (c, sp) in enumerate(zip(curves, spacings)):
        S = W.total(k)
        if c.closed:
            count = max(1, int(np.round(S / sp)))
            t = np.mod(start[k] + (S / count) * np.arange(count), S) if S > 0 else np.zeros(1)
        else:
            count = int(np.floor(S / sp + 1e-9)) + 1
            t = 0.5 * (S - (count - 1) * sp) + sp * np.arange(count)
        ks.append(np.full(len(t), k))
        targets.append(t)
        tols.append(np.full(len(t), 1e-13 * max(S, sp)))
    ks = np.concatenate(ks)
    s_all = W.invert(ks, np.concatenate(targets), np.concatenate(tols))
    return [np.sort(s_all[ks == k]) for k in range(len(curves))]


def distribute(curve: Curve, interp: TensorInterpolator, spacing: float, h: float) -> np.ndarray:
    """Seed arc lengths on one curve."""
    return distribute_many([curve], [spacing], interp, h)[0]


# ---------------------------------------------------------------- the methods


def _directions(points, kind, defect, vertices, interp):
    n = interp.major(points)[:, :2]
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    direction = np.zeros(len(points), dtype=np.int8)
    start = n.copy()
    circ = kind == "circle"
    if circ.any():
        radial = points[circ] - vertices[defect[circ]]
        sgn = np.sign(np.einsum("ij,ij->i", n[circ], radial))
        sgn[sgn == 0] = 1.0
        start[circ] = n[circ] * sgn[:, None]
        direction[circ] = 1
    return direction, start


def _lattice(domain: Domain, spacing: float) -> np.ndarray:
    x0, x1, y0, y1 = domain.bounds
    nx = int(np.floor((x1 - x0) / spacing + 1e-9))
    ny = int(np.floor((y1 - y0) / spacing + 1e-9))
    xs = x0 + 0.5 * (x1 - x0 - (nx - 1) * spacing) + spacing * np.arange(max(nx, 1))
    ys = y0 + 0.5 * (y1 - y0 - (ny - 1) * spacing) + spacing * np.arange(max(ny, 1))
    X, Y = np.meshgrid(xs, ys)
    p = np.column_stack([X.ravel(), Y.ravel()])
    return p[domain.inside(p)]


def _random_points(domain: Domain, count: int, rng: Any) -> np.ndarray:
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    x0, x1, y0, y1 = domain.bounds
    out = np.zeros((0, 2))
    while len(out) < count:
        p = np.column_stack(
            [gen.uniform(x0, x1, 2 * count + 16), gen.uniform(y0, y1, 2 * count + 16)]
        )
        out = np.vstack([out, p[domain.inside(p)]])
    return out[:count]


def seeds_for(
    Q: np.ndarray,
    domain: Domain,
    spacing: float,
    *,
    method: str = "topological",
    template: Template | None = None,
    edge_ratio: float = 2.0,
    rng: Any = None,
    interp: TensorInterpolator | None = None,
    time: float | None = None,
) -> Seeds:
    """Seeds of one snapshot from arrays (no Dataset validation); see :func:`seeds`."""
    interp = interp or TensorInterpolator(Q, domain.x, domain.y, domain.mask)
    h = domain.h
    pts, kind, curve_ix, defect = [], [], [], []

    def on_curves(curves, scale):
        sps = [spacing * (edge_ratio if c.kind == "edge" else 1.0) * scale for _, c in curves]
        arcs = distribute_many([c for _, c in curves], sps, interp, h)
        for (ci, c), s in zip(curves, arcs):
            p = c.point(s)
            ok = domain.inside(p)
            pts.append(p[ok])
            kind.extend([c.kind] * int(ok.sum()))
            curve_ix.extend([ci] * int(ok.sum()))
            defect.extend([c.defects[0] if c.kind == "circle" else -1] * int(ok.sum()))

    if method in ("topological", "random"):
        if template is None:
            raise ParameterError(f"method {method!r} needs the template.")
        on_curves(list(enumerate(template.curves)), 1.0)
        if method == "random":
            count = sum(len(p) for p in pts)
            pts, kind, curve_ix, defect = (
                [_random_points(domain, count, rng)],
                ["random"] * count,
                [-1] * count,
                [-1] * count,
            )
    elif method == "boundary":
        curves = [Curve(p, "boundary", (), closed=c) for p, c in domain.boundary_curves()]
        on_curves([(-1, c) for c in curves], 1.0)
    else:  # uniform lattice
        p = _lattice(domain, spacing)
        pts.append(p)
        kind.extend(["lattice"] * len(p))
        curve_ix.extend([-1] * len(p))
        defect.extend([-1] * len(p))
    P = np.vstack(pts) if pts else np.zeros((0, 2))
    kind_a = np.asarray(kind, dtype="<U8")
    defect_a = np.asarray(defect, dtype=int)
    vertices = template.vertices if template is not None else np.zeros((0, 2))
    direction, start = _directions(P, kind_a, defect_a, vertices, interp)
    return Seeds(
        P,
        direction,
        start,
        np.asarray(curve_ix, dtype=int),
        kind_a,
        defect_a,
        float(spacing),
        method,
        template,
        time,
    )


def seeds(
    ds: xr.Dataset,
    spacing: float,
    *,
    method: str = "topological",
    vertex_radius: float | None = None,
    edge_ratio: float = 2.0,
    rng: Any = None,
    defects: Any = None,
    include_boundary: bool = False,
    **defect_options: Any,
) -> Seeds | list[Seeds]:
    """Seed points of a validated field (one ``Seeds`` per snapshot for a ``t`` dim).

    Parameters
    ----------
    ds : xarray.Dataset
        The field.
    spacing : float
        ``l_s``, the desired distance between hyperstreamlines (units of x). The
        only parameter a user must give.
    method : {"topological", "uniform", "boundary", "random"}
        The paper's method; a lattice of pitch l_s; the weighted distribution on
        the domain boundary only; uniform random points, as many as "topological".
    vertex_radius : float, optional
        Circle radius; default ``2.5 l_n`` (``1.25 l_s`` without ``attrs["l_n"]``).
    edge_ratio : float
        Spacing along graph edges relative to l_s (default 2, as in the paper).
    rng : int or Generator, optional
        For ``method="random"``.
    defects : Defects or list of Defects, optional
        Use these instead of detecting them.
    include_boundary : bool
        Add the domain boundary to the template even when there are defects.
    **defect_options
        Passed to the defect detector.
    """
    from .defects import defects as detect

    check_choice(method, METHODS, name="seeding method")
    spacing = check_positive(spacing, name="spacing (l_s)")
    edge_ratio = check_positive(edge_ratio, name="edge_ratio")
    g = grid_of(ds)
    x0, x1, y0, y1 = g.bounds
    if spacing > max(x1 - x0, y1 - y0):
        raise ParameterError(
            f"spacing l_s = {spacing:g} is larger than the domain ({x1 - x0:g} x {y1 - y0:g}); "
            f"choose l_s of a few l_n (the paper uses 2 l_n), e.g. {(x1 - x0) / 50:.3g}."
        )
    if vertex_radius is None:
        ln = ds.attrs.get("l_n")
        vertex_radius = 2.5 * float(ln) if ln is not None else 1.25 * spacing
    vertex_radius = check_positive(vertex_radius, name="vertex_radius")
    domain = Domain.from_dataset(ds)
    Q = ds["Q"]
    lead = Q.dims[:-4]
    check_time_dims(Q, "seeds()")
    mask = domain_mask(ds) if "mask" in ds.variables else None
    needs_template = method in ("topological", "random")
    if needs_template and defects is None:
        found = detect(ds, **defect_options)
    else:
        found = defects
    arrays = [np.asarray(Q.values)] if not lead else list(np.asarray(Q.values))
    times = [None] if not lead else [float(t) for t in ds["t"].values]
    if found is not None and not isinstance(found, list):
        found = [found] * len(arrays)
    out = []
    for k, (q, t) in enumerate(zip(arrays, times)):
        tpl = None
        if needs_template:
            tpl = build_template(
                found[k], domain, vertex_radius=vertex_radius, include_boundary=include_boundary
            )
        interp = TensorInterpolator(q, g.x, g.y, mask)
        out.append(
            seeds_for(
                q,
                domain,
                spacing,
                method=method,
                template=tpl,
                edge_ratio=edge_ratio,
                rng=rng,
                interp=interp,
                time=t,
            )
        )
    return out if lead else out[0]
