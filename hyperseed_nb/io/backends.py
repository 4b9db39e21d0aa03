"""xarray backends: open-Qmin saves and VTK grids through :func:`xarray.open_dataset`.

Installing the package registers two engines (``[project.entry-points."xarray.backends"]``):

``engine="openqmin"`` (:class:`OpenQminBackendEntrypoint`)
    open-Qmin text saves: one rank file ``<prefix>_x#y#z#.txt[.gz]`` (its snapshot, every
    rank), a prefix or a folder (every snapshot ``<prefix>_t<iteration>_x#y#z#.txt``), a
    glob, or a plain text file. No other installed package uses the name.
``engine="hyperseed_vtk"`` (:class:`VtkBackendEntrypoint`)
    VTK image, rectilinear and axis-aligned structured grids (``.vti .vtr .vts .vtk``), or
    a glob of several (a series, ``t`` from the number ending each name). Not ``"vtk"``:
    a name that generic would clash with any other package's VTK engine (pyvista-xarray
    registers ``"pyvista"``).

Both return the field :func:`hyperseed_nb.open` returns, for the same path and options
(``hs.open`` opens these formats through them), and honour ``drop_variables``.

What is lazy
------------
A *series* is: the first snapshot is read at open (it gives the lattice, the mask and, for
open-Qmin, the site types), and every other snapshot's ``Q`` is a :class:`SnapshotArray`,
read (all its rank files, or its VTK file) only when an index selects it, e.g. by
``ds.isel(t=5).load()`` or one dask task per snapshot with ``chunks={"t": 1}`` (or
``chunks={}``: the preferred chunks are one snapshot). A later snapshot's damage is found
when it is read.

*One* snapshot is read whole at open, not lazily: plain text has no index, so an open-Qmin
save must be parsed whole (all its rank files) to know its lattice and mask, and VTK's
readers decode whole arrays (base64, zlib) of a file that a helper process has already
read whole to guard against VTK crashing on damaged files (see
:func:`~hyperseed_nb.io.vtk.read_vtk`). Such a Dataset is in memory; ``.load()`` reads
nothing more.
"""

from __future__ import annotations

import functools
import glob
import inspect
import os
import re
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import xarray as xr
from xarray.backends import BackendArray, BackendEntrypoint
from xarray.core import indexing

from ..errors import FieldError, FieldTypeError
from ..field.validation import validate_field
from .netcdf import _chunks
from .openqmin import _RANK, open_snapshots, rank_files
from .vtk import _series_q, read_vtk

OPENQMIN_ENGINE = "openqmin"
VTK_ENGINE = "hyperseed_vtk"
VTK_SUFFIXES = (".vti", ".vtr", ".vts", ".vtk")
_NOT_OPENQMIN = {  # suffixes of the other formats, and the engine that reads them
    **dict.fromkeys(VTK_SUFFIXES, f"engine={VTK_ENGINE!r}"),
    **dict.fromkeys((".nc", ".nc4", ".cdf", ".h5", ".netcdf"), "engine='netcdf4'"),
    ".zarr": "engine='zarr'",
}
F = TypeVar("F", bound=Callable[..., Any])


def _renamed_spacing(where: str, value: Any) -> str:
    """The message for the old keyword ``spacing=``."""
    return (
        f"{where} got spacing={value!r}, but the open-Qmin lattice spacing is now called "
        "lattice_spacing= ('spacing' is the distance between hyperstreamlines everywhere "
        f"else in hyperseed_nb). Pass lattice_spacing={value!r} instead."
    )


def check_keywords(where: str) -> Callable[[F], F]:
    """A decorator: the old keyword ``spacing=`` fails with a TypeError naming its new name.

    Unknown keywords of a function without ``**kwargs`` fail too, listing the ones it takes.

    Parameters
    ----------
    where : str
        How the call is named in the messages (e.g. ``"hs.open"``).

    Returns
    -------
    callable
        The decorator; the function it wraps raises :class:`~hyperseed_nb.errors.FieldTypeError`
        (a TypeError) for those keywords, and is otherwise unchanged.
    """

    def decorate(func: F) -> F:
        params = inspect.signature(func).parameters
        takes_any = any(p.kind is p.VAR_KEYWORD for p in params.values())
        options = [n for n, p in params.items() if p.kind is p.KEYWORD_ONLY]

        @functools.wraps(func)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            if "spacing" in kwargs:
                raise FieldTypeError(_renamed_spacing(where, kwargs["spacing"]))
            unknown = [] if takes_any else [k for k in kwargs if k not in params]
            if unknown:
                raise FieldTypeError(
                    f"{where} got an unknown option {unknown[0]}={kwargs[unknown[0]]!r}; it "
                    f"takes {', '.join(options)}. Check the spelling, or leave it out."
                )
            return func(*args, **kwargs)

        return wrapper  # type: ignore[return-value]

    return decorate


