import os
import re
import socket
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

pytest.importorskip("pyvista")
pytest.importorskip("ipywidgets")
pytest.importorskip("trame_pyvista")
from hyperseed_nb.widget import Explorer, explore, proxy_settings  # noqa: E402

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def square():
    return datasets.many_defect_square(times=(10.0, 80.0))


def _mesh(ex, name, panel=0):
    """The mesh shown under ``name`` (None when that actor is absent from the renderer)."""
    if name not in ex.plotter.renderers[panel].actors:
        assert name not in ex.meshes[panel]
        return None
    return ex.meshes[panel][name]


def test_spacing_change_replaces_the_lines_actor(square):
    ex = Explorer(square, time=-1, window_size=(300, 300))
    before = _mesh(ex, "tubes")
    n_before = len(ex.frames[0].lines)
    ex.set(spacing=0.5 * ex.pipeline.ctx.default_spacing)
    after = _mesh(ex, "tubes")
    assert after is not before and after.n_points != before.n_points
    assert len(ex.frames[0].lines) > n_before
    # the scene is updated in place: the same plotter, still one tubes actor
    assert list(ex.plotter.renderers[0].actors).count("tubes") == 1
    assert "lines" in ex.status and "ms" in ex.status
    ex.close()


def test_meshes_swapped_in_place_draw_what_a_fresh_explorer_draws(square):
    """A spacing change gives the tubes actor its new mesh and colour range in place (no
    new actor, lookup table or scalar bar); the picture is the one a new explorer with
    those options draws. A colour change restyles: a new actor."""
    import numpy as np

    ex = Explorer(square, time=-1, window_size=(300, 300))
    actor = ex.plotter.renderers[0].actors["tubes"]
    sp = 1.5 * ex.pipeline.ctx.default_spacing
    ex.set(spacing=sp)
    assert ex.plotter.renderers[0].actors["tubes"] is actor
    assert actor.mapper.GetInput() is ex.meshes[0]["tubes"]
    fresh = Explorer(square, time=-1, window_size=(300, 300), spacing=sp)
    a, b = ex.screenshot().astype(int), fresh.screenshot().astype(int)
    assert np.mean(np.any(np.abs(a - b) > 30, axis=-1)) < 0.002
    ex.set(color_by="c_l")
    assert ex.plotter.renderers[0].actors["tubes"] is not actor
    fresh.close()
    ex.close()


def test_time_change_updates_defects(square):
    ex = Explorer(square, time=0, window_size=(300, 300))
    n0 = len(ex.frames[0].defects)
    m0 = _mesh(ex, "defects")
    ex.set(time=1)
    n1 = len(ex.frames[0].defects)
    assert n1 < n0  # coarsening
    assert _mesh(ex, "defects").n_points < m0.n_points
    assert "t = 80" in ex.status
    ex.close()


def test_methods_toggles_and_compare(square):
    ex = Explorer(square, time=-1, window_size=(300, 300))
    ex.set(method="glyphs")
    assert _mesh(ex, "tubes") is None and _mesh(ex, "glyphs") is not None
    ex.set(method="boundary", show_template=True, show_seeds=True, show_outline=False)
    assert _mesh(ex, "template") is not None and _mesh(ex, "seeds") is not None
    assert _mesh(ex, "outline") is None
    ex.set(color_by="c_p")
    assert "c_p" in _mesh(ex, "tubes").point_data
    ex.set(compare="topological")
    assert len(ex.plotter.renderers) == 2
    assert _mesh(ex, "tubes", 1) is not None
    img = ex.screenshot()
    assert img.shape[1] == 600
    with pytest.raises(hs.ParameterError):
        ex.set(method="spiral")
    ex.close()


def test_exports_and_static_fallback(square, tmp_path, monkeypatch):
    ex = Explorer(square, time=-1, window_size=(300, 300))
    img = ex.screenshot(tmp_path / "v.png")
    assert (tmp_path / "v.png").exists() and img.std() > 10  # not blank
    html = ex.export_html(tmp_path / "v.html")
    assert html.stat().st_size > 10_000 and "vtk" in html.read_text()[:200000].lower()
    files = ex.export_vtk(tmp_path / "vtk")
    assert any(f.name == "tubes.vtp" for f in files)
    # a cell shows the live widget and its saved copy: a kernel-free scene and a PNG
    shown = []
    monkeypatch.setattr("IPython.display.display", lambda obj, **kw: shown.append((obj, kw)))
    ex._ipython_display_()
    assert shown[0][0] is ex.widget()
    kept, how = shown[1]
    assert how == {"raw": True, "display_id": True}
    assert kept["image/png"] and "<iframe srcdoc=" in kept["text/html"]
    assert f"hyperseed-kept-{ex._uid}" in kept["text/html"]
    assert f"hyperseed-live-{ex._uid}" in ex.widget()._dom_classes
    ex._show_live()  # a browser connected: the widget shows, the saved copy hides
    assert f".hyperseed-kept-{ex._uid}{{display:none" in ex._beacon.value
    static = explore(square, static=True, time=-1, window_size=(200, 200))
    assert static.data[:8] == b"\x89PNG\r\n\x1a\n"
    ex.close()


