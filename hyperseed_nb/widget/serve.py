"""The explorer as a standalone web app (``hyperseed-nb serve``): trame, vuetify controls.

The scene is the :class:`~hyperseed_nb.widget.explorer.Explorer`'s (its stages, its
meshes replaced by name, its ``set``); only the controls differ from the notebook's:
vuetify widgets served by trame instead of ipywidgets, one per view option the field
draws (chosen from the field's stages as :mod:`.controls` does, so one app serves 2-D
and 3-D fields), and a time slider for a series. The view is rendered on the server
(trame's remote view of the explorer's plotter).

Access
------
The app prints ``http://HOST:PORT/?token=TOKEN`` (``secrets.token_urlsafe``). Every
HTTP request (the page, its scripts and styles, the websocket) passes one check:

- a ``token`` query parameter must be the token;
- without one, the request must carry the cookie the first valid request set
  (``hyperseed_nb_<hash of the token>``, HttpOnly, SameSite=Strict, with no Path so the
  browser keeps it to the folder the page came from, a proxy's prefix included; named
  after the token so two servers on one host keep their own);
- anything else gets 403.

A page request (``/`` or ``index.html``) is answered by a redirect to
``index.html?secret=TOKEN``: the trame client sends ``secret`` as the key of its
websocket hello (wslink's ``authKey`` is the token, so the websocket is refused without
it too) and then takes it out of the address bar. A reload goes through the cookie and
the redirect again, so the browser keeps working after the first visit without the
token staying in the address bar.

Every URL the page uses is relative (trame's ``<base href=".">``; the websocket is the
page's folder + ``ws``), so behind a proxy that strips a path prefix (JupyterHub's
``/user/NAME/proxy/PORT/``) nothing is needed; for a proxy that keeps it
(jupyter-server-proxy's ``/proxy/absolute/PORT/``) give that prefix as ``prefix``.

Ctrl-C (SIGINT) or SIGTERM stops the server: one line, exit status 0 (a stop the user
asked for is a normal end).
"""

from __future__ import annotations

import asyncio
import hashlib
import hmac
import ipaddress
import socket
import sys
from dataclasses import dataclass
from typing import Any

from .._validation import require
from ..errors import ParameterError
from ..render.figure import render_environment
from ..render.view import COLOR_BY, SLICE_CONTENT
from .controls import TOGGLES, region_change

REGION = ("region", "near", "slab_axis", "slab_at", "slab_width")
NONE_MEANS = {"underlay": "none", "underlay_color": "grey"}
"""Select controls whose first item stands for the option's None."""
STATE = "hs_"  # the prefix of this app's state names (apart from the viewer's own)


@dataclass(frozen=True)
class Control:
    """One control of the page, bound to the state name ``hs_<name>``.

    ``kind`` is "slider" (``lo``, ``hi``, ``step``; the option is the value times
    ``scale``), "select" (``items``) or "check".
    """

    name: str
    kind: str
    label: str
    value: Any
    items: tuple = ()
    lo: float = 0.0
    hi: float = 1.0
    step: float = 1.0
    scale: float = 1.0


