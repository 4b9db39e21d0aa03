"""The numbers :func:`~hyperseed_nb.field.validate_field` checks, in one pass over Q.

Validation reads every tensor: the finite check, the largest entry, the largest
asymmetry and the largest trace inside the mask. In numpy that is five passes and a
masked copy (about 50 ms for a 512^2 field, ten times the eigen-solve it guards), so
once numba is loaded (a kernel of the package ran) one compiled pass on the package's
threads does it; before that (reading a built-in dataset in a fresh process, where
importing numba alone would cost more) numpy does.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from .._numba import HAVE_NUMBA, njit, parallel_for

PARTS = 64  # the tensors are reduced in this many parts, whatever the thread count
COMPILED_MIN = 4096  # tensors: below this numpy's few passes cost less than a call


@njit(cache=True)
def _stats_parts(q, mask, grid, out, p0, p1):  # pragma: no cover - compiled
    """Parts p0 to p1 into ``out[p]``: (non-finite tensors, largest |entry|, largest
    |Q_ij - Q_ji|, largest |tr Q|) over the tensors inside ``mask``; the mask indexes
    tensor k by ``k % grid`` (snapshots share it), and ``grid = 0`` means no mask."""
    n = q.shape[0]
    size = (n + PARTS - 1) // PARTS
    for p in range(p0, p1):
        bad = 0.0
        peak = 0.0
        asym = 0.0
        trace = 0.0
        for k in range(p * size, min(n, (p + 1) * size)):
            if grid > 0 and not mask[k % grid]:
                continue
            finite = True
            for i in range(3):
                for j in range(3):
                    v = q[k, i, j]
                    if not math.isfinite(v):
                        finite = False
                    peak = max(peak, abs(v))
            if not finite:
                bad += 1.0
                continue
            asym = max(asym, abs(q[k, 0, 1] - q[k, 1, 0]))
            asym = max(asym, abs(q[k, 0, 2] - q[k, 2, 0]))
            asym = max(asym, abs(q[k, 1, 2] - q[k, 2, 1]))
            trace = max(trace, abs(q[k, 0, 0] + q[k, 1, 1] + q[k, 2, 2]))
        out[p, 0], out[p, 1], out[p, 2], out[p, 3] = bad, peak, asym, trace


def _compiled(q: np.ndarray, mask: np.ndarray | None) -> tuple[int, float, float, float]:
    flat = np.ascontiguousarray(q).reshape(-1, 3, 3)
    if mask is None:
        m, grid = np.ones(1, np.bool_), 0
    else:
        m = np.ascontiguousarray(mask, dtype=np.bool_).reshape(-1)
        grid = m.size
    out = np.zeros((PARTS, 4))
    # (at least 2**15 tensors a range: waking a thread for less is not worth it)
    parallel_for(_stats_parts, PARTS, flat, m, grid, out, grain=max(1, PARTS * 2**15 // len(flat)))
    return int(out[:, 0].sum()), float(out[:, 1].max()), float(out[:, 2].max()), float(
        out[:, 3].max()
    )


def _numpy(q: np.ndarray, mask: np.ndarray | None) -> tuple[int, float, float, float]:
    inside = q if mask is None else q[..., mask, :, :]
    if not inside.size:
        return 0, 0.0, 0.0, 0.0
    if not np.all(np.isfinite(inside)):
        return int(np.sum(~np.isfinite(inside).all(axis=(-1, -2)))), math.inf, 0.0, 0.0
    peak = float(np.max(np.abs(inside)))
    asym = float(np.max(np.abs(inside - np.swapaxes(inside, -1, -2))))
    trace = float(np.max(np.abs(np.trace(inside, axis1=-2, axis2=-1))))
    return 0, peak, asym, trace


def value_stats(q: np.ndarray, mask: np.ndarray | None) -> tuple[int, float, float, float]:
    """(non-finite tensors, largest |entry|, largest asymmetry, largest |trace|) of the
    tensors of ``q`` (..., 3, 3) inside ``mask`` (the grid's shape, shared by leading
    snapshot dims; None: everywhere). With non-finite tensors the other three are not
    computed (the field is refused anyway)."""
    tensors = q.size // 9
    if HAVE_NUMBA and "numba" in sys.modules and tensors >= COMPILED_MIN and q.dtype == np.float64:
        return _compiled(q, mask)
    return _numpy(q, mask)
