"""What the notebook views share: the trame server (its key, jupyter-server-proxy), the
served pyvista scene, exports and the static PNG fallback."""

from __future__ import annotations

import base64
import contextlib
import io
import os
import secrets
import time as _time
import warnings
import weakref
from pathlib import Path
from typing import Any

from .._validation import require
from ..errors import MissingDependencyError, ParameterError
from ..render.figure import render_environment


def proxy_settings(server_proxy: bool | str | None = None) -> tuple[bool, str | None]:
    """(enabled, prefix) for jupyter-server-proxy.

    ``None``: detect JupyterHub/Binder from ``JUPYTERHUB_SERVICE_PREFIX`` (prefix
    ``<service prefix>proxy/``) or honour ``PYVISTA_TRAME_SERVER_PROXY_PREFIX``;
    ``True``: ``/proxy/`` (plain JupyterLab with jupyter-server-proxy); a string:
    that prefix; ``False``: direct ``localhost`` URLs.
    """
    if server_proxy is False:
        return False, None
    if isinstance(server_proxy, str):
        return True, server_proxy if server_proxy.endswith("/") else server_proxy + "/"
    env = os.environ.get("PYVISTA_TRAME_SERVER_PROXY_PREFIX")
    hub = os.environ.get("JUPYTERHUB_SERVICE_PREFIX")
    if server_proxy is True:
        return True, env or ((hub.rstrip("/") + "/proxy/") if hub else "/proxy/")
    if env:
        return True, env
    if hub:
        return True, hub.rstrip("/") + "/proxy/"
    return False, None


_KEY: str | None = None
# Whether a browser has opened a view from this kernel's trame server (a live front
# end), and the views to tell when one does (see TrameView._show_live).
_LIVE: dict[str, Any] = {"connected": False, "views": weakref.WeakSet()}


def _presence_protocol():
    """A wslink protocol that notes a browser's connection: only a live front end loads
    the view's page from this kernel (nbconvert, nbviewer and a reopened notebook never
    do), so a connection is what tells the live widget from its saved copy."""
    from wslink.websocket import LinkProtocol

    class Presence(LinkProtocol):
        def onConnect(self, request, client_id):  # noqa: N802 - wslink's name
            _LIVE["connected"] = True
            for view in list(_LIVE["views"]):
                view._show_live()

    return Presence()


def server_key() -> str | None:
    """The websocket key of this kernel's trame server: random, one per process, set
    before the server starts (wslink's default, "wslink-secret", is public, so on a
    shared host any local user could connect to another user's view). None when a
    trame server was already running with a key we did not choose."""
    global _KEY
    try:
        import pyvista as pv
        from trame_pyvista.widgets import get_server
        from trame_server.protocol import CoreServer
    except ImportError:  # no widget extras: no server either
        return None

    if _KEY is None:
        server = get_server(name=pv.global_theme.trame.jupyter_server_name)
        if server.running:  # started by other code, with its key
            return None
        _KEY = secrets.token_urlsafe(24)
        # the server reads --authKey from its command line at start: default it to ours
        server.cli.set_defaults(authKey=_KEY)
        CoreServer.authentication_token = _KEY
        server.add_protocol_to_configure(
            lambda root: root.registerLinkProtocol(_presence_protocol())
        )
    return _KEY if CoreServer.authentication_token == _KEY else None


def _with_session_url(src: str) -> str:
    """The view's URL, telling the trame client where its websocket is.

    Without ``sessionURL`` the client first POSTs to a ParaView launcher
    (``<page>/paraview/``), which a kernel's server answers with 405 (a console error in
    every explorer), and only then falls back to ``<page's folder>/ws``. Given that same
    address, it connects at once. ``USE_HOST`` is the client's placeholder for the host
    the browser sees (it also picks ws: or wss: from the page), so the address holds behind
    jupyter-server-proxy and on https hubs.
    """
    from urllib.parse import quote, urlsplit

    folder = urlsplit(src).path.rsplit("/", 1)[0]
    session = quote(f"ws://USE_HOST{folder}/ws", safe="")
    return f"{src}{'&' if '?' in src else '?'}sessionURL={session}"


RENDER_MODES = ("client", "server")
# Above this many cells a scene stays on the server by default: shipping it to the
# browser (tens of MB through a proxy on every change) costs more than its frames.
CLIENT_CELLS_MAX = 3_000_000


