"""Real-browser test: JupyterLab + headless Chromium (Debian's) through Python playwright.

Opens notebooks/01_quickstart.ipynb, runs all cells, waits for the explorer's 3-D
view, checks it shows a rendered scene, moves the spacing control, checks the
picture changed, turns on the crossed-polariser view and turns the polarisers (each
changes the picture), and checks that no cell printed an error. Once directly, once through
jupyter-server-proxy; the direct run then saves the notebook, shuts its kernel down and
reopens it. Skipped without chromium unless HYPERSEED_REQUIRE_BROWSER=1.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from .lab import (
    ROOT,
    changed_percent,
    changed_within,
    drag_across,
    launch,
    open_and_run,
    png_array,
    require_browser,
    start_lab,
    stop,
    type_into,
    wait_idle,
)  # fmt: skip

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def _reopened(page) -> dict:
    """Save the notebook, shut its kernel down, reload the page: the explorer's saved
    copy must show and turn on a drag, with no kernel behind it."""
    page.keyboard.press("Control+s")
    time.sleep(3)
    page.click("div.lm-MenuBar-itemLabel:text-is('Kernel')")
    page.click("li.lm-Menu-item:has-text('Shut Down Kernel')")
    time.sleep(3)
    page.reload()
    page.wait_for_selector(".jp-Notebook", timeout=90_000)
    kept = page.locator(".jp-OutputArea iframe[srcdoc]").first
    kept.wait_for(state="visible", timeout=60_000)
    page.frame_locator(".jp-OutputArea iframe[srcdoc]").first.locator("canvas").first.wait_for(
        timeout=60_000
    )
    kept.scroll_into_view_if_needed()
    time.sleep(2)
    before, after = drag_across(page, kept)
    return {"reopened_std": float(before.std()),
            "reopened_dragged": changed_percent(before, after)}  # fmt: skip


def _run_quickstart(tmp: Path, env_extra: dict, reopen: bool = False) -> dict:
    from playwright.sync_api import sync_playwright

    nb = {"01_quickstart.ipynb": ROOT / "notebooks" / "01_quickstart.ipynb"}
    proc, port, token = start_lab(tmp, env_extra, nb)
    result = {}
    try:
        with sync_playwright() as p:
            browser = launch(p)
            page, frame_el, _ = open_and_run(browser, port, token, "01_quickstart.ipynb")
            result["src"] = frame_el.get_attribute("src")
            # live: the widget shows, its saved copy hides (only one view on the page)
            kept = page.locator(".jp-OutputArea iframe[srcdoc]")
            result["kept_copies"] = kept.count()
            result["kept_visible"] = sum(kept.nth(i).is_visible() for i in range(kept.count()))
            result["std"] = float(png_array(frame_el.screenshot()).std())
            # move the spacing control: type into its readout
            result["changed_percent"] = changed_within(
                frame_el, lambda: type_into(page, "l_s / l_n", "5")
            )
            # the crossed-polariser view under the lines, then the polarisers turned
            under = page.locator(".widget-dropdown", has_text="under lines").locator("select")
            result["pom_percent"] = changed_within(frame_el, lambda: under.select_option("pom"))
            result["turn_percent"] = changed_within(
                frame_el, lambda: type_into(page, "polarisers", "45")
            )
            wait_idle(page, 120_000)
            outputs = page.locator(".jp-OutputArea-output").all_inner_texts()
            result["errors"] = [t for t in outputs if "Traceback" in t or "Error:" in t]
            if reopen:
                result.update(_reopened(page))
            browser.close()
    finally:
        stop(proc)
    result["log"] = (tmp / "lab.log").read_text()[-2000:]
    return result


@pytest.mark.parametrize("proxy", [False, True], ids=["direct", "server-proxy"])
def test_quickstart_in_jupyterlab(tmp_path, proxy):
    require_browser("jupyterlab", "jupyter_server_proxy")
    env = {"PYVISTA_TRAME_SERVER_PROXY_PREFIX": "/proxy/" if proxy else ""}
    r = _run_quickstart(tmp_path, env, reopen=not proxy)
    print({k: v for k, v in r.items() if k != "log"})
    assert r["std"] > 10, r  # a rendered scene, not a blank canvas
    assert r["changed_percent"] > 1.0, r  # moving l_s changed the picture
    assert r["pom_percent"] > 1.0 and r["turn_percent"] > 1.0, r  # the POM view reacts
    assert r["errors"] == [], r
    assert r["kept_copies"] >= 1 and r["kept_visible"] == 0, r
    if not proxy:  # saved, kernel shut down, reopened: the saved copy shows and turns
        assert r["reopened_std"] > 10 and r["reopened_dragged"] > 1.0, r
    if proxy:
        assert "/proxy/" in r["src"], r["src"]
    else:
        assert r["src"].startswith("http://localhost") or "127.0.0.1" in r["src"], r["src"]
    # the page got the server's own key (not wslink's public default), and with it the
    # scene above rendered: the page's client authenticated
    key = re.search(r"[?&]secret=([^&]+)", r["src"])
    assert key and key.group(1) != "wslink-secret", r["src"]
