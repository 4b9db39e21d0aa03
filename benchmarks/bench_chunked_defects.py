"""defects() of a dask-chunked 3-D field against the same field in memory (issue 33,
item 13; target: chunked at most 1.5x the in-memory time at 128^3 chunks).

Both are timed in the same run, alternated, every call on a fresh field (the kept
stages forgotten); the ratio chunked / in-memory is printed per round and as a range.

    python benchmarks/bench_chunked_defects.py [--n 128] [--chunk 64] [--rounds 3]
"""

from __future__ import annotations

import argparse
import time

import hyperseed_nb as hs
from hyperseed_nb import datasets


def timed(ds) -> tuple[float, int]:
    hs.pipeline.forget()
    t0 = time.perf_counter()
    lines = ds.hyperseed.defects()
    return time.perf_counter() - t0, len(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=128, help="nodes per side")
    ap.add_argument("--chunk", type=int, default=64, help="nodes per side of a chunk")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    ds = datasets.disclination_loop(n=args.n)
    lazy = ds.chunk({"x": args.chunk, "y": args.chunk, "z": args.chunk})
    small = datasets.disclination_loop(n=32)  # compile the kernels of both paths
    timed(small)
    timed(small.chunk({"x": 16, "y": 16, "z": 16}))
    ratios = []
    for r in range(args.rounds):
        mem, n_mem = timed(ds)
        chunked, n_chunked = timed(lazy)
        assert n_mem == n_chunked, (n_mem, n_chunked)
        ratios.append(chunked / mem)
        print(
            f"round {r}: {args.n}^3, chunks {args.chunk}^3: in memory {mem:.2f} s, "
            f"chunked {chunked:.2f} s, ratio {chunked / mem:.2f} ({n_mem} line(s))"
        )
    print(f"chunked / in memory: {min(ratios):.2f}-{max(ratios):.2f} (target <= 1.5)")


if __name__ == "__main__":
    main()
