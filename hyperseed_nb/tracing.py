"""Orientation-aware hyperstreamlines of the major-eigenvector field.

The tensor is interpolated (bilinear in 2-D; the kernels take the five
components so a trilinear 3-D version can follow), its major eigenvector is
computed (compiled closed-form solver), and its sign is aligned with the
previous step and, within a Runge-Kutta step, with the first stage: n and -n are
the same direction. Heun's RK2 by default, RK4 as an option, fixed step in units
of the grid spacing. Each end of every line records why it stopped.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from scipy import ndimage

from ._numba import njit, prange
from ._validation import check_positive, require
from .domain import Domain
from .eigen import _eig3_fast, eigh3
from .errors import FieldError, HyperseedWarning, ParameterError
from .field import check_time_dims, domain_mask, grid_of

STOP_REASONS = (
    "length",  # reached max_length
    "steps",  # reached the maximum number of steps
    "boundary",  # left the domain or the mask
    "degenerate",  # c_l below the threshold (or n out of the plane)
    "defect",  # entered a defect core
    "angle",  # turned more than max_angle in one step
    "loop",  # closed on itself
    "proximity",  # came too close to another line (evenly-spaced placement)
    "seed",  # a one-way seed: this end is the seed itself
)
_LENGTH, _STEPS, _BOUNDARY, _DEGENERATE, _DEFECT, _ANGLE, _LOOP, _PROXIMITY, _SEED = range(9)


# ------------------------------------------------------------------ compiled kernels


@njit(cache=True)
def _bilinear(q, px, py, x0, y0, idx, idy):  # pragma: no cover - compiled
    """The five components at (px, py) (the caller checked it is in the rectangle)."""
    ny, nx = q.shape[1], q.shape[2]
    fx = (px - x0) * idx
    fy = (py - y0) * idy
    j = int(math.floor(fx))
    i = int(math.floor(fy))
    if j >= nx - 1:
        j = nx - 2
    if i >= ny - 1:
        i = ny - 2
    if j < 0:
        j = 0
    if i < 0:
        i = 0
    tx = fx - j
    ty = fy - i
    w00 = (1 - tx) * (1 - ty)
    w01 = tx * (1 - ty)
    w10 = (1 - tx) * ty
    w11 = tx * ty
    c0 = w00 * q[0, i, j] + w01 * q[0, i, j + 1] + w10 * q[0, i + 1, j] + w11 * q[0, i + 1, j + 1]
    c1 = w00 * q[1, i, j] + w01 * q[1, i, j + 1] + w10 * q[1, i + 1, j] + w11 * q[1, i + 1, j + 1]
    c2 = w00 * q[2, i, j] + w01 * q[2, i, j + 1] + w10 * q[2, i + 1, j] + w11 * q[2, i + 1, j + 1]
    c3 = w00 * q[3, i, j] + w01 * q[3, i, j + 1] + w10 * q[3, i + 1, j] + w11 * q[3, i + 1, j + 1]
    c4 = w00 * q[4, i, j] + w01 * q[4, i, j + 1] + w10 * q[4, i + 1, j] + w11 * q[4, i + 1, j + 1]
    return c0, c1, c2, c3, c4


@njit(cache=True)
def _inside(inside, px, py, x0, y0, x1, y1, idx, idy):  # pragma: no cover - compiled
    if not (px >= x0 and px <= x1 and py >= y0 and py <= y1):
        return False
    j = int(math.floor((px - x0) * idx + 0.5))
    i = int(math.floor((py - y0) * idy + 0.5))
    return inside[i, j]


@njit(cache=True)
def _eig_any(xx, xy, yy, xz, yz):  # pragma: no cover - compiled
    """Sorted eigen-pairs (l0, l1, l2, n, m) of Q; exact fast path for in-plane tensors."""
    if xz != 0.0 or yz != 0.0:
        return _eig3_fast(xx, xy, xz, yy, yz, -xx - yy)
    half = 0.5 * (xx - yy)
    r = math.sqrt(half * half + xy * xy)
    mid = 0.5 * (xx + yy)
    lp, lm, lz = mid + r, mid - r, -xx - yy
    if xx >= yy:
        v0, v1 = lp - yy, xy
    else:
        v0, v1 = xy, lp - xx
    nv = math.sqrt(v0 * v0 + v1 * v1)
    if nv == 0.0:
        v0, v1 = 1.0, 0.0
    else:
        v0, v1 = v0 / nv, v1 / nv
    # (lp, v), (lm, v_perp), (lz, z): order them
    if lz >= lp:
        return lz, lp, lm, 0.0, 0.0, 1.0, v0, v1, 0.0
    if lz >= lm:
        return lp, lz, lm, v0, v1, 0.0, 0.0, 0.0, 1.0
    return lp, lm, lz, v0, v1, 0.0, -v1, v0, 0.0


@njit(cache=True)
def _major(xx, xy, yy, xz, yz):  # pragma: no cover - compiled
    """(lambda1 - lambda2, n0, n1, n2) of Q (the unused eigen-data compile away)."""
    l0, l1, _l2, n0, n1, n2, _m0, _m1, _m2 = _eig_any(xx, xy, yy, xz, yz)
    return l0 - l1, n0, n1, n2


@njit(cache=True)
def _direction(q, px, py, x0, y0, idx, idy, rx, ry, cl_stop):  # pragma: no cover
    """In-plane major direction at (px, py), sign-aligned with (rx, ry); code 0 when fine."""
    xx, xy, yy, xz, yz = _bilinear(q, px, py, x0, y0, idx, idy)
    gap, n0, n1, _n2 = _major(xx, xy, yy, xz, yz)
    if not (gap >= cl_stop):
        return 3, 0.0, 0.0
    norm = math.sqrt(n0 * n0 + n1 * n1)
    if norm < 0.1:  # n points out of the plane: no in-plane direction
        return 3, 0.0, 0.0
    n0 /= norm
    n1 /= norm
    if n0 * rx + n1 * ry < 0.0:
        n0 = -n0
        n1 = -n1
    return 0, n0, n1


@njit(cache=True)
def _trace_one(
    q,
    inside,
    geom,
    px,
    py,
    vx,
    vy,
    h,
    max_steps,
    max_len,
    cl_stop,
    cos_max,
    cores,
    rk4,
    out,
    occ,
    occ_geom,
    own,
    occ_radius,
):  # pragma: no cover
    """Trace from (px, py) starting along (vx, vy); points into out; (count, reason)."""
    x0, y0, x1, y1, idx, idy = geom[0], geom[1], geom[2], geom[3], geom[4], geom[5]
    sx, sy = px, py
    out[0, 0] = px
    out[0, 1] = py
    npts = 1
    length = 0.0
    loop_tol = 0.75 * h
    use_occ = occ.shape[0] > 1
    ox0, oy0, oinv = occ_geom[0], occ_geom[1], occ_geom[2]
    for c in range(cores.shape[0]):  # a seed inside a core gives no line
        if (px - cores[c, 0]) ** 2 + (py - cores[c, 1]) ** 2 < cores[c, 2] * cores[c, 2]:
            return 1, 4
    for _ in range(max_steps):
        c1, k1x, k1y = _direction(q, px, py, x0, y0, idx, idy, vx, vy, cl_stop)
        if c1 != 0:
            return npts, c1
        if rk4:
            ax, ay = px + 0.5 * h * k1x, py + 0.5 * h * k1y
            if not _inside(inside, ax, ay, x0, y0, x1, y1, idx, idy):
                return npts, 2
            c2, k2x, k2y = _direction(q, ax, ay, x0, y0, idx, idy, k1x, k1y, cl_stop)
            ax, ay = px + 0.5 * h * k2x, py + 0.5 * h * k2y
            if c2 != 0 or not _inside(inside, ax, ay, x0, y0, x1, y1, idx, idy):
                return npts, 2 if c2 == 0 else c2
            c3, k3x, k3y = _direction(q, ax, ay, x0, y0, idx, idy, k1x, k1y, cl_stop)
            ax, ay = px + h * k3x, py + h * k3y
            if c3 != 0 or not _inside(inside, ax, ay, x0, y0, x1, y1, idx, idy):
                return npts, 2 if c3 == 0 else c3
            c4, k4x, k4y = _direction(q, ax, ay, x0, y0, idx, idy, k1x, k1y, cl_stop)
            if c4 != 0:
                return npts, c4
            dx = (k1x + 2 * k2x + 2 * k3x + k4x) / 6.0
            dy = (k1y + 2 * k2y + 2 * k3y + k4y) / 6.0
        else:
            ax, ay = px + h * k1x, py + h * k1y
            if not _inside(inside, ax, ay, x0, y0, x1, y1, idx, idy):
                return npts, 2
            c2, k2x, k2y = _direction(q, ax, ay, x0, y0, idx, idy, k1x, k1y, cl_stop)
            if c2 != 0:
                return npts, c2
            dx = 0.5 * (k1x + k2x)
            dy = 0.5 * (k1y + k2y)
        dn = math.sqrt(dx * dx + dy * dy)
        if dn < 1e-12:
            return npts, 3
        if npts > 1 and (dx * vx + dy * vy) / dn < cos_max:
            return npts, 5
        nx_, ny_ = px + h * dx, py + h * dy
        if not _inside(inside, nx_, ny_, x0, y0, x1, y1, idx, idy):
            return npts, 2
        for c in range(cores.shape[0]):
            ddx = nx_ - cores[c, 0]
            ddy = ny_ - cores[c, 1]
            if ddx * ddx + ddy * ddy < cores[c, 2] * cores[c, 2]:
                return npts, 4
        if use_occ:
            ci = int((ny_ - oy0) * oinv)
            cj = int((nx_ - ox0) * oinv)
            for a in range(max(ci - occ_radius, 0), min(ci + occ_radius + 1, occ.shape[0])):
                for b in range(max(cj - occ_radius, 0), min(cj + occ_radius + 1, occ.shape[1])):
                    o = occ[a, b]
                    if o != 0 and o != own:
                        return npts, 7
        step_len = h * dn
        px, py = nx_, ny_
        out[npts, 0] = px
        out[npts, 1] = py
        npts += 1
        length += step_len
        vx, vy = dx / dn, dy / dn
        if length > 4 * loop_tol and (px - sx) ** 2 + (py - sy) ** 2 < loop_tol * loop_tol:
            if npts < out.shape[0]:
                out[npts, 0] = sx
                out[npts, 1] = sy
                npts += 1
            return npts, 6
        if length >= max_len:
            return npts, 0
        if npts >= out.shape[0]:
            return npts, 1
    return npts, 1


@njit(cache=True, parallel=True)
def _trace_batch(
    q,
    inside,
    geom,
    seeds,
    starts,
    dirs,
    h,
    max_steps,
    max_len,
    cl_stop,
    cos_max,
    cores,
    rk4,
    fwd,
    bwd,
    nf,
    nb,
    rf,
    rb,
):  # pragma: no cover
    occ = np.zeros((1, 1), dtype=np.int32)
    occ_geom = np.zeros(3)
    for k in prange(seeds.shape[0]):
        px, py = seeds[k, 0], seeds[k, 1]
        vx, vy = starts[k, 0], starts[k, 1]
        n1, r1 = _trace_one(
            q,
            inside,
            geom,
            px,
            py,
            vx,
            vy,
            h,
            max_steps,
            max_len,
            cl_stop,
            cos_max,
            cores,
            rk4,
            fwd[k],
            occ,
            occ_geom,
            0,
            0,
        )
        nf[k] = n1
        rf[k] = r1
        if dirs[k] == 0 and r1 != 6:
            n2, r2 = _trace_one(
                q,
                inside,
                geom,
                px,
                py,
                -vx,
                -vy,
                h,
                max_steps,
                max_len,
                cl_stop,
                cos_max,
                cores,
                rk4,
                bwd[k],
                occ,
                occ_geom,
                0,
                0,
            )
            nb[k] = n2
            rb[k] = r2
        else:
            nb[k] = 1
            rb[k] = 8 if dirs[k] != 0 else 6


@njit(cache=True, parallel=True)
def _frames_kernel(q, geom, pts, offsets, lam, n, m, l):  # pragma: no cover - compiled
    """Eigen-data along each line: n along the travel direction, m continuous, l = n x m."""
    for li in prange(offsets.size - 1):
        a, b = offsets[li], offsets[li + 1]
        pm0, pm1, pm2 = 0.0, 0.0, 0.0
        for k in range(a, b):
            c0, c1, c2, c3, c4 = _bilinear(
                q, pts[k, 0], pts[k, 1], geom[0], geom[1], geom[4], geom[5]
            )
            l0, l1, l2, n0, n1, n2, m0, m1, m2 = _eig_any(c0, c1, c2, c3, c4)
            if k + 1 < b:
                t0, t1 = pts[k + 1, 0] - pts[k, 0], pts[k + 1, 1] - pts[k, 1]
            elif k > a:
                t0, t1 = pts[k, 0] - pts[k - 1, 0], pts[k, 1] - pts[k - 1, 1]
            else:
                t0, t1 = n0, n1
            if n0 * t0 + n1 * t1 < 0.0:
                n0, n1, n2 = -n0, -n1, -n2
            if k > a and m0 * pm0 + m1 * pm1 + m2 * pm2 < 0.0:
                m0, m1, m2 = -m0, -m1, -m2
            pm0, pm1, pm2 = m0, m1, m2
            lam[k, 0] = l0 + 1.0 / 3.0
            lam[k, 1] = l1 + 1.0 / 3.0
            lam[k, 2] = l2 + 1.0 / 3.0
            n[k, 0], n[k, 1], n[k, 2] = n0, n1, n2
            m[k, 0], m[k, 1], m[k, 2] = m0, m1, m2
            l[k, 0] = n1 * m2 - n2 * m1
            l[k, 1] = n2 * m0 - n0 * m2
            l[k, 2] = n0 * m1 - n1 * m0


@njit(cache=True, parallel=True)
def _simplify_kernel(
    pts, offsets, lam, mvec, tol, lam_tol, cos_ang, max_gap, keep, counts
):  # pragma: no cover - compiled
    """Greedy ring selection in one pass per line.

    From the last kept point, points are dropped while the stretch up to the
    candidate has arc length S and total turning T with S * T / 4 <= tol (a bound
    on the distance of every dropped point from the chord), T below the angle,
    lambda_m and lambda_l varying by at most ``lam_tol`` and m turning by less
    than the angle (``cos_ang``) from the last kept point.
    """
    ang = math.acos(cos_ang)
    for li in prange(offsets.size - 1):
        a, b = offsets[li], offsets[li + 1]
        if b - a <= 2:
            for k in range(a, b):
                keep[k] = True
            counts[li] = b - a
            continue
        keep[a] = True
        n_keep = 1
        last = a
        S = 0.0
        T = 0.0
        lo1, hi1, lo2, hi2 = lam[a, 1], lam[a, 1], lam[a, 2], lam[a, 2]
        p0, p1, p2 = 0.0, 0.0, 0.0  # previous segment direction
        k = a + 1
        while k < b:
            d0 = pts[k, 0] - pts[k - 1, 0]
            d1 = pts[k, 1] - pts[k - 1, 1]
            d2 = pts[k, 2] - pts[k - 1, 2]
            dn = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if dn > 0.0:
                d0, d1, d2 = d0 / dn, d1 / dn, d2 / dn
            turn = 0.0
            if k - 1 > last:  # the turn at k - 1 lies inside the stretch
                e0, e1, e2 = d0 - p0, d1 - p1, d2 - p2
                c = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)  # 2 sin(angle / 2)
                turn = c * (1.0 + c * c / 16.0)  # >= the angle for angles below 1 rad
            S2 = S + dn
            T2 = T + turn
            lo1, hi1 = min(lo1, lam[k, 1]), max(hi1, lam[k, 1])
            lo2, hi2 = min(lo2, lam[k, 2]), max(hi2, lam[k, 2])
            mm = mvec[k, 0] * mvec[last, 0] + mvec[k, 1] * mvec[last, 1]
            mm += mvec[k, 2] * mvec[last, 2]
            ok = (
                k - last <= max_gap
                and 0.25 * S2 * T2 <= tol
                and T2 <= ang
                and hi1 - lo1 <= lam_tol
                and hi2 - lo2 <= lam_tol
                and abs(mm) >= cos_ang
            )
            if ok or k - 1 == last:
                S, T = S2, T2
            else:  # keep k - 1 and restart the stretch there
                last = k - 1
                keep[last] = True
                n_keep += 1
                S, T = dn, 0.0
                lo1, hi1 = min(lam[last, 1], lam[k, 1]), max(lam[last, 1], lam[k, 1])
                lo2, hi2 = min(lam[last, 2], lam[k, 2]), max(lam[last, 2], lam[k, 2])
            p0, p1, p2 = d0, d1, d2
            k += 1
        if not keep[b - 1]:
            keep[b - 1] = True
            n_keep += 1
        counts[li] = n_keep


@njit(cache=True, parallel=True)
def _join(fwd, bwd, nf, nb, kept, offsets, pts):  # pragma: no cover - compiled
    """Line k = reversed backward trace (without the seed) + forward trace."""
    for j in prange(kept.size):
        k = kept[j]
        o = offsets[j]
        b = nb[k] - 1
        for i in range(b):
            pts[o + i, 0] = bwd[k, b - i, 0]
            pts[o + i, 1] = bwd[k, b - i, 1]
        for i in range(nf[k]):
            pts[o + b + i, 0] = fwd[k, i, 0]
            pts[o + b + i, 1] = fwd[k, i, 1]


@njit(cache=True, parallel=True)
def _sample_points(q, geom, pts, out):  # pragma: no cover - compiled
    for k in prange(pts.shape[0]):
        c0, c1, c2, c3, c4 = _bilinear(q, pts[k, 0], pts[k, 1], geom[0], geom[1], geom[4], geom[5])
        out[k, 0, 0] = c0
        out[k, 0, 1] = c1
        out[k, 0, 2] = c3
        out[k, 1, 0] = c1
        out[k, 1, 1] = c2
        out[k, 1, 2] = c4
        out[k, 2, 0] = c3
        out[k, 2, 1] = c4
        out[k, 2, 2] = -c0 - c2


# ------------------------------------------------------------------ field preparation


class TraceField:
    """The arrays the kernels need: five components (xx, xy, yy, xz, yz), the inside
    mask, the grid geometry and the bulk linear anisotropy."""

    def __init__(
        self, Q: np.ndarray, x: np.ndarray, y: np.ndarray, mask: np.ndarray | None = None
    ) -> None:
        Q = np.asarray(Q, dtype=float)
        ok = np.isfinite(Q).all(axis=(-1, -2))
        inside = ok if mask is None else (ok & np.asarray(mask, bool))
        if not inside.any():
            raise FieldError("The field has no finite value inside its domain.")
        if not inside.all():  # fill outside with the nearest inside value (no NaN leaks)
            _, (iy, ix) = ndimage.distance_transform_edt(~inside, return_indices=True)
            Q = Q[iy, ix]
        self.q = np.ascontiguousarray(
            np.stack([Q[..., 0, 0], Q[..., 0, 1], Q[..., 1, 1], Q[..., 0, 2], Q[..., 1, 2]])
        )
        self.inside = np.ascontiguousarray(inside)
        self.x, self.y = np.asarray(x, float), np.asarray(y, float)
        dx = (self.x[-1] - self.x[0]) / (len(self.x) - 1)
        dy = (self.y[-1] - self.y[0]) / (len(self.y) - 1)
        self.h = float(min(dx, dy))
        self.geom = np.array([self.x[0], self.y[0], self.x[-1], self.y[-1], 1 / dx, 1 / dy])
        lam, _ = eigh3(Q[inside])
        self.cl_bulk = float(np.median(lam[:, 0] - lam[:, 1]))

    def tensor(self, points: np.ndarray) -> np.ndarray:
        """Bilinearly interpolated Q (N, 3, 3) at points (N, 2)."""
        p = np.ascontiguousarray(np.asarray(points, float).reshape(-1, 2))
        out = np.empty((p.shape[0], 3, 3))
        _sample_points(self.q, self.geom, p, out)
        return out

    def inside_points(self, points: np.ndarray) -> np.ndarray:
        """The domain's nearest-node rule (the kernels' rule) on the finite, masked nodes."""
        return Domain(self.x, self.y, self.inside).inside(points)


def core_stops(defects: Any, l_n: float) -> np.ndarray | None:
    """(K, 3) rows (x, y, radius) of the defect cores lines stop in: radius max(core, l_n)."""
    if defects is None or not len(defects):
        return None
    r = np.maximum(np.nan_to_num(defects.core_radius), l_n)
    return np.column_stack([defects.positions, r])


# ------------------------------------------------------------------ result


@dataclass(frozen=True, eq=False)
class Hyperstreamlines:
    """Polylines in CSR form with per-point tensor data. ``L`` lines, ``P`` points.

    Attributes
    ----------
    points : ndarray (P, 3)
        Positions (z = 0 for 2-D fields).
    offsets : ndarray (L + 1,)
        Line ``k`` is ``points[offsets[k]:offsets[k + 1]]``.
    eigenvalues : ndarray (P, 3)
        Eigenvalues of D = Q + I/3 (decreasing) at each point.
    n, m, l : ndarray (P, 3)
        Eigenvectors: n along the line's direction of travel, m continuous along
        the line, l = n x m.
    seed : ndarray (L,)
        Index of the seed of each line (seeds giving a single point, e.g. inside a
        defect core, give no line).
    stop_start, stop_end : ndarray (L,)
        Why each end stopped (codes into :data:`STOP_REASONS`); a one-way line
        starts at its seed (``"seed"``).
    """

    points: np.ndarray
    offsets: np.ndarray
    eigenvalues: np.ndarray
    n: np.ndarray
    m: np.ndarray
    l: np.ndarray
    seed: np.ndarray
    stop_start: np.ndarray
    stop_end: np.ndarray
    step: float = 0.0
    time: float | None = None

    def __len__(self) -> int:
        return int(self.offsets.size - 1)

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    def line(self, k: int) -> np.ndarray:
        """Points (n_k, 3) of line k."""
        return self.points[self.offsets[k] : self.offsets[k + 1]]

    def lengths(self) -> np.ndarray:
        """Arc length of every line."""
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        cs = np.concatenate([[0.0], np.cumsum(seg)])
        return cs[self.offsets[1:] - 1] - cs[self.offsets[:-1]]

    def _subset(self, keep: np.ndarray, new_counts: np.ndarray, step: float) -> Hyperstreamlines:
        idx = np.flatnonzero(keep)
        offsets = np.concatenate([[0], np.cumsum(new_counts)]).astype(np.int64)

        def take(a: np.ndarray) -> np.ndarray:
            return np.take(a, idx, axis=0)  # (several times faster than a[idx] for rows)

        return Hyperstreamlines(
            take(self.points),
            offsets,
            take(self.eigenvalues),
            take(self.n),
            take(self.m),
            take(self.l),
            self.seed,
            self.stop_start,
            self.stop_end,
            step,
            self.time,
        )

    def simplified(
        self,
        tolerance: float,
        *,
        eigen_tolerance: float | None = None,
        angle: float = 5.0,
        max_gap: int = 32,
    ) -> Hyperstreamlines:
        """Fewer points, every line within ``tolerance`` of its trace (for meshes).

        From each kept point, points are dropped while the stretch has arc length
        S and total turning T (radians) with S * T / 4 <= ``tolerance`` (which
        bounds the distance of every dropped point from the chord), T below
        ``angle``, lambda_m and lambda_l varying by at most ``eigen_tolerance``
        (default: 1 % of the largest lambda_m), m turning by less than ``angle``
        and at most ``max_gap - 1`` points dropped in a row. Both ends of each
        line are kept. Straight, uniform stretches collapse to a few points;
        bends, twists and defect neighbourhoods keep their resolution. The tube
        builder uses this.

        Parameters
        ----------
        tolerance : float
            Largest distance of a dropped point from the simplified line
            (coordinate units); 0 keeps every point.
        eigen_tolerance : float, optional
            Largest change of lambda_m and lambda_l between kept points.
        angle : float
            Largest turn (degrees) of the line and of m between kept points.
        max_gap : int
            Largest index distance between kept points.
        """
        kept = self._simplify_mask(tolerance, eigen_tolerance, angle, max_gap)
        return self if kept is None else self._subset(*kept, self.step)

    def _simplify_mask(
        self, tolerance: float, eigen_tolerance: float | None, angle: float, max_gap: int
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Mask of the points :meth:`simplified` keeps and the new count per line
        (None: all of them)."""
        tolerance = float(tolerance)
        if not np.isfinite(tolerance) or tolerance < 0:
            raise ParameterError(f"tolerance must be a finite number >= 0; got {tolerance!r}.")
        angle = float(angle)
        if not 0 < angle < 90:
            raise ParameterError(f"angle must be in (0, 90) degrees; got {angle!r}.")
        max_gap = int(max_gap)
        if max_gap < 1:
            raise ParameterError(f"max_gap must be >= 1; got {max_gap}.")
        if tolerance == 0 or max_gap == 1 or not self.n_points:
            return None
        if eigen_tolerance is None:
            eigen_tolerance = 0.01 * float(np.max(self.eigenvalues[:, 1]))
        keep = np.zeros(self.n_points, bool)
        counts = np.zeros(len(self), np.int64)
        _simplify_kernel(
            np.ascontiguousarray(self.points),
            np.asarray(self.offsets, np.int64),
            np.ascontiguousarray(self.eigenvalues),
            np.ascontiguousarray(self.m),
            tolerance,
            float(eigen_tolerance),
            math.cos(math.radians(angle)),
            max_gap,
            keep,
            counts,
        )
        return keep, counts

    def reasons(self) -> dict[str, int]:
        """How many line ends stopped for each reason."""
        codes = np.concatenate([self.stop_start, self.stop_end])
        return {STOP_REASONS[c]: int(np.sum(codes == c)) for c in np.unique(codes)}

    def __repr__(self) -> str:
        return (
            f"Hyperstreamlines(lines={len(self)}, points={self.n_points}, stops={self.reasons()})"
        )

    def to_pyvista(self):
        """A pyvista PolyData of lines with point data (eigenvalues, n, m, l)."""
        pv = require("pyvista", extra="viz", purpose="Hyperstreamlines.to_pyvista")
        counts = np.diff(self.offsets)
        cells = np.insert(np.arange(self.n_points), self.offsets[:-1], counts)
        poly = pv.PolyData(self.points.copy(), lines=cells if len(self) else None)
        poly.point_data["eigenvalues"] = self.eigenvalues
        poly.point_data["lambda1"] = self.eigenvalues[:, 0]
        for name in ("n", "m", "l"):
            poly.point_data[name] = getattr(self, name)
        poly.cell_data["seed"] = self.seed
        poly.cell_data["stop_start"] = self.stop_start
        poly.cell_data["stop_end"] = self.stop_end
        return poly


