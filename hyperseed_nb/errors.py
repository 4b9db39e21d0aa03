"""Exception and warning classes of hyperseed_nb.

Every error subclasses both :class:`HyperseedError` and a built-in exception,
so ``except ValueError`` keeps working for users who do not know this package.
"""

from __future__ import annotations


class HyperseedError(Exception):
    """Base class of every error raised by hyperseed_nb."""


class FieldError(HyperseedError, ValueError):
    """The Q-tensor field (its shape, dims, coordinates, values or mask) is invalid."""


class FieldTypeError(HyperseedError, TypeError):
    """An argument has the wrong type (for instance a DataArray where a Dataset is expected)."""


class ParameterError(HyperseedError, ValueError):
    """A numerical or string parameter is out of its valid range."""


class MissingDependencyError(HyperseedError, ImportError):
    """An optional dependency (pyvista, trame, ...) is needed but not installed."""


class HyperseedWarning(UserWarning):
    """Warnings emitted by hyperseed_nb (tests turn them into errors)."""
