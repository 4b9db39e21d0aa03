"""open-Qmin text output: rank files of MPI runs, snapshot series, latticeSkip saves.

Reading goes through :func:`open_snapshots` (the first snapshot now, the others when
wanted), which the xarray backend ``engine="openqmin"`` and
:func:`~hyperseed_nb.io.backends.read_openqmin` build on.
"""

from __future__ import annotations

import builtins
import functools
import glob
import gzip
import os
import re
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..errors import FieldError, ParameterError
from ..field.context import l_n_of
from ..field.validation import DEFAULT_TOL, _check_values, validate_field
from .lattice import field_3d, site_types

open_text = builtins.open  # (the package's own open() reads fields)

_RANK = re.compile(r"^(?P<base>.*)_x(?P<x>\d+)y(?P<y>\d+)z(?P<z>\d+)\.txt(?P<gz>\.gz)?$")
_SNAP = re.compile(r"^(?P<prefix>.*)_t(?P<it>\d+)$")
_QMIN_COLUMNS = "x y z Qxx Qxy Qxz Qyy Qyz t d"


def rank_files(p: Path) -> list[Path]:
    """Rank files of an open-Qmin prefix ``p`` (``p_x#y#z#.txt`` or ``p_t#_x#y#z#.txt``)."""
    pat = glob.escape(str(p))
    found = [f for ext in (".txt", ".txt.gz") for f in glob.glob(pat + "_x*y*z*" + ext)]
    found += [f for ext in (".txt", ".txt.gz") for f in glob.glob(pat + "_t*_x*y*z*" + ext)]
    return sorted(Path(f) for f in found if _RANK.match(Path(f).name))


def _openqmin_sets(path: Path, snapshots: bool | None) -> list[tuple[int | None, list[Path]]]:
    """(iteration, rank files) of every snapshot that ``path`` names."""
    if path.is_dir():
        if not os.access(path, os.R_OK | os.X_OK):
            raise FieldError(f"{path}: the folder cannot be read; check its permissions.")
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
        files = rank_files(path.with_name(m["base"]))
        sm = _SNAP.match(m["base"])
        if snapshots and sm is not None:  # every snapshot of this prefix
            files = rank_files(path.with_name(sm["prefix"]))
    else:
        files = rank_files(path)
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
        return _parse_table(path)
    except (UnicodeDecodeError, EOFError, gzip.BadGzipFile, zlib.error) as e:
        kind = "gzip" if path.name.lower().endswith(".gz") else "text"
        raise FieldError(
            f"{path}: not a readable open-Qmin {kind} file ({type(e).__name__}: {e}); the "
            "file is binary, truncated or damaged. Expected lines of " + _QMIN_COLUMNS + "."
        ) from None
    except PermissionError as e:
        raise FieldError(f"{path}: cannot be read ({e.strerror}); check its permissions.") from None


def _parse_table(path: Path) -> np.ndarray:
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
    if nx * ny * nz > 8 * len(data):  # refuse before allocating an absurd lattice
        raise FieldError(
            f"{source}: the sites span a {nx} x {ny} x {nz} lattice ({nx * ny * nz:,} sites, "
            f"x {xs[0]}..{xs[-1]}, y {ys[0]}..{ys[-1]}, z {zs[0]}..{zs[-1]}) but the files "
            f"hold {len(data):,} sites: the lattice is sparse, or rank files or lines are "
            "missing. open-Qmin writes every site of its box."
        )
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


def _lattice_spacing(value: Any) -> float:
    try:
        h = float(value)
    except (TypeError, ValueError):
        h = float("nan")
    if not (np.isfinite(h) and h > 0):
        raise ParameterError(
            f"lattice_spacing must be a positive number, the distance between lattice sites in "
            f"the units of the coordinates (coordinate = lattice_spacing * site); got "
            f"{value!r}. Pass e.g. lattice_spacing=1.0 (lattice units)."
        )
    return h


