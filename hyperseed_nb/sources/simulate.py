"""Landau-de Gennes reorientation dynamics of the full 3x3 Q tensor on a 2-D grid.

Gradient flow (the paper's "Nematic Reorientation Dynamics")::

    dQ/dt = Gamma [ L1 lap(Q) - a Q + b (Q.Q - tr(Q.Q) I/3) - c tr(Q.Q) Q ]

which is ``-Gamma [dF/dQ]^{sym,traceless}`` for the free energy density
``f = a/2 Q:Q - b/3 (Q.Q):Q + c/4 (Q:Q)^2 + L1/2 |grad Q|^2``. The five
independent components (stored in the order Qxx, Qxy, Qyy, Qxz, Qyz) evolve; Qzz = -Qxx - Qyy, so Q
stays symmetric and traceless exactly.

Time stepping (the 5-point Laplacian is diagonalised by FFT for periodic domains
and by DST-I for Dirichlet ones):

* ``scheme="strang"`` (default): Strang splitting, second order: the elastic
  (diffusion) part is solved exactly in the transform basis, the bulk relaxation
  pointwise by compiled RK4 with as many sub-steps as its stiffness needs; the
  half diffusion steps of consecutive steps are merged, so a step costs one pair
  of transforms. Stable for any dt, accurate with large steps.
* ``scheme="imex"``: linearly-implicit Euler, the bulk term explicit with the
  stabilisation ``kappa (Q^{n+1} - Q^n)``, ``kappa >= L_bulk/2 - 1/dt``, which makes
  the discrete free energy non-increasing for every dt (Shen & Yang).
 Times are in
units of the bulk relaxation time ``tau = 1 / (Gamma |a|)`` when Gamma = |a| = 1
(the defaults).

Disks (and any mask) are handled by holding Q fixed outside the mask (strong,
Dirichlet anchoring) or, for ``anchoring="free"``, by copying the nearest
interior value outward every step (a zero-normal-gradient condition).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import xarray as xr

from .._validation import check_choice, check_positive
from ..errors import HyperseedWarning, ParameterError
from ..field.container import from_arrays
from .ldg import LdGParameters, free_energy, to_components, to_tensor
from .stepper import Stepper

DOMAINS = ("square", "disk")
BOUNDARIES = ("periodic", "dirichlet")
ANCHORINGS = ("homeotropic", "planar", "uniform", "free")
INITIALS = ("uniform", "random", "defects")
SCHEMES = ("strang", "imex")


# ---------------------------------------------------------------- initial / boundary fields


def _director_q(theta: np.ndarray, S: float) -> np.ndarray:
    """Five components of S (nn - I/3) for the in-plane director at angle theta."""
    c, s = np.cos(theta), np.sin(theta)
    z = np.zeros_like(theta)
    return np.stack([S * (c * c - 1 / 3), S * c * s, S * (s * s - 1 / 3), z, z])


def _anchoring_angle(X, Y, center, anchoring, angle):
    phi = np.arctan2(Y - center[1], X - center[0])
    if anchoring == "homeotropic":
        return phi
    if anchoring == "planar":
        return phi + np.pi / 2
    return np.full_like(X, float(angle))


def _as_rng(rng):
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


def simulate(
    *,
    n: int | tuple[int, int] = 128,
    length: float = 1.0,
    domain: str = "square",
    boundary: str = "periodic",
    anchoring: str = "homeotropic",
    initial: Any = "random",
    angle: float = 0.0,
    defects: Any = None,
    out_of_plane: bool = False,
    amplitude: float = 0.05,
    times: Any = (1.0,),
    dt: float | None = None,
    scheme: str = "strang",
    l_n: float | None = None,
    a: float = -1.0,
    b: float = 2.0,
    c: float = 6.0,
    L1: float | None = None,
    Gamma: float = 1.0,
    margin: int = 3,
    mask: Any = None,
    rng: Any = None,
    progress: bool = False,
) -> xr.Dataset:
    """Run Landau-de Gennes gradient-flow dynamics and return snapshots.

    Parameters
    ----------
    n : int or (ny, nx)
        Grid points per side (square cells of spacing h).
    length : float
        Side of the square, or the disk diameter.
    domain : {"square", "disk"}
        A square, or a disk (a mask) inside a square with ``margin`` cells around it.
    boundary : {"periodic", "dirichlet"}
        Square domains only: periodic, or Q held at its initial edge values
        (for ``initial="uniform"`` that is uniform anchoring).
    anchoring : {"homeotropic", "planar", "uniform", "free"}
        Disk only: the director held at the rim, radial, tangential, along
        ``angle``, or free (zero normal gradient).
    initial : {"uniform", "random", "defects"} or array
        Uniform along ``angle``; an isotropic quench (small random Q of relative
        size ``amplitude``, in-plane unless ``out_of_plane``, drawn from ``rng``);
        prescribed defects (``defects=(positions, charges)``); or a Q array of
        shape (ny, nx, 3, 3).
    times : sequence of float
        Snapshot times (> 0, increasing), in units of ``1/(Gamma |a|)`` for Gamma=|a|=1.
    dt : float, optional
        Time step. Default ``tau / 2`` for ``"strang"`` (the free energy of a
        256^2 quench at t = 10 is then within 0.05 % of a converged run) and
        ``tau / 4`` for ``"imex"`` (within 1 %). Both schemes are stable for any
        dt; dt <= tau is enforced so that the bulk relaxation is resolved.
    scheme : {"strang", "imex"}
        ``"strang"``: second-order splitting (exact elastic part, RK4 bulk part).
        ``"imex"``: linearly-implicit stabilised Euler, first order, with a
        free energy that provably never increases, for any dt.
    l_n : float, optional
        Nematic correlation length; sets ``L1 = |a| l_n^2`` (give either, not both).
        Default: ``l_n = 0.02 length``.
    a, b, c, L1, Gamma : float
        Landau-de Gennes constants.
    mask : array_like of bool, optional
        A custom domain (ny, nx) on the square grid, True inside; the anchoring
        rule applies outside it (radial/tangential about its centroid).
    rng : int or Generator, optional
        Seed of the random quench.
    progress : bool
        Show a tqdm progress bar (when tqdm is installed).

    Returns
    -------
    xarray.Dataset
        ``Q`` of dims (t, y, x, i, j), ``free_energy`` (t), ``mask`` for disks,
        attrs: the parameters, ``l_n``, ``S0``, ``tau``, ``dt``, ``periodic``.
    """
    check_choice(domain, DOMAINS, name="domain")
    check_choice(boundary, BOUNDARIES, name="boundary")
    check_choice(anchoring, ANCHORINGS, name="anchoring")
    if isinstance(initial, str):
        check_choice(initial, INITIALS, name="initial condition")
    length = check_positive(length, name="length")
    if L1 is not None and l_n is not None:
        raise ParameterError("Give either L1 or l_n (l_n = sqrt(L1/|a|)), not both.")
    if L1 is None:
        ln = check_positive(l_n, name="l_n", allow_none=True) or 0.02 * length
        L1 = abs(a) * ln * ln
    p = LdGParameters(a=a, b=b, c=c, L1=float(L1), Gamma=Gamma).check()
    ny, nx = (int(n), int(n)) if np.ndim(n) == 0 else (int(n[0]), int(n[1]))
    if min(nx, ny) < 8:
        raise ParameterError(f"n must be at least 8 points per side; got {(ny, nx)}.")
    periodic = domain == "square" and boundary == "periodic"
    x, y, h = _grid(nx, ny, length, domain, periodic, margin, p)
    times, dt = _times(times, dt, scheme, p)
    X, Y = np.meshgrid(x, y)
    q = _initial(initial, X, Y, angle, defects, amplitude, out_of_plane, rng, p.S0)
    user_mask_given = mask is not None
    q, mask, hold, hold_values, free_index = _anchoring(
        q, X, Y, mask, domain, periodic, anchoring, angle, length, p.S0
    )
    stepper = Stepper(p, (ny, nx), h, periodic, scheme, hold, hold_values, free_index)
    snaps, energies = _run(stepper, q, times, dt, scheme, progress, p, h, periodic, mask)
    attrs = {
        "a": p.a,
        "b": p.b,
        "c": p.c,
        "L1": p.L1,
        "Gamma": p.Gamma,
        "l_n": p.l_n,
        "S0": p.S0,
        "tau": p.tau,
        "dt": dt,
        "h": h,
        "periodic": int(periodic),
        "domain": "mask" if user_mask_given else domain,
        "boundary": boundary if domain == "square" else f"anchoring:{anchoring}",
        "source": "hyperseed_nb.simulate (Landau-de Gennes gradient flow, IMEX Euler)",
    }
    ds = from_arrays(np.stack(snaps), x=x, y=y, t=times, mask=mask, attrs=attrs)
    ds["free_energy"] = ("t", np.asarray(energies))
    ds["free_energy"].attrs["description"] = "total Landau-de Gennes free energy F"
    return ds


def _grid(nx, ny, length, domain, periodic, margin, p):
    """Node coordinates and spacing; refuses a grid too coarse for l_n."""
    if domain == "disk":
        h = length / (min(nx, ny) - 1 - 2 * margin)
    else:
        h = length / (nx if periodic else nx - 1)
    if h > p.l_n:
        raise ParameterError(
            f"The grid spacing h = {h:.4g} cannot resolve l_n = {p.l_n:.4g} (need h <= l_n, "
            f"better h <= l_n/2). Use n >= {int(math.ceil(length / (p.l_n / 2))) + 1}."
        )
    if h > p.l_n / 2:
        warnings.warn(
            f"h = {h:.4g} > l_n/2 = {p.l_n / 2:.4g}: defect cores are under-resolved.",
            HyperseedWarning,
            stacklevel=3,
        )
    if periodic:
        x = (np.arange(nx) + 0.5) * h
        y = (np.arange(ny) + 0.5) * h
    elif domain == "disk":
        x = (np.arange(nx) - (nx - 1) / 2) * h
        y = (np.arange(ny) - (ny - 1) / 2) * h
    else:
        x = np.arange(nx) * h
        y = np.arange(ny) * h
    return x, y, h


def _times(times, dt, scheme, p):
    """Checked snapshot times and time step."""
    times = np.atleast_1d(np.asarray(times, dtype=float))
    if times.size == 0 or np.any(times < 0) or np.any(np.diff(times) <= 0):
        raise ParameterError(
            f"times must be non-negative and strictly increasing; got {times.tolist()}."
        )
    check_choice(scheme, SCHEMES, name="scheme")
    if dt is None:
        dt = p.tau / 4 if scheme == "imex" else p.tau / 2
    dt = check_positive(dt, name="dt")
    if dt > p.tau:
        raise ParameterError(
            f"dt = {dt:g} cannot resolve the bulk relaxation time tau = 1/(Gamma |a|) = "
            f"{p.tau:g}; use dt <= {p.tau / 4:g} (or leave dt=None for the default)."
        )
    return times, dt


def _initial(initial, X, Y, angle, defects, amplitude, out_of_plane, rng, S0):
    """The five components (5, ny, nx) of the initial condition."""
    ny, nx = X.shape
    if not isinstance(initial, str):
        Q0 = np.asarray(initial, dtype=float)
        if Q0.shape != (ny, nx, 3, 3):
            raise ParameterError(
                f"An initial Q array must have shape {(ny, nx, 3, 3)}; got {Q0.shape}."
            )
        q = to_components(0.5 * (Q0 + np.swapaxes(Q0, -1, -2)))
    elif initial == "uniform":
        q = _director_q(np.full_like(X, float(angle)), S0)
    elif initial == "random":
        gen = _as_rng(rng)
        q = amplitude * S0 * gen.standard_normal((5, ny, nx))
        if not out_of_plane:
            q[3:] = 0.0
    else:
        if defects is None:
            raise ParameterError(
                "initial='defects' needs defects=(positions, charges), e.g. "
                "defects=([(-0.2, 0), (0.2, 0)], [0.5, 0.5])."
            )
        pos = np.asarray(defects[0], float).reshape(-1, 2)
        ch = np.asarray(defects[1], float).reshape(-1)
        if pos.shape[0] != ch.shape[0]:
            raise ParameterError("defects: as many charges as positions are needed.")
        theta = np.full_like(X, float(angle))
        for (px, py), k in zip(pos, ch):
            theta += k * np.arctan2(Y - py, X - px)
        q = _director_q(theta, S0)
    return np.ascontiguousarray(q, dtype=float)


def _anchoring(q, X, Y, mask, domain, periodic, anchoring, angle, length, S0):
    """Apply the domain and its anchoring: (q, mask, hold, hold_values, free_index)."""
    from scipy import ndimage

    ny, nx = X.shape
    x, y = X[0], Y[:, 0]
    center = (0.5 * (x[0] + x[-1]), 0.5 * (y[0] + y[-1]))
    hold = hold_values = free_index = None
    if mask is not None:
        user_mask = np.asarray(mask)
        if user_mask.shape != (ny, nx) or user_mask.dtype != bool:
            raise ParameterError(
                f"mask must be a boolean array of shape {(ny, nx)}; got {user_mask.shape} "
                f"{user_mask.dtype}."
            )
        mask = user_mask.copy()
        if mask.any():
            center = (float(X[mask].mean()), float(Y[mask].mean()))
    elif domain == "disk":
        mask = (X - center[0]) ** 2 + (Y - center[1]) ** 2 <= (length / 2) ** 2
    if mask is not None:
        interior = ndimage.binary_erosion(mask, border_value=0)
        if not interior.any():
            raise ParameterError(
                "The mask has no interior point (none with all four neighbours inside); "
                "enlarge the domain or refine the grid."
            )
        if anchoring == "free":
            _, (iy, ix) = ndimage.distance_transform_edt(~mask, return_indices=True)
            free_index = (iy, ix)
            q = q[:, iy, ix]
        else:
            hold = ~mask
            bc = _director_q(_anchoring_angle(X, Y, center, anchoring, angle), S0)
            hold_values = bc[:, hold]
            q[:, hold] = hold_values
    if not periodic:
        # fixed (Dirichlet) square edges: held like the outside of a mask
        ring = np.zeros((ny, nx), dtype=bool)
        ring[0, :] = ring[-1, :] = ring[:, 0] = ring[:, -1] = True
        if hold is None:
            hold, hold_values = ring, q[:, ring].copy()
        else:
            hold = hold | ring
            hold_values = q[:, hold].copy()
    if periodic and mask is not None:
        raise ParameterError("A mask needs boundary='dirichlet' (or domain='disk'), not periodic.")
    return q, mask, hold, hold_values, free_index


def _run(stepper, q, times, dt, scheme, progress, p, h, periodic, mask):
    """Step to every snapshot time; the snapshots' tensors and free energies."""
    snaps, energies = [], []
    bar = None
    if progress:
        try:
            from tqdm.auto import tqdm  # optional (the progress bar only)

            bar = tqdm(total=float(times[-1]), unit="tau")
        except ImportError:  # pragma: no cover
            bar = None
    for k, target in enumerate(times):
        t0 = times[k - 1] if k else 0.0
        nfull = max(int(math.floor((target - t0) / dt + 1e-9)), 0)
        steps = [dt] * nfull
        rest = (target - t0) - nfull * dt
        if rest > 1e-12 * max(dt, 1.0):
            steps.append(rest)
        if scheme == "imex":
            for step in steps:
                q = stepper.step(q, step)
        elif steps:
            # Strang: D(s1/2) B(s1) D((s1+s2)/2) B(s2) ... B(sm) D(sm/2)
            q = stepper.diffuse(q, 0.5 * steps[0])
            for i, step in enumerate(steps):
                q = stepper.react(q, step)
                nxt = steps[i + 1] if i + 1 < len(steps) else 0.0
                q = stepper.diffuse(q, 0.5 * (step + nxt))
        if bar is not None:
            bar.update(target - t0)
        snaps.append(to_tensor(q))
        energies.append(free_energy(q, p, h, periodic=periodic, mask=mask))
    if bar is not None:
        bar.close()
    return snaps, energies