class SnapshotArray(BackendArray):
    """``Q`` of a series, shape ``(t, ..., 3, 3)``, read one snapshot at a time.

    Parameters
    ----------
    first : numpy.ndarray
        The first snapshot's Q (read at open, kept).
    later : list of callable
        One per later snapshot, returning its Q (the shape of ``first``); called only when
        an index selects that snapshot, and again each time (xarray's cache keeps values).
    """

    def __init__(self, first: np.ndarray, later: list[Callable[[], np.ndarray]]) -> None:
        self.shape = (1 + len(later), *first.shape)
        self.dtype = first.dtype
        self._first = first
        self._later = list(later)

    def snapshot(self, k: int) -> np.ndarray:
        """The Q of snapshot ``k`` (read now unless ``k`` is 0)."""
        return self._first if k == 0 else np.asarray(self._later[k - 1](), dtype=self.dtype)

    def __getitem__(self, key: indexing.ExplicitIndexer) -> np.ndarray:
        return indexing.explicit_indexing_adapter(
            key, self.shape, indexing.IndexingSupport.OUTER, self._raw_indexing_method
        )

    def _raw_indexing_method(self, key: tuple) -> np.ndarray:
        """Outer indexing (ints, slices, 1-D integer arrays), reading only the snapshots
        ``key[0]`` selects."""
        ks = np.atleast_1d(np.arange(self.shape[0])[key[0]])
        if ks.size:
            block = np.stack([self.snapshot(int(k)) for k in ks])
        else:
            block = np.empty((0, *self.shape[1:]), self.dtype)
        for axis, k in enumerate(key[1:], 1):
            if isinstance(k, slice):
                if k != slice(None):
                    block = block[(slice(None),) * axis + (k,)]
            else:  # an int (its axis dropped below) or an integer array
                block = np.take(block, np.atleast_1d(k), axis=axis)
        ints = tuple(a for a, k in enumerate(key) if isinstance(k, int | np.integer))
        return block.squeeze(axis=ints) if ints else block


def _series(first: xr.Dataset, t: np.ndarray, later: list, attrs: dict) -> xr.Dataset:
    """A series whose later snapshots are read when wanted; the rest is ``first``'s."""
    q = first["Q"]
    lazy = indexing.LazilyIndexedArray(SnapshotArray(np.asarray(q.values), later))
    data_vars = {"Q": xr.Variable(("t", *q.dims), lazy, encoding={"preferred_chunks": {"t": 1}})}
    data_vars.update({k: v.variable for k, v in first.data_vars.items() if k != "Q"})
    coords = {k: v.variable for k, v in first.coords.items()}
    coords["t"] = xr.Variable("t", t)
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def _path_of(obj: Any, engine: str, expected: str) -> Path:
    try:
        return Path(os.fspath(obj))
    except TypeError:
        raise FieldTypeError(
            f"engine={engine!r} reads files by name ({expected}); got a {type(obj).__name__}. "
            "Save the data to a file and pass its path."
        ) from None


def _drop(ds: xr.Dataset, drop_variables: str | Iterable[str] | None) -> xr.Dataset:
    """``ds`` without the variables named (names it lacks are ignored, as xarray does)."""
    if drop_variables is None:
        return ds
    names = [drop_variables] if isinstance(drop_variables, str) else drop_variables
    try:
        names = list(names)
    except TypeError:
        names = [names]
    bad = [n for n in names if not isinstance(n, str)]
    if bad:
        raise FieldTypeError(
            f"drop_variables takes a variable name or a list of names (of "
            f"{sorted(map(str, ds.variables))}); got {drop_variables!r}. Pass e.g. "
            "drop_variables=['site_type']."
        )
    return ds.drop_vars([n for n in names if n in ds.variables])


