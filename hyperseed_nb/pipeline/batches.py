"""Lines through many given seeds, traced in batches whose memory does not grow with the
seed count, and refused early when the lines themselves would not fit in memory.

The tracers bound their work buffers, but every line they return is kept: a million
seeds on a 40^3 field give about 7 GB of lines. After each batch the size of the whole
result is projected from the points per seed so far, and the call is refused, naming
the number of seeds that fit, before memory runs out (a MemoryError inside numba can
leave the process unable to compile anything).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable

import numpy as np

from .._numba import buffer
from ..errors import ParameterError
from ..tracing import Hyperstreamlines

POINT_BYTES = 5 * 3 * 8
"""Bytes of one line point: position, eigenvalues, n, m and l, three float64 each."""
BATCH_BYTES = 64 * 2**20
"""The lines of one batch of seeds, at most (the first batch is sized from the longest
line the settings allow, the next ones from the points per seed so far)."""
FIRST_BATCH = 4096
"""Seeds of the first batch (fewer when lines may be long)."""
ONE_CALL = 4
"""Seeds whose lines, even at their longest, take at most this many batches' bytes are
traced in one call: the tracer's arrays are the result, with no copy (copying a million
points into joined arrays cost half of a 1000-seed call)."""
FREE_FRACTION = 0.8
"""The share of the free memory the lines may take (the rest is left to everything else)."""


def available_bytes() -> int | None:
    """Memory free for this process (MemAvailable, within a cgroup's limit), or None where
    it cannot be read."""
    free = None
    try:
        with open("/proc/meminfo") as fh:
            for row in fh:
                if row.startswith("MemAvailable:"):
                    free = int(row.split()[1]) * 1024
                    break
    except OSError:
        try:
            free = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            return None
    try:  # a container's own limit (cgroup v2)
        with open("/sys/fs/cgroup/memory.max") as fh:
            limit = fh.read().strip()
        with open("/sys/fs/cgroup/memory.current") as fh:
            used = int(fh.read().strip())
        if limit != "max":
            left = int(limit) - used
            free = left if free is None else min(free, left)
    except (OSError, ValueError):
        pass
    return free


def traced_in_batches(
    trace: Callable[[np.ndarray], Hyperstreamlines],
    index: np.ndarray,
    longest: int,
    *,
    max_length: float | None,
    what: str = "hyperstreamlines(seeds=...)",
) -> Hyperstreamlines:
    """``trace(index[a:b])`` over batches of the given seeds, joined into one result.

    Parameters
    ----------
    trace : callable
        Lines through the seeds with the given indices (their ``seed`` numbered within
        the batch).
    index : ndarray of int
        The indices (into the seeds given) of the seeds to trace.
    longest : int
        The most points one seed's line can have (both directions).
    max_length : float or None
        The caller's max_length (named in the refusal).
    what : str
        Names the call in the refusal.

    Returns
    -------
    Hyperstreamlines
        The lines of every batch, ``seed`` numbered as ``index`` says; the same lines as
        one call with every seed.

    Raises
    ------
    ParameterError
        When the lines of all seeds, projected from the batches traced, would not fit in
        the free memory: naming how many seeds would.
    """
    n = len(index)
    if n * longest * POINT_BYTES <= ONE_CALL * BATCH_BYTES:
        return trace(index).renumbered(index)
    size = max(1, min(FIRST_BATCH, BATCH_BYTES // max(1, longest * POINT_BYTES)))
    first = trace(index[:size])
    if size >= n:
        return first.renumbered(index)
    per_seed = max(first.n_points / size, 1.0)
    _check_fits(per_seed, size, n, first.n_points, max_length, what)
    out = _Joined(first, int(1.25 * per_seed * n) + 1024, int(1.25 * len(first) / size * n) + 64)
    out.add(first, index[:size])
    del first
    done = size
    while done < n:
        size = int(min(max(256, BATCH_BYTES // (per_seed * POINT_BYTES)), 2**20))
        stop = min(n, done + size)
        part = trace(index[done:stop])
        per_seed = max((out.points + part.n_points) / stop, 1.0)
        # (room for the lines at the rate so far, this batch's included: an array that
        # grows is copied about once, not at every batch)
        out.add(part, index[done:stop], int(1.25 * per_seed * n))
        del part
        done = stop
        if done < n:
            _check_fits(per_seed, done, n, out.points, max_length, what)
    return out.result()


def _check_fits(per_seed: float, done: int, n: int, held: int, max_length, what: str) -> None:
    """Refuse when the lines of the seeds left would not fit in the free memory."""
    free = available_bytes()
    if free is None:
        return
    total = per_seed * n * POINT_BYTES
    need = per_seed * (n - done) * POINT_BYTES
    budget = FREE_FRACTION * free
    if need <= budget:
        return
    fits = max(1, int((budget + held * POINT_BYTES) / (per_seed * POINT_BYTES)))
    longer = "the default" if max_length is None else f"{max_length:g}"
    raise ParameterError(
        f"{what}: {n} seeds would give about {total / 2**30:.3g} GiB of lines "
        f"({per_seed:.0f} points per seed over the first {done}), but only about "
        f"{free / 2**30:.3g} GiB of memory is free. Trace at most about {fits} seeds "
        f"per call (seeds[:{fits}], then the next ones), or a shorter max_length "
        f"(now {longer}), or a larger step."
    )


_POINT_ARRAYS = ("points", "eigenvalues", "n", "m", "l")
_LINE_ARRAYS = ("seed", "stop_start", "stop_end")


class _Joined:
    """The lines of successive batches, copied into arrays sized from the first batch.

    Each batch's own arrays come from the tracer's pool and are reused by the next
    batch, so the result's memory is touched once (fresh pages are slow to fault in);
    the arrays grow (to the size the rate so far projects) when the first batch's
    estimate falls short, and pages past the end are never touched.
    """

    def __init__(self, first: Hyperstreamlines, points: int, lines: int) -> None:
        # (only the first batch's stamps: holding it would keep its pooled blocks out of
        # the pool for the batches after it)
        self.like = {a: getattr(first, a) for a in ("step", "time", "settings", "context")}
        # (numba's malloc, not numpy's huge-page arrays: see _numba.buffer)
        self.arrays = {a: buffer((points, 3)) for a in _POINT_ARRAYS}
        self.line = {a: np.empty(lines, np.int64) for a in _LINE_ARRAYS}
        self.offsets = np.empty(lines + 1, np.int64)
        self.offsets[0] = 0
        self.points = self.lines = 0

    @staticmethod
    def _room(a: np.ndarray, used: int, need: int, expect: int = 0) -> np.ndarray:
        if need <= len(a):
            return a
        shape = (max(need, expect, len(a) + len(a) // 2), *a.shape[1:])
        grown = buffer(shape) if a.dtype == np.float64 else np.empty(shape, a.dtype)
        grown[:used] = a[:used]
        return grown

    def add(self, part: Hyperstreamlines, index: np.ndarray, expect: int = 0) -> None:
        """Append a batch's lines (``seed`` numbered by ``index``); ``expect``: the points
        the whole result is now expected to hold (what a grown array makes room for)."""
        p0, p1 = self.points, self.points + part.n_points
        l0, l1 = self.lines, self.lines + len(part)
        for a in _POINT_ARRAYS:
            self.arrays[a] = self._room(self.arrays[a], p0, p1, expect)
            self.arrays[a][p0:p1] = getattr(part, a)
        for a in _LINE_ARRAYS:
            self.line[a] = self._room(self.line[a], l0, l1)
            self.line[a][l0:l1] = getattr(part, a)
        self.line["seed"][l0:l1] = index[part.seed]
        self.offsets = self._room(self.offsets, l0 + 1, l1 + 1)
        self.offsets[l0 + 1 : l1 + 1] = part.offsets[1:] + p0
        self.points, self.lines = p1, l1

    def result(self) -> Hyperstreamlines:
        P, L = self.points, self.lines
        pts, lam, n, m, l = (self.arrays[a][:P] for a in _POINT_ARRAYS)
        seed, start, end = (self.line[a][:L] for a in _LINE_ARRAYS)
        return Hyperstreamlines(
            pts, self.offsets[: L + 1], lam, n, m, l, seed, start, end, **self.like,
        )  # fmt: skip


def longest_line(trace, h: float, diagonal: float) -> int:
    """The most points one seed's line (both directions) can have under ``trace``
    (:class:`~hyperseed_nb.tracing.TraceSettings`): the kernels' step budget."""
    if trace.max_steps:
        return 2 * int(trace.max_steps) + 1
    length = trace.max_length or diagonal
    return 2 * (int(math.ceil(length / (trace.step * h))) + 1) + 1
