"""Particle trajectories in: HOOMD-blue GSD files and LAMMPS ``dump custom`` text files.

:func:`read_gsd` and :func:`read_lammps_dump` return :class:`ParticleFrames` (positions,
unit orientations, the box, its periodicity and the steps), ready for
:func:`~hyperseed_nb.sources.particles.from_particles`; :meth:`ParticleFrames.to_field`,
:func:`gsd_field` and :func:`lammps_dump_field` go straight to a field.

Orientations from quaternions ``q = (w, i, j, k)`` (HOOMD's ``particles/orientation`` and
LAMMPS' ``quatw quati quatj quatk``, both rotating the body frame into the box frame)
are the body axis rotated by ``q``: ``u = q a q*``. The body axis ``a`` is ``body_axis``
when given; otherwise the long axis of the particle's shape when the file describes it
(GSD ``particles/type_shapes`` ellipsoids and vertex shapes; LAMMPS ``shapex shapey
shapez`` columns), else ``(0, 0, 1)`` in 3-D and ``(1, 0, 0)`` in 2-D. Dipole columns
``mux muy muz`` are used as they are (normalised). A 2-D simulation gives ``(N, 2)``
positions, and ``(N, 2)`` orientations when every axis lies in the plane.
"""

from __future__ import annotations

import gzip
import mmap
import os
from collections.abc import Sequence
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .._validation import require
from ..errors import FieldError, ParameterError
from ..sources.particles import _periodic_axes, from_particles

Frames = int | slice | Sequence[int] | None
_PLANE_TOL = 1e-6


@dataclass(frozen=True)
class ParticleFrames:
    """Particles of one snapshot (arrays) or of several (lists of arrays, one per frame).

    Attributes
    ----------
    positions : ndarray (N, d) or list of them
        Positions in the box's units, d = 2 or 3.
    orientations : ndarray (N, 2|3) or list of them
        Unit particle axes (headless).
    box : ndarray (d, 2)
        (lo, hi) per axis.
    periodic : tuple of bool
        Per axis.
    steps : int or ndarray
        The simulation step(s).
    times : float, ndarray or None
        The simulation time(s), when the file stores them (LAMMPS ``ITEM: TIME``).
    body_axis : ndarray (3,) or None
        The body axis rotated by the quaternions (None for vector orientations or when it
        varies between particles).
    source : str
        The file and format.
    series : bool
        Several frames (lists), to be coarse-grained into a field with a ``t`` dim.
    """

    positions: Any
    orientations: Any
    box: np.ndarray
    periodic: tuple
    steps: Any
    times: Any = None
    body_axis: Any = None
    source: str = ""
    series: bool = False

    def to_field(self, *, x: Any, y: Any, z: Any = None, **options: Any) -> xr.Dataset:
        """The coarse-grained field: :func:`~hyperseed_nb.sources.particles.from_particles`
        with this box, periodicity and (for a series) ``t`` = the times, else the steps.

        ``x``, ``y`` (and ``z`` for 3-D particles) are node coordinates or numbers of cells
        over the box; other options (``l_n``, ``width``, ``min_count``, ``mask``, ...) are
        passed on."""
        d = self.box.shape[0]
        if d == 3 and z is None:
            raise FieldError(
                f"{self.source}: the particles are 3-D; pass z=... (node coordinates or a "
                "number of cells) too, or build a 2-D field from positions[:, :2] yourself."
            )
        attrs = dict(options.pop("attrs", None) or {})
        attrs.setdefault("particle_source", self.source)
        if self.body_axis is not None:
            attrs.setdefault("body_axis", np.asarray(self.body_axis, dtype=float))
        if self.series:
            t = self.times if self.times is not None else self.steps
            options.setdefault("t", np.asarray(t, dtype=float))
        else:
            attrs.setdefault("step", int(self.steps))
        return from_particles(
            self.positions,
            self.orientations,
            x=x,
            y=y,
            z=z if d == 3 else None,
            box=options.pop("box", self.box),
            periodic=options.pop("periodic", self.periodic),
            attrs=attrs,
            **options,
        )


