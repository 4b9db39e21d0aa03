"""Interactive explorer: a pyvista scene served by trame, ipywidgets controls beside it.

Why ipywidgets for the controls: they live in the notebook's own widget manager,
so they work unchanged in JupyterLab, behind jupyter-server-proxy and in
Binder/JupyterHub (only the 3-D view is an iframe served by the kernel's trame
server), they are scriptable from Python (``explorer.set(spacing=...)``), and the
same code runs in a test without a browser.

A control change recomputes only what it affects: per time step the field
arrays, defects and templates are cached (:class:`~hyperseed_nb.pipeline.Pipeline`);
seeds, lines and meshes are rebuilt; actors are replaced in place by name, the
scene is never rebuilt.
"""

from __future__ import annotations

import os
import time as _time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import xarray as xr

from .._validation import check_window_size, require
from ..errors import MissingDependencyError, ParameterError
from ..pipeline import Pipeline
from ..render.figures import add_frame, render_environment, set_camera
from ..render.scene import COLOR_BY, ViewOptions, view_methods
from .view import TrameView, proxy_settings, server_key

_TOGGLES = {
    "show_defects": "defects",
    "show_template": "template graph",
    "show_seeds": "seed points",
    "show_outline": "domain outline",
    "show_out_of_plane": "n out of the plane (shaded)",
    "glyph_overlay": "glyph overlay",
    "show_trails": "defect trails",
}


