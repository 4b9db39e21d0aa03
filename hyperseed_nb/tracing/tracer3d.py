"""The 3-D tracer: independent lines from seed arrays, and the separated placement.

Both take a :class:`TraceField3D` (the five Q components, the valid nodes, and the
distance to the nearest disclination line, computed by the caller) and
:class:`~hyperseed_nb.tracing.settings.TraceSettings`; they return
:class:`~hyperseed_nb.tracing.result.Hyperstreamlines` with 3-D points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._numba import SCRATCH_KEEP, pooled, scratch
from ..errors import ParameterError
from .hash3d import new_hash
from .kernels3d import _gather, _trace_batch
from .layout import (
    COUNT,
    D_TEST,
    INV_SPACING,
    LATTICE3,
    MAX_STEPS,
    ORIGIN,
    PERIOD,
    PERIODIC,
    SETTINGS2,
    SETTINGS3,
    STEP,
    STRIDE,
)
from .placement3d import _place
from .result import Hyperstreamlines
from .settings import StopReason, TraceSettings
from .tracer import locality_order

BUFFER_BYTES = SCRATCH_KEEP  # the trace buffer of one chunk of independent seeds (reused)
MAX_POINTS = 2**23  # the separated placement's point buffer (at most 0.8 GiB)


@dataclass(frozen=True, eq=False)
class TraceField3D:
    """What the 3-D kernels read: Q's five components (nz, ny, nx, 5), the valid nodes,
    the distance of every node to the nearest disclination line, and the geometry
    ``geo`` (layout :data:`~.layout.LATTICE3`)."""

    q: np.ndarray
    valid: np.ndarray
    core: np.ndarray
    geo: np.ndarray
    h: float
    cl_bulk: float
    diagonal: float

    @classmethod
    def from_arrays(
        cls,
        Q: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        z: np.ndarray,
        *,
        valid: np.ndarray,
        periodic: bool,
        line_distance: np.ndarray | None = None,
    ) -> TraceField3D:
        """From Q (nz, ny, nx, 3, 3) on the nodes x, y, z (NaN allowed where not valid)."""
        valid = np.asarray(valid, bool) & np.isfinite(Q).all(axis=(-1, -2))
        Qs = np.where(valid[..., None, None], Q, 0.0)
        # float32: half the memory traffic of the interpolation (tracing is bound by it);
        # 1e-7 relative is far below the alignment the lines need
        q = np.ascontiguousarray(
            np.stack(
                [Qs[..., 0, 0], Qs[..., 0, 1], Qs[..., 1, 1], Qs[..., 0, 2], Qs[..., 1, 2]], -1
            ),
            dtype=np.float32,
        )
        d = [float((a[-1] - a[0]) / (a.size - 1)) for a in (x, y, z)]
        n = [a.size for a in (x, y, z)]
        period = [n[i] * d[i] if periodic else (n[i] - 1) * d[i] for i in range(3)]
        geo = LATTICE3.pack(
            origin=(x[0], y[0], z[0]), inv_spacing=(1 / d[0], 1 / d[1], 1 / d[2]),
            period=period, count=n, periodic=periodic,
        )  # fmt: skip
        lam = np.linalg.eigvalsh(Qs[valid][:: max(1, int(valid.sum()) // 20000)])
        cl_bulk = float(np.median(lam[:, 2] - lam[:, 1])) if lam.size else 0.0
        core = (
            np.full(valid.shape, np.inf, np.float32)
            if line_distance is None
            else np.ascontiguousarray(line_distance, np.float32)
        )
        return cls(q, np.ascontiguousarray(valid), core, geo, min(d), cl_bulk, math.hypot(*period))

    @property
    def origin(self) -> np.ndarray:
        """The first node (x, y, z): a view of ``geo``."""
        return self.geo[ORIGIN : ORIGIN + 3]

    @property
    def inv_spacing(self) -> np.ndarray:
        """1 / the node spacing per axis: a view of ``geo``."""
        return self.geo[INV_SPACING : INV_SPACING + 3]

    @property
    def period(self) -> np.ndarray:
        """The box's edge lengths (periodic: the period): a view of ``geo``."""
        return self.geo[PERIOD : PERIOD + 3]

    @property
    def count(self) -> np.ndarray:
        """Nodes per axis (nx, ny, nz), as floats: a view of ``geo``."""
        return self.geo[COUNT : COUNT + 3]

    @property
    def periodic(self) -> bool:
        """The box wraps."""
        return bool(self.geo[PERIODIC] > 0)

    def inside_points(self, points: np.ndarray) -> np.ndarray:
        """Boolean (N,): the nearest node of each point (x, y, z) is a valid node (the
        kernels' rule: outside a bounded box is outside; a periodic box wraps)."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        n = self.count
        ok = np.isfinite(p).all(axis=1)
        u = np.where(ok[:, None], (p - self.origin) * self.inv_spacing, 0.0)
        if self.periodic:
            node = np.mod(np.floor(u + 0.5), n)
        else:
            ok &= ((u >= -1e-9) & (u <= n - 1 + 1e-9)).all(axis=1)
            node = np.clip(np.floor(u + 0.5), 0, n - 1)
        i, j, k = node[ok].astype(np.int64).T
        ok[ok] = self.valid[k, j, i]
        return ok

    def restricted(self, region: np.ndarray) -> TraceField3D:
        """The same field with lines confined to ``region`` (nz, ny, nx bool)."""
        return TraceField3D(
            self.q, self.valid & region, self.core, self.geo, self.h, self.cl_bulk, self.diagonal
        )


def _cfg(field: TraceField3D, settings: TraceSettings, r_core: float, spacing: float, fill: bool):
    """The 3-D kernels' packed settings (layout :data:`~.layout.SETTINGS3`)."""
    # lines end at walls, cores or other lines long before; the default max_length (None)
    # only guards against runaways: 4 diagonals, so the largest loops close
    base = SETTINGS2.unpack(settings.kernel_config(field.h, 4.0 * field.diagonal, field.cl_bulk))
    hlen = base["step"]
    d_test = 0.5 * spacing
    return SETTINGS3.pack(
        **base,
        r_core=r_core,
        d_test=d_test,
        d_sep=spacing,
        lag=max(2.0 * spacing, 4 * hlen),  # own samples this much arc away count as other lines
        d_close=d_test,  # a line back within l_s/2 of its own seed closes there
        min_length=spacing,  # minimum line length: l_s
        fill=fill,
        stride=max(1, int(round(spacing / hlen))),
    )


