"""``hs.process`` with 2 workers against 1, on a series of 256^2 snapshots (defects, lines,
render), timed in the same run, alternating.

The series is the built-in ``many_defect_square`` (four snapshots of 256^2) repeated
along ``t`` to ``--snapshots`` snapshots (default 12; the issue measured 40). Each run
writes into a fresh folder (nothing is reused). Also times one task in this process
(its CPU time, on one numba thread, as a worker of two runs it) with the share of each
stage, and prints the load average, since the machine's other work limits what a
second worker can gain. Run by hand:

    python benchmarks/bench_process.py [--snapshots 12] [--rounds 2]

Where other checkouts of the package run on the same machine, give this run a kernel
cache of its own (``HYPERSEED_NB_CACHE=/tmp/some_folder``): each checkout's first run
prunes the kernel folders of the versions used longest ago, and a worker that finds
its kernels gone compiles them (30 CPU-s a worker), which is then what gets measured.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
import warnings

import numpy as np
import xarray as xr

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.batch import run_snapshot

STEPS = ("defects", "lines", "render")


def series(count: int) -> xr.Dataset:
    """``count`` snapshots of 256^2: many_defect_square's four, repeated."""
    base = datasets.many_defect_square()
    reps = -(-count // base.sizes["t"])
    ds = xr.concat([base] * reps, dim="t").isel(t=slice(0, count))
    return ds.assign_coords(t=np.arange(count, dtype=float) + 1.0)


def one_task(ds: xr.Dataset, folder: str) -> dict[str, float]:
    """CPU and wall seconds of one task's stages, run here on one numba thread."""
    import numba

    from hyperseed_nb.pipeline import forget

    saved = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        forget()
        snap = ds.isel(t=1)
        run_snapshot(snap, 0, STEPS, folder, None)  # (warm: compiled, imported)
        forget()
        out = {}
        c0, w0 = time.process_time(), time.perf_counter()
        run_snapshot(snap, 1, ("defects",), folder, None)
        c1, w1 = time.process_time(), time.perf_counter()
        out["defects"] = (c1 - c0, w1 - w0)
        forget()
        run_snapshot(snap, 1, ("defects", "lines"), folder, None)
        c2, w2 = time.process_time(), time.perf_counter()
        out["defects+lines"] = (c2 - c1, w2 - w1)
        forget()
        run_snapshot(snap, 1, STEPS, folder, None)
        c3, w3 = time.process_time(), time.perf_counter()
        out["defects+lines+render"] = (c3 - c2, w3 - w2)
        return out
    finally:
        numba.set_num_threads(saved)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--snapshots", type=int, default=12)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    ds = series(args.snapshots)
    tmp = tempfile.mkdtemp(prefix="bench_process_")
    try:
        load0 = os.getloadavg()
        task = one_task(ds, os.path.join(tmp, "task"))
        times: dict[int, list[float]] = {1: [], 2: []}
        for r in range(args.rounds):
            for w in (1, 2) if r % 2 == 0 else (2, 1):
                folder = os.path.join(tmp, f"run_{r}_{w}")
                t0 = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    df = hs.process(ds, STEPS, workers=w, out=folder, progress=False)
                times[w].append(time.perf_counter() - t0)
                assert df.attrs["computed"] == args.snapshots
        load1 = os.getloadavg()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    one, two = np.array(times[1]), np.array(times[2])
    print(f"hs.process, {args.snapshots} snapshots of 256^2, steps {STEPS}, {os.cpu_count()} cores")
    print("one task (this process, one numba thread), CPU s / wall s:")
    for k, (c, w) in task.items():
        print(f"  {k:22s} {c:6.2f} / {w:6.2f}")
    print(f"1 worker : {' '.join(f'{t:.1f}' for t in one)} s")
    print(f"2 workers: {' '.join(f'{t:.1f}' for t in two)} s")
    ratio = one / two
    print(
        f"2 workers vs 1: {ratio.min():.2f}-{ratio.max():.2f}x (paired by round; target >= 1.7x); "
        f"per snapshot {np.median(one) / args.snapshots:.2f} s vs "
        f"{np.median(two) / args.snapshots:.2f} s"
    )
    print(
        f"load average (1, 5, 15 min) before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
        f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}"
    )


if __name__ == "__main__":
    main()
