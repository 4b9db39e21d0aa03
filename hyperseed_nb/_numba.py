"""Optional numba: ``njit``/``prange`` that fall back to plain Python without it, and
``pjit`` for parallel kernels that stay safe when called from several Python threads.

numba's ``workqueue`` threading layer (its fallback where neither OpenMP nor TBB is
available) aborts the whole process when two Python threads enter parallel regions at
once. Under that layer ``pjit`` kernels take one lock; under OpenMP or TBB they run
freely.

numba's on-disk cache (``cache=True``) is keyed by each function's own file: a kernel
that inlines a helper from another module keeps its old machine code when only that
module changes (measured: a changed voxel hash left the placement kernel on the old
one). So the package's kernels are cached under a digest of the whole package's source,
``<cache>/numba/<digest>`` (the datasets' cache root), unless ``NUMBA_CACHE_DIR`` is set.
"""

from __future__ import annotations

import functools
import hashlib
import os
import threading
from pathlib import Path


def _code_cache_dir() -> str | None:
    """``<cache root>/numba/<digest of every .py file of the package>``, or None when the
    user chose a numba cache directory."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    pkg = Path(__file__).parent
    h = hashlib.sha256()
    for f in sorted(pkg.rglob("*.py")):
        h.update(str(f.relative_to(pkg)).encode())
        h.update(f.read_bytes())
    root = os.environ.get("HYPERSEED_NB_CACHE") or Path.home() / ".cache" / "hyperseed_nb"
    return str(Path(root) / "numba" / h.hexdigest()[:12])


try:  # pragma: no cover - exercised by the environment, not by a test
    import numba

    HAVE_NUMBA = True
    prange = numba.prange
    _dir = _code_cache_dir()
    if _dir is not None:  # read by numba when each kernel below is decorated
        numba.config.CACHE_DIR = _dir

    def njit(*args, **kwargs):
        """``numba.njit`` with ``nogil=True``: the kernels hold no Python objects, so dask's
        threaded workers (and any caller's threads) run them side by side."""
        kwargs.setdefault("nogil", True)
        if len(args) == 1 and callable(args[0]):
            return numba.njit(**kwargs)(args[0])
        return numba.njit(*args, **kwargs)
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False

    def njit(*args, **kwargs):  # type: ignore[no-redef]
        """No-op stand-in for numba.njit."""
        if len(args) == 1 and callable(args[0]) and not kwargs:
            return args[0]

        def deco(f):
            return f

        return deco

    prange = range  # type: ignore[assignment]

_LOCK = threading.RLock()
_SERIAL: bool | None = None  # decided once a parallel region has run


def _must_serialise() -> bool:
    global _SERIAL
    if _SERIAL is None:
        try:
            _SERIAL = numba.threading_layer() == "workqueue"
        except ValueError:  # no parallel region has run yet: run this one under the lock
            return True
    return _SERIAL


class _Serialised:
    """A parallel numba kernel that holds a process-wide lock under ``workqueue``."""

    def __init__(self, dispatcher) -> None:
        self.dispatcher = dispatcher
        functools.update_wrapper(self, dispatcher.py_func)

    def __call__(self, *args):
        if _must_serialise():
            with _LOCK:
                return self.dispatcher(*args)
        return self.dispatcher(*args)


def pjit(**options):
    """``numba.njit(parallel=True, **options)``, safe to call from several threads."""

    def deco(fn):
        if not HAVE_NUMBA:  # pragma: no cover
            return fn
        return _Serialised(numba.njit(parallel=True, nogil=True, **options)(fn))

    return deco
