"""The result of 3-D defect detection: disclination lines as plain CSR polylines."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from ..errors import ParameterError
from ..field.times import shown

KINDS = ("loop", "spanning", "open")


@dataclass(frozen=True, eq=False)
class DisclinationLines:
    """Disclination lines of one 3-D snapshot; ``L`` lines of ``P`` points in all.

    Points of line ``k`` are ``points[offsets[k]:offsets[k + 1]]``. A closed line
    does not repeat its first point. The points of a line that wraps through a
    periodic box are unwrapped (the polyline is continuous; it may leave the box).

    Attributes
    ----------
    points : ndarray (P, 3)
        (x, y, z) along each line, in the field's coordinates.
    offsets : ndarray (L + 1,)
        CSR offsets into ``points``.
    closed : ndarray (L,) of bool
        A loop, or a line spanning a periodic box (closed through the wrap).
    kind : ndarray (L,) of str
        ``"loop"``, ``"spanning"`` or ``"open"`` (ends on a wall or the mask).
    tangent : ndarray (P, 3)
        Unit tangent T along the direction of the points.
    omega : ndarray (P, 3)
        Unit rotation vector Omega: going once around T (right-handed), the
        director turns by +pi about Omega.
    beta : ndarray (P,)
        Angle between Omega and T in degrees: 0 or 180 is a wedge line (+1/2 or
        -1/2 profile), 90 a twist line.
    c_l : ndarray (P,)
        The lowest Westin c_l at the nodes around each point (the core's low-order tube).
    bulk_c_l : float
        The median c_l of the snapshot, for comparison.
    period : ndarray (3,)
        The box lengths of a periodic field (zeros otherwise).
    origin : ndarray (3,)
        The box's lowest corner (x0, y0, z0): a periodic box spans origin + [0, period).
    time : float or None
        The snapshot time.
    """

    points: np.ndarray
    offsets: np.ndarray
    closed: np.ndarray
    kind: np.ndarray
    tangent: np.ndarray
    omega: np.ndarray
    beta: np.ndarray
    c_l: np.ndarray = field(default=None)  # type: ignore[assignment]
    bulk_c_l: float = float("nan")
    period: np.ndarray = field(default=None)  # type: ignore[assignment]
    origin: np.ndarray = field(default=None)  # type: ignore[assignment]
    time: float | None = None
    settings: Any = None
    context: Any = None

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float).reshape(-1, 3)
        off = np.asarray(self.offsets, dtype=np.int64).reshape(-1)
        if off.size == 0 or off[0] != 0 or off[-1] != pts.shape[0] or np.any(np.diff(off) < 1):
            raise ParameterError(
                f"offsets must rise from 0 to the number of points ({pts.shape[0]}) with every "
                f"line non-empty; got {off[:6].tolist()}{'...' if off.size > 6 else ''}."
            )
        n = off.size - 1
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "offsets", off)
        object.__setattr__(self, "closed", np.asarray(self.closed, bool).reshape(n))
        object.__setattr__(self, "kind", np.asarray(self.kind, dtype="<U8").reshape(n))
        for name in ("tangent", "omega"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), float).reshape(-1, 3))
        object.__setattr__(self, "beta", np.asarray(self.beta, float).reshape(-1))
        c_l = np.full(pts.shape[0], np.nan) if self.c_l is None else self.c_l
        object.__setattr__(self, "c_l", np.asarray(c_l, float).reshape(-1))
        per = np.zeros(3) if self.period is None else self.period
        object.__setattr__(self, "period", np.asarray(per, float).reshape(3))
        org = np.zeros(3) if self.origin is None else self.origin
        object.__setattr__(self, "origin", np.asarray(org, float).reshape(3))
        for name in ("tangent", "omega", "beta", "c_l"):
            if getattr(self, name).shape[0] != pts.shape[0]:
                raise ParameterError(
                    f"{name} needs one entry per point ({pts.shape[0]}); got "
                    f"{getattr(self, name).shape[0]}."
                )

    # ------------------------------------------------------------ per line
    def __len__(self) -> int:
        return int(self.offsets.size - 1)

    def line(self, k: int) -> np.ndarray:
        """The points (n, 3) of line ``k``."""
        return self.points[self.offsets[k] : self.offsets[k + 1]]

    def _segments(self) -> np.ndarray:
        """Length of the segment after each point (0 after an open line's last point)."""
        nxt = np.arange(1, self.points.shape[0] + 1)
        nxt[self.offsets[1:] - 1] = self.offsets[:-1]  # a closed line's last point -> its first
        d = self.points[nxt] - self.points
        if np.any(self.period > 0):
            ends = self.offsets[1:] - 1
            d[ends] -= np.where(self.period > 0, self.period, 0) * np.round(
                d[ends] / np.where(self.period > 0, self.period, 1)
            )
        seg = np.linalg.norm(d, axis=1)
        seg[self.offsets[1:][~self.closed] - 1] = 0.0
        return seg

    @property
    def lengths(self) -> np.ndarray:
        """Arc length of every line (L,), closing segment included for closed lines."""
        return np.add.reduceat(self._segments(), self.offsets[:-1]) if len(self) else np.zeros(0)

    @property
    def mean_beta(self) -> np.ndarray:
        """Arc-length weighted mean beta of every line (L,), in degrees."""
        if not len(self):
            return np.zeros(0)
        seg = self._segments()
        w = seg + np.concatenate([[0.0], seg[:-1]])  # half of each neighbouring segment
        w[self.offsets[:-1]] += np.where(self.closed, seg[self.offsets[1:] - 1], 0.0)
        w = np.where(w > 0, w, 1.0)
        num = np.add.reduceat(w * self.beta, self.offsets[:-1])
        return num / np.add.reduceat(w, self.offsets[:-1])

    @property
    def line_index(self) -> np.ndarray:
        """The line of every point (P,)."""
        return np.repeat(np.arange(len(self)), np.diff(self.offsets))

    @property
    def total_length(self) -> float:
        """Total length of all lines."""
        return float(self.lengths.sum())

    def linking_numbers(self) -> np.ndarray:
        """Gauss linking numbers (L, L) between closed loops (0 for open lines and the diagonal).

        The Gauss double integral over the polyline segments, rounded to an integer;
        spanning lines are not loops in space and get 0.
        """
        n = len(self)
        out = np.zeros((n, n), dtype=int)
        loops = [k for k in range(n) if self.kind[k] == "loop"]
        for a, i in enumerate(loops):
            for j in loops[a + 1 :]:
                out[i, j] = out[j, i] = int(np.round(_gauss_link(self.line(i), self.line(j))))
        return out

    # ------------------------------------------------------------ conversion
    def to_xarray(self) -> xr.Dataset:
        """A Dataset with dims ``point`` and ``line``: the polylines and their attributes."""
        return xr.Dataset(
            {
                "points": (("point", "xyz"), self.points),
                "tangent": (("point", "xyz"), self.tangent),
                "omega": (("point", "xyz"), self.omega),
                "beta": ("point", self.beta),
                "c_l": ("point", self.c_l),
                "line_of_point": ("point", self.line_index),
                "offsets": ("line_edge", self.offsets),
                "closed": ("line", self.closed),
                "kind": ("line", self.kind),
                "length": ("line", self.lengths),
                "mean_beta": ("line", self.mean_beta),
            },
            coords={"xyz": ["x", "y", "z"], "line": np.arange(len(self))},
            attrs={"time": _attr_time(self.time), "bulk_c_l": self.bulk_c_l},
        )

    def summary(self) -> dict:
        """Plain values for a report: the count, kinds, lengths and mean beta per line."""
        return {"lines": len(self), "kinds": [str(k) for k in self.kind],
                "lengths": [float(v) for v in self.lengths],
                "mean_beta": [float(v) for v in self.mean_beta]}  # fmt: skip

    def describe(self) -> str:
        """One line: the lines' kinds and beta, and their total length."""
        kinds = ", ".join(f"{k} {b:.0f} deg" for k, b in zip(self.kind, self.mean_beta))
        return f"{len(self)} lines ({kinds or 'none'}), length {self.total_length:.4g}"

    def table(self) -> dict:
        """Rows of plain values, one per line: its centroid, length, kind and mean beta."""
        rows = []
        for i in range(len(self)):
            c = self.line(i).mean(axis=0)
            rows.append([*map(float, c), float(self.lengths[i]), str(self.kind[i]),
                         float(self.mean_beta[i])])  # fmt: skip
        return {"columns": ["x", "y", "z", "length", "kind", "beta"], "rows": rows}

    def __repr__(self) -> str:
        kinds = {k: int(np.sum(self.kind == k)) for k in KINDS if np.any(self.kind == k)}
        what = ", ".join(f"{v} {k}" for k, v in kinds.items()) or "none"
        beta = (
            f", mean beta {np.average(self.mean_beta, weights=self.lengths):.0f} deg"
            if (len(self) and self.total_length > 0)
            else ""
        )
        return f"DisclinationLines(L={len(self)}: {what}; length {self.total_length:.4g}{beta})"


def _gauss_link(a: np.ndarray, b: np.ndarray) -> float:
    """The Gauss linking integral of two closed polylines (midpoint rule per segment pair)."""
    da = np.roll(a, -1, axis=0) - a
    db = np.roll(b, -1, axis=0) - b
    ma = a + 0.5 * da
    mb = b + 0.5 * db
    r = ma[:, None, :] - mb[None, :, :]
    dist = np.linalg.norm(r, axis=-1)
    cross = np.cross(da[:, None, :], db[None, :, :])
    val = np.sum(np.einsum("ijk,ijk->ij", cross, r) / np.maximum(dist, 1e-300) ** 3)
    return float(val / (4.0 * np.pi))


def _attr_time(t) -> float | str:
    """A time for a file attribute: a number, or the text of a date or duration (netCDF
    and zarr attributes hold no datetime64)."""
    if t is None:
        return np.nan
    return float(t) if not isinstance(t, (np.datetime64, np.timedelta64)) else shown(t)
