"""The file formats and how a path is recognised."""

from __future__ import annotations

import glob
import os
from pathlib import Path

from ..errors import FieldError
from .openqmin import rank_files

FORMATS: dict[str, tuple[str, ...]] = {
    "netcdf": (".nc", ".nc4", ".cdf", ".h5", ".netcdf"),
    "zarr": (".zarr",),
    "vtk": (".vti", ".vtr", ".vts", ".vtk"),
    "openqmin": (".txt", ".dat"),
    "image": (".tif", ".tiff", ".png", ".jpg", ".jpeg", ".bmp"),
}


def _supported() -> str:
    return "; ".join(f"{k}: {' '.join(v)}" for k, v in FORMATS.items())


def resolve(path: str | os.PathLike) -> Path:
    """The path itself, or the one file a glob pattern matches (open-Qmin globs stay)."""
    p = Path(path)
    if any(c in str(p) for c in "*?["):
        matches = sorted(glob.glob(str(p)))
        if len(matches) == 1 and _kind(Path(matches[0])) not in (None, "openqmin"):
            return Path(matches[0])
    return p


def _kind(p: Path) -> str | None:
    ext = p.suffix.lower()
    if p.name.lower().endswith((".txt.gz", ".dat.gz")):
        return "openqmin"
    return next((name for name, exts in FORMATS.items() if ext in exts), None)


def format_of(path: str | os.PathLike) -> str:
    """The format name of a path (see :data:`FORMATS`), or a FieldError listing them."""
    p = Path(path)
    ext = p.suffix.lower()
    if any(c in str(p) for c in "*?["):
        matches = sorted(glob.glob(str(p)))
        if not matches:
            raise FileNotFoundError(f"No file matches the pattern {p}.")
        kinds = {_kind(Path(m)) for m in matches}
        if kinds == {"openqmin"}:
            return "openqmin"  # a glob of open-Qmin rank files: one set
        if len(matches) == 1 and None not in kinds:
            return kinds.pop()
        raise FieldError(
            f"{p} matches {len(matches)} files ({', '.join(Path(m).name for m in matches[:3])}"
            f"{', ...' if len(matches) > 3 else ''}); hs.open reads one field file, or an "
            "open-Qmin set given by a glob of its rank files. Open one file, or combine a "
            "series with xr.open_mfdataset(...) and hs.validate_field."
        )
    if ext == ".gz" and p.name.lower().endswith((".txt.gz", ".dat.gz")):
        return "openqmin"  # compressed text (numpy reads it as is)
    for name, exts in FORMATS.items():
        if ext in exts:
            return name
    if p.is_dir():  # an open-Qmin folder (the reader says what it holds, or can't read)
        return "openqmin"
    if rank_files(p):  # an open-Qmin prefix
        return "openqmin"
    if not p.exists():
        raise FileNotFoundError(
            f"No such file: {p} (nor open-Qmin rank files {p}_x#y#z#.txt or {p}_t#_x#y#z#.txt)."
        )
    raise FieldError(
        f"{p}: unknown field file type {ext or '(no extension)'!r}. Supported formats: "
        f"{_supported()}. Rename the file, or call the reader directly "
        "(hs.io.read_netcdf, read_zarr, read_vtk, read_openqmin, hs.from_image)."
    )
