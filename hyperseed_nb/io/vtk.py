"""VTK image data, rectilinear and axis-aligned structured grids (through pyvista)."""

from __future__ import annotations

import atexit
import json
import os
import select
import subprocess
import sys
import threading
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .._validation import require
from ..errors import FieldError, HyperseedError, HyperseedWarning
from ..field.validation import validate_field
from .attrs import decode_attrs, encode_attrs
from .lattice import field_3d

SYMMETRIC_ORDERS = {
    "vtk": ("xx", "yy", "zz", "xy", "yz", "xz"),  # VTK's own (vtkTensor, ParaView)
    "rows": ("xx", "xy", "xz", "yy", "yz", "zz"),  # the upper triangle row by row
}
"""The two orders six symmetric components come in, by the name ``order=`` takes."""
ORDER_TOL = 1e-3
"""A 6-component array is read in an order in which its trace is constant over the field
to within this much of its largest entry (0 for Q, 1 for D = Q + I/3)."""


def _named(order: str) -> str:
    return ", ".join(SYMMETRIC_ORDERS[order])


def _symmetric_order(a: np.ndarray, source: str, array: str, order: str | None) -> str:
    """The order of a (..., 6) array: ``order`` when given, else the one in which its
    trace is constant (VTK's own when both are; a warning when it is the row order)."""
    if order is not None:
        if order not in SYMMETRIC_ORDERS:
            raise FieldError(
                f"order must be one of {tuple(SYMMETRIC_ORDERS)} (VTK's {_named('vtk')}, or "
                f"row by row {_named('rows')}); got {order!r}."
            )
        return order
    rows = a.reshape(-1, 6)
    rows = rows[np.isfinite(rows).all(axis=1) & (rows != 0).any(axis=1)]
    if not len(rows):
        return "vtk"
    scale = max(float(np.max(np.abs(rows))), 1e-300)
    spread, level = {}, {}
    for name, comps in SYMMETRIC_ORDERS.items():
        tr = sum(rows[:, comps.index(c)] for c in ("xx", "yy", "zz"))
        spread[name] = float(np.ptp(tr)) / scale
        level[name] = float(np.max(np.abs(tr))) / scale
    fits = [name for name in SYMMETRIC_ORDERS if spread[name] <= ORDER_TOL]
    if len(fits) == 2:  # (a uniform field) the traceless one, else VTK's
        fits = [n for n in fits if level[n] <= ORDER_TOL] or ["vtk"]
        return fits[0] if len(fits) == 1 else "vtk"
    if fits == ["vtk"]:
        return "vtk"
    if fits == ["rows"]:
        warnings.warn(
            f"{source}: array {array!r} has 6 components whose trace is constant in the row "
            f"order {_named('rows')}, not in VTK's {_named('vtk')} (there it varies by "
            f"{spread['vtk']:.3g} of the largest entry): read in the row order. Pass "
            "order='rows' to say so (order='vtk' to force VTK's).",
            HyperseedWarning,
            stacklevel=5,
        )
        return "rows"
    raise FieldError(
        f"{source}: array {array!r} has 6 components, but their trace varies over the field "
        f"in both common orders (VTK's {_named('vtk')}: by {spread['vtk']:.3g} of the largest "
        f"entry; row by row {_named('rows')}: by {spread['rows']:.3g}), so it is not Q (nor "
        "Q + I/3) in either. Check the array, or pass order='vtk' or order='rows' to read it "
        "in one of them (project=True then removes the trace)."
    )


