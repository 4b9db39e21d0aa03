"""The one orchestrator: field -> defects -> template -> seeds -> lines, per snapshot.

A :class:`Pipeline` holds one validated field and its :class:`FieldContext`, and
caches per snapshot the stages that do not depend on the seeding options (the
interpolation arrays, the defects, the templates per circle radius). The
accessor, the figures, the report, the metrics, the CLI and the explorer all run
the chain through it; nothing else chains the stages.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar

import numpy as np
import xarray as xr

from .errors import FieldError, ParameterError
from .field.context import FieldContext, seeds_inside, snapshot
from .field.interpolate import TensorInterpolator
from .field.validation import validate_field
from .pipeline3d import Stages3D
from .seeding import SeedSettings, get_method, seed_points
from .seeding.fill import place_separated
from .seeding.result import Seeds
from .topology import (
    Defects,
    DefectSettings,
    DisclinationLines,
    Domain,
    LineSettings,
    Template,
    build_template,
    find_defects,
    find_lines,
)
from .topology.chunked import find_lines_chunked
from .tracing import Hyperstreamlines, TraceField, TraceSettings, trace_arrays

T = TypeVar("T")

FRAMES_KEPT = 6
"""Frames a pipeline keeps for reuse (:meth:`Pipeline.frame`): the demo's five methods
of one field, or an explorer's recent settings."""
FRAMES_KEPT_BYTES = 256 * 2**20
"""At most this much line and seed data kept (a 1 M-point placement is 120 MB): the
oldest frames go first, and a larger frame is not kept."""


def _frame_bytes(frame: Frame) -> int:
    arrays = []
    for part in (frame.lines, frame.seeds):
        if part is not None:
            arrays += [v for v in vars(part).values() if isinstance(v, np.ndarray)]
    return sum(a.nbytes for a in arrays)


@dataclass
class Frame:
    """Everything computed for one snapshot and one set of options.

    ``glyph_points`` holds the positions of tensor glyphs when the view shows
    glyphs instead of lines. ``timings``: seconds per stage of this call (zeros for
    a ``reused`` frame, which the pipeline kept from an earlier call); ``cost``: the
    seconds its stages took when they ran.
    """

    defects: Defects
    template: Template | None
    seeds: Seeds | None
    lines: Hyperstreamlines | None
    index: int = 0
    glyph_points: np.ndarray | None = None
    timings: dict = field(default_factory=dict)
    reused: bool = False
    cost: float = 0.0


