"""Validation of Q-tensor field Datasets against the conventions (see the README).

* ``Q`` has dims ``(..., "y", "x", "i", "j")``; ``i`` and ``j`` have size 3 and
  index the Cartesian components (0, 1, 2) = (x, y, z). Leading dims are free;
  ``"t"`` is the name used for time.
* ``x`` and ``y`` are 1-D, strictly increasing, uniformly spaced coordinates.
* ``mask`` (optional) is a boolean variable of dims ``("y", "x")``, True inside
  the domain. Outside it Q may hold anything, NaN included.
* A 3-D field has dims ``(..., "z", "y", "x", "i", "j")`` with a uniform ``z``
  coordinate and a ``("z", "y", "x")`` mask; with one z-plane it is the 2-D field of
  that plane.
* the ``l_n`` attribute (optional) is the nematic correlation length in units of x;
  it is read by :class:`~hyperseed_nb.field.context.FieldContext` only.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import xarray as xr

from .._numba import HAVE_NUMBA, njit
from ..errors import FieldError, FieldTypeError, HyperseedWarning
from .context import l_n_of

SPATIAL_DIMS = ("y", "x")
TENSOR_DIMS = ("i", "j")
Q_TAIL = SPATIAL_DIMS + TENSOR_DIMS
DEFAULT_TOL = 1e-6
PROJECT_ASYMMETRY = 0.05  # project=True symmetrises round-off, not other conventions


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
        ``Q <- (Q + Q^T)/2 - tr(Q) I / 3`` and warn, instead of raising. A relative
        asymmetry above 5 % is refused all the same (it is not round-off); a trace is
        removed whatever its size (D = Q + I/3 and other trace conventions).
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
    if "z" in Q.dims and Q.ndim >= 5 and Q.dims[-5:] == ("z",) + Q_TAIL and Q.sizes["z"] == 1:
        ds = _one_plane(ds)
        Q = ds["Q"]
    if "z" in Q.dims and (Q.ndim < 5 or Q.dims[-5:] != ("z",) + Q_TAIL):
        raise FieldError(
            f"Expected a 3-D Q with dims (..., 'z', 'y', 'x', 'i', 'j'); got {Q.dims}. "
            "Use ds.transpose(..., 'z', 'y', 'x', 'i', 'j')."
        )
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
    three_d = "z" in Q.dims
    for name in ("x", "y", "z") if three_d else ("x", "y"):
        _check_coord(ds, name)
    l_n_of(ds)  # (refuses a non-positive l_n)

    mask = None
    if "mask" in ds.variables:
        mv = ds["mask"]
        want = ("z",) + SPATIAL_DIMS if three_d else SPATIAL_DIMS
        if mv.dims != want:
            raise FieldError(
                f"mask must have dims {want} (the field's grid dims); got {mv.dims}. "
                f"Use ds['mask'] = ds['mask'].transpose{want}."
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

    empty = [d for d, n in zip(Q.dims, Q.shape) if n == 0]
    if empty:
        raise FieldError(
            f"Q has no values: dim {empty[0]!r} has length 0 (Q dims {dict(Q.sizes)}). "
            f"Select a non-empty range, e.g. ds.isel({empty[0]}=slice(0, None)) of a file "
            "that holds snapshots."
        )
    if Q.chunks is not None:  # lazy data: the values are checked block by block on compute
        return _lazily_checked(ds, mask, tol, project)
    q = np.asarray(Q.values)
    native = q.dtype == np.float64 and q.dtype.isnative
    if not native:
        # big-endian or narrow floats become native float64 (the kernels take nothing
        # else), and a narrow float's own round-off is not a trace
        tol = max(tol, 8.0 * float(np.finfo(q.dtype).eps))
        q = q.astype(np.float64)
    fixed = _check_values(q, mask, tol, project, stacklevel=3)
    if fixed is None and native:
        return ds
    out = ds.copy()
    out["Q"] = (Q.dims, q if fixed is None else fixed)
    return out


def _one_plane(ds: xr.Dataset) -> xr.Dataset:
    """A 3-D field of one z-plane as the 2-D field of that plane (``attrs["z_slice"]``)."""
    out = ds.isel(z=0)
    zval = float(out["z"]) if "z" in out.coords else 0.0
    out = out.drop_vars("z", errors="ignore")
    if "mask" in out and out["mask"].dims == SPATIAL_DIMS and bool(out["mask"].all()):
        out = out.drop_vars("mask")
    out.attrs = dict(ds.attrs, z_slice=zval)
    return out


MAX_MAGNITUDE = 1e6  # |Q| entries; an alignment tensor's are below 1 (S <= 1)


@njit(cache=True)
def _tensor_stats(q: np.ndarray) -> tuple[int, float, float, float]:  # pragma: no cover
    """(tensors with a non-finite entry, largest |entry|, largest |Q - Q^T| and largest
    |trace| over the finite tensors) of q (N, 3, 3)."""
    bad = 0
    peak = asym = trace = 0.0
    for k in range(q.shape[0]):
        finite = True
        for i in range(3):
            for j in range(3):
                if not np.isfinite(q[k, i, j]):
                    finite = False
        if not finite:
            bad += 1
            continue
        for i in range(3):
            for j in range(3):
                peak = max(peak, abs(q[k, i, j]))
        asym = max(asym, abs(q[k, 0, 1] - q[k, 1, 0]), abs(q[k, 0, 2] - q[k, 2, 0]),
                   abs(q[k, 1, 2] - q[k, 2, 1]))  # fmt: skip
        trace = max(trace, abs(q[k, 0, 0] + q[k, 1, 1] + q[k, 2, 2]))
    return bad, peak, asym, trace


def _numpy_stats(q: np.ndarray) -> tuple[int, float, float, float]:
    """:func:`_tensor_stats` without numba."""
    ok = np.isfinite(q).all(axis=(-1, -2))
    good = q[ok]
    if not good.size:
        return int(np.sum(~ok)), 0.0, 0.0, 0.0
    asym = float(np.max(np.abs(good - np.swapaxes(good, -1, -2))))
    trace = float(np.max(np.abs(np.trace(good, axis1=-2, axis2=-1))))
    return int(np.sum(~ok)), float(np.max(np.abs(good))), asym, trace


def _check_values(
    q: np.ndarray, mask: np.ndarray | None, tol: float, project: bool, *, stacklevel: int
) -> np.ndarray | None:
    """Raise on bad values; the projected array when ``project`` changes Q, else None."""
    inside = q if mask is None else q[..., mask, :, :]
    # one pass over the tensors for all four measures (numpy's took five, each over a
    # copy; a dask block, often a strided view, is copied once to read it in order)
    flat = np.ascontiguousarray(inside, dtype=np.float64).reshape(-1, 3, 3)
    nbad, peak, asym_abs, trace_abs = _tensor_stats(flat) if HAVE_NUMBA else _numpy_stats(flat)
    if nbad:
        where = "inside the mask" if mask is not None else "(no mask is set)"
        raise FieldError(
            f"Q has {nbad} non-finite tensor(s) {where}. Fill them (ds.fillna(0)) or "
            "exclude them with a boolean 'mask' variable (False there)."
        )
    if peak > MAX_MAGNITUDE:
        raise FieldError(
            f"Q reaches {peak:.3g}: an alignment tensor's entries lie within +-1 (its "
            f"eigenvalues in [-1/3, 2/3] for S <= 1); beyond {MAX_MAGNITUDE:g} the "
            "eigen-analysis loses all precision. Rescale it (Q / abs(Q).max()) or check "
            "the units of the file."
        )
    scale = max(peak, 1e-300)
    if not inside.size:  # (a dask chunk wholly outside the mask: nothing to check)
        return None
    asym = asym_abs / scale
    trace = trace_abs / scale
    if project and asym > PROJECT_ASYMMETRY:
        raise FieldError(
            f"Q is far from symmetric (relative asymmetry {asym:.3g}, more than "
            f"{PROJECT_ASYMMETRY:g}): that is not round-off, and projecting would invent a "
            "field. Check the component order of the file (VTK's symmetric order is xx yy "
            "zz xy yz xz) or the array read (array=...)."
        )
    if not (asym > tol or trace > tol):
        return None
    what = f"asymmetry {asym:.3g}" if asym > tol else ""
    what += (", " if what and trace > tol else "") + (f"trace {trace:.3g}" if trace > tol else "")
    if not project:
        raise FieldError(
            f"Q must be symmetric and traceless; relative {what} exceeds tol={tol:g}. "
            "If Q is a full tensor of another convention, pass project=True to project "
            "it onto symmetric-traceless tensors, or check the component order."
        )
    if stacklevel:
        warnings.warn(
            f"Q was not symmetric-traceless ({what}); projected onto symmetric-traceless tensors.",
            HyperseedWarning,
            stacklevel=stacklevel,
        )
    sym = 0.5 * (q + np.swapaxes(q, -1, -2))
    tr = np.trace(sym, axis1=-2, axis2=-1)[..., None, None]
    return sym - tr * np.eye(3) / 3.0


_CHECKED = "hyperseed-checked-"


def _lazily_checked(ds: xr.Dataset, mask: np.ndarray | None, tol: float, project: bool):
    """A copy whose dask Q checks (and with ``project`` projects) each block when it is
    computed, raising the same FieldErrors as for numpy data."""
    Q = ds["Q"]
    data = Q.data
    if str(getattr(data, "name", "")).startswith(_CHECKED):
        return ds  # validated before
    split = [d for d, c in zip(Q.dims[-2:], data.chunks[-2:]) if len(c) > 1]
    if split:
        raise FieldError(
            f"The tensor dims ('i', 'j') of a lazy Q must not be chunked; got chunks "
            f"{dict(zip(Q.dims, data.chunks))}. Chunk the grid or time dims only, e.g. "
            "ds.chunk({'i': -1, 'j': -1})."
        )

    def check(block, block_info=None):
        sub = None
        if mask is not None:
            where = block_info[0]["array-location"][-2 - mask.ndim : -2]
            sub = mask[tuple(slice(a, b) for a, b in where)]
        fixed = _check_values(block, sub, tol, project, stacklevel=0)
        return block if fixed is None else fixed

    import dask.array as da  # (lazy data means dask is installed)

    name = _CHECKED + da.core.tokenize(data, tol, project)
    out = ds.copy()
    out["Q"] = Q.copy(data=data.map_blocks(check, dtype=data.dtype, name=name))
    return out
