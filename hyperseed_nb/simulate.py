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
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.fft as sfft
import xarray as xr
from scipy import ndimage

from ._numba import njit, prange
from ._validation import check_choice, check_positive
from .errors import HyperseedWarning, ParameterError
from .field import from_arrays

DOMAINS = ("square", "disk")
BOUNDARIES = ("periodic", "dirichlet")
ANCHORINGS = ("homeotropic", "planar", "uniform", "free")
INITIALS = ("uniform", "random", "defects")
SCHEMES = ("strang", "imex")
# pocketfft's threads gain nothing at these sizes and compete with numba's (measured:
# a 256^2 transform pair takes the same 2.5 ms on 1 or 2 workers, 3.2 ms beside numba)
_FFT_WORKERS = 1


@dataclass(frozen=True)
class LdGParameters:
    """Landau-de Gennes constants (dimensionless; defaults give a nematic with S0 ~ 0.59)."""

    a: float = -1.0
    b: float = 2.0
    c: float = 6.0
    L1: float = 4e-4
    Gamma: float = 1.0

    @property
    def l_n(self) -> float:
        """Nematic correlation length ``sqrt(L1 / |a|)``."""
        return math.sqrt(self.L1 / abs(self.a))

    @property
    def S0(self) -> float:
        """Uniaxial bulk minimum ``(b + sqrt(b^2 - 24 a c)) / (4 c)`` of Q = S (nn - I/3)."""
        return (self.b + math.sqrt(self.b**2 - 24.0 * self.a * self.c)) / (4.0 * self.c)

    @property
    def tau(self) -> float:
        """Bulk relaxation time ``1 / (Gamma |a|)``."""
        return 1.0 / (self.Gamma * abs(self.a))

    def lipschitz(self, qnorm: float | None = None) -> float:
        """Bound of the bulk-force derivative for |Q| <= qnorm (default: 1.2 x bulk |Q|)."""
        q = 1.2 * self.S0 * math.sqrt(2.0 / 3.0) if qnorm is None else qnorm
        return abs(self.a) + 2.0 * abs(self.b) * q + 3.0 * self.c * q * q

    def bulk_energy(self, S: float) -> float:
        """Bulk free-energy density of the uniaxial Q = S (nn - I/3)."""
        return self.a * S**2 / 3 - 2 * self.b * S**3 / 27 + self.c * S**4 / 9

    def check(self) -> LdGParameters:
        """Raise ParameterError unless the constants give a stable nematic phase."""
        if not (self.L1 > 0 and math.isfinite(self.L1)):
            raise ParameterError(
                f"L1 must be > 0 (elastic constant); got {self.L1}. Use e.g. L1 = |a| l_n^2."
            )
        if not (self.Gamma > 0):
            raise ParameterError(f"Gamma must be > 0 (kinetic coefficient); got {self.Gamma}.")
        if not (self.c > 0):
            raise ParameterError(f"c must be > 0 for a bounded free energy; got {self.c}.")
        if self.a == 0 or self.b**2 - 24.0 * self.a * self.c <= 0:
            raise ParameterError(
                f"a={self.a}, b={self.b}, c={self.c} give no nematic minimum (need a < 0 or "
                "b^2 > 24 a c). Use the defaults a=-1, b=2, c=6."
            )
        if self.bulk_energy(self.S0) >= 0:
            raise ParameterError(
                f"a={self.a}, b={self.b}, c={self.c} give an isotropic equilibrium (the nematic "
                "free energy is not below the isotropic one: a must be < b^2/(27 c)). "
                "Lower a."
            )
        return self


# ---------------------------------------------------------------- kernels on 5 components


@njit(cache=True)
def _max_norm(q):  # pragma: no cover - compiled
    """max over the grid of |Q| (Frobenius) from the five components."""
    ny, nx = q.shape[1], q.shape[2]
    best = np.zeros(ny)
    for i in range(ny):
        m = 0.0
        for j in range(nx):
            xx = q[0, i, j]
            yy = q[2, i, j]
            zz = -xx - yy
            t = (
                xx * xx
                + yy * yy
                + zz * zz
                + 2.0 * (q[1, i, j] ** 2 + q[3, i, j] ** 2 + q[4, i, j] ** 2)
            )
            if t > m:
                m = t
        best[i] = m
    return math.sqrt(best.max())


