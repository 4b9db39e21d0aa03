"""A built-in dataset read from its cache in a fresh process (issue 33, speed table).

Each run is a new interpreter that imports hyperseed_nb and calls the dataset once; the
cache holds it already (a first process builds it). Printed per dataset: the call's own
time, measured inside the process ("call"), and the process's wall time ("process"),
against a fresh ``python -c "import numpy, xarray"`` timed alternately in the same run.

Run: python benchmarks/bench_dataset_load.py [--runs N]   (ranges: min-max over runs)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 0.2  # the call in a fresh process
DATASETS = ("two_defect_disk", "many_defect_square", "uniform_disk", "saturn_ring", "quench3d")

CALL = """
import time
t0 = time.perf_counter()
import hyperseed_nb as hs
t1 = time.perf_counter()
ds = getattr(hs.datasets, {name!r})()
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return env


def _run(code: str) -> tuple[float, str]:
    t = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=_env(), check=True
    ).stdout
    return time.perf_counter() - t, out


def _span(v: list[float]) -> str:
    return f"{min(v):.3f}-{max(v):.3f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--datasets", default=",".join(DATASETS))
    args = ap.parse_args()
    names = [n for n in args.datasets.split(",") if n]
    for name in names:  # the first call: builds the cache if it is missing
        _run(CALL.format(name=name))
    base: list[float] = []
    rows: dict[str, dict[str, list[float]]] = {
        n: {"import": [], "call": [], "process": []} for n in names
    }
    for _ in range(args.runs):  # alternated: the baseline, then each dataset
        base.append(_run("import numpy, xarray")[0])
        for name in names:
            wall, out = _run(CALL.format(name=name))
            imp, call = map(float, out.split())
            rows[name]["import"].append(imp)
            rows[name]["call"].append(call)
            rows[name]["process"].append(wall)
    print(f"baseline: python -c 'import numpy, xarray' {_span(base)} s")
    print(f"{'dataset':>20} {'call s':>13} {'import s':>13} {'process s':>13} {'x base':>11}")
    for name, r in rows.items():
        ratio = [p / b for p, b in zip(r["process"], base)]
        ok = "PASS" if max(r["call"]) < TARGET_S else "FAIL"
        print(
            f"{name:>20} {_span(r['call']):>13} {_span(r['import']):>13} "
            f"{_span(r['process']):>13} {min(ratio):5.2f}-{max(ratio):.2f}  "
            f"call < {TARGET_S} s: {ok}"
        )


if __name__ == "__main__":
    main()
