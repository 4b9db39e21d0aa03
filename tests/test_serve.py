"""``hyperseed-nb serve``: the token check, the loopback bind, a reverse proxy's prefix
(in headless Chromium where it exists), the time slider of a series and Ctrl-C.

The server runs as a subprocess (``python -m hyperseed_nb.cli serve ... --port 0``) on
the built-in ``two_defect_disk`` (three snapshots: the page has a time slider).
"""

from __future__ import annotations

import asyncio
import io
import os
import re
import shutil
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("aiohttp")
pytest.importorskip("trame")
pytest.importorskip("trame_pyvista")
from aiohttp import web  # noqa: E402

from hyperseed_nb import cli  # noqa: E402
from hyperseed_nb.widget import serve  # noqa: E402

from .serve_helpers import ROOT, Server, StrippingProxy, get, hello, listening  # noqa: E402

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


# ------------------------------------------------------------------ fast: the check itself
@pytest.fixture
def guarded():
    """An aiohttp app behind :func:`serve.guard` with a page and an asset, and a client."""

    async def page(request):
        return web.Response(text="the page")

    def make(root: str = "/"):
        app = web.Application(middlewares=[serve.guard("T0k-en_", root)])
        app.router.add_get(root, page)
        app.router.add_get(root + "index.html", page)
        app.router.add_get(root + "assets/app.js", page)
        return app

    return make


async def _fetch(app, path, cookies=None):
    from aiohttp.test_utils import TestClient, TestServer

    async with TestClient(TestServer(app), cookies=cookies) as client:
        r = await client.get(path, allow_redirects=False)
        return r.status, r.headers, await r.text()


def test_guard_refuses_without_the_token(guarded):
    name = serve.cookie_name("T0k-en_")
    for path in ("/", "/index.html", "/assets/app.js", "/?token=wrong", "/assets/app.js?token=T"):
        status, _, body = asyncio.run(_fetch(guarded(), path))
        assert status == 403, path
        assert "page" not in body
    wrong = {name: "wrong"}
    assert asyncio.run(_fetch(guarded(), "/assets/app.js", wrong))[0] == 403
    # a right token: the page is a redirect carrying wslink's key, and sets the cookie
    status, headers, _ = asyncio.run(_fetch(guarded(), "/?token=T0k-en_&x=1"))
    assert status == 302
    assert headers["Location"] == "index.html?x=1&secret=T0k-en_"
    cookie = headers["Set-Cookie"]
    assert cookie == f"{name}=T0k-en_; HttpOnly; SameSite=Strict"  # no Path: the page's folder
    # with the cookie: assets, and the page again (a reload) through the redirect
    good = {name: "T0k-en_"}
    assert asyncio.run(_fetch(guarded(), "/assets/app.js", good))[::2] == (200, "the page")
    assert asyncio.run(_fetch(guarded(), "/index.html", good))[0] == 302
    assert asyncio.run(_fetch(guarded(), "/index.html?secret=T0k-en_", good))[0] == 200
    # under a kept prefix, the page is the prefix's folder
    status, headers, _ = asyncio.run(_fetch(guarded("/p/app/"), "/p/app/?token=T0k-en_"))
    assert status == 302 and headers["Location"].startswith("index.html?")


def test_loopback_names():
    assert serve.is_loopback("127.0.0.1") and serve.is_loopback("::1")
    assert serve.is_loopback("localhost") and serve.is_loopback("127.0.0.2")
    assert not serve.is_loopback("0.0.0.0") and not serve.is_loopback("192.168.1.4")


def test_a_closed_tab_is_not_an_error():
    """wslink writing to a tab that closed raises ConnectionResetError in a task nobody
    awaits: not reported; any other task error still is."""
    import aiohttp

    seen = []
    loop = type("Loop", (), {"default_exception_handler": lambda self, c: seen.append(c)})()
    gone = aiohttp.ClientConnectionResetError("Cannot write to closing transport")
    serve._quiet_disconnects(loop, {"message": "Task exception", "exception": gone})
    assert seen == []
    other = {"message": "Task exception", "exception": ValueError("a bug")}
    serve._quiet_disconnects(loop, other)
    assert seen == [other]


