"""The Landau-de Gennes model on five Q components: parameters, bulk kernels, free energy.

Components are stored in the order (Qxx, Qxy, Qyy, Qxz, Qyz); Qzz = -Qxx - Qyy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._numba import njit, parallel_for
from ..errors import ParameterError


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


def _react(q, dt, nsub, a, b, c, G) -> None:
    """:func:`_react_rows` over ``range(q.shape[1])``, in parallel."""
    parallel_for(_react_rows, q.shape[1], q, dt, nsub, a, b, c, G, grain=4)


@njit(cache=True, fastmath=True)
def _react_rows(q, dt, nsub, a, b, c, G, i0, i1):  # pragma: no cover - compiled
    """In place: integrate dq/dt = -G force(q) pointwise over dt with nsub RK4 steps."""
    nx = q.shape[2]
    hs = dt / nsub
    for i in range(i0, i1):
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