def rotate(quaternions: Any, axis: Any) -> np.ndarray:
    """The vectors ``q a q*``: ``axis`` (3,) or (N, 3) rotated by unit quaternions (N, 4)
    ``(w, i, j, k)``, normalised here; zero or non-finite quaternions are refused."""
    q = np.asarray(quaternions, dtype=float).reshape(-1, 4)
    norm = np.linalg.norm(q, axis=1)
    bad = ~(norm > 0) | ~np.isfinite(norm)
    if bad.any():
        raise FieldError(
            f"{int(bad.sum())} of {len(q)} quaternions are zero or not finite (first at index "
            f"{int(np.argmax(bad))}); an orientation quaternion (w, i, j, k) must be nonzero."
        )
    q = q / norm[:, None]
    w, v = q[:, :1], q[:, 1:]
    a = np.broadcast_to(np.asarray(axis, dtype=float), v.shape)
    t = 2.0 * np.cross(v, a)
    return a + w * t + np.cross(v, t)


def _axis(body_axis: Any) -> np.ndarray:
    a = np.asarray(body_axis, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or not np.linalg.norm(a) > 0:
        raise ParameterError(f"body_axis must be a nonzero 3-vector; got {body_axis!r}.")
    return a / np.linalg.norm(a)


def _long_axis(semi: np.ndarray) -> np.ndarray:
    """(N, 3) unit body axes along the largest of per-particle semi-axes (N, 3)."""
    return np.eye(3)[np.argmax(semi, axis=1)]


def _shape_axis(shape: dict) -> np.ndarray | None:
    """The long body axis of a GSD ``type_shapes`` entry, or None when it has none."""
    kind = str(shape.get("type", ""))
    if kind == "Ellipsoid":
        semi = np.array([[shape.get(k, 0.0) for k in "abc"]], dtype=float)
        return None if np.ptp(semi) == 0 else _long_axis(semi)[0]
    verts = np.asarray(shape.get("vertices", []), dtype=float)
    if verts.ndim != 2 or len(verts) < 2:
        return None
    v = np.pad(verts, ((0, 0), (0, 3 - verts.shape[1])))
    v = v - v.mean(axis=0)
    w, vec = np.linalg.eigh(v.T @ v)
    return None if np.isclose(w[-1], w[-2]) else vec[:, -1]


def _finish(pos: np.ndarray, u: np.ndarray, dims: int) -> tuple[np.ndarray, np.ndarray]:
    """2-D simulations: (N, 2) positions, and (N, 2) axes when they lie in the plane."""
    if dims == 2:
        pos = pos[:, :2]
        if len(u) and np.all(np.abs(u[:, 2]) <= _PLANE_TOL * np.linalg.norm(u, axis=1)):
            u = u[:, :2]
    return pos, u


def _pick(n: int, frame: Frames, path: Any) -> tuple[list[int], bool]:
    if n == 0:
        raise FieldError(f"{path}: the file holds no frames.")
    if frame is None:
        return list(range(n)), True
    if isinstance(frame, slice):
        return list(range(n))[frame], True
    if isinstance(frame, (int, np.integer)):
        if not -n <= int(frame) < n:
            raise ParameterError(
                f"{path}: frame {frame} does not exist; the file holds {n} frames "
                f"(0..{n - 1}, or -1 for the last)."
            )
        return [int(frame) % n], False
    idx = [int(f) for f in frame]
    bad = [f for f in idx if not -n <= f < n]
    if bad:
        raise ParameterError(f"{path}: frames {bad} do not exist; the file holds {n} frames.")
    return [f % n for f in idx], True


def _pack(
    frames: list, boxes: list, per: tuple, steps: list, times: list | None, axis: Any,
    source: str, series: bool,
) -> ParticleFrames:  # fmt: skip
    box = boxes[0]
    if any(not np.allclose(b, box, rtol=1e-6, atol=0) for b in boxes[1:]):
        raise FieldError(
            f"{source}: the box changes between the frames read ({box.tolist()} to "
            f"{boxes[-1].tolist()}); a field series needs one grid. Read the frames one at "
            "a time (frame=k) and coarse-grain each on its own grid."
        )
    P = [f[0] for f in frames]
    U = [f[1] for f in frames]
    if not series:
        P, U, steps = P[0], U[0], steps[0]
        times = None if times is None else times[0]
    else:
        steps = np.asarray(steps, dtype=np.int64)
        times = None if times is None else np.asarray(times, dtype=float)
    return ParticleFrames(P, U, box, per, steps, times, axis, source, series)


def _select(types: Any, names: np.ndarray) -> np.ndarray | None:
    if types is None:
        return None
    want = {str(t) for t in ([types] if isinstance(types, (str, int)) else types)}
    return np.isin(names.astype(str), list(want))


# ------------------------------------------------------------------------------- GSD
def read_gsd(
    path: str | os.PathLike,
    frame: Frames = -1,
    *,
    body_axis: Any = None,
    types: Any = None,
    periodic: bool | Sequence[bool] = True,
) -> ParticleFrames:
    """Particles of a HOOMD-blue GSD file (``gsd.hoomd.open``).

    Parameters
    ----------
    path : str or path
        The ``.gsd`` file.
    frame : int, slice, sequence of int or None
        One frame (default the last) or several (None: all) for a series.
    body_axis : 3-vector, optional
        The particle axis in the body frame (see the module notes for the default).
    types : str or sequence of str, optional
        Keep only particles of these type names (``particles.types``).
    periodic : bool or sequence of bool
        HOOMD boxes are periodic; pass False for a box closed by walls.

    Returns
    -------
    ParticleFrames
        Positions from ``particles.position``, orientations from ``particles.orientation``,
        the box from ``configuration.box`` (centred on the origin, tilts must be 0), steps
        from ``configuration.step``.
    """
    gsd_hoomd = require("gsd.hoomd", extra="particles", purpose="Reading GSD files")
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No such file: {path}")
    axis = None if body_axis is None else _axis(body_axis)
    frames, boxes, steps, used = [], [], [], []
    with gsd_hoomd.open(str(path), mode="r") as traj:
        picked, series = _pick(len(traj), frame, path)
        for k in picked:
            f = traj[k]
            box = np.asarray(f.configuration.box, dtype=float)
            dims = int(f.configuration.dimensions)
            if np.any(np.abs(box[3:]) > 1e-12):
                raise FieldError(
                    f"{path}: frame {k} has a triclinic box (tilts xy, xz, yz = "
                    f"{box[3:].tolist()}); only orthorhombic boxes map onto a grid. Remap "
                    "the positions into an orthorhombic cell first."
                )
            bounds = np.stack([-box[:3] / 2, box[:3] / 2], axis=1)[:dims]
            pos = np.asarray(f.particles.position, dtype=float)
            quat = np.asarray(f.particles.orientation, dtype=float)
            tid = np.asarray(f.particles.typeid)
            a = axis
            if a is None:
                shapes = [_shape_axis(s or {}) for s in (f.particles.type_shapes or [])]
                if shapes and all(s is not None for s in shapes) and tid.size:
                    ax = np.asarray(shapes)
                    a = ax[0] if np.allclose(ax, ax[0]) else ax[tid]
                else:
                    a = np.array([0.0, 0.0, 1.0]) if dims == 3 else np.array([1.0, 0.0, 0.0])
            keep = _select(types, np.asarray(f.particles.types)[tid]) if tid.size else None
            u = rotate(quat, a)
            if keep is not None:
                pos, u = pos[keep], u[keep]
            frames.append(_finish(pos, u, dims))
            boxes.append(bounds)
            steps.append(int(f.configuration.step))
            used.append(np.asarray(a, dtype=float))
    one = all(b.ndim == 1 for b in used) and all(np.allclose(b, used[0]) for b in used)
    per = _periodic_axes(periodic, boxes[0].shape[0])
    src = f"{path} (gsd)"
    return _pack(frames, boxes, per, steps, None, used[0] if one else None, src, series)


def gsd_field(path: str | os.PathLike, frame: Frames = -1, **options: Any) -> xr.Dataset:
    """The field of a GSD file: :func:`read_gsd` (with the options ``body_axis``, ``types``,
    ``periodic``), then :meth:`ParticleFrames.to_field` (``x``, ``y``, ``z`` and the options
    of :func:`~hyperseed_nb.sources.particles.from_particles`)."""
    read = {k: options.pop(k) for k in ("body_axis", "types", "periodic") if k in options}
    return read_gsd(path, frame, **read).to_field(**options)


# ------------------------------------------------------------------------------- LAMMPS
_COORDS = (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"), ("xsu", "ysu", "zsu"))
_QUAT = ("quatw", "quati", "quatj", "quatk")
_MU = ("mux", "muy", "muz")
_SHAPE = ("shapex", "shapey", "shapez")
_TIMESTEP = b"ITEM: TIMESTEP"


def _buffer(path: Path) -> Any:
    if path.suffix == ".gz":
        with gzip.open(path, "rb") as f:
            return f.read()
    with open(path, "rb") as f:  # noqa: PTH123
        if os.fstat(f.fileno()).st_size == 0:
            return b""
        return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)


def _offsets(buf: Any) -> list[int]:
    offs, i = [], buf.find(_TIMESTEP)
    while i >= 0:
        offs.append(i)
        i = buf.find(_TIMESTEP, i + len(_TIMESTEP))
    return offs


def _time_before(buf: Any, o: int) -> float | None:
    """The ``ITEM: TIME`` value written just before a snapshot (``dump_modify time yes``)."""
    head = bytes(buf[max(0, o - 256) : o]).split(b"ITEM:")
    item = head[-1].split(b"\n") if len(head) > 1 else []
    if item and item[0].strip() == b"TIME" and len(item) > 1:
        return float(item[1])
    return None


def _dump_frame(chunk: bytes, where: str) -> tuple[int, np.ndarray, tuple, list, bytes, int]:
    """(step, bounds (3, 2), flags, columns, atom block bytes, N) of one snapshot."""
    lines = chunk.split(b"\n", 12)
    item = {}
    k = 0
    while k < len(lines) and not lines[k].startswith(b"ITEM: ATOMS"):
        if lines[k].startswith(b"ITEM: BOX BOUNDS"):
            item["box"] = (lines[k].split()[3:], lines[k + 1 : k + 4])
            k += 4
        elif lines[k].startswith(b"ITEM:"):
            item[lines[k][5:].strip()] = lines[k + 1]
            k += 2
        else:
            k += 1
    if k >= len(lines) or "box" not in item or b"NUMBER OF ATOMS" not in item:
        raise FieldError(
            f"{where}: not a LAMMPS dump snapshot (expected ITEM: TIMESTEP, NUMBER OF ATOMS, "
            "BOX BOUNDS and ATOMS). Write it with `dump ID all custom N file id type x y z ...`."
        )
    words, box_lines = item["box"]
    words = [w.decode() for w in words]
    if "abc" in words:
        raise FieldError(f"{where}: general triclinic boxes (BOX BOUNDS abc origin) are refused.")
    rows = np.array([[float(v) for v in r.split()] for r in box_lines])
    if rows.shape[1] == 3 and np.any(rows[:, 2] != 0):
        raise FieldError(
            f"{where}: the box is triclinic (tilts xy xz yz = {rows[:, 2].tolist()}); only "
            "orthogonal boxes map onto a grid. Dump from an orthogonal box."
        )
    flags = [w for w in words if len(w) == 2 and set(w) <= set("pfsm")]
    per = tuple(f == "pp" for f in flags) if len(flags) == 3 else (True, True, True)
    cols = [c.decode() for c in lines[k].split()[2:]]
    n = int(item[b"NUMBER OF ATOMS"])
    rest = b"\n".join(lines[k + 1 :])
    return int(item[b"TIMESTEP"]), rows[:, :2], per, cols, rest, n


def _columns(
    block: bytes, n: int, cols: list, names: Sequence, where: str, dtype: Any = float
) -> np.ndarray:
    """The named columns of the first ``n`` atom lines, (n, len(names))."""
    if n == 0:
        return np.zeros((0, len(names)), dtype=dtype)
    nl = np.flatnonzero(np.frombuffer(block, dtype=np.uint8) == 10)
    end = int(nl[n - 1]) if len(nl) >= n else len(block)
    use = [cols.index(c) for c in names]
    out = np.loadtxt(BytesIO(block[:end]), usecols=use, ndmin=2, dtype=dtype)
    if out.shape[0] != n:
        raise FieldError(f"{where}: {out.shape[0]} atom lines, {n} announced; truncated file?")
    return out


def read_lammps_dump(
    path: str | os.PathLike,
    frame: Frames = -1,
    *,
    orientation: Sequence[str] | None = None,
    body_axis: Any = None,
    types: Any = None,
    dimensions: int | None = None,
) -> ParticleFrames:
    """Particles of a LAMMPS ``dump custom`` text file (``.gz`` too), one or more snapshots.

    Parameters
    ----------
    path : str or path
        The dump file.
    frame : int, slice, sequence of int or None
        One snapshot (default the last) or several (None: all) for a series.
    orientation : sequence of str, optional
        The orientation columns: 4 names for a quaternion (w, i, j, k), 3 for a vector.
        Default ``quatw quati quatj quatk``, else ``mux muy muz``.
    body_axis : 3-vector, optional
        The axis that quaternions rotate (see the module notes for the default).
    types : int, str or sequence, optional
        Keep only atoms of these ``type`` values.
    dimensions : {2, 3}, optional
        Default 3, or 2 when every atom has the same z (a 2-D simulation) or z is absent.

    Returns
    -------
    ParticleFrames
        Coordinates from ``x y z`` (else ``xu``, scaled ``xs``, ``xsu``), the box from
        ``BOX BOUNDS`` with its periodicity (``pp`` per axis), the steps from
        ``TIMESTEP`` and times from ``ITEM: TIME`` when written.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No such file: {path}")
    axis = None if body_axis is None else _axis(body_axis)
    buf = _buffer(path)
    frames, boxes, steps, times, used, per = [], [], [], [], [], (True,) * 3
    try:
        offs = _offsets(buf)
        picked, series = _pick(len(offs), frame, path)
        ends = offs[1:] + [len(buf)]
        for k in picked:
            where = f"{path} snapshot {k}"
            step, bounds, per, cols, block, n = _dump_frame(bytes(buf[offs[k] : ends[k]]), where)
            times.append(_time_before(buf, offs[k]))
            kind = next((c for c in _COORDS if set(c[:2]) <= set(cols)), None)
            names = orientation or next((c for c in (_QUAT, _MU) if set(c) <= set(cols)), None)
            if kind is None or names is None or not set(names) <= set(cols):
                raise FieldError(
                    f"{where}: expected coordinate columns (x y z, xu yu zu, xs ys zs or xsu "
                    "ysu zsu) and orientation columns (quatw quati quatj quatk or mux muy muz); "
                    f"got columns {cols}. Dump them, or name yours with orientation=(...)."
                )
            if len(names) not in (3, 4):
                raise ParameterError(f"orientation must name 3 or 4 columns; got {list(names)}.")
            quat = len(names) == 4
            coords = [c for c in kind if c in cols]
            shape = list(_SHAPE) if quat and axis is None and set(_SHAPE) <= set(cols) else []
            data = _columns(block, n, cols, coords + list(names) + shape, where)
            pos = data[:, : len(coords)]
            pos = pos if len(coords) == 3 else np.column_stack([pos, np.zeros(n)])
            if kind[0].startswith("xs"):
                pos = bounds[:, 0] + pos * (bounds[:, 1] - bounds[:, 0])
            o = data[:, len(coords) : len(coords) + len(names)]
            dims = dimensions or (3 if len(coords) == 3 and n and np.ptp(pos[:, 2]) > 0 else 2)
            if dims not in (2, 3):
                raise ParameterError(f"dimensions must be 2 or 3; got {dimensions!r}.")
            a = (
                axis
                if axis is not None or not quat
                else (_long_axis(data[:, -3:]) if shape else None)
            )
            if quat and a is None:
                a = np.array([0.0, 0.0, 1.0]) if dims == 3 else np.array([1.0, 0.0, 0.0])
            u = rotate(o, a) if quat else o
            if types is not None and "type" in cols:
                keep = _select(types, _columns(block, n, cols, ["type"], where, dtype=str)[:, 0])
                pos, u = pos[keep], u[keep]
            frames.append(_finish(pos, u, dims))
            boxes.append(bounds[:dims])
            steps.append(step)
            used.append(np.asarray(a, dtype=float) if quat else None)
    finally:
        if isinstance(buf, mmap.mmap):
            buf.close()
    one = all(b is not None and b.ndim == 1 and np.allclose(b, used[0]) for b in used)
    t = None if any(v is None for v in times) else times
    d = boxes[0].shape[0]
    src = f"{path} (lammps dump)"
    return _pack(frames, boxes, per[:d], steps, t, used[0] if one else None, src, series)


def lammps_dump_field(path: str | os.PathLike, frame: Frames = -1, **options: Any) -> xr.Dataset:
    """The field of a LAMMPS dump: :func:`read_lammps_dump` (with the options
    ``orientation``, ``body_axis``, ``types``, ``dimensions``), then
    :meth:`ParticleFrames.to_field` (``x``, ``y``, ``z`` and the options of
    :func:`~hyperseed_nb.sources.particles.from_particles`)."""
    keys = ("orientation", "body_axis", "types", "dimensions")
    read = {k: options.pop(k) for k in keys if k in options}
    return read_lammps_dump(path, frame, **read).to_field(**options)