def test_widget_controls_drive_the_scene(square):
    ex = Explorer(square, time=-1, window_size=(300, 300))
    w = ex.widget()
    c = ex.controls
    assert {"method", "spacing", "time", "play", "color_by", "status"} <= set(c)
    n = len(ex.frames[0].lines)
    c["spacing"].value = c["spacing"].value / 2
    assert len(ex.frames[0].lines) > n
    assert c["fill"].value is True  # the default placement fills the gaps
    n = len(ex.frames[0].lines)
    c["fill"].value = False  # the paper's method alone: the template's lines only
    assert ex.options.fill is False and len(ex.frames[0].lines) != n
    c["method"].value = "glyphs"
    assert ex.options.method == "glyphs"
    assert re.search(r"glyphs", c["status"].value)
    assert w.children and ex.view_url is not None
    assert ex.view_url.startswith("http")
    ex.close()


def test_proxy_settings(monkeypatch):
    monkeypatch.delenv("JUPYTERHUB_SERVICE_PREFIX", raising=False)
    monkeypatch.delenv("PYVISTA_TRAME_SERVER_PROXY_PREFIX", raising=False)
    assert proxy_settings() == (False, None)
    assert proxy_settings(True) == (True, "/proxy/")
    assert proxy_settings("/x/proxy") == (True, "/x/proxy/")
    monkeypatch.setenv("JUPYTERHUB_SERVICE_PREFIX", "/user/ada/")
    assert proxy_settings() == (True, "/user/ada/proxy/")
    assert proxy_settings(False) == (False, None)


def _listening(port):
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


@pytest.mark.slow
def test_no_server_left_after_kernel_shutdown(tmp_path):
    jc = pytest.importorskip("jupyter_client")
    km = jc.KernelManager()
    km.start_kernel(cwd=str(tmp_path), env={**os.environ, "PYTHONPATH": os.getcwd()})
    kc = km.client()
    kc.start_channels()
    kc.wait_for_ready(timeout=60)
    code = textwrap.dedent("""
        import re
        from hyperseed_nb import datasets
        from hyperseed_nb.widget import Explorer
        ex = Explorer(datasets.two_defect_disk(), window_size=(200, 200))
        w = ex.widget()
        print("PORT", re.search(r":(\\d+)/", ex.view_url).group(1))
    """)
    kc.execute(code)
    port = None
    deadline = time.time() + 240
    while time.time() < deadline and port is None:
        msg = kc.get_iopub_msg(timeout=240)
        if msg["msg_type"] == "stream":
            m = re.search(r"PORT (\d+)", msg["content"]["text"])
            if m:
                port = int(m.group(1))
        if msg["msg_type"] == "error":
            pytest.fail("\n".join(msg["content"]["traceback"]))
    assert port is not None and _listening(port)
    pid = km.provisioner.process.pid
    kc.stop_channels()
    km.shutdown_kernel(now=False)
    time.sleep(1.0)
    assert not _listening(port)
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True)
    assert out.stdout.strip() == ""
    assert sys.platform != "win32"


def test_missing_widget_extras_give_a_message_and_a_picture(monkeypatch, capsys):
    import hyperseed_nb.widget.explorer as mod
    from hyperseed_nb._validation import require as real_require
    from hyperseed_nb.errors import MissingDependencyError

    def fake_require(module, *, extra, purpose):
        if module.startswith("trame"):
            raise MissingDependencyError(
                f"{purpose} needs {module}: pip install 'hyperseed-nb[{extra}]'"
            )
        return real_require(module, extra=extra, purpose=purpose)

    monkeypatch.setattr(mod, "require", fake_require)
    out = explore(datasets.two_defect_disk(), window_size=(200, 200))
    text = capsys.readouterr().out
    assert "static picture" in text and "hyperseed-nb[widget]" in text
    assert out.data[:4] == b"\x89PNG"


def test_compare_toggles_do_not_leak_plotters_and_bad_values_change_nothing(square):
    from pyvista.plotting.plotter import _ALL_PLOTTERS  # pyvista's registry of open plotters

    ex = Explorer(square, window_size=(120, 120))
    before = len(_ALL_PLOTTERS)
    for _ in range(6):
        ex.set(compare="uniform")
        ex.set(compare=None)
    assert len(_ALL_PLOTTERS) == before  # each toggle closed the plotter it replaced
    options = ex.options
    with pytest.raises(hs.ParameterError, match="compare must be one of"):
        ex.set(compare="foo")
    with pytest.raises(hs.ParameterError, match="time must be a snapshot index"):
        ex.set(time=float("nan"))
    with pytest.raises(TypeError, match="unexpected keyword"):
        ex.set(spacnig=0.02)
    assert ex.options == options and ex.compare is None
    ex.set(spacing=0.02)  # still works after the refused changes
    ex.close()
    with pytest.raises(hs.ParameterError, match="closed"):
        ex.set(spacing=0.03)


