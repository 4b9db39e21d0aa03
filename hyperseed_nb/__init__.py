"""hyperseed_nb: topologically-informed hyperstreamline seeding for nematic Q-tensor fields.

Importing the package registers the ``ds.hyperseed`` xarray accessor. The
rendering layer (pyvista, vtk, trame, matplotlib) is imported lazily, only when used.

The package is laid out by pipeline stage: ``field`` (container, validation,
context, eigen-analysis) -> ``topology`` (defects, domain, template) ->
``seeding`` -> ``tracing`` -> ``render`` / ``widget``, chained by ``pipeline``;
``io`` and ``sources`` bring fields in, ``evaluate`` measures the results.
"""

from __future__ import annotations

from . import accessor as _accessor  # noqa: F401  (registers ds.hyperseed)
from . import io
from .batch import process
from .errors import (
    FieldError,
    FieldTypeError,
    HyperseedError,
    HyperseedWarning,
    MissingDependencyError,
    ParameterError,
)
from .evaluate import metrics, report
from .field import (
    FieldContext,
    biaxiality_of,
    eigen,
    eigh3,
    from_arrays,
    from_components,
    from_director,
    validate_field,
    westin,
    westin_from_eigenvalues,
)
from .io import open, open_field, write_field  # noqa: A004, F401 (hs.open: not in __all__)
from .pipeline import Pipeline
from .render import figures as _figures
from .render.template_plot import plot_template as _plot_template
from .seeding import Seeds
from .sources import datasets, simulate
from .topology import Curve, Defects, DisclinationLines, Template
from .tracing import STOP_REASONS, Hyperstreamlines, StopReason, TraceSettings
from .widget import Explorer as _Explorer
from .widget import Explorer3D as _Explorer3D


def plot(ds, method: str = "topological", spacing: float | None = None, **options):
    """A static figure of a field; see :func:`hyperseed_nb.render.plot` (needs pyvista)."""
    return _figures.plot(validate_field(ds), method, spacing, **options)


def plot_comparison(
    ds,
    methods=_figures.PAPER_PANELS,
    spacing: float | None = None,
    **options,
):
    """The paper-style comparison panels; see :func:`hyperseed_nb.render.plot_comparison`."""
    return _figures.plot_comparison(validate_field(ds), tuple(methods), spacing, **options)


def plot_template(template, ds=None, **options):
    """The template over an image of the field (matplotlib); see
    :func:`hyperseed_nb.render.plot_template`."""
    return _plot_template(template, ds, **options)


def Explorer(ds, **options):  # noqa: N802 - a factory that reads like the class
    """The interactive explorer of a field; see :class:`hyperseed_nb.widget.Explorer`
    (for a 3-D field :class:`hyperseed_nb.widget.Explorer3D`)."""
    ds = validate_field(ds)
    return (_Explorer3D if "z" in ds["Q"].dims else _Explorer)(ds, **options)


__version__ = "0.1.0"

__all__ = [
    "STOP_REASONS",
    "Curve",
    "Defects",
    "DisclinationLines",
    "Explorer",
    "FieldContext",
    "FieldError",
    "FieldTypeError",
    "HyperseedError",
    "HyperseedWarning",
    "Hyperstreamlines",
    "MissingDependencyError",
    "ParameterError",
    "Pipeline",
    "Seeds",
    "StopReason",
    "Template",
    "TraceSettings",
    "__version__",
    "biaxiality_of",
    "datasets",
    "eigen",
    "eigh3",
    "from_arrays",
    "from_components",
    "from_director",
    "io",
    "metrics",
    "open_field",
    "plot",
    "plot_comparison",
    "plot_template",
    "process",
    "report",
    "simulate",
    "validate_field",
    "westin",
    "westin_from_eigenvalues",
    "write_field",
]
