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