def _frames(field: TraceField, pts: np.ndarray, offsets: np.ndarray):
    """Eigen-data at the points, n along the travel direction, m continuous."""
    P = len(pts)
    lam, n, m, l = (np.empty((P, 3)) for _ in range(4))
    _frames_kernel(
        field.q, field.geom, np.ascontiguousarray(pts), np.asarray(offsets, np.int64), lam, n, m, l
    )
    return lam, n, m, l


def trace_arrays(
    field: TraceField,
    seeds: np.ndarray,
    starts: np.ndarray | None = None,
    directions: np.ndarray | None = None,
    *,
    step: float = 0.5,
    max_length: float | None = None,
    max_steps: int | None = None,
    integrator: str = "rk2",
    cl_stop: float = 0.3,
    max_angle: float = 45.0,
    cores: np.ndarray | None = None,
    time: float | None = None,
) -> Hyperstreamlines:
    """Trace lines from seed points on a prepared :class:`TraceField`.

    Parameters
    ----------
    seeds : ndarray (N, 2)
    starts : ndarray (N, 2), optional
        Initial direction per seed (default: n at the seed).
    directions : ndarray (N,), optional
        1: along ``starts`` only; 0: both ways (default).
    step : float
        Step in grid cells.
    max_length : float, optional
        Per direction, in coordinate units; default the domain diagonal.
    max_steps : int, optional
        Per direction; default ``ceil(max_length / step) + 1``.
    integrator : {"rk2", "rk4"}
    cl_stop : float
        Stop where ``c_l`` drops below ``cl_stop`` times its bulk (median) value.
    max_angle : float
        Stop when the direction turns by more than this (degrees) in one step.
    cores : ndarray (K, 3), optional
        (x, y, radius) of defect cores to stop in.
    """
    if integrator not in ("rk2", "rk4"):
        raise ParameterError(f"Unknown integrator {integrator!r}; expected 'rk2' or 'rk4'.")
    step = check_positive(step, name="step")
    hlen = step * field.h
    x0, y0, x1, y1 = field.geom[:4]
    diag = float(np.hypot(x1 - x0, y1 - y0))
    max_length = check_positive(max_length, name="max_length", allow_none=True) or diag
    if max_steps is None:
        max_steps = int(math.ceil(max_length / hlen)) + 1
    seeds = np.ascontiguousarray(np.asarray(seeds, float).reshape(-1, 2))
    N = seeds.shape[0]
    if starts is None:
        _, vec = eigh3(field.tensor(seeds))
        starts = vec[:, 0, :2]
    starts = np.ascontiguousarray(np.asarray(starts, float).reshape(-1, 2))
    dirs = np.zeros(N, np.int64) if directions is None else np.asarray(directions, np.int64)
    cores = np.zeros((0, 3)) if cores is None else np.ascontiguousarray(cores, dtype=float)
    buf = max_steps + 2
    fwd = np.empty((N, buf, 2))
    bwd = np.empty((N, buf, 2))
    nf = np.zeros(N, np.int64)
    nb = np.zeros(N, np.int64)
    rf = np.zeros(N, np.int64)
    rb = np.zeros(N, np.int64)
    cl_abs = cl_stop * field.cl_bulk
    cos_max = math.cos(math.radians(max_angle))
    if N:
        _trace_batch(
            field.q,
            field.inside,
            field.geom,
            seeds,
            starts,
            dirs,
            hlen,
            max_steps,
            max_length,
            cl_abs,
            cos_max,
            cores,
            integrator == "rk4",
            fwd,
            bwd,
            nf,
            nb,
            rf,
            rb,
        )
    # lines of a single point (seeds in a core or a degenerate spot) are dropped
    kept = np.nonzero((nf + nb - 1) >= 2)[0]
    counts = (nf + nb - 1)[kept]
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    P = int(offsets[-1])
    pts = np.zeros((P, 3))
    # join: reversed backward part (without its seed point) + forward part
    _join(fwd, bwd, nf, nb, kept, offsets, pts)
    rf, rb = rf[kept], rb[kept]
    lam, n, m, l = _frames(field, pts, offsets) if P else (np.zeros((0, 3)),) * 4
    return Hyperstreamlines(
        pts, offsets, lam, n, m, l, kept, rb.copy(), rf.copy(), float(step), time
    )


