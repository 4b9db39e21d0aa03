"""The field context: everything about a field's geometry and scales, resolved once.

Every stage takes a :class:`FieldContext` instead of re-reading the Dataset, so
the grid spacing, the periodicity, the mask and the nematic correlation length
``l_n`` (with its one default) are the same everywhere. The ``l_n`` attribute is read
in :func:`FieldContext.from_dataset` and nowhere else.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._validation import check_positive
from ..errors import FieldError, HyperseedWarning, ParameterError
from .times import checked_times, one_time

L_N_DEFAULT_CELLS = 2.0
"""Without an ``l_n`` attribute, l_n is this many grid cells: the smallest core a grid resolves."""


def check_time_dims(Q: xr.DataArray, what: str, *, allow_3d: bool = False) -> tuple[str, ...]:
    """The leading dims of Q, which must be () or ("t",); otherwise a FieldError with the fix.

    With ``allow_3d`` a 3-D Q (``..., "z", "y", "x", "i", "j"``) is accepted and its
    leading dims are those before ``z``.
    """
    three_d = "z" in Q.dims[-5:-4]
    lead = tuple(Q.dims[:-5] if three_d else Q.dims[:-4])
    if three_d and not allow_3d:
        raise FieldError(
            f"{what} works on 2-D fields; this one is 3-D (Q dims {Q.dims}). Take a plane "
            "with ds.hyperseed.slice(z=value), hs.io.zslice(ds) (the middle one) or "
            "ds.isel(z=k)."
        )
    if lead in ((), ("t",)):
        return lead
    fix = (
        f"rename it: ds.rename({{{lead[0]!r}: 't'}})"
        if len(lead) == 1
        else f"select one value of the others, e.g. ds.isel({lead[0]}=0)"
    )
    grid = "z, y, x" if three_d else "y, x"
    raise FieldError(
        f"{what} handles Q with dims (t, {grid}, i, j) or ({grid}, i, j); got leading dims "
        f"{lead}. Time must be called 't': {fix}."
    )


def l_n_of(ds: xr.Dataset) -> float | None:
    """The field's ``l_n`` attribute as a positive float, or None when it has none.

    The only place the attribute is read; every stage gets l_n (with its default)
    from :class:`FieldContext`.
    """
    value = ds.attrs.get("l_n")
    return None if value is None else check_positive(value, name="the field's l_n attribute")


def is_periodic(ds: xr.Dataset) -> bool:
    """``attrs["periodic"]`` read leniently (1, True, "true", "yes"; files store ints)."""
    v = ds.attrs.get("periodic", False)
    if isinstance(v, str):
        return v.strip().lower() in ("1", "true", "yes", "y", "on")
    return bool(np.asarray(v).any())


def domain_mask(ds: xr.Dataset) -> np.ndarray:
    """Boolean (ny, nx) or, in 3-D, (nz, ny, nx) array: the mask, or all True."""
    if "mask" in ds.variables:
        return np.asarray(ds["mask"].values, dtype=bool)
    grid = ("z", "y", "x") if "z" in ds["Q"].dims else ("y", "x")
    return np.ones(tuple(ds.sizes[d] for d in grid), dtype=bool)


@dataclass(frozen=True, eq=False)
class FieldContext:
    """Geometry and length scales of one validated 2-D field (all its snapshots).

    Attributes
    ----------
    x, y : ndarray
        The uniform node coordinates.
    mask : ndarray (ny, nx) of bool or None
        True inside the domain; None for the whole rectangle.
    periodic : bool
        The field wraps across its edges (``attrs["periodic"]``).
    l_n : float
        The nematic correlation length: the field's ``l_n`` attribute, or
        :data:`L_N_DEFAULT_CELLS` grid cells when the field has none.
    l_n_given : bool
        Whether ``l_n`` came from the field.
    times : tuple
        One entry per snapshot: its ``t`` value, or ``(None,)`` without a ``t`` dim
        (a scalar ``t`` coordinate of a selected snapshot is kept).
    has_time : bool
        Q has a leading ``t`` dim.
    z : ndarray or None
        The z node coordinates of a 3-D field (the mask is then (nz, ny, nx)); None in 2-D.
    """

    x: np.ndarray
    y: np.ndarray
    mask: np.ndarray | None
    periodic: bool
    l_n: float
    l_n_given: bool
    times: tuple
    has_time: bool
    z: np.ndarray | None = None

    @classmethod
    def from_dataset(
        cls, ds: xr.Dataset, what: str = "This step", *, allow_3d: bool = False
    ) -> FieldContext:
        """The context of a validated field (leading dims must be () or ("t",)).

        A 3-D field is refused with the fix unless ``allow_3d``.
        """
        lead = check_time_dims(ds["Q"], what, allow_3d=allow_3d)
        axes = [np.asarray(ds[c].values, dtype=float) for c in ("x", "y")]
        z = np.asarray(ds["z"].values, dtype=float) if "z" in ds["Q"].dims else None
        x, y = axes
        h = float(min((a[-1] - a[0]) / (a.size - 1) for a in axes + ([z] if z is not None else [])))
        read = l_n_of(ds)
        given = read is not None
        l_n = read if given else L_N_DEFAULT_CELLS * h
        if lead:
            times = checked_times(ds["t"].values)
        elif "t" in ds.coords and ds["t"].ndim == 0:
            times = (one_time(ds["t"].values),)
        else:
            times = (None,)
        mask = domain_mask(ds) if "mask" in ds.variables else None
        return cls(x, y, mask, is_periodic(ds), l_n, given, times, bool(lead), z)

    # ------------------------------------------------------------ grid
    @property
    def nx(self) -> int:
        """Number of grid nodes along x."""
        return int(self.x.size)

    @property
    def ny(self) -> int:
        """Number of grid nodes along y."""
        return int(self.y.size)

    @property
    def dx(self) -> float:
        """Grid spacing along x."""
        return float((self.x[-1] - self.x[0]) / (self.nx - 1))

    @property
    def dy(self) -> float:
        """Grid spacing along y."""
        return float((self.y[-1] - self.y[0]) / (self.ny - 1))

    @property
    def nz(self) -> int:
        """Number of z planes (1 for a 2-D field)."""
        return 1 if self.z is None else int(self.z.size)

    @property
    def dz(self) -> float:
        """Grid spacing along z (inf for a 2-D field)."""
        return float("inf") if self.z is None else float((self.z[-1] - self.z[0]) / (self.nz - 1))

    @property
    def ndim(self) -> int:
        """2 or 3."""
        return 2 if self.z is None else 3

    @property
    def spacings(self) -> tuple[float, ...]:
        """The grid spacings (dx, dy) or (dx, dy, dz)."""
        return (self.dx, self.dy) if self.z is None else (self.dx, self.dy, self.dz)

    @property
    def h(self) -> float:
        """The smallest grid spacing."""
        return min(self.spacings)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax)."""
        return float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1])

    @property
    def box(self) -> tuple[float, float, float, float, float, float]:
        """(xmin, xmax, ymin, ymax, zmin, zmax); z 0 to 0 for a 2-D field."""
        z0, z1 = (0.0, 0.0) if self.z is None else (float(self.z[0]), float(self.z[-1]))
        return (*self.bounds, z0, z1)

    @property
    def n_times(self) -> int:
        """Number of snapshots."""
        return len(self.times)

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid shape (ny, nx) or (nz, ny, nx)."""
        return (self.ny, self.nx) if self.z is None else (self.nz, self.ny, self.nx)

    @property
    def inside(self) -> np.ndarray:
        """The mask, or all True."""
        return np.ones(self.shape, bool) if self.mask is None else self.mask

    # ------------------------------------------------------------ derived lengths
    @property
    def default_spacing(self) -> float:
        """The default line spacing l_s = 2 l_n, the paper's choice."""
        return 2.0 * self.l_n

    @property
    def default_vertex_radius(self) -> float:
        """The template circle radius r_v = 2.5 l_n (the paper's value)."""
        return 2.5 * self.l_n

    @property
    def min_core_radius(self) -> float:
        """Lines stop within max(core radius, l_n) of a defect."""
        return self.l_n

    def __deepcopy__(self, memo: dict) -> FieldContext:
        return self  # immutable, and shared by every result of the field

    def __repr__(self) -> str:
        src = "" if self.l_n_given else f" (default: {L_N_DEFAULT_CELLS:g} cells)"
        size = "x".join(str(n) for n in self.shape[::-1])
        return (
            f"FieldContext({size}, h={self.h:.4g}, l_n={self.l_n:.4g}{src}, "
            f"snapshots={self.n_times}, periodic={self.periodic}, "
            f"mask={'yes' if self.mask is not None else 'no'})"
        )


