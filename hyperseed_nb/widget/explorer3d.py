"""The 3-D explorer: disclination lines coloured by beta, slice planes with their 2-D
hyperstreamlines, an S isosurface, and the time slider.

The lines of a snapshot, and the meshes of each plane (by axis, position and
options), are cached: moving one slice recomputes that plane only, and going back
to a position or a snapshot seen before redraws from the cache.
"""

from __future__ import annotations

import time as _time
from collections import OrderedDict
from dataclasses import asdict
from typing import Any

import xarray as xr

from .._validation import check_window_size, require
from ..errors import ParameterError
from ..pipeline import Pipeline
from ..render.figures import render_environment
from ..render.scene import view_methods
from ..render.scene3d import (
    SLICE_CONTENT,
    View3D,
    line_meshes,
    plane_meshes,
    set_camera3d,
    show_meshes,
    stream_meshes,
)
from .view import TrameView, proxy_settings, server_key

_CACHE = 48  # plane mesh sets kept (a few slider sweeps)


class Explorer3D(TrameView):
    """Interactive view of a 3-D field.

    Parameters
    ----------
    ds : xarray.Dataset
        A 3-D field (dims ``[t,] z, y, x, i, j``).
    time : int
        Initial snapshot index.
    window_size : (int, int)
        Render size in pixels.
    server_proxy : bool, str or None
        See :func:`~hyperseed_nb.widget.proxy_settings`.
    **options
        Fields of :class:`~hyperseed_nb.render.scene3d.View3D`: slices (axis ->
        coordinate; default the three back walls), slice_content ("lines",
        "glyphs", "none"), method, spacing, fill, isosurface, tube_radius,
        show_lines, show_outline.
    """

    def __init__(
        self,
        ds: xr.Dataset,
        *,
        time: int = 0,
        window_size: tuple[int, int] = (720, 640),
        server_proxy: bool | str | None = None,
        **options: Any,
    ) -> None:
        self._pv = require("pyvista", extra="viz", purpose="The explorer")
        server_key()
        self.pipeline = Pipeline(ds, what="The 3-D explorer", allow_3d=True)
        if self.pipeline.ctx.ndim != 3:
            raise ParameterError(
                "Explorer3D shows 3-D fields; for a 2-D field use hs.Explorer(ds)."
            )
        self.options = View3D.of(**options)
        self.planes = self.options.planes(self.pipeline)
        self.time_index = int(time) % self.pipeline.n_times
        self.window_size = check_window_size(window_size)
        self.server_proxy = proxy_settings(server_proxy)
        self.timings: dict[str, float] = {}
        self._controls: dict[str, Any] = {}
        self._syncing = False
        self._plane_cache: OrderedDict = OrderedDict()
        self._plane_pipes: dict = {}  # the planes' 2-D pipelines (defects, templates)
        self._line_cache: OrderedDict = OrderedDict()
        self._shown: dict[str, Any] = {}
        with render_environment():
            self.plotter = self._pv.Plotter(
                notebook=True, off_screen=True, window_size=list(self.window_size)
            )
        self.plotter.set_background("white")
        self.plotter.disable_anti_aliasing()
        self.update()
        set_camera3d(self.plotter, self.pipeline)

    # ---------------------------------------------------------------- scene
    def _plane(self, axis: str, value: float) -> dict:
        o = self.options
        key = (self.time_index, axis, value, o.slice_content, o.method, o.spacing, o.fill)
        if key not in self._plane_cache:
            self._plane_cache[key] = plane_meshes(
                self.pipeline, self.time_index, axis, value, o, self._plane_pipes
            )
            while len(self._plane_cache) > _CACHE:
                self._plane_cache.popitem(last=False)
        self._plane_cache.move_to_end(key)
        return self._plane_cache[key]

    def _lines(self) -> dict:
        o = self.options
        key = (
            self.time_index, o.show_lines, o.show_outline, o.isosurface, o.tube_radius,
            o.show_trails,
        )  # fmt: skip
        if key not in self._line_cache:
            self._line_cache[key] = line_meshes(self.pipeline, self.time_index, o)
            while len(self._line_cache) > 8:
                self._line_cache.popitem(last=False)
        return self._line_cache[key]

    def _streams(self) -> dict:
        o = self.options
        key = (
            "streams", self.time_index, o.hyperstreamlines, str(o.region), o.near, o.spacing,
            o.fill, o.tube_scale, o.color_by,
        )  # fmt: skip
        if key not in self._line_cache:
            self._line_cache[key] = stream_meshes(self.pipeline, self.time_index, o)
            while len(self._line_cache) > 16:
                self._line_cache.popitem(last=False)
        return self._line_cache[key]

    def update(self) -> dict[str, float]:
        """Recompute what the current options and time need; replace the actors."""
        t0 = _time.perf_counter()
        meshes = dict(self._lines())
        meshes.update(self._streams())
        t1 = _time.perf_counter()
        for axis, value in self.planes.items():
            meshes.update(self._plane(axis, value))
        t2 = _time.perf_counter()
        self._shown = show_meshes(self.plotter, meshes, self._shown)
        timings = {"lines": t1 - t0, "planes": t2 - t1}
        self._render(timings)
        timings["total"] = _time.perf_counter() - t0
        return timings

    def set(self, **changes: Any) -> dict[str, float]:
        """Change options, slice positions (``x=``, ``y=``, ``z=``; None hides that plane)
        and/or ``time``; update. Everything is checked before anything changes."""
        if self._closed:
            raise ParameterError("This explorer is closed; make a new one with hs.Explorer3D(ds).")
        planes = dict(self.planes)
        ctx = self.pipeline.ctx
        for axis, coord in (("x", ctx.x), ("y", ctx.y), ("z", ctx.z)):
            if axis in changes:
                v = changes.pop(axis)
                if v is None:
                    planes.pop(axis, None)
                    continue
                v = float(v)
                if not coord[0] - 1e-9 <= v <= coord[-1] + 1e-9:
                    raise ParameterError(
                        f"{axis}={v:g} is outside the field "
                        f"({axis} in [{coord[0]:g}, {coord[-1]:g}])."
                    )
                planes[axis] = v
        time = changes.pop("time", None)
        options = View3D.of(**{**asdict(self.options), **changes}) if changes else self.options
        if time is not None:
            self.time_index = self._time_of(time)
        self.options = options
        self.planes = planes
        return self.update()

    @property
    def status(self) -> str:
        """One line: the lines of the snapshot and the time per stage."""
        lines = self.pipeline.defects(self.time_index)
        t = self.pipeline.times[self.time_index]
        when = "" if t is None else f"t = {t:g}, "
        kinds = {k: int((lines.kind == k).sum()) for k in ("loop", "spanning", "open")}
        what = ", ".join(f"{v} {k}" for k, v in kinds.items() if v) or "no lines"
        stages = ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in self.timings.items())
        return f"{when}{what}, length {lines.total_length:.3g} | {stages}"

    def export_vtk(self, folder) -> list:
        """The lines (with tangent, omega, beta) and every mesh shown, as .vtp files."""
        from ..io.writers import write_vtk

        items = {"disclination_lines": self.pipeline.defects(self.time_index), **self._shown}
        return write_vtk(items, folder)

    # ---------------------------------------------------------------- widgets
    def widget(self):
        """The ipywidgets layout: the 3-D view and its controls."""
        if self._widget is not None:
            return self._widget
        w = self._widget_modules()
        ctx = self.pipeline.ctx
        c = self._controls
        rows = []
        for axis, coord in (("x", ctx.x), ("y", ctx.y), ("z", ctx.z)):
            on_ = axis in self.planes
            c[f"show_{axis}"] = w.Checkbox(value=on_, description=f"{axis} plane", indent=False)
            c[axis] = w.FloatSlider(
                value=self.planes.get(axis, float(coord[0])),
                min=float(coord[0]),
                max=float(coord[-1]),
                step=float(coord[1] - coord[0]),
                description=axis,
                continuous_update=False,
                readout_format=".3g",
            )
            rows.append(w.HBox([c[f"show_{axis}"], c[axis]]))
        o = self.options
        c["slice_content"] = w.Dropdown(
            options=list(SLICE_CONTENT), value=o.slice_content, description="planes show"
        )
        methods = [m for m in view_methods() if m != "glyphs"]
        c["method"] = w.Dropdown(options=methods, value=o.method, description="method")
        ln = ctx.l_n
        c["spacing"] = w.FloatSlider(
            value=(o.spacing or 2 * ln) / ln,
            min=1.0,
            max=10.0,
            step=0.25,
            description="l_s / l_n",
            continuous_update=False,
        )
        c["show_lines"] = w.Checkbox(value=o.show_lines, description="lines", indent=False)
        c["hyperstreamlines"] = w.Checkbox(
            value=o.hyperstreamlines, description="hyperstreamlines", indent=False
        )
        kind = o.region if isinstance(o.region, str) else str(o.region[0])
        c["region"] = w.Dropdown(
            options=["near-lines", "slab", "all"], value=kind if kind != "box" else "all",
            description="region",
        )  # fmt: skip
        c["near"] = w.FloatSlider(
            value=(o.near or 6 * ln) / ln, min=2.0, max=20.0, step=1.0,
            description="near / l_n", continuous_update=False,
        )  # fmt: skip
        c["slab_axis"] = w.Dropdown(options=["x", "y", "z"], value="z", description="slab axis")
        c["slab_at"] = w.FloatSlider(
            value=0.5, min=0.0, max=1.0, step=0.02, description="slab at",
            continuous_update=False,
        )  # fmt: skip
        c["slab_width"] = w.FloatSlider(
            value=0.2, min=0.02, max=1.0, step=0.02, description="thickness",
            continuous_update=False,
        )  # fmt: skip
        c["iso"] = w.Checkbox(value=o.isosurface is not None, description="S surface", indent=False)
        c["isosurface"] = w.FloatSlider(
            value=o.isosurface or 0.3, min=0.05, max=0.6, step=0.05, description="S ="
        )
        rows += [c["slice_content"], c["method"], c["spacing"], c["show_lines"]]
        c["show_trails"] = w.Checkbox(value=o.show_trails, description="trails", indent=False)
        rows += [c["hyperstreamlines"], c["region"], c["near"], c["show_trails"]]
        rows += [c["slab_axis"], c["slab_at"], c["slab_width"]]
        rows.append(w.HBox([c["iso"], c["isosurface"]]))
        rows += self._time_rows(w, 2000)
        rows += self._export_rows(w)

        def apply(**change):
            if self._syncing:
                return
            try:
                self.set(**change)
            except Exception as exc:  # shown in the status line; the widget stays alive
                c["status"].value = f"<b>error:</b> {exc}"

        for axis in "xyz":
            c[axis].observe(
                lambda ch, a=axis: apply(**{a: ch["new"]}) if c[f"show_{a}"].value else None,
                "value",
            )
            c[f"show_{axis}"].observe(
                lambda ch, a=axis: apply(**{a: c[a].value if ch["new"] else None}), "value"
            )
        c["slice_content"].observe(lambda ch: apply(slice_content=ch["new"]), "value")
        c["method"].observe(lambda ch: apply(method=ch["new"]), "value")
        c["spacing"].observe(lambda ch: apply(spacing=ch["new"] * ln), "value")
        c["show_lines"].observe(lambda ch: apply(show_lines=ch["new"]), "value")
        c["hyperstreamlines"].observe(lambda ch: apply(hyperstreamlines=ch["new"]), "value")
        c["show_trails"].observe(lambda ch: apply(show_trails=ch["new"]), "value")

        def region(_change=None):
            kind = c["region"].value
            if kind == "slab":
                axis = c["slab_axis"].value
                lo, hi = {"x": ctx.x, "y": ctx.y, "z": ctx.z}[axis][[0, -1]]
                at = lo + c["slab_at"].value * (hi - lo)
                apply(region=("slab", axis, float(at), c["slab_width"].value * (hi - lo)))
            else:
                apply(region=kind, near=c["near"].value * ln if kind == "near-lines" else None)

        for name in ("region", "near", "slab_axis", "slab_at", "slab_width"):
            c[name].observe(region, "value")
        c["iso"].observe(
            lambda ch: apply(isosurface=c["isosurface"].value if ch["new"] else None), "value"
        )
        c["isosurface"].observe(
            lambda ch: apply(isosurface=ch["new"]) if c["iso"].value else None, "value"
        )
        if "time" in c:
            c["time"].observe(lambda ch: apply(time=ch["new"]), "value")
        return self._layout(w, rows, "360px")


__all__ = ["Explorer3D"]