def open_snapshots(
    path: str | os.PathLike,
    *,
    lattice_spacing: float = 1.0,
    l_n: float | None = None,
    snapshots: bool | None = None,
    lattice: tuple[int, int, int] | None = None,
    project: bool = True,
) -> tuple[xr.Dataset, np.ndarray | None, list[Callable[[], np.ndarray]]]:
    """An open-Qmin save as its first snapshot, read now, and readers of the others.

    Parameters are those of :func:`read_openqmin`. Plain text has no index: the first
    snapshot's rank files are parsed whole, for the lattice, the site types (the mask of
    every snapshot) and the first Q.

    Returns
    -------
    first : xarray.Dataset
        The validated field of the first snapshot, without a ``t`` dim.
    t : numpy.ndarray or None
        The iteration of every snapshot; None when the save names none (no ``t`` axis).
    later : list of callable
        One per later snapshot: called, it reads that snapshot's rank files and returns its
        Q (the shape of ``first["Q"]``), checked (and with ``project`` projected) as
        :func:`~hyperseed_nb.field.validation.validate_field` does.
    """
    h = _lattice_spacing(lattice_spacing)
    p = Path(path)
    sets = _openqmin_sets(p, snapshots)
    xs, ys, zs, comps, types = _read_openqmin_set(sets[0][1])
    if lattice is not None:
        want = tuple(int(v) for v in lattice)
        stride = int(xs[1] - xs[0]) if len(xs) > 1 else 1
        got = tuple(len(a) * stride for a in (xs, ys, zs))
        if want != got:
            raise FieldError(
                f"{p}: the rank files stitch to a {got[0]} x {got[1]} x {got[2]} lattice; the "
                f"run's is {want[0]} x {want[1]} x {want[2]} (lattice=). Rank files of the "
                "highest ranks are missing: copy every rank's file."
            )
    if l_n is None:
        sites = _header_l_n(sets[0][1][0])
        l_n = None if sites is None else sites * h
    inside = types <= 0
    if not inside.any():
        raise FieldError(
            f"{p}: every site has a positive type, i.e. is part of a boundary object (open-Qmin "
            "marks liquid-crystal sites with types <= 0): the file holds no liquid crystal."
        )
    iters = [it for it, _ in sets]
    has_t = len(sets) > 1 or iters[0] is not None
    attrs: dict[str, Any] = {
        "source": str(p),
        "lattice_spacing": h,
        "lattice_stride": int(xs[1] - xs[0]) if len(xs) > 1 else 1,
    }
    if has_t:
        attrs["t_units"] = "iteration"
    if l_n is not None:
        attrs["l_n"] = float(l_n)
    first = field_3d(
        _tensor(comps, inside),
        h * xs.astype(float),
        h * ys.astype(float),
        h * zs.astype(float),
        inside,
        attrs,
        extra={"site_type": (("z", "y", "x"), types.astype(np.int32))},
        project=project,
    )
    t = np.array([it if it is not None else k for k, it in enumerate(iters)]) if has_t else None
    later = [
        functools.partial(_snapshot_q, fs, (xs, ys, zs), inside, project) for _, fs in sets[1:]
    ]
    return first, t, later


_HEADER = "# hyperseed_nb"


