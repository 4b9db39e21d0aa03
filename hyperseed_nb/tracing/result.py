"""The result of tracing: polylines in CSR form with per-point tensor data."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from ..errors import ParameterError
from .settings import STOP_REASONS
from .simplify import _simplify_kernel, _take_rows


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
    settings: Any = None
    context: Any = None

    def __len__(self) -> int:
        return int(self.offsets.size - 1)

    @property
    def n_points(self) -> int:
        """Number of points of all lines."""
        return int(self.points.shape[0])

    def line(self, k: int) -> np.ndarray:
        """Points (n_k, 3) of line k."""
        return self.points[self.offsets[k] : self.offsets[k + 1]]

    def lengths(self) -> np.ndarray:
        """Arc length of every line."""
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        cs = np.concatenate([[0.0], np.cumsum(seg)])
        return cs[self.offsets[1:] - 1] - cs[self.offsets[:-1]]

    def renumbered(self, index: np.ndarray) -> Hyperstreamlines:
        """The same lines with seed ``s`` called ``index[s]`` (the lines of a subset of the
        seeds given, numbered as the seeds given)."""
        return Hyperstreamlines(
            self.points, self.offsets, self.eigenvalues, self.n, self.m, self.l,
            np.asarray(index)[self.seed], self.stop_start, self.stop_end, self.step, self.time,
            self.settings, self.context,
        )  # fmt: skip

    def _kept_rows(
        self, keep: np.ndarray, new_counts: np.ndarray, arrays: list[np.ndarray]
    ) -> tuple[np.ndarray, list[np.ndarray]]:
        """The offsets of the lines cut down to the points ``keep`` marks (``new_counts``
        of them per line) and those rows of each per-point array (P, 3).

        Gathered in parallel: the kept rows lie scattered over arrays of every point,
        and numpy's take waited on memory for each row (6.3 ms for 63 k rows of three
        arrays, measured).
        """
        offsets = np.concatenate([[0], np.cumsum(new_counts)]).astype(np.int64)
        idx = np.flatnonzero(keep)
        out = []
        for a in arrays:
            dst = np.empty((idx.size, 3))
            _take_rows(idx, np.ascontiguousarray(a, dtype=float), dst)
            out.append(dst)
        return offsets, out

    def _subset(self, keep: np.ndarray, new_counts: np.ndarray, step: float) -> Hyperstreamlines:
        arrays = [self.points, self.eigenvalues, self.n, self.m, self.l]
        offsets, (pts, lam, n, m, l) = self._kept_rows(keep, new_counts, arrays)
        return Hyperstreamlines(
            pts, offsets, lam, n, m, l, self.seed, self.stop_start, self.stop_end, step, self.time,
            self.settings, self.context,
        )  # fmt: skip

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
        """How many line ends stopped for each reason (see :class:`StopReason`)."""
        codes = np.concatenate([self.stop_start, self.stop_end])
        return {STOP_REASONS[c]: int(np.sum(codes == c)) for c in np.unique(codes)}

    def to_xarray(self) -> xr.Dataset:
        """A Dataset with dims ``point`` and ``line`` (CSR offsets as ``offsets``)."""
        return xr.Dataset(
            {
                "points": (("point", "xyz"), self.points),
                "eigenvalues": (("point", "eig"), self.eigenvalues),
                "n": (("point", "xyz"), self.n),
                "m": (("point", "xyz"), self.m),
                "l": (("point", "xyz"), self.l),
                "offsets": ("line_edge", self.offsets),
                "seed": ("line", self.seed),
                "stop_start": ("line", self.stop_start),
                "stop_end": ("line", self.stop_end),
            },
            attrs={"step": self.step, "stop_reasons": ",".join(STOP_REASONS)},
        )

    def _made(self) -> str:
        """How the lines were placed, for the repr (nothing when not known)."""
        p = self.settings
        if p is None or getattr(p, "spacing", None) is None:
            return ""
        return f", {p.method}{' + fill' if p.fill else ''}, l_s={p.spacing:.4g}"

    def __repr__(self) -> str:
        return (
            f"Hyperstreamlines(lines={len(self)}, points={self.n_points}{self._made()}, "
            f"stops={self.reasons()})"
        )