def test_builtin_names():
    from hyperseed_nb.cli_serve import builtin_datasets

    names = set(builtin_datasets())
    assert {"two_defect_disk", "saturn_ring", "wedge_line", "analytic_defects"} <= names
    assert not names & {"simulate", "true_lines", "filament_image"}  # (not datasets by name)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["serve", "no_such_dataset_or_file"], "neither a file or folder nor a built-in"),
        (["serve", "two_defect_disk", "--port", "http"], "--port takes a TCP port"),
        (["serve", "two_defect_disk", "--port", "70000"], "--port takes a TCP port"),
        (["serve", "two_defect_disk", "--prefix", "app/"], "--prefix is the URL path"),
        (["serve", "two_defect_disk", "--l-n", "0.1"], "has its own l_n"),
    ],
)
def test_bad_arguments_are_one_line(argv, message, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hyperseed-nb serve: error:"), err
    assert message in err


def test_series_folder_has_a_time_slider(tmp_path):
    """A folder of VTK snapshots opens as a series: the app's first control is a time
    slider over its snapshots; one snapshot has none."""
    import hyperseed_nb as hs
    from hyperseed_nb.cli_serve import open_source
    from hyperseed_nb.widget.explorer import Explorer

    ds = hs.datasets.two_defect_disk()  # three snapshots
    hs.io.write_field(ds, tmp_path / "snap.vti")  # snap_0000.vti, ... one per snapshot
    assert len(list(tmp_path.glob("snap_*.vti"))) == ds.sizes["t"] > 1
    series = open_source(str(tmp_path))
    assert series.sizes["t"] == ds.sizes["t"]
    ex = Explorer(series, window_size=(64, 64))
    try:
        first = serve.controls_of(ex)[0]
        last = ds.sizes["t"] - 1
        assert (first.name, first.kind, first.lo, first.hi) == ("time", "slider", 0, last)
        assert serve.changes_of([first], {"time": 1}, {"time"}, ex.pipeline.ctx) == {"time": 1}
    finally:
        ex.close()
    one = Explorer(series.isel(t=0), window_size=(64, 64))
    try:
        assert "time" not in {c.name for c in serve.controls_of(one)}
    finally:
        one.close()


def test_controls_follow_the_field():
    """One control list for 2-D and 3-D: a 3-D field gets the planes, the S surface and
    the region, a 2-D one the out-of-plane shading; their changes reach the view."""
    import hyperseed_nb as hs
    from hyperseed_nb.widget.explorer import Explorer

    vol = Explorer(hs.datasets.wedge_line(n=24), window_size=(64, 64))
    try:
        controls = serve.controls_of(vol)
        names = {c.name for c in controls}
        assert {"show_x", "x", "iso", "isosurface", "region", "slab_at"} <= names
        assert "show_out_of_plane" not in names and "time" not in names
        values = {c.name: c.value for c in controls}
        values.update(show_x=False, iso=True, isosurface=0.25, region="slab", slab_axis="x",
                      slab_at=0.5, slab_width=0.25)  # fmt: skip
        change = serve.changes_of(controls, values, {"show_x", "isosurface", "slab_at"},
                                  vol.pipeline.ctx)  # fmt: skip
        x = vol.pipeline.ctx.x
        mid, width = (x[0] + x[-1]) / 2, (x[-1] - x[0]) / 4
        assert change["x"] is None and change["isosurface"] == 0.25 and change["near"] is None
        assert change["region"][:2] == ("slab", "x")
        assert np.allclose(change["region"][2:], (mid, width))
        vol.set(**change)
        assert "x" not in vol.options.slices and vol.options.isosurface == 0.25
    finally:
        vol.close()
    flat = Explorer(hs.datasets.analytic_defects(), window_size=(64, 64))
    try:
        controls = serve.controls_of(flat)
        names = {c.name for c in controls}
        assert "show_out_of_plane" in names and not names & {"x", "iso", "region"}
        spacing = next(c for c in controls if c.name == "spacing")
        values = {c.name: c.value for c in controls}
        values.update(spacing=3.0, underlay="pom")
        change = serve.changes_of(controls, values, {"spacing", "underlay"}, flat.pipeline.ctx)
        assert change == {"spacing": 3.0 * spacing.scale, "underlay": "pom"}
        assert spacing.scale == flat.pipeline.ctx.l_n  # (the slider is in units of l_n)
    finally:
        flat.close()


# ------------------------------------------------------------------ slow: a real server
@pytest.fixture(scope="module")
def server():
    s = Server("two_defect_disk", "--port", "0")
    yield s
    s.stop()


@pytest.mark.slow
def test_url_token_and_403(server):
    assert server.url.startswith("http://127.0.0.1:")
    assert re.fullmatch(r"[A-Za-z0-9_-]{32,}", server.token)
    for path in ("", "index.html", "vue.global.js", "logo.png", "ws"):
        assert get(server.base + path)[0] == 403, path
        assert get(server.base + path + "?token=" + server.token[::-1])[0] == 403, path
    status, body, _, cookies = get(server.url, redirects=True)
    assert status == 200 and '<div id="app">' in body
    assert list(cookies.values()) == [server.token]
    # the cookie alone lets the page's scripts through
    assert get(server.base + "vue.global.js", cookies=cookies)[0] == 200


@pytest.mark.slow
def test_websocket_needs_cookie_and_key(server):
    ws = server.base.replace("http://", "ws://") + "ws"
    assert hello(ws, None, server.token) == {"refused": 403}
    cookies = {serve.cookie_name(server.token): server.token}
    refused = hello(ws, cookies, "wslink-secret")  # wslink's public default key
    assert "error" in refused and "Authentication" in str(refused["error"]), refused
    assert "clientID" in hello(ws, cookies, server.token)["result"]


@pytest.mark.slow
def test_listens_on_loopback_only(server):
    assert listening(server.port) in ([], ["127.0.0.1"])  # ([]: no /proc/net)
    with socket.socket() as s:  # another loopback address of this machine: refused
        s.settimeout(5)
        assert s.connect_ex(("127.0.0.2", server.port)) != 0
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", server.port)) == 0


def _launch(p):
    return p.chromium.launch(
        executable_path=CHROMIUM,
        headless=True,
        args=["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update",
              "--disable-sync"],
    )  # fmt: skip


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


@pytest.mark.slow
@pytest.mark.browser
def test_behind_a_stripping_proxy(server):
    """Through /user/x/proxy/PORT/ with the prefix stripped: the page and its assets
    load; in Chromium the view appears, moving a control re-renders it, the series has a
    time slider, a reload keeps working, nothing asks the network and the console shows
    no error."""
    prefix = f"/user/x/proxy/{server.port}/"
    proxy = StrippingProxy(server.port, prefix)
    try:
        assert get(proxy.url)[0] == 403
        status, body, _, cookies = get(proxy.url + "?token=" + server.token, redirects=True)
        assert status == 200 and '<div id="app">' in body
        assert get(proxy.url + "vue.global.js", cookies=cookies)[0] == 200
        ws = proxy.url.replace("http://", "ws://") + "ws"
        assert "result" in hello(ws, cookies, server.token)
        if not _in_browser(proxy.url + "?token=" + server.token, prefix):
            pytest.skip("chromium is missing: the proxy was checked over HTTP only")
    finally:
        proxy.close()


def _in_browser(url: str, prefix: str) -> bool:
    """Open the app in Chromium and drive it (see the proxy's test); False without
    chromium (a failure with HYPERSEED_REQUIRE_BROWSER=1)."""
    if not os.path.exists(CHROMIUM):
        if os.environ.get("HYPERSEED_REQUIRE_BROWSER") == "1":
            pytest.fail("chromium is missing (apt-get install chromium)")
        return False
    from playwright.sync_api import sync_playwright

    outside = []
    with sync_playwright() as p:
        browser = _launch(p)
        page = browser.new_page(viewport={"width": 1300, "height": 900})
        page.on("request", lambda r: None if "127.0.0.1" in r.url else outside.append(r.url))
        errors = []  # (e.g. a 405 of the launcher request the trame client makes first)
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.goto(url, timeout=60_000)
        view = page.wait_for_selector(".v-main img", timeout=60_000)
        assert prefix in page.url and "token" not in page.url and "secret" not in page.url
        first = _wait_picture(view, None)
        assert first.std() > 10  # a rendered scene, not a blank picture
        assert page.locator(".v-slider", has_text="time").count() == 1
        thumb = page.locator(".v-slider", has_text="tube scale").locator("[role=slider]")
        thumb.focus()
        page.keyboard.press("End")  # the largest tubes
        _wait_picture(view, first)
        page.reload()
        view = page.wait_for_selector(".v-main img", timeout=60_000)
        assert _wait_picture(view, None).std() > 10
        browser.close()
    assert outside == [] and errors == [], (outside, errors)
    return True


def _wait_picture(view, before, timeout: float = 60.0) -> np.ndarray:
    """The view's picture once rendered (``before`` None) or once it differs from
    ``before`` in more than 1 % of its pixels."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        now = _pixels(view.screenshot())
        if before is None and now.std() > 10:
            return now
        if before is not None and now.shape == before.shape:
            if np.mean(np.abs(now - before) > 40) > 0.01:
                return now
        time.sleep(0.5)
    raise AssertionError("the view did not render, or did not change")


@pytest.mark.slow
def test_zz_ctrl_c_stops_cleanly(server):
    """(Last: it stops the module's server.) One line, status 0, the port free again."""
    rc, out, err = server.interrupt()
    assert rc == 0, err
    assert out.strip().splitlines()[-1] == "hyperseed-nb serve: stopped."
    assert "Traceback" not in err and "Task" not in err, err
    assert listening(server.port) == []
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", server.port)) != 0
    with socket.socket() as s:  # a new server can listen there (as servers do: REUSEADDR,
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # the test's closed
        s.bind(("127.0.0.1", server.port))  # connections may linger in TIME_WAIT)
        s.listen()


@pytest.mark.slow
def test_any_host_warns_and_prefix_is_kept(tmp_path):
    """--host 0.0.0.0 warns on one stderr line; --prefix serves below the prefix only
    (and the page works there, in Chromium)."""
    s = Server("two_defect_disk", "--port", "0", "--host", "0.0.0.0", "--prefix", "/abs/app")
    try:
        assert "/abs/app/?token=" in s.url
        base = f"http://127.0.0.1:{s.port}/abs/app/"
        assert get(base)[0] == 403
        assert get(f"http://127.0.0.1:{s.port}/?token={s.token}")[0] == 404
        status, body, _, _ = get(base + "?token=" + s.token, redirects=True)
        assert status == 200 and '<div id="app">' in body
        _in_browser(base + "?token=" + s.token, "/abs/app/")  # (where chromium exists)
        rc, _, err = s.interrupt()
        assert rc == 0
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "token is the only protection" in lines[0], err
    finally:
        s.stop()


@pytest.mark.slow
def test_port_in_use_is_one_line(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        r = subprocess.run(
            [sys.executable, "-m", "hyperseed_nb.cli", "serve", "two_defect_disk", "--port",
             str(port)], capture_output=True, text=True, env=env, timeout=300,
        )  # fmt: skip
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"cannot listen on 127.0.0.1:{port}" in lines[0], r.stderr
