"""Real-browser test: JupyterLab + headless Chromium (Debian's) through Python playwright.

Opens notebooks/01_quickstart.ipynb, runs all cells, waits for the explorer's 3-D
view, checks it shows a rendered scene, moves the spacing control, checks the
picture changed, turns on the crossed-polariser view and turns the polarisers (each
changes the picture), and checks that no cell printed an error. Once directly, once through
jupyter-server-proxy. Skipped without chromium unless HYPERSEED_REQUIRE_BROWSER=1.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.browser, pytest.mark.slow]

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ROOT = Path(__file__).resolve().parents[1]


def _require():
    missing = []
    if not os.path.exists(CHROMIUM):
        missing.append("chromium (apt-get install chromium)")
    for mod in ("playwright", "jupyterlab", "jupyter_server_proxy", "PIL"):
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        if os.environ.get("HYPERSEED_REQUIRE_BROWSER") == "1":
            pytest.fail(f"browser test prerequisites missing: {missing}")
        pytest.skip(f"browser test prerequisites missing: {missing}")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_lab(tmp: Path, env_extra: dict) -> tuple[subprocess.Popen, int, str]:
    port = _free_port()
    token = uuid.uuid4().hex
    root = tmp / "work"
    root.mkdir()
    shutil.copy(ROOT / "notebooks" / "01_quickstart.ipynb", root)
    env = dict(os.environ)
    for key, sub in (
        ("JUPYTER_CONFIG_DIR", "cfg"),
        ("JUPYTER_RUNTIME_DIR", "run"),
        ("IPYTHONDIR", "ipy"),
    ):
        (tmp / sub).mkdir()
        env[key] = str(tmp / sub)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.update(env_extra)
    cmd = [
        sys.executable,
        "-m",
        "jupyter",
        "lab",
        "--no-browser",
        "--ip=127.0.0.1",
        f"--port={port}",
        f"--ServerApp.token={token}",
        "--allow-root",
        f"--ServerApp.root_dir={root}",
        "--LabApp.news_url=None",
        "--ServerApp.disable_check_xsrf=True",
    ]
    log = open(tmp / "lab.log", "w")
    proc = subprocess.Popen(
        cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
    )
    deadline = time.time() + 90
    while time.time() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return proc, port, token
        time.sleep(0.5)
    proc.kill()
    raise RuntimeError("JupyterLab did not start:\n" + (tmp / "lab.log").read_text()[-3000:])


def _stop(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)
    except Exception:
        os.killpg(proc.pid, signal.SIGKILL)


def _png_array(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


def _wait_idle(page, timeout_ms: int) -> None:
    """Wait until the status bar shows an idle kernel (the visible text, not the hidden label)."""
    page.wait_for_function(
        "() => { const s = document.querySelector('#jp-main-statusbar');"
        " return s && /\\bIdle\\b/.test(s.innerText); }",
        timeout=timeout_ms,
    )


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
    before = _png_array(kept.screenshot())
    box = kept.bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 120, cy + 40, steps=8)
    page.mouse.up()
    time.sleep(1)
    after = _png_array(kept.screenshot())
    return {
        "reopened_std": float(before.std()),
        "reopened_dragged": float(np.mean(np.abs(after - before).max(-1) > 40) * 100),
    }


def _run_quickstart(tmp: Path, env_extra: dict, reopen: bool = False) -> dict:
    from playwright.sync_api import sync_playwright

    proc, port, token = _start_lab(tmp, env_extra)
    result = {}
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=CHROMIUM,
                headless=True,
                args=[
                    "--no-sandbox",
                    "--disable-gpu",
                    "--disable-quic",
                    "--no-first-run",
                    "--disable-background-networking",
                    "--disable-component-update",
                    "--disable-sync",
                ],  # playwright gives each launch a fresh profile
            )
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            ws = uuid.uuid4().hex[:8]
            page.goto(
                f"http://127.0.0.1:{port}/lab/workspaces/{ws}/tree/01_quickstart.ipynb"
                f"?token={token}&reset",
                timeout=90_000,
            )
            page.wait_for_selector(".jp-Notebook", timeout=90_000)
            _wait_idle(page, 120_000)
            page.click("div.lm-MenuBar-itemLabel:text-is('Run')")
            page.click("li.lm-Menu-item:has-text('Run All Cells')")
            # the live view (served by the kernel), not the kept copy (an iframe srcdoc)
            frame_el = page.wait_for_selector(
                ".jp-OutputArea iframe:not([srcdoc])", timeout=240_000
            )
            result["src"] = frame_el.get_attribute("src")
            frame = frame_el.content_frame()
            frame.wait_for_selector("canvas, img", timeout=120_000)
            time.sleep(4)
            # live: the widget shows, its saved copy hides (only one view on the page)
            kept = page.locator(".jp-OutputArea iframe[srcdoc]")
            result["kept_copies"] = kept.count()
            result["kept_visible"] = sum(kept.nth(i).is_visible() for i in range(kept.count()))
            first = _png_array(frame_el.screenshot())
            result["std"] = float(first.std())
            # move the spacing control: type into its readout
            slider = page.locator(".widget-slider", has_text="l_s / l_n").first
            readout = slider.locator(".widget-readout")
            readout.click()
            page.keyboard.press("Control+A")
            page.keyboard.type("5")
            page.keyboard.press("Enter")
            changed = 0.0
            deadline = time.time() + 60
            while time.time() < deadline and changed < 1.0:
                time.sleep(2)
                now = _png_array(frame_el.screenshot())
                if now.shape == first.shape:
                    changed = float(np.mean(np.abs(now - first) > 40) * 100)
            result["changed_percent"] = changed

            def changed_after(act) -> float:
                """Percent of the view's pixels that change within 60 s of ``act()``."""
                before = _png_array(frame_el.screenshot())
                act()
                deadline = time.time() + 60
                moved = 0.0
                while time.time() < deadline and moved < 1.0:
                    time.sleep(2)
                    now = _png_array(frame_el.screenshot())
                    if now.shape == before.shape:
                        moved = float(np.mean(np.abs(now - before) > 40) * 100)
                return moved

            # the crossed-polariser view under the lines, then the polarisers turned
            under = page.locator(".widget-dropdown", has_text="under lines").locator("select")
            result["pom_percent"] = changed_after(lambda: under.select_option("pom"))

            def turn():
                box = page.locator(".widget-slider", has_text="polarisers").first
                box.locator(".widget-readout").click()
                page.keyboard.press("Control+A")
                page.keyboard.type("45")
                page.keyboard.press("Enter")

            result["turn_percent"] = changed_after(turn)
            _wait_idle(page, 120_000)
            outputs = page.locator(".jp-OutputArea-output").all_inner_texts()
            result["errors"] = [t for t in outputs if "Traceback" in t or "Error:" in t]
            if reopen:
                result.update(_reopened(page))
            browser.close()
    finally:
        _stop(proc)
    result["log"] = (tmp / "lab.log").read_text()[-2000:]
    return result


@pytest.mark.parametrize("proxy", [False, True], ids=["direct", "server-proxy"])
def test_quickstart_in_jupyterlab(tmp_path, proxy):
    _require()
    env = {"PYVISTA_TRAME_SERVER_PROXY_PREFIX": "/proxy/"} if proxy else {}
    if not proxy:
        env["PYVISTA_TRAME_SERVER_PROXY_PREFIX"] = ""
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
