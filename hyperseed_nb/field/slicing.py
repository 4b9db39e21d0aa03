"""Planes of 3-D fields, as 2-D fields for the 2-D pipeline."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..errors import ParameterError
from .validation import validate_field


def zslice(ds: xr.Dataset, z: float | None = None, *, index: int | None = None) -> xr.Dataset:
    """One z-plane of a 3-D field, as a 2-D field for the method.

    Parameters
    ----------
    z : float, optional
        The plane nearest to this coordinate.
    index : int, optional
        The plane's index (default: the middle plane).

    The plane's ``inside`` becomes the 2-D ``mask``; ``attrs["z_slice"]`` records it.
    A 2-D field is returned unchanged.
    """
    if "z" not in ds["Q"].dims:
        return ds
    nz = ds.sizes["z"]
    if z is not None and index is not None:
        raise ParameterError("give z (a coordinate) or index, not both.")
    if z is not None:
        index = int(np.argmin(np.abs(ds["z"].values - float(z))))
    k = nz // 2 if index is None else int(index)
    if not -nz <= k < nz:
        raise ParameterError(f"index must be in [0, {nz - 1}] (the z planes); got {index}.")
    out = ds.isel(z=k)
    zval = float(out["z"])
    out = out.drop_vars("z")
    if "inside" in out:
        plane = out["inside"].values
        out = out.drop_vars("inside")
        if not plane.all():
            out["mask"] = (("y", "x"), plane)
    out.attrs = dict(ds.attrs, z_slice=zval)
    return validate_field(out)
