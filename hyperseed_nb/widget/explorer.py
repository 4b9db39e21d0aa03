"""Interactive explorer: a pyvista scene served by trame, ipywidgets controls beside it.

Why ipywidgets for the controls: they live in the notebook's own widget manager,
so they work unchanged in JupyterLab, behind jupyter-server-proxy and in
Binder/JupyterHub (only the 3-D view is an iframe served by the kernel's trame
server), they are scriptable from Python (``explorer.set(spacing=...)``), and the
same code runs in a test without a browser.

One class serves 2-D and 3-D fields: the scene comes from the field's stages
(:meth:`~hyperseed_nb.pipeline.Stages.scene`), which cache what a change does not
affect (defects, templates, placed lines, the planes' meshes); the controls are the
view options the field draws. Actors are replaced in place by name, the scene is never
rebuilt.
"""

from __future__ import annotations

import os
import time as _time
from dataclasses import replace
from pathlib import Path
from typing import Any

import xarray as xr

from .._validation import check_window_size, require
from ..errors import MissingDependencyError, ParameterError
from ..field.times import shown as shown_time
from ..pipeline import stages_of
from ..render.figure import add_meshes, render_environment
from ..render.view import View
from .controls import build_controls
from .view import TrameView, check_rendering, proxy_settings, server_key


