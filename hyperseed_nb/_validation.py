"""Small argument checks shared by the modules (messages: expected, received, fix)."""

from __future__ import annotations

import importlib
import math
from collections.abc import Iterable
from typing import Any

from .errors import MissingDependencyError, ParameterError


def check_positive(value: Any, *, name: str, allow_none: bool = False) -> float | None:
    """Return ``value`` as a float after checking it is finite and > 0."""
    if value is None and allow_none:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name} must be a positive number; got {value!r} of type {type(value).__name__}."
        ) from None
    if not math.isfinite(v) or v <= 0:
        raise ParameterError(f"{name} must be a finite number > 0; got {value!r}.")
    return v


def check_nonnegative(value: Any, *, name: str) -> float:
    """Return ``value`` as a float after checking it is finite and >= 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number >= 0; got {value!r}.") from None
    if not math.isfinite(v) or v < 0:
        raise ParameterError(f"{name} must be a finite number >= 0; got {value!r}.")
    return v


MAX_PIXELS = 8192  # per side: beyond this a render needs gigabytes


def check_window_size(value: Any, *, name: str = "window_size") -> tuple[int, int]:
    """A (width, height) of whole pixels in [16, MAX_PIXELS], or a ParameterError."""
    try:
        w, h = (int(v) for v in value)
        ok = all(float(v) == int(v) for v in value)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name} must be (width, height) in pixels; got {value!r}. Example: (800, 800)."
        ) from None
    if not ok or not (16 <= w <= MAX_PIXELS and 16 <= h <= MAX_PIXELS):
        raise ParameterError(
            f"{name} must be whole pixels between 16 and {MAX_PIXELS} per side; got {value!r}. "
            "Example: (800, 800)."
        )
    return w, h


def check_choice(value: Any, choices: Iterable[str], *, name: str) -> str:
    """Check that ``value`` is one of ``choices`` (case-sensitive) and return it."""
    choices = tuple(choices)
    if value not in choices:
        raise ParameterError(
            f"Unknown {name} {value!r}; expected one of {', '.join(map(repr, choices))}."
        )
    return value


def require(module: str, *, extra: str, purpose: str) -> Any:
    """Import an optional dependency or raise an ImportError naming the extra."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependencyError(
            f"{purpose} needs the optional package {module!r}, which is not installed "
            f"({exc}). Install it with: pip install 'hyperseed-nb[{extra}]'"
        ) from None