def _tensor(comps: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """(5, nz, ny, nx) components -> Q (nz, ny, nx, 3, 3), zero on object sites."""
    comps = np.where(inside[None], comps, 0.0)
    xx, xy, xz, yy, yz = comps
    return np.stack(
        [
            np.stack([xx, xy, xz], -1),
            np.stack([xy, yy, yz], -1),
            np.stack([xz, yz, -xx - yy], -1),
        ],
        -2,
    )


def _snapshot_q(
    files: list[Path], axes: tuple[np.ndarray, ...], inside: np.ndarray, project: bool
) -> np.ndarray:
    """Q of one later snapshot (read when called), on the first snapshot's lattice and mask."""
    part = _read_openqmin_set(files)
    if any(not np.array_equal(a, b) for a, b in zip(part[:3], axes)):
        raise FieldError(
            f"{files[0].name}: the lattice differs from the first snapshot's "
            f"({len(part[0])}x{len(part[1])}x{len(part[2])} vs "
            f"{'x'.join(str(len(a)) for a in axes)}). Every snapshot of a series needs the "
            "same lattice: open the snapshots one at a time."
        )
    q, mask = _tensor(part[3], inside), None if inside.all() else inside
    if len(axes[2]) == 1:  # (a 2-D field, as field_3d makes it)
        q, mask = q[0], None if mask is None else mask[0]
    fixed = _check_values(q, mask, DEFAULT_TOL, project, stacklevel=0)
    return q if fixed is None else fixed


def _header_l_n(path: Path) -> float | None:
    """The l_n (in lattice sites) :func:`write_openqmin` wrote in a file's first line."""
    opener = gzip.open if path.suffix.lower() == ".gz" else open_text
    try:
        with opener(path, "rt") as fh:
            first = fh.readline()
    except (OSError, UnicodeDecodeError, EOFError):
        return None
    if first.startswith(_HEADER) and "l_n_sites=" in first:
        try:
            return float(first.split("l_n_sites=", 1)[1].split()[0])
        except ValueError:
            return None
    return None


def write_openqmin(
    ds: xr.Dataset, prefix: str | os.PathLike, *, ranks: tuple[int, int, int] = (1, 1, 1)
) -> list[Path]:
    """Write a (2-D or 3-D, single-time) field as open-Qmin rank files.

    Sites are ``rint(coordinate / h)`` with the grid spacing h (x, y and z
    spacings must agree) and ``d`` the largest eigenvalue of Q. The site types follow
    open-Qmin's convention: a ``site_type`` variable that agrees with the mask is
    written as it is; otherwise sites outside the mask are object sites (1), the
    liquid-crystal sites next to them (six nearest neighbours) are -1, and the rest 0.
    ``ranks`` splits the lattice into that many blocks along x, y, z, one file
    ``<prefix>_x#y#z#.txt`` each.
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
    spacings = {"x": h, "y": float(y[1] - y[0])}
    if "z" in ds["Q"].dims and nz > 1:
        spacings["z"] = float(ds["z"].values[1] - ds["z"].values[0])
    if any(abs(v - h) > 1e-6 * h for v in spacings.values()):
        raise FieldError(
            f"open-Qmin lattices are cubic, but the grid spacings differ: {spacings}. "
            "Resample the field onto equal spacings first (ds.interp(...))."
        )
    try:
        rx, ry, rz = (int(r) for r in ranks)
        ok = all(float(r) == int(r) for r in ranks)
    except (TypeError, ValueError):
        rx = ry = rz = 0
        ok = False
    sizes = {"x": nx, "y": ny, "z": nz}
    if not ok or any(not 1 <= r <= sizes[a] for r, a in zip((rx, ry, rz), "xyz")):
        raise ParameterError(
            f"ranks must be three whole numbers, each between 1 and the lattice size along "
            f"its axis ({nx}, {ny}, {nz}); got {ranks!r}."
        )
    ii = np.rint(x / h).astype(int)
    jj = np.rint(y / h).astype(int)
    kk = np.rint(ds["z"].values / h).astype(int) if "z" in ds["Q"].dims else np.zeros(1, int)
    if "mask" in ds:
        inside = np.broadcast_to(ds["mask"].values, (nz, ny, nx))
    else:
        inside = np.ones((nz, ny, nx), bool)
    types = site_types(ds, inside)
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
            types.ravel(),
            np.where(inside, lam, 0.0).ravel(),
        ]
    )
    blocks = [np.array_split(np.arange(n), r) for n, r in ((nx, rx), (ny, ry), (nz, rz))]
    flat = np.arange(nz * ny * nx).reshape(nz, ny, nx)
    out = []
    fmt = "%i\t%i\t%i\t%.9g\t%.9g\t%.9g\t%.9g\t%.9g\t%i\t%.9g"
    l_n = l_n_of(ds)  # recorded in lattice units, so any lattice_spacing= reads it back
    header = _HEADER + (f" l_n_sites={l_n / h:.9g}" if l_n is not None else "")
    for a, bx in enumerate(blocks[0]):
        for b, by in enumerate(blocks[1]):
            for c, bz in enumerate(blocks[2]):
                rows = flat[np.ix_(bz, by, bx)].ravel()
                f = Path(f"{prefix}_x{a}y{b}z{c}.txt")
                np.savetxt(f, cols[rows], fmt=fmt, header=header, comments="")
                out.append(f)
    return out
