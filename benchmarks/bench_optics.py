"""Crossed polarisers on a 128^3 field, and LIC on 1024^2.

ds.hyperseed.pom against a plain numpy Jones
product (explicit 2x2 matrices per voxel, np.linalg.eigh for the director; the tests'
independent reference), in alternating rounds. Target (issue 30): at least 5x. Prints
the per-round times and ratios, and the largest difference between the two pictures.
Then ds.hyperseed.lic() on a 1024^2 two-defect field (target: under 0.5 s), per round.
Run by hand:

    python benchmarks/bench_optics.py [--n 128] [--rounds 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from hyperseed_nb.sources.datasets import analytic_defects
from hyperseed_nb.sources.lines3d import wedge_pair

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from jones_reference import reference_pom  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=128)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    ds = wedge_pair(n=args.n)
    Q = ds["Q"].values
    inside = np.ones(Q.shape[:3], bool)
    ds.hyperseed.pom(5.0)  # compiles the eigen-solver
    ours, plain, ratios = [], [], []
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        img = ds.hyperseed.pom(5.0).values
        t1 = time.perf_counter()
        ref = reference_pom(Q, inside, 2, 0, 1, 5.0, 550.0, 1.5, 1.7, 0.0, 90.0)
        t2 = time.perf_counter()
        ours.append(t1 - t0)
        plain.append(t2 - t1)
        ratios.append((t2 - t1) / (t1 - t0))
    print(f"{args.n}^3, {args.rounds} rounds")
    print("pom:   " + " ".join(f"{t:.2f}" for t in ours) + " s")
    print("numpy: " + " ".join(f"{t:.2f}" for t in plain) + " s")
    print(f"ratio {min(ratios):.1f}-{max(ratios):.1f}x, median {np.median(ratios):.1f}x "
          f"(target >= 5x); largest difference {np.nanmax(np.abs(img - ref)):.2e}")  # fmt: skip
    big = analytic_defects([(0.3, 0.5), (0.7, 0.5)], [0.5, -0.5], n=1024, l_n=0.003)
    big.hyperseed.lic()  # compiles, warms up
    times = []
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        big.hyperseed.lic()
        times.append(time.perf_counter() - t0)
    print("lic 1024^2: " + " ".join(f"{t:.2f}" for t in times) + " s (target < 0.5 s)")


if __name__ == "__main__":
    main()
