"""The arrays the tracer kernels read, prepared once per snapshot."""

from __future__ import annotations

import math

import numpy as np

from ..errors import FieldError
from ..field.context import FieldContext, inside_points
from ..field.eigen import IN_PLANE_MIN, eigh3
from ..field.interpolate import fill_outside
from .kernels import _major_point, sample_points
from .layout import GRID2


class TraceField:
    """Q's independent components, the inside mask, the grid geometry and the bulk
    linear anisotropy of one snapshot.

    ``q`` is (ny, nx, 5), the components (xx, xy, yy, xz, yz) node by node, or
    (ny, nx, 3) (xx, xy, yy) when xz = yz = 0 everywhere; the kernels take either.
    ``geom`` is the grid for the kernels, packed as :data:`~.layout.GRID2` (read it by
    slot name; :attr:`bounds` is the rectangle in the package's (xmin, xmax, ymin,
    ymax) order).

    Parameters
    ----------
    Q : ndarray (ny, nx, 3, 3)
    x, y : ndarray
        Uniform node coordinates.
    mask : ndarray (ny, nx) of bool, optional
        True inside the domain; non-finite nodes are outside too.
    """

    def __init__(
        self, Q: np.ndarray, x: np.ndarray, y: np.ndarray, mask: np.ndarray | None = None
    ) -> None:
        Q = np.asarray(Q, dtype=float)
        ok = np.isfinite(Q).all(axis=(-1, -2))
        inside = ok if mask is None else (ok & np.asarray(mask, bool))
        if not inside.any():
            raise FieldError("The field has no finite value inside its domain.")
        Q = fill_outside(Q, inside)
        # (ny, nx, 5): a node's five components side by side, so a bilinear lookup
        # touches four cache lines, not ten (tracing waits on memory); (ny, nx, 3) when
        # xz = yz = 0 at every node, the usual 2-D field: 15 % faster tracing (measured)
        parts = [Q[..., 0, 0], Q[..., 0, 1], Q[..., 1, 1]]
        if np.any(Q[..., 0, 2]) or np.any(Q[..., 1, 2]):
            parts += [Q[..., 0, 2], Q[..., 1, 2]]
        self.q = np.ascontiguousarray(np.stack(parts, -1))
        self.inside = np.ascontiguousarray(inside)
        # what the tracing kernels test: nothing when every node is inside, so the
        # rectangle alone decides (a mask lookup per stage was 12 % of a trace)
        self.trace_mask = np.zeros((0, 0), bool) if inside.all() else self.inside
        self.x, self.y = np.asarray(x, float), np.asarray(y, float)
        dx = (self.x[-1] - self.x[0]) / (len(self.x) - 1)
        dy = (self.y[-1] - self.y[0]) / (len(self.y) - 1)
        self.h = float(min(dx, dy))
        self.geom = GRID2.pack(
            xmin=self.x[0], ymin=self.y[0], xmax=self.x[-1], ymax=self.y[-1],
            inv_dx=1 / dx, inv_dy=1 / dy,
        )  # fmt: skip
        lam, _ = eigh3(Q[inside])
        self.cl_bulk = float(np.median(lam[:, 0] - lam[:, 1]))

    @classmethod
    def from_context(cls, Q: np.ndarray, ctx: FieldContext) -> TraceField:
        """The trace field of snapshot array ``Q`` on the grid of ``ctx``."""
        return cls(Q, ctx.x, ctx.y, ctx.mask)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax), as :attr:`FieldContext.bounds` gives them."""
        return float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1])

    @property
    def diagonal(self) -> float:
        """Length of the domain's diagonal (the default largest line length)."""
        x0, x1, y0, y1 = self.bounds
        return float(np.hypot(x1 - x0, y1 - y0))

    def tensor(self, points: np.ndarray) -> np.ndarray:
        """Bilinearly interpolated Q (N, 3, 3) at points (N, 2)."""
        p = np.ascontiguousarray(np.asarray(points, float).reshape(-1, 2))
        out = np.empty((p.shape[0], 3, 3))
        sample_points(self.q, self.geom, p, out)
        return out

    def major(self, points: np.ndarray) -> np.ndarray:
        """The in-plane major direction (N, 2) at points, unit length (zero where n is
        out of the plane)."""
        _, vec = eigh3(self.tensor(points))
        v = vec[:, 0, :2]
        nv = np.linalg.norm(v, axis=1, keepdims=True)
        return np.where(nv >= IN_PLANE_MIN, v / np.maximum(nv, 1e-300), 0.0)

    def major_at(self, point: np.ndarray) -> np.ndarray:
        """:meth:`major` at one point (2,), with the same result, in one compiled call."""
        v0, v1 = _major_point(self.q, self.geom, float(point[0]), float(point[1]))
        nv = math.sqrt(v0 * v0 + v1 * v1)  # (as norm(axis=1) sums it: no fused multiply-add)
        if not nv >= IN_PLANE_MIN:
            return np.zeros(2)
        return np.array([v0, v1]) / max(nv, 1e-300)

    def in_plane_part(self) -> np.ndarray:
        """(ny, nx): the length of the in-plane part of n at every node; below
        ``IN_PLANE_MIN`` (n within about 6 degrees of z) no in-plane line can be traced."""
        q = np.moveaxis(self.q, -1, 0)
        Q = np.zeros(q.shape[1:] + (3, 3))
        Q[..., 0, 0], Q[..., 0, 1], Q[..., 1, 1] = q[:3]
        if len(q) == 5:
            Q[..., 0, 2] = Q[..., 2, 0] = q[3]
            Q[..., 1, 2] = Q[..., 2, 1] = q[4]
        Q[..., 1, 0] = q[1]
        Q[..., 2, 2] = -q[0] - q[2]
        n = eigh3(Q)[1][..., 0, :]
        return np.hypot(n[..., 0], n[..., 1])

    def inside_points(self, points: np.ndarray) -> np.ndarray:
        """The nearest-node rule of the kernels, on the finite, masked nodes."""
        return inside_points(points, self.x, self.y, self.inside)
