"""The stages of a 2-D field: point defects, the template of circles and edges, seeds on
it (or a baseline's), lines traced in the plane."""

from __future__ import annotations

import time as _time
from dataclasses import replace
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..field.context import seeds_inside, snapshot
from ..field.interpolate import TensorInterpolator
from ..render.view import view_methods
from ..seeding import get_method, seed_points
from ..seeding.fill import place_separated
from ..seeding.placement import Placement
from ..seeding.region3d import Region
from ..seeding.result import Seeds
from ..topology import Defects, DefectSettings, Domain, build_template, find_defects
from ..tracing import Hyperstreamlines, TraceField, trace_arrays
from .base import Frame, Stages
from .batches import longest_line, traced_in_batches


class PlanarStages(Stages):
    """The stages of a 2-D field (every snapshot); see :class:`~hyperseed_nb.pipeline.Stages`."""

    kind = "plane"
    detector_settings = DefectSettings
    label = "2-D"

    def __init__(self, ds, ctx, detect) -> None:
        super().__init__(ds, ctx, detect)
        self.domain = Domain.from_context(ctx)
        self._field: dict[int, TraceField] = {}
        self._interp: dict[int, TensorInterpolator] = {}
        self._template: dict[tuple, Any] = {}

    # ------------------------------------------------------------ cached arrays
    def trace_field(self, k: int) -> TraceField:
        """The tracer's arrays of snapshot k."""
        k = self.index_of(k)
        if k not in self._field:
            self._field[k] = TraceField.from_context(snapshot(self.ds, k), self.ctx)
        return self._field[k]

    def interp(self, k: int) -> TensorInterpolator:
        """The smooth (cubic) interpolation of snapshot k."""
        k = self.index_of(k)
        if k not in self._interp:
            ctx = self.ctx
            self._interp[k] = TensorInterpolator(snapshot(self.ds, k), ctx.x, ctx.y, ctx.mask)
        return self._interp[k]

    # ------------------------------------------------------------ defects
    def _detect(self, k: int) -> Defects:
        return find_defects(snapshot(self.ds, k), self.ctx, self.detect, time=self.times[k])

    def _given_defects(self, d: Any) -> Defects:
        if isinstance(d, Defects):
            return d
        try:
            pos, ch = d
        except (TypeError, ValueError):
            raise ParameterError(
                "defects of a 2-D field are a Defects result or a (positions (k, 2), charges "
                f"(k,)) pair; got {type(d).__name__}."
            ) from None
        return Defects(pos, ch)

    def cores(self, k: int) -> np.ndarray | None:
        """(K, 3) disks (x, y, radius) of the defect cores of snapshot k, radius
        max(core radius, l_n): where lines stop and where metrics count intrusions."""
        d = self.defects(k)
        if not len(d):
            return None
        r = np.maximum(np.nan_to_num(d.core_radius), self.ctx.min_core_radius)
        return np.column_stack([d.positions, r])

    # ------------------------------------------------------------ template and seeds
    @property
    def view_methods(self) -> tuple[str, ...]:  # (the registry's methods, and glyphs)
        return view_methods()

    @property
    def view_refused(self) -> tuple[str, ...]:
        from ..render.view import VOLUME_ONLY

        return VOLUME_ONLY

    def check(self, placement: Placement) -> Placement:
        if placement.region != Region():
            raise ParameterError(
                "region= and near= choose where 3-D lines go; this field is 2-D, and its "
                "lines fill the domain. Drop them, or take a window with ds.sel(x=..., y=...)."
            )
        return placement

    def _filled(self, p: Placement) -> Placement:
        """The fill also seeds from the domain boundary (a periodic field has none)."""
        filled = p.fill and not get_method(p.method).traces
        return replace(p, include_boundary=True) if filled and not self.ctx.periodic else p

    def _cached_template(self, k: int, p: Placement):
        key = (k, p.vertex_radius, bool(p.include_boundary))
        if key not in self._template:
            self._template[key] = build_template(
                self.defects(k), self.domain, vertex_radius=p.vertex_radius,
                include_boundary=p.include_boundary,
            )  # fmt: skip
        return self._template[key]

    def template(self, k: int, placement: Placement | None = None):
        """The template of snapshot k (circle radius r_v, default 2.5 l_n)."""
        p = self.placement(placement)
        return self.stamped(self._cached_template(self.index_of(k), p), p)

    def seeds(self, k: int, placement: Placement | None = None) -> Seeds:
        """The seeds of a seed-point method for snapshot k."""
        p = self.placement(placement)
        if get_method(p.method).traces:
            raise ParameterError(
                f"method {p.method!r} places whole lines; use hyperstreamlines(spacing=..., "
                f"method={p.method!r}) instead of seeds()."
            )
        return self._seeds(self.index_of(k), p)

    def _seeds(self, k: int, p: Placement) -> Seeds:
        tpl = self._cached_template(k, p) if get_method(p.method).needs_template else None
        s = seed_points(
            p.method, self.domain, p.seed_settings(), self.interp(k), template=tpl,
            time=self.times[k],
        )  # fmt: skip
        return self.stamped(s, p)

    # ------------------------------------------------------------ lines
    def _frame(self, k: int, p: Placement) -> Frame:
        t: dict[str, float] = {}
        t0 = _time.perf_counter()
        d = self.defects(k)
        p = self._filled(p)
        tpl = self.stamped(self._cached_template(k, p), p)
        t["defects+template"] = _time.perf_counter() - t0
        t0 = _time.perf_counter()
        m = get_method(p.method)
        cores = self.cores(k) if p.stop_at_defects else None
        seeds = None
        if m.traces:
            lines = m.place(
                self.trace_field(k), p.spacing, settings=p.trace, cores=cores, time=self.times[k]
            )
            t["seeds"] = 0.0
        elif p.fill:
            seeds = self._seeds(k, p)
            t["seeds"] = 0.0
            lines = place_separated(
                self.trace_field(k), p.spacing, seeds=seeds, settings=p.trace, cores=cores,
                time=self.times[k], converge_radius=p.vertex_radius + 0.5 * p.spacing,
            )  # fmt: skip
        else:
            seeds = self._seeds(k, p)
            t["seeds"] = _time.perf_counter() - t0
            t0 = _time.perf_counter()
            lines = self._trace(k, seeds.points, seeds.start_vector, seeds.direction, p)
        t["lines"] = _time.perf_counter() - t0
        return Frame(d, tpl, seeds, self.stamped(lines, p), k, None, t)

    def _trace(self, k, pts, starts, dirs, p: Placement) -> Hyperstreamlines:
        return trace_arrays(
            self.trace_field(k), pts, starts, dirs, settings=p.trace,
            cores=self.cores(k) if p.stop_at_defects else None, time=self.times[k],
        )  # fmt: skip

    def trace_seeds(
        self, k: int, seeds: Any, placement: Placement | None = None, *, on_outside: str = "warn"
    ) -> Hyperstreamlines:
        """Lines from given seeds (a Seeds result or an (N, 2) array) of snapshot k.

        Seeds outside the domain are skipped with a warning naming them
        (``on_outside="raise"``: an error); line ``seed`` indices refer to the seeds given.
        """
        k = self.index_of(k)
        p = self.placement(placement)
        if isinstance(seeds, Seeds):
            pts, starts, dirs = seeds.points, seeds.start_vector, seeds.direction
        else:
            pts = np.asarray(seeds, dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2:
                raise ParameterError(
                    "seeds of a 2-D field are a Seeds result or an (N, 2) array of (x, y) "
                    f"points; got shape {pts.shape}."
                )
            starts = dirs = None
        f = self.trace_field(k)
        idx = seeds_inside(f.inside_points(pts), on_outside)

        def batch(i: np.ndarray) -> Hyperstreamlines:
            s, d = (None if a is None else a[i] for a in (starts, dirs))
            return self._trace(k, pts[i], s, d, p)

        longest = longest_line(p.trace, f.h, f.diagonal)
        lines = traced_in_batches(batch, idx, longest, max_length=p.trace.max_length)
        return self.stamped(lines, replace(p, fill=False))

    # ------------------------------------------------------------ pictures and measures
    def lic(self, k: int, length: float | None = None, seed: int = 0) -> np.ndarray:
        """The LIC texture (ny, nx) of snapshot k's in-plane director, convolved over
        ``length`` (units of x; default 2 l_s, at least 16 cells: shorter streaks show no
        direction) along the lines."""
        from ..render.lic import lic_texture
        from ..render.optics import directors

        Q = snapshot(self.ds, self.index_of(k))
        n, _ = directors(Q)
        if length is None:
            length = max(2.0 * self.ctx.default_spacing, 16.0 * self.ctx.h)
        return lic_texture(
            n[..., :2], self.ctx.inside, length / self.ctx.h, periodic=self.ctx.periodic,
            seed=seed,
        )  # fmt: skip

    def optical_stack(self, k: int, axis: str = "z"):
        """(Q (1, ny, nx, 3, 3), inside, director axes (light, x, y), picture dims): a 2-D
        field is one layer seen along z."""
        if axis != "z":
            raise ParameterError(
                f"a 2-D field is seen along z (the light crosses the film); got axis={axis!r}."
            )
        Q = snapshot(self.ds, self.index_of(k))
        return Q[None], self.ctx.inside[None], (2, 0, 1), ("y", "x")

    def scene(self, k: int, view: Any, *, height: int | None = None) -> tuple[dict, Frame]:
        from ..render.planar import scene_meshes

        return scene_meshes(self, self.index_of(k), view, height)

    def vector(self, frame: Frame, view: Any) -> list[dict]:
        from ..render.planar import vector_items

        return vector_items(self, frame, view)

    def camera(self, plotter: Any) -> None:
        from ..render.planar import set_camera

        set_camera(plotter, self.ctx)

    def metrics(self, k: int, lines: Any) -> dict[str, float]:
        from ..evaluate.metrics import measure

        return measure(lines, self, self.index_of(k), _spacing_of(lines, self.ctx))


def _spacing_of(lines: Any, ctx) -> float:
    """The spacing the lines were placed at (2 l_n for lines that do not say)."""
    p = getattr(lines, "settings", None)
    s = getattr(p, "spacing", None)
    return ctx.default_spacing if s is None else float(s)