def _tensor_from_columns(
    a: np.ndarray, source: str, array: str, order: str | None = None
) -> np.ndarray:
    """(..., 9 | 6 | 5) columns -> (..., 3, 3); six are in ``order`` (None: found)."""
    c = a.shape[-1]
    if c == 9:
        return a.reshape(a.shape[:-1] + (3, 3))
    if c == 6:
        comps = SYMMETRIC_ORDERS[_symmetric_order(a, source, array, order)]
        xx, yy, zz, xy, yz, xz = (a[..., comps.index(n)] for n in SYMMETRIC_ORDERS["vtk"])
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
    path: str | os.PathLike,
    *,
    array: str | None = None,
    l_n: float | None = None,
    project: bool = True,
    order: str | None = None,
) -> xr.Dataset:
    """Q from a VTK image or rectilinear file (``.vti``, ``.vtr``, legacy ``.vtk``).

    The tensor array holds 9 components (a full tensor), 6 or 5 (Qxx, Qxy, Qxz, Qyy,
    Qyz). Six come in VTK's symmetric order xx, yy, zz, xy, yz, xz (``order="vtk"``) or
    row by row xx, xy, xz, yy, yz, zz (``order="rows"``); by default the order in which
    the trace is constant is used (with a warning when that is the row order), and an
    array whose trace varies in both is refused. With several tensor-sized arrays and
    none called ``Q``, ``array=`` must name one. Point data are
    preferred; cell data are read on the grid of the cell centres. A structured
    (``.vts``-like) grid is accepted when its points form an axis-aligned uniform
    lattice; curvilinear grids must be resampled first. A point array
    ``mask`` (or ``inside``) marks the domain; field data written by
    :func:`write_field` (``l_n``, parameters) come back as attrs. A grid with
    more than one z plane gives a 3-D field (use :func:`zslice`). ``project=False``
    refuses a Q off symmetric-traceless by round-off instead of projecting it with a
    warning; an asymmetry beyond round-off is refused either way.
    """
    require("pyvista", extra="viz", purpose="Reading VTK files")
    source = str(path)
    mesh, problems, failure = _read_mesh(source)
    if failure is not None:
        raise FieldError(f"{source}: not a readable VTK file ({failure}).")
    if problems or mesh is None or mesh.n_points == 0:
        detail = problems[0].splitlines()[-1].strip() if problems else "no points"
        raise FieldError(f"{source}: not a readable VTK file ({detail}).")
    try:
        return _field_of(mesh, source, array, l_n, project, order)
    except HyperseedError:
        raise
    except Exception as e:  # a damaged file's arrays (names, sizes, bytes)
        raise FieldError(f"{source}: not a readable VTK file ({type(e).__name__}: {e}).") from e


def _field_of(
    mesh: Any, source: str, array: str | None, l_n: float | None, project: bool, order=None
):
    """The field of a mesh :func:`read_vtk` read."""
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
        if "Q" not in cands and len(cands) > 1:
            raise FieldError(
                f"{source}: {len(cands)} arrays could be Q ({', '.join(map(repr, cands))}, with "
                "9, 6 or 5 components); name the one to read: hs.open(path, array="
                f"{cands[0]!r})."
            )
        array = "Q" if "Q" in cands else cands[0]
    elif array not in names:
        raise FieldError(f"{source}: no point array {array!r}; arrays: {names}.")
    a = np.asarray(data[array], dtype=float).reshape(nz, ny, nx, -1)
    Q = _tensor_from_columns(a, source, array, order)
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
    return field_3d(Q, x, y, z, inside, attrs, project=project)


def _read_mesh(source: str) -> tuple[Any, list[str], str | None]:
    """(mesh, VTK's error messages, failure) of a VTK file. VTK's readers crash the
    process on some damaged files (fuzzing found truncated and byte-flipped legacy
    ``.vtk`` and XML ``.vti`` files that segfault them), which would kill a notebook's
    kernel: a helper process reads the file first, and only a file it read without
    crashing is read here (the same reader on the same bytes)."""
    failure = _probe(source)
    if failure is not None:
        return None, [], failure
    return _read_here(source)


