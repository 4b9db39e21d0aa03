"""Files in and out: netCDF/zarr (xarray), VTK (pyvista), open-Qmin text output.

Readers return a validated field Dataset (see :mod:`hyperseed_nb.field`). A 3-D
lattice keeps its ``z`` dimension (Q dims ``(..., z, y, x, i, j)`` and a boolean
``inside`` of dims ``(z, y, x)``); :func:`zslice` takes one plane of it for the
2-D method. Writers put fields in ``.nc``/``.zarr``/``.vti`` files and lines,
tubes and glyphs in ``.vtp`` files, which ParaView opens.

=============  =========================================  ==================
format         extensions                                 needs
=============  =========================================  ==================
netCDF         ``.nc`` ``.nc4`` ``.cdf`` ``.h5``          netCDF4 or h5netcdf
zarr           ``.zarr`` (a folder)                       zarr
VTK            ``.vti`` ``.vtr`` ``.vtk`` (legacy)        pyvista
open-Qmin      ``.txt`` ``.dat`` (``.gz``), rank files,   (numpy only)
               a prefix, a folder
=============  =========================================  ==================
"""

from __future__ import annotations

import builtins
import glob
import gzip
import json
import os
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ._validation import require
from .errors import FieldError, ParameterError
from .field import from_components, validate_field

FORMATS: dict[str, tuple[str, ...]] = {
    "netcdf": (".nc", ".nc4", ".cdf", ".h5", ".netcdf"),
    "zarr": (".zarr",),
    "vtk": (".vti", ".vtr", ".vtk"),
    "openqmin": (".txt", ".dat"),
}

_COMPONENT_NAMES = (
    ("Qxx", "Qxy", "Qxz", "Qyy", "Qyz"),
    ("Q_xx", "Q_xy", "Q_xz", "Q_yy", "Q_yz"),
    ("qxx", "qxy", "qxz", "qyy", "qyz"),
    ("Q11", "Q12", "Q13", "Q22", "Q23"),
    ("Q00", "Q01", "Q02", "Q11", "Q12"),
)
_JSON = "json:"  # prefix of attributes that netCDF cannot store natively
open_text = builtins.open  # (this module's own open() reads fields)


def _supported() -> str:
    return "; ".join(f"{k}: {' '.join(v)}" for k, v in FORMATS.items())