class Pipeline(Stages3D):
    """Cached stages of one field (the 3-D ones in :class:`~hyperseed_nb.pipeline3d.Stages3D`).

    Parameters
    ----------
    ds : xarray.Dataset
        The field (validated here; leading dims () or ("t",)).
    defect_settings : DefectSettings, optional
        Options of the detector.
    what : str
        Names the caller in errors about the field's dims.
    allow_3d : bool
        Accept a 3-D field; its defects are :class:`DisclinationLines` and the
        stages after them (which work on planes) refuse it with the fix.
    line_settings : LineSettings, optional
        Options of the 3-D line detector.
    """

    def __init__(
        self,
        ds: xr.Dataset,
        *,
        defect_settings: DefectSettings | None = None,
        what: str = "This step",
        allow_3d: bool = False,
        line_settings: LineSettings | None = None,
    ) -> None:
        self.ds = validate_field(ds)
        self.ctx = FieldContext.from_dataset(self.ds, what, allow_3d=allow_3d)
        self.domain = Domain.from_context(self.ctx) if self.ctx.ndim == 2 else None
        self.defect_settings = defect_settings or DefectSettings()
        self.line_settings = line_settings or LineSettings()
        self._field: dict[int, TraceField] = {}
        self._interp: dict[int, TensorInterpolator] = {}
        self._defects: dict[int, Defects] = {}
        self._template: dict[tuple, Template] = {}
        self._kept: dict[tuple, tuple[Frame, int]] = {}  # key -> (frame, bytes), oldest first

    # ------------------------------------------------------------ snapshots
    @property
    def n_times(self) -> int:
        return self.ctx.n_times

    @property
    def times(self) -> tuple:
        return self.ctx.times

    def each(self, fn: Callable[[int], T]) -> T | list[T]:
        """``fn(k)`` for every snapshot: a list for a field with ``t``, else one result."""
        out = [fn(k) for k in range(self.n_times)]
        return out if self.ctx.has_time else out[0]

    def per_snapshot(self, value: Any, what: str) -> Callable[[int], Any]:
        """A value given for the whole field, or a list with one entry per snapshot."""
        if not isinstance(value, list):
            return lambda k: value
        if len(value) != self.n_times:
            raise ParameterError(
                f"{what} is a list of {len(value)} entries, but the field has "
                f"{self.n_times} snapshot(s); give one entry per snapshot or a single value."
            )
        return lambda k: value[k]

    def memo(self, key: Any, make: Callable[[], T]) -> T:
        """``make()`` once per pipeline under ``key`` (results later stages derive from
        every snapshot, e.g. the defect trajectories)."""
        store = self.__dict__.setdefault("_memo", {})
        if key not in store:
            store[key] = make()
        return store[key]

    def index_of(self, k: int) -> int:
        """Snapshot index k (negative counts from the end), checked."""
        if not -self.n_times <= k < self.n_times:
            raise IndexError(f"time index {k} out of range 0..{self.n_times - 1}")
        return k % self.n_times

    # ------------------------------------------------------------ cached stages
    def _planes_only(self, what: str) -> None:
        if self.ctx.ndim == 3:
            raise FieldError(
                f"{what} works on 2-D fields; this one is 3-D (Q dims {self.ds['Q'].dims}). "
                "Its defects are disclination lines (ds.hyperseed.defects()); for the rest of "
                "the pipeline take a plane with ds.hyperseed.slice(z=value) or hs.io.zslice(ds)."
            )

    def trace_field(self, k: int) -> TraceField:
        """The tracer's arrays of snapshot k."""
        self._planes_only("Tracing")
        k = self.index_of(k)
        if k not in self._field:
            self._field[k] = TraceField.from_context(snapshot(self.ds, k), self.ctx)
        return self._field[k]

    def interp(self, k: int) -> TensorInterpolator:
        """The smooth (cubic) interpolation of snapshot k."""
        self._planes_only("Seeding")
        k = self.index_of(k)
        if k not in self._interp:
            ctx = self.ctx
            self._interp[k] = TensorInterpolator(snapshot(self.ds, k), ctx.x, ctx.y, ctx.mask)
        return self._interp[k]

    def defects(self, k: int) -> Defects | DisclinationLines:
        """The defects of snapshot k: points in 2-D, disclination lines in 3-D."""
        k = self.index_of(k)
        if k not in self._defects:
            if self.ctx.ndim == 3 and self.ds["Q"].chunks is not None:
                # a dask-backed lattice: block by block with halos, never loaded whole
                Q = self.ds["Q"].isel(t=k) if self.ctx.has_time else self.ds["Q"]
                self._defects[k] = find_lines_chunked(
                    Q.data, self.ctx, self.line_settings, time=self.times[k]
                )
            elif self.ctx.ndim == 3:
                self._defects[k] = find_lines(
                    snapshot(self.ds, k), self.ctx, self.line_settings, time=self.times[k]
                )
            else:
                self._defects[k] = find_defects(
                    snapshot(self.ds, k), self.ctx, self.defect_settings, time=self.times[k]
                )
        return self._defects[k]

    def use_defects(self, defects: Defects | list[Defects]) -> None:
        """Take these defects (one, or one per snapshot) instead of detecting them."""
        get = self.per_snapshot(defects, "defects")
        for k in range(self.n_times):
            d = get(k)
            if not isinstance(d, Defects):
                pos, ch = d
                d = Defects(pos, ch)
            self._defects[k] = d

    def template(
        self, k: int, vertex_radius: float | None = None, include_boundary: bool = False
    ) -> Template:
        """The template of snapshot k (circle radius default 2.5 l_n)."""
        self._planes_only("The template")
        k = self.index_of(k)
        r = self.ctx.default_vertex_radius if vertex_radius is None else float(vertex_radius)
        key = (k, r, bool(include_boundary))
        if key not in self._template:
            self._template[key] = build_template(
                self.defects(k), self.domain, vertex_radius=r, include_boundary=include_boundary
            )
        return self._template[key]

    def cores(self, k: int) -> np.ndarray | None:
        """(K, 3) disks (x, y, radius) of the defect cores of snapshot k, radius
        max(core radius, l_n): where lines stop and where metrics count intrusions."""
        d = self.defects(k)
        if not len(d):
            return None
        r = np.maximum(np.nan_to_num(d.core_radius), self.ctx.min_core_radius)
        return np.column_stack([d.positions, r])

    # ------------------------------------------------------------ seeds and lines
    def seeds(self, k: int, method: str, settings: SeedSettings) -> Seeds:
        """The seeds of a seed-point method for snapshot k."""
        k = self.index_of(k)
        s = settings.resolved(self.ctx)
        tpl = None
        if get_method(method).needs_template:
            tpl = self.template(k, s.vertex_radius, s.include_boundary)
        return seed_points(method, self.domain, s, self.interp(k), template=tpl, time=self.times[k])

    def lines(
        self,
        k: int,
        method: str,
        settings: SeedSettings,
        trace: TraceSettings | None = None,
        *,
        fill: bool = False,
        stop_at_defects: bool = True,
    ) -> tuple[Seeds | None, Hyperstreamlines]:
        """Seeds (None for methods that place lines themselves) and lines of snapshot k.

        With ``fill`` the method's seeds are traced in template priority with lines
        kept l_s/2 apart, then the gaps are filled at spacing l_s
        (:func:`~hyperseed_nb.seeding.fill.place_separated`); the template then includes
        the domain boundary (unless the field is periodic).
        """
        k = self.index_of(k)
        trace = trace or TraceSettings()
        cores = self.cores(k) if stop_at_defects else None
        m = get_method(method)
        s = settings.resolved(self.ctx)
        if m.traces:
            lines = m.place(
                self.trace_field(k), s.spacing, settings=trace, cores=cores, time=self.times[k]
            )
            return None, lines
        if not fill:
            seeds = self.seeds(k, method, s)
            return seeds, self.trace_seeds(k, seeds, trace, stop_at_defects=stop_at_defects)
        s = self._with_boundary(s)
        seeds = self.seeds(k, method, s)
        lines = place_separated(
            self.trace_field(k), s.spacing, seeds=seeds, settings=trace, cores=cores,
            time=self.times[k], converge_radius=s.vertex_radius + 0.5 * s.spacing,
        )  # fmt: skip
        return seeds, lines

    def trace_seeds(
        self,
        k: int,
        seeds: Seeds | np.ndarray,
        trace: TraceSettings | None = None,
        *,
        stop_at_defects: bool = True,
        on_outside: str = "warn",
    ) -> Hyperstreamlines:
        """Lines from given seeds (a Seeds result or an (N, 2) array) of snapshot k.

        Seeds outside the domain are skipped with a warning naming them
        (``on_outside="raise"``: an error); line ``seed`` indices refer to the seeds given.
        """
        k = self.index_of(k)
        f = self.trace_field(k)
        if isinstance(seeds, Seeds):
            pts, starts, dirs = seeds.points, seeds.start_vector, seeds.direction
        else:
            pts = np.asarray(seeds, dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2:
                raise ParameterError(
                    f"seeds must be a Seeds result or an (N, 2) array; got shape {pts.shape}."
                )
            starts = dirs = None
        idx = seeds_inside(f.inside_points(pts), on_outside)
        lines = trace_arrays(
            f,
            pts[idx],
            None if starts is None else starts[idx],
            None if dirs is None else dirs[idx],
            settings=trace or TraceSettings(),
            cores=self.cores(k) if stop_at_defects else None,
            time=self.times[k],
        )
        return lines if idx.size == len(pts) else lines.renumbered(idx)

    def _with_boundary(self, s: SeedSettings) -> SeedSettings:
        """The fill also seeds from the domain boundary (a periodic field has none)."""
        return s if self.ctx.periodic else replace(s, include_boundary=True)

    def frame(self, k: int, method: str, settings: SeedSettings, *, fill: bool = False) -> Frame:
        """Defects, template, seeds and lines of snapshot k, with the time per stage.

        The last :data:`FRAMES_KEPT` frames whose seeding is reproducible (``rng`` an
        integer) are kept, up to :data:`FRAMES_KEPT_BYTES` of data: a figure and a
        table of the same placement, or an explorer going back to a spacing, trace
        once. A kept frame comes back ``reused``, its stage timings zero (its
        ``cost`` says what it took); its arrays are shared, so treat them as read-only.
        """
        k = self.index_of(k)
        s = settings.resolved(self.ctx)
        m = get_method(method)
        # a Generator or None draws new seeds on every call: nothing to reuse
        key = (k, m, s, fill) if isinstance(s.rng, (int, np.integer)) else None
        kept = self._kept
        if key in kept:
            kept[key] = kept.pop(key)  # most recently used last
            hit = kept[key][0]
            return replace(hit, timings=dict.fromkeys(hit.timings, 0.0), reused=True)
        frame = self._frame(k, method, s, fill)
        size = _frame_bytes(frame) if key is not None else 0
        if key is None or size > FRAMES_KEPT_BYTES:
            return frame
        kept[key] = (frame, size)
        while len(kept) > FRAMES_KEPT or sum(b for _, b in kept.values()) > FRAMES_KEPT_BYTES:
            kept.pop(next(iter(kept)))
        # (the caller's own timings: a figure adds its meshes' time to them)
        return replace(frame, timings=dict(frame.timings))

    def _frame(self, k: int, method: str, s: SeedSettings, fill: bool) -> Frame:
        t: dict[str, float] = {}
        t0 = _time.perf_counter()
        d = self.defects(k)
        filled = fill and not get_method(method).traces
        tpl_s = self._with_boundary(s) if filled else s
        tpl = self.template(k, tpl_s.vertex_radius, tpl_s.include_boundary)
        t["defects+template"] = _time.perf_counter() - t0
        t0 = _time.perf_counter()
        if get_method(method).traces or fill:
            t["seeds"] = 0.0
            seeds, lines = self.lines(k, method, s, fill=fill)
        else:
            seeds = self.seeds(k, method, s)
            t["seeds"] = _time.perf_counter() - t0
            t0 = _time.perf_counter()
            lines = self.trace_seeds(k, seeds)
        t["lines"] = _time.perf_counter() - t0
        return Frame(d, tpl, seeds, lines, k, None, t, cost=sum(t.values()))


def shared_pipeline(ds: xr.Dataset, what: str, *, allow_3d: bool = False) -> Pipeline:
    """The pipeline the Dataset's accessor keeps prepared (a new one for a field it does
    not keep: a time series, lazy, 3-D or large): the figures, the report and the
    accessor's calls on one unchanged snapshot then share its defects, templates,
    interpolation and frames."""
    if not isinstance(ds, xr.Dataset):  # (the pipeline says what it expected)
        return Pipeline(ds, what=what, allow_3d=allow_3d)
    return ds.hyperseed._pipeline(what, allow_3d=allow_3d)