def _probe(source: str) -> str | None:
    """None when the helper process read ``source`` without crashing, else why not."""
    global _HELPER
    with _HELPER_LOCK:
        if _HELPER is None or _HELPER.poll() is not None:
            _HELPER = subprocess.Popen(
                [sys.executable, "-c", _HELPER_CODE],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,  # (VTK's own log)
                text=True,
            )
            atexit.register(_HELPER.kill)
        # a damaged file could also make VTK loop: a generous limit by the file's size
        limit = _PROBE_SECONDS + 30.0 * os.path.getsize(source) / 2**30
        try:
            _HELPER.stdin.write(json.dumps(source) + "\n")
            _HELPER.stdin.flush()
            ready, _, _ = select.select([_HELPER.stdout], [], [], limit)
            reply = _HELPER.stdout.readline() if ready else None
        except OSError:
            reply = ""
        if not reply:  # the helper died on this file, or is still reading it
            _HELPER.kill()
            _HELPER = None
            if reply is None:
                return f"VTK's reader did not finish it in {limit:.0f} s: a damaged file?"
            return "VTK's reader crashed on it: a damaged or truncated file?"
        return None


_HELPER: subprocess.Popen | None = None
_PROBE_SECONDS = 60.0  # for any file, plus 30 s per GiB
_HELPER_LOCK = threading.Lock()
_HELPER_CODE = """
import json, sys, warnings
import pyvista as pv
warnings.simplefilter("ignore")
for line in sys.stdin:
    try:
        pv.read(json.loads(line))
    except Exception:
        pass  # (an error, not a crash: the caller's own read reports it)
    print("read", flush=True)
"""


def _read_here(source: str) -> tuple[Any, list[str], str | None]:
    """:func:`_read_mesh` in this process."""
    import pyvista as pv

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            mesh = pv.read(source)
        except Exception as e:  # VTK raises many kinds
            return None, [], str(e)
    problems = [str(w.message) for w in caught if "error" in str(w.message).lower()]
    return mesh, problems, None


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


def write_vti(ds: xr.Dataset, p: Path) -> list[Path]:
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


def read_vtk_series(paths: list, *, chunks: Any = None, **options: Any) -> xr.Dataset:
    """A time series from several VTK files (one snapshot each, the same grid), in file
    order; ``t`` is the number ending each file name (``run_0003.vti`` -> 3), else the
    position. With ``chunks`` the series is dask-backed: the first file is read now for
    the grid, every other one when its snapshot is computed (and checked against it)."""
    import re

    paths = [Path(p) for p in paths]
    first = read_vtk(paths[0], **options)
    if "t" in first["Q"].dims:
        raise FieldError(f"{paths[0]}: a VTK series holds one snapshot per file.")
    nums = [re.search(r"(\d+)$", p.stem) for p in paths]
    t = np.array(
        [float(m.group(1)) for m in nums] if all(nums) else np.arange(len(paths), dtype=float)
    )
    if np.any(np.diff(t) <= 0):
        t = np.arange(len(paths), dtype=float)
    Q0 = first["Q"]
    if chunks is None:
        rest = [_series_q(p, first, options) for p in paths[1:]]
        Q = np.stack([Q0.values, *rest])
    else:
        import dask
        import dask.array as da

        shape, dtype = Q0.shape, Q0.dtype
        Q = da.stack(
            [da.from_array(Q0.values, chunks=shape)]
            + [da.from_delayed(dask.delayed(_series_q)(p, first, options), shape, dtype)
               for p in paths[1:]]
        )  # fmt: skip
    out = first.drop_vars("Q").expand_dims(t=t)
    for name in list(out.data_vars):  # the mask and extras are the first file's
        out[name] = first[name]
    out["Q"] = (("t",) + Q0.dims, Q)
    out.attrs = {**first.attrs, "t_units": "file number", "source": str(paths[0].parent)}
    return validate_field(out)


def _series_q(path: Path, first: xr.Dataset, options: dict) -> np.ndarray:
    ds = read_vtk(path, **options)
    if ds["Q"].shape != first["Q"].shape or any(
        not np.allclose(ds[c].values, first[c].values) for c in first["Q"].dims[:-2]
    ):
        raise FieldError(
            f"{path}: its grid {dict(ds['Q'].sizes)} differs from the series' first file's "
            f"{dict(first['Q'].sizes)}; a series needs one grid."
        )
    return np.asarray(ds["Q"].values)
