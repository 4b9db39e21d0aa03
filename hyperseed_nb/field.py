"""The field container: constructors and validation of Q-tensor Datasets.

Conventions (see the README):

* ``Q`` has dims ``(..., "y", "x", "i", "j")``; ``i`` and ``j`` have size 3 and
  index the Cartesian components (0, 1, 2) = (x, y, z). Leading dims are free;
  ``"t"`` is the name used for time.
* ``x`` and ``y`` are 1-D, strictly increasing, uniformly spaced coordinates.
* ``mask`` (optional) is a boolean variable of dims ``("y", "x")``, True inside
  the domain. Outside it Q may hold anything, NaN included.
* ``attrs["l_n"]`` (optional) is the nematic correlation length in units of x.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from ._validation import check_positive
from .errors import FieldError, FieldTypeError, HyperseedWarning

SPATIAL_DIMS = ("y", "x")
TENSOR_DIMS = ("i", "j")
Q_TAIL = SPATIAL_DIMS + TENSOR_DIMS
DEFAULT_TOL = 1e-6


@dataclass(frozen=True)
class Grid:
    """Geometry of a validated field: uniform rectangular grid."""

    x: np.ndarray
    y: np.ndarray

    @property
    def nx(self) -> int:
        return self.x.size

    @property
    def ny(self) -> int:
        return self.y.size

    @property
    def dx(self) -> float:
        return float((self.x[-1] - self.x[0]) / (self.nx - 1))

    @property
    def dy(self) -> float:
        return float((self.y[-1] - self.y[0]) / (self.ny - 1))

    @property
    def h(self) -> float:
        """The smaller grid spacing."""
        return min(self.dx, self.dy)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax)."""
        return float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1])

    @property
    def diagonal(self) -> float:
        x0, x1, y0, y1 = self.bounds
        return float(np.hypot(x1 - x0, y1 - y0))


def grid_of(ds: xr.Dataset) -> Grid:
    """Return the :class:`Grid` of a (validated) field."""
    return Grid(np.asarray(ds["x"].values, float), np.asarray(ds["y"].values, float))


# --------------------------------------------------------------------------- constructors


def _coord(values: Any, name: str, n: int) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size != n:
        raise FieldError(
            f"Coordinate {name!r} must be 1-D with {n} values to match Q; got shape "
            f"{arr.shape}. Pass {name}=np.linspace({name}min, {name}max, {n})."
        )
    return arr.copy()


def from_arrays(
    Q: Any,
    *,
    x: Any,
    y: Any,
    t: Any = None,
    mask: Any = None,
    l_n: float | None = None,
    attrs: dict | None = None,
    project: bool = False,
    tol: float = DEFAULT_TOL,
) -> xr.Dataset:
    """Build a validated field Dataset from a numpy Q array.

    Parameters
    ----------
    Q : array_like
        Alignment tensor, shape ``(ny, nx, 3, 3)`` or ``(nt, ny, nx, 3, 3)``.
    x, y : array_like
        1-D uniform, increasing coordinates of lengths ``nx`` and ``ny``.
    t : array_like, optional
        Times, required when Q has a leading time axis.
    mask : array_like of bool, optional
        ``(ny, nx)``, True inside the domain.
    l_n : float, optional
        Nematic correlation length, stored as ``attrs["l_n"]``.
    attrs : dict, optional
        Extra attributes.
    project : bool
        Project Q onto symmetric-traceless tensors (with a warning) instead of
        raising when it is not.
    tol : float
        Tolerance for the symmetry/trace checks, relative to ``max |Q|``.

    Returns
    -------
    xarray.Dataset
        The field; the input arrays are copied, never modified.
    """
    Q = np.array(Q, dtype=float, copy=True)
    if Q.ndim not in (4, 5) or Q.shape[-2:] != (3, 3):
        raise FieldError(
            f"Q must have shape (ny, nx, 3, 3) or (nt, ny, nx, 3, 3); got {Q.shape}. "
            "For the five independent components use hs.from_components(...)."
        )
    ny, nx = Q.shape[-4], Q.shape[-3]
    coords: dict[str, Any] = {"x": _coord(x, "x", nx), "y": _coord(y, "y", ny)}
    dims: tuple[str, ...] = Q_TAIL
    if Q.ndim == 5:
        if t is None:
            raise FieldError(
                f"Q has a leading time axis of length {Q.shape[0]} but no t was given; "
                "pass t=np.arange(nt) or the snapshot times."
            )
        coords["t"] = _coord(t, "t", Q.shape[0])
        dims = ("t",) + Q_TAIL
    elif t is not None:
        raise FieldError(
            f"t was given but Q has no time axis (shape {Q.shape}); expected "
            "(nt, ny, nx, 3, 3), or drop t."
        )
    ds = xr.Dataset({"Q": (dims, Q)}, coords=coords)
    if mask is not None:
        ds["mask"] = (SPATIAL_DIMS, np.array(mask, copy=True))
    if attrs:
        ds.attrs.update(attrs)
    if l_n is not None:
        ds.attrs["l_n"] = check_positive(l_n, name="l_n")
    return validate_field(ds, project=project, tol=tol)