@njit(cache=True)
def _bulk_rhs(q, out, a, b, c, G, inv_dt_k):  # pragma: no cover - compiled
    """out = (1/dt + kappa) q - Gamma * bulk_force(q), componentwise (5, ny, nx)."""
    ny, nx = q.shape[1], q.shape[2]
    for i in range(ny):
        for j in range(nx):
            xx = q[0, i, j]
            xy = q[1, i, j]
            yy = q[2, i, j]
            xz = q[3, i, j]
            yz = q[4, i, j]
            zz = -xx - yy
            tr2 = xx * xx + yy * yy + zz * zz + 2.0 * (xy * xy + xz * xz + yz * yz)
            s_xx = xx * xx + xy * xy + xz * xz - tr2 / 3.0
            s_xy = xx * xy + xy * yy + xz * yz
            s_xz = xx * xz + xy * yz + xz * zz
            s_yy = xy * xy + yy * yy + yz * yz - tr2 / 3.0
            s_yz = xy * xz + yy * yz + yz * zz
            lin = a + c * tr2
            out[0, i, j] = inv_dt_k * xx - G * (lin * xx - b * s_xx)
            out[1, i, j] = inv_dt_k * xy - G * (lin * xy - b * s_xy)
            out[2, i, j] = inv_dt_k * yy - G * (lin * yy - b * s_yy)
            out[3, i, j] = inv_dt_k * xz - G * (lin * xz - b * s_xz)
            out[4, i, j] = inv_dt_k * yz - G * (lin * yz - b * s_yz)


@njit(cache=True, inline="always", fastmath=True)
def _force(xx, xy, yy, xz, yz, a, b, c):  # pragma: no cover - compiled
    zz = -xx - yy
    tr2 = xx * xx + yy * yy + zz * zz + 2.0 * (xy * xy + xz * xz + yz * yz)
    lin = a + c * tr2
    return (
        lin * xx - b * (xx * xx + xy * xy + xz * xz - tr2 / 3.0),
        lin * xy - b * (xx * xy + xy * yy + xz * yz),
        lin * yy - b * (xy * xy + yy * yy + yz * yz - tr2 / 3.0),
        lin * xz - b * (xx * xz + xy * yz + xz * zz),
        lin * yz - b * (xy * xz + yy * yz + yz * zz),
    )


@njit(cache=True, parallel=True, fastmath=True)
def _react(q, dt, nsub, a, b, c, G):  # pragma: no cover - compiled
    """In place: integrate dq/dt = -G force(q) pointwise over dt with nsub RK4 steps."""
    ny, nx = q.shape[1], q.shape[2]
    hs = dt / nsub
    for i in prange(ny):
        for j in range(nx):
            u0 = q[0, i, j]
            u1 = q[1, i, j]
            u2 = q[2, i, j]
            u3 = q[3, i, j]
            u4 = q[4, i, j]
            for _ in range(nsub):
                k0, k1, k2, k3, k4 = _force(u0, u1, u2, u3, u4, a, b, c)
                m0, m1, m2, m3, m4 = _force(
                    u0 - 0.5 * hs * G * k0,
                    u1 - 0.5 * hs * G * k1,
                    u2 - 0.5 * hs * G * k2,
                    u3 - 0.5 * hs * G * k3,
                    u4 - 0.5 * hs * G * k4,
                    a,
                    b,
                    c,
                )
                n0, n1, n2, n3, n4 = _force(
                    u0 - 0.5 * hs * G * m0,
                    u1 - 0.5 * hs * G * m1,
                    u2 - 0.5 * hs * G * m2,
                    u3 - 0.5 * hs * G * m3,
                    u4 - 0.5 * hs * G * m4,
                    a,
                    b,
                    c,
                )
                r0, r1, r2, r3, r4 = _force(
                    u0 - hs * G * n0,
                    u1 - hs * G * n1,
                    u2 - hs * G * n2,
                    u3 - hs * G * n3,
                    u4 - hs * G * n4,
                    a,
                    b,
                    c,
                )
                w = hs * G / 6.0
                u0 -= w * (k0 + 2.0 * m0 + 2.0 * n0 + r0)
                u1 -= w * (k1 + 2.0 * m1 + 2.0 * n1 + r1)
                u2 -= w * (k2 + 2.0 * m2 + 2.0 * n2 + r2)
                u3 -= w * (k3 + 2.0 * m3 + 2.0 * n3 + r3)
                u4 -= w * (k4 + 2.0 * m4 + 2.0 * n4 + r4)
            q[0, i, j] = u0
            q[1, i, j] = u1
            q[2, i, j] = u2
            q[3, i, j] = u3
            q[4, i, j] = u4