def hyperstreamlines(
    ds: xr.Dataset,
    seeds: Any = None,
    *,
    spacing: float | None = None,
    method: str = "topological",
    step: float = 0.5,
    max_length: float | None = None,
    integrator: str = "rk2",
    cl_stop: float = 0.3,
    max_angle: float = 45.0,
    stop_at_defects: bool = True,
    on_outside: str = "warn",
    **seed_options: Any,
) -> Hyperstreamlines | list[Hyperstreamlines]:
    """Hyperstreamlines of a validated field.

    Parameters
    ----------
    ds : xarray.Dataset
        The field (a ``t`` dim gives a list, one per snapshot).
    seeds : Seeds or array (N, 2), optional
        Seed points; with ``spacing`` instead they are computed by ``method``.
    spacing : float, optional
        l_s for the seeding (see :func:`hyperseed_nb.seeding.seeds`); ``method="evenly"``
        runs the Jobard-Lefer placement instead.
    step : float
        Integration step in grid cells (default 0.5).
    max_length : float, optional
        Maximum length per direction, in coordinate units (default: domain diagonal).
    integrator : {"rk2", "rk4"}
    cl_stop : float
        Stop where c_l < cl_stop x bulk c_l.
    max_angle : float
        Maximum turn per step, degrees.
    stop_at_defects : bool
        Stop inside the cores of the detected defects (radius: max(core radius, l_n)).
    on_outside : {"warn", "raise"}
        Seeds outside the domain: skipped with a warning naming them, or an error.
    **seed_options
        Passed to the seeding (vertex_radius, edge_ratio, rng, ...).
    """
    from .defects import defects as detect
    from .seeding import Seeds
    from .seeding import seeds as make_seeds

    if on_outside not in ("warn", "raise"):
        raise ParameterError(f"on_outside must be 'warn' or 'raise'; got {on_outside!r}.")
    step = check_positive(step, name="step")
    check_positive(max_length, name="max_length", allow_none=True)
    Q = ds["Q"]
    lead = Q.dims[:-4]
    check_time_dims(Q, "hyperstreamlines()")
    g = grid_of(ds)
    mask = domain_mask(ds) if "mask" in ds.variables else None
    arrays = [np.asarray(Q.values)] if not lead else list(np.asarray(Q.values))
    times = [None] if not lead else [float(t) for t in ds["t"].values]
    if seeds is None and spacing is None:
        raise ParameterError("Give seeds (a Seeds result or an (N, 2) array) or spacing=l_s.")
    needs_defects = stop_at_defects or (seeds is None and method in ("topological", "random"))
    found = None
    if needs_defects:
        found = seed_options.pop("defects", None)
        if found is None:  # (an empty Defects is falsy: test for None)
            found = detect(ds)
        found = found if isinstance(found, list) else [found] * len(arrays)
    ln = float(ds.attrs.get("l_n", 2 * g.h))
    stops = [
        core_stops(d, ln) if stop_at_defects else None for d in (found or [None] * len(arrays))
    ]
    if seeds is None and method == "evenly":
        from .evenly import evenly_spaced

        out = [
            evenly_spaced(
                TraceField(q, g.x, g.y, mask),
                spacing,
                step=step,
                max_length=max_length,
                integrator=integrator,
                cl_stop=cl_stop,
                max_angle=max_angle,
                cores=c,
                time=t,
            )
            for q, t, c in zip(arrays, times, stops)
        ]
        return out if lead else out[0]
    if seeds is None:
        seeds = make_seeds(ds, spacing, method=method, defects=found, **seed_options)
    seed_list = seeds if isinstance(seeds, list) else [seeds] * len(arrays)
    out = []
    for k, (q, t) in enumerate(zip(arrays, times)):
        field = TraceField(q, g.x, g.y, mask)
        sd = seed_list[k]
        if isinstance(sd, Seeds):
            pts, starts, dirs = sd.points, sd.start_vector, sd.direction
        else:
            pts = np.asarray(sd, dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2:
                raise ParameterError(
                    f"seeds must be a Seeds result or an (N, 2) array; got shape {pts.shape}."
                )
            starts, dirs = None, None
        ok = field.inside_points(pts)
        if not ok.all():
            bad = np.nonzero(~ok)[0]
            msg = (
                f"{bad.size} of {len(pts)} seeds lie outside the domain (indices "
                f"{bad[:10].tolist()}{'...' if bad.size > 10 else ''}); "
            )
            if on_outside == "raise":
                raise ParameterError(msg + "move them inside or pass on_outside='warn'.")
            warnings.warn(msg + "they are skipped.", HyperseedWarning, stacklevel=2)
        idx = np.nonzero(ok)[0]
        lines = trace_arrays(
            field,
            pts[idx],
            None if starts is None else starts[idx],
            None if dirs is None else dirs[idx],
            step=step,
            max_length=max_length,
            integrator=integrator,
            cl_stop=cl_stop,
            max_angle=max_angle,
            cores=stops[k],
            time=t,
        )
        out.append(
            Hyperstreamlines(
                lines.points,
                lines.offsets,
                lines.eigenvalues,
                lines.n,
                lines.m,
                lines.l,
                idx[lines.seed],
                lines.stop_start,
                lines.stop_end,
                lines.step,
                t,
            )
        )
    return out if lead else out[0]
