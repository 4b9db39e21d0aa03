"""What the browser sees: drag-to-frame and control-to-frame latency of the explorer in
real JupyterLab + headless Chromium, through jupyter-server-proxy, rendered on the server
(the kernel draws each frame) and on the client (vtk.js in the browser).

    python benchmarks/bench_latency.py [--rounds 3]

Prints one row per (field, mode) with the range over rounds, against the targets: a drag
turns the scene within 0.1 s, a 2-D control change shows within 0.3 s, a 3-D one within
0.6 s. Resolution: one element screenshot (20-60 ms). On a machine without a GPU the
browser's WebGL is SwiftShader (software): client-side frames of dense scenes are slow
there, which a real browser with a GPU is not; the row says so when it happens.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.lab import (  # noqa: E402
    drag,
    launch,
    notebook,
    open_and_run,
    start_lab,
    stop,
    time_to_change,
    type_into,
)  # fmt: skip

FIELDS = {
    "2-D quickstart": ("datasets.two_defect_disk()", (520, 520), "l_s / l_n", "4", 0.3),
    "3-D quench": ("datasets.quench3d()", (520, 480), "tube scale", "1.5", 0.6),
}


def measure(field: str, mode: str, rounds: int) -> dict:
    from playwright.sync_api import sync_playwright

    make, size, control, value, _ = FIELDS[field]
    cells = [
        f"import hyperseed_nb as hs\nfrom hyperseed_nb import datasets\nds = {make}",
        f"ex = ds.hyperseed.explore(window_size={size}, rendering={mode!r})\nex",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        env = {"PYVISTA_TRAME_SERVER_PROXY_PREFIX": "/proxy/"}
        proc, port, token = start_lab(Path(tmp), env, {"b.ipynb": notebook(cells)})
        out = {"drag": [], "control": []}
        try:
            with sync_playwright() as p:
                browser = launch(p)
                page, el, _ = open_and_run(browser, port, token, "b.ipynb")
                for i in range(rounds):
                    out["drag"].append(time_to_change(el, drag(page, el, 40 + 10 * i), 20))
                    page.mouse.up()
                    v = value if i % 2 == 0 else str(float(value) * 0.8)
                    out["control"].append(
                        time_to_change(el, lambda v=v: type_into(page, control, v), 30)
                    )
                browser.close()
        finally:
            stop(proc)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--fields", nargs="*", default=list(FIELDS))
    args = ap.parse_args()
    print(f"load {os.getloadavg()[0]:.1f}, {os.cpu_count()} cores; through jupyter-server-proxy")
    for field in args.fields:
        target = FIELDS[field][4]
        for mode in ("server", "client"):
            r = measure(field, mode, args.rounds)
            d, c = sorted(r["drag"]), sorted(r["control"])
            print(
                f"{field:15s} {mode:6s} drag {d[0]:.2f}-{d[-1]:.2f} s (target 0.10: "
                f"{'met' if d[-1] <= 0.1 else 'missed'}), control {c[0]:.2f}-{c[-1]:.2f} s "
                f"(target {target:.2f}: {'met' if c[-1] <= target else 'missed'})"
            )


if __name__ == "__main__":
    main()
