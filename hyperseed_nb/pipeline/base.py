"""The stage interface: what every field offers, whatever its dimension.

:class:`Stages` holds one validated field and its :class:`FieldContext`, caches per
snapshot what later stages reuse (defects, kept frames, derived arrays), and
declares the stages a 2-D (:class:`~hyperseed_nb.pipeline.planar.PlanarStages`) and a
3-D (:class:`~hyperseed_nb.pipeline.volume.VolumeStages`) field implement the same
way: ``defects``, ``template``, ``seeds``, ``lines``, ``trace_seeds``, ``frame``,
``scene`` and ``metrics``. Every result comes back with the settings it was made with
and the field's context.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import Any, TypeVar

import numpy as np
import xarray as xr

from ..errors import ParameterError
from ..field.context import FieldContext
from ..seeding.placement import Placement, check_keywords

T = TypeVar("T")

FRAMES_KEPT = 6
"""Frames a field keeps for reuse (:meth:`Stages.frame`): the demo's five methods of one
field, or an explorer's recent settings."""
FRAMES_KEPT_BYTES = 256 * 2**20
"""At most this much line and seed data kept: the oldest frames go first, and a larger
frame is not kept."""


@dataclass
class Frame:
    """Everything computed for one snapshot and one placement.

    ``glyph_points`` holds the positions of tensor glyphs when a view shows glyphs
    instead of lines. ``timings``: seconds per stage of this call (zeros for a
    ``reused`` frame, kept from an earlier call); ``cost``: the seconds its stages
    took when they ran.
    """

    defects: Any
    template: Any
    seeds: Any
    lines: Any
    index: int = 0
    glyph_points: np.ndarray | None = None
    timings: dict = field(default_factory=dict)
    reused: bool = False
    cost: float = 0.0


def _read_only(frame: Frame) -> None:
    for part in (frame.lines, frame.seeds):
        if part is not None:
            for v in vars(part).values():
                if isinstance(v, np.ndarray):
                    v.flags.writeable = False


def _frame_bytes(frame: Frame) -> int:
    arrays = []
    for part in (frame.lines, frame.seeds):
        if part is not None:
            arrays += [v for v in vars(part).values() if isinstance(v, np.ndarray)]
    return sum(a.nbytes for a in arrays)


