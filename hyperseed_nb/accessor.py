"""The ``ds.hyperseed`` accessor: validates the Dataset and delegates to the pipeline."""

from __future__ import annotations

import copy
import dataclasses
import difflib
from typing import Any

import numpy as np
import xarray as xr

from .errors import FieldError, ParameterError
from .evaluate.metrics import measure, placement_metrics
from .evaluate.metrics3d import measure3d
from .evaluate.track import track_defects
from .field.context import FieldContext
from .field.eigen import eigen as _eigen_of
from .field.eigen import westin as _westin_of
from .field.fingerprint import fingerprint
from .field.slicing import plane
from .field.validation import DEFAULT_TOL, validate_field
from .pipeline import Pipeline
from .render.figures import PAPER_PANELS, plot, plot_comparison
from .seeding import METHODS, Seeds, SeedSettings, default_fill
from .seeding.region3d import Region
from .topology import DefectSettings, LineSettings
from .tracing import TraceSettings
from .widget import explore

_SEED_OPTIONS = ("vertex_radius", "edge_ratio", "rng", "include_boundary", "force")
_DEFECT_OPTIONS = tuple(f.name for f in dataclasses.fields(DefectSettings))
_LINE_OPTIONS = tuple(f.name for f in dataclasses.fields(LineSettings))
_3D_OPTIONS = ("vertex_radius", "edge_ratio", "region", "near")


def check_keywords(options: dict, valid: tuple[str, ...] | list[str], where: str) -> None:
    """A TypeError naming an unknown keyword and the closest valid one."""
    for key in options:
        if key not in valid:
            close = difflib.get_close_matches(key, valid, n=1)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            raise TypeError(
                f"{where} got an unexpected keyword {key!r}.{hint} Valid: {', '.join(valid)}."
            )


def _seed_input(seeds: Any) -> Any:
    """Seeds as given: a list of (x, y) pairs or (x, y, z) triples is one array of points,
    not one entry per snapshot (those are lists of Seeds or of (N, 2) or (N, 3) arrays)."""
    if (
        isinstance(seeds, (list, tuple))
        and seeds
        and all(not isinstance(s, Seeds) and np.ndim(s) == 1 for s in seeds)
        and len({np.size(s) for s in seeds}) == 1
        and np.size(seeds[0]) in (2, 3)
    ):
        return np.asarray(seeds, dtype=float)
    if isinstance(seeds, tuple):
        return list(seeds)
    return seeds


