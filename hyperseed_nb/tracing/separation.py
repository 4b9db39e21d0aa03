"""Separation-constrained tracing: a hash of line samples, and lines that stop next to others.

Placements that keep lines apart (the evenly-spaced method, the topological fill)
trace one line at a time. Every traced point becomes a sample in a uniform cell
hash (cell = d_test, so one ring of cells holds every sample within d_test); the
tracer stops a line when its next point comes within d_test of another line's
sample (``PROXIMITY``), or within d_test of its own samples far back along it:
near its own seed it has closed on itself (``CLOSED``, the loop is closed exactly),
elsewhere it spirals into itself (``PROXIMITY``). Distances are exact point
distances, not raster cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .field import TraceField
from .kernels import _trace_one
from .layout import MAX_STEPS
from .samples import (
    D_NEAR,
    D_TEST,
    ENABLED,
    HC_SIZE,
    INV,
    LAG,
    NCX,
    NCY,
    NEAR_CLOSE,
    NEAR_FAR,
    OWN,
    PUSH_START,
    SIGN,
    X0,
    Y0,
    _hash_first_free,
    _hash_free,
    _hash_pop,
)
from .settings import StopReason, TraceSettings


class SampleHash:
    """The samples of the lines placed so far, in a uniform cell hash over a rectangle.

    Parameters
    ----------
    bounds : (xmin, xmax, ymin, ymax)
        The rectangle, as :attr:`~hyperseed_nb.field.context.FieldContext.bounds` and
        :attr:`TraceField.bounds` give it.
    cell : float
        The cells' edge length.
    capacity : int
        Room for this many samples at first (:meth:`reserve` grows it).
    """

    def __init__(self, bounds: tuple[float, float, float, float], cell: float, capacity: int):
        x0, x1, y0, y1 = bounds
        self.cell = float(cell)
        ncx = int(math.ceil((x1 - x0) / cell)) + 1
        ncy = int(math.ceil((y1 - y0) / cell)) + 1
        self.head = np.full(ncx * ncy, -1, dtype=np.int64)
        self.si = np.zeros((max(capacity, 16), 3), dtype=np.int64)
        self.sf = np.zeros((max(capacity, 16), 3))
        self.cnt = np.zeros(1, dtype=np.int64)
        self.hc = np.zeros(HC_SIZE)
        self.hc[[X0, Y0, INV, NCX, NCY]] = x0, y0, 1.0 / cell, ncx, ncy
        self.hc[ENABLED] = 1.0

    def __len__(self) -> int:
        return int(self.cnt[0])

    def reserve(self, extra: int) -> None:
        """Room for ``extra`` more samples (the arrays grow geometrically)."""
        need = len(self) + extra
        if need <= len(self.si):
            return
        cap = max(need, 2 * len(self.si))
        for name in ("si", "sf"):
            old = getattr(self, name)
            new = np.zeros((cap, 3), dtype=old.dtype)
            new[: len(self)] = old[: len(self)]
            setattr(self, name, new)

    def free(self, p: np.ndarray, radius: float) -> bool:
        """No sample within ``radius`` of ``p``."""
        return bool(_hash_free(self.head, self.si, self.sf, self.hc, p[0], p[1], radius))

    def first_free(self, points: np.ndarray, radius: float, start: int = 0) -> int:
        """Index of the first of ``points[start:]`` with no sample within ``radius``
        (``len(points)`` when there is none)."""
        pts = np.ascontiguousarray(points, dtype=float)
        return int(_hash_first_free(self.head, self.si, self.sf, self.hc, pts, radius, start))

    def rollback(self, keep: int) -> None:
        """Forget every sample added after the first ``keep``."""
        _hash_pop(self.head, self.si, self.cnt, keep)


@dataclass(frozen=True)
class Trace:
    """One traced line: points (n, 2) from its start to its end, and why each end stopped."""

    points: np.ndarray
    stop_start: int
    stop_end: int
    first_sample: int

    @property
    def length(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))


class SeparatedTracer:
    """Traces one line at a time, stopping at d_test from every line traced before.

    Parameters
    ----------
    field : TraceField
    settings : TraceSettings
    d_test : float
        Lines stop closer than this to another line (and close as loops when they come
        back within it of their own seed).
    cores : ndarray (K, 3), optional
        (x, y, radius) disks lines stop in.
    near_defects : (close, far, d_near), optional
        Within ``far`` of a core centre the separation shrinks linearly to ``d_near``
        (reached at ``close``): lines converging on a defect run on to it.
    """

    def __init__(
        self,
        field: TraceField,
        settings: TraceSettings,
        d_test: float,
        *,
        cores: np.ndarray | None = None,
        near_defects: tuple[float, float, float] | None = None,
    ) -> None:
        self.field = field
        self.cfg = settings.kernel_config(field.h, field.diagonal, field.cl_bulk)
        self.cores = np.zeros((0, 3)) if cores is None else np.ascontiguousarray(cores, float)
        self.d_test = float(d_test)
        steps = int(self.cfg[MAX_STEPS])
        self.hash = SampleHash(field.bounds, self.d_test, min(8 * steps, 1 << 20))
        self.hash.hc[D_TEST] = self.d_test
        self.hash.hc[LAG] = 3.0 * self.d_test
        if near_defects is not None:  # (close, far, d_near)
            self.hash.hc[[NEAR_CLOSE, NEAR_FAR, D_NEAR]] = near_defects
        n = steps + 2
        self._fwd = np.empty((n, 2))
        self._bwd = np.empty((n, 2))
        self._next_id = 1

    def free(self, p: np.ndarray, radius: float) -> bool:
        """No line within ``radius`` of point ``p``."""
        return self.hash.free(p, radius)

    def _one_way(self, p, v, sign: float, push_start: bool, buf):
        f, h = self.field, self.hash
        h.reserve(int(self.cfg[MAX_STEPS]) + 4)
        h.hc[OWN] = self._next_id
        h.hc[SIGN] = sign
        h.hc[PUSH_START] = 1.0 if push_start else 0.0
        return _trace_one(
            f.q, f.trace_mask, f.geom, self.cfg, self.cores, h.head, h.si, h.sf, h.cnt, h.hc,
            p[0], p[1], v[0], v[1], buf,
        )  # fmt: skip

    def trace(self, p: np.ndarray, v: np.ndarray | None = None, *, one_way: bool = False):
        """Trace the line through ``p`` (along ``v``, default n; also along -v unless
        ``one_way``). Its samples join the hash; :meth:`reject` takes them back.
        None where n has no in-plane direction."""
        p = np.asarray(p, float)
        if v is None:
            v = self.field.major_at(p)
        v = np.asarray(v, float)
        if not np.linalg.norm(v) > 0.0:
            return None
        first = len(self.hash)
        nf, rf = self._one_way(p, v, 1.0, True, self._fwd)
        if rf == StopReason.CLOSED:  # a loop: its start is its end
            nb, rb = 1, int(StopReason.CLOSED)
        elif one_way:
            nb, rb = 1, int(StopReason.SEED)
        else:
            nb, rb = self._one_way(p, -v, -1.0, False, self._bwd)
        self._next_id += 1
        pts = np.vstack([self._bwd[1:nb][::-1], self._fwd[:nf]])
        return Trace(pts, int(rb), int(rf), first)

    def reject(self, trace: Trace) -> None:
        """Take back the samples of the last traced line."""
        self.hash.rollback(trace.first_sample)
