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

open-Qmin and VTK are also xarray backends, ``xr.open_dataset(path, engine="openqmin")``
and ``engine="hyperseed_vtk"`` (:mod:`hyperseed_nb.io.backends`), which :func:`open`
reads through.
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
from .backends import (
    OpenQminBackendEntrypoint,
    VtkBackendEntrypoint,
    check_keywords,
    open_with,
    read_openqmin,
)
from .formats import FORMATS, format_of, resolve
from .netcdf import read_netcdf, read_zarr
from .openqmin import write_openqmin
from .particles import ParticleFrames, gsd_field, lammps_dump_field, read_gsd, read_lammps_dump
from .vtk import read_vtk, read_vtk_series
from .writers import write_field, write_vtk, write_vtp

_ENGINES = {"openqmin": OpenQminBackendEntrypoint, "vtk": VtkBackendEntrypoint}


def _vtk_series(p: Path) -> list[Path]:
    """The VTK files a glob pattern matches (a series when there are several)."""
    if not any(c in str(p) for c in "*?["):
        return []
    matches = [Path(m) for m in sorted(glob.glob(str(p)))]
    return matches if matches and all(format_of(m) == "vtk" for m in matches) else []


def _read_image(path: Path, **options: Any) -> xr.Dataset:
    """A microscope image (or TIFF stack) as a field: :func:`hyperseed_nb.from_image`."""
    from ..sources.image import from_image

    return from_image(path, **options)


@check_keywords("hs.open")
def open(path: str | os.PathLike, *, format: str | None = None, **options: Any) -> xr.Dataset:  # noqa: A001
    """Open a field file, dispatching on its format.

    open-Qmin saves and VTK files are read by the xarray backends ``engine="openqmin"``
    and ``engine="hyperseed_vtk"`` (:mod:`hyperseed_nb.io.backends`), so
    ``xr.open_dataset(path, engine=...)`` gives the same field; ``hs.open`` adds the
    choice of the format, reading everything now (or lazily with ``chunks``) and the
    validation.

    Parameters
    ----------
    path : str or path
        A file; for open-Qmin also one rank file of a multi-rank save, a prefix
        (``<prefix>`` of ``<prefix>_x#y#z#.txt`` or ``<prefix>_t#_x#y#z#.txt``),
        a glob pattern or a folder.
    format : str, optional
        One of :data:`FORMATS` (default: from the extension).
    **options
        Passed to the reader: ``l_n`` for all; ``array`` (VTK); ``mask`` (netCDF, zarr);
        ``lattice_spacing``, ``snapshots``, ``lattice`` (open-Qmin; ``spacing=`` is refused,
        it is now ``lattice_spacing=``); ``drop_variables`` (open-Qmin, VTK); ``chunks``
        (netCDF, zarr, an open-Qmin or VTK series: ``chunks={"t": 1}`` opens it lazily,
        dask-backed, one snapshot per chunk, each read when computed). A glob matching
        several VTK files is a series (one snapshot per file). Images (.tif stacks, .png,
        ...) go to :func:`hyperseed_nb.from_image` with its options (l_n, sigma, rho, ...).

    Returns
    -------
    xarray.Dataset
        A validated field.
    """
    p = Path(path)
    series = _vtk_series(p) if format in (None, "vtk") else []
    fmt = "vtk" if len(series) > 1 else format_of(p) if format is None else format
    readers = {"netcdf": read_netcdf, "zarr": read_zarr, "image": _read_image}
    if fmt not in {*readers, *_ENGINES}:
        raise ParameterError(f"format must be one of {sorted({*readers, *_ENGINES})}; got {fmt!r}.")
    if len(series) <= 1:
        p = resolve(p)
        if fmt != "openqmin" and not p.exists():
            raise FileNotFoundError(f"No such file: {p}")
    if fmt == "vtk" and len(series) <= 1:
        if options.pop("chunks", None) is not None:
            raise ParameterError(
                "chunks= opens series lazily; one VTK file is one snapshot, read whole. Open a "
                "series with a glob, hs.open('run_*.vti', chunks={'t': 1})."
            )
    try:
        if fmt in _ENGINES:
            return open_with(_ENGINES[fmt], p, **options)
        return readers[fmt](p, **options)
    except FieldError as e:  # a reader's own checks name the file; the field's may not
        if p.name in str(e) or str(p) in str(e):
            raise
        raise FieldError(f"{p}: {e}") from e


open_field = open


__all__ = [
    "FORMATS",
    "OpenQminBackendEntrypoint",
    "ParticleFrames",
    "VtkBackendEntrypoint",
    "decode_attrs",
    "encode_attrs",
    "format_of",
    "gsd_field",
    "lammps_dump_field",
    "open",
    "open_field",
    "read_gsd",
    "read_lammps_dump",
    "read_netcdf",
    "read_openqmin",
    "read_vtk",
    "read_vtk_series",
    "read_zarr",
    "write_field",
    "write_openqmin",
    "write_vtk",
    "write_vtp",
    "zslice",
]
