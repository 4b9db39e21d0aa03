"""Measures that run the stages first: the placement measures of lines on a field, and the
report's table of every method (:mod:`hyperseed_nb.evaluate` only measures and formats)."""

from __future__ import annotations

from typing import Any

import xarray as xr

from ..errors import ParameterError
from ..evaluate.report import REPORT_METHODS, VARIANTS
from ..seeding import default_fill
from ..seeding.placement import Placement
from . import stages_of


def placement_metrics(lines: Any, ds: xr.Dataset, *, defects: Any = None) -> dict[str, float]:
    """The measures of :data:`~hyperseed_nb.evaluate.metrics.METRICS` for lines traced on a
    field snapshot, at the spacing the lines were placed at (``lines.settings``).

    Parameters
    ----------
    lines : Hyperstreamlines
        The lines to measure.
    ds : xarray.Dataset
        The field (one snapshot) the lines were traced on.
    defects : Defects, optional
        Default: detected on ``ds``.
    """
    stages = stages_of(ds, what="placement_metrics()")
    if stages.n_times != 1:
        raise ParameterError(
            f"placement_metrics measures one snapshot; the field has {stages.n_times}. "
            "Select one: ds.isel(t=k)."
        )
    if defects is not None:
        stages = stages.with_defects(defects)
    return stages.metrics(0, lines)


def compare_methods(
    ds: xr.Dataset,
    *,
    spacing: float | None = None,
    methods: tuple[str, ...] = REPORT_METHODS,
    time: int = -1,
    rng: Any = 0,
) -> list[dict[str, Any]]:
    """One row of measures per method on one snapshot of a 2-D field.

    Parameters
    ----------
    ds : xarray.Dataset
        The field.
    spacing : float, optional
        l_s (default 2 l_n, as in the figures).
    methods : tuple of str
        Labels of :data:`~hyperseed_nb.evaluate.report.VARIANTS` ("uniform", "boundary",
        "topological (paper)", "topological + fill", "evenly", "random"), or method names
        (with their default fill).
    time : int
        Snapshot index.
    rng : int, Generator or None
        For the random methods; an integer makes the report reproducible, and lets it
        reuse the lines of a figure of the same field.

    Returns
    -------
    list of dict
        ``{"method", "spacing", "seconds", **metrics}``; ``mean_spacing`` is in units of
        l_s, ``seconds`` the time the lines took (defects and templates once per field).
    """
    stages = stages_of(ds, what="compare_methods()")
    k = stages.index_of(time)
    rows = []
    for m in methods:
        method, fill = VARIANTS.get(m, (m, default_fill(m)))
        frame = stages.frame(k, Placement(method=method, spacing=spacing, fill=fill, rng=rng))
        row = stages.metrics(k, frame.lines)
        ls = frame.lines.settings.spacing
        row["mean_spacing"] = row["mean_spacing"] / ls
        rows.append({"method": m, "spacing": ls, "seconds": frame.cost, **row})
    return rows
