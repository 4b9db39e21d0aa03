"""Smooth interpolation of the tensor field at arbitrary points (cubic B-splines).

Used where a smooth n(s) matters (the seed weights w = 1 - |t.n| integrated
along curves). The tensor is interpolated, then eigen-decomposed, so the sign
ambiguity of n never enters the interpolation.
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit, parallel_for
from .eigen import eigh3

_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2))


def fill_outside(Q: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """Q with every node outside ``inside`` set to its nearest inside node, so that
    interpolation near a wall never reads NaN or the values beyond it."""
    from scipy import ndimage

    if inside.all():
        return Q
    _, (iy, ix) = ndimage.distance_transform_edt(~inside, return_indices=True)
    return Q[iy, ix]


class TensorInterpolator:
    """Cubic B-spline interpolation of Q (ny, nx, 3, 3) on the grid (x, y).

    Values outside the mask (or non-finite) are replaced by the nearest inside
    value before the spline prefilter, so NaNs never spread.
    """

    def __init__(
        self, Q: np.ndarray, x: np.ndarray, y: np.ndarray, mask: np.ndarray | None = None
    ) -> None:
        from scipy import ndimage

        Q = np.asarray(Q, dtype=float)
        ok = np.isfinite(Q).all(axis=(-1, -2))
        if mask is not None:
            ok &= np.asarray(mask, bool)
        Q = fill_outside(Q, ok)
        self.x0, self.y0 = float(x[0]), float(y[0])
        self.dx = float((x[-1] - x[0]) / (len(x) - 1))
        self.dy = float((y[-1] - y[0]) / (len(y) - 1))
        self.coef = [
            ndimage.spline_filter(Q[..., i, j], order=3, mode="nearest") for i, j in _PAIRS
        ]

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Q at points (N, 2) -> (N, 3, 3), symmetric and traceless."""
        from scipy import ndimage

        p = np.asarray(points, dtype=float).reshape(-1, 2)
        coords = np.vstack([(p[:, 1] - self.y0) / self.dy, (p[:, 0] - self.x0) / self.dx])
        v = [
            ndimage.map_coordinates(c, coords, order=3, mode="nearest", prefilter=False)
            for c in self.coef
        ]
        xx, xy, xz, yy, yz = v
        out = np.empty((p.shape[0], 3, 3))
        out[:, 0, 0], out[:, 0, 1], out[:, 0, 2] = xx, xy, xz
        out[:, 1, 0], out[:, 1, 1], out[:, 1, 2] = xy, yy, yz
        out[:, 2, 0], out[:, 2, 1], out[:, 2, 2] = xz, yz, -xx - yy
        return out

    def major(self, points: np.ndarray) -> np.ndarray:
        """Major eigenvector n (N, 3) at points."""
        _, vec = eigh3(self(points))
        return vec[:, 0, :]


def sample_q3d(Q: np.ndarray, ctx, points: np.ndarray) -> np.ndarray:
    """Trilinear Q (k, 3, 3) at points (k, 3) of a 3-D field (wrapping periodic fields;
    NaN outside a non-periodic box, where the nearest wall's values are used up to it).
    ``Q`` is (nz, ny, nx, 3, 3) with no NaN."""
    p = np.ascontiguousarray(np.asarray(points, float).reshape(-1, 3))
    geo = np.array(
        [ctx.x[0], ctx.y[0], ctx.z[0], 1.0 / ctx.dx, 1.0 / ctx.dy, 1.0 / ctx.dz],
        dtype=float,
    )
    out = np.empty((p.shape[0], 3, 3))
    Qc = np.ascontiguousarray(Q, dtype=float)
    parallel_for(_trilinear_q, len(p), Qc, geo, bool(ctx.periodic), p, out, grain=4096)
    return out


@njit(cache=True)
def _trilinear_q(Q, geo, periodic, pts, out, i0, i1):  # pragma: no cover - compiled
    """One node's nine components side by side: the eight corners read eight short runs
    (map_coordinates on each strided component took 0.1 s per 100k points)."""
    nz, ny, nx = Q.shape[0], Q.shape[1], Q.shape[2]
    for k in range(i0, i1):
        u = (pts[k, 0] - geo[0]) * geo[3]
        v = (pts[k, 1] - geo[1]) * geo[4]
        w = (pts[k, 2] - geo[2]) * geo[5]
        if periodic:
            u, v, w = u % nx, v % ny, w % nz
        elif (
            u < -1e-9 or u > nx - 1 + 1e-9 or v < -1e-9 or v > ny - 1 + 1e-9
            or w < -1e-9 or w > nz - 1 + 1e-9
        ):  # fmt: skip
            for a in range(3):
                for b in range(3):
                    out[k, a, b] = np.nan
            continue
        i0, i1, tx = _corner(u, nx, periodic)
        j0, j1, ty = _corner(v, ny, periodic)
        l0, l1, tz = _corner(w, nz, periodic)
        for a in range(3):
            for b in range(a, 3):
                c00 = (1 - tx) * Q[l0, j0, i0, a, b] + tx * Q[l0, j0, i1, a, b]
                c01 = (1 - tx) * Q[l0, j1, i0, a, b] + tx * Q[l0, j1, i1, a, b]
                c10 = (1 - tx) * Q[l1, j0, i0, a, b] + tx * Q[l1, j0, i1, a, b]
                c11 = (1 - tx) * Q[l1, j1, i0, a, b] + tx * Q[l1, j1, i1, a, b]
                c0 = (1 - ty) * c00 + ty * c01
                c1 = (1 - ty) * c10 + ty * c11
                val = (1 - tz) * c0 + tz * c1
                out[k, a, b] = val
                out[k, b, a] = val


@njit(cache=True)
def _corner(u, n, periodic):  # pragma: no cover - compiled
    """(lower node, upper node, fraction) of coordinate u in cells along an axis of n
    nodes: wrapped, or clamped to the last cell (the nearest wall's values)."""
    if periodic:
        i = int(math.floor(u))
        if i >= n:
            i = n - 1
        return i, (i + 1) % n, u - i
    if n == 1:
        return 0, 0, 0.0
    u = min(max(u, 0.0), n - 1.0)
    i = min(int(math.floor(u)), n - 2)
    return i, i + 1, u - i