def _has_glob(p: Path) -> bool:
    return any(c in str(p) for c in "*?[")


def _is_openqmin(p: Path) -> bool:
    if _RANK.match(p.name):
        return True
    if _has_glob(p):
        matches = glob.glob(str(p))
        return bool(matches) and all(_RANK.match(Path(m).name) for m in matches)
    if p.is_dir():
        pattern = os.path.join(glob.escape(str(p)), "*_x*y*z*.txt*")
        return any(_RANK.match(Path(f).name) for f in glob.iglob(pattern))
    return not p.exists() and bool(rank_files(p))


class OpenQminBackendEntrypoint(BackendEntrypoint):
    """``xr.open_dataset(path, engine="openqmin")``: an open-Qmin text save as a field.

    ``path`` is what :func:`read_openqmin` takes: a rank file, a prefix, a folder, a glob
    or a plain text file. The result equals ``hs.open(path)`` for the same options. The
    first snapshot is parsed whole at open (text has no index); the later snapshots of a
    series are read when selected (see :mod:`hyperseed_nb.io.backends`). ``guess_can_open``
    claims rank-file names ``*_x#y#z#.txt[.gz]``, a folder holding rank files, a prefix
    or glob of rank files; a plain ``.txt`` or ``.dat`` needs ``engine="openqmin"``.
    """

    description = "open-Qmin text saves (MPI rank files, snapshot series) as Q-tensor fields"
    url = "https://github.com/sussmanLab/open-Qmin"
    open_dataset_parameters = (
        "filename_or_obj",
        "drop_variables",
        "lattice_spacing",
        "l_n",
        "snapshots",
        "lattice",
        "project",
    )

    @check_keywords(f"xr.open_dataset(..., engine={OPENQMIN_ENGINE!r})")
    def open_dataset(  # type: ignore[override]
        self,
        filename_or_obj: str | os.PathLike,
        *,
        drop_variables: str | Iterable[str] | None = None,
        lattice_spacing: float = 1.0,
        l_n: float | None = None,
        snapshots: bool | None = None,
        lattice: tuple[int, int, int] | None = None,
        project: bool = True,
    ) -> xr.Dataset:
        """Open an open-Qmin save; the options are :func:`read_openqmin`'s.

        Parameters
        ----------
        filename_or_obj : str or path
            A rank file, a prefix, a folder, a glob or a plain text file.
        drop_variables : str or list of str, optional
            Variables left out (``Q``, ``mask``, ``site_type``, coordinates).
        lattice_spacing, l_n, snapshots, lattice, project
            As for :func:`read_openqmin`.

        Returns
        -------
        xarray.Dataset
            The field (a series' later snapshots read when selected).
        """
        path = _path_of(filename_or_obj, OPENQMIN_ENGINE, "a rank file, prefix, folder or glob")
        other = _NOT_OPENQMIN.get(path.suffix.lower())
        if other is not None and not _has_glob(path):
            raise FieldError(
                f"{path}: engine={OPENQMIN_ENGINE!r} reads open-Qmin text saves (lines x y z "
                f"Qxx Qxy Qxz Qyy Qyz t d); got a {path.suffix} file. Open it with {other}, "
                "or with hs.open, which picks the reader by the extension."
            )
        first, t, later = open_snapshots(
            path,
            lattice_spacing=lattice_spacing,
            l_n=l_n,
            snapshots=snapshots,
            lattice=lattice,
            project=project,
        )
        ds = first if t is None else _series(first, t, later, dict(first.attrs))
        return _drop(ds, drop_variables)

    def guess_can_open(self, filename_or_obj: Any) -> bool:
        """True for rank-file names, or a folder, prefix or glob of rank files."""
        try:
            return _is_openqmin(Path(os.fspath(filename_or_obj)))
        except (TypeError, ValueError, OSError):
            return False


