"""Writers: fields to .nc/.zarr/.vti, results and meshes to .vtp (ParaView opens both)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import xarray as xr

from .._validation import require
from ..errors import FieldError
from ..field.validation import validate_field
from ..render.convert import to_pyvista
from .formats import FORMATS
from .netcdf import write_netcdf, write_zarr
from .vtk import write_vti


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
        return write_netcdf(ds, p)
    if ext == ".zarr":
        return write_zarr(ds, p)
    if ext == ".vti":
        return write_vti(ds, p)
    raise FieldError(
        f"{p}: a field is written to .nc, .zarr or .vti; got {ext or '(no extension)'!r}."
    )


def _as_polydata(obj: Any) -> Any:
    require("pyvista", extra="viz", purpose="Writing .vtp files")
    try:
        return to_pyvista(obj)
    except FieldError:
        raise FieldError(
            f"write_vtp takes Hyperstreamlines, a Template, Defects, Seeds or a pyvista mesh "
            f"(tubes, glyphs); got {type(obj).__name__}."
        ) from None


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