def _assemble(out: np.ndarray, counts: np.ndarray, m: int):
    """Lines of a batch (see ``_gather``): (points, eigenvalues, n, m, l, offsets, seeds
    kept); seeds giving fewer than 3 points give no line."""
    kf, kb = counts[:m], counts[m:]
    kept = np.flatnonzero(kf + kb >= 3)
    sizes = np.maximum(kb[kept] - 1, 0) + kf[kept]
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    P = int(off[-1])
    arrays = [pooled((P, 3)) for _ in range(5)]
    _gather(out, counts, m, kept, off, *arrays)
    return arrays, off, kept


def _lattice(field: TraceField3D, step: float) -> np.ndarray:
    """Valid nodes on a coarse lattice ``step`` apart: the fill's last-resort seeds."""
    o, inv = field.origin, field.inv_spacing
    stride = [max(1, int(round(step * inv[a]))) for a in range(3)]
    sub = field.valid[:: stride[2], :: stride[1], :: stride[0]]
    k, j, i = np.nonzero(sub)
    return np.ascontiguousarray(
        np.column_stack(
            [
                o[0] + i * stride[0] / inv[0],
                o[1] + j * stride[1] / inv[1],
                o[2] + k * stride[2] / inv[2],
            ]
        )
    )


def _fold(rows: np.ndarray, offsets: np.ndarray, seed, codes, field: TraceField3D):
    """Periodic fields: points folded into the box, lines split where they cross a face
    (the pieces keep their seed; the cut ends stop as "boundary"). ``rows`` is the
    caller's own scratch array: it is folded in place."""
    origin, period = field.origin, field.period
    cell = np.floor((rows[:, :3] - origin) / period)
    rows[:, :3] -= cell * period
    line = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    cut = np.flatnonzero(np.any(cell[1:] != cell[:-1], axis=1) & (line[1:] == line[:-1])) + 1
    if cut.size == 0:
        return rows, offsets, seed, codes
    starts = np.union1d(offsets[:-1], cut)
    new_off = np.append(starts, offsets[-1])
    keep = np.diff(new_off) > 1
    owner = line[starts]
    first = np.isin(starts, offsets[:-1])
    last = np.isin(np.append(starts[1:], offsets[-1]), offsets[1:])
    c = np.full((len(starts), 2), int(StopReason.BOUNDARY), np.int64)
    c[first, 0] = np.asarray(codes)[owner[first], 0]
    c[last, 1] = np.asarray(codes)[owner[last], 1]
    pieces = np.flatnonzero(keep)
    sel = np.flatnonzero(np.repeat(keep, np.diff(new_off)))  # the points of kept pieces
    sizes = np.diff(new_off)[pieces]
    return (
        rows[sel],
        np.concatenate([[0], np.cumsum(sizes)]),
        np.asarray(seed)[owner[pieces]],
        c[pieces],
    )


