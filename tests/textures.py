"""Synthetic microscope images of analytic director fields, and scoring against the truth.

:func:`filament_texture` draws short bright filaments that follow the director of
:func:`hyperseed_nb.datasets.analytic_defects` (in pixel coordinates), blurs them and
adds Poisson noise; :func:`polscope_images` turns the same field into LC-PolScope
azimuth and retardance images. :func:`director_error` and :func:`match_defects`
score a recovered field against the truth. Used by the tests and the benchmark.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from scipy import ndimage
from scipy.optimize import linear_sum_assignment

from hyperseed_nb import datasets
from hyperseed_nb.sources.textures import _splat  # the package's own splatting

# a few-defect layout (fractions of the image side) with charges
FOUR = (((0.3, 0.3), 0.5), ((0.7, 0.32), -0.5), ((0.32, 0.7), -0.5), ((0.68, 0.68), 0.5))


@dataclass(frozen=True)
class Truth:
    """The ground truth of a synthetic image: angle (y, x), defects, l_n, the field."""

    theta: np.ndarray
    positions: np.ndarray
    charges: np.ndarray
    l_n: float
    phase: float
    field: xr.Dataset


def random_layout(k: int, rng: Any, *, margin: float = 0.15, spread: float = 0.22):
    """``k`` defect positions (fractions of the side) at least ``spread`` apart, charges
    alternating +-1/2."""
    gen = np.random.default_rng(rng)
    pts: list[np.ndarray] = []
    while len(pts) < k:
        p = gen.uniform(margin, 1 - margin, 2)
        if all(np.hypot(*(p - q)) >= spread for q in pts):
            pts.append(p)
    charges = np.where(np.arange(k) % 2 == 0, 0.5, -0.5)
    return np.array(pts), charges


def truth_field(layout: Any = FOUR, *, n: int = 256, l_n: float = 8.0, phase: float = 0.3) -> Truth:
    """The analytic field of ``layout`` ((fraction x, fraction y), charge) on an n x n
    image, in pixel coordinates (x, y = 0 .. n-1), with a melted core of radius l_n."""
    if isinstance(layout, tuple) and len(layout) == 2 and np.ndim(layout[1]) == 1:
        frac, charges = np.asarray(layout[0], float), np.asarray(layout[1], float)
    else:
        frac = np.array([p for p, _ in layout], float).reshape(-1, 2)
        charges = np.array([q for _, q in layout], float)
    pos = frac * (n - 1)
    ds = datasets.analytic_defects(
        pos, charges, n=n, extent=(0, n - 1, 0, n - 1), l_n=l_n, phase=phase
    )
    return Truth(angle_at(pos, charges, phase, n), pos, charges, float(l_n), float(phase), ds)


def angle_at(pos: np.ndarray, charges: np.ndarray, phase: float, n: int) -> np.ndarray:
    """The analytic director angle on the pixel grid."""
    Y, X = np.mgrid[0:n, 0:n].astype(float)
    return _theta(X, Y, pos, charges, phase)


def _theta(X, Y, pos, charges, phase):
    th = np.full(np.shape(X), float(phase))
    for (px, py), q in zip(pos, charges):
        th = th + q * np.arctan2(Y - py, X - px)
    return th


def filament_texture(
    truth: Truth,
    *,
    length: float = 3.0,
    blur: float = 1.0,
    coverage: float = 2.5,
    photons: float = 20.0,
    background: float = 0.3,
    rng: Any = 0,
) -> np.ndarray:
    """Short bright filaments along the director, blurred, with Poisson noise.

    Filaments of ``length`` l_n start at random points (thinned in the cores, with the
    density of the melted order ``tanh(r / l_n)``; also up to half a filament beyond the
    edges, so the image is a crop of a larger texture) and follow the director both ways
    (steps of half a pixel); they are splatted, blurred by a Gaussian of ``blur`` px and
    scaled so the brightest filaments reach about ``photons`` counts over a
    ``background`` (a fraction of ``photons``); ``coverage`` is the filaments' total
    area (length x 3 px) over the image's (2.5: a dense, overlapping texture).
    """
    gen = np.random.default_rng(rng)
    ny, nx = truth.theta.shape
    L = length * truth.l_n
    pad = L / 2  # filaments from beyond the edges reach in: the image is a crop
    count = int(coverage * (nx + 2 * pad) * (ny + 2 * pad) / (3.0 * L))
    core = np.ones(count * 3)
    P = gen.uniform([-pad, -pad], [nx - 1 + pad, ny - 1 + pad], size=(count * 3, 2))
    for px, py in truth.positions:
        core *= np.tanh(np.hypot(P[:, 0] - px, P[:, 1] - py) / truth.l_n)
    P = P[gen.uniform(size=len(P)) < core][:count]
    phase = truth.phase
    img = np.zeros((ny, nx))
    step = 0.5
    nsteps = int(L / (2 * step))
    for sign in (1.0, -1.0):
        p = P.copy()
        d = None
        for _ in range(nsteps):
            th = _theta(p[:, 0], p[:, 1], truth.positions, truth.charges, phase)
            v = np.column_stack([np.cos(th), np.sin(th)])
            if d is None:
                v *= sign
            else:  # keep going the same way (the director is headless)
                v *= np.where(np.sum(v * d, axis=1) < 0, -1.0, 1.0)[:, None]
            d = v
            p = p + step * v
            _splat(img, p)
    img = ndimage.gaussian_filter(img, blur)
    peak = float(np.percentile(img, 99)) or 1.0
    return gen.poisson(photons * (background + img / peak)).astype(np.uint16)


def polscope_images(
    truth: Truth, *, noise_deg: float = 2.0, retardance: float = 20.0,
    retardance_noise: float = 0.5, rng: Any = 0,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(azimuth in radians [0, pi), retardance in nm) of the truth's field: the azimuth
    with Gaussian noise of ``noise_deg`` degrees, the retardance ``retardance`` x the
    melted order (S / S0) plus Gaussian noise (nm), clipped at 0."""
    gen = np.random.default_rng(rng)
    az = (truth.theta + np.deg2rad(noise_deg) * gen.normal(size=truth.theta.shape)) % np.pi
    S = truth.field["Q"].values[..., 0, 0] - truth.field["Q"].values[..., 1, 1]
    S = np.hypot(S, 2 * truth.field["Q"].values[..., 0, 1])
    ret = retardance * S / S.max() + retardance_noise * gen.normal(size=S.shape)
    return az, np.clip(ret, 0.0, None)


