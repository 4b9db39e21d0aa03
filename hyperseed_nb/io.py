"""Reading fields from files: netCDF/zarr (xarray), VTK (pyvista), open-Qmin text output.

Every reader returns a validated field Dataset (see :mod:`hyperseed_nb.field`).
3-D data are cut to one z-slice (the middle one unless ``z`` is given).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ._validation import require
from .errors import FieldError
from .field import from_arrays, from_components, validate_field

_COMPONENT_NAMES = (
    ("Qxx", "Qxy", "Qxz", "Qyy", "Qyz"),
    ("Q_xx", "Q_xy", "Q_xz", "Q_yy", "Q_yz"),
    ("qxx", "qxy", "qxz", "qyy", "qyz"),
    ("Q11", "Q12", "Q13", "Q22", "Q23"),
    ("Q00", "Q01", "Q02", "Q11", "Q12"),
)


def _from_xarray(ds: xr.Dataset, *, l_n: float | None, mask: str | None) -> xr.Dataset:
    """A Dataset with either ``Q`` or the five components -> a validated field."""
    attrs = dict(ds.attrs)
    if l_n is not None:
        attrs["l_n"] = float(l_n)
    if "Q" in ds.data_vars:
        out = ds.assign_attrs(attrs)
        tail = ("y", "x", "i", "j")
        if set(tail) <= set(out["Q"].dims) and out["Q"].dims[-4:] != tail:
            out["Q"] = out["Q"].transpose(..., *tail)  # files often store (x, y, ...)
        if "mask" in out and out["mask"].dtype != bool:
            out["mask"] = out["mask"] != 0
        return validate_field(out)
    for names in _COMPONENT_NAMES:
        if all(n in ds.data_vars for n in names):
            comps = [ds[n] for n in names]
            lead = [d for d in comps[0].dims if d not in ("x", "y")]
            order = tuple(lead) + ("y", "x")
            comps = [c.transpose(*order) for c in comps]
            t = ds["t"].values if "t" in lead else None
            mvar = mask or next((m for m in ("mask", "inside", "domain") if m in ds), None)
            mval = None if mvar is None else (ds[mvar].transpose("y", "x").values != 0)
            return from_components(
                *[c.values for c in comps],
                x=ds["x"].values,
                y=ds["y"].values,
                t=t,
                mask=mval,
                l_n=attrs.pop("l_n", None),
                attrs=attrs,
            )
    raise FieldError(
        f"The file has neither a variable 'Q' (dims ..., y, x, i, j) nor the five components "
        f"Qxx, Qxy, Qxz, Qyy, Qyz; its variables are {list(ds.data_vars)}. Rename them, e.g. "
        "ds.rename({'q11': 'Qxx', ...}), and use hs.from_components."
    )


def read_vtk(
    path: str | os.PathLike,
    *,
    array: str | None = None,
    z: int | None = None,
    l_n: float | None = None,
) -> xr.Dataset:
    """Q from a VTK image/rectilinear file (``.vti``, ``.vtk``, ``.vtr``).

    The point array holds 9 components (a full tensor), 6 (VTK's symmetric order
    xx, yy, zz, xy, yz, xz) or 5 (Qxx, Qxy, Qxz, Qyy, Qyz).
    """
    pv = require("pyvista", extra="viz", purpose="Reading VTK files")
    mesh = pv.read(str(path))
    if not hasattr(mesh, "dimensions"):
        raise FieldError(
            f"{path}: expected a structured grid (ImageData or RectilinearGrid); got "
            f"{type(mesh).__name__}. Resample it on a uniform grid first (mesh.sample)."
        )
    nx, ny, nz = mesh.dimensions
    names = list(mesh.point_data.keys())
    if array is None:
        cands = [
            n for n in names if mesh.point_data[n].reshape(mesh.n_points, -1).shape[1] in (9, 6, 5)
        ]
        if not cands:
            raise FieldError(
                f"{path}: no point array with 9, 6 or 5 components (Q); arrays: "
                f"{names}. Pass array='name'."
            )
        array = "Q" if "Q" in cands else cands[0]
    a = np.asarray(mesh.point_data[array]).reshape(nz, ny, nx, -1)
    k = nz // 2 if z is None else int(z)
    a = a[k]
    c = a.shape[-1]
    Q = np.empty((ny, nx, 3, 3))
    if c == 9:
        Q = a.reshape(ny, nx, 3, 3)
    elif c == 6:
        xx, yy, zz, xy, yz, xz = (a[..., i] for i in range(6))
        Q = np.stack(
            [np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2
        )
    elif c == 5:
        xx, xy, xz, yy, yz = (a[..., i] for i in range(5))
        Q = np.stack(
            [
                np.stack([xx, xy, xz], -1),
                np.stack([xy, yy, yz], -1),
                np.stack([xz, yz, -xx - yy], -1),
            ],
            -2,
        )
    else:
        raise FieldError(f"{path}: array {array!r} has {c} components; expected 9, 6 or 5.")
    if hasattr(mesh, "x") and not hasattr(mesh, "spacing"):
        x, y = np.asarray(mesh.x), np.asarray(mesh.y)
    else:
        ox, oy, _ = mesh.origin
        sx, sy, _ = mesh.spacing
        x, y = ox + sx * np.arange(nx), oy + sy * np.arange(ny)
    mask = None
    if "mask" in names:
        mask = np.asarray(mesh.point_data["mask"]).reshape(nz, ny, nx)[k] != 0
    return from_arrays(Q, x=x, y=y, mask=mask, l_n=l_n, project=True, attrs={"source": str(path)})


def read_openqmin(
    path: str | os.PathLike, *, z: int | None = None, spacing: float = 1.0, l_n: float | None = None
) -> xr.Dataset:
    """An open-Qmin saved configuration: lines ``x y z Qxx Qxy Qxz Qyy Qyz t d``.

    ``x y z`` are lattice indices; ``t`` the site type: 0 bulk, > 0 boundary sites
    (both inside the domain), < 0 inside an object (outside). Several files of an
    MPI run can be concatenated beforehand. Coordinates are ``spacing * index``.
    """
    data = np.loadtxt(path, ndmin=2)
    if data.shape[1] < 8:
        raise FieldError(
            f"{path}: expected at least 8 columns (x y z Qxx Qxy Qxz Qyy Qyz "
            f"[t d]); got {data.shape[1]}."
        )
    ijk = np.rint(data[:, :3]).astype(int)
    ijk -= ijk.min(axis=0)
    nx, ny, nz = ijk.max(axis=0) + 1
    k = nz // 2 if z is None else int(z)
    sel = ijk[:, 2] == k
    if not sel.any():
        raise FieldError(f"{path}: no lattice sites at z = {k} (z runs 0..{nz - 1}).")
    comps = np.full((5, ny, nx), np.nan)
    ii, jj = ijk[sel, 1], ijk[sel, 0]
    for c in range(5):
        comps[c, ii, jj] = data[sel, 3 + c]
    inside = np.zeros((ny, nx), bool)
    inside[ii, jj] = True
    if data.shape[1] >= 9:
        inside[ii, jj] = data[sel, 8] >= 0
    comps = np.where(inside[None], comps, 0.0)
    x, y = spacing * np.arange(nx), spacing * np.arange(ny)
    return from_components(
        *comps,
        x=x,
        y=y,
        mask=None if inside.all() else inside,
        l_n=l_n,
        attrs={"source": str(path)},
    )


def open_field(path: str | os.PathLike, **options: Any) -> xr.Dataset:
    """Open a field file by its extension.

    ``.nc``, ``.nc4``, ``.cdf``, ``.h5`` (netCDF through xarray), ``.zarr``,
    ``.vti``, ``.vtk``, ``.vtr`` (pyvista), ``.txt``, ``.dat`` (open-Qmin).
    Options go to the reader (``l_n``, ``z``, ``spacing``, ``array``, ``mask``).
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"No such file: {p}")
    ext = p.suffix.lower()
    if ext in (".nc", ".nc4", ".cdf", ".h5", ".zarr"):
        ds = xr.open_zarr(p) if ext == ".zarr" else xr.open_dataset(p)
        return _from_xarray(ds.load(), l_n=options.get("l_n"), mask=options.get("mask"))
    if ext in (".vti", ".vtk", ".vtr"):
        return read_vtk(p, **options)
    if ext in (".txt", ".dat"):
        return read_openqmin(p, **options)
    raise FieldError(
        f"Unknown field file type {ext!r}; expected .nc, .zarr, .vti/.vtk/.vtr or "
        "an open-Qmin .txt/.dat file."
    )