def uniaxial_q(n: np.ndarray, S: Any) -> np.ndarray:
    """Q = S (n n - I/3) for unit vectors ``n`` (..., 3) and order ``S`` (...)."""
    S = np.asarray(S, dtype=float)
    return S[..., None, None] * (n[..., :, None] * n[..., None, :] - np.eye(3) / 3.0)


def _as_unit_vectors(v: Any, name: str) -> np.ndarray:
    v = np.array(v, dtype=float, copy=True)
    if v.shape[-1] == 2:
        v = np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)
    if v.shape[-1] != 3 or v.ndim < 3:
        raise FieldError(
            f"{name} must have shape (ny, nx, 2|3) or (nt, ny, nx, 2|3); got {v.shape}."
        )
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    bad = ~(norm[..., 0] > 0)
    if np.any(bad & np.isfinite(norm[..., 0])):
        raise FieldError(
            f"{name} has {int(np.sum(bad))} zero-length vectors; a director must be nonzero "
            "everywhere (set S = 0 there to describe isotropic points)."
        )
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / norm


def from_director(
    n: Any,
    S: Any = 1.0,
    *,
    x: Any,
    y: Any,
    P: Any = None,
    m: Any = None,
    t: Any = None,
    mask: Any = None,
    l_n: float | None = None,
    attrs: dict | None = None,
) -> xr.Dataset:
    """Build a field from a director (and optionally a biaxial part).

    ``Q = S (n n - I/3) + P (m m - l l)`` with ``l = n x m``; with ``P=None``
    the field is uniaxial.

    Parameters
    ----------
    n : array_like
        Director, ``(ny, nx, 2|3)`` or ``(nt, ny, nx, 2|3)`` (2 components mean
        an in-plane director); normalised here.
    S : float or array_like
        Scalar order parameter, broadcast to the grid.
    P : float or array_like, optional
        Biaxial order parameter.
    m : array_like, optional
        Secondary director (needed with ``P``); its component along ``n`` is removed.
    x, y, t, mask, l_n, attrs
        As in :func:`from_arrays`.
    """
    nn = _as_unit_vectors(n, "n")
    S = np.broadcast_to(np.asarray(S, dtype=float), nn.shape[:-1])
    Q = uniaxial_q(nn, S)
    if P is not None:
        if m is None:
            raise FieldError(
                "P (biaxial order) was given without m; pass the secondary director m."
            )
        mm = _as_unit_vectors(m, "m")
        mm = mm - np.sum(mm * nn, axis=-1, keepdims=True) * nn
        norm = np.linalg.norm(mm, axis=-1, keepdims=True)
        if np.any(norm < 1e-12):
            raise FieldError(
                "m is parallel to n somewhere; m must have a component orthogonal to n."
            )
        mm = mm / norm
        ll = np.cross(nn, mm)
        P = np.broadcast_to(np.asarray(P, dtype=float), nn.shape[:-1])[..., None, None]
        Q = Q + P * (mm[..., :, None] * mm[..., None, :] - ll[..., :, None] * ll[..., None, :])
    return from_arrays(Q, x=x, y=y, t=t, mask=mask, l_n=l_n, attrs=attrs)


