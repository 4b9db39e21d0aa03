"""The ``ds.hyperseed`` accessor: validates the Dataset and delegates to pure functions."""

from __future__ import annotations

from typing import Any

import xarray as xr

from . import defects as _defects
from . import eigen as _eigen
from . import field as _field
from . import seeding as _seeding
from . import template as _template
from . import tracing as _tracing


@xr.register_dataset_accessor("hyperseed")
class HyperseedAccessor:
    """Entry point to the pipeline for a Q-tensor field Dataset.

    The accessor stores nothing but the Dataset; every method validates it and
    calls the function of the same task in its module.
    """

    def __init__(self, ds: xr.Dataset) -> None:
        self._ds = ds

    # -- field ---------------------------------------------------------------
    def validate(self, *, project: bool = False, tol: float = _field.DEFAULT_TOL) -> xr.Dataset:
        """Validate the field; see :func:`hyperseed_nb.field.validate_field`."""
        return _field.validate_field(self._ds, project=project, tol=tol)

    @property
    def grid(self) -> _field.Grid:
        """The uniform grid (x, y, spacings, bounds) of the field."""
        return _field.grid_of(self.validate())

    # -- eigen ---------------------------------------------------------------
    def eigen(self) -> xr.Dataset:
        """Eigenvalues (decreasing) and eigenvectors n, m, l of D = Q + I/3, S, biaxiality."""
        return _eigen.eigen(self.validate())

    def westin(self) -> xr.Dataset:
        """Westin metrics c_l, c_p, c_s of D."""
        return _eigen.westin(self.validate())

    # -- topology --------------------------------------------------------------
    def defects(self, **options: Any):
        """Detect defects; see :func:`hyperseed_nb.defects.defects`."""
        return _defects.defects(self.validate(), **options)

    def template(
        self,
        defects: Any = None,
        *,
        vertex_radius: float | None = None,
        include_boundary: bool = False,
        **defect_options: Any,
    ):
        """The topological template; see :func:`hyperseed_nb.template.template`."""
        return _template.template(
            self.validate(),
            defects,
            vertex_radius=vertex_radius,
            include_boundary=include_boundary,
            **defect_options,
        )

    def seeds(
        self,
        spacing: float,
        *,
        method: str = "topological",
        vertex_radius: float | None = None,
        edge_ratio: float = 2.0,
        rng: Any = None,
        defects: Any = None,
        include_boundary: bool = False,
        **defect_options: Any,
    ):
        """Seed points; see :func:`hyperseed_nb.seeding.seeds`."""
        return _seeding.seeds(
            self.validate(),
            spacing,
            method=method,
            vertex_radius=vertex_radius,
            edge_ratio=edge_ratio,
            rng=rng,
            defects=defects,
            include_boundary=include_boundary,
            **defect_options,
        )

    # -- lines -------------------------------------------------------------------
    def hyperstreamlines(
        self,
        seeds: Any = None,
        *,
        spacing: float | None = None,
        method: str = "topological",
        step: float = 0.5,
        max_length: float | None = None,
        **options: Any,
    ):
        """Orientation-aware hyperstreamlines; see
        :func:`hyperseed_nb.tracing.hyperstreamlines`."""
        return _tracing.hyperstreamlines(
            self.validate(),
            seeds,
            spacing=spacing,
            method=method,
            step=step,
            max_length=max_length,
            **options,
        )

    def metrics(
        self, lines: Any = None, *, spacing: float, method: str = "topological", **options: Any
    ) -> dict[str, float]:
        """Placement measures (coverage, clutter, ...) of ``lines`` at the target
        spacing, tracing ``method``'s lines first when none are given; see
        :func:`hyperseed_nb.metrics.placement_metrics`. One snapshot only."""
        from . import metrics as _metrics

        ds = self.validate()
        _field.check_time_dims(ds["Q"], "metrics()")
        if "t" in ds["Q"].dims:
            raise _field.FieldError(
                f"metrics() measures one snapshot; this field has {ds.sizes['t']} (dim 't'). "
                "Select one: ds.isel(t=-1).hyperseed.metrics(...)."
            )
        if lines is None:
            lines = self.hyperstreamlines(spacing=spacing, method=method, **options)
        return _metrics.placement_metrics(lines, ds, spacing)

    # -- pictures ----------------------------------------------------------------
    def plot(self, method: str = "topological", spacing: float | None = None, **options: Any):
        """A static figure (offscreen screenshot); see :func:`hyperseed_nb.figures.plot`."""
        from .figures import plot

        return plot(self.validate(), method, spacing, **options)

    def plot_comparison(
        self,
        methods: Any = ("glyphs", "uniform", "boundary", "topological"),
        spacing: float | None = None,
        **options: Any,
    ):
        """The paper-style panel figure; see :func:`hyperseed_nb.figures.plot_comparison`."""
        from .figures import plot_comparison

        return plot_comparison(self.validate(), tuple(methods), spacing, **options)

    def explore(self, **options: Any):
        """The interactive explorer widget; see :class:`hyperseed_nb.widget.Explorer`."""
        from .widget import explore

        return explore(self.validate(), **options)

    def summary(self) -> dict[str, Any]:
        """A dict of headline numbers of the field (grid, l_n, means of S and Westin metrics)."""
        ds = self.validate()
        mask = _field.domain_mask(ds)
        e = _eigen.eigen(ds)
        w = _eigen.westin(ds)
        sel = xr.DataArray(mask, dims=("y", "x"))
        g = _field.grid_of(ds)
        return {
            "shape": dict(ds["Q"].sizes),
            "dx": g.dx,
            "dy": g.dy,
            "l_n": ds.attrs.get("l_n"),
            "S_mean": float(e["S"].where(sel).mean()),
            "c_l_mean": float(w["c_l"].where(sel).mean()),
            "c_p_max": float(w["c_p"].where(sel).max()),
            "c_s_mean": float(w["c_s"].where(sel).mean()),
        }