class Explorer(TrameView):
    """Interactive view of a field: hyperstreamlines (or glyphs) with controls.

    Parameters
    ----------
    ds : xarray.Dataset
        The field (with or without a ``t`` dim).
    method : str
        Seeding method: "topological", "uniform", "boundary", "random", "evenly",
        or "glyphs" (the tensor-glyph view).
    compare : str, optional
        A second method shown side by side with a linked camera.
    time : int
        Initial snapshot index.
    window_size : (int, int)
        Render size of one panel in pixels.
    server_proxy : bool, str or None
        See :func:`proxy_settings`.
    **options
        Fields of :class:`~hyperseed_nb.render.ViewOptions`: fill (default: on for
        topological, off for the baselines), spacing (l_s, units of x),
        vertex_radius, edge_ratio, tube_scale, color_by, show_defects,
        show_template, show_seeds, show_outline, show_out_of_plane, glyph_overlay.
    """

    def __init__(
        self,
        ds: xr.Dataset,
        *,
        method: str = "topological",
        compare: str | None = None,
        time: int = 0,
        window_size: tuple[int, int] = (640, 640),
        server_proxy: bool | str | None = None,
        **options: Any,
    ) -> None:
        self._pv = require("pyvista", extra="viz", purpose="The explorer")
        server_key()  # before anything (an HTML export, the view) starts the server
        self.pipeline = Pipeline(ds, what="The explorer")
        self.options = ViewOptions(method=method, **options).checked()
        self.compare = compare
        if compare is not None and compare not in view_methods():
            raise ParameterError(f"compare must be one of {view_methods()}; got {compare!r}.")
        self.time_index = int(time) % self.pipeline.n_times
        self.window_size = check_window_size(window_size)
        self.server_proxy = proxy_settings(server_proxy)
        self.timings: dict[str, float] = {}
        self.frames: list = []
        self._viewer = None
        self._widget = None
        self._controls: dict[str, Any] = {}
        self._syncing = False
        self._closed = False
        self._make_plotter()
        self.update()
        self._reset_camera()

    @property
    def _columns(self) -> int:
        return 2 if self.compare else 1

    # ---------------------------------------------------------------- scene
    def _make_plotter(self) -> None:
        pv = self._pv
        cols = 2 if self.compare else 1
        with render_environment():
            self.plotter = pv.Plotter(
                notebook=True,
                off_screen=True,
                shape=(1, cols),
                window_size=[self.window_size[0] * cols, self.window_size[1]],
            )
        self.plotter.set_background("white")
        # server-side rendering on a CPU: no MSAA (measured: 6x faster renders)
        self.plotter.disable_anti_aliasing()
        if cols == 2:
            self.plotter.link_views()
        self._styles: dict[int, dict] = {}  # per panel: how its actors were added

    def _reset_camera(self) -> None:
        for i in range(len(self.plotter.renderers)):
            self.plotter.subplot(0, i)
            set_camera(self.plotter, self.pipeline)

    def update(self) -> dict[str, float]:
        """Recompute the stages of the current options/time and replace the actors."""
        t0 = _time.perf_counter()
        methods = [self.options.method] + ([self.compare] if self.compare else [])
        self.frames = []
        self.meshes = []
        timings: dict[str, float] = {}
        for i, m in enumerate(methods):
            self.plotter.subplot(0, i)
            frame, shown = add_frame(
                self.plotter,
                self.pipeline,
                self.time_index,
                replace(self.options, method=m),
                styles=self._styles.setdefault(i, {}),
            )
            self.frames.append(frame)
            self.meshes.append(shown)
            for k, v in frame.timings.items():
                timings[k] = timings.get(k, 0.0) + v
        self._render(timings)
        timings["total"] = _time.perf_counter() - t0
        if "fill" in self._controls:  # show the fill in force (the method's default or set)
            self._syncing = True
            try:
                self._controls["fill"].value = self.options.resolved(self.pipeline).fill
            finally:
                self._syncing = False
        return timings

    def set(self, **changes: Any) -> dict[str, float]:
        """Change options (and/or ``time``, ``compare``) and update; returns stage timings.

        Everything is checked before anything changes: a bad value raises and leaves
        the explorer as it was.
        """
        if self._closed:
            raise ParameterError("This explorer is closed; make a new one with hs.Explorer(ds).")
        time = changes.pop("time", None)
        compare = changes.pop("compare", self.compare)
        if compare is not None and compare not in view_methods():
            raise ParameterError(
                f"compare must be one of {view_methods()} or None; got {compare!r}."
            )
        options = ViewOptions.of(**{**asdict(self.options), **changes}) if changes else None
        if time is not None:
            self.time_index = self._time_of(time)
        if options is not None:
            self.options = options
        if compare != self.compare:
            self.compare = compare
            self.plotter.close()  # one plotter at a time: the old one's memory goes with it
            self._make_plotter()
            self._viewer = None
        out = self.update()
        if self._viewer is None and self._widget is not None:
            self._attach_viewer()
        return out

    @property
    def status(self) -> str:
        """One line: lines, defects, time per stage."""
        f = self.frames[0]
        nl = len(f.lines) if f.lines is not None else 0
        ng = 0 if f.glyph_points is None else len(f.glyph_points)
        t = self.pipeline.times[self.time_index]
        when = "" if t is None else f"t = {t:g}, "
        what = f"{ng} glyphs" if self.options.method == "glyphs" else f"{nl} lines"
        stages = ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in self.timings.items())
        return f"{when}{what}, {len(f.defects)} defects | {stages}"

    def export_vtk(self, folder: str | os.PathLike) -> list[Path]:
        """The current meshes as .vtp files (tubes, glyphs, defects, ...)."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        out = []
        for i, shown in enumerate(self.meshes):
            for name, mesh in shown.items():
                p = folder / f"{name}{'' if i == 0 else '_compare'}.vtp"
                mesh.save(str(p))
                out.append(p)
        return out

    # ---------------------------------------------------------------- widgets
    def widget(self):
        """The ipywidgets layout: the 3-D view and the controls."""
        if self._widget is not None:
            return self._widget
        w = self._widget_modules()
        ctx = self.pipeline.ctx
        ln = ctx.l_n
        unit = "l_n" if ctx.l_n_given else f"{ctx.l_n / ctx.h:g}h"  # l_n by default: 2 cells
        o = self.options.resolved(self.pipeline)
        c = self._controls
        c["method"] = w.Dropdown(options=list(view_methods()), value=o.method, description="method")
        c["compare"] = w.Dropdown(
            options=["none"] + list(view_methods()),
            value=self.compare or "none",
            description="compare",
        )
        c["spacing"] = w.FloatSlider(
            value=o.spacing / ln,
            min=0.5,
            max=10.0,
            step=0.25,
            description=f"l_s / {unit}",
            continuous_update=False,
        )
        c["vertex_radius"] = w.FloatSlider(
            value=o.vertex_radius / ln,
            min=0.5,
            max=8.0,
            step=0.25,
            description=f"r_v / {unit}",
            continuous_update=False,
        )
        c["edge_ratio"] = w.FloatSlider(
            value=o.edge_ratio,
            min=0.5,
            max=5.0,
            step=0.25,
            description="edge ratio",
            continuous_update=False,
        )
        c["tube_scale"] = w.FloatSlider(
            value=o.tube_scale,
            min=0.2,
            max=2.0,
            step=0.1,
            description="tube scale",
            continuous_update=False,
        )
        c["color_by"] = w.Dropdown(
            options=list(COLOR_BY), value=o.color_by, description="colour by"
        )
        for key, label in _TOGGLES.items():
            c[key] = w.Checkbox(value=getattr(o, key), description=label, indent=False)
        rows = [
            c["method"],
            c["compare"],
            c["spacing"],
            c["vertex_radius"],
            c["edge_ratio"],
            c["tube_scale"],
            c["color_by"],
        ]
        rows += self._time_rows(w, 1500)
        c["fill"] = w.Checkbox(value=o.fill, description="fill the gaps (l_s apart)", indent=False)
        rows += [c["fill"]] + [c[k] for k in _TOGGLES]
        rows += self._export_rows(w)

        def on(name, convert=lambda v: v):
            def handler(change):
                if self._syncing:
                    return
                try:
                    self.set(**{name: convert(change["new"])})
                except Exception as exc:  # show it in the status line, keep the widget alive
                    c["status"].value = f"<b>error:</b> {exc}"

            return handler

        c["method"].observe(on("method"), "value")
        c["compare"].observe(on("compare", lambda v: None if v == "none" else v), "value")
        c["spacing"].observe(on("spacing", lambda v: v * ln), "value")
        c["vertex_radius"].observe(on("vertex_radius", lambda v: v * ln), "value")
        c["edge_ratio"].observe(on("edge_ratio"), "value")
        c["tube_scale"].observe(on("tube_scale"), "value")
        c["color_by"].observe(on("color_by"), "value")
        for key in _TOGGLES:
            c[key].observe(on(key), "value")
        c["fill"].observe(on("fill"), "value")
        if "time" in c:
            c["time"].observe(on("time"), "value")
        return self._layout(w, rows, "330px")


def explore(ds: xr.Dataset, *, static: bool = False, **options: Any):
    """Open the explorer (for a 3-D field, :class:`~hyperseed_nb.widget.explorer3d.Explorer3D`);
    with ``static=True`` (or without the widget extras) a PNG.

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
    if isinstance(ds, xr.Dataset) and "Q" in ds and "z" in ds["Q"].dims:
        from .explorer3d import Explorer3D

        ex: Any = Explorer3D(ds, **options)
    else:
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
