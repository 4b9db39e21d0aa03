"""Static figures (pyvista offscreen screenshots) for scripts, papers and saved notebooks."""

from __future__ import annotations

import atexit
import contextlib
import os
import shutil
import tempfile
from typing import Any

import numpy as np
import xarray as xr

from .._validation import check_window_size, require
from ..pipeline import Pipeline, shared_pipeline
from .scene import ViewOptions, compute_frame, frame_meshes, tidy_scalar_bars
from .scene3d import View3D, add_scene3d, set_camera3d

_WASM_DIR: str | None = None


def _wasm_dir() -> str:
    """One private (0700) empty folder per process, removed at exit: where trame-vtklocal
    looks for VTK.wasm instead of downloading it."""
    global _WASM_DIR
    if _WASM_DIR is None or not os.path.isdir(_WASM_DIR):
        _WASM_DIR = tempfile.mkdtemp(prefix="hyperseed_wasm_")  # (mkdtemp: mode 0700)
        atexit.register(shutil.rmtree, _WASM_DIR, True)
    return _WASM_DIR


@contextlib.contextmanager
def render_environment():
    """Within the block: EGL offscreen rendering when there is no display (no X warning)
    and VTK.wasm kept offline; the caller's environment is restored afterwards (VTK and
    trame read these variables when a window or a server starts)."""
    wanted = {"VTK_WASM_DIR_OVERRIDE": _wasm_dir()}
    if not os.environ.get("DISPLAY"):
        wanted["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"
    saved = {k: os.environ.get(k) for k in wanted}
    for k, v in wanted.items():
        if not os.environ.get(k):
            os.environ[k] = v
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def add_frame(
    plotter: Any,
    pipeline: Pipeline,
    k: int,
    opts: ViewOptions,
    pixel: float | None = None,
    styles: dict | None = None,
):
    """Compute frame k and add its meshes to ``plotter`` as named actors (replacing those
    of the same name). Returns ``(frame, meshes)``, meshes: name -> mesh shown.
    ``pixel``: the world size of a screen pixel when the view will not be zoomed.
    ``styles``: the caller's record of how each actor of this renderer was added (the
    explorer keeps one per panel); an actor whose style is unchanged gets the new mesh
    in place, without a new actor, lookup table and scalar bar (0.06 s a change)."""
    frame = compute_frame(pipeline, k, opts)
    shown = {}
    renderer = plotter.renderer
    for name, (mesh, kw) in frame_meshes(pipeline, frame, opts, pixel).items():
        if mesh is None or mesh.n_points == 0:
            # the current renderer only (Plotter.remove_actor would clear every subplot)
            renderer.remove_actor(name, reset_camera=False, render=False)
            if styles is not None:
                styles.pop(name, None)
            continue
        style = repr(sorted((key, v) for key, v in kw.items() if key != "clim"))
        actor = renderer.actors.get(name)
        if styles is not None and actor is not None and styles.get(name) == style:
            actor.mapper.SetInputData(mesh)
            if "clim" in kw:
                actor.mapper.scalar_range = kw["clim"]
                actor.mapper.lookup_table.scalar_range = kw["clim"]
        else:
            plotter.add_mesh(mesh, name=name, render=False, **kw)
            if styles is not None:
                styles[name] = style
        shown[name] = mesh
    tidy_scalar_bars(plotter)
    return frame, shown


def set_camera(plotter: Any, pipeline: Pipeline) -> None:
    """Look down on the field's rectangle (parallel projection, a small margin)."""
    plotter.view_xy()
    plotter.enable_parallel_projection()
    x0, x1, y0, y1 = pipeline.ctx.bounds
    plotter.reset_camera()
    plotter.camera.focal_point = (0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0)
    plotter.camera.position = (0.5 * (x0 + x1), 0.5 * (y0 + y1), 10.0 * max(x1 - x0, y1 - y0))
    plotter.camera.parallel_scale = _HALF_VIEW * max(x1 - x0, y1 - y0)
    plotter.reset_camera_clipping_range()


_HALF_VIEW = 0.52  # half the view's height, in units of the field's larger side


def pixel_size(pipeline: Pipeline, height_px: int) -> float:
    """The world size of one pixel in a figure ``height_px`` high framed by set_camera."""
    x0, x1, y0, y1 = pipeline.ctx.bounds
    return 2.0 * _HALF_VIEW * max(x1 - x0, y1 - y0) / height_px


def _time_index(pipeline: Pipeline, time: int) -> int:
    k = int(time)
    return k % pipeline.n_times


def plot(
    ds: xr.Dataset,
    method: str = "topological",
    spacing: float | None = None,
    *,
    time: int = -1,
    filename: str | os.PathLike | None = None,
    window_size: tuple[int, int] = (800, 800),
    background: str = "white",
    **view_options: Any,
) -> np.ndarray:
    """One static figure of the field: hyperstreamline tubes (or glyphs) and overlays.

    Parameters
    ----------
    ds : xarray.Dataset
        The field.
    method : str
        "topological", "uniform", "boundary", "random", "evenly" or "glyphs".
    spacing : float, optional
        l_s (default 2 l_n).
    time : int
        Snapshot index for fields with a ``t`` dim (default: the last).
    filename : path, optional
        Also save a PNG there.
    **view_options
        Fields of :class:`hyperseed_nb.render.ViewOptions` (color_by, show_template, ...);
        for a 3-D field, of :class:`hyperseed_nb.render.scene3d.View3D` (slices,
        slice_content, isosurface, ...): the disclination lines as tubes coloured by
        beta and three slice planes carrying the 2-D pipeline's lines.

    Returns
    -------
    ndarray (H, W, 3)
        The image.
    """
    pipe = shared_pipeline(ds, "hs.plot", allow_3d=True)
    if pipe.ctx.ndim == 3:
        view = View3D.of(method=method, spacing=spacing, **view_options)
        return render3d(pipe, _time_index(pipe, time), view, window_size, background, filename)[0]
    opts = ViewOptions.of(method=method, spacing=spacing, **view_options)
    img, _, _ = render_frame(
        pipe,
        _time_index(pipe, time),
        opts,
        window_size=window_size,
        background=background,
        filename=filename,
    )
    return img


def render3d(
    pipeline: Pipeline,
    k: int,
    opts: View3D,
    window_size: tuple[int, int] = (800, 800),
    background: str = "white",
    filename: Any = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Render snapshot ``k`` of a 3-D field offscreen: (image, meshes shown)."""

    def draw(pl):
        meshes = add_scene3d(pl, pipeline, k, opts)
        set_camera3d(pl, pipeline)
        return meshes

    return _offscreen(draw, window_size, background, filename)


def render_frame(
    pipeline: Pipeline,
    k: int,
    opts: ViewOptions,
    *,
    window_size: tuple[int, int] = (800, 800),
    background: str = "white",
    filename: str | os.PathLike | None = None,
) -> tuple[np.ndarray, Any, dict[str, Any]]:
    """Render time index ``k`` of a pipeline offscreen.

    Returns
    -------
    image : ndarray (H, W, 3)
    frame : Frame
        The computed stages (defects, template, seeds, lines).
    meshes : dict
        The meshes drawn, by name ("tubes", "glyphs", "defects", ...), e.g. to
        write them to files.
    """

    def draw(pl):
        shown = add_frame(pl, pipeline, k, opts, pixel_size(pipeline, pl.window_size[1]))
        set_camera(pl, pipeline)
        return shown

    img, (frame, meshes) = _offscreen(draw, window_size, background, filename)
    return img, frame, meshes


def _offscreen(draw, window_size, background: str, filename) -> tuple[np.ndarray, Any]:
    """(screenshot, what ``draw(plotter)`` returned) of one offscreen plotter, closed after."""
    pv = require("pyvista", extra="viz", purpose="Rendering")
    window_size = check_window_size(window_size)
    with render_environment():
        pl = pv.Plotter(off_screen=True, window_size=list(window_size))
    try:
        pl.set_background(background)
        _antialias(pl)
        drawn = draw(pl)
        img = pl.screenshot(filename, return_img=True)
    finally:
        pl.close()
    return img, drawn


def _antialias(pl: Any) -> None:
    """Supersampling instead of pyvista's default MSAA: on Mesa's software renderer MSAA
    makes a dense figure (2.5 M triangles) 2-3x slower to draw, for the same picture."""
    pl.disable_anti_aliasing(all_renderers=True)
    pl.enable_anti_aliasing("ssaa", all_renderers=True)


PAPER_PANELS = (
    "glyphs",
    "uniform",
    "boundary",
    {"method": "topological", "fill": False, "label": "topological (paper)"},
)
"""The paper's four panels: glyphs, uniform, boundary and topological seeding."""
FILL_PANEL = {"method": "topological", "fill": True, "label": "topological + fill"}
"""hyperseed_nb's default placement, for a fifth panel."""


def plot_comparison(
    ds: xr.Dataset,
    methods: tuple = PAPER_PANELS,
    spacing: float | None = None,
    *,
    time: int = -1,
    filename: str | os.PathLike | None = None,
    panel_size: int = 400,
    background: str = "white",
    **view_options: Any,
) -> np.ndarray:
    """The paper-style panel figure: one panel per method, cameras linked.

    Each entry of ``methods`` is a method name, or a dict of view options with an
    optional ``"label"``, e.g. ``{"method": "topological", "fill": False, "label":
    "topological (paper)"}``.
    """
    panel_size = check_window_size((panel_size, panel_size), name="panel_size")[0]
    panels_n = len(tuple(methods))
    check_window_size((panel_size * panels_n, panel_size), name="panel_size x panels")
    pv = require("pyvista", extra="viz", purpose="hs.plot_comparison")
    pipe = shared_pipeline(ds, "hs.plot_comparison")
    k = _time_index(pipe, time)
    panels = [_panel(m, spacing, view_options) for m in methods]
    with render_environment():
        pl = pv.Plotter(
            off_screen=True,
            shape=(1, len(panels)),
            window_size=[panel_size * len(panels), panel_size],
        )
    try:
        pl.set_background(background)
        _antialias(pl)
        for i, (label, opts) in enumerate(panels):
            pl.subplot(0, i)
            pl.add_text(label, font_size=10, color="black")
            add_frame(pl, pipe, k, opts, pixel_size(pipe, panel_size))
            set_camera(pl, pipe)
        pl.link_views()
        img = pl.screenshot(filename, return_img=True)
    finally:
        pl.close()
    return img


def _panel(entry: Any, spacing: float | None, common: dict) -> tuple[str, ViewOptions]:
    """(label, options) of one comparison panel."""
    if isinstance(entry, str):
        return entry, ViewOptions.of(method=entry, spacing=spacing, **common)
    entry = dict(entry)
    label = entry.pop("label", entry.get("method", "topological"))
    return str(label), ViewOptions.of(**{"spacing": spacing, **common, **entry})
