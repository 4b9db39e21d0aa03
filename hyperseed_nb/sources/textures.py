"""Synthetic microscope images of a field: short bright filaments along its director.

For teaching and testing the image reader (:func:`hyperseed_nb.from_image`) on a
field whose answer is known: filaments of a few l_n start at random points (fewer where
the order is low, so cores come out dark), follow the director both ways in half-pixel
steps (the director is headless: each step keeps the previous direction), are splatted,
blurred and given Poisson (photon) noise.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from ..errors import FieldError
from ..field.context import FieldContext, snapshot
from ..field.validation import validate_field


def filament_image(
    ds: xr.Dataset, *, length: float = 3.0, blur: float = 1.0, coverage: float = 2.5,
    photons: float = 20.0, background: float = 0.3, rng: Any = 0,
) -> np.ndarray:  # fmt: skip
    """A (ny, nx) photon-count image of filaments along a 2-D snapshot's director.

    Parameters
    ----------
    ds : xarray.Dataset
        One 2-D snapshot (its in-plane director and order set the texture).
    length : float
        Filament length in units of l_n.
    blur : float
        Gaussian blur in pixels (the optics' point spread).
    coverage : float
        The filaments' total area (length x 3 px) over the image's.
    photons, background : float
        Counts at the brightest filaments, and the background as a fraction of them.
    rng : int or numpy Generator
    """
    from scipy import ndimage

    ds = validate_field(ds)
    ctx = FieldContext.from_dataset(ds, "filament_image()")
    if ctx.has_time:
        raise FieldError("filament_image draws one snapshot; select one: ds.isel(t=k).")
    Q = snapshot(ds, 0)
    a, b = Q[..., 0, 0] - Q[..., 1, 1], 2.0 * Q[..., 0, 1]
    theta = 0.5 * np.arctan2(b, a)
    order = np.hypot(a, b)
    order = np.where(ctx.inside, order / max(float(np.median(order[ctx.inside])), 1e-12), 0.0)
    gen = np.random.default_rng(rng)
    ny, nx = theta.shape
    L = length * ctx.l_n / ctx.h
    count = int(coverage * nx * ny / (3.0 * L))
    P = gen.uniform([0, 0], [nx - 1, ny - 1], size=(count * 3, 2))
    keep = gen.uniform(size=len(P)) < np.clip(_at(order, P), 0.0, 1.0)
    P = P[keep][:count]
    img = np.zeros((ny, nx))
    for sign in (1.0, -1.0):
        p, d = P.copy(), None
        for _ in range(max(1, int(L))):  # half-pixel steps, half the length each way
            th = _at(theta, p, nearest=True)
            v = np.column_stack([np.cos(th), np.sin(th)])
            v *= sign if d is None else np.where(np.sum(v * d, axis=1) < 0, -1.0, 1.0)[:, None]
            d = v
            p = p + 0.5 * v
            _splat(img, p)
    img = ndimage.gaussian_filter(img, blur)
    peak = float(np.percentile(img, 99)) or 1.0
    return gen.poisson(photons * (background + img / peak)).astype(np.uint16)


def _at(grid: np.ndarray, p: np.ndarray, nearest: bool = False) -> np.ndarray:
    """Values of a (ny, nx) grid at points p (N, 2) in pixel units (x, y)."""
    ny, nx = grid.shape
    j = np.clip(np.rint(p[:, 0]).astype(int), 0, nx - 1)
    i = np.clip(np.rint(p[:, 1]).astype(int), 0, ny - 1)
    return grid[i, j]


def _splat(img: np.ndarray, p: np.ndarray) -> None:
    ny, nx = img.shape
    ok = (p[:, 0] >= 0) & (p[:, 0] < nx - 1) & (p[:, 1] >= 0) & (p[:, 1] < ny - 1)
    x, y = p[ok, 0], p[ok, 1]
    i, j = np.floor(y).astype(int), np.floor(x).astype(int)
    fy, fx = y - i, x - j
    for di, dj, w in ((0, 0, (1 - fy) * (1 - fx)), (0, 1, (1 - fy) * fx),
                      (1, 0, fy * (1 - fx)), (1, 1, fy * fx)):  # fmt: skip
        np.add.at(img, (i + di, j + dj), w)
