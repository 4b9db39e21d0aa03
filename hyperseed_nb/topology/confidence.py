"""How sure a detected 2-D defect is: a stable winding and a depleted core.

Noise makes plaquette windings of +-1/2 in pairs a cell or two apart. Such a pair's
members have a winding only on the smallest loops: on a loop a few cells wider the
pair is enclosed whole and the winding is 0. A true defect keeps its charge on every
loop that encloses it alone, and its core is depleted of order. So each defect gets

    confidence = max(stability ** 2 * (1 + depletion) / 2, match * depletion),

``stability`` the share of loops at radii ``RADII`` x max(l_n, 1.5 cells) (out of at
least two: one loop is weak evidence) on which the director winds by the defect's
charge, each loop clear of the other defects (within 45 % of the distance to the
nearest) and of the mask's edge. ``depletion`` is the depth of in-plane order at the
core, ``1 - min p / median p`` over the nodes within the smallest loop, over
``FULL_DEPTH`` and at most 1, with p the in-plane anisotropy ``|(Q_xx - Q_yy, 2 Q_xy)|``
smoothed over half a loop unit (noise lowers p at single nodes, a core over its whole
width; in-plane, not c_l: a core whose director escapes out of the plane keeps its c_l
but loses its in-plane order). ``match`` is whether the smallest loop that fits winds by
the charge (taken as yes when no loop fits inside the domain, at a wall): a defect in a
crowd, where no loops fit, needs a depleted core (noise makes its windings in crowds,
without one).
"""

from __future__ import annotations

import numpy as np

from ..field.context import FieldContext

RADII = (0.75, 1.25, 2.0, 3.0, 4.0)
"""Loop radii in units of max(l_n, 1.5 cells)."""
FULL_DEPTH = 0.5
"""A core this deep (1 - min c_l / bulk) counts as fully depleted."""
MIN_RADIUS_CELLS = 1.5


def _loop_winding(a, b, inside, cx, cy, r, periodic):
    """Winding (a multiple of 1/2, or None when the loop leaves the domain) of the
    director around a circle of ``r`` cells about (cx, cy) in grid index units."""
    from scipy import ndimage

    m = max(24, int(np.ceil(2 * np.pi * r / 0.5)))
    t = np.linspace(0.0, 2 * np.pi, m, endpoint=False)
    px, py = cx + r * np.cos(t), cy + r * np.sin(t)
    ny, nx = a.shape
    if not periodic and (px.min() < 0 or py.min() < 0 or px.max() > nx - 1 or py.max() > ny - 1):
        return None
    coords = np.vstack([py, px])
    mode = "grid-wrap" if periodic else "nearest"
    ok = ndimage.map_coordinates(inside.astype(float), coords, order=0, mode=mode)
    if not ok.all():
        return None
    va = ndimage.map_coordinates(a, coords, order=1, mode=mode)
    vb = ndimage.map_coordinates(b, coords, order=1, mode=mode)
    phi = np.arctan2(vb, va)  # twice the director angle
    d = np.diff(np.concatenate([phi, phi[:1]]))
    d = (d + np.pi) % (2 * np.pi) - np.pi
    return float(np.round(d.sum() / (2 * np.pi))) / 2.0


def defect_confidence(
    Q: np.ndarray,
    ctx: FieldContext,
    centres: np.ndarray,
    charges: np.ndarray,
) -> np.ndarray:
    """The confidence in [0, 1] of each defect (see the module docstring).

    Parameters
    ----------
    Q : ndarray (ny, nx, 3, 3)
    ctx : FieldContext
    centres : ndarray (k, 2)
        Defect centres in grid index units (column, row).
    charges : ndarray (k,)
    """
    k = len(centres)
    if not k:
        return np.zeros(0)
    a = Q[..., 0, 0] - Q[..., 1, 1]
    b = 2.0 * Q[..., 0, 1]
    inside = ctx.inside & np.isfinite(a) & np.isfinite(b)
    a, b = np.where(inside, a, 0.0), np.where(inside, b, 0.0)
    unit = max(ctx.l_n / ctx.h, MIN_RADIUS_CELLS)
    p = _smoothed(np.hypot(a, b), inside, 0.5 * unit, ctx.periodic)
    bulk = float(np.median(p[inside])) if inside.any() else 0.0
    nx, ny = ctx.nx, ctx.ny
    d = centres[:, None, :] - centres[None, :, :]
    if ctx.periodic:
        d[..., 0] -= nx * np.round(d[..., 0] / nx)
        d[..., 1] -= ny * np.round(d[..., 1] / ny)
    dist = np.hypot(d[..., 0], d[..., 1])
    np.fill_diagonal(dist, np.inf)
    nearest = dist.min(axis=1)
    out = np.empty(k)
    for i, ((cx, cy), q) in enumerate(zip(centres, charges)):
        fits = [r * unit for r in RADII if r * unit <= 0.45 * nearest[i]]
        got = [_loop_winding(a, b, inside, cx, cy, r, ctx.periodic) for r in fits]
        got = [w for w in got if w is not None]
        # one loop is weak evidence: it may just circle a noise pair's member
        stable = float(np.sum([w == q for w in got])) / max(len(got), 2)
        small = _loop_winding(
            a, b, inside, cx, cy, max(min(RADII[0] * unit, 0.45 * nearest[i]), 0.5), ctx.periodic
        )
        depth = 1.0 - _core_min(p, inside, cx, cy, unit, ctx.periodic) / max(bulk, 1e-300)
        depletion = min(1.0, max(0.0, depth) / FULL_DEPTH)
        # a stable winding, or (in a crowd, where loops do not fit) a depleted core; right
        # at a wall no loop fits at all, and the core alone tells
        match = 1.0 if small is None else float(small == q)
        out[i] = max(stable**2 * 0.5 * (1.0 + depletion), match * depletion)
    return out


def _core_min(p, inside, cx, cy, r, periodic) -> float:
    """The lowest ``p`` at the nodes within ``r`` cells of (cx, cy), inside the domain."""
    ny, nx = p.shape
    j0, j1 = int(np.floor(cx - r)), int(np.ceil(cx + r)) + 1
    i0, i1 = int(np.floor(cy - r)), int(np.ceil(cy + r)) + 1
    jj, ii = np.arange(j0, j1), np.arange(i0, i1)
    if periodic:
        jj, ii = jj % nx, ii % ny
    else:
        jj, ii = jj[(jj >= 0) & (jj < nx)], ii[(ii >= 0) & (ii < ny)]
    if not len(jj) or not len(ii):
        return float("inf")
    J, I = np.meshgrid(jj, ii)
    dx, dy = J - cx, I - cy
    if periodic:
        dx -= nx * np.round(dx / nx)
        dy -= ny * np.round(dy / ny)
    near = (dx * dx + dy * dy <= r * r) & inside[I, J]
    return float(p[I, J][near].min()) if near.any() else float("inf")


def _smoothed(p, inside, sigma, periodic):
    """``p`` smoothed by normalised convolution inside the domain."""
    from scipy import ndimage

    mode = "wrap" if periodic else "nearest"
    w = inside.astype(float)
    num = ndimage.gaussian_filter(p * w, sigma, mode=mode)
    den = ndimage.gaussian_filter(w, sigma, mode=mode)
    return np.where(den > 1e-12, num / np.maximum(den, 1e-12), 0.0)