def test_one_private_wasm_folder_and_the_environment_left_as_it_was(square, monkeypatch):
    import stat

    from hyperseed_nb.render import figure

    monkeypatch.delenv("VTK_WASM_DIR_OVERRIDE", raising=False)
    before = dict(os.environ)
    a = Explorer(square, window_size=(100, 100))
    b = Explorer(square, window_size=(100, 100))
    hs.plot(square, window_size=(100, 100))
    assert dict(os.environ) == before  # nothing added or changed
    folder = figure._wasm_dir()
    assert figure._wasm_dir() == folder  # one per process
    assert stat.S_IMODE(os.stat(folder).st_mode) == 0o700
    a.close()
    b.close()


HELLO = textwrap.dedent("""
    import asyncio, re, sys
    import msgpack, aiohttp
    from wslink.chunking import UnChunker, generate_chunks
    from hyperseed_nb import datasets
    from hyperseed_nb.widget import Explorer

    async def hello(port, secret):
        # wslink's handshake, as a websocket client on this machine would send it
        async with aiohttp.ClientSession() as s, s.ws_connect(f"ws://127.0.0.1:{port}/ws") as ws:
            msg = {"wslink": "1.0", "id": "system:c0:0", "method": "wslink.hello",
                   "args": [{"secret": secret}], "kwargs": {}}
            for chunk in generate_chunks(msgpack.packb(msg), 512000):
                await ws.send_bytes(chunk)
            un = UnChunker()
            while True:
                m = await asyncio.wait_for(ws.receive(), 20)
                full = un.process_chunk(m.data)
                if full is not None:
                    return full if isinstance(full, dict) else msgpack.unpackb(full)

    ex = Explorer(datasets.two_defect_disk().isel(t=-1), window_size=(150, 150))
    ex.widget()
    url = ex.view_url
    port = int(re.search(r":(\\d+)/", url).group(1))
    key = re.search(r"[?&]secret=([^&]+)", url).group(1)
    print("KEY", key)
    print("DEFAULT", asyncio.run(hello(port, "wslink-secret")))
    print("OWN", asyncio.run(hello(port, key)))
""")


@pytest.mark.slow
def test_view_server_refuses_the_public_default_key():
    """Another local user (a websocket client with wslink's public default key) is
    refused; the page's own client, with the key from its URL, is let in. In a fresh
    process, as in a kernel: the server starts with the explorer."""
    pytest.importorskip("aiohttp")
    pytest.importorskip("msgpack")
    r = subprocess.run([sys.executable, "-c", HELLO], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    out = dict(
        line.split(" ", 1) for line in r.stdout.splitlines() if line[:3] in ("KEY", "DEF", "OWN")
    )
    assert out["KEY"] != "wslink-secret" and len(out["KEY"]) >= 24
    assert "Authentication failed" in out["DEFAULT"]
    assert "clientID" in out["OWN"]


def test_the_pom_view_and_its_microscope_controls(square):
    ex = Explorer(square, time=-1, window_size=(200, 200))
    ex.widget()
    c = ex.controls
    assert {"underlay", "polarizer", "thickness", "wavelength"} <= set(c)
    c["underlay"].value = "pom"
    first = ex._shown["underlay"].point_data["underlay"].copy()
    c["polarizer"].value = 45.0  # the crossed polarisers turned together
    turned = ex._shown["underlay"].point_data["underlay"]
    assert ex.options.polarizer == 45.0 and np.nanmax(np.abs(turned - first)) > 0.1
    c["thickness"].value = 3.0
    assert ex.options.thickness == 3.0
    c["underlay"].value = "lic"
    assert "underlay" in ex.plotter.renderer.actors
    c["underlay_color"].value = "S"  # the texture coloured by the order
    assert ex._shown["underlay"].point_data["underlay"].shape[1] == 3
    c["underlay"].value = "none"
    assert "underlay" not in ex.plotter.renderer.actors
    ex.close()


def test_a_closed_explorer_frees_what_it_held(square):
    """Issue 33, item 11: the widget registry kept every closed explorer alive (through
    its controls' callbacks), with its plotter and meshes."""
    import gc
    import weakref

    refs = []
    for _ in range(3):
        ex = Explorer(square, time=-1, window_size=(200, 200))
        ex.widget()
        ex.close()
        refs.append(weakref.ref(ex))
        del ex
    gc.collect()
    assert [r() for r in refs] == [None, None, None]
