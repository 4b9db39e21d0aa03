"""Explorer: time from a spacing change to the new picture (server-side rendering).

256x256 field (the many-defect square at t = 80), offscreen rendering as the
trame server does it: ``set()`` computes the stages, updates the meshes and renders the
new picture once (what the browser view shows); the screenshot that reads the pixels
back afterwards is not timed. Prints the time per stage for a few spacing changes, over
three rounds, each to a spacing not seen before (the pipeline keeps its recent frames:
going back to one is timed apart, at the end). Target (issue 17): under 0.15 s per
change.
Run: python benchmarks/bench_explorer.py
"""

from __future__ import annotations

import time

import numpy as np

from hyperseed_nb import datasets
from hyperseed_nb.widget import Explorer


def main() -> None:
    ds = datasets.many_defect_square()
    ex = Explorer(ds, time=-1, window_size=(700, 700))
    ex.screenshot()  # GL context, compilation
    ex.set(spacing=0.018)
    rows = []
    for r in range(3):
        for sp in (0.02, 0.024, 0.016, 0.012, 0.022):
            sp *= 1 + 0.01 * (r + 1)  # new each round (0.016 = 2 l_n is the first view)
            t0 = time.perf_counter()
            stages = ex.set(spacing=sp)
            total = time.perf_counter() - t0
            image = ex.screenshot()  # (the picture, checked below, not timed)
            assert image.std() > 0 and not ex.frames[0].reused
            rows.append((sp, total, stages, len(ex.frames[0].lines)))
    back = []
    for sp in (f * (1 + 0.01 * 3) for f in (0.02, 0.016, 0.012)):  # the last round's
        t0 = time.perf_counter()
        ex.set(spacing=sp)
        back.append(time.perf_counter() - t0)
        assert ex.frames[0].reused
    keys = ["seeds", "lines", "meshes", "render"]
    print("spacing change on a 256x256 field (20 defects), window 700x700, server-side render")
    print(f"{'l_s':>6} {'lines':>6} " + " ".join(f"{k:>8}" for k in keys) + f" {'total s':>8}")
    for sp, total, st, nl in rows:
        print(
            f"{sp:6.3f} {nl:6d} "
            + " ".join(f"{st.get(k, 0):8.3f}" for k in keys)
            + f" {total:8.3f}"
        )
    totals = [r[1] for r in rows]
    print(
        f"median {np.median(totals):.3f} s, range {min(totals):.3f}-{max(totals):.3f} s "
        "(target < 0.15 s)"
    )
    print("back to a recent spacing (a kept frame): " + " ".join(f"{t:.3f}" for t in back) + " s")
    ex.close()


if __name__ == "__main__":
    main()