def format_of(path: str | os.PathLike) -> str:
    """The format name of a path (see :data:`FORMATS`), or a FieldError listing them."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".gz" and p.name.lower().endswith((".txt.gz", ".dat.gz")):
        return "openqmin"  # compressed text (numpy reads it as is)
    for name, exts in FORMATS.items():
        if ext in exts:
            return name
    if _rank_files(p) or (p.is_dir() and any(p.glob("*.txt"))):  # an open-Qmin prefix/folder
        return "openqmin"
    if not p.exists():
        raise FileNotFoundError(
            f"No such file: {p} (nor open-Qmin rank files {p}_x#y#z#.txt or {p}_t#_x#y#z#.txt)."
        )
    raise FieldError(
        f"{p}: unknown field file type {ext or '(no extension)'!r}. Supported formats: "
        f"{_supported()}. Rename the file, or call the reader directly "
        "(hs.io.read_netcdf, read_zarr, read_vtk, read_openqmin)."
    )


def open(path: str | os.PathLike, *, format: str | None = None, **options: Any) -> xr.Dataset:  # noqa: A001
    """Open a field file, dispatching on its format.

    Parameters
    ----------
    path : str or path
        A file; for open-Qmin also one rank file of a multi-rank save, a prefix
        (``<prefix>`` of ``<prefix>_x#y#z#.txt`` or ``<prefix>_t#_x#y#z#.txt``),
        a glob pattern or a folder.
    format : str, optional
        One of :data:`FORMATS` (default: from the extension).
    **options
        Passed to the reader: ``l_n`` for all; ``array`` (VTK); ``mask`` (netCDF,
        zarr); ``spacing``, ``snapshots`` (open-Qmin).

    Returns
    -------
    xarray.Dataset
        A validated field.
    """
    p = Path(path)
    fmt = format_of(p) if format is None else format
    readers = {
        "netcdf": read_netcdf,
        "zarr": read_zarr,
        "vtk": read_vtk,
        "openqmin": read_openqmin,
    }
    if fmt not in readers:
        raise ParameterError(f"format must be one of {sorted(readers)}; got {fmt!r}.")
    if fmt != "openqmin" and not p.exists():
        raise FileNotFoundError(f"No such file: {p}")
    return readers[fmt](p, **options)


open_field = open


# ------------------------------------------------------------------ attributes


def encode_attrs(attrs: dict) -> dict:
    """Attributes netCDF and zarr can store: bools as ints, None dropped,
    dicts/lists of mixed types as JSON strings (``"json:..."``)."""
    out: dict[str, Any] = {}
    for k, v in attrs.items():
        if v is None:
            continue
        if isinstance(v, (bool, np.bool_)):
            out[k] = int(v)
        elif isinstance(v, (str, int, float, np.integer, np.floating)):
            out[k] = v
        elif isinstance(v, np.ndarray) and v.dtype.kind in "iuf" and v.ndim == 1:
            out[k] = v
        else:
            try:
                out[k] = _JSON + json.dumps(
                    np.asarray(v).tolist() if isinstance(v, np.ndarray) else v
                )
            except TypeError as e:
                raise FieldError(
                    f"attrs[{k!r}] of type {type(v).__name__} cannot be written to a file; "
                    "store a number, string, 1-D numeric array or JSON-able value."
                ) from e
    return out


def decode_attrs(attrs: dict) -> dict:
    """The inverse of :func:`encode_attrs`."""
    out = {}
    for k, v in attrs.items():
        if isinstance(v, str) and v.startswith(_JSON):
            out[k] = json.loads(v[len(_JSON) :])
        elif isinstance(v, np.ndarray) and v.ndim == 0:
            out[k] = v.item()
        else:
            out[k] = v
    return out


# ------------------------------------------------------------------ xarray formats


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
        tail = ("y", "x", "i", "j")
        if set(tail) <= set(out["Q"].dims) and out["Q"].dims[-4:] != tail:
            out["Q"] = out["Q"].transpose(..., *tail)  # files often store (x, y, ...)
        for name in ("mask", "inside"):
            if name in out and out[name].dtype != bool:
                out[name] = out[name] != 0
        if "mask" not in out and "inside" in out and set(out["inside"].dims) == {"x", "y"}:
            out = out.rename({"inside": "mask"})
        if "mask" in out and set(out["mask"].dims) == {"x", "y"}:
            out["mask"] = out["mask"].transpose("y", "x")
        return validate_field(out, project=project)
    for names in _COMPONENT_NAMES:
        if all(n in ds.data_vars for n in names):
            comps = [ds[n] for n in names]
            lead = [d for d in comps[0].dims if d not in ("x", "y")]
            if set(lead) - {"t"}:
                raise FieldError(
                    f"{source}: the components have dims {comps[0].dims}; expected (y, x) "
                    "or (t, y, x). Select one value of the others (ds.isel(z=0)) first."
                )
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
        f"{source}: the file has neither a variable 'Q' (dims ..., y, x, i, j) nor the five "
        f"components Qxx, Qxy, Qxz, Qyy, Qyz; its variables are {list(ds.data_vars)}. Rename "
        "them, e.g. ds.rename({'q11': 'Qxx', ...}), and use hs.from_components."
    )


def read_netcdf(
    path: str | os.PathLike,
    *,
    l_n: float | None = None,
    mask: str | None = None,
    project: bool = True,
) -> xr.Dataset:
    """A field from a netCDF file (``Q`` or the five components; attrs restored).

    ``mask`` names the mask variable (default: ``mask``, ``inside`` or ``domain``);
    ``project=False`` refuses a Q that is not symmetric-traceless instead of
    projecting it with a warning.
    """
    try:
        with xr.open_dataset(path) as ds:
            ds = ds.load()
    except (OSError, ValueError) as e:
        raise FieldError(f"{path}: not a readable netCDF file ({e}).") from e
    return _from_xarray(ds, l_n=l_n, mask=mask, source=str(path), project=project)


def read_zarr(
    path: str | os.PathLike,
    *,
    l_n: float | None = None,
    mask: str | None = None,
    project: bool = True,
) -> xr.Dataset:
    """A field from a zarr store (as :func:`read_netcdf`)."""
    require("zarr", extra="io", purpose="Reading zarr stores")
    try:
        ds = xr.open_zarr(path).load()
    except (OSError, ValueError, KeyError) as e:
        raise FieldError(f"{path}: not a readable zarr store ({e}).") from e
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


def write_field(ds: xr.Dataset, path: str | os.PathLike) -> list[Path]:
    """Write a field to ``.nc``, ``.zarr`` or ``.vti`` (by the extension).

    netCDF and zarr keep everything (time, mask, attrs such as ``l_n`` and the
    simulation parameters). ``.vti`` is one ImageData per snapshot (with a time
    axis: ``<stem>_0000.vti``, ...), holding Q (9 components), the mask and the
    attrs as field data. The Dataset is not changed.

    Returns
    -------
    list of Path
        The files written.
    """
    ds = validate_field(ds)
    p = Path(path)
    ext = p.suffix.lower()
    if ext in FORMATS["netcdf"]:
        _encoded(ds).to_netcdf(p)
        return [p]
    if ext == ".zarr":
        require("zarr", extra="io", purpose="Writing zarr stores")
        with warnings.catch_warnings():  # zarr 3's note on consolidated metadata
            warnings.filterwarnings("ignore", message=".*[Cc]onsolidated metadata.*")
            _encoded(ds).to_zarr(p, mode="w")
        return [p]
    if ext == ".vti":
        return _write_vti(ds, p)
    raise FieldError(
        f"{p}: a field is written to .nc, .zarr or .vti; got {ext or '(no extension)'!r}."
    )


def _image(ds: xr.Dataset, Q: np.ndarray, pv: Any) -> Any:
    x, y = ds["x"].values, ds["y"].values
    z = ds["z"].values if "z" in ds["Q"].dims else np.zeros(1)
    hx = float(x[1] - x[0]) if len(x) > 1 else 1.0
    hy = float(y[1] - y[0]) if len(y) > 1 else 1.0
    hz = float(z[1] - z[0]) if len(z) > 1 else 1.0
    img = pv.ImageData(
        dimensions=(len(x), len(y), len(z)),
        spacing=(hx, hy, hz),
        origin=(float(x[0]), float(y[0]), float(z[0])),
    )
    img.point_data["Q"] = np.ascontiguousarray(Q).reshape(-1, 9)
    return img


def _write_vti(ds: xr.Dataset, p: Path) -> list[Path]:
    pv = require("pyvista", extra="viz", purpose="Writing VTK files")
    has_t = "t" in ds["Q"].dims
    snaps = [ds.isel(t=k) for k in range(ds.sizes["t"])] if has_t else [ds]
    paths = []
    for k, s in enumerate(snaps):
        img = _image(s, s["Q"].values, pv)
        for name in ("mask", "inside"):
            if name in s:
                v = s[name].values.astype(np.uint8)
                if v.ndim == 2 and "z" in s["Q"].dims:
                    v = np.broadcast_to(v, (s.sizes["z"],) + v.shape)
                img.point_data[name] = v.reshape(-1)
        for key, val in encode_attrs(dict(s.attrs)).items():
            img.field_data[key] = np.atleast_1d(val)
        if has_t:
            img.field_data["t"] = np.atleast_1d(float(s["t"]))
        out = p.with_name(f"{p.stem}_{k:04d}.vti") if has_t else p
        img.save(out)
        paths.append(out)
    return paths


# ------------------------------------------------------------------ VTK


def _tensor_from_columns(a: np.ndarray, source: str, array: str) -> np.ndarray:
    """(..., 9 | 6 | 5) columns -> (..., 3, 3)."""
    c = a.shape[-1]
    if c == 9:
        return a.reshape(a.shape[:-1] + (3, 3))
    if c == 6:  # VTK's symmetric order: xx, yy, zz, xy, yz, xz
        xx, yy, zz, xy, yz, xz = (a[..., i] for i in range(6))
    elif c == 5:  # Qxx, Qxy, Qxz, Qyy, Qyz
        xx, xy, xz, yy, yz = (a[..., i] for i in range(5))
        zz = -xx - yy
    else:
        raise FieldError(f"{source}: array {array!r} has {c} components; expected 9, 6 or 5.")
    return np.stack(
        [np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2
    )


def _uniform(v: np.ndarray, axis: str, source: str) -> np.ndarray:
    if len(v) > 2:
        d = np.diff(v)
        if np.any(np.abs(d - d[0]) > 1e-6 * max(abs(d[0]), 1e-300)):
            i = int(np.argmax(np.abs(d - d[0])))
            raise FieldError(
                f"{source}: the {axis} coordinates are not uniform (step {d[0]:g}, but "
                f"{d[i]:g} between {axis} = {v[i]:g} and {v[i + 1]:g}). Resample on a uniform "
                "grid first (pyvista: mesh.sample(pv.ImageData(...)))."
            )
    return v


def read_vtk(
    path: str | os.PathLike, *, array: str | None = None, l_n: float | None = None
) -> xr.Dataset:
    """Q from a VTK image or rectilinear file (``.vti``, ``.vtr``, legacy ``.vtk``).

    The tensor array holds 9 components (a full tensor), 6 (VTK's symmetric order
    xx, yy, zz, xy, yz, xz) or 5 (Qxx, Qxy, Qxz, Qyy, Qyz). Point data are
    preferred; cell data are read on the grid of the cell centres. A structured
    (``.vts``-like) grid is accepted when its points form an axis-aligned uniform
    lattice; curvilinear grids must be resampled first. A point array
    ``mask`` (or ``inside``) marks the domain; field data written by
    :func:`write_field` (``l_n``, parameters) come back as attrs. A grid with
    more than one z plane gives a 3-D field (use :func:`zslice`).
    """
    pv = require("pyvista", extra="viz", purpose="Reading VTK files")
    source = str(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            mesh = pv.read(source)
        except Exception as e:  # VTK raises many kinds
            raise FieldError(f"{source}: not a readable VTK file ({e}).") from e
    problems = [str(w.message) for w in caught if "error" in str(w.message).lower()]
    if problems or mesh is None or mesh.n_points == 0:
        detail = problems[0].splitlines()[-1].strip() if problems else "no points"
        raise FieldError(f"{source}: not a readable VTK file ({detail}).")
    if not hasattr(mesh, "dimensions"):
        raise FieldError(
            f"{source}: expected a structured grid (ImageData or RectilinearGrid); got "
            f"{type(mesh).__name__}. Resample it on a uniform grid first (mesh.sample)."
        )
    nx, ny, nz = mesh.dimensions
    x, y, z = _vtk_axes(mesh, source)
    data = mesh.point_data
    names = list(data.keys())

    def tensors(arrays: Any, n: int) -> list[str]:
        return [
            k for k in arrays.keys() if np.asarray(arrays[k]).reshape(n, -1).shape[1] in (9, 6, 5)
        ]

    cands = tensors(mesh.point_data, mesh.n_points)
    cell_cands = tensors(mesh.cell_data, mesh.n_cells)
    if (array is None and not cands and cell_cands) or (
        array is not None and array not in names and array in mesh.cell_data
    ):
        # cell data (common in simulator output): the cell centres form the grid
        data, names, cands = mesh.cell_data, list(mesh.cell_data.keys()), cell_cands
        x, y, z = (0.5 * (v[1:] + v[:-1]) if len(v) > 1 else v for v in (x, y, z))
        nx, ny, nz = len(x), len(y), len(z)
    if array is None:
        if not cands:
            raise FieldError(
                f"{source}: no point or cell array with 9, 6 or 5 components (Q); arrays: "
                f"{names + list(mesh.cell_data.keys())}. Pass array='name'."
            )
        array = "Q" if "Q" in cands else cands[0]
    elif array not in names:
        raise FieldError(f"{source}: no point array {array!r}; arrays: {names}.")
    a = np.asarray(data[array], dtype=float).reshape(nz, ny, nx, -1)
    Q = _tensor_from_columns(a, source, array)
    attrs = {}
    for key in mesh.field_data.keys():
        if key == "t":
            continue
        v = np.asarray(mesh.field_data[key])
        v = v.reshape(-1)[0] if v.size == 1 else v
        attrs[key] = v.item() if isinstance(v, np.generic) else v
    attrs = decode_attrs(attrs)
    attrs["source"] = source
    if l_n is not None:
        attrs["l_n"] = float(l_n)
    inside = None
    for name in ("mask", "inside"):
        if name in names:
            inside = np.asarray(data[name]).reshape(nz, ny, nx) != 0
    return _field_3d(Q, x, y, z, inside, attrs, project=True)


def _vtk_axes(mesh: Any, source: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The x, y, z node coordinates of an image, rectilinear or axis-aligned structured grid."""
    nx, ny, nz = mesh.dimensions
    if hasattr(mesh, "spacing"):  # ImageData
        (ox, oy, oz), (sx, sy, sz) = mesh.origin, mesh.spacing
        return ox + sx * np.arange(nx), oy + sy * np.arange(ny), oz + sz * np.arange(nz)
    if hasattr(mesh, "x") and np.ndim(mesh.x) == 1:  # RectilinearGrid
        axes = tuple(np.asarray(getattr(mesh, c), float) for c in ("x", "y", "z"))
    else:  # StructuredGrid: accepted when its points form an axis-aligned lattice
        pts = np.asarray(mesh.points, float).reshape(nz, ny, nx, 3)
        axes = (pts[0, 0, :, 0], pts[0, :, 0, 1], pts[:, 0, 0, 2])
        Z, Y, X = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
        if not np.allclose(pts, np.stack([X, Y, Z], -1), atol=1e-9 * max(np.ptp(pts), 1.0)):
            raise FieldError(
                f"{source}: the structured grid is curvilinear (its points are not an "
                "axis-aligned lattice). Resample it on a uniform grid first "
                "(pyvista: pv.ImageData(...).sample(mesh))."
            )
    for v, c in zip(axes, "xyz"):
        _uniform(v, c, source)
    return axes


def _field_3d(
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
            ds["inside"] = (("z", "y", "x"), inside)
    for name, (vdims, values) in (extra or {}).items():
        if nz == 1:
            vdims, values = vdims[1:], values[0]
        ds[name] = (vdims, values)
    return validate_field(ds, project=project)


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


# ------------------------------------------------------------------ open-Qmin

_RANK = re.compile(r"^(?P<base>.*)_x(?P<x>\d+)y(?P<y>\d+)z(?P<z>\d+)\.txt(?P<gz>\.gz)?$")
_SNAP = re.compile(r"^(?P<prefix>.*)_t(?P<it>\d+)$")
_QMIN_COLUMNS = "x y z Qxx Qxy Qxz Qyy Qyz t d"


def _rank_files(p: Path) -> list[Path]:
    """Rank files of an open-Qmin prefix ``p`` (``p_x#y#z#.txt`` or ``p_t#_x#y#z#.txt``)."""
    pat = glob.escape(str(p))
    found = [f for ext in (".txt", ".txt.gz") for f in glob.glob(pat + "_x*y*z*" + ext)]
    found += [f for ext in (".txt", ".txt.gz") for f in glob.glob(pat + "_t*_x*y*z*" + ext)]
    return sorted(Path(f) for f in found if _RANK.match(Path(f).name))


def _openqmin_sets(path: Path, snapshots: bool | None) -> list[tuple[int | None, list[Path]]]:
    """(iteration, rank files) of every snapshot that ``path`` names."""
    if path.is_dir():
        files = sorted(f for f in path.glob("*.txt*") if _RANK.match(f.name))
        if not files:
            files = sorted(f for f in path.glob("*") if f.name.endswith((".txt", ".txt.gz")))
        if not files:
            raise FieldError(f"{path}: the folder holds no open-Qmin .txt files.")
    elif any(c in str(path) for c in "*?["):
        files = sorted(Path(f) for f in glob.glob(str(path)))
        if not files:
            raise FileNotFoundError(f"No files match {path}")
    elif path.exists():
        m = _RANK.match(path.name)
        if m is None:  # one plain (possibly concatenated) file
            return [(None, [path])]
        files = _rank_files(path.with_name(m["base"]))
        sm = _SNAP.match(m["base"])
        if snapshots and sm is not None:  # every snapshot of this prefix
            files = _rank_files(path.with_name(sm["prefix"]))
    else:
        files = _rank_files(path)
        if not files:
            raise FileNotFoundError(
                f"No such file: {path} (nor open-Qmin rank files {path}_x#y#z#.txt or "
                f"{path}_t#_x#y#z#.txt)."
            )
    groups: dict[str, list[Path]] = {}
    plain = []
    for f in files:
        m = _RANK.match(f.name)
        if m is None:
            plain.append(f)
        else:
            groups.setdefault(m["base"], []).append(f)
    if plain and groups:
        raise FieldError(
            f"{path}: mixes rank files (*_x#y#z#.txt) with other .txt files "
            f"({plain[0].name}); open one set at a time."
        )
    if plain:
        return [(None, plain)] if len(plain) == 1 else [(k, [f]) for k, f in enumerate(plain)]
    sets = []
    for base, fs in groups.items():
        sm = _SNAP.match(base)
        sets.append((int(sm["it"]) if sm else None, fs))
    if len(sets) > 1 and any(it is None for it, _ in sets):
        names = sorted(groups)
        raise FieldError(
            f"{path}: found several sets of rank files ({', '.join(names[:4])}); "
            "snapshots must be named <prefix>_t<iteration>_x#y#z#.txt. Open one prefix."
        )
    sets.sort(key=lambda s: s[0])
    _check_ranks(sets)
    return sets


def _check_ranks(sets: list[tuple[int | None, list[Path]]]) -> None:
    """Every snapshot has the full box of rank files x0..X, y0..Y, z0..Z.

    (A missing file of the highest rank in every direction cannot be told from
    the names; the stitched lattice is then smaller than the run's.)
    """
    ref = None
    for _, files in sets:
        ranks = {}
        for f in files:
            m = _RANK.match(f.name)
            ranks[(int(m["x"]), int(m["y"]), int(m["z"]))] = f
        box = [max(r[a] for r in ranks) + 1 for a in range(3)]
        want = {(i, j, k) for i in range(box[0]) for j in range(box[1]) for k in range(box[2])}
        missing = sorted(want - set(ranks))
        base = _RANK.match(files[0].name)["base"]
        if missing:
            gz = _RANK.match(files[0].name)["gz"] or ""
            names = [f"{base}_x{i}y{j}z{k}.txt{gz}" for i, j, k in missing]
            raise FieldError(
                f"open-Qmin save {base}: rank file(s) missing: {', '.join(names[:6])}"
                f"{' ...' if len(names) > 6 else ''} (found {len(ranks)} of "
                f"{len(want)} for a {box[0]}x{box[1]}x{box[2]} rank grid). Copy every "
                "rank's file into the folder."
            )
        if ref is not None and set(ranks) != ref:
            raise FieldError(
                f"open-Qmin snapshot {base} has ranks {sorted(ranks)}; the first snapshot "
                f"has {sorted(ref)}. Every snapshot needs the same rank files."
            )
        ref = set(ranks)


def _load_table(path: Path) -> np.ndarray:
    """The numeric table of one open-Qmin file; a malformed line gives its number."""
    try:
        data = np.loadtxt(path, ndmin=2, comments="#")
    except ValueError:
        data = None
    if data is not None and data.size and data.shape[1] in (8, 9, 10):
        return data
    # find the first bad line, for the message
    expected = None
    opener = gzip.open if path.suffix.lower() == ".gz" else open_text
    with opener(path, "rt") as fh:
        for lineno, line in enumerate(fh, 1):
            s = line.split("#", 1)[0].split()
            if not s:
                continue
            try:
                [float(v) for v in s]
            except ValueError:
                raise FieldError(
                    f"{path}, line {lineno}: not numbers: {line.strip()[:80]!r}. Expected "
                    f"the columns {_QMIN_COLUMNS}."
                ) from None
            if expected is None:
                expected = len(s)
                if expected not in (8, 9, 10):
                    raise FieldError(
                        f"{path}, line {lineno}: {expected} columns; expected 10 "
                        f"({_QMIN_COLUMNS}), or 8 without t and d."
                    )
            elif len(s) != expected:
                raise FieldError(
                    f"{path}, line {lineno}: {len(s)} columns where the file has "
                    f"{expected} ({_QMIN_COLUMNS}); the line is truncated or corrupt: "
                    f"{line.strip()[:80]!r}."
                )
    raise FieldError(f"{path}: no data lines; expected lines of {_QMIN_COLUMNS}.")


def _lattice_axis(v: np.ndarray, axis: str, source: str) -> tuple[np.ndarray, np.ndarray]:
    """Unique lattice positions along one axis (uniform step) and each row's index."""
    r = np.rint(v)
    bad = np.abs(v - r) > 1e-6
    if bad.any():
        raise FieldError(
            f"{source}: {axis} = {v[bad][0]!r} is not a lattice position (open-Qmin writes "
            "integer site coordinates)."
        )
    u, idx = np.unique(r.astype(np.int64), return_inverse=True)
    if len(u) > 2:
        d = np.diff(u)
        if np.any(d != d[0]):
            i = int(np.argmax(d != d[0]))
            raise FieldError(
                f"{source}: the lattice is not uniform along {axis}: step {d[0]} but a gap "
                f"of {d[i]} between {axis} = {u[i]} and {u[i + 1]} (a rank file or lines "
                "are missing?)."
            )
    return u, idx


def _read_openqmin_set(files: list[Path]) -> tuple[np.ndarray, ...]:
    """Stitch the rank files of one snapshot: (xs, ys, zs, comps (5, nz, ny, nx), types)."""
    tables = [_load_table(f) for f in files]
    ncols = {t.shape[1] for t in tables}
    if len(ncols) > 1:
        raise FieldError(
            f"{files[0].parent}: the rank files have different column counts {sorted(ncols)}."
        )
    data = np.vstack(tables)
    source = files[0].name if len(files) == 1 else f"{files[0].name} (+{len(files) - 1} ranks)"
    xs, ix = _lattice_axis(data[:, 0], "x", source)
    ys, iy = _lattice_axis(data[:, 1], "y", source)
    zs, iz = _lattice_axis(data[:, 2], "z", source)
    nx, ny, nz = len(xs), len(ys), len(zs)
    flat = (iz * ny + iy) * nx + ix
    counts = np.bincount(flat, minlength=nx * ny * nz)
    if np.any(counts > 1):
        k = int(np.argmax(counts > 1))
        raise FieldError(
            f"{source}: the site ({xs[k % nx]}, {ys[(k // nx) % ny]}, {zs[k // (nx * ny)]}) "
            "appears more than once (the same rank file given twice?)."
        )
    if np.any(counts == 0):
        k = int(np.argmax(counts == 0))
        raise FieldError(
            f"{source}: {int(np.sum(counts == 0))} of {nx * ny * nz} lattice sites are "
            f"missing, e.g. ({xs[k % nx]}, {ys[(k // nx) % ny]}, {zs[k // (nx * ny)]}); a "
            "file is truncated or a rank file is missing."
        )
    comps = np.empty((5, nz * ny * nx))
    comps[:, flat] = data[:, 3:8].T
    types = np.zeros(nz * ny * nx, np.int64)
    if data.shape[1] >= 9:
        types[flat] = np.rint(data[:, 8]).astype(np.int64)
    return xs, ys, zs, comps.reshape(5, nz, ny, nx), types.reshape(nz, ny, nx)


def read_openqmin(
    path: str | os.PathLike,
    *,
    spacing: float = 1.0,
    l_n: float | None = None,
    snapshots: bool | None = None,
) -> xr.Dataset:
    """An open-Qmin save: lines ``x y z Qxx Qxy Qxz Qyy Qyz t d``.

    ``x y z`` are global lattice sites (a ``latticeSkip`` save keeps every k-th);
    ``t`` is the site type: 0 bulk, > 0 boundary sites (both inside the material),
    < 0 sites inside an object, which become the mask (False). Each MPI rank writes
    ``<prefix>_x#y#z#.txt``; they are stitched together. Snapshots
    ``<prefix>_t<iteration>_x#y#z#.txt`` become a time axis ``t`` (the iteration).
    A lattice with several z planes keeps ``z`` (see :func:`zslice`).

    Parameters
    ----------
    path : str or path
        One rank file (its snapshot, all ranks), a prefix (all snapshots), a
        folder, a glob pattern, or a plain single file.
    spacing : float
        Lattice spacing: coordinates are ``spacing * site``.
    l_n : float, optional
        Nematic correlation length in the units of the coordinates.
    snapshots : bool, optional
        With a rank file of a snapshot: True reads every snapshot of its prefix.
    """
    spacing = float(spacing)
    if not spacing > 0:
        raise ParameterError(f"spacing must be > 0; got {spacing!r}.")
    p = Path(path)
    sets = _openqmin_sets(p, snapshots)
    parts = [_read_openqmin_set(files) for _, files in sets]
    xs, ys, zs, _, types = parts[0]
    for (_, files), part in zip(sets[1:], parts[1:]):
        if any(not np.array_equal(a, b) for a, b in zip(part[:3], (xs, ys, zs))):
            raise FieldError(
                f"{files[0].name}: the lattice differs from the first snapshot's "
                f"({len(part[0])}x{len(part[1])}x{len(part[2])} vs {len(xs)}x{len(ys)}x{len(zs)})."
            )
    inside = types >= 0
    if not inside.any():
        raise FieldError(f"{p}: every site has a negative type (inside an object): no material.")
    comps = np.stack([part[3] for part in parts])  # (nt, 5, nz, ny, nx)
    comps = np.where(inside[None, None], comps, 0.0)
    xx, xy, xz, yy, yz = (comps[:, c] for c in range(5))
    Q = np.stack(
        [
            np.stack([xx, xy, xz], -1),
            np.stack([xy, yy, yz], -1),
            np.stack([xz, yz, -xx - yy], -1),
        ],
        -2,
    )
    iters = [it for it, _ in sets]
    has_t = len(sets) > 1 or iters[0] is not None
    attrs: dict[str, Any] = {
        "source": str(p),
        "lattice_spacing": spacing,
        "lattice_stride": int(xs[1] - xs[0]) if len(xs) > 1 else 1,
    }
    if has_t:
        attrs["t_units"] = "iteration"
    if l_n is not None:
        attrs["l_n"] = float(l_n)
    t = np.array([it if it is not None else k for k, it in enumerate(iters)]) if has_t else None
    return _field_3d(
        Q if has_t else Q[0],
        spacing * xs.astype(float),
        spacing * ys.astype(float),
        spacing * zs.astype(float),
        inside,
        attrs,
        t=t,
        extra={"site_type": (("z", "y", "x"), types.astype(np.int8))},
        project=True,
    )


def write_openqmin(
    ds: xr.Dataset, prefix: str | os.PathLike, *, ranks: tuple[int, int, int] = (1, 1, 1)
) -> list[Path]:
    """Write a (2-D or 3-D, single-time) field as open-Qmin rank files.

    Sites are ``rint(coordinate / h)`` with the grid spacing h (x, y and z
    spacings must agree), the site type 0 inside the mask and -1 outside, and
    ``d`` the largest eigenvalue of Q. ``ranks`` splits the lattice into that
    many blocks along x, y, z, one file ``<prefix>_x#y#z#.txt`` each.
    """
    ds = validate_field(ds)
    if "t" in ds["Q"].dims:
        raise FieldError("write_openqmin writes one snapshot; select one with ds.isel(t=k).")
    Q = ds["Q"].values
    if "z" not in ds["Q"].dims:
        Q = Q[None]
    nz, ny, nx = Q.shape[:3]
    x, y = ds["x"].values, ds["y"].values
    h = float(x[1] - x[0])
    ii = np.rint(x / h).astype(int)
    jj = np.rint(y / h).astype(int)
    kk = np.rint(ds["z"].values / h).astype(int) if "z" in ds["Q"].dims else np.zeros(1, int)
    if "inside" in ds:
        inside = ds["inside"].values
    elif "mask" in ds:
        inside = np.broadcast_to(ds["mask"].values, (nz, ny, nx))
    else:
        inside = np.ones((nz, ny, nx), bool)
    lam = np.linalg.eigvalsh(Q)[..., -1]
    K, J, I = np.meshgrid(kk, jj, ii, indexing="ij")
    cols = np.column_stack(
        [
            I.ravel(),
            J.ravel(),
            K.ravel(),
            Q[..., 0, 0].ravel(),
            Q[..., 0, 1].ravel(),
            Q[..., 0, 2].ravel(),
            Q[..., 1, 1].ravel(),
            Q[..., 1, 2].ravel(),
            np.where(inside, 0, -1).ravel(),
            np.where(inside, lam, 0.0).ravel(),
        ]
    )
    rx, ry, rz = (int(r) for r in ranks)
    blocks = [np.array_split(np.arange(n), r) for n, r in ((nx, rx), (ny, ry), (nz, rz))]
    flat = np.arange(nz * ny * nx).reshape(nz, ny, nx)
    out = []
    fmt = "%i\t%i\t%i\t%.9g\t%.9g\t%.9g\t%.9g\t%.9g\t%i\t%.9g"
    for a, bx in enumerate(blocks[0]):
        for b, by in enumerate(blocks[1]):
            for c, bz in enumerate(blocks[2]):
                rows = flat[np.ix_(bz, by, bx)].ravel()
                f = Path(f"{prefix}_x{a}y{b}z{c}.txt")
                np.savetxt(f, cols[rows], fmt=fmt)
                out.append(f)
    return out


# ------------------------------------------------------------------ meshes out


def _as_polydata(obj: Any) -> Any:
    pv = require("pyvista", extra="viz", purpose="Writing .vtp files")
    if hasattr(obj, "to_pyvista"):  # Hyperstreamlines, Template
        return obj.to_pyvista()
    if isinstance(obj, pv.DataSet):
        return obj
    from .defects import Defects
    from .seeding import Seeds

    if isinstance(obj, (Defects, Seeds)):
        pts = np.asarray(obj.points if isinstance(obj, Seeds) else obj.positions, float)
        poly = pv.PolyData(np.column_stack([pts, np.zeros(len(pts))]) if len(pts) else None)
        if isinstance(obj, Defects) and len(pts):
            poly.point_data["charge"] = np.asarray(obj.charges, float)
        return poly
    raise FieldError(
        f"write_vtp takes Hyperstreamlines, a Template, Defects, Seeds or a pyvista mesh "
        f"(tubes, glyphs); got {type(obj).__name__}."
    )


def write_vtp(obj: Any, path: str | os.PathLike) -> Path:
    """Write lines, tubes, glyphs, a template, defects or seeds to a ``.vtp`` file."""
    p = Path(path)
    if p.suffix.lower() != ".vtp":
        raise FieldError(f"{p}: meshes are written as .vtp (VTK PolyData); got {p.suffix!r}.")
    poly = _as_polydata(obj)
    if not hasattr(poly, "lines"):  # e.g. an UnstructuredGrid from glyphing
        poly = poly.extract_surface()
    poly.save(p)
    return p


def write_vtk(items: dict[str, Any], folder: str | os.PathLike) -> list[Path]:
    """Write several results at once: ``{"lines": L, "tubes": mesh, ...}`` ->
    ``folder/<name>.vtp`` (a Dataset value becomes ``<name>.vti``)."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for name, obj in items.items():
        if obj is None:
            continue
        if isinstance(obj, xr.Dataset):
            paths += write_field(obj, out / f"{name}.vti")
        else:
            paths.append(write_vtp(obj, out / f"{name}.vtp"))
    return paths