def controls_of(ex: Any) -> list[Control]:
    """The controls of explorer ``ex``: a time slider for a series, then one per view
    option its field draws (the notebook's set, :func:`.controls.build_controls`)."""
    from ..render.volume import planes

    st, o, placed = ex.pipeline, ex.options, ex.placement
    ctx, drawn = st.ctx, st.drawn_options
    ln = ctx.l_n
    unit = "l_n" if ctx.l_n_given else f"{ln / ctx.h:g}h"  # l_n by default: 2 cells
    out = []
    if st.n_times > 1:
        out.append(Control("time", "slider", "time", ex.time_index, hi=st.n_times - 1))
    if len(st.view_methods) > 1:
        out.append(Control("method", "select", "method", o.method, items=st.view_methods))
    out += [
        Control("spacing", "slider", f"l_s / {unit}", placed.spacing / ln, lo=0.5, hi=10.0,
                step=0.25, scale=ln),
        Control("vertex_radius", "slider", f"r_v / {unit}", placed.vertex_radius / ln, lo=0.5,
                hi=8.0, step=0.25, scale=ln),
        Control("edge_ratio", "slider", "edge ratio", o.edge_ratio, lo=0.5, hi=5.0, step=0.25),
        Control("tube_scale", "slider", "tube scale", o.tube_scale, lo=0.2, hi=2.0, step=0.1),
        Control("color_by", "select", "colour by", o.color_by, items=COLOR_BY),
        Control("fill", "check", "fill the gaps (l_s apart)", placed.fill),
    ]  # fmt: skip
    out += [Control(k, "check", text, getattr(o, k)) for k, text in TOGGLES.items() if k in drawn]
    if "slices" in drawn:
        shown = planes(o, ctx)
        for axis, c in (("x", ctx.x), ("y", ctx.y), ("z", ctx.z)):
            lo, hi = float(c[0]), float(c[-1])
            out += [
                Control(f"show_{axis}", "check", f"{axis} plane", axis in shown),
                Control(axis, "slider", axis, shown.get(axis, lo), lo=lo, hi=hi,
                        step=float(c[1] - c[0])),
            ]  # fmt: skip
    if "slice_content" in drawn:
        out.append(Control("slice_content", "select", "planes show", o.slice_content,
                           items=SLICE_CONTENT))  # fmt: skip
    if "isosurface" in drawn:
        out += [
            Control("iso", "check", "S surface", o.isosurface is not None),
            Control("isosurface", "slider", "S =", o.isosurface or 0.3, lo=0.05, hi=0.6,
                    step=0.05),
        ]  # fmt: skip
    if "region" in drawn:
        kind = o.region if isinstance(o.region, str) else str(o.region[0])
        out += [
            Control("region", "select", "region", kind if kind != "box" else "all",
                    items=("near-lines", "slab", "all")),
            Control("near", "slider", "near / l_n", (o.near or 6 * ln) / ln, lo=2.0, hi=20.0),
            Control("slab_axis", "select", "slab axis", "z", items=("x", "y", "z")),
            Control("slab_at", "slider", "slab at", 0.5, step=0.02),
            Control("slab_width", "slider", "thickness", 0.2, lo=0.02, step=0.02),
        ]  # fmt: skip
    if "underlay" in drawn:
        out += [
            Control("underlay", "select", "under lines", o.underlay or "none",
                    items=("none", "pom", "lic")),
            Control("underlay_color", "select", "LIC colour", o.underlay_color or "grey",
                    items=("grey", "S", "lambda1")),
            Control("polarizer", "slider", "polarisers", o.polarizer, hi=180.0, step=5.0),
            Control("thickness", "slider", "thickness um", o.thickness, lo=0.1, hi=10.0,
                    step=0.05),
            Control("wavelength", "slider", "lambda nm", o.wavelength, lo=400.0, hi=700.0,
                    step=10.0),
        ]  # fmt: skip
    return out


def changes_of(controls: list[Control], values: dict, changed: set[str], ctx: Any) -> dict:
    """The keywords of :meth:`Explorer.set` for the ``changed`` controls, read from all
    controls' ``values`` (a plane's slider and its checkbox, the region's five, and the
    surface's two act together)."""
    out: dict[str, Any] = {}
    for c in controls:
        n = c.name
        if n not in changed:
            continue
        if n in REGION:
            out.update(region_change(ctx, *(values[k] for k in REGION)))
        elif n in ("x", "y", "z") or n in ("show_x", "show_y", "show_z"):
            axis = n[-1]
            out[axis] = float(values[axis]) if values[f"show_{axis}"] else None
        elif n in ("iso", "isosurface"):
            out["isosurface"] = float(values["isosurface"]) if values["iso"] else None
        elif n in NONE_MEANS:
            out[n] = None if values[n] == NONE_MEANS[n] else values[n]
        elif n == "time":
            out[n] = int(values[n])
        elif c.kind == "slider":
            out[n] = float(values[n]) * c.scale
        else:
            out[n] = values[n]
    return out


class _Attached:
    """What :class:`~.view.TrameView` renders through once a browser view is attached
    (``viewer.update()`` renders the plotter and pushes the picture)."""

    def __init__(self, view: Any) -> None:
        self.viewer = view


def cookie_name(token: str) -> str:
    """The name of the cookie that carries ``token`` (after the token, not the token)."""
    return "hyperseed_nb_" + hashlib.sha256(token.encode()).hexdigest()[:12]


