"""Driving JupyterLab in headless Chromium (Debian's) through Python playwright: start a
lab on a folder of notebooks, run one, find the explorer's live view, time what the
browser sees. Used by the browser tests and ``benchmarks/bench_latency.py``."""

from __future__ import annotations

import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ROOT = Path(__file__).resolve().parents[1]
ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip
LIVE_VIEW = ".jp-OutputArea iframe:not([srcdoc])"  # the kernel's view, not its kept copy


def require_browser(*modules: str) -> None:
    """Skip (fail, with HYPERSEED_REQUIRE_BROWSER=1) without chromium or ``modules``."""
    import importlib.util

    import pytest

    missing = [m for m in ("playwright", "PIL", *modules) if importlib.util.find_spec(m) is None]
    if not os.path.exists(CHROMIUM):
        missing.append("chromium (apt-get install chromium)")
    if missing:
        if os.environ.get("HYPERSEED_REQUIRE_BROWSER") == "1":
            pytest.fail(f"browser test prerequisites missing: {missing}")
        pytest.skip(f"browser test prerequisites missing: {missing}")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def notebook(cells: list[str]) -> dict:
    """A notebook of code cells."""
    return {
        "cells": [
            {
                "cell_type": "code",
                "metadata": {},
                "execution_count": None,
                "outputs": [],
                "source": c,
            }
            for c in cells
        ],  # fmt: skip
        "metadata": {
            "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}
        },  # fmt: skip
        "nbformat": 4,
        "nbformat_minor": 5,
    }


def start_lab(tmp: Path, env_extra: dict, notebooks: dict[str, dict | Path]):
    """A JupyterLab on ``tmp/work`` holding ``notebooks`` (name -> notebook or a file to
    copy), with its own config, runtime and IPython folders. Returns (proc, port, token)."""
    port, token = free_port(), uuid.uuid4().hex
    root = tmp / "work"
    root.mkdir(exist_ok=True)
    for name, nb in notebooks.items():
        if isinstance(nb, Path):
            shutil.copy(nb, root / name)
        else:
            (root / name).write_text(json.dumps(nb))
    env = dict(os.environ)
    for key, sub in (("JUPYTER_CONFIG_DIR", "cfg"), ("JUPYTER_RUNTIME_DIR", "run"),
                     ("IPYTHONDIR", "ipy"), ("JUPYTER_DATA_DIR", "data")):  # fmt: skip
        (tmp / sub).mkdir(exist_ok=True)
        env[key] = str(tmp / sub)
    # the lab's own data folder hides the system one; keep the system's extensions
    env["JUPYTER_PATH"] = os.pathsep.join(
        filter(None, [os.path.join(sys.prefix, "share", "jupyter"), env.get("JUPYTER_PATH")])
    )
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.update(env_extra)
    cmd = [
        sys.executable, "-m", "jupyter", "lab", "--no-browser", "--ip=127.0.0.1",
        f"--port={port}", f"--ServerApp.token={token}", "--allow-root",
        f"--ServerApp.root_dir={root}", "--LabApp.news_url=None",
        "--ServerApp.disable_check_xsrf=True",
    ]  # fmt: skip
    log = open(tmp / "lab.log", "w")
    proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)  # fmt: skip
    deadline = time.time() + 90
    while time.time() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return proc, port, token
        time.sleep(0.5)
    proc.kill()
    raise RuntimeError("JupyterLab did not start:\n" + (tmp / "lab.log").read_text()[-3000:])


def stop(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)
    except Exception:
        os.killpg(proc.pid, signal.SIGKILL)


def png_array(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


def wait_idle(page, timeout_ms: int) -> None:
    """Wait until the status bar shows an idle kernel (the visible text)."""
    page.wait_for_function(
        "() => { const s = document.querySelector('#jp-main-statusbar');"
        " return s && /\\bIdle\\b/.test(s.innerText); }",
        timeout=timeout_ms,
    )


def open_and_run(browser, port: int, token: str, name: str):
    """Open notebook ``name``, run all cells, wait for the live view's canvas.
    Returns (page, iframe element, console errors list)."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    ws = uuid.uuid4().hex[:8]
    page.goto(f"http://127.0.0.1:{port}/lab/workspaces/{ws}/tree/{name}?token={token}&reset",
              timeout=90_000)  # fmt: skip
    page.wait_for_selector(".jp-Notebook", timeout=90_000)
    wait_idle(page, 120_000)
    page.click("div.lm-MenuBar-itemLabel:text-is('Run')")
    page.click("li.lm-Menu-item:has-text('Run All Cells')")
    frame_el = page.wait_for_selector(LIVE_VIEW, timeout=240_000)
    frame_el.content_frame().wait_for_selector("canvas, img", timeout=120_000)
    deadline = time.time() + 90  # until the scene is drawn (a client view gets geometry)
    while time.time() < deadline and png_array(frame_el.screenshot()).std() < 10:
        time.sleep(0.5)
    time.sleep(2)
    return page, frame_el, errors


def launch(playwright):
    return playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)


def changed_percent(before: np.ndarray, after: np.ndarray) -> float:
    """Percent of the pixels that changed by more than 40 levels in a channel (0 when the
    pictures differ in size)."""
    if before.shape != after.shape:
        return 0.0
    return float(np.mean(np.abs(after - before).max(-1) > 40) * 100)


def changed_within(element, act, timeout: float = 60.0) -> float:
    """Percent of ``element``'s pixels changed within ``timeout`` s of ``act()``
    (screenshots every 2 s, until more than 1 % changed)."""
    before = png_array(element.screenshot())
    act()
    deadline, moved = time.time() + timeout, 0.0
    while time.time() < deadline and moved <= 1.0:
        time.sleep(2)
        moved = changed_percent(before, png_array(element.screenshot()))
    return moved


def drag_across(page, element, dx: float = 120, dy: float = 40) -> tuple[np.ndarray, np.ndarray]:
    """The element's picture before and after a drag across its middle."""
    before = png_array(element.screenshot())
    box = element.bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + dx, cy + dy, steps=8)
    page.mouse.up()
    time.sleep(1)
    return before, png_array(element.screenshot())


def time_to_change(frame_el, act, timeout: float = 30.0, threshold: float = 0.5) -> float:
    """Seconds from ``act()`` until the view's pixels change (more than ``threshold``
    percent of them, by more than 40 levels); inf if they do not. Screenshots are taken
    back to back, so the resolution is one screenshot (~20-60 ms)."""
    before = png_array(frame_el.screenshot())
    t0 = time.perf_counter()
    act()
    while time.perf_counter() - t0 < timeout:
        if changed_percent(before, png_array(frame_el.screenshot())) > threshold:
            return time.perf_counter() - t0
    return float("inf")


def type_into(page, slider_text: str, value: str) -> None:
    """Type a value into the readout of the ipywidgets slider whose row shows ``slider_text``."""
    box = page.locator(".widget-slider", has_text=slider_text).first
    box.locator(".widget-readout").click()
    page.keyboard.press("Control+A")
    page.keyboard.type(value)
    page.keyboard.press("Enter")


def drag(page, frame_el, dx: float = 60, dy: float = 20):
    """A press and a short move in the middle of the view (the button stays down)."""
    box = frame_el.bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2

    def act():
        page.mouse.move(cx, cy)
        page.mouse.down()
        page.mouse.move(cx + dx, cy + dy, steps=3)

    return act