def bulk_force(q: np.ndarray, p: LdGParameters) -> np.ndarray:
    """``[df_bulk/dQ]^{ST}`` on the five components ``q`` (5, ...); reference numpy version."""
    xx, xy, yy, xz, yz = q
    zz = -xx - yy
    tr2 = xx**2 + yy**2 + zz**2 + 2 * (xy**2 + xz**2 + yz**2)
    sq = np.stack(
        [
            xx * xx + xy * xy + xz * xz - tr2 / 3,
            xx * xy + xy * yy + xz * yz,
            xy * xy + yy * yy + yz * yz - tr2 / 3,
            xx * xz + xy * yz + xz * zz,
            xy * xz + yy * yz + yz * zz,
        ]
    )
    return (p.a + p.c * tr2) * q - p.b * sq


def to_components(Q: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (5, ...) = (Qxx, Qxy, Qyy, Qxz, Qyz): in-plane ones first."""
    return np.stack([Q[..., 0, 0], Q[..., 0, 1], Q[..., 1, 1], Q[..., 0, 2], Q[..., 1, 2]])


def to_tensor(q: np.ndarray) -> np.ndarray:
    """(5, ...) -> (..., 3, 3)."""
    xx, xy, yy, xz, yz = q
    zz = -xx - yy
    return np.stack(
        [np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2
    )


def free_energy(
    q: np.ndarray,
    p: LdGParameters,
    h: float,
    *,
    periodic: bool,
    mask: np.ndarray | None = None,
) -> float:
    """Discrete free energy: bulk density times h^2 plus L1/2 sum over grid edges |dQ|^2.

    With a mask, points inside count for the bulk, and edges with at least one
    end inside count for the elastic part (the outside values act as Dirichlet data).
    """
    xx, xy, yy, xz, yz = q
    zz = -xx - yy
    tr2 = xx**2 + yy**2 + zz**2 + 2 * (xy**2 + xz**2 + yz**2)
    # tr(Q^3) = 3 det(Q) for a traceless Q
    tr3 = 3.0 * (xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz))
    f = p.a / 2 * tr2 - p.b / 3 * tr3 + p.c / 4 * tr2**2
    w = np.ones(xx.shape) if mask is None else mask.astype(float)
    bulk = float(np.sum(f * w)) * h * h

    def edge_sum(axis: int) -> float:
        if periodic:
            d = q - np.roll(q, -1, axis=axis + 1)
            ew = np.maximum(w, np.roll(w, -1, axis=axis))
        else:
            sl_a = [slice(None)] * 3
            sl_b = [slice(None)] * 3
            sl_a[axis + 1] = slice(0, -1)
            sl_b[axis + 1] = slice(1, None)
            d = q[tuple(sl_a)] - q[tuple(sl_b)]
            wa = [slice(None)] * 2
            wb = [slice(None)] * 2
            wa[axis] = slice(0, -1)
            wb[axis] = slice(1, None)
            ew = np.maximum(w[tuple(wa)], w[tuple(wb)])
        dxx, dxy, dyy, dxz, dyz = d
        # |dQ|^2 over the 9 entries, with dQzz = -(dQxx + dQyy)
        sq = 2.0 * (dxx**2 + dyy**2 + dxx * dyy + dxy**2 + dxz**2 + dyz**2)
        return float(np.sum(sq * ew))

    elastic = 0.5 * p.L1 * (edge_sum(0) + edge_sum(1))
    return bulk + elastic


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


class _Stepper:
    """One time step of the gradient flow on the five components (5, ny, nx).

    The Laplacian is diagonal in the
    basis of the transform: rfft2 for periodic squares, DST-I of the interior for
    fixed (Dirichlet) edges. Points in ``hold`` are reset to ``hold_values``
    after every step (strong anchoring outside a mask); ``free_index`` copies
    the nearest interior value outward (free anchoring).
    """

    def __init__(self, p, shape, h, periodic, scheme, hold=None, hold_values=None, free_index=None):
        self.p = p
        self.h = h
        self.periodic = periodic
        self.scheme = scheme
        self.hold = hold
        self.hold_values = hold_values
        self.free_index = free_index
        self.shape = shape
        ny, nx = shape
        if periodic:
            ky = 2 - 2 * np.cos(2 * np.pi * np.fft.fftfreq(ny))
            kx = 2 - 2 * np.cos(2 * np.pi * np.arange(nx // 2 + 1) / nx)
        else:
            ky = 2 - 2 * np.cos(np.pi * np.arange(1, ny - 1) / (ny - 1))
            kx = 2 - 2 * np.cos(np.pi * np.arange(1, nx - 1) / (nx - 1))
        self.lam = (ky[:, None] + kx[None, :]) / (h * h)
        self._coef = {}
        self._w = None  # harmonic lift of fixed edge values
        self.buf = np.empty((5,) + shape)
        self.out = [np.zeros((5,) + shape), np.zeros((5,) + shape)]  # ping-pong outputs

    # -- transforms of the unknowns (all points if periodic, the interior otherwise)
    def _fwd(self, a):
        if self.periodic:
            return sfft.rfft2(a, axes=(1, 2), workers=_FFT_WORKERS)
        return sfft.dstn(a[:, 1:-1, 1:-1], type=1, axes=(1, 2), workers=_FFT_WORKERS)

    def _inv(self, ah, out, q):
        if self.periodic:
            out[:] = sfft.irfft2(
                ah, s=self.shape, axes=(1, 2), workers=_FFT_WORKERS, overwrite_x=True
            )
        else:
            out[:] = q[: out.shape[0]]
            out[:, 1:-1, 1:-1] = sfft.idstn(
                ah, type=1, axes=(1, 2), workers=_FFT_WORKERS, overwrite_x=True
            )

    def _add_edges(self, rhs, q, weight):
        """Add weight * (edge neighbours) to the interior rows next to fixed edges."""
        if self.periodic:
            return
        rhs[:, 1, 1:-1] += weight * q[:, 0, 1:-1]
        rhs[:, -2, 1:-1] += weight * q[:, -1, 1:-1]
        rhs[:, 1:-1, 1] += weight * q[:, 1:-1, 0]
        rhs[:, 1:-1, -2] += weight * q[:, 1:-1, -1]

    def _imex_coef(self, dt, qnorm):
        # kappa >= L/2 - 1/dt (L: bulk Lipschitz bound at the current |Q|) makes the step
        # energy-stable; rounded up to a power of 2 so the operator is rarely rebuilt
        p = self.p
        need = 0.5 * p.lipschitz(qnorm) - 1.0 / (p.Gamma * dt)
        kappa = 0.0 if need <= 0 else 2.0 ** math.ceil(math.log2(need))
        key = ("imex", dt, kappa)
        if key not in self._coef:
            inv_dt_k = 1.0 / dt + p.Gamma * kappa
            self._coef[key] = (inv_dt_k, 1.0 / (inv_dt_k + p.Gamma * p.L1 * self.lam))
        return self._coef[key]

    def _lift(self, q):
        """Discrete-harmonic extension of the fixed edge values (Dirichlet squares)."""
        if self._w is None:
            rhs = np.zeros_like(q)
            self._add_edges(rhs, q, 1.0 / (self.h * self.h))
            w = q.copy()
            w[:, 1:-1, 1:-1] = sfft.idstn(
                self._fwd(rhs) / self.lam, type=1, axes=(1, 2), workers=_FFT_WORKERS
            )
            self._w = w
        return self._w

    def diffuse(self, q, tau):
        """Exact solution of dq/dt = Gamma L1 lap_h(q) over tau (fixed edges held)."""
        if tau <= 0:
            return q
        p = self.p
        key = ("heat", tau)
        if key not in self._coef:
            self._coef[key] = np.exp(-p.Gamma * p.L1 * self.lam * tau)
        E = self._coef[key]
        comps = slice(0, 3) if not q[3:].any() else slice(0, 5)
        qn = self.out[0] if self.out[0] is not q else self.out[1]
        qn[3:] = 0.0
        if self.periodic:
            self._inv(self._fwd(q[comps]) * E, qn[comps], q)
        else:
            w = self._lift(q)
            self._inv(self._fwd(q[comps] - w[comps]) * E, qn[comps], q)
            qn[comps, 1:-1, 1:-1] += w[comps, 1:-1, 1:-1]
        return self._constrain(qn)

    def react(self, q, dt):
        """In place: the pointwise bulk relaxation over dt (RK4, substeps for stability)."""
        p = self.p
        # RK4 is stable for h lambda < 2.78 on the real axis; lambda <= the Lipschitz bound
        nsub = max(1, math.ceil(dt * p.Gamma * p.lipschitz(_max_norm(q)) / 2.7))
        _react(q, dt, nsub, p.a, p.b, p.c, p.Gamma)
        return self._constrain(q)

    def _constrain(self, q):
        if self.hold is not None:
            q[:, self.hold] = self.hold_values
        if self.free_index is not None:
            iy, ix = self.free_index
            q[:] = q[:, iy, ix]
        return q

    def step(self, q, dt):
        """One linearly-implicit stabilised Euler step ("imex")."""
        p = self.p
        rhs = self.buf
        comps = slice(0, 3) if not q[3:].any() else slice(0, 5)
        qn = self.out[0] if self.out[0] is not q else self.out[1]
        qn[3:] = 0.0
        inv_dt_k, denom = self._imex_coef(dt, _max_norm(q))
        _bulk_rhs(q, rhs, p.a, p.b, p.c, p.Gamma, inv_dt_k)
        self._add_edges(rhs, q, p.Gamma * p.L1 / (self.h * self.h))
        self._inv(self._fwd(rhs[comps]) * denom, qn[comps], q)
        return self._constrain(qn)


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
            stacklevel=2,
        )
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

    if periodic:
        x = (np.arange(nx) + 0.5) * h
        y = (np.arange(ny) + 0.5) * h
    elif domain == "disk":
        x = (np.arange(nx) - (nx - 1) / 2) * h
        y = (np.arange(ny) - (ny - 1) / 2) * h
    else:
        x = np.arange(nx) * h
        y = np.arange(ny) * h
    X, Y = np.meshgrid(x, y)
    center = (0.5 * (x[0] + x[-1]), 0.5 * (y[0] + y[-1]))
    S0 = p.S0

    # initial condition
    if isinstance(initial, str):
        if initial == "uniform":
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
    else:
        Q0 = np.asarray(initial, dtype=float)
        if Q0.shape != (ny, nx, 3, 3):
            raise ParameterError(
                f"An initial Q array must have shape {(ny, nx, 3, 3)}; got {Q0.shape}."
            )
        q = to_components(0.5 * (Q0 + np.swapaxes(Q0, -1, -2)))
    q = np.ascontiguousarray(q, dtype=float)

    hold = hold_values = free_index = None
    user_mask_given = mask is not None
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
    stepper = _Stepper(p, (ny, nx), h, periodic, scheme, hold, hold_values, free_index)

    snaps, energies = [], []
    bar = None
    if progress:
        try:
            from tqdm.auto import tqdm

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

    attrs = {
        "a": p.a,
        "b": p.b,
        "c": p.c,
        "L1": p.L1,
        "Gamma": p.Gamma,
        "l_n": p.l_n,
        "S0": S0,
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
