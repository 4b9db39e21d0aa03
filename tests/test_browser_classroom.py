"""The 3-D explorer as a class meets it in JupyterLab + headless Chromium, behind
jupyter-server-proxy: sliders that can be dragged, no console errors, the saved copy
hidden while live, and frames after a drag and a control change, rendered on the
server or in the browser (vtk.js). Skipped without chromium unless
HYPERSEED_REQUIRE_BROWSER=1."""

from __future__ import annotations

import pytest

from .lab import (
    drag,
    launch,
    notebook,
    open_and_run,
    require_browser,
    start_lab,
    stop,
    time_to_change,
    type_into,
    wait_idle,
)  # fmt: skip

pytestmark = [pytest.mark.browser, pytest.mark.slow]


SLIDER_TRACKS = """() => [...document.querySelectorAll('.jp-OutputArea .widget-slider')]
.filter(s => s.offsetParent !== null).map(s => {
  const label = s.querySelector('.widget-label');
  const track = s.querySelector('.slider-container') || s.querySelector('.slider');
  return [label ? label.innerText : '', track ? track.getBoundingClientRect().width : -1];
})"""


def run_3d(tmp_path, mode: str) -> dict:
    from playwright.sync_api import sync_playwright

    cells = [
        "import hyperseed_nb as hs\nfrom hyperseed_nb import datasets\n"
        "ds = datasets.quench3d()\nz_mid = float(ds.z[len(ds.z) // 3])",
        f"ex = ds.hyperseed.explore(window_size=(480, 440), rendering={mode!r})\nex",
        "print(f'{z_mid:.4g}', ex.render_mode)",
    ]
    env = {"PYVISTA_TRAME_SERVER_PROXY_PREFIX": "/proxy/"}
    proc, port, token = start_lab(tmp_path, env, {"e3.ipynb": notebook(cells)})
    r: dict = {}
    try:
        with sync_playwright() as p:
            browser = launch(p)
            page, el, errors = open_and_run(browser, port, token, "e3.ipynb")
            wait_idle(page, 120_000)
            texts = page.locator(".jp-OutputArea-output").all_inner_texts()
            out = [t for t in texts if t.strip().endswith(("client", "server"))]
            assert out, texts
            z_mid, r["mode"] = out[-1].split()[-2:]
            r["src"] = el.get_attribute("src")
            r["tracks"] = page.evaluate(SLIDER_TRACKS)
            kept = page.locator(".jp-OutputArea iframe[srcdoc]")
            r["kept_visible"] = sum(kept.nth(i).is_visible() for i in range(kept.count()))
            r["drag_s"] = time_to_change(el, drag(page, el), timeout=20)
            page.mouse.up()
            r["control_s"] = time_to_change(el, lambda: type_into(page, "z", z_mid))
            r["errors"] = list(errors)
            browser.close()
    finally:
        stop(proc)
    return r


@pytest.mark.parametrize("mode", ["server", "client"])
def test_the_3d_explorer_in_a_classroom(tmp_path, mode):
    require_browser("jupyterlab", "jupyter_server_proxy")
    r = run_3d(tmp_path, mode)
    print(r)
    assert r["mode"] == mode and "/proxy/" in r["src"], r
    # every slider, the plane positions and S = included, has a track to drag
    narrow = [(name, w) for name, w in r["tracks"] if w <= 60]
    assert len(r["tracks"]) >= 6 and narrow == [], (narrow, r["tracks"])
    assert r["errors"] == [], r["errors"]  # no 405 on POST /paraview/, nothing else
    assert r["kept_visible"] == 0, r
    assert r["control_s"] < 30, r  # a control change reached the view (latency: the bench)
    if mode == "server":
        # (a client view turns in the browser's WebGL, which is software on a machine
        # without a GPU: a drag of this scene there takes longer than the wait)
        assert r["drag_s"] < 10, r