def director_angle(ds: xr.Dataset) -> np.ndarray:
    """The in-plane director angle of a field's Q, (..., y, x)."""
    Q = ds["Q"].values
    return 0.5 * np.arctan2(2 * Q[..., 0, 1], Q[..., 0, 0] - Q[..., 1, 1])


def director_error(ds: xr.Dataset, truth: Truth, *, away: float = 3.0) -> np.ndarray:
    """Director errors in degrees (mod 180) at the pixels farther than ``away`` l_n from
    every defect (and inside the mask, if any)."""
    d = np.abs((director_angle(ds) - truth.theta + np.pi / 2) % np.pi - np.pi / 2)
    Y, X = np.mgrid[0 : d.shape[-2], 0 : d.shape[-1]].astype(float)
    far = np.ones(d.shape[-2:], bool)
    for px, py in truth.positions:
        far &= np.hypot(X - px, Y - py) > away * truth.l_n
    if "mask" in ds:
        far &= ds["mask"].values
    return np.rad2deg(d[..., far])


def match_defects(found: Any, truth: Truth, *, within: float = 2.0) -> tuple[float, float]:
    """(precision, recall) of ``found`` (a Defects) against the truth: one-to-one matches
    (Hungarian, by distance) within ``within`` l_n with the right charge."""
    fp, fq = np.asarray(found.positions).reshape(-1, 2), np.asarray(found.charges)
    k, m = len(truth.charges), len(fq)
    if k == 0 or m == 0:
        return (1.0 if m == 0 else 0.0), (1.0 if k == 0 else 0.0)
    D = np.hypot(*(truth.positions[:, None, :] - fp[None, :, :]).transpose(2, 0, 1))
    ok = (D <= within * truth.l_n) & np.isclose(truth.charges[:, None], fq[None, :])
    cost = np.where(ok, D, 1e9)
    r, c = linear_sum_assignment(cost)
    hits = int(np.sum(ok[r, c]))
    return hits / m, hits / k
