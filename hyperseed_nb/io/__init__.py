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

import glob
import os
from pathlib import Path
from typing import Any

import xarray as xr

from ..errors import FieldError, ParameterError
from ..field.slicing import zslice
from .attrs import decode_attrs, encode_attrs
from .formats import FORMATS, format_of, resolve
from .netcdf import read_netcdf, read_zarr
from .openqmin import read_openqmin, write_openqmin
from .vtk import read_vtk, read_vtk_series
from .writers import write_field, write_vtk, write_vtp


def _vtk_series(p: Path) -> list[Path]:
    """The VTK files a glob pattern matches (a series when there are several)."""
    if not any(c in str(p) for c in "*?["):
        return []
    matches = [Path(m) for m in sorted(glob.glob(str(p)))]
    return matches if matches and all(format_of(m) == "vtk" for m in matches) else []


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
        Passed to the reader: ``l_n`` for all; ``array`` (VTK); ``mask`` and
        ``chunks`` (netCDF, zarr: ``chunks={"t": 1}`` opens the file lazily, dask-backed,
        one snapshot per chunk; an open-Qmin series: each snapshot read when computed);
        ``spacing``, ``snapshots`` (open-Qmin). A glob matching several VTK files is a
        series (:func:`~hyperseed_nb.io.vtk.read_vtk_series`), lazy with ``chunks``.

    Returns
    -------
    xarray.Dataset
        A validated field.
    """
    p = Path(path)
    series = _vtk_series(p) if format in (None, "vtk") else []
    if len(series) > 1:
        return read_vtk_series(series, **options)
    fmt = format_of(p) if format is None else format
    p = resolve(p)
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
    if options.get("chunks") is not None and fmt == "vtk":
        raise ParameterError(
            "chunks= opens series lazily; one VTK file is one snapshot, read whole. Open a "
            "series with a glob, hs.open('run_*.vti', chunks={'t': 1})."
        )
    if fmt == "vtk":
        options.pop("chunks", None)
    try:
        return readers[fmt](p, **options)
    except FieldError as e:  # a reader's own checks name the file; the field's may not
        if p.name in str(e) or str(p) in str(e):
            raise
        raise FieldError(f"{p}: {e}") from e


open_field = open


__all__ = [
    "FORMATS",
    "decode_attrs",
    "encode_attrs",
    "format_of",
    "open",
    "open_field",
    "read_netcdf",
    "read_openqmin",
    "read_vtk",
    "read_zarr",
    "write_field",
    "write_openqmin",
    "write_vtk",
    "write_vtp",
    "zslice",
]
