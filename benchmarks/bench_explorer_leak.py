"""Memory kept by explorers that were shown and closed (issue 33, item 11).

    python benchmarks/bench_explorer_leak.py [2d|3d] [cycles]

Creates an explorer, builds its widget, closes it, ``cycles`` times; prints the RSS after
3 cycles and at the end, the MB kept per cycle, and how many explorers are still alive.
"""

from __future__ import annotations

import gc
import sys
import weakref

import hyperseed_nb as hs
from hyperseed_nb import datasets


def rss() -> float:
    return int(open("/proc/self/status").read().split("VmRSS:")[1].split()[0]) / 1024


def main() -> None:
    which = sys.argv[1] if len(sys.argv) > 1 else "2d"
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 30
    ds = datasets.two_defect_disk() if which == "2d" else datasets.quench3d()
    refs, start = [], None
    for i in range(n):
        ex = hs.Explorer(ds, window_size=(300, 300))
        ex.widget()
        ex.close()
        refs.append(weakref.ref(ex))
        del ex
        gc.collect()
        if i == 2:
            start = rss()
    end = rss()
    alive = sum(r() is not None for r in refs)
    print(
        f"{which}: {start:.0f} MB after 3 cycles, {end:.0f} MB after {n}: "
        f"{(end - start) / (n - 3):.2f} MB kept per cycle; {alive} of {n} explorers alive"
    )


if __name__ == "__main__":
    main()
