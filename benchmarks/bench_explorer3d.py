"""The 3-D explorer on a 128^3 periodic quench: a change of spacing, of region and of a
slice position, redrawn server-side (each change renders its picture). Target (issue
15): under 1 s each. Prints the range over a few changes per kind (not the best), for
new values and for values seen before (cached stages). Run by hand:

    python benchmarks/bench_explorer3d.py [--n 128]
"""

from __future__ import annotations

import argparse
import time

from hyperseed_nb import datasets
from hyperseed_nb.widget import Explorer


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=128)
    args = ap.parse_args()
    ds = datasets.quench3d(n=args.n, times=(20.0,))
    t0 = time.perf_counter()
    ex = Explorer(ds, window_size=(640, 640))
    ex.screenshot()  # the window exists: every change below renders its new picture
    print(f"open: {time.perf_counter() - t0:.2f} s ({ex.status})")
    ln = ds.attrs["l_n"]
    changes = {
        "spacing": [dict(spacing=f * ln) for f in (2.5, 3.0, 3.5)],
        "region": [
            dict(region=("slab", "z", 0.5, 0.25)),
            dict(region="near-lines", near=4 * ln),
            dict(region=("box", (0.2, 0.8), (0.2, 0.8), (0.2, 0.8))),
        ],
        "slice": [dict(z=v) for v in (0.3, 0.5, 0.7)],
    }
    for kind, todo in changes.items():
        rounds = []
        for _ in range(2):  # new values, then the same again (cached stages)
            times = []
            for ch in todo:
                t = time.perf_counter()
                ex.set(**ch)
                times.append(time.perf_counter() - t)
            rounds.append(f"{min(times):.2f}-{max(times):.2f} s")
        print(f"{kind:8s}: new {rounds[0]}, again {rounds[1]} (target < 1 s) | {ex.status}")
    ex.close()


if __name__ == "__main__":
    main()
