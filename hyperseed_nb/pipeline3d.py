"""The 3-D stages of the orchestrator: line distance, trace field, template and placement.

:class:`~hyperseed_nb.pipeline.Pipeline` inherits these; they run on 3-D fields only.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ParameterError
from .field.context import seeds_inside, snapshot
from .field.slicing import _FRAMES, plane
from .seeding import SeedSettings
from .seeding.region3d import Region
from .seeding.template3d import Template3D, build_template3d
from .topology.distance import distance_to_lines
from .tracing import Hyperstreamlines, TraceSettings
from .tracing.tracer3d import TraceField3D, place3d, trace3d


class Stages3D:
    """Cached 3-D stages (mixed into the Pipeline, which owns ``ds``, ``ctx`` and ``memo``)."""

    def r_core(self) -> float:
        """Lines stop this close to a disclination line: l_n plus a cell (the lines are
        located to within a cell)."""
        return self.ctx.l_n + self.ctx.h

    def line_distance(self, k: int, reach: float | None = None) -> np.ndarray:
        """Distance of every node to the nearest disclination line of snapshot k."""
        k = self.index_of(k)
        reach = max(10.0 * self.ctx.l_n, reach or 0.0)
        return self.memo(
            ("distance", k, reach),
            lambda: distance_to_lines(self.defects(k), self.ctx, reach=reach),
        )

    def trace_field3d(self, k: int) -> TraceField3D:
        """The 3-D tracer's arrays of snapshot k (lines stop near its disclinations)."""
        k = self.index_of(k)
        ctx = self.ctx
        return self.memo(
            ("field", k),
            lambda: TraceField3D.from_arrays(
                snapshot(self.ds, k),
                ctx.x,
                ctx.y,
                ctx.z,
                valid=ctx.inside,
                periodic=ctx.periodic,
                line_distance=self.line_distance(k),
            ),
        )

    def finite_q(self, k: int) -> np.ndarray:
        """Snapshot k's Q with non-finite nodes (masked, outside) set to 0, made once (the
        3-D template, the 3-D measures and the isosurface sample it)."""

        def make():
            Q = snapshot(self.ds, k)
            return Q if np.isfinite(Q).all() else np.where(np.isfinite(Q), Q, 0.0)

        return self.memo(("finite_q", self.index_of(k)), make)

    def template3d(self, k: int, settings: SeedSettings) -> Template3D:
        """Rings and segments of snapshot k, with their seeds."""
        k = self.index_of(k)
        s = settings.resolved(self.ctx)
        return self.memo(
            ("template", k, s.spacing, s.vertex_radius, s.edge_ratio),
            lambda: build_template3d(
                self.defects(k),
                self.finite_q(k),
                self.ctx,
                self.trace_field3d(k).valid,
                spacing=s.spacing,
                vertex_radius=s.vertex_radius,
                edge_ratio=s.edge_ratio,
            ),
        )

    def lines3d(
        self,
        k: int,
        settings: SeedSettings,
        region: Region | None = None,
        trace: TraceSettings | None = None,
        *,
        fill: bool = True,
    ) -> tuple[Template3D | None, Hyperstreamlines]:
        """The template and the placed lines of snapshot k in ``region``.

        The template's ring seeds go first (traced away from their line), then its
        segment seeds, each line stopping l_s/2 from those before; with ``fill`` the gaps
        of the region are then filled at spacing l_s. The "planes" region runs each
        plane through the 2-D pipeline instead (no template).
        """
        k = self.index_of(k)
        region = region or Region()
        trace = trace or TraceSettings()
        s = settings.resolved(self.ctx)
        if region.kind == "planes":
            return None, self._plane_lines(k, region, s, trace, fill)
        f = self.trace_field3d(k)
        dist = (
            self.line_distance(k, region.reach(self.ctx)) if region.kind == "near-lines" else None
        )
        tpl = self.template3d(k, s)
        field = f.restricted(region.mask(self.ctx, dist))
        lines = place3d(
            field,
            tpl.seeds,
            tpl.sign,
            s.spacing,
            trace,
            r_core=self.r_core(),
            fill=fill,
            time=self.times[k],
        )
        return tpl, lines

    def trace_seeds3d(
        self,
        k: int,
        seeds: np.ndarray,
        trace: TraceSettings | None = None,
        *,
        stop_at_defects: bool = True,
        on_outside: str = "warn",
    ) -> Hyperstreamlines:
        """Independent lines (no separation) through the points ``seeds`` (N, 3) of
        snapshot k, both ways; they stop near the disclination lines unless
        ``stop_at_defects`` is False. Seeds outside the domain are skipped with a warning
        naming them (``on_outside="raise"``: an error); line ``seed`` indices refer to
        the seeds given."""
        k = self.index_of(k)
        pts = np.asarray(seeds, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ParameterError(
                "seeds of a 3-D field are an (N, 3) array of (x, y, z) points (or a list "
                f"of them, one per snapshot); got shape {pts.shape}."
            )
        f = self.trace_field3d(k)
        idx = seeds_inside(f.inside_points(pts), on_outside)
        lines = trace3d(
            f,
            pts[idx],
            trace or TraceSettings(),
            r_core=self.r_core() if stop_at_defects else 0.0,
            time=self.times[k],
        )
        return lines if idx.size == len(pts) else lines.renumbered(idx)

    def _plane_lines(self, k, region: Region, s: SeedSettings, trace, fill) -> Hyperstreamlines:
        snap = self.ds.isel(t=k) if self.ctx.has_time else self.ds
        parts = []
        for axis, value in region.plane_positions(self.ctx).items():
            cut = plane(snap, **{axis: value})
            sub = type(self)(cut, what="a slice plane")
            _, lines = sub.lines(0, "topological", SeedSettings(s.spacing), trace, fill=fill)
            parts.append(_moved(lines, axis, float(cut.attrs["plane"].split("=")[1])))
        return concatenate(parts, self.times[k], trace.step)


def _moved(lines: Hyperstreamlines, axis: str, value: float) -> Hyperstreamlines:
    """Lines of a plane's 2-D field, in the 3-D box (points and eigenvectors rotated)."""
    _, _, R = _FRAMES[axis]
    pts = lines.points @ R
    pts[:, "xyz".index(axis)] += value
    return Hyperstreamlines(
        pts,
        lines.offsets,
        lines.eigenvalues,
        lines.n @ R,
        lines.m @ R,
        lines.l @ R,
        lines.seed,
        lines.stop_start,
        lines.stop_end,
        step=lines.step,
        time=lines.time,
    )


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
        cat("points"),
        np.concatenate(offs),
        cat("eigenvalues"),
        cat("n"),
        cat("m"),
        cat("l"),
        cat("seed"),
        cat("stop_start"),
        cat("stop_end"),
        step=step,
        time=time,
    )