@xr.register_dataset_accessor("hyperseed")
class HyperseedAccessor:
    """Entry point to the pipeline for a Q-tensor field Dataset.

    The accessor holds the Dataset and, for a 2-D snapshot in memory, the last
    prepared pipeline (validated field, defects, tracer arrays) with the field's
    :func:`~hyperseed_nb.field.fingerprint.fingerprint`: later calls on the same,
    unchanged field skip that work. Every method calls the orchestrator
    (:class:`~hyperseed_nb.pipeline.Pipeline`) or a stage.
    """

    def __init__(self, ds: xr.Dataset) -> None:
        self._ds = ds
        self._prepared: tuple | None = None  # (settings, fingerprint, pipeline)

    def _pipeline(
        self,
        what: str,
        defect_options: dict | None = None,
        *,
        fresh: bool = False,
        allow_3d: bool = False,
    ) -> Pipeline:
        """The field's pipeline for these detector options: the prepared one while the
        field is unchanged, else a new one (always new when ``fresh``: the caller hands
        it defects of its own). Only 2-D snapshots are kept prepared."""
        check_keywords(defect_options or {}, _DEFECT_OPTIONS, what)
        settings = DefectSettings(**(defect_options or {}))
        key = None if fresh else fingerprint(self._ds)
        hit = self._prepared
        if key is not None and hit is not None and hit[0] == settings and hit[1] == key:
            return hit[2]
        p = Pipeline(self._ds, defect_settings=settings, what=what, allow_3d=allow_3d)
        if key is not None:
            self._prepared = (settings, key, p)
        return p

    # -- field ---------------------------------------------------------------
    def validate(self, *, project: bool = False, tol: float = DEFAULT_TOL) -> xr.Dataset:
        """Validate the field; see :func:`hyperseed_nb.field.validate_field`."""
        return validate_field(self._ds, project=project, tol=tol)

    @property
    def context(self) -> FieldContext:
        """The field's grid, mask, periodicity and l_n, resolved once."""
        return FieldContext.from_dataset(self.validate(), allow_3d=True)

    @property
    def grid(self) -> FieldContext:
        """The same as :attr:`context` (x, y, dx, dy, h, bounds, ...)."""
        return self.context

    # -- eigen ---------------------------------------------------------------
    def eigen(self) -> xr.Dataset:
        """Eigenvalues (decreasing) and eigenvectors n, m, l of D = Q + I/3, S, biaxiality."""
        return _eigen_of(self.validate())

    def westin(self) -> xr.Dataset:
        """Westin metrics c_l, c_p, c_s of D."""
        return _westin_of(self.validate())

    # -- topology --------------------------------------------------------------
    def defects(self, **options: Any):
        """Detect defects: one :class:`~hyperseed_nb.topology.Defects` per snapshot, or
        for a 3-D field one :class:`~hyperseed_nb.topology.DisclinationLines`.

        2-D options: ``threshold`` (cores where c_l < threshold x its median, default
        0.5), ``loop_cells`` (distance of the winding loop, 2.5), ``min_strength`` (0).
        3-D options: ``threshold`` (a line's points have c_l below threshold x the bulk,
        0.8), ``min_loop`` (shortest loop kept, in cells, 6), ``smooth`` (window, 7).
        """
        p = self._detector("defects()", options)
        return p.each(lambda k: copy.deepcopy(p.defects(k)))  # the caller's own

    def _detector(self, what: str, options: dict) -> Pipeline:
        """A pipeline whose detector takes ``options`` (2-D or 3-D ones, checked)."""
        if self._is_3d():
            check_keywords(options, _LINE_OPTIONS, f"{what} of a 3-D field")
            return Pipeline(
                self.validate(), what=what, allow_3d=True, line_settings=LineSettings(**options)
            )
        return self._pipeline(what, options)

    def _is_3d(self) -> bool:
        """Whether Q has a z dim (without validating: the stages validate)."""
        q = self._ds.variables.get("Q") if isinstance(self._ds, xr.Dataset) else None
        return q is not None and "z" in q.dims

    def track(self, *, max_distance: float | None = None, **options: Any):
        """Defects through time: :class:`~hyperseed_nb.evaluate.track.Tracks` (trajectories,
        events, the coarsening law) of a field with a ``t`` dim.

        ``max_distance``: the farthest a defect moves between snapshots (default the
        larger of 5 l_n and half the median distance between neighbouring defects).
        Other options go to the detector (as in :meth:`defects`).
        """
        ds = self.validate()
        if "t" not in ds["Q"].dims or ds.sizes["t"] < 2:
            raise FieldError(
                "track() links defects across snapshots; this field has none or one (no 't' "
                "dim of length >= 2). Give a time series, e.g. hs.datasets.many_defect_square()."
            )
        p = self._detector("track()", options)
        return track_defects(p.each(p.defects), p.ctx, max_distance)

    def slice(
        self, *, x: float | None = None, y: float | None = None, z: float | None = None
    ) -> xr.Dataset:
        """The 2-D field of one plane of a 3-D field (the nearest grid plane), for the
        whole 2-D pipeline; see :func:`hyperseed_nb.field.plane`."""
        return plane(self.validate(), x=x, y=y, z=z)

    def template(
        self,
        defects: Any = None,
        *,
        vertex_radius: float | None = None,
        include_boundary: bool = False,
        **defect_options: Any,
    ):
        """The topological template (circles of radius ``vertex_radius``, default
        2.5 l_n, Delaunay edges, and the boundary without defects)."""
        p = self._pipeline("template()", defect_options, fresh=defects is not None)
        if defects is not None:
            p.use_defects(defects)
        return p.each(lambda k: copy.deepcopy(p.template(k, vertex_radius, include_boundary)))

    def seeds(
        self,
        spacing: float,
        *,
        method: str = "topological",
        defects: Any = None,
        **options: Any,
    ):
        """Seed points at target spacing ``spacing`` (l_s) by ``method``
        (:data:`~hyperseed_nb.seeding.METHODS`); options: vertex_radius, edge_ratio,
        rng, include_boundary, and the detector's options."""
        seed_kw = {k: options.pop(k) for k in _SEED_OPTIONS if k in options}
        p = self._pipeline("seeds()", options, fresh=defects is not None)
        settings = SeedSettings(spacing, **seed_kw)
        if METHODS.get(method) is not None and METHODS[method].traces:
            raise ParameterError(
                f"method {method!r} places whole lines; use hyperstreamlines(spacing=..., "
                f"method={method!r}) instead of seeds()."
            )
        if defects is not None:
            p.use_defects(defects)
        return p.each(lambda k: p.seeds(k, method, settings))

    # -- lines -------------------------------------------------------------------
    def hyperstreamlines(
        self,
        seeds: Any = None,
        *,
        spacing: float | None = None,
        method: str = "topological",
        fill: bool | None = None,
        stop_at_defects: bool = True,
        on_outside: str = "warn",
        defects: Any = None,
        **options: Any,
    ):
        """Orientation-aware hyperstreamlines, one result per snapshot.

        Parameters
        ----------
        seeds : Seeds, (N, 2) array, or a list of them (one per snapshot), optional
            Trace from these; or give ``spacing`` and the lines are placed by ``method``.
            A 3-D field takes (N, 3) points (x, y, z): independent lines through each.
        spacing : float, optional
            l_s for the placement.
        method : str
            A name of :data:`~hyperseed_nb.seeding.METHODS` ("topological", "uniform",
            "boundary", "random", "evenly").
        fill : bool, optional
            Trace the method's seeds with lines kept l_s/2 apart, then fill the gaps at
            spacing l_s (:mod:`hyperseed_nb.seeding.fill`). Default: True for
            "topological" (the topology-first, evenly filled picture), False for the
            baselines; ``fill=False`` with "topological" is the paper's method exactly.
        stop_at_defects : bool
            Lines stop in the defect cores (radius max(core radius, l_n)).
        on_outside : {"warn", "raise"}
            Given seeds outside the domain: skipped with a warning naming them, or an error.
        defects : Defects or list, optional
            Use these instead of detecting them.
        **options
            Trace settings (step, max_length, max_steps, integrator, cl_stop, max_angle,
            see :class:`~hyperseed_nb.tracing.TraceSettings`), seed settings
            (vertex_radius, edge_ratio, rng, include_boundary) and the detector's options.
        """
        if self._is_3d():
            return self._lines3d(
                seeds, spacing, method, fill, options, stop_at_defects, on_outside
            )[1]
        return self._lines(
            seeds, spacing, method, fill, stop_at_defects, on_outside, defects, options
        )[1]

    def _lines3d(
        self, seeds, spacing, method, fill, options, stop_at_defects=True, on_outside="warn"
    ):
        """(pipeline, lines) of a 3-D field: the 3-D template and fill in a region, or
        independent lines through the seeds given."""
        if on_outside not in ("warn", "raise"):
            raise ParameterError(f"on_outside must be 'warn' or 'raise'; got {on_outside!r}.")
        trace_kw = {k: options.pop(k) for k in TraceSettings.fields() if k in options}
        placed = {k: options[k] for k in _3D_OPTIONS if options.get(k) is not None}
        seed_kw = {k: options.pop(k) for k in ("vertex_radius", "edge_ratio") if k in options}
        region = Region.of(options.pop("region", None), distance=options.pop("near", None))
        check_keywords(options, (*TraceSettings.fields(), *_3D_OPTIONS), "hyperstreamlines()")
        if seeds is not None:
            if fill:
                raise ParameterError(
                    "fill=True places lines from the template (spacing=...); explicit seeds "
                    "are traced as they are."
                )
            if placed:
                raise TypeError(
                    f"{sorted(placed)} only apply when the lines are placed (spacing=...); "
                    "explicit seeds were given."
                )
            trace = TraceSettings(**trace_kw)
            p = Pipeline(self.validate(), what="hyperstreamlines()", allow_3d=True)
            get = p.per_snapshot(_seed_input(seeds), "seeds")
            return p, p.each(
                lambda k: p.trace_seeds3d(
                    k, get(k), trace, stop_at_defects=stop_at_defects, on_outside=on_outside
                )
            )
        if method != "topological":
            raise ParameterError(f"3-D fields use method 'topological'; got {method!r}.")
        p = Pipeline(self.validate(), what="hyperstreamlines()", allow_3d=True)
        settings = SeedSettings(p.ctx.default_spacing if spacing is None else spacing, **seed_kw)
        trace = TraceSettings(**trace_kw)
        keep = True if fill is None else bool(fill)
        return p, p.each(lambda k: p.lines3d(k, settings, region, trace, fill=keep)[1])

    def _lines(self, seeds, spacing, method, fill, stop_at_defects, on_outside, defects, options):
        """(pipeline, lines) of :meth:`hyperstreamlines`."""
        if on_outside not in ("warn", "raise"):
            raise ParameterError(f"on_outside must be 'warn' or 'raise'; got {on_outside!r}.")
        trace_kw = {k: options.pop(k) for k in TraceSettings.fields() if k in options}
        seed_kw = {k: options.pop(k) for k in _SEED_OPTIONS if k in options}
        check_keywords(
            options,
            (*TraceSettings.fields(), *_SEED_OPTIONS, *_DEFECT_OPTIONS),
            "hyperstreamlines()",
        )
        trace = TraceSettings(**trace_kw)
        p = self._pipeline("hyperstreamlines()", options, fresh=defects is not None)
        if defects is not None:
            p.use_defects(defects)
        if seeds is None and spacing is None:
            raise ParameterError("Give seeds (a Seeds result or an (N, 2) array) or spacing=l_s.")
        if seeds is None:
            settings = SeedSettings(spacing, **seed_kw)
            fill = default_fill(method) if fill is None else bool(fill)
            return p, p.each(
                lambda k: p.lines(
                    k, method, settings, trace, fill=fill, stop_at_defects=stop_at_defects
                )[1]
            )
        if fill:
            raise ParameterError(
                "fill=True places lines from the method's seeds (spacing=...); explicit seeds "
                "are traced as they are."
            )
        if seed_kw:
            raise TypeError(
                f"{sorted(seed_kw)} only apply when the seeds are placed (spacing=...); "
                "explicit seeds were given."
            )
        get = p.per_snapshot(_seed_input(seeds), "seeds")
        return p, p.each(
            lambda k: p.trace_seeds(
                k, get(k), trace, stop_at_defects=stop_at_defects, on_outside=on_outside
            )
        )

    def metrics(
        self, lines: Any = None, *, spacing: float, method: str = "topological", **options: Any
    ) -> dict[str, float]:
        """Placement measures (coverage, clutter, ...) of ``lines`` at the target
        spacing, tracing ``method``'s lines first when none are given; see
        :func:`hyperseed_nb.evaluate.metrics.placement_metrics`. One snapshot only."""
        ds = self.validate()
        if "t" in ds["Q"].dims:
            raise FieldError(
                f"metrics() measures one snapshot; this field has {ds.sizes['t']} (dim 't'). "
                "Select one: ds.isel(t=-1).hyperseed.metrics(...)."
            )
        if "z" in ds["Q"].dims:  # 3-D: the measures over the region (default near-lines)
            region = Region.of(options.get("region"), distance=options.get("near"))
            if lines is None:
                p, lines = self._lines3d(None, spacing, method, options.pop("fill", None), options)
            else:
                check_keywords(options, _3D_OPTIONS, "metrics() of a 3-D field")
                p = Pipeline(ds, what="metrics()", allow_3d=True)
            return measure3d(lines, p, 0, spacing, region)
        if lines is not None:
            return placement_metrics(lines, ds, spacing)
        fill, defects = options.pop("fill", None), options.pop("defects", None)
        stop = options.pop("stop_at_defects", True)
        p, lines = self._lines(None, spacing, method, fill, stop, "warn", defects, options)
        return measure(lines, p, 0, spacing)  # (one pipeline: defects detected once)

    # -- pictures ----------------------------------------------------------------
    def plot(self, method: str = "topological", spacing: float | None = None, **options: Any):
        """A static figure (offscreen screenshot); see :func:`hyperseed_nb.render.plot`."""
        return plot(self.validate(), method, spacing, **options)

    def plot_comparison(
        self,
        methods: Any = PAPER_PANELS,
        spacing: float | None = None,
        **options: Any,
    ):
        """The paper-style panel figure; see :func:`hyperseed_nb.render.plot_comparison`."""
        return plot_comparison(self.validate(), tuple(methods), spacing, **options)

    def explore(self, **options: Any):
        """The interactive explorer widget; see :class:`hyperseed_nb.widget.Explorer`."""
        return explore(self.validate(), **options)

    def summary(self) -> dict[str, Any]:
        """A dict of headline numbers of the field (grid, l_n, means of S and Westin metrics)."""
        ds = self.validate()
        ctx = FieldContext.from_dataset(ds, "summary()", allow_3d=True)
        e = _eigen_of(ds)
        w = _westin_of(ds)
        sel = xr.DataArray(ctx.inside, dims=("z", "y", "x")[3 - ctx.ndim :])
        return {
            "shape": dict(ds["Q"].sizes),
            "dx": ctx.dx,
            "dy": ctx.dy,
            **({"dz": ctx.dz} if ctx.ndim == 3 else {}),
            "l_n": ctx.l_n if ctx.l_n_given else None,
            "S_mean": float(e["S"].where(sel).mean()),
            "c_l_mean": float(w["c_l"].where(sel).mean()),
            "c_p_max": float(w["c_p"].where(sel).max()),
            "c_s_mean": float(w["c_s"].where(sel).mean()),
        }


__all__ = ["HyperseedAccessor", "check_keywords"]
