"""3-D disclination lines on a 128^3 periodic quench: detection + connection + classification
against one ``np.linalg.eigh`` pass over the same lattice, and the peak memory.

Targets (issue 14): the line stage takes less time than one eigh pass, and its peak
memory (tracemalloc: numpy allocations) stays under 4x the Q array. Prints the range
over the runs (not the best run). Run by hand:

    python benchmarks/bench_lines3d.py [--n 128] [--runs 3]
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np

from hyperseed_nb import datasets
from hyperseed_nb.field.context import FieldContext
from hyperseed_nb.topology import find_lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=128)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    ds = datasets.quench3d(n=args.n, times=(20.0,))  # cached after the first run
    snap = ds.isel(t=0)
    Q = np.ascontiguousarray(snap["Q"].values)
    ctx = FieldContext.from_dataset(snap, allow_3d=True)
    D = Q + np.eye(3) / 3.0
    find_lines(Q, ctx)  # compile once
    t_eigh, t_lines = [], []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        np.linalg.eigh(D)
        t1 = time.perf_counter()
        lines = find_lines(Q, ctx)
        t2 = time.perf_counter()
        t_eigh.append(t1 - t0)
        t_lines.append(t2 - t1)
    tracemalloc.start()
    find_lines(Q, ctx)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    ratio = np.array(t_lines) / np.array(t_eigh)
    print(f"field: {args.n}^3 periodic quench at t = 20: {lines}")
    print(f"np.linalg.eigh pass : {min(t_eigh):.3f}-{max(t_eigh):.3f} s")
    print(f"find_lines          : {min(t_lines):.3f}-{max(t_lines):.3f} s")
    print(f"ratio lines / eigh  : {ratio.min():.2f}-{ratio.max():.2f} (target < 1)")
    print(
        f"peak memory         : {peak / 2**20:.0f} MiB = {peak / Q.nbytes:.2f} x the Q array "
        f"({Q.nbytes / 2**20:.0f} MiB; target < 4)"
    )


if __name__ == "__main__":
    main()
