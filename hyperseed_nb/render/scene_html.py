"""One self-contained HTML page of a pyvista scene: vtk.js, offline, framed as shown.

Why not ``plotter.trame.export_html``: it starts the kernel's trame server (which prints
its wasm folder and, without ``VTK_WASM_DIR_OVERRIDE``, tries to download VTK.wasm), and
its serializer drops what makes a scene look as it did: the camera's parallel projection
and scale (a 2-D field opened as a small disk far away) and the colour bars' places
(every bar drawn at the same spot). Here the scene is serialized with trame-vtk's own
serializers, without a server; the camera and bars are restored from the VTK objects; the
page refuses every network request by its content security policy, so it opens from
``file://``, e-mail or a docs page with no network.
"""

from __future__ import annotations

import base64
import html
import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any

from .._validation import require

# Nothing leaves the page: scripts and styles are inline, data come from data:/blob: URLs.
CSP = (
    "default-src 'none'; script-src 'unsafe-inline' 'unsafe-eval' blob:; "
    "style-src 'unsafe-inline'; img-src data: blob:; font-src data:; "
    "connect-src data: blob:; worker-src blob:"
)
# vtk.js's viewer adds favicon links to kitware.github.io; the policy blocks them, and
# this keeps the blocked requests (console errors) from being made at all.
_FAVICONS = 'Mc=document.querySelector("head");'


def _scene_state(plotter: Any) -> dict:
    """The vtk.js scene of the plotter's render window, with its arrays."""
    require("trame_vtk", extra="widget", purpose="An HTML scene")
    from trame_vtk.modules.vtk.protocols.local_rendering import vtkWebLocalRendering
    from vtkmodules.vtkWebCore import vtkWebApplication

    class _Serializer(vtkWebLocalRendering):
        """trame-vtk's geometry protocol, used directly (no server, no websocket)."""

        def __init__(self, app: Any) -> None:
            super().__init__()
            self._own_app = app

        @property
        def app(self) -> Any:
            return self._own_app

    app = vtkWebApplication()
    app.SetImageEncoding(0)
    plotter.render()
    view_id = str(app.GetObjectIdMap().GetGlobalId(plotter.render_window))
    protocol = _Serializer(app)
    install_serializers()
    return protocol.get_standalone_state(view_id)


def install_serializers() -> None:
    """trame-vtk's serializers for cameras and colour bars, completed: a camera keeps its
    parallel projection, scale and view angle, a colour bar its place and size (VTK's
    normalized viewport coordinates become vtk.js's [-1, 1] box; trame-vtk puts every bar
    at one fixed spot). Used for exported pages and for client-side views alike. Called
    after a geometry protocol is made, since making one resets the registry."""
    from trame_vtk.modules.vtk.serializers import actors, registry, render_windows

    def camera(parent, cam, obj_id, context, depth):
        out = render_windows.camera_serializer(parent, cam, obj_id, context, depth)
        out["properties"].update(
            parallelProjection=bool(cam.GetParallelProjection()),
            parallelScale=cam.GetParallelScale(),
            viewAngle=cam.GetViewAngle(),
        )
        return out

    def bar(parent, actor, actor_id, context, depth):
        out = actors.scalar_bar_actor_serializer(parent, actor, actor_id, context, depth)
        if out:
            (x, y), (w, h) = actor.GetPosition(), actor.GetPosition2()
            out["properties"].update(
                automated=False, boxPosition=[2 * x - 1, 2 * y - 1], boxSize=[2 * w, 2 * h]
            )
        return out

    for name in ("vtkCamera", "vtkOpenGLCamera"):
        registry.register_instance_serializer(name, camera)
    registry.register_instance_serializer("vtkScalarBarActor", bar)


def scene_html(plotter: Any, *, title: str = "hyperseed_nb scene", size=None) -> str:
    """The plotter's scene as one HTML page (vtk.js; drag to turn, scroll to zoom).

    Parameters
    ----------
    plotter : pyvista.Plotter
        The scene, as framed now (camera, colour bars).
    title : str
        The page's title.
    size : (int, int), optional
        The view's size in pixels; by default it fills the page.

    Returns
    -------
    str
        The page. It needs no network and no server: open it from disk.
    """
    from trame_vtk.tools.vtksz2html import HTML_VIEWER_PATH

    state = _scene_state(plotter)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("index.json", json.dumps(state), compress_type=zipfile.ZIP_DEFLATED)
    data = base64.b64encode(buf.getvalue()).decode("ascii")
    viewer = HTML_VIEWER_PATH.read_text(encoding="utf-8").replace(_FAVICONS, "Mc=null;", 1)
    w, h = ("100%", "100%") if size is None else (f"{int(size[0])}px", f"{int(size[1])}px")
    style = f".content{{width:{w};height:{h};position:relative}}"
    head = (
        f'<meta http-equiv="Content-Security-Policy" content="{CSP}" />\n'
        f"<title>{html.escape(title)}</title>\n<style>{style}</style>\n"
    )
    loader = (
        '<div class="content"></div>\n<script>\nfunction loadDataSet() {\n'
        "  const container = document.querySelector('.content');\n"
        f'  OfflineLocalView.load(container, {{ base64Str: "{data}" }});\n}}\n</script>\n'
    )
    viewer = viewer.replace("<title>VTK.js | Example - OfflineLocalView</title>", "", 1)
    viewer = viewer.replace("</head>", head + "</head>", 1)
    return viewer.replace("</body>", loader + "</body>", 1)


def write_scene_html(
    plotter: Any, path: str | os.PathLike, *, title: str | None = None, size=None
) -> Path:
    """Write :func:`scene_html` to ``path`` (UTF-8) and return the path."""
    path = Path(path)
    page = scene_html(plotter, title=title or path.stem, size=size)
    path.write_text(page, encoding="utf-8")
    return path


def scene_iframe(page: str, size, *, css_class: str = "hyperseed-scene") -> str:
    """The page inside an ``<iframe srcdoc>``: what a notebook output holds to stay
    interactive once the kernel is gone (nbconvert, nbviewer, docs pages)."""
    w, h = int(size[0]), int(size[1])
    return (
        f'<div class="{css_class}"><iframe srcdoc="{html.escape(page, quote=True)}" '
        f'width="{w + 4}" height="{h + 4}" style="border:0" '
        'title="interactive scene (drag to turn)"></iframe></div>'
    )
