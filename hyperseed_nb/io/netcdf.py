"""netCDF and zarr (through xarray): fields with Q or its five components, attrs kept."""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import xarray as xr

from .._validation import require
from ..errors import FieldError
from ..field.container import from_components
from ..field.validation import validate_field
from .attrs import decode_attrs, encode_attrs

# what the back-ends raise for damaged files (a bad chunk raises its codec's RuntimeError)
READ_ERRORS = (OSError, ValueError, KeyError, RuntimeError, TypeError, EOFError, IndexError)

COMPONENT_NAMES = (
    ("Qxx", "Qxy", "Qxz", "Qyy", "Qyz"),
    ("Q_xx", "Q_xy", "Q_xz", "Q_yy", "Q_yz"),
    ("qxx", "qxy", "qxz", "qyy", "qyz"),
    ("Q11", "Q12", "Q13", "Q22", "Q23"),
    ("Q00", "Q01", "Q02", "Q11", "Q12"),
)


def _from_xarray(
    ds: xr.Dataset, *, l_n: float | None, mask: str | None, source: str, project: bool = True
) -> xr.Dataset:
    """A Dataset with either ``Q`` or the five components -> a validated field.

    A time dim called ``time`` is renamed ``t`` (the convention); with ``project``
    a Q that is not symmetric-traceless to the tolerance (round-off of another
    code) is projected with a warning instead of refused.
    """
    if "time" in ds.dims and "t" not in ds.dims:
        ds = ds.rename({"time": "t"})
    attrs = decode_attrs(dict(ds.attrs))
    attrs.setdefault("source", source)
    if l_n is not None:
        attrs["l_n"] = float(l_n)
    if "Q" in ds.data_vars:
        out = ds.assign_attrs(attrs)
        grid = ("z", "y", "x") if "z" in out["Q"].dims else ("y", "x")
        tail = grid + ("i", "j")
        if set(tail) <= set(out["Q"].dims) and out["Q"].dims[-len(tail) :] != tail:
            out["Q"] = out["Q"].transpose(..., *tail)  # files often store (x, y, ...)
        for name in ("mask", "inside"):
            if name in out and out[name].dtype != bool:
                out[name] = out[name] != 0
        if "mask" not in out and "inside" in out and set(out["inside"].dims) == set(grid):
            out = out.rename({"inside": "mask"})
        if "mask" in out and set(out["mask"].dims) == set(grid):
            out["mask"] = out["mask"].transpose(*grid)
        return validate_field(out, project=project)
    for names in COMPONENT_NAMES:
        if all(n in ds.data_vars for n in names):
            comps = [ds[n] for n in names]
            grid = ("z", "y", "x") if "z" in comps[0].dims else ("y", "x")
            lead = [d for d in comps[0].dims if d not in grid]
            if set(lead) - {"t"} or not set(grid) <= set(comps[0].dims):
                raise FieldError(
                    f"{source}: the components have dims {comps[0].dims}; expected (y, x), "
                    "(z, y, x), or either with t first. Select one value of the others "
                    "(ds.isel(...)) first."
                )
            comps = [c.transpose(*lead, *grid) for c in comps]
            t = ds["t"].values if "t" in lead else None
            mvar = mask or next((m for m in ("mask", "inside", "domain") if m in ds), None)
            mval = None
            if mvar is not None:  # (a 3-D field's mask is (z, y, x) or one (y, x) for all)
                m = ds[mvar]
                mval = m.transpose(*[d for d in grid if d in m.dims]).values != 0
            return from_components(
                *[c.values for c in comps],
                x=ds["x"].values,
                y=ds["y"].values,
                z=ds["z"].values if "z" in grid else None,
                t=t,
                mask=mval,
                l_n=attrs.pop("l_n", None),
                attrs=attrs,
            )
    raise FieldError(
        f"{source}: the file has neither a variable 'Q' (dims ..., y, x, i, j) nor the five "
        f"components Qxx, Qxy, Qxz, Qyy, Qyz; its variables are {list(ds.data_vars)}. Rename "
        "them, e.g. ds.rename({'q11': 'Qxx', ...}), and use hs.from_components."
    )


def _chunks(chunks: Any) -> Any:
    """Chunks for xarray, refusing chunked tensor dims (every kernel needs whole tensors)."""
    if isinstance(chunks, dict):
        split = [d for d in ("i", "j") if d in chunks and chunks[d] not in (-1, None, 3)]
        if split:
            raise FieldError(
                f"chunks must not split the tensor dims {split} (each kernel needs whole 3 x 3 "
                f"tensors); got {chunks}. Chunk t (and the grid dims), e.g. chunks={{'t': 1}}."
            )
        return {**chunks, "i": -1, "j": -1}
    return chunks


def read_netcdf(
    path: str | os.PathLike,
    *,
    l_n: float | None = None,
    mask: str | None = None,
    project: bool = True,
    chunks: Any = None,
) -> xr.Dataset:
    """A field from a netCDF file (``Q`` or the five components; attrs restored).

    ``mask`` names the mask variable (default: ``mask``, ``inside`` or ``domain``);
    ``project=False`` refuses a Q that is not symmetric-traceless instead of
    projecting it with a warning. ``chunks`` (e.g. ``{"t": 1}``) opens it lazily,
    dask-backed: each snapshot is read when it is computed.
    """
    try:
        if chunks is not None:
            ds = xr.open_dataset(path, chunks=_chunks(chunks))
        else:
            with xr.open_dataset(path) as ds:
                ds = ds.load()
    except READ_ERRORS as e:
        raise FieldError(f"{path}: not a readable netCDF file ({type(e).__name__}: {e}).") from e
    return _from_xarray(ds, l_n=l_n, mask=mask, source=str(path), project=project)


def read_zarr(
    path: str | os.PathLike,
    *,
    l_n: float | None = None,
    mask: str | None = None,
    project: bool = True,
    chunks: Any = None,
) -> xr.Dataset:
    """A field from a zarr store (as :func:`read_netcdf`, ``chunks`` too)."""
    require("zarr", extra="io", purpose="Reading zarr stores")
    try:
        ds = xr.open_zarr(path, chunks=_chunks(chunks)) if chunks is not None else None
        ds = xr.open_zarr(path).load() if ds is None else ds
    except READ_ERRORS as e:
        raise FieldError(f"{path}: not a readable zarr store ({type(e).__name__}: {e}).") from e
    return _from_xarray(ds, l_n=l_n, mask=mask, source=str(path), project=project)


def _encoded(ds: xr.Dataset) -> xr.Dataset:
    out = ds.copy()
    for name in ("mask", "inside"):
        if name in out and out[name].dtype == bool:
            out[name] = out[name].astype("int8")
    out.attrs = encode_attrs(dict(ds.attrs))
    for v in out.variables.values():
        v.attrs = encode_attrs(dict(v.attrs))
    return out


def write_netcdf(ds: xr.Dataset, p: Path) -> list[Path]:
    """A field to a netCDF file (bool masks as int8, attrs encoded)."""
    _encoded(ds).to_netcdf(p)
    return [p]


def write_zarr(ds: xr.Dataset, p: Path) -> list[Path]:
    """A field to a zarr store."""
    require("zarr", extra="io", purpose="Writing zarr stores")
    with warnings.catch_warnings():  # zarr 3's note on consolidated metadata
        warnings.filterwarnings("ignore", message=".*[Cc]onsolidated metadata.*")
        _encoded(ds).to_zarr(p, mode="w")
    return [p]