class Stages:
    """The cached stages of one field (the dimension's implementation fills them in).

    Parameters
    ----------
    ds : xarray.Dataset
        A validated field (leading dims () or ("t",)).
    ctx : FieldContext
        Its context.
    detect : DefectSettings or LineSettings
        The detector's options (2-D points or 3-D lines).
    """

    kind = "field"  # "plane" or "volume"
    label = "field"  # "2-D" or "3-D": names the dimension in messages
    Frame = Frame  # (the render layer builds glyph frames without importing this module)

    detector_settings: Any = None  # the detector's settings class (2-D points, 3-D lines)

    @classmethod
    def detector(cls, options: dict, what: str = "defects()", also: tuple = ()) -> Any:
        """The detector's settings from keywords, checked; ``also``: the caller's other
        keywords, named in the message about an unknown one."""
        names = tuple(f.name for f in fields(cls.detector_settings))
        check_keywords(options, (*names, *also), f"{what} of a {cls.label} field")
        return cls.detector_settings(**options)

    def __init__(self, ds: xr.Dataset, ctx: FieldContext, detect: Any) -> None:
        self.ds = ds
        self.ctx = ctx
        self.detect = detect
        self._defects: dict[int, Any] = {}
        self._memo: dict[Any, Any] = {}
        self._kept: dict[tuple, tuple[Frame, int]] = {}  # key -> (frame, bytes), oldest first

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.ctx!r})"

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
        """``make()`` once per field under ``key``."""
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]

    def index_of(self, k: Any) -> int:
        """Snapshot index k (negative counts from the end), checked."""
        try:
            i = int(k)
        except (TypeError, ValueError, OverflowError):
            raise ParameterError(
                f"time must be a snapshot index (0..{self.n_times - 1}); got {k!r}."
            ) from None
        if not -self.n_times <= i < self.n_times:
            raise ParameterError(
                f"time index {i} is out of range: the field has {self.n_times} snapshot(s) "
                f"(indices 0..{self.n_times - 1}, or -1 for the last)."
            )
        return i % self.n_times

    def stamped(self, result: T, settings: Any) -> T:
        """``result`` carrying ``settings`` and this field's context."""
        return replace(result, settings=settings, context=self.ctx)

    # ------------------------------------------------------------ defects
    def defects(self, k: int):
        """The defects of snapshot k (2-D points or 3-D disclination lines)."""
        k = self.index_of(k)
        if k not in self._defects:
            self._defects[k] = self.stamped(self._detect(k), self.detect)
        return self._defects[k]

    def with_defects(self, defects: Any) -> Stages:
        """Stages of the same field that use these defects (one, or one per snapshot)
        instead of detecting them; this object is left as it was."""
        get = self.per_snapshot(defects, "defects")
        out = type(self)(self.ds, self.ctx, self.detect)
        for k in range(self.n_times):
            out._defects[k] = out.stamped(out._given_defects(get(k)), self.detect)
        return out

    # ------------------------------------------------------------ frames
    def placement(self, placement: Placement | None = None) -> Placement:
        """A placement checked for this dimension, with the field's defaults filled in."""
        p = self.check(placement or Placement())
        return p.resolved(self.ctx)

    def frame(self, k: int, placement: Placement | None = None) -> Frame:
        """Defects, template, seeds and lines of snapshot k, with the time per stage.

        The last :data:`FRAMES_KEPT` frames of reproducible placements are kept, up to
        :data:`FRAMES_KEPT_BYTES`: a figure, a table and a call of the same placement
        trace once. A kept frame comes back ``reused``, its stage timings zero (its
        ``cost`` says what it took); its arrays are shared, so treat them as read-only.
        """
        k = self.index_of(k)
        p = self.placement(placement)
        key = (k, p) if p.reusable else None
        kept = self._kept
        if key in kept:
            kept[key] = kept.pop(key)  # most recently used last
            hit = kept[key][0]
            return replace(hit, timings=dict.fromkeys(hit.timings, 0.0), reused=True)
        t0 = _time.perf_counter()
        frame = self._frame(k, p)
        frame.cost = sum(frame.timings.values()) or _time.perf_counter() - t0
        size = _frame_bytes(frame) if key is not None else 0
        if key is None or size > FRAMES_KEPT_BYTES:
            return frame
        _read_only(frame)  # shared with every later caller of the same placement
        kept[key] = (frame, size)
        while len(kept) > FRAMES_KEPT or sum(b for _, b in kept.values()) > FRAMES_KEPT_BYTES:
            kept.pop(next(iter(kept)))
        return replace(frame, timings=dict(frame.timings))  # (the caller's own timings)

    def lines(self, k: int, placement: Placement | None = None):
        """The placed hyperstreamlines of snapshot k (through the kept frames)."""
        return self.frame(k, placement).lines

    def why_no_lines(self, k: int, placement: Placement | None = None) -> str | None:
        """Why a placement gives no lines in snapshot k when its parameters are the reason
        (3-D regions); None when they are not."""
        return None

    # ------------------------------------------------------------ the dimension's part
    def _detect(self, k: int):
        raise NotImplementedError

    def _given_defects(self, d: Any):
        raise NotImplementedError

    view_methods: tuple[str, ...] = ()
    """The methods a view of this field can show."""
    view_refused: tuple[str, ...] = ()
    """The view options only the other dimension draws."""

    @property
    def drawn_options(self) -> set[str]:
        """The view options a view of this field draws."""
        from ..render.view import View

        return set(View.names()) - set(self.view_refused)

    def check_view(self, view: Any) -> Any:
        """The view, refused (naming the options) where it asks what this field does not
        draw."""
        view.refuse(self.view_refused, self.label)
        if view.method not in self.view_methods:
            raise ParameterError(
                f"method must be one of {self.view_methods} for a {self.label} field; got "
                f"{view.method!r}."
            )
        self.check(view.placement())
        return view

    def recent(self, key: Any, make: Callable[[], T], limit: int = 48) -> T:
        """``make()`` under ``key``, the ``limit`` most recently used kept (meshes of a
        slider's recent positions)."""
        store = self._memo.setdefault("_recent", {})
        if key in store:
            store[key] = store.pop(key)
        else:
            store[key] = make()
            while len(store) > limit:
                store.pop(next(iter(store)))
        return store[key]

    def check(self, placement: Placement) -> Placement:
        """The placement, refused where it asks what this dimension does not do."""
        raise NotImplementedError

    def _frame(self, k: int, placement: Placement) -> Frame:
        raise NotImplementedError

    def template(self, k: int, placement: Placement | None = None):
        """The topological template of snapshot k."""
        raise NotImplementedError

    def seeds(self, k: int, placement: Placement | None = None):
        """The seed points of snapshot k."""
        raise NotImplementedError

    def trace_seeds(self, k: int, seeds: Any, placement: Placement | None = None, *,
                    on_outside: str = "warn"):  # fmt: skip
        """Lines through given seeds of snapshot k."""
        raise NotImplementedError

    def scene(self, k: int, view: Any, *, height: int | None = None) -> tuple[dict, Frame]:
        """The named meshes of a view of snapshot k (name -> (mesh or None, style)) and the
        frame they show; ``height``: the picture's pixels when its zoom is fixed."""
        raise NotImplementedError

    def vector(self, frame: Frame, view: Any) -> list[dict]:
        """The frame as vector shapes (empty where the scene has no flat copy)."""
        raise NotImplementedError

    def camera(self, plotter: Any) -> None:
        """Frame the field in ``plotter``."""
        raise NotImplementedError

    def metrics(self, k: int, lines: Any) -> dict[str, float]:
        """Placement measures of ``lines`` of snapshot k, at the spacing they were placed."""
        raise NotImplementedError
