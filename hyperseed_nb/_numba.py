"""Optional numba: ``njit``/``prange`` that fall back to plain Python without it."""

from __future__ import annotations

try:  # pragma: no cover - exercised by the environment, not by a test
    import numba

    HAVE_NUMBA = True
    njit = numba.njit
    prange = numba.prange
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