class Explorer(TrameView):
    """Interactive view of a field, 2-D or 3-D: hyperstreamlines, defects and overlays.

    Parameters
    ----------
    ds : xarray.Dataset
        The field (2-D or 3-D, with or without a ``t`` dim).
    compare : str, optional
        A second method shown side by side with a linked camera.
    time : int
        Initial snapshot index.
    window_size : (int, int)
        Render size of one panel in pixels.
    server_proxy : bool, str or None
        See :func:`proxy_settings`.
    rendering : {None, "client", "server"}
        Where frames are drawn (see :attr:`render_mode`): "client" turns the scene in
        the browser (vtk.js), "server" (and None) renders each frame in the kernel.
    **options
        Fields of :class:`~hyperseed_nb.render.View` (method, spacing, fill, tube_scale,
        color_by, show_defects, show_template, ...; in 3-D slices, slice_content,
        isosurface, region, near).
    """

    def __init__(
        self,
        ds: xr.Dataset,
        *,
        compare: str | None = None,
        time: int = 0,
        window_size: tuple[int, int] = (640, 640),
        server_proxy: bool | str | None = None,
        rendering: str | None = None,
        **options: Any,
    ) -> None:
        self._pv = require("pyvista", extra="viz", purpose="The explorer")
        server_key()  # before anything (an HTML export, the view) starts the server
        self.pipeline = stages_of(ds, what="The explorer")
        self.options = self._checked(View.of(**options), compare)
        self.compare = compare
        self.time_index = self.pipeline.index_of(time)
        self.window_size = check_window_size(window_size)
        self.server_proxy = proxy_settings(server_proxy)
        self.rendering = check_rendering(rendering)
        self.timings: dict[str, float] = {}
        self.frames: list = []
        self.meshes: list[dict] = []
        self._controls: dict[str, Any] = {}
        self._syncing = False
        self._make_plotter()
        self.update()
        self._reset_camera()

    @property
    def stages(self):
        """The field's stages (the same object as ``pipeline``)."""
        return self.pipeline

    @property
    def _columns(self) -> int:
        return 2 if self.compare else 1

    @property
    def _shown(self) -> dict[str, Any]:
        """The first panel's meshes on screen, by name."""
        return self.meshes[0] if self.meshes else {}

    def _checked(self, view: View, compare: str | None) -> View:
        """The view, refused where it asks what the field does not draw, or a placement the
        field cannot take (resolved here, before anything changes)."""
        self.pipeline.check_view(view)
        self.pipeline.placement(view.placement())
        if compare is not None:
            if compare not in self.pipeline.view_methods:
                raise ParameterError(
                    f"compare must be one of {self.pipeline.view_methods} or None; got {compare!r}."
                )
        return view

    # ---------------------------------------------------------------- scene
    def _make_plotter(self) -> None:
        pv = self._pv
        cols = self._columns
        with render_environment():
            self.plotter = pv.Plotter(
                notebook=True, off_screen=True, shape=(1, cols),
                window_size=[self.window_size[0] * cols, self.window_size[1]],
            )  # fmt: skip
        self.plotter.set_background("white")
        # server-side rendering on a CPU: no MSAA (measured: 6x faster renders)
        self.plotter.disable_anti_aliasing()
        if cols == 2:
            self.plotter.link_views()
        self._styles: dict[int, dict] = {}  # per panel: how its actors were added
        self.meshes = []

    def _reset_camera(self) -> None:
        for i in range(len(self.plotter.renderers)):
            self.plotter.subplot(0, i)
            self.pipeline.camera(self.plotter)

    def update(self) -> dict[str, float]:
        """Recompute the stages of the current options and time; replace the actors."""
        t0 = _time.perf_counter()
        views = [self.options]
        if self.compare:
            views.append(replace(self.options, method=self.compare))
        frames, shown, timings = [], [], {}
        for i, view in enumerate(views):
            self.plotter.subplot(0, i)
            meshes, frame = self.pipeline.scene(self.time_index, view)
            before = self.meshes[i] if i < len(self.meshes) else {}
            shown.append(add_meshes(self.plotter, meshes, self._styles.setdefault(i, {}), before))
            frames.append(frame)
            for k, v in (frame.timings if frame is not None else {}).items():
                timings[k] = timings.get(k, 0.0) + v
        self.frames, self.meshes = frames, shown
        timings["scene"] = _time.perf_counter() - t0 - sum(timings.values())
        self._render(timings)
        timings["total"] = _time.perf_counter() - t0
        if "fill" in self._controls:  # show the fill in force (the method's default or set)
            self._syncing = True
            try:
                self._controls["fill"].value = self.placement.fill
            finally:
                self._syncing = False
        return timings

    @property
    def placement(self):
        """The placement the current view's lines use (the field's defaults filled in)."""
        return self.pipeline.placement(self.options.placement())

    def set(self, **changes: Any) -> dict[str, float]:
        """Change view options, ``time``, ``compare`` and slice positions (``x=``, ``y=``,
        ``z=``: a coordinate, or None to hide that plane); update. Returns stage timings.

        Everything is checked before anything changes: a bad value raises and leaves
        the explorer as it was.
        """
        if self._closed:
            raise ParameterError("This explorer is closed; make a new one with hs.Explorer(ds).")
        time = changes.pop("time", None)
        compare = changes.pop("compare", self.compare)
        planes = {a: changes.pop(a) for a in "xyz" if a in changes}
        if planes:
            changes["slices"] = self._moved_planes(planes)
        options = self._checked(self.options.changed(**changes), compare)
        k = self.time_index if time is None else self._time_of(time)
        self.time_index, self.options = k, options  # (all checked: now change)
        if compare != self.compare:
            self.compare = compare
            self.plotter.close()  # one plotter at a time: the old one's memory goes with it
            self._make_plotter()
            self._viewer = None
        out = self.update()
        if self._viewer is None and self._widget is not None:
            self._attach_viewer()
        return out

    def _moved_planes(self, planes: dict[str, Any]) -> dict[str, float]:
        """The slices after moving or hiding planes, each position checked."""
        from ..render.volume import planes as shown_planes

        ctx = self.pipeline.ctx
        out = shown_planes(self.options, ctx)
        coords = {"x": ctx.x, "y": ctx.y, "z": ctx.z}
        for axis, v in planes.items():
            if v is None:
                out.pop(axis, None)
                continue
            c = coords[axis]
            v = float(v)
            if c is None or not c[0] - 1e-9 <= v <= c[-1] + 1e-9:
                span = "no such axis" if c is None else f"{axis} in [{c[0]:g}, {c[-1]:g}]"
                raise ParameterError(f"{axis}={v:g} is outside the field ({span}).")
            out[axis] = v
        return out

    @property
    def status(self) -> str:
        """One line: lines, defects, time per stage."""
        f = self.frames[0] if self.frames else None
        t = self.pipeline.times[self.time_index]
        when = "" if t is None else f"t = {shown_time(t)}, "
        if f is not None and f.glyph_points is not None:
            what = f"{len(f.glyph_points)} glyphs"
        else:
            what = f"{0 if f is None or f.lines is None else len(f.lines)} lines"
        d = self.pipeline.defects(self.time_index)
        stages = ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in self.timings.items())
        return f"{when}{what}, {d!r} | {stages}"

    def export_vtk(self, folder: str | os.PathLike) -> list[Path]:
        """The current meshes as .vtp files (tubes, glyphs, defects, ...), and the defects."""
        from ..io.writers import write_vtk

        items: dict[str, Any] = {}
        for i, shown in enumerate(self.meshes):
            items.update({f"{n}{'' if i == 0 else '_compare'}": m for n, m in shown.items()})
        d = self.pipeline.defects(self.time_index)
        if type(d).__name__ == "DisclinationLines":  # (points have their markers' mesh)
            items["disclination_lines"] = d
        return write_vtk(items, folder)

    # ---------------------------------------------------------------- widgets
    def widget(self):
        """The ipywidgets layout: the view and its controls."""
        if self._widget is not None:
            return self._widget
        w = self._widget_modules()
        rows = build_controls(self, w)
        rows += self._time_rows(w, 1500)
        rows += self._export_rows(w)
        return self._layout(w, rows, "360px")


Explorer3D = Explorer  # the name before one explorer served 2-D and 3-D fields


def explorer_of(ds: xr.Dataset, **options: Any) -> Explorer:
    """The explorer of a field (kept for callers of the former dispatch)."""
    return Explorer(ds, **options)


def explore(ds: xr.Dataset, *, static: bool = False, **options: Any):
    """Open the explorer; with ``static=True`` (or without the widget extras) a PNG.

    Returns
    -------
    Explorer or IPython.display.Image
        Display it (the last expression of a cell) to see it.
    """
    try:
        require("pyvista", extra="viz", purpose="The explorer")
    except MissingDependencyError as exc:
        print(f"hyperseed_nb explorer unavailable: {exc}")
        return None
    ex = Explorer(ds, **options)
    if static:
        from IPython.display import Image

        return Image(data=ex.png())
    try:
        for mod in ("ipywidgets", "trame", "trame_pyvista"):
            require(mod, extra="widget", purpose="The interactive explorer")
    except MissingDependencyError as exc:
        print(f"hyperseed_nb: showing a static picture; {exc}")
        from IPython.display import Image

        return Image(data=ex.png())
    return ex


__all__ = ["Explorer", "Explorer3D", "explore", "explorer_of", "proxy_settings"]