def check_rendering(rendering: str | None) -> str | None:
    """``rendering=`` checked: None (choose), "client" or "server"."""
    if rendering is not None and rendering not in RENDER_MODES:
        raise ParameterError(
            f"rendering must be 'client' (vtk.js turns the scene in the browser), 'server' "
            f"(the kernel renders each frame) or None (the server); "
            f"got {rendering!r}."
        )
    return rendering


class TrameView:
    """A pyvista plotter served to the notebook by trame, with ipywidgets controls.

    Subclasses set ``plotter``, ``window_size``, ``server_proxy``, ``status`` and
    ``_columns`` and build ``_widget``/``_controls``; this class attaches the served view,
    exports, and gives the PNG fallback.
    """

    _columns = 1
    rendering: str | None = None
    _attached_mode: str | None = None
    _viewer: Any = None
    _widget: Any = None
    _closed = False

    def _render(self, timings: dict[str, float]) -> None:
        """Render the scene once: the attached browser view renders (and sends) it when
        it updates, else the offscreen window; then the status line. Adds "render"."""
        t0 = _time.perf_counter()
        if self._viewer is not None:
            try:
                self._viewer.viewer.update()
            except Exception:  # pragma: no cover - the browser view is gone
                self.plotter.render()
        else:
            self.plotter.render()
        timings["render"] = _time.perf_counter() - t0
        self.timings = timings
        if "status" in self._controls:
            self._controls["status"].value = self.status
        self._refresh_kept()

    def _time_of(self, time: Any) -> int:
        """A snapshot index, checked (negative counts from the end)."""
        return self.pipeline.index_of(time)

    # ---------------------------------------------------------------- shared controls
    @staticmethod
    def _widget_modules():
        """ipywidgets, once the widget extras are known to be installed."""
        w = require("ipywidgets", extra="widget", purpose="The explorer widget")
        require("trame", extra="widget", purpose="The explorer widget")
        require("trame_pyvista", extra="widget", purpose="The explorer widget")
        return w

    def _time_rows(self, w, interval: int) -> list:
        """A time slider and its play button (none for a single snapshot)."""
        n = self.pipeline.n_times - 1
        if n < 1:
            return []
        c = self._controls
        # fixed widths: beside the play button, flexbox would shrink the track to ~60 px
        c["time"] = w.IntSlider(
            value=self.time_index, min=0, max=n, description="time", continuous_update=False,
            layout=w.Layout(width="255px", flex="0 0 auto"),
            style={"description_width": "40px"},
        )  # fmt: skip
        c["play"] = w.Play(value=self.time_index, min=0, max=n, interval=interval,
                           layout=w.Layout(width="95px", flex="0 0 auto"))  # fmt: skip
        w.jslink((c["play"], "value"), (c["time"], "value"))
        return [w.HBox([c["play"], c["time"]])]

    def _export_rows(self, w) -> list:
        """The export prefix, the PNG/HTML/VTK buttons, and the status line."""
        c = self._controls
        c["prefix"] = w.Text(value="hyperseed_view", description="export as")
        buttons = []
        for kind in ("png", "html", "vtk"):
            b = w.Button(description=kind.upper(), layout=w.Layout(width="60px"))
            b.on_click(lambda _b, kind=kind: self._export(kind))
            buttons.append(b)
        c["status"] = w.HTML(value=self.status)
        return [c["prefix"], w.HBox(buttons)]

    def _layout(self, w, rows: list, width: str):
        """The view beside the control panel, the status line below; and the beacon, a
        style that shows this live widget and hides its saved copy once a browser has
        connected (see :meth:`_ipython_display_`)."""
        panel = w.VBox(rows, layout=w.Layout(width=width))
        self._beacon = w.HTML(layout=w.Layout(width="0px", height="0px"))
        self._widget = w.VBox([w.HTML(), panel, self._controls["status"]])
        self._widget.add_class(f"hyperseed-live-{self._uid}")
        self._attach_viewer()
        self._widget.children = (
            w.HBox([self._viewer, panel]), self._controls["status"], self._beacon
        )  # fmt: skip
        _LIVE["views"].add(self)
        if _LIVE["connected"]:
            self._show_live()
        return self._widget

    @property
    def _uid(self) -> str:
        if "_uid_value" not in self.__dict__:
            self._uid_value = secrets.token_hex(6)
        return self._uid_value

    def _show_live(self) -> None:
        """Show the live widget, hide the saved copy (a browser is connected)."""
        beacon = getattr(self, "_beacon", None)
        if beacon is not None and not beacon.value:
            u = self._uid
            beacon.value = (
                f"<style>.hyperseed-live-{u}{{display:flex !important}}"
                f".hyperseed-kept-{u}{{display:none !important}}</style>"
            )

    @property
    def controls(self) -> dict[str, Any]:
        """The ipywidgets controls by name, once :meth:`widget` has built them (setting a
        control's ``value`` drives the scene as a click would)."""
        return dict(self._controls)

    @property
    def view_url(self) -> str | None:
        """The URL the 3-D view's iframe loads (None before :meth:`widget`)."""
        return None if self._viewer is None else self._viewer.src

    # ---------------------------------------------------------------- export
    def screenshot(self, filename: str | os.PathLike | None = None):
        """The current view as an image array (and a PNG file when given)."""
        pl = self.plotter
        if self._viewer is not None and self._attached_mode == "client":
            # the browser draws a client-side view, and the kernel's window is left
            # stale (rendering suppressed): draw it now, offscreen
            suppressed, pl.suppress_rendering = pl.suppress_rendering, False
            try:
                with render_environment():
                    if pl._first_time:
                        pl.show(auto_close=False, jupyter_backend="none")
                    pl.render()
            finally:
                pl.suppress_rendering = suppressed
        return pl.screenshot(filename, return_img=True)

    def export_html(self, filename: str | os.PathLike) -> Path:
        """One self-contained HTML page of the current view (vtk.js: drag to turn),
        framed as the live view (camera, size); it opens from disk with no network and
        starts no server."""
        from ..render.scene_html import write_scene_html

        return write_scene_html(self.plotter, filename, size=self._size)

    @property
    def _size(self) -> tuple[int, int]:
        return (self.window_size[0] * self._columns, self.window_size[1])

    @property
    def render_mode(self) -> str:
        """Where frames are drawn: "server" (the kernel renders each frame offscreen and
        sends it) or "client" (vtk.js turns the scene in the browser: a drag makes no
        round trip; each change ships the geometry).

        ``rendering=None`` means server. Client-side is not the default yet: measured in
        JupyterLab behind jupyter-server-proxy on a machine without a GPU (the browser's
        WebGL in software), its frames came later than the server's (see
        ``benchmarks/bench_latency.py``); with a GPU in the browser it is the faster one.
        Scenes over ``CLIENT_CELLS_MAX`` cells stay on the server even when asked."""
        if self._viewer is not None and self._attached_mode is not None:
            return self._attached_mode
        if self.rendering != "client":
            return "server"
        cells = sum(m.n_cells for shown in self.meshes for m in shown.values())
        return "client" if cells <= CLIENT_CELLS_MAX else "server"

    def _attach_viewer(self) -> None:
        enabled, prefix = self.server_proxy
        kw: dict[str, Any] = {"server_proxy_enabled": enabled}
        if enabled:
            kw["server_proxy_prefix"] = prefix
        with warnings.catch_warnings(), render_environment():
            warnings.simplefilter("ignore", FutureWarning)
            from trame_pyvista.jupyter import Widget, show_trame

            key = server_key()

            def page(viewer, src, iframe_attrs=None, **options):
                # only this page learns the key: the trame client sends it in its hello
                src = f"{src}{'&' if '?' in src else '?'}secret={key}" if key else src
                return Widget(viewer, _with_session_url(src), iframe_attrs=iframe_attrs,
                              **options)  # fmt: skip

            # (trame-vtklocal prints its wasm folder when the server starts: not in a cell)
            with contextlib.redirect_stdout(io.StringIO()):
                self._attached_mode = self.render_mode  # (fixed for this viewer)
                self._viewer = show_trame(
                    self.plotter, mode=self._attached_mode, collapse_menu=True, handler=page,
                    **kw,
                )  # fmt: skip
            if self._attached_mode == "client":  # (its geometry protocol exists now)
                from ..render.scene_html import install_serializers

                install_serializers()
        self._viewer.layout.width = f"{self.window_size[0] * self._columns + 20}px"
        self._viewer.layout.height = f"{self.window_size[1] + 20}px"
        if self._widget is not None:
            self._widget.children = (self._viewer,) + tuple(self._widget.children[1:])

    def _export(self, kind: str) -> None:
        prefix = self._controls["prefix"].value or "hyperseed_view"
        if kind == "png":
            self.screenshot(prefix + ".png")
            msg = prefix + ".png"
        elif kind == "html":
            msg = str(self.export_html(prefix + ".html"))
        else:
            msg = f"{len(self.export_vtk(prefix + '_vtk'))} files in {prefix}_vtk/"
        self._controls["status"].value = f"saved {msg} | {self.status}"

    def png(self) -> bytes:
        """The current view as PNG bytes (the static fallback)."""
        from io import BytesIO

        from PIL import Image

        buf = BytesIO()
        Image.fromarray(self.screenshot()).save(buf, format="PNG")
        return buf.getvalue()

    def kept_scene(self) -> dict[str, str]:
        """The saved copy of the current view, as a notebook output bundle: the
        interactive scene (``text/html``: vtk.js in an ``<iframe srcdoc>``, no network),
        a PNG, and a line of text. It is what a notebook shows once the kernel is gone
        (nbconvert HTML, nbviewer, docs pages, a reopened notebook)."""
        from ..render.scene_html import scene_html, scene_iframe

        u = self._uid
        page = scene_html(self.plotter, title="hyperseed_nb explorer", size=self._size)
        note = (
            '<div style="font:12px sans-serif;color:#555;margin-top:2px">'
            f"Saved view of the explorer: drag to turn. {self.status}</div>"
        )
        html = (
            f'<div class="hyperseed-kept-{u}"><style>.hyperseed-live-{u}{{display:none}}'
            f"</style>{scene_iframe(page, self._size)}{note}</div>"
        )
        return {
            "text/html": html,
            "image/png": base64.b64encode(self.png()).decode("ascii"),
            "text/plain": f"<hyperseed_nb Explorer: {self.status}>",
        }

    def _ipython_display_(self) -> None:
        """Two outputs: the live widget, and its saved copy (:meth:`kept_scene`), kept up
        to date after each change. Until a browser connects to the view, the saved copy
        shows and the widget hides; then the other way round. So a live notebook shows
        the widget, and the same notebook without its kernel shows the scene, still
        turning on a drag."""
        from IPython.display import display

        try:
            display(self.widget())
        except MissingDependencyError as exc:
            print(f"hyperseed_nb: showing the saved view only; {exc}")
        self._kept = display(self.kept_scene(), raw=True, display_id=True)

    def _refresh_kept(self) -> None:
        """Bring the saved copy up to the current view, once changes pause (a scene
        export costs a few tenths of a second: not on every slider step)."""
        if getattr(self, "_kept", None) is None or self._closed:
            return
        try:
            import asyncio

            loop = asyncio.get_running_loop()  # (a kernel runs cells and callbacks in one)
        except RuntimeError:  # no running loop (a script): now
            self._kept.update(self.kept_scene(), raw=True)
            return
        handle = getattr(self, "_kept_timer", None)
        if handle is not None:
            handle.cancel()

        def refresh() -> None:
            self._kept_timer = None
            if not self._closed:
                self._kept.update(self.kept_scene(), raw=True)

        self._kept_timer = loop.call_later(1.5, refresh)

    def close(self) -> None:
        """Release what the explorer holds: its widgets (the notebook's widget registry
        kept them, and through their callbacks the explorer, its plotter and meshes), the
        served view, the plotter, a pending refresh of the saved copy. The trame server
        lives and dies with the kernel."""
        timer = getattr(self, "_kept_timer", None)
        if timer is not None:
            timer.cancel()
        self._kept_timer = self._kept = None
        todo = [self._widget, self._viewer, getattr(self, "_beacon", None)]
        todo += list(self._controls.values())
        seen: set[int] = set()
        while todo:
            w = todo.pop()
            if w is None or id(w) in seen:
                continue
            seen.add(id(w))
            todo.extend(getattr(w, "children", ()) or ())
            todo += [getattr(w, "layout", None), getattr(w, "style", None)]  # (models too)
            with contextlib.suppress(Exception):
                w.close()
        viewer = getattr(self._viewer, "viewer", None)
        with contextlib.suppress(Exception):
            viewer.release_resources()
        _LIVE["views"].discard(self)
        try:
            self.plotter.close()
        finally:
            self._viewer = self._widget = None
            self._controls = {}
            self.meshes, self.frames = [], []
            self._closed = True