def guard(token: str, root: str = "/"):
    """The aiohttp middleware that answers 403 to a request without the token (see the
    module's docstring); ``root`` is the path of the page's folder on this server."""
    from aiohttp import web

    name = cookie_name(token)
    pages = {root, root + "index.html"}

    def same(given: str | None) -> bool:
        return given is not None and hmac.compare_digest(given.encode(), token.encode())

    @web.middleware
    async def check(request: Any, handler: Any) -> Any:
        given = request.query.get("token")
        if not (same(given) if given is not None else same(request.cookies.get(name))):
            raise web.HTTPForbidden(
                text="403: open the URL hyperseed-nb serve printed (with its ?token=...).\n"
            )
        if request.path in pages and "secret" not in request.query:
            query = request.query.copy()
            query.pop("token", None)
            query["secret"] = token
            response: Any = web.HTTPFound("index.html?" + _query(query))
        else:
            response = await handler(request)
        if given is not None:  # (no Path: the browser keeps it to the page's folder)
            response.headers.add("Set-Cookie", f"{name}={token}; HttpOnly; SameSite=Strict")
        if isinstance(response, web.HTTPException):
            raise response
        return response

    return check


async def _no_launcher(request: Any) -> Any:
    """The trame client first asks a session launcher at ``paraview/`` (the static files
    answer 405, an error in the browser's console); "none" (200, ``null``) sends it to the
    page's own websocket at once."""
    from aiohttp import web

    return web.json_response(None)


def _query(query: Any) -> str:
    from urllib.parse import urlencode

    return urlencode(list(query.items()))


