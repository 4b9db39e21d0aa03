"""Smooth interpolation of the tensor field at arbitrary points (cubic B-splines).

Used where a smooth n(s) matters (the seed weights w = 1 - |t.n| integrated
along curves). The tensor is interpolated, then eigen-decomposed, so the sign
ambiguity of n never enters the interpolation.
"""

from __future__ import annotations

import numpy as np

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
    NaN outside a non-periodic box). ``Q`` is (nz, ny, nx, 3, 3) with no NaN."""
    from scipy import ndimage

    p = np.asarray(points, float).reshape(-1, 3)
    u = np.stack(
        [
            (p[:, 2] - ctx.z[0]) / ctx.dz,
            (p[:, 1] - ctx.y[0]) / ctx.dy,
            (p[:, 0] - ctx.x[0]) / ctx.dx,
        ]
    )
    mode = "grid-wrap" if ctx.periodic else "nearest"
    out = np.empty((p.shape[0], 3, 3))
    for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
        v = ndimage.map_coordinates(Q[..., a, b], u, order=1, mode=mode)
        out[:, a, b] = out[:, b, a] = v
    if not ctx.periodic:
        n = np.array(ctx.shape)[:, None]
        outside = np.any((u < -1e-9) | (u > n - 1 + 1e-9), axis=0)
        out[outside] = np.nan
    return out