def inside_points(
    points: np.ndarray, x: np.ndarray, y: np.ndarray, mask: np.ndarray | None
) -> np.ndarray:
    """Boolean (N,): in the rectangle of the nodes ``x, y`` and, with a mask, in a cell
    that is True. A point belongs to the cell of its nearest node, halves rounded up
    (the compiled tracer's rule)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    x0, x1, y0, y1 = float(x[0]), float(x[-1]), float(y[0]), float(y[-1])
    eps = 1e-9 * max(x1 - x0, y1 - y0)
    ok = (p[:, 0] >= x0 - eps) & (p[:, 0] <= x1 + eps)
    ok &= (p[:, 1] >= y0 - eps) & (p[:, 1] <= y1 + eps)
    ok &= np.isfinite(p).all(axis=1)
    if mask is not None and ok.any():
        nx, ny = x.size, y.size
        idx = 1.0 / ((x1 - x0) / (nx - 1))
        idy = 1.0 / ((y1 - y0) / (ny - 1))
        j = np.clip(np.floor((p[ok, 0] - x0) * idx + 0.5), 0, nx - 1).astype(int)
        i = np.clip(np.floor((p[ok, 1] - y0) * idy + 0.5), 0, ny - 1).astype(int)
        sub = ok.copy()
        sub[ok] = mask[i, j]
        ok = sub
    return ok


def seeds_inside(ok: np.ndarray, on_outside: str) -> np.ndarray:
    """Indices of the seeds ``ok`` marks inside; the others are skipped with a warning
    naming them, or (``on_outside="raise"``) refused."""
    if not ok.all():
        bad = np.nonzero(~ok)[0]
        msg = (
            f"{bad.size} of {ok.size} seeds lie outside the domain (indices "
            f"{bad[:10].tolist()}{'...' if bad.size > 10 else ''}); "
        )
        if on_outside == "raise":
            raise ParameterError(msg + "move them inside or pass on_outside='warn'.")
        warnings.warn(msg + "they are skipped.", HyperseedWarning, stacklevel=4)
    return np.nonzero(ok)[0]


def snapshot(ds: xr.Dataset, k: int) -> np.ndarray:
    """Q of snapshot ``k`` as a numpy array ([nz,] ny, nx, 3, 3); loads only that snapshot."""
    Q = ds["Q"]
    return np.asarray((Q.isel(t=k) if "t" in Q.dims else Q).values)
