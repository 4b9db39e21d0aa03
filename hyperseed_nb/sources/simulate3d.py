"""Landau-de Gennes gradient flow in 3-D: a periodic quench and a colloid's Saturn ring.

The five Q components live on a periodic cubic lattice. Each step is a Lie split:
the elastic part exactly in Fourier space (the discrete Laplacian's heat kernel),
then the bulk part pointwise with RK4 substeps (the kernel of the 2-D simulator).
Strong anchoring holds Q at its anchored value on the nodes inside a colloid.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import xarray as xr

from .._validation import check_positive
from ..errors import ParameterError
from ..field.container import from_arrays
from .ldg import LdGParameters, _max_norm, _react, to_components, to_tensor

_WORKERS = 1  # pocketfft threads compete with numba's


class _Box:
    """A periodic n^3 box of spacing h with optional held nodes."""

    def __init__(self, p: LdGParameters, n: int, h: float, hold=None, hold_values=None):
        self.p, self.n, self.h = p, n, h
        k = 2 - 2 * np.cos(2 * np.pi * np.fft.fftfreq(n))
        kr = 2 - 2 * np.cos(2 * np.pi * np.arange(n // 2 + 1) / n)
        self.lam = (k[:, None, None] + k[None, :, None] + kr[None, None, :]) / (h * h)
        self.hold, self.hold_values = hold, hold_values
        self._heat: dict[float, np.ndarray] = {}

    def step(self, q: np.ndarray, dt: float) -> np.ndarray:
        import scipy.fft as sfft

        p = self.p
        if dt not in self._heat:
            self._heat[dt] = np.exp(-p.Gamma * p.L1 * self.lam * dt)
        qh = sfft.rfftn(q, axes=(1, 2, 3), workers=_WORKERS)
        q = sfft.irfftn(qh * self._heat[dt], s=q.shape[1:], axes=(1, 2, 3), workers=_WORKERS)
        flat = q.reshape(5, -1, self.n)  # the pointwise kernel takes (5, rows, cols)
        nsub = max(1, math.ceil(dt * p.Gamma * p.lipschitz(_max_norm(flat)) / 2.7))
        _react(flat, dt, nsub, p.a, p.b, p.c, p.Gamma)
        if self.hold is not None:
            q[:, self.hold] = self.hold_values
        return q


def _params(n: int, l_n_cells: float) -> tuple[int, float, LdGParameters]:
    n = int(n)
    if n < 16:
        raise ParameterError(f"n must be >= 16 nodes per side; got {n}.")
    if n > 256:
        raise ParameterError(
            f"n = {n} asks for a {n}^3 lattice ({5 * n**3 * 8 / 2**30:.1f} GiB per copy of Q); "
            "the built-in 3-D simulator takes n <= 256."
        )
    h = 1.0 / n
    ln = check_positive(l_n_cells, name="l_n_cells") * h
    return n, h, LdGParameters(L1=ln * ln)


def _times(times: Any, dt: float) -> np.ndarray:
    t = np.atleast_1d(np.asarray(times, float))
    if t.size == 0 or np.any(t <= 0) or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
        raise ParameterError(f"times must be positive and increasing; got {t.tolist()}.")
    check_positive(dt, name="dt")
    if dt > 1.0:
        raise ParameterError(f"dt must be <= 1 (the bulk relaxation time); got {dt}.")
    return t


def _run(box: _Box, q: np.ndarray, times: np.ndarray, dt: float) -> list[np.ndarray]:
    out, now = [], 0.0
    for t in times:
        while now < t - 1e-9:
            step = min(dt, t - now)
            q = box.step(q, step)
            now += step
        out.append(to_tensor(q.reshape(5, -1)).reshape(box.n, box.n, box.n, 3, 3))
    return out


def _dataset(snaps, times, n, h, p, mask, attrs) -> xr.Dataset:
    x = h * np.arange(n)
    attrs = {
        "a": p.a, "b": p.b, "c": p.c, "L1": p.L1, "Gamma": p.Gamma,
        "l_n": p.l_n, "S0": p.S0, "tau": p.tau, "h": h, "periodic": 1, **attrs,
    }  # fmt: skip
    return from_arrays(np.stack(snaps), x=x, y=x, z=x, t=times, mask=mask, attrs=attrs)


def quench3d(
    *,
    n: int = 64,
    times: Any = (10.0, 20.0, 40.0, 80.0),
    l_n_cells: float = 1.5,
    amplitude: float = 0.05,
    dt: float = 0.5,
    rng: Any = 0,
) -> xr.Dataset:
    """An isotropic-to-nematic quench in a periodic box: disclination lines form and coarsen.

    Parameters
    ----------
    n : int
        Nodes per side of the unit box (periodic, spacing 1/n).
    times : sequence of float
        Snapshot times in units of the bulk relaxation time.
    l_n_cells : float
        The nematic correlation length in grid cells.
    amplitude : float
        Size of the random initial Q (isotropic with small fluctuations).
    dt : float
        Time step (<= 1).
    rng : int or numpy.random.Generator
        Seed of the initial fluctuations.

    Returns
    -------
    xarray.Dataset
        ``Q`` of dims (t, z, y, x, i, j), periodic, with the LdG constants in attrs.
    """
    n, h, p = _params(n, l_n_cells)
    t = _times(times, dt)
    gen = np.random.default_rng(rng)
    A = gen.normal(scale=check_positive(amplitude, name="amplitude"), size=(n, n, n, 3, 3))
    A = 0.5 * (A + np.swapaxes(A, -1, -2))
    A -= np.trace(A, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3.0
    q = np.ascontiguousarray(to_components(A.reshape(-1, 3, 3)).reshape(5, n, n, n))
    snaps = _run(_Box(p, n, h), q, t, dt)
    src = "hyperseed_nb.datasets.quench3d (3-D Landau-de Gennes gradient flow, periodic)"
    return _dataset(snaps, t, n, h, p, None, {"source": src, "dt": dt})


def saturn_ring(
    *,
    n: int = 64,
    radius_cells: float = 14.0,
    l_n_cells: float = 1.5,
    time: Any = 150.0,
    dt: float = 0.5,
) -> xr.Dataset:
    """A spherical colloid with strong homeotropic anchoring in a nematic aligned along z.

    The director far away is z and radial on the sphere; the field relaxes to the
    Saturn ring, a -1/2 wedge loop around the equator (radius about 1.1-1.3 R for a
    small colloid; 1.07 R with the defaults, R = 9.3 l_n, still at t = 300). The
    colloid is masked out (``mask`` False inside the sphere, but for its outer shell
    of nodes, which carry the anchored Q).

    Parameters
    ----------
    n : int
        Nodes per side of the periodic unit box.
    radius_cells : float
        Colloid radius R in grid cells (stored as ``attrs["colloid_radius"]``).
    l_n_cells : float
        Nematic correlation length in grid cells.
    time : float or sequence of float
        Relaxation time (bulk relaxation units); a sequence gives those snapshots
        (a ``t`` dim) of the relaxation.
    dt : float
        Time step (<= 1).
    """
    n, h, p = _params(n, l_n_cells)
    R = check_positive(radius_cells, name="radius_cells") * h
    if R > 0.3:
        raise ParameterError(
            f"radius_cells = {radius_cells} is too large for an {n}^3 box (R must be <= 0.3 of "
            "the box, so the ring fits)."
        )
    t = _times(time, dt)
    x = h * np.arange(n)
    Z, Y, X = np.meshgrid(x, x, x, indexing="ij")
    c = x[n // 2]
    r = np.stack([X - c, Y - c, Z - c], axis=-1)
    dist = np.linalg.norm(r, axis=-1)
    inside = dist <= R
    S0 = p.S0
    nrm = r / np.maximum(dist, 1e-300)[..., None]
    radial = S0 * (nrm[..., :, None] * nrm[..., None, :] - np.eye(3) / 3.0)
    Qz = S0 * (np.diag([0.0, 0.0, 1.0]) - np.eye(3) / 3.0)
    Q0 = np.where(inside[..., None, None], radial, Qz)
    q = np.ascontiguousarray(to_components(Q0.reshape(-1, 3, 3)).reshape(5, n, n, n))
    hold_values = q[:, inside].copy()
    snaps = _run(_Box(p, n, h, inside, hold_values), q, t, dt)
    attrs = {
        "source": "hyperseed_nb.datasets.saturn_ring (3-D Landau-de Gennes, strong "
        "homeotropic anchoring on a sphere)",
        "colloid_radius": R,
        "colloid_centre": np.array([c, c, c]),
        "dt": dt,
    }
    # the nodes of the sphere's outer shell carry the anchoring: they belong to the
    # material, so cells between them and the liquid are whole (a ring hugging the
    # surface lies in those cells)
    core = dist < R - h
    ds = _dataset(snaps, t, n, h, p, ~core, attrs)
    return ds if np.ndim(time) else ds.isel(t=0)


__all__ = ["quench3d", "saturn_ring"]