def _vtk_files(path: Path) -> list[Path]:
    """The VTK file ``path`` names, or the files of a glob (sorted)."""
    if _has_glob(path):
        matches = [Path(m) for m in sorted(glob.glob(str(path)))]
        if not matches:
            raise FileNotFoundError(
                f"No file matches {path}; expected VTK files ({' '.join(VTK_SUFFIXES)})."
            )
        other = [m.name for m in matches if m.suffix.lower() not in VTK_SUFFIXES]
        if other:
            raise FieldError(
                f"{path} matches {other[0]}, not a VTK file ({' '.join(VTK_SUFFIXES)}); a "
                "series is VTK files only. Narrow the pattern, e.g. 'run_*.vti'."
            )
        return matches
    if path.suffix.lower() not in VTK_SUFFIXES:
        raise FieldError(
            f"{path}: engine={VTK_ENGINE!r} reads VTK grids ({' '.join(VTK_SUFFIXES)}); got "
            f"{path.suffix or '(no extension)'!r}. An open-Qmin save opens with "
            f"engine={OPENQMIN_ENGINE!r}; hs.open picks the reader by the extension."
        )
    if not path.exists():
        raise FileNotFoundError(f"No such file: {path}")
    return [path]


def _file_numbers(paths: list[Path]) -> np.ndarray:
    """``t`` of a VTK series: the number ending each name (run_0003.vti -> 3), else 0, 1, ..."""
    nums = [re.search(r"(\d+)$", p.stem) for p in paths]
    t = np.array([float(m.group(1)) for m in nums] if all(nums) else range(len(paths)), float)
    return np.arange(len(paths), dtype=float) if np.any(np.diff(t) <= 0) else t


class VtkBackendEntrypoint(BackendEntrypoint):
    """``xr.open_dataset(path, engine="hyperseed_vtk")``: a VTK grid as a field.

    One file (``.vti .vtr .vts .vtk``) is read whole, by :func:`~hyperseed_nb.io.vtk.read_vtk`;
    a glob matching several is a series (as :func:`~hyperseed_nb.io.vtk.read_vtk_series`
    makes it) whose later files are read when selected. The result equals
    ``hs.open(path)``. The engine is not called ``"vtk"``, a name too generic not to clash.
    ``guess_can_open`` claims the four extensions.
    """

    description = "VTK image, rectilinear and axis-aligned structured grids as Q-tensor fields"
    url = "https://docs.vtk.org/en/latest/design_documents/VTKFileFormats.html"
    open_dataset_parameters = (
        "filename_or_obj", "drop_variables", "array", "l_n", "project", "order",
    )  # fmt: skip

    @check_keywords(f"xr.open_dataset(..., engine={VTK_ENGINE!r})")
    def open_dataset(  # type: ignore[override]
        self,
        filename_or_obj: str | os.PathLike,
        *,
        drop_variables: str | Iterable[str] | None = None,
        array: str | None = None,
        l_n: float | None = None,
        project: bool = True,
        order: str | None = None,
    ) -> xr.Dataset:
        """Open a VTK file, or a series of them (a glob).

        Parameters
        ----------
        filename_or_obj : str or path
            A VTK file, or a glob of several (one snapshot each, the same grid).
        drop_variables : str or list of str, optional
            Variables left out (``Q``, ``mask``, coordinates).
        array, l_n, project, order
            As for :func:`~hyperseed_nb.io.vtk.read_vtk`.

        Returns
        -------
        xarray.Dataset
            The field (a series' later files read when selected).
        """
        paths = _vtk_files(_path_of(filename_or_obj, VTK_ENGINE, "a VTK file or a glob"))
        options = {"array": array, "l_n": l_n, "project": project, "order": order}
        first = read_vtk(paths[0], **options)
        if len(paths) == 1:
            return _drop(first, drop_variables)
        if "t" in first["Q"].dims:
            raise FieldError(f"{paths[0]}: a VTK series holds one snapshot per file.")
        later = [functools.partial(_series_q, p, first, options) for p in paths[1:]]
        attrs = {**first.attrs, "t_units": "file number", "source": str(paths[0].parent)}
        return _drop(_series(first, _file_numbers(paths), later, attrs), drop_variables)

    def guess_can_open(self, filename_or_obj: Any) -> bool:
        """True for the VTK extensions (a glob's too)."""
        try:
            return Path(os.fspath(filename_or_obj)).suffix.lower() in VTK_SUFFIXES
        except TypeError:
            return False


