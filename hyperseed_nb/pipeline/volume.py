"""The stages of a 3-D field: disclination lines, the template of rings and segments around
them, and lines placed in a region (or through given seeds) in the volume."""

from __future__ import annotations

import time as _time
from dataclasses import replace
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..field.context import FieldContext, seeds_inside, snapshot
from ..field.slicing import _FRAMES, plane
from ..seeding.placement import Placement
from ..seeding.template3d import Template3D, build_template3d
from ..topology import DisclinationLines, LineSettings, find_lines
from ..topology.chunked import find_lines_chunked
from ..topology.defects import DefectSettings
from ..topology.distance import distance_to_lines
from ..tracing import Hyperstreamlines
from ..tracing.tracer3d import TraceField3D, place3d, trace3d
from .base import Frame, Stages
from .batches import FREE_FRACTION, available_bytes, longest_line, traced_in_batches
from .planar import PlanarStages

LOADED_BYTES_PER_NODE = 420
"""Memory per node of a lazy 3-D snapshot once lines are placed in it: Q loaded (72 B),
its finite copy, the tracer's arrays, the distance to the lines and the template
(measured on the default placement of a 96^3 loop)."""


class VolumeStages(Stages):
    """The stages of a 3-D field (every snapshot); see :class:`~hyperseed_nb.pipeline.Stages`."""

    kind = "volume"
    detector_settings = LineSettings
    label = "3-D"

    # ------------------------------------------------------------ defects
    def _detect(self, k: int) -> DisclinationLines:
        if self.ds["Q"].chunks is not None:
            # a dask-backed lattice: block by block with halos, never loaded whole
            Q = self.ds["Q"].isel(t=k) if self.ctx.has_time else self.ds["Q"]
            return find_lines_chunked(Q.data, self.ctx, self.detect, time=self.times[k])
        return find_lines(snapshot(self.ds, k), self.ctx, self.detect, time=self.times[k])

    def _given_defects(self, d: Any) -> DisclinationLines:
        if not isinstance(d, DisclinationLines):
            raise ParameterError(
                "defects of a 3-D field are a DisclinationLines result (from "
                f"ds.hyperseed.defects()); got {type(d).__name__}."
            )
        return d

    def r_core(self) -> float:
        """Lines stop this close to a disclination line: l_n plus a cell (the lines are
        located to within a cell)."""
        return self.ctx.l_n + self.ctx.h

    def check_loadable(self, what: str = "hyperstreamlines()") -> None:
        """Refuse, before anything is read, to load a lazy (dask) snapshot that the lines'
        arrays would not fit in memory with; the message names the sizes and the fix."""
        if self.ds["Q"].chunks is None:
            return
        nodes = int(np.prod(self.ctx.shape))
        need = nodes * LOADED_BYTES_PER_NODE
        free = available_bytes()
        if free is None or need <= FREE_FRACTION * free:
            return
        nz, ny, nx = self.ctx.shape
        side = max(16, int((FREE_FRACTION * free / LOADED_BYTES_PER_NODE) ** (1 / 3)))
        raise ParameterError(
            f"{what} loads a snapshot of this lazy {nx} x {ny} x {nz} field whole: Q and the "
            f"tracer's arrays take about {need / 2**30:.3g} GiB, but only about "
            f"{free / 2**30:.3g} GiB of memory is free. Take a region first, e.g. "
            f"ds.isel(x=slice(0, {min(nx, side)}), y=slice(0, {min(ny, side)}), "
            f"z=slice(0, {min(nz, side)})), or a plane: ds.hyperseed.slice(z=...). "
            "(defects() takes the whole field: it reads it block by block.)"
        )

    def line_distance(self, k: int, reach: float | None = None) -> np.ndarray:
        """Distance of every node to the nearest disclination line of snapshot k."""
        k = self.index_of(k)
        reach = max(10.0 * self.ctx.l_n, reach or 0.0)
        return self.memo(
            ("distance", k, reach),
            lambda: distance_to_lines(self.defects(k), self.ctx, reach=reach),
        )

    def trace_field(self, k: int) -> TraceField3D:
        """The 3-D tracer's arrays of snapshot k (lines stop near its disclinations)."""
        k = self.index_of(k)
        ctx = self.ctx
        return self.memo(
            ("field", k),
            lambda: TraceField3D.from_arrays(
                snapshot(self.ds, k), ctx.x, ctx.y, ctx.z, valid=ctx.inside,
                periodic=ctx.periodic, line_distance=self.line_distance(k),
            ),
        )  # fmt: skip

    def finite_q(self, k: int) -> np.ndarray:
        """Snapshot k's Q with non-finite nodes (masked, outside) set to 0, made once."""

        def make():
            Q = snapshot(self.ds, k)
            return Q if np.isfinite(Q).all() else np.where(np.isfinite(Q), Q, 0.0)

        return self.memo(("finite_q", self.index_of(k)), make)

    # ------------------------------------------------------------ template and seeds
    view_methods = ("topological",)

    @property
    def view_refused(self) -> tuple[str, ...]:
        from ..render.view import PLANE_ONLY

        return PLANE_ONLY

    def check(self, placement: Placement) -> Placement:
        if placement.method != "topological":
            raise ParameterError(
                f"3-D fields place lines from the template of their disclination lines "
                f"(method 'topological'); got method={placement.method!r}. For a baseline, "
                "take a plane: ds.hyperseed.slice(z=...)."
            )
        if placement.include_boundary:
            raise ParameterError("include_boundary applies to 2-D templates; drop it in 3-D.")
        if placement.force:
            raise ParameterError(
                "force=True lets a 2-D placement use lengths below half a grid cell; a 3-D "
                "placement needs spacing and vertex_radius of at least half a cell (the points "
                "filling a volume grow as 1 / spacing^2). Drop force, or refine the grid."
            )
        return placement

    def template(self, k: int, placement: Placement | None = None) -> Template3D:
        """Rings and segments of snapshot k, with their seeds."""
        p = self.placement(placement)
        return self._template(self.index_of(k), p)

    def _template(self, k: int, p: Placement) -> Template3D:
        tpl = self.memo(
            ("template", k, p.spacing, p.vertex_radius, p.edge_ratio),
            lambda: build_template3d(
                self.defects(k), self.finite_q(k), self.ctx, self.trace_field(k).valid,
                spacing=p.spacing, vertex_radius=p.vertex_radius, edge_ratio=p.edge_ratio,
            ),
        )  # fmt: skip
        return self.stamped(tpl, p)

    def seeds(self, k: int, placement: Placement | None = None) -> np.ndarray:
        """The template's seed points (S, 3) of snapshot k, in priority order."""
        return self.template(k, placement).seeds

    # ------------------------------------------------------------ lines
    def _frame(self, k: int, p: Placement) -> Frame:
        if p.region.kind != "planes":  # (planes are cut from the lazy field, not loaded)
            self.check_loadable()
        t0 = _time.perf_counter()
        d = self.defects(k)
        t: dict[str, float] = {"defects": _time.perf_counter() - t0}
        t0 = _time.perf_counter()
        region = p.region
        if region.kind == "planes":
            tpl, lines = None, self._plane_lines(k, p)
        else:
            tpl = self._template(k, p)
            dist = (
                self.line_distance(k, region.reach(self.ctx))
                if region.kind == "near-lines"
                else None
            )
            field = self.trace_field(k).restricted(region.mask(self.ctx, dist))
            lines = place3d(
                field, tpl.seeds, tpl.sign, p.spacing, p.trace, r_core=self.r_core(),
                fill=p.fill, time=self.times[k],
            )  # fmt: skip
        t["lines"] = _time.perf_counter() - t0
        return Frame(d, tpl, None, self.stamped(lines, p), k, None, t)

    def why_no_lines(self, k: int, placement: Placement | None = None) -> str | None:
        """Why the region of the placement gives no lines in snapshot k, when its
        parameters say (a region without material, narrower than l_s, or near-lines of a
        field without lines); None otherwise."""
        k, p = self.index_of(k), self.placement(placement)
        region = p.region
        if region.kind == "planes":
            return None
        d = self.defects(k)
        near = region.kind == "near-lines"
        dist = self.line_distance(k, region.reach(self.ctx)) if near else None
        if not (region.mask(self.ctx, dist) & self.trace_field(k).valid).any():
            return self._why_empty(region, d, dist)
        width = _width(region, self.ctx)
        if width >= p.spacing:
            return None
        what = (
            f"near={region.reach(self.ctx):g} keeps the lines in a tube {width:.3g} across,"
            if near
            else f"the {region.kind} is {width:.3g} across,"
        )
        return (
            f"{what} less than the spacing l_s = {p.spacing:.3g}: lines shorter than l_s are "
            "dropped, so no lines were placed. Widen the region (near: a few l_n, default "
            f"6 l_n = {6 * self.ctx.l_n:.3g}) or lower the spacing."
        )

    def _why_empty(self, region: Any, lines: Any, dist: np.ndarray | None) -> str:
        """Why a region holds no node of the material, and what to pass instead."""
        ctx = self.ctx
        span = {a: (float(v[0]), float(v[-1])) for a, v in zip("xyz", (ctx.x, ctx.y, ctx.z))}
        box = ", ".join(f"{a} in [{lo:g}, {hi:g}]" for a, (lo, hi) in span.items())
        end = "no lines were placed."
        if region.kind == "slab":
            half = 0.5 * region.thickness
            return (
                f"the slab {region.axis} = {region.position:g} +- {half:g} holds no node of the "
                f"material (the field spans {box}); {end} Move it inside, or make it thicker "
                f"than a grid cell ({ctx.h:g})."
            )
        if region.kind == "box":
            given = ", ".join(
                f"{a} in [{lo:g}, {hi:g}]" for a, (lo, hi) in zip("xyz", region.bounds)
            )
            return (
                f"the box {given} holds no node of the material (the field spans {box}); {end} "
                "Give a box that overlaps it."
            )
        if region.kind == "near-lines" and not len(lines):
            return (
                "this 3-D field has no resolved disclination lines (defects() found none), so "
                f"the default region 'near-lines' is empty; {end} Pass region='all' or "
                "region='planes' to draw its director field, or check the detector's settings."
            )
        if region.kind == "near-lines":
            closest = float(np.min(dist)) if dist is not None and dist.size else float("nan")
            return (
                f"no node of the material lies within near={region.reach(ctx):g} of the "
                f"{len(lines)} disclination line(s) (the closest is {closest:.3g} away; the grid "
                f"cell is {ctx.h:g}); {end} Use near of a few l_n (default 6 l_n = "
                f"{6 * ctx.l_n:.3g})."
            )
        return f"the region {region.kind!r} holds no node of the material; {end}"

    def trace_seeds(
        self, k: int, seeds: Any, placement: Placement | None = None, *, on_outside: str = "warn"
    ) -> Hyperstreamlines:
        """Independent lines (no separation) through the points ``seeds`` (N, 3) of
        snapshot k, both ways; they stop near the disclination lines unless the
        placement's ``stop_at_defects`` is False. Seeds outside the domain are skipped
        with a warning naming them (``on_outside="raise"``: an error); line ``seed``
        indices refer to the seeds given."""
        k = self.index_of(k)
        p = self.placement(placement)
        self.check_loadable("hyperstreamlines(seeds=...)")
        pts = np.asarray(seeds, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ParameterError(
                "seeds of a 3-D field are an (N, 3) array of (x, y, z) points (or a list "
                f"of them, one per snapshot); got shape {pts.shape}."
            )
        f = self.trace_field(k)
        idx = seeds_inside(f.inside_points(pts), on_outside)
        r_core = self.r_core() if p.stop_at_defects else 0.0

        def batch(i: np.ndarray) -> Hyperstreamlines:
            return trace3d(f, pts[i], p.trace, r_core=r_core, time=self.times[k])

        # (the 3-D default max_length is four diagonals: see tracing.tracer3d._cfg)
        longest = longest_line(p.trace, f.h, 4.0 * f.diagonal)
        lines = traced_in_batches(batch, idx, longest, max_length=p.trace.max_length)
        return self.stamped(lines, replace(p, fill=False))

    def plane_stages(self, k: int, axis: str, value: float) -> PlanarStages | None:
        """The 2-D stages of the grid plane nearest ``axis = value`` of snapshot k; None
        when that plane holds no material (a wall outside the mask)."""
        k = self.index_of(k)
        coord = {"x": self.ctx.x, "y": self.ctx.y, "z": self.ctx.z}[axis]
        at = int(np.argmin(np.abs(coord - float(value))))
        if not np.take(self.ctx.inside, at, axis={"z": 0, "y": 1, "x": 2}[axis]).any():
            return None

        def make():
            snap = self.ds.isel(t=k) if self.ctx.has_time else self.ds
            cut = plane(snap, **{axis: value})
            return PlanarStages(cut, FieldContext.from_dataset(cut), DefectSettings())

        return self.memo(("plane", k, axis, float(value)), make)

    def _plane_lines(self, k: int, p: Placement) -> Hyperstreamlines:
        parts = []
        for axis, value in p.region.plane_positions(self.ctx).items():
            sub = self.plane_stages(k, axis, value)
            if sub is None:  # a plane outside the mask: no lines there
                continue
            flat = Placement(spacing=p.spacing, fill=p.fill, trace=p.trace)
            lines = sub.lines(0, flat)
            parts.append(moved(lines, axis, float(sub.ds.attrs["plane_position"])))
        return concatenate(parts, self.times[k], p.trace.step)

    # ------------------------------------------------------------ pictures and measures
    def lic(self, k: int, length: float | None = None, seed: int = 0):
        """A volume has no single texture: a plane of it has (its slice planes show one)."""
        raise ParameterError(
            "lic() draws a plane's director; take one first: ds.hyperseed.slice(z=...)."
            "hyperseed.lic() (3-D pictures show it on their slice planes)."
        )

    def optical_stack(self, k: int, axis: str = "z"):
        """(Q (L, A, B, 3, 3), inside, director axes (light, x, y), picture dims): the nodes
        along ``axis`` are the layers the light crosses."""
        if axis not in ("x", "y", "z"):
            raise ParameterError(f"axis must be 'x', 'y' or 'z'; got {axis!r}.")
        spatial = {"z": 0, "y": 1, "x": 2}[axis]  # (nz, ny, nx)
        Q = np.moveaxis(snapshot(self.ds, self.index_of(k)), spatial, 0)
        inside = np.moveaxis(self.ctx.inside, spatial, 0)
        return (
            Q,
            inside,
            {"z": (2, 0, 1), "y": (1, 0, 2), "x": (0, 1, 2)}[axis],
            {"z": ("y", "x"), "y": ("z", "x"), "x": ("z", "y")}[axis],
        )

    def scene(self, k: int, view: Any, *, height: int | None = None) -> tuple[dict, Frame]:
        from ..render.volume import scene_meshes

        return scene_meshes(self, self.index_of(k), view)

    def vector(self, frame: Frame, view: Any) -> list[dict]:
        return []  # a 3-D scene has no flat copy: its figures save as .png or .html

    def camera(self, plotter: Any) -> None:
        from ..render.volume import set_camera

        set_camera(plotter, self.ctx)

    def metrics(self, k: int, lines: Any) -> dict[str, float]:
        from ..evaluate.metrics3d import measure3d

        p = lines.settings if isinstance(lines.settings, Placement) else self.placement()
        return measure3d(lines, self, self.index_of(k), p.spacing, p.region)


def moved(lines: Hyperstreamlines, axis: str, value: float) -> Hyperstreamlines:
    """Lines of a plane's 2-D field, in the 3-D box (points and eigenvectors rotated)."""
    _, _, R = _FRAMES[axis]
    pts = lines.points @ R
    pts[:, "xyz".index(axis)] += value
    return replace(lines, points=pts, n=lines.n @ R, m=lines.m @ R, l=lines.l @ R)


def concatenate(parts: list[Hyperstreamlines], time: Any, step: float) -> Hyperstreamlines:
    """One Hyperstreamlines of several (seed indices kept per part)."""
    if not parts:
        z = np.zeros((0, 3))
        e = np.zeros(0, np.int64)
        return Hyperstreamlines(z, np.zeros(1, np.int64), z, z, z, z, e, e, e, step=step, time=time)
    offs = [np.zeros(1, np.int64)]
    base = 0
    for p in parts:
        offs.append(p.offsets[1:] + base)
        base += p.n_points
    cat = lambda name: np.concatenate([getattr(p, name) for p in parts])  # noqa: E731
    return Hyperstreamlines(
        cat("points"), np.concatenate(offs), cat("eigenvalues"), cat("n"), cat("m"), cat("l"),
        cat("seed"), cat("stop_start"), cat("stop_end"), step=step, time=time,
    )  # fmt: skip


def _width(region: Any, ctx: FieldContext) -> float:
    """How wide a region is across (its narrowest extent): lines in it are no longer."""
    if region.kind == "near-lines":
        return 2.0 * region.reach(ctx)
    if region.kind == "slab":
        return float(region.thickness)
    if region.kind == "box":
        return float(min(b - a for a, b in region.bounds))
    return float("inf")
