"""``hyperseed-nb demo`` as a fresh clone runs it (issue 33, speed table): process wall time.

cold: an empty cache folder (``HYPERSEED_NB_CACHE`` pointed at a new temporary folder:
no compiled numba kernels, no built-in datasets); warm: the same folder again. Each
round makes a new folder. The printed per-case lines of the demo are kept.

Run: python benchmarks/bench_demo.py [--rounds N] [--cpus 0]   (ranges over rounds;
--cpus pins the demo to those cores with taskset, e.g. 0 for one core). The CPU
seconds (the demo and its compile helper) are the number to compare on a busy machine.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS = {"cold": 30.0, "warm": 10.0}  # seconds


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _demo(cache: str, out: str, cpus: str | None) -> tuple[float, float, str]:
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)  # the kernels go under the cache folder
    env["HYPERSEED_NB_CACHE"] = cache
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    cmd = [sys.executable, "-c", "import sys; from hyperseed_nb.cli import main; sys.exit(main())"]
    cmd += ["demo", "--out", out, "-q"]
    if cpus:
        cmd = ["taskset", "-c", cpus, *cmd]
    t, c = time.perf_counter(), _children_cpu()
    run = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall, cpu = time.perf_counter() - t, _children_cpu() - c
    if run.returncode:
        raise SystemExit(f"demo failed (rc {run.returncode}):\n{run.stderr[-2000:]}")
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith("- ") or "done in" in ln]
    return wall, cpu, "\n".join("    " + ln for ln in lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--cpus", default=None, help="taskset core list, e.g. 0")
    args = ap.parse_args()
    times: dict[str, list[float]] = {"cold": [], "warm": []}
    cpus: dict[str, list[float]] = {"cold": [], "warm": []}
    for _ in range(args.rounds):
        folder = tempfile.mkdtemp(prefix="hs_demo_")
        try:
            for kind in ("cold", "warm"):
                cache, out = str(Path(folder) / "cache"), str(Path(folder) / "out")
                wall, cpu, detail = _demo(cache, out, args.cpus)
                times[kind].append(wall)
                cpus[kind].append(cpu)
                print(f"{kind}: {wall:.1f} s wall, {cpu:.1f} s CPU (helpers included)\n{detail}")
        finally:
            shutil.rmtree(folder, ignore_errors=True)
    for kind, v in times.items():
        ok = "PASS" if max(v) < TARGETS[kind] else "FAIL"
        c = cpus[kind]
        print(
            f"demo {kind}: {min(v):.1f}-{max(v):.1f} s wall, {min(c):.1f}-{max(c):.1f} s CPU "
            f"(target < {TARGETS[kind]:g} s wall): {ok}"
        )


if __name__ == "__main__":
    main()
