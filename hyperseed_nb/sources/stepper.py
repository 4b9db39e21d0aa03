"""Time stepping of the gradient flow on five Q components (FFT/DST diffusion, RK4 bulk)."""

from __future__ import annotations

import math

import numpy as np

from .ldg import _bulk_rhs, _max_norm, _react

# pocketfft's threads gain nothing at these sizes and compete with numba's (measured:
# a 256^2 transform pair takes the same 2.5 ms on 1 or 2 workers, 3.2 ms beside numba)
_FFT_WORKERS = 1


class Stepper:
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
        import scipy.fft as sfft

        if self.periodic:
            return sfft.rfft2(a, axes=(1, 2), workers=_FFT_WORKERS)
        return sfft.dstn(a[:, 1:-1, 1:-1], type=1, axes=(1, 2), workers=_FFT_WORKERS)

    def _inv(self, ah, out, q):
        import scipy.fft as sfft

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
        import scipy.fft as sfft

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
