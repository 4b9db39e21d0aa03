"""Fields from 3-D lattices (VTK, open-Qmin): the z axis kept, or dropped when nz = 1."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from ..field.validation import validate_field


def field_3d(
    Q: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    inside: np.ndarray | None,
    attrs: dict,
    *,
    t: np.ndarray | None = None,
    extra: dict | None = None,
    project: bool = False,
) -> xr.Dataset:
    """Q of shape ([nt,] nz, ny, nx, 3, 3) -> a field; the z axis is dropped when nz == 1."""
    lead = ("t",) if t is not None else ()
    coords: dict[str, Any] = {"x": x, "y": y}
    if t is not None:
        coords["t"] = t
    nz = Q.shape[-5]
    if nz == 1:
        Q = Q[..., 0, :, :, :, :]
        dims = lead + ("y", "x", "i", "j")
    else:
        coords["z"] = z
        dims = lead + ("z", "y", "x", "i", "j")
    ds = xr.Dataset({"Q": (dims, Q)}, coords=coords, attrs=attrs)
    if inside is not None and not inside.all():
        if nz == 1:
            ds["mask"] = (("y", "x"), inside[0])
        else:
            ds["mask"] = (("z", "y", "x"), inside)
    for name, (vdims, values) in (extra or {}).items():
        if nz == 1:
            vdims, values = vdims[1:], values[0]
        ds[name] = (vdims, values)
    return validate_field(ds, project=project)


def site_types(ds: xr.Dataset, inside: np.ndarray) -> np.ndarray:
    """open-Qmin site types of a (nz, ny, nx) lattice: the Dataset's own when they agree
    with its mask, else objects (1) outside the mask and their LC neighbours -1."""
    if "site_type" in ds:
        given = np.broadcast_to(np.asarray(ds["site_type"].values), inside.shape)
        if np.array_equal(given <= 0, inside):
            return given.astype(np.int64)
    types = np.where(inside, 0, 1)
    obj = ~inside
    near = np.zeros_like(obj)
    for axis in range(3):
        if obj.shape[axis] > 1:
            for shift in (-1, 1):
                near |= np.roll(obj, shift, axis=axis)
    types[near & inside] = -1
    return types