class App:
    """The explorer of ``ds`` as a trame app with vuetify controls.

    Parameters
    ----------
    ds : xarray.Dataset
        The field (2-D or 3-D, one snapshot or a series).
    token : str
        The access token (the URL's ``token``, the cookie, wslink's key).
    prefix : str
        The path the app is served under ("/", or a proxy's prefix it keeps).
    title : str
        Shown in the page's toolbar.
    **options
        Initial view options (of :class:`~hyperseed_nb.render.View`).
    """

    def __init__(self, ds: Any, *, token: str, prefix: str = "/", title: str = "",
                 **options: Any) -> None:  # fmt: skip
        from .explorer import Explorer

        for mod in ("trame", "trame_vuetify", "trame_vtk", "trame_pyvista"):
            require(mod, extra="widget", purpose="hyperseed-nb serve")
        self.token, self.prefix, self.title = token, _checked_prefix(prefix), title
        with render_environment():
            self.explorer = Explorer(ds, **options)
        self.controls = controls_of(self.explorer)
        self._applied = {c.name: c.value for c in self.controls}
        self._dirty = False
        self._task: asyncio.Future | None = None
        self.url: str | None = None
        self.server = self._server()
        self._ui()

    def _server(self) -> Any:
        from trame.app import get_server

        server = get_server(name="hyperseed_nb_serve", client_type="vue3")
        parser = server.cli
        # trame reads its options from sys.argv: keep it to ours (the command's own flags,
        # --port and --host, would otherwise reach it twice)
        parse = parser.parse_known_args
        parser.parse_known_args = lambda args=None, namespace=None: parse(args or [], namespace)
        parser.set_defaults(authKey=self.token)
        server.controller.on_server_bind.add(self._bind)
        server.controller.on_server_ready.add(self._ready)
        server.state.change(*(STATE + c.name for c in self.controls))(self._changed)
        return server

    def _ui(self) -> None:
        from trame.ui.vuetify3 import SinglePageWithDrawerLayout
        from trame.widgets import html
        from trame.widgets import vuetify3 as v
        from trame_pyvista.widgets import PyVistaRemoteView

        state = self.server.state
        state[STATE + "status"] = self.explorer.status
        with SinglePageWithDrawerLayout(self.server, width=340) as layout:
            layout.title.set_text(f"hyperseed_nb {self.title}")
            with layout.drawer, v.VContainer(classes="pa-3"):
                for c in self.controls:
                    common = {"v_model": (STATE + c.name, c.value), "label": c.label,
                              "density": "compact", "hide_details": True}  # fmt: skip
                    if c.kind == "slider":
                        with v.VSlider(min=c.lo, max=c.hi, step=c.step, classes="my-2",
                                       **common):  # fmt: skip
                            with v.Template(v_slot_append=True):  # the value, readable
                                html.Span(_shown(c.name), classes="text-body-2")
                    elif c.kind == "select":
                        v.VSelect(items=(list(c.items),), classes="my-2", **common)
                    else:
                        v.VCheckbox(**common)
            with layout.content, v.VContainer(fluid=True, classes="pa-0 fill-height"):
                with render_environment():
                    view = PyVistaRemoteView(self.explorer.plotter)
            layout.footer.clear()  # (trame's credits: the status line instead)
            with layout.footer:
                html.Div(_shown("status"), classes="text-caption")
        # the explorer's renders go through the view: one render, pushed to the page
        self.explorer._viewer = _Attached(view)

    # ------------------------------------------------------------ changes
    def _changed(self, **_state: Any) -> None:
        self._dirty = True
        if self._task is None or self._task.done():
            self._task = asyncio.ensure_future(self._settle())

    async def _settle(self) -> None:
        """Apply the controls once they stop moving: a dragged slider's values within
        50 ms of each other make one update, of the last value."""
        while self._dirty:
            self._dirty = False
            await asyncio.sleep(0.05)
            if not self._dirty:
                self.apply()

    def apply(self) -> None:
        """Update the scene to the controls' values (an error goes to the status line)."""
        state = self.server.state
        values = {c.name: state[STATE + c.name] for c in self.controls}
        changed = {n for n, value in values.items() if value != self._applied[n]}
        if not changed:
            return
        self._applied = values
        ex = self.explorer
        try:
            ex.set(**changes_of(self.controls, values, changed, ex.pipeline.ctx))
            status = ex.status
        except Exception as exc:  # the page stays alive; the message says what to change
            status = f"error: {exc}"
        with state:
            state[STATE + "status"] = status
            state[STATE + "fill"] = self._applied["fill"] = ex.placement.fill

    # ------------------------------------------------------------ serving
    def _bind(self, web_server: Any) -> None:
        """Before wslink starts: every request through :func:`guard`; under a kept
        prefix, wslink's routes moved below it."""
        from aiohttp import web

        app = web_server.app
        app.router.add_post("/paraview/", _no_launcher)
        if self.prefix == "/":
            app.middlewares.append(guard(self.token))
            return
        # wslink adds its static routes at start: add them to the inner app now
        app.add_routes(web_server._default_routes)
        web_server._default_routes = []
        outer = web.Application(middlewares=[guard(self.token, self.prefix)])
        outer.add_subapp(self.prefix.rstrip("/"), app)
        web_server.set_app(outer)

    def _ready(self, **_state: Any) -> None:
        asyncio.get_running_loop().set_exception_handler(_quiet_disconnects)
        host = self.host
        if host in ("0.0.0.0", "::", ""):  # (every interface: name one that reaches it)
            host = socket.gethostname()
        if ":" in host:
            host = f"[{host}]"
        self.url = f"http://{host}:{self.server.port}{self.prefix}?token={self.token}"
        print(f"hyperseed-nb serve: {self.url}", flush=True)
        print("(Ctrl-C stops it)", flush=True)

    def run(self, *, host: str = "127.0.0.1", port: int = 8080) -> int:
        """Serve until Ctrl-C (SIGINT) or SIGTERM; returns the exit status (0).

        Raises
        ------
        OSError
            The port cannot be listened on (in use, or not allowed).
        """
        self.host = host
        if not is_loopback(host):
            print(
                f"hyperseed-nb serve: warning: listening on {host}, reachable from other "
                "machines; the URL's token is the only protection.",
                file=sys.stderr,
                flush=True,
            )
        try:
            with render_environment():
                self.server.start(port=port, host=host, open_browser=False, timeout=0,
                                  show_connection_info=False)  # fmt: skip
        except OSError as e:
            raise OSError(
                f"cannot listen on {host}:{port} ({e.strerror or e}); choose another port "
                "with --port (0 picks a free one)."
            ) from None
        finally:
            self.explorer.close()
        print("hyperseed-nb serve: stopped.", flush=True)
        return 0


def _quiet_disconnects(loop: Any, context: dict) -> None:
    """The event loop's error report, without the ones of a browser tab that went away
    while wslink wrote to it (a closed tab is a normal end, not "Task exception was
    never retrieved" and a traceback on stderr)."""
    if isinstance(context.get("exception"), ConnectionResetError):
        return
    loop.default_exception_handler(context)


def _shown(name: str) -> str:
    """The page's text of state ``name`` (a Vue template)."""
    return "{{ " + STATE + name + " }}"


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback addresses (127.0.0.0/8, ::1)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _checked_prefix(prefix: str) -> str:
    if not prefix.startswith("/") or any(c in prefix for c in "?#"):
        raise ParameterError(
            f"--prefix is the URL path the proxy forwards, e.g. /user/NAME/proxy/absolute/8080/; "
            f"got {prefix!r}."
        )
    return prefix.rstrip("/") + "/"


__all__ = ["App", "Control", "changes_of", "controls_of", "cookie_name", "guard", "is_loopback"]