def _result(rows, offsets, seed, codes, step, time) -> Hyperstreamlines:
    n = rows[:, 6:9]
    m = rows[:, 9:12]
    return Hyperstreamlines(
        np.ascontiguousarray(rows[:, :3]),
        np.asarray(offsets, np.int64),
        rows[:, 3:6] + 1.0 / 3.0,  # eigenvalues of Q -> of D = Q + I/3
        np.ascontiguousarray(n),
        np.ascontiguousarray(m),
        np.cross(n, m),
        np.asarray(seed, np.int64),
        np.asarray(codes[:, 0], np.int64),
        np.asarray(codes[:, 1], np.int64),
        step=step,
        time=time,
    )


def trace3d(
    field: TraceField3D,
    seeds: np.ndarray,
    settings: TraceSettings | None = None,
    *,
    r_core: float = 0.0,
    time: float | None = None,
) -> Hyperstreamlines:
    """Independent lines through every seed (both directions), traced in parallel.

    Lines stop within ``r_core`` of a disclination line (the field's distance array).
    """
    settings = settings or TraceSettings()
    seeds = np.ascontiguousarray(np.asarray(seeds, float).reshape(-1, 3))
    if len(seeds) == 0:
        return _result(np.zeros((0, 12)), [0], [], np.zeros((0, 2)), settings.step, time)
    cfg = _cfg(field, settings, r_core, 1.0, False)
    cap = int(cfg[MAX_STEPS]) + 2
    per_seed = 2 * cap * 12 * 8
    chunk = max(1, BUFFER_BYTES // per_seed)
    parts, offs, seed_of, codes = [], [np.zeros(1, np.int64)], [], []
    for a in range(0, len(seeds), chunk):
        part = seeds[a : a + chunk]
        both = np.concatenate([part, part])
        signs = np.concatenate([np.ones(len(part), np.int64), -np.ones(len(part), np.int64)])
        counts = np.zeros(len(both), np.int64)
        stop = np.zeros(len(both), np.int64)
        with scratch((len(both), cap, 12)) as out:
            near = locality_order(part, field.origin, field.period)
            order = np.stack([near, near + len(part)], 1).ravel()  # both ways side by side
            _trace_batch(
                field.q, field.valid, field.core, field.geo, cfg, both, signs, order, out,
                counts, stop,
            )  # fmt: skip
            arrays, off, kept = _assemble(out, counts, len(part))
        parts.append(arrays)
        offs.append(offs[-1][-1] + off[1:])
        seed_of.append(a + kept)
        codes.append(np.column_stack([stop[len(part) + kept], stop[kept]]))
    if len(parts) == 1:
        pts, lam, n, m, ll = parts[0]
    else:
        pts, lam, n, m, ll = (np.concatenate([p[i] for p in parts]) for i in range(5))
    c = np.concatenate(codes).reshape(-1, 2) if codes else np.zeros((0, 2), np.int64)
    offs = np.concatenate(offs).astype(np.int64)
    seed_of = np.concatenate(seed_of) if seed_of else np.zeros(0, np.int64)
    if field.periodic:
        rows = np.column_stack([pts, lam - 1.0 / 3.0, n, m])
        rows, offs, seed_of, c = _fold(rows, offs, seed_of, c, field)
        return _result(rows, offs, seed_of, c, settings.step, time)
    return Hyperstreamlines(
        pts, offs, lam, n, m, ll, seed_of, c[:, 0].copy(), c[:, 1].copy(),
        step=settings.step, time=time,
    )  # fmt: skip


def place3d(
    field: TraceField3D,
    seeds: np.ndarray,
    seed_sign: np.ndarray | None,
    spacing: float,
    settings: TraceSettings | None = None,
    *,
    r_core: float = 0.0,
    fill: bool = True,
    time: float | None = None,
) -> Hyperstreamlines:
    """The separated placement: ``seeds`` in their order (``seed_sign`` +1/-1 traces one
    way along +-n, 0 both ways), each line stopping within l_s/2 of those placed before;
    with ``fill``, then candidates l_s from placed lines (along m and l) until no gap is
    left. Lines shorter than l_s are dropped."""
    settings = settings or TraceSettings()
    seeds = np.ascontiguousarray(np.asarray(seeds, float).reshape(-1, 3))
    sign = (
        np.zeros(len(seeds), np.int64)
        if seed_sign is None
        else np.ascontiguousarray(np.asarray(seed_sign, np.int64).reshape(-1))
    )
    if sign.size != len(seeds):
        raise ParameterError(f"seed_sign needs one entry per seed ({len(seeds)}); got {sign.size}.")
    cfg = _cfg(field, settings, r_core, spacing, fill)
    hlen = cfg[STEP]
    volume = float(field.valid.sum()) * field.h**3
    # every length l_s^2 of cross-section holds one line: the points that fills the region
    est = int(2.5 * volume / (spacing * spacing * hlen)) + 64 * len(seeds) + 10_000
    if est > MAX_POINTS:
        raise ParameterError(
            f"filling this region at spacing {spacing:.3g} takes about {est:.3g} points; at most "
            f"{MAX_POINTS:.3g} are allowed. Use a larger spacing or a smaller region."
        )
    cap_lines = max(1024, est // 8)
    # cells d_test wide: the radius of the query made at every step
    hs = new_hash(field.origin, field.period, cfg[D_TEST], field.periodic, est)
    out = np.empty((est, 12))
    line_off = np.zeros(cap_lines + 1, np.int64)
    line_seed = np.full(cap_lines, -1, np.int64)
    line_codes = np.zeros((cap_lines, 2), np.int64)
    half = int(cfg[MAX_STEPS]) + 2
    tmp = np.empty((2 * half, 12))
    queue = np.empty((4 * est // max(1, int(cfg[STRIDE])) + 4 * len(seeds) + 64, 3))
    extra = _lattice(field, 3.0 * spacing) if fill else np.zeros((0, 3))
    nl, npt, _h, _overflow = _place(
        field.q, field.valid, field.core, field.geo, cfg, seeds, sign, extra, hs, out,
        line_off, line_seed, line_codes, tmp, queue,
    )  # fmt: skip
    # (a view: _fold and _result copy what they keep, so the buffer is not held)
    rows, offs, seed_of, c = out[:npt], line_off[: nl + 1], line_seed[:nl], line_codes[:nl]
    if field.periodic:
        rows, offs, seed_of, c = _fold(rows, offs, seed_of, c, field)
    return _result(rows, offs, seed_of, c, settings.step, time)


__all__ = ["TraceField3D", "place3d", "trace3d", "StopReason"]
