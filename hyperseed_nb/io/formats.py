"""The file formats and how a path is recognised."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import FieldError
from .openqmin import rank_files

FORMATS: dict[str, tuple[str, ...]] = {
    "netcdf": (".nc", ".nc4", ".cdf", ".h5", ".netcdf"),
    "zarr": (".zarr",),
    "vtk": (".vti", ".vtr", ".vtk"),
    "openqmin": (".txt", ".dat"),
}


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
    if rank_files(p) or (p.is_dir() and any(p.glob("*.txt"))):  # an open-Qmin prefix/folder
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
