"""A cheap key that changes whenever a field Dataset does, for reusing prepared stages.

The accessor keeps the prepared pipeline of a Dataset it has seen (validation, the
defects, the tracer's arrays) while the Dataset stays the same. "The same" has to
cover what xarray allows: variables replaced (``ds["Q"] = ...``), attributes edited
(``ds.attrs["l_n"] = ...``) and the numbers changed in place
(``ds["Q"].values[...] = ...``); so the key is made from content alone: every
variable's name, dims, dtype and attributes and a checksum of its bytes.
"""

from __future__ import annotations

import hashlib

import numpy as np
import xarray as xr

from .._numba import HAVE_NUMBA, njit, parallel_for

# fields kept prepared: in memory and at most this large (their prepared arrays, kept
# with them, are often larger than the field itself)
MAX_CACHED_BYTES = 2**28


PARTS = 64  # the words are summed in this many parts (any thread count: the same sum)
_FNV = 1099511628211


@njit(cache=True)
def _checksum_parts(words, acc, p0, p1):  # pragma: no cover - compiled
    """Parts p0 to p1 of :func:`_checksum` into ``acc``: an FNV-style position-dependent
    64-bit hash of each part's words, with an xor-shift after each multiply."""
    n = words.shape[0]
    size = (n + PARTS - 1) // PARTS
    for p in range(p0, p1):
        h = np.uint64(1469598103934665603 + p)
        for i in range(p * size, min(n, (p + 1) * size)):
            h = (h ^ words[i]) * np.uint64(_FNV)
            # fold the high half down: a product carries only upwards, so without this
            # two flipped sign bits (Q_xy and Q_yx of a mirrored field) would cancel
            h ^= h >> np.uint64(32)
        acc[p] = h


def _checksum(words: np.ndarray) -> int:
    """A position-dependent 64-bit checksum of ``words`` (uint64), in parallel parts."""
    acc = np.zeros(PARTS, np.uint64)
    # (ranges of at least 2**17 words, about 0.1 ms: a small field's sum is not worth
    # waking a thread)
    parallel_for(
        _checksum_parts, PARTS, words, acc, grain=max(1, PARTS * 2**17 // max(1, words.size))
    )
    total = 0
    for h in acc.tolist():
        total = ((total ^ h) * _FNV) & 0xFFFFFFFFFFFFFFFF
    return total


def _content(values: np.ndarray) -> int | str:
    if values.dtype.kind == "O":  # (small object coordinates)
        return repr(values.tolist())
    a = np.ascontiguousarray(values).reshape(-1).view(np.uint8)
    if not HAVE_NUMBA:  # (a Python loop over the words would take seconds)
        return hashlib.blake2b(a.data, digest_size=16).hexdigest()
    if a.size % 8:
        a = np.concatenate([a, np.zeros(8 - a.size % 8, np.uint8)])
    words = a.view(np.uint64)
    # always read-only (an index coordinate's values are, a variable's are not): one
    # compiled signature instead of two
    words.flags.writeable = False
    return _checksum(words)


def fingerprint(ds: xr.Dataset) -> tuple | None:
    """A hashable key of ``ds``'s variables, coordinates, attributes and data (by
    content, so equal keys mean equal fields); None when the field is not worth
    keeping prepared (lazy dask data: hashing would compute it; or larger than
    ``MAX_CACHED_BYTES``)."""
    if not isinstance(ds, xr.Dataset) or "Q" not in ds.variables:
        return None
    if ds.nbytes > MAX_CACHED_BYTES or any(v.chunks is not None for v in ds.variables.values()):
        return None
    parts: list = [_attrs_key(ds.attrs)]
    for name, var in ds.variables.items():
        values = var.values
        parts.append((name, var.dims, values.shape, str(values.dtype), _attrs_key(var.attrs)))
        parts.append(_content(values))
    return tuple(parts)


def _attrs_key(attrs: dict) -> tuple:
    """Attributes by content (an array's repr elides the middle of a long one)."""
    return tuple(
        (str(k), v.shape, str(v.dtype), _content(v))
        if isinstance(v, np.ndarray)
        else (str(k), repr(v))
        for k, v in attrs.items()
    )
