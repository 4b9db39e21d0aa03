"""hyperseed_nb: topologically-informed hyperstreamline seeding for nematic Q-tensor fields.

Importing the package registers the ``ds.hyperseed`` xarray accessor. The
rendering layer (pyvista, vtk, trame) is imported lazily, only when used.
"""

from __future__ import annotations

from . import accessor as _accessor  # noqa: F401  (registers ds.hyperseed)
from . import datasets, io, metrics
from .defects import Defects
from .eigen import biaxiality_of, eigen, eigh3, westin, westin_from_eigenvalues
from .errors import (
    FieldError,
    FieldTypeError,
    HyperseedError,
    HyperseedWarning,
    MissingDependencyError,
    ParameterError,
)
from .field import from_arrays, from_components, from_director, validate_field
from .io import open, open_field, write_field  # noqa: A004, F401 (hs.open: not in __all__)
from .seeding import Seeds
from .simulate import simulate
from .template import Curve, Template
from .tracing import STOP_REASONS, Hyperstreamlines


def plot(ds, method: str = "topological", spacing: float | None = None, **options):
    """A static figure of a field; see :func:`hyperseed_nb.figures.plot` (needs pyvista)."""
    from .figures import plot as _plot

    return _plot(validate_field(ds), method, spacing, **options)


def plot_comparison(
    ds,
    methods=("glyphs", "uniform", "boundary", "topological"),
    spacing: float | None = None,
    **options,
):
    """The paper-style comparison panels; see :func:`hyperseed_nb.figures.plot_comparison`."""
    from .figures import plot_comparison as _pc

    return _pc(validate_field(ds), tuple(methods), spacing, **options)


def Explorer(ds, **options):  # noqa: N802 - a factory that reads like the class
    """The interactive explorer of a field; see :class:`hyperseed_nb.widget.Explorer`."""
    from .widget import Explorer as _Explorer

    return _Explorer(validate_field(ds), **options)


__version__ = "0.1.0"

__all__ = [
    "STOP_REASONS",
    "Curve",
    "Defects",
    "Hyperstreamlines",
    "Seeds",
    "Template",
    "Explorer",
    "plot",
    "plot_comparison",
    "FieldError",
    "FieldTypeError",
    "HyperseedError",
    "HyperseedWarning",
    "MissingDependencyError",
    "ParameterError",
    "__version__",
    "biaxiality_of",
    "datasets",
    "simulate",
    "eigen",
    "eigh3",
    "from_arrays",
    "from_components",
    "from_director",
    "io",
    "metrics",
    "open_field",
    "write_field",
    "validate_field",
    "westin",
    "westin_from_eigenvalues",
]
