"""Self-contained HTML scenes: what the page holds (fast), and that it turns on a drag in
headless Chromium with every network request refused (slow, browser)."""

from __future__ import annotations

import base64
import io
import json
import re
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

from .lab import ROOT, changed_percent, drag_across, launch, require_browser

pytest.importorskip("pyvista")
pytest.importorskip("trame_vtk")


def _scene(page: str) -> dict:
    data = re.search(r'base64Str: "([A-Za-z0-9+/=]+)"', page).group(1)
    with zipfile.ZipFile(io.BytesIO(base64.b64decode(data))) as z:
        return json.loads(z.read("index.json"))


def _nodes(node):
    if isinstance(node, dict):
        if "type" in node:
            yield node
        for child in node.get("dependencies", ()):
            yield from _nodes(child)


@pytest.fixture(scope="module")
def disk():
    return datasets.two_defect_disk().isel(t=-1)


def test_a_2d_page_is_framed_as_the_figure_and_offline(disk, tmp_path):
    fig = hs.plot(disk, window_size=(300, 300))
    path = fig.save(tmp_path / "scene.html")
    page = path.read_text()
    assert 'http-equiv="Content-Security-Policy"' in page and "default-src 'none'" in page
    assert "kitware.github.io/vtk-js/icon" in page  # the viewer's favicon code...
    assert 'Mc=document.querySelector("head");' not in page  # ...is switched off
    assert ".content{width:300px;height:300px" in page
    scene = _scene(page)
    cams = [n for n in _nodes(scene["scene"]) if "Camera" in n["type"]]
    cam = fig.plotter.renderer.GetActiveCamera()
    assert cams and cams[0]["properties"]["parallelProjection"] is True
    assert cams[0]["properties"]["parallelScale"] == pytest.approx(cam.GetParallelScale())
    assert path.stat().st_size < 10e6
    fig.close()


def test_3d_colour_bars_keep_their_own_places():
    fig = hs.plot(datasets.quench3d(), window_size=(300, 300))
    from hyperseed_nb.render.scene_html import scene_html

    bars = [n for n in _nodes(_scene(scene_html(fig.plotter))["scene"])
            if n["type"] == "vtkScalarBarActor"]  # fmt: skip
    assert len(bars) == 2
    boxes = [b["properties"]["boxPosition"] for b in bars]
    assert all(b["properties"]["automated"] is False for b in bars)
    assert abs(boxes[0][0] - boxes[1][0]) > 0.5  # side by side, not on top of each other
    fig.close()


# ------------------------------------------------------------------ in a real browser
def _drag_offline(path: Path, selector: str | None = None) -> dict:
    """Open ``path`` from disk with every non-local request refused; drag the scene.
    Returns what was refused, console errors, the share of non-white pixels and the share
    of pixels a drag changed."""
    from playwright.sync_api import sync_playwright

    out = {"refused": [], "errors": []}
    with sync_playwright() as p:
        browser = launch(p)
        page = browser.new_page(viewport={"width": 1100, "height": 900})

        def route(r):
            if r.request.url.startswith(("file:", "data:", "blob:", "about:")):
                r.continue_()
            else:
                out["refused"].append(r.request.url)
                r.abort()

        page.route("**/*", route)
        page.on("console", lambda m: out["errors"].append(m.text) if m.type == "error" else 0)
        page.goto(path.as_uri())
        if selector is None:
            el, frame = page.locator("div.content"), page
        else:
            el = page.locator(selector).first
            frame = page.frame_locator(selector).first
        frame.locator("canvas").first.wait_for(timeout=60_000)
        el.scroll_into_view_if_needed()
        time.sleep(2)
        before, after = drag_across(page, el)
        browser.close()
    out["filled"] = float(np.mean(before.sum(-1) < 3 * 235))
    out["dragged"] = changed_percent(before, after) / 100
    return out


@pytest.mark.slow
@pytest.mark.browser
@pytest.mark.parametrize("which", ["2d", "3d"])
def test_a_figure_page_turns_on_a_drag_with_no_network(which, disk, tmp_path):
    require_browser()
    ds = disk if which == "2d" else datasets.quench3d()
    fig = hs.plot(ds, window_size=(420, 420))
    png = fig.to_numpy().astype(float)
    r = _drag_offline(fig.save(tmp_path / "scene.html"))
    fig.close()
    print(r)
    assert r["errors"] == [] and r["refused"] == [], r
    assert r["dragged"] > 0.05, r  # the scene turned
    # framed as the figure: it covers about as much of the view as the PNG does
    assert r["filled"] > 0.6 * float(np.mean(png.sum(-1) < 3 * 235)), r


@pytest.mark.slow
@pytest.mark.browser
def test_an_nbconvert_export_keeps_the_explorer_scene(tmp_path):
    require_browser()
    nb = tmp_path / "01_quickstart.ipynb"
    shutil.copy(ROOT / "notebooks" / "01_quickstart.ipynb", nb)
    subprocess.run(
        [sys.executable, "-m", "jupyter", "nbconvert", "--to", "html", "--execute", str(nb)],
        check=True, capture_output=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    page = (tmp_path / "01_quickstart.html").read_text()
    assert "Using wasm_dir" not in page  # no library chatter in the cells
    r = _drag_offline(tmp_path / "01_quickstart.html", "iframe[title^='interactive scene']")
    print({k: v for k, v in r.items() if k != "refused"}, len(r["refused"]))
    # nbconvert's own page asks for require.js, MathJax and the widget manager (all
    # refused here); the scene needs none of them
    assert all("unpkg.com" in u or "cdnjs" in u for u in r["refused"]), r["refused"]
    assert r["dragged"] > 0.05 and r["filled"] > 0.1, r
