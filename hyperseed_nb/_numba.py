"""Optional numba: ``njit``/``prange`` that fall back to plain Python without it, and
``pjit`` for parallel kernels that stay safe when called from several Python threads.

numba's ``workqueue`` threading layer (its fallback where neither OpenMP nor TBB is
available) aborts the whole process when two Python threads enter parallel regions at
once. Under that layer ``pjit`` kernels take one lock; under OpenMP or TBB they run
freely.
"""

from __future__ import annotations

import functools
import threading

try:  # pragma: no cover - exercised by the environment, not by a test
    import numba

    HAVE_NUMBA = True
    prange = numba.prange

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
