"""Planes of 3-D fields, as 2-D fields for the 2-D pipeline."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..errors import ParameterError
from .validation import validate_field


def zslice(ds: xr.Dataset, z: float | None = None, *, index: int | None = None) -> xr.Dataset:
    """One z-plane of a 3-D field, as a 2-D field for the method.

    The plane's ``inside`` becomes the 2-D ``mask``; ``attrs["z_slice"]`` records it.
    A 2-D field is returned unchanged.

    Parameters
    ----------
    z : float, optional
        The plane nearest to this coordinate.
    index : int, optional
        The plane's index (default: the middle plane).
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
    for name in ("mask", "inside"):
        if name in out and out[name].dims == ("y", "x"):
            plane = np.asarray(out[name].values, bool)
            out = out.drop_vars(name)
            if not plane.all():
                out["mask"] = (("y", "x"), plane)
    out.attrs = dict(ds.attrs, z_slice=zval)
    return validate_field(out)


# the plane's in-plane axes (its "x", "y") and normal, as rows of a rotation
_FRAMES = {
    "z": ("x", "y", np.eye(3)),
    "y": ("x", "z", np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])),
    "x": ("y", "z", np.array([[0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]])),
}


def plane(
    ds: xr.Dataset, *, x: float | None = None, y: float | None = None, z: float | None = None
) -> xr.Dataset:
    """The 2-D field of the grid plane nearest ``x=``, ``y=`` or ``z=`` of a 3-D field.

    The plane's own axes become the 2-D field's ``x`` and ``y`` (for ``x=``: y and z;
    for ``y=``: x and z; for ``z=``: x and y), and Q is rotated into that frame, so
    the in-plane director and every 2-D stage see the plane as drawn. ``attrs``
    record the cut: ``plane_axis`` (the normal's name), ``plane_position`` (the plane's
    coordinate, a float), ``plane`` (both as text, e.g. ``"y=0.5"``, for display) and
    ``plane_axes`` (the original names of the new x and y).
    """
    given = {k: v for k, v in (("x", x), ("y", y), ("z", z)) if v is not None}
    if len(given) != 1:
        raise ParameterError(
            f"give exactly one of x=, y=, z= (the coordinate of the plane); got {sorted(given)}."
        )
    if "z" not in ds["Q"].dims:
        raise ParameterError("slice() cuts 3-D fields; this field is already 2-D (no z axis).")
    ((axis, value),) = given.items()
    coord = ds[axis].values
    if np.ndim(value) != 0 or isinstance(value, (str, bool)):
        raise ParameterError(
            f"{axis}= takes one coordinate (a number) of the plane; got {value!r}. For several "
            f"planes, call slice once per plane, or use ds.sel({axis}=[...])."
        )
    value = float(value)
    lo, hi = float(coord[0]), float(coord[-1])
    if not lo - 1e-9 * (hi - lo) <= value <= hi + 1e-9 * (hi - lo):
        raise ParameterError(f"{axis}={value:g} is outside the field ({axis} in [{lo:g}, {hi:g}]).")
    k = int(np.argmin(np.abs(coord - value)))
    a, b, R = _FRAMES[axis]
    cut = ds.isel({axis: k})
    Q = cut["Q"].transpose(..., b, a, "i", "j")
    q = np.einsum("ab,...bc,dc->...ad", R, np.asarray(Q.values), R)
    lead = Q.dims[:-4]
    coords = {"x": np.asarray(ds[a].values, float), "y": np.asarray(ds[b].values, float)}
    coords.update({d: ds[d].values for d in lead})
    out = xr.Dataset({"Q": (lead + ("y", "x", "i", "j"), q)}, coords=coords)
    if "mask" in cut:
        m = np.asarray(cut["mask"].transpose(b, a).values, bool)
        if not m.all():
            out["mask"] = (("y", "x"), m)
    at = float(coord[k])
    out.attrs = dict(
        ds.attrs, plane=f"{axis}={at:g}", plane_axis=axis, plane_position=at, plane_axes=a + b
    )
    return validate_field(out)
