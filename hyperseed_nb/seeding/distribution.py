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

import weakref
from dataclasses import dataclass

import numpy as np

from ..field.interpolate import TensorInterpolator
from ..topology.template import Curve

_GL_X, _GL_W = np.polynomial.legendre.leggauss(7)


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
    W, start = _weights_once(curves, interp, h)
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


# per interpolator (one snapshot), the cumulative weights of the last few curve sets: the
# quadrature does not depend on the spacing, so a spacing change (the explorer's slider)
# only re-places the seeds (measured: 0.10 s -> 0.01 s on the 20-defect square)
_WEIGHTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_KEEP = 8


def _weights_once(curves: list, interp: TensorInterpolator, h: float):
    """(cumulative weights, start weight of each closed curve) of ``curves`` on ``interp``,
    computed once per interpolator and set of curve objects."""
    per = _WEIGHTS.setdefault(interp, {})
    key = (tuple(id(c) for c in curves), float(h))
    hit = per.get(key)
    if hit is None:
        W = cumulative_weights(curves, interp, h)
        hit = (tuple(curves), W, _closed_starts(curves, interp, h, W))  # (refs keep ids)
        if len(per) >= _KEEP:
            per.pop(next(iter(per)))
        per[key] = hit
    return hit[1], hit[2]


def _closed_starts(curves: list, interp: TensorInterpolator, h: float, W: _Cumulative) -> dict:
    """Closed curves start at their point of largest weight: curve -> W there."""
    closed = [k for k, c in enumerate(curves) if c.closed]
    start: dict[int, float] = {}
    if not closed:
        return start
    dense = [
        np.linspace(0.0, curves[k].length, 8 * max(int(curves[k].length / h), 8), endpoint=False)
        for k in closed
    ]
    cid = np.concatenate([np.full(len(d), k) for k, d in zip(closed, dense)])
    wd, _, _ = _weights(curves, interp, cid, np.concatenate(dense))
    off = 0
    for k, d in zip(closed, dense):
        s_max = d[int(np.argmax(wd[off : off + len(d)]))]
        start[k] = float(W(np.array([s_max + W.offset[k]]))[0] - W.W_offset[k])
        off += len(d)
    return start


def distribute(curve: Curve, interp: TensorInterpolator, spacing: float, h: float) -> np.ndarray:
    """Seed arc lengths on one curve."""
    return distribute_many([curve], [spacing], interp, h)[0]
