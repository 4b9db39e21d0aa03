"""Peak memory of hyperstreamlines(seeds=...) with many seeds (issue 33, item 2).

Each case runs in a fresh process and reports the peak resident memory the call added
(ru_maxrss after, minus before), the size of the lines it returned and the ratio of
the two; "one batch" runs the same call with every seed in a single batch (the tracer
as it was before seeds were batched), "batched" as the package does it.

    python benchmarks/bench_seed_memory.py [--rounds 2] [--default-length]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time, warnings
import numpy as np
from hyperseed_nb import datasets
from hyperseed_nb.pipeline import batches

dim, n, whole = sys.argv[1], int(sys.argv[2]), sys.argv[4] == "1"
max_length = float(sys.argv[3]) or None  # (0: the default, the domain's size)
if whole:  # every seed in one batch
    batches.FIRST_BATCH = batches.BATCH_BYTES = 2**62
rng = np.random.default_rng(0)
if dim == "3":
    ds = datasets.wedge_pair(n=40)
    seeds = rng.random((n, 3))
    warm = rng.random((10, 3))
else:
    ds = datasets.two_defect_disk().isel(t=-1)
    x0, x1 = float(ds.x[0]), float(ds.x[-1])
    seeds = x0 + (x1 - x0) * rng.random((n, 2))
    warm = seeds[:10]
warnings.simplefilter("ignore")  # (seeds outside the disk are skipped)
ds.hyperseed.hyperstreamlines(seeds=warm, max_length=max_length)  # compile, prepare the field
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
t0 = time.perf_counter()
L = ds.hyperseed.hyperstreamlines(seeds=seeds, max_length=max_length)
dt = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
out = sum(a.nbytes for a in (L.points, L.eigenvalues, L.n, L.m, L.l))
print(json.dumps({"added": peak - before, "out": out, "lines": len(L), "s": dt}))
"""

CASES = [("3", 100_000, 0.2), ("2", 200_000, 0.1)]


def run(dim: str, n: int, max_length: float, whole: bool) -> dict:
    r = subprocess.run(
        [sys.executable, "-c", CHILD, dim, str(n), str(max_length), "1" if whole else "0"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument(
        "--default-length", action="store_true",
        help="the issue's cases: the default max_length (slower, about 1 GiB of lines each)",
    )  # fmt: skip
    args = ap.parse_args()
    mib = 2**20
    for dim, n, max_length in [(d, n, 0.0) for d, n, _ in CASES] if args.default_length else CASES:
        for rnd in range(args.rounds):
            for whole in (True, False):  # alternated, in the same run
                r = run(dim, n, max_length, whole)
                print(
                    f"{dim}-D {n:>7} seeds max_length={max_length or 'default':<7} "
                    f"{'one batch' if whole else 'batched  '} round {rnd}: "
                    f"peak +{r['added'] / mib:6.0f} MiB, lines {r['out'] / mib:6.0f} MiB "
                    f"(peak / lines {r['added'] / max(r['out'], 1):.2f}), {r['s']:.1f} s"
                )


if __name__ == "__main__":
    main()
