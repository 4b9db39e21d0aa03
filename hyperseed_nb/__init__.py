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
from .pipeline import Pipeline, forget, placement_metrics, stages_of
from .render import Figure, View
from .render.template_plot import plot_template as _plot_template
from .seeding import Seeds
from .seeding.placement import Placement
from .sources import datasets, from_image, from_particles, from_polscope, simulate
from .topology import Curve, Defects, DisclinationLines, Template
from .tracing import STOP_REASONS, Hyperstreamlines, StopReason, TraceSettings


def plot(obj, method: str | None = None, spacing: float | None = None, **options) -> Figure:
    """A :class:`Figure` of a field (``xarray.Dataset``) or of results a user holds
    (Hyperstreamlines, Defects, DisclinationLines, Template, Seeds, or a list of them,
    overlaid). A notebook cell shows it; ``.save(path)`` writes .png, .svg/.pdf (vector,
    2-D) or .html. Options: those of :meth:`HyperseedAccessor.plot` for a field (time,
    window_size, background, and :class:`View` fields); for results, :class:`View` fields
    with window_size and background. Needs pyvista."""
    import xarray as _xr

    if isinstance(obj, _xr.Dataset):
        return obj.hyperseed.plot(method, spacing, **options)
    options.update({k: v for k, v in (("method", method), ("spacing", spacing)) if v is not None})
    from .render.plots import results_figure

    size = options.pop("window_size", (800, 800))
    background = options.pop("background", "white")
    filename = options.pop("filename", None)
    fig = results_figure(obj, View.of(**options), window_size=size, background=background)
    if filename is not None:
        fig.save(filename)
    return fig


def plot_comparison(ds, methods=None, **options) -> Figure:
    """The paper-style comparison panels of a field; see
    :meth:`HyperseedAccessor.plot_comparison`."""
    from .render.plots import PAPER_PANELS

    return ds.hyperseed.plot_comparison(PAPER_PANELS if methods is None else methods, **options)


def plot_template(template, ds=None, **options):
    """The template over an image of the field (matplotlib); see
    :func:`hyperseed_nb.render.plot_template`."""
    return _plot_template(template, ds, **options)


def Explorer(ds, **options):  # noqa: N802 - a factory that reads like the class
    """The interactive explorer of a field; see :class:`hyperseed_nb.widget.Explorer`."""
    from .widget import explorer_of

    return explorer_of(ds, **options)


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
    "Placement",
    "View",
    "Figure",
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
    "from_image",
    "from_particles",
    "from_polscope",
    "forget",
    "io",
    "metrics",
    "open_field",
    "plot",
    "plot_comparison",
    "placement_metrics",
    "plot_template",
    "stages_of",
    "process",
    "report",
    "simulate",
    "validate_field",
    "westin",
    "westin_from_eigenvalues",
    "write_field",
]
