"""Figures that display themselves and save by extension, as matplotlib's do.

A :class:`Figure` holds panels of named pyvista meshes (with their ``add_mesh``
styles) and how each is framed. A notebook cell shows it (``_repr_png_``);
``save`` writes ``.png``, ``.svg``/``.pdf`` (true vectors of a 2-D picture, through
matplotlib) or ``.html`` (an interactive vtk.js scene, offline); ``plotter`` is the
pyvista scene for further tinkering, built once, offscreen.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import shutil
import tempfile
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import check_window_size, require
from ..errors import ParameterError
from .planar import tidy_scalar_bars

_WASM_DIR: str | None = None
_OPEN: weakref.WeakSet = weakref.WeakSet()  # figures holding a plotter


@atexit.register
def _close_open_figures() -> None:
    """Close the plotters of figures still alive at exit, while VTK is still loaded (a
    plotter collected during shutdown prints pyvista's destructor errors)."""
    for fig in list(_OPEN):
        fig.close()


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


def antialias(pl: Any) -> None:
    """Supersampling instead of pyvista's default MSAA: on Mesa's software renderer MSAA
    makes a dense figure (2.5 M triangles) 2-3x slower to draw, for the same picture."""
    pl.disable_anti_aliasing(all_renderers=True)
    pl.enable_anti_aliasing("ssaa", all_renderers=True)


def add_meshes(
    plotter: Any, meshes: dict[str, tuple], styles: dict | None = None, before: dict | None = None
) -> dict:
    """Add ``meshes`` (name -> (mesh or None, add_mesh options)) to the plotter's current
    renderer as named actors, replacing those of the same name; None or empty meshes
    remove theirs. ``styles``: the caller's record of how each actor was added; an actor
    whose style is unchanged gets the new mesh in place, without a new actor, lookup table
    and scalar bar. ``before``: what this call returned last time (name -> mesh): actors of
    names no longer given are removed, and a mesh already on screen is left alone.
    Returns name -> mesh shown."""
    shown = {}
    before = before or {}
    renderer = plotter.renderer
    for name in before:
        if name not in meshes:
            renderer.remove_actor(name, reset_camera=False, render=False)
            if styles is not None:
                styles.pop(name, None)
    for name, (mesh, kw) in meshes.items():
        if mesh is not None and before.get(name) is mesh and name in renderer.actors:
            shown[name] = mesh
            continue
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
    return shown


@dataclass
class Panel:
    """One picture of a figure: its meshes, how it is framed, what a vector copy draws.

    Attributes
    ----------
    label : str
    meshes : dict
        name -> (pyvista mesh or None, add_mesh options).
    camera : callable
        ``camera(plotter)`` frames the panel.
    vector : list
        The 2-D picture as shapes for matplotlib (see :mod:`hyperseed_nb.render.vector`);
        empty where no vector copy exists (3-D scenes).
    frame : Frame or None
        The stages' results the panel shows.
    make_vector : callable, optional
        Makes ``vector`` when :meth:`shapes` first needs it: the shapes of a panel of
        many lines take seconds, and only .svg/.pdf output reads them.
    """

    label: str
    meshes: dict
    camera: Any
    vector: list = field(default_factory=list)
    frame: Any = None
    make_vector: Any = None

    def shapes(self) -> list:
        """The vector shapes (made now if they were left for later)."""
        if self.make_vector is not None:
            self.vector, self.make_vector = self.make_vector(), None
        return self.vector


class Figure:
    """A picture of fields and results: shows itself in a notebook, saves by extension.

    Parameters
    ----------
    panels : list of Panel
        Side by side, cameras linked.
    window_size : (int, int)
        Size of one panel in pixels.
    background : str
        Background colour of the panels.
    """

    def __init__(
        self, panels: list[Panel], *, window_size=(800, 800), background: str = "white"
    ) -> None:
        if not panels:
            raise ParameterError("a figure needs at least one panel.")
        self.panels = list(panels)
        self.window_size = check_window_size(window_size)
        total = (self.window_size[0] * len(self.panels), self.window_size[1])
        check_window_size(total, name="window_size x panels")
        self.background = background
        self._plotter = None

    def __repr__(self) -> str:
        names = ", ".join(p.label for p in self.panels)
        w, h = self.window_size
        return f"<hyperseed_nb Figure: {len(self.panels)} panel(s) [{names}], {w}x{h} px each>"

    @property
    def frames(self) -> list:
        """The results each panel shows (defects, template, seeds, lines)."""
        return [p.frame for p in self.panels]

    @property
    def meshes(self) -> dict:
        """The first panel's meshes by name (e.g. to write them to files)."""
        return {k: m for k, (m, _) in self.panels[0].meshes.items() if m is not None}

    # ------------------------------------------------------------ the pyvista scene
    @property
    def plotter(self) -> Any:
        """The figure's pyvista Plotter (offscreen), built on first use."""
        if self._plotter is None:
            pv = require("pyvista", extra="viz", purpose="Rendering")
            n = len(self.panels)
            w, h = self.window_size
            with render_environment():
                pl = pv.Plotter(off_screen=True, shape=(1, n), window_size=[w * n, h])
            pl.set_background(self.background)
            antialias(pl)
            for i, panel in enumerate(self.panels):
                pl.subplot(0, i)
                if n > 1:
                    pl.add_text(panel.label, font_size=10, color="black")
                add_meshes(pl, panel.meshes)
                panel.camera(pl)
            if n > 1:
                pl.link_views()
            self._plotter = pl
            _OPEN.add(self)
        return self._plotter

    def to_numpy(self) -> np.ndarray:
        """The picture as an (H, W, 3) uint8 array."""
        return np.asarray(self.plotter.screenshot(None, return_img=True))

    def _repr_png_(self) -> bytes:
        from io import BytesIO

        from PIL import Image

        buf = BytesIO()
        Image.fromarray(self.to_numpy()).save(buf, format="PNG")
        return buf.getvalue()

    def close(self) -> None:
        """Release the plotter (a later use builds it again)."""
        if self._plotter is not None:
            self._plotter.close()
            self._plotter = None

    # ------------------------------------------------------------ files
    def save(self, path: str | os.PathLike, **options: Any) -> Path:
        """Write the figure, in the format its extension names.

        ``.png``: the rendered picture. ``.svg``, ``.pdf``: vector shapes of a 2-D
        picture (tubes as filled ribbons in their colours, defects as markers, the colour
        bar and labels as text); ``options`` go to matplotlib's ``savefig``. ``.html``: one
        self-contained interactive page (vtk.js: drag to turn), framed as the figure,
        which opens from disk with no network (see :mod:`hyperseed_nb.render.scene_html`).
        """
        path = Path(path)
        ext = path.suffix.lower()
        if ext == ".png":
            self.plotter.screenshot(str(path), return_img=False)
        elif ext in (".svg", ".pdf"):
            from .vector import save_vector

            if any(not p.shapes() for p in self.panels):
                raise ParameterError(
                    f"{path.name}: vector output draws 2-D pictures; this figure shows a "
                    "3-D scene. Save it as .png, or as .html for an interactive scene."
                )
            save_vector(self, path, **options)
        elif ext == ".html":
            from .scene_html import write_scene_html

            n = len(self.panels)
            size = (self.window_size[0] * n, self.window_size[1])
            title = "hyperseed_nb: " + ", ".join(p.label for p in self.panels)
            write_scene_html(self.plotter, path, title=title, size=size)
        else:
            raise ParameterError(
                f"{path.name}: unknown figure format {ext or '(no extension)'!r}; use .png, "
                ".svg, .pdf or .html."
            )
        return path