def from_components(
    Qxx: Any,
    Qxy: Any,
    Qxz: Any,
    Qyy: Any,
    Qyz: Any,
    *,
    x: Any,
    y: Any,
    t: Any = None,
    mask: Any = None,
    l_n: float | None = None,
    attrs: dict | None = None,
) -> xr.Dataset:
    """Build a field from the five independent components (Qzz = -Qxx - Qyy).

    Each component is an array of shape ``(ny, nx)`` or ``(nt, ny, nx)``.
    """
    comps = [np.asarray(c, dtype=float) for c in (Qxx, Qxy, Qxz, Qyy, Qyz)]
    shapes = {c.shape for c in comps}
    if len(shapes) != 1:
        raise FieldError(
            "The five components must have the same shape; got "
            + ", ".join(f"{k}{c.shape}" for k, c in zip(("Qxx", "Qxy", "Qxz", "Qyy", "Qyz"), comps))
            + "."
        )
    xx, xy, xz, yy, yz = comps
    zz = -xx - yy
    Q = np.stack(
        [np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2
    )
    return from_arrays(Q, x=x, y=y, t=t, mask=mask, l_n=l_n, attrs=attrs)


# --------------------------------------------------------------------------- validation


def _check_coord(ds: xr.Dataset, name: str) -> None:
    if name not in ds.coords:
        raise FieldError(
            f"The field has no coordinate {name!r}; expected 1-D uniform coordinates x and y. "
            f"Add them with ds.assign_coords({name}=np.linspace(0, 1, ds.sizes[{name!r}]))."
        )
    c = ds.coords[name]
    if c.dims != (name,):
        raise FieldError(f"Coordinate {name!r} must be 1-D along dim {name!r}; got dims {c.dims}.")
    v = np.asarray(c.values)
    if not np.issubdtype(v.dtype, np.number):
        raise FieldError(f"Coordinate {name!r} must be numeric; got dtype {v.dtype}.")
    if v.size < 2:
        raise FieldError(
            f"The domain is empty along {name!r}: {v.size} point(s); at least 2 are needed."
        )
    v = v.astype(float)
    if not np.all(np.isfinite(v)):
        raise FieldError(f"Coordinate {name!r} contains non-finite values.")
    d = np.diff(v)
    if np.any(d <= 0):
        hint = f"ds.sortby({name!r})" if np.all(d < 0) else "sort and de-duplicate it"
        raise FieldError(
            f"Coordinate {name!r} must be strictly increasing; got a non-monotonic sequence "
            f"(first bad step at index {int(np.argmax(d <= 0))}). Fix: {hint}."
        )
    mean = (v[-1] - v[0]) / (v.size - 1)
    dev = np.max(np.abs(d - mean))
    if dev > 1e-3 * mean:
        raise FieldError(
            f"Coordinate {name!r} must be uniformly spaced; spacings range from {d.min():.6g} to "
            f"{d.max():.6g}. Interpolate onto a uniform grid first, e.g. "
            f"ds.interp({name}=np.linspace({v[0]:.6g}, {v[-1]:.6g}, {v.size}))."
        )


def validate_field(ds: Any, *, project: bool = False, tol: float = DEFAULT_TOL) -> xr.Dataset:
    """Check a field Dataset against the conventions; return it (or a projected copy).

    Parameters
    ----------
    ds : xarray.Dataset
        The candidate field.
    project : bool
        If Q is not symmetric-traceless within ``tol``, return a copy with
        ``Q <- (Q + Q^T)/2 - tr(Q) I / 3`` and warn, instead of raising.
    tol : float
        Tolerance relative to ``max |Q|`` inside the mask.

    Returns
    -------
    xarray.Dataset
        ``ds`` itself when valid; never modified in place.

    Raises
    ------
    FieldTypeError
        ``ds`` is not a Dataset.
    FieldError
        Any violated convention; the message says what was expected and how to fix it.
    """
    if isinstance(ds, xr.DataArray):
        raise FieldTypeError(
            "Expected an xarray.Dataset with a variable 'Q'; got a DataArray. "
            "Use ds = da.to_dataset(name='Q')."
        )
    if not isinstance(ds, xr.Dataset):
        raise FieldTypeError(
            f"Expected an xarray.Dataset with a variable 'Q'; got {type(ds).__name__}. "
            "Build one with hs.from_arrays(Q, x=..., y=...)."
        )
    if "Q" not in ds.data_vars:
        raise FieldError(
            f"The Dataset has no variable 'Q' (variables: {list(ds.data_vars)}). "
            "Rename yours, e.g. ds.rename({'Qtensor': 'Q'}), or build it with hs.from_components."
        )
    Q = ds["Q"]
    if Q.ndim < 4 or Q.dims[-4:] != Q_TAIL:
        raise FieldError(
            f"Expected Q dims (..., 'y', 'x', 'i', 'j'); got {Q.dims}. "
            "Use ds.transpose(..., 'y', 'x', 'i', 'j') or rename the dims."
        )
    if Q.shape[-2:] != (3, 3):
        raise FieldError(
            f"The trailing tensor dims ('i', 'j') must be 3 x 3; got {Q.shape[-2]} x "
            f"{Q.shape[-1]}. A 2-D Q (2 x 2) can be embedded: see hs.from_components with "
            "Qxz = Qyz = 0."
        )
    if not np.issubdtype(Q.dtype, np.floating):
        raise FieldError(f"Q must be floating point; got dtype {Q.dtype}. Use Q.astype(float).")
    for name in ("x", "y"):
        _check_coord(ds, name)
    if "l_n" in ds.attrs:
        check_positive(ds.attrs["l_n"], name="attrs['l_n']")

    mask = None
    if "mask" in ds.variables:
        mv = ds["mask"]
        if mv.dims != SPATIAL_DIMS:
            raise FieldError(
                f"mask must have dims ('y', 'x'); got {mv.dims}. "
                "Use ds['mask'] = ds['mask'].transpose('y', 'x')."
            )
        if mv.dtype != bool:
            raise FieldError(
                f"mask must be boolean (True inside the domain); got dtype {mv.dtype}. "
                "Use ds['mask'] = ds['mask'] != 0 or ds['mask'].astype(bool)."
            )
        mask = np.asarray(mv.values)
        if not mask.any():
            raise FieldError(
                "The mask is False everywhere: the domain is empty. Set True where the material is."
            )

    if Q.chunks is not None:  # lazy data: skip value checks that would load it
        return ds
    q = np.asarray(Q.values)
    inside = q if mask is None else q[..., mask, :, :]
    if not np.all(np.isfinite(inside)):
        nbad = int(np.sum(~np.isfinite(inside).all(axis=(-1, -2))))
        where = "inside the mask" if mask is not None else "(no mask is set)"
        raise FieldError(
            f"Q has {nbad} non-finite tensor(s) {where}. Fill them (ds.fillna(0)) or "
            "exclude them with a boolean 'mask' variable (False there)."
        )
    scale = max(float(np.max(np.abs(inside))) if inside.size else 0.0, 1e-300)
    asym = float(np.max(np.abs(inside - np.swapaxes(inside, -1, -2)))) / scale
    trace = float(np.max(np.abs(np.trace(inside, axis1=-2, axis2=-1)))) / scale
    if asym > tol or trace > tol:
        what = f"asymmetry {asym:.3g}" if asym > tol else ""
        what += (", " if what and trace > tol else "") + (
            f"trace {trace:.3g}" if trace > tol else ""
        )
        if not project:
            raise FieldError(
                f"Q must be symmetric and traceless; relative {what} exceeds tol={tol:g}. "
                "If Q is a full tensor of another convention, pass project=True to project "
                "it onto symmetric-traceless tensors, or check the component order."
            )
        warnings.warn(
            f"Q was not symmetric-traceless ({what}); projected onto symmetric-traceless tensors.",
            HyperseedWarning,
            stacklevel=2,
        )
        sym = 0.5 * (q + np.swapaxes(q, -1, -2))
        tr = np.trace(sym, axis1=-2, axis2=-1)[..., None, None]
        out = ds.copy()
        out["Q"] = (Q.dims, sym - tr * np.eye(3) / 3.0)
        return out
    return ds


def check_time_dims(Q: xr.DataArray, what: str) -> tuple[str, ...]:
    """The leading dims of Q, which must be () or ("t",); otherwise a FieldError with the fix."""
    lead = tuple(Q.dims[:-4])
    if lead in ((), ("t",)):
        return lead
    if "z" in lead:
        raise FieldError(
            f"{what} works on 2-D fields; this one is 3-D (Q dims {Q.dims}). Take a plane "
            "with hs.io.zslice(ds) (the middle one), hs.io.zslice(ds, z=value) or ds.isel(z=k)."
        )
    fix = (
        f"rename it: ds.rename({{{lead[0]!r}: 't'}})"
        if len(lead) == 1
        else f"select one value of the others, e.g. ds.isel({lead[0]}=0)"
    )
    raise FieldError(
        f"{what} handles Q with dims (t, y, x, i, j) or (y, x, i, j); got leading dims {lead}. "
        f"Time must be called 't': {fix}."
    )


def is_periodic(ds: xr.Dataset) -> bool:
    """``attrs["periodic"]`` read leniently (1, True, "true", "yes"; files store ints)."""
    v = ds.attrs.get("periodic", False)
    if isinstance(v, str):
        return v.strip().lower() in ("1", "true", "yes", "y", "on")
    return bool(np.asarray(v).any())


def domain_mask(ds: xr.Dataset) -> np.ndarray:
    """Boolean (ny, nx) array: the mask, or all True."""
    if "mask" in ds.variables:
        return np.asarray(ds["mask"].values, dtype=bool)
    return np.ones((ds.sizes["y"], ds.sizes["x"]), dtype=bool)


def l_n_of(ds: xr.Dataset, *, required: bool = True, what: str = "this step") -> float | None:
    """``ds.attrs['l_n']`` as a float, or a clear error when it is missing."""
    if "l_n" in ds.attrs:
        return float(ds.attrs["l_n"])
    if required:
        raise FieldError(
            f"{what} needs the nematic correlation length: the field has no attrs['l_n']. "
            "Set it with ds.attrs['l_n'] = value (in units of x), or pass the length "
            "parameter explicitly."
        )
    return None