def open_with(
    engine: type[BackendEntrypoint], path: str | os.PathLike, *, chunks: Any = None, **options: Any
) -> xr.Dataset:
    """``xr.open_dataset(path, engine=engine, **options)`` as a validated field.

    Parameters
    ----------
    engine : BackendEntrypoint subclass
        :class:`OpenQminBackendEntrypoint` or :class:`VtkBackendEntrypoint`.
    path : str or path
        What the engine opens.
    chunks : dict, optional
        None: everything is read now (``.load()``). Else xarray's ``chunks`` (the tensor
        dims kept whole): dask-backed, each snapshot of a series read in its own task.
    **options
        The engine's options (and ``drop_variables``).

    Returns
    -------
    xarray.Dataset
        The field, validated.
    """
    ds = xr.open_dataset(path, engine=engine, chunks=_chunks(chunks), **options)
    return validate_field(ds.load() if chunks is None else ds)


@check_keywords("read_openqmin")
def read_openqmin(
    path: str | os.PathLike,
    *,
    lattice_spacing: float = 1.0,
    l_n: float | None = None,
    snapshots: bool | None = None,
    lattice: tuple[int, int, int] | None = None,
    project: bool = True,
    chunks: Any = None,
) -> xr.Dataset:
    """An open-Qmin save: lines ``x y z Qxx Qxy Qxz Qyy Qyz t d``.

    ``x y z`` are global lattice sites (a ``latticeSkip`` save keeps every k-th);
    ``t`` is the site type, in open-Qmin's convention (``qTensorLatticeModel.h``): 0 a
    bulk liquid-crystal site, < 0 a liquid-crystal site next to a boundary object (-1)
    or on the face of an MPI rank's domain (-2), > 0 a site that is part of boundary
    object ``t - 1`` and holds its anchoring. LC sites (``t <= 0``) keep their Q and
    are inside the mask; object sites (``t > 0``) are outside it, with Q set to 0 (a
    degenerate-planar object stores its surface normal there, not a Q). The types are
    kept as the variable ``site_type``. Each MPI rank writes
    ``<prefix>_x#y#z#.txt``; they are stitched together. Snapshots
    ``<prefix>_t<iteration>_x#y#z#.txt`` become a time axis ``t`` (the iteration).
    A lattice with several z planes keeps ``z`` (see :func:`~hyperseed_nb.io.zslice`).
    It reads through the xarray backend ``engine="openqmin"``
    (:class:`OpenQminBackendEntrypoint`).

    Parameters
    ----------
    path : str or path
        One rank file (its snapshot, all ranks), a prefix (all snapshots), a
        folder, a glob pattern, or a plain single file.
    lattice_spacing : float
        The distance between lattice sites: coordinates are ``lattice_spacing * site``.
        The old name ``spacing=`` raises a TypeError.
    l_n : float, optional
        Nematic correlation length in the units of the coordinates. The ``l_n`` a file
        written by :func:`~hyperseed_nb.io.openqmin.write_openqmin` records in its header
        comment is read back when it is not given.
    snapshots : bool, optional
        With a rank file of a snapshot: True reads every snapshot of its prefix.
    lattice : (Lx, Ly, Lz), optional
        The run's lattice size in sites. A missing rank file of the highest rank in
        every direction cannot be told from the file names (the stitched lattice is
        just smaller); given the size, the stitched lattice is checked against it.
    project : bool
        Project round-off off symmetric-traceless (open-Qmin stores five components,
        so its Q is symmetric and traceless by construction).
    chunks : dict, optional
        As for :func:`xarray.open_dataset` (the tensor dims stay whole): ``{"t": 1}`` opens
        a series lazily, dask-backed, each snapshot read (all its rank files) only when it
        is computed; the first is read now for the lattice.

    Returns
    -------
    xarray.Dataset
        A validated field, read whole unless ``chunks`` is given.
    """
    options = {"l_n": l_n, "snapshots": snapshots, "lattice": lattice, "project": project}
    return open_with(
        OpenQminBackendEntrypoint, path, chunks=chunks, lattice_spacing=lattice_spacing, **options
    )
