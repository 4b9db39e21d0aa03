"""A shared session's budget (issue 31, item 6): memory, idle CPU and first-run times.

Each notebook runs in a fresh kernel (nbclient), as a student works through them: the
kernels of earlier notebooks stay alive. Printed per notebook, against the limits:

- peak RSS of the kernel process (``VmHWM`` of /proc/<pid>/status, read before it stops);
- the kernel's CPU time over ``--idle`` seconds after its last cell (an explorer shown);
- processes it started and sockets it listens on (nothing the user did not ask for);
- the wall time of the whole notebook (the README says each runs in under a minute);
- at the end, the RSS of all kernels still alive together.

``--fresh`` first builds the image the way Binder's ``postBuild`` does, into an empty
cache folder (``HYPERSEED_NB_CACHE``), and times it, then reads each built-in dataset in
a fresh process from that cache. Without it the user's cache is used as it is.

Run: taskset -c 0 python benchmarks/bench_budget.py --fresh   (one core, as on Binder)
     python benchmarks/bench_budget.py --notebooks 01_quickstart --idle 5
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ("01_quickstart", "06_disclination_lines", "07_hyperstreamlines_3d")
PEAK_MB = {"01_quickstart": 500, "06_disclination_lines": 1200, "07_hyperstreamlines_3d": 1200}
TOGETHER_MB = 2000  # Binder's memory for one user
IDLE_CPU = 0.02  # CPU seconds per second of idle: none, beyond the odd wake-up
NOTEBOOK_S = 60.0  # "each runs in under a minute"
DATASETS = ("two_defect_disk", "saturn_ring", "quench3d")
LOAD_S = 0.2


def _status(pid: int, key: str) -> float:
    """A /proc/<pid>/status field in MB (VmHWM: peak RSS, VmRSS: now)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of every thread of the process so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _listening(pid: int) -> list[str]:
    import psutil

    try:
        conns = psutil.Process(pid).net_connections(kind="inet")
    except (psutil.Error, AttributeError):
        return []
    return sorted({f"{c.laddr.ip}:{c.laddr.port}" for c in conns if c.status == "LISTEN"})


def _kernel_ports(client) -> set[int]:
    info = client.km.get_connection_info()
    return {int(info[k]) for k in info if k.endswith("_port")}


def _env(cache: str | None) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    if cache:
        env["HYPERSEED_NB_CACHE"] = cache
        env.pop("NUMBA_CACHE_DIR", None)
    return env


def run_notebook(name: str, env: dict, idle: float, per_cell: bool = False):
    """Execute notebooks/<name>.ipynb in a new kernel; returns (row, client) with the
    kernel still running (the caller shuts it down)."""
    import nbformat
    import psutil
    from nbclient import NotebookClient

    nb = nbformat.read(ROOT / "notebooks" / f"{name}.ipynb", as_version=4)
    client = NotebookClient(
        nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}
    )
    t0 = time.perf_counter()
    client.km = client.create_kernel_manager()
    client.start_new_kernel(env=env)
    client.start_new_kernel_client()
    pid = client.km.provisioner.process.pid
    for i, cell in enumerate(nb.cells):
        t = time.perf_counter()
        client.execute_cell(cell, i)
        if per_cell and cell.cell_type == "code":
            first = cell.source.strip().splitlines()[0][:50] if cell.source.strip() else ""
            took = time.perf_counter() - t
            print(
                f"    cell {i:2d} {took:6.1f} s  rss {_status(pid, 'VmRSS'):6.0f} "
                f"peak {_status(pid, 'VmHWM'):6.0f} MB  {first}",
                flush=True,
            )
    wall = time.perf_counter() - t0
    c0 = _cpu_seconds(pid)
    time.sleep(idle)
    cpu = (_cpu_seconds(pid) - c0) / idle
    kids = [f"{p.pid}:{p.name()}" for p in psutil.Process(pid).children(recursive=True)]
    row = {
        "notebook": name,
        "wall": wall,
        "peak": _status(pid, "VmHWM"),
        "rss": _status(pid, "VmRSS"),
        "idle_cpu": cpu,
        "children": kids,
        # (the kernel's own ZMQ ports are not servers it started)
        "listening": [
            a for a in _listening(pid) if int(a.rsplit(":", 1)[1]) not in _kernel_ports(client)
        ],
        "explorer": any("explore(" in c.source for c in nb.cells if c.cell_type == "code"),
        "pid": pid,
    }
    return row, client


def fresh_image(cache: str, env: dict) -> None:
    """postBuild into an empty cache, timed; then each dataset read in a new process."""
    t = time.perf_counter()
    subprocess.run(["bash", str(ROOT / "postBuild")], env=env, check=True, capture_output=True)
    print(f"postBuild (kernels and datasets) into an empty cache: {time.perf_counter() - t:.1f} s")
    for name in DATASETS:
        code = (
            "import time, hyperseed_nb as hs; t = time.perf_counter(); "
            f"hs.datasets.{name}(); print(time.perf_counter() - t)"
        )
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True
        )
        s = float(out.stdout.split()[-1])
        print(f"  {name}() in a fresh process after postBuild: {s:.3f} s  {_ok(s < LOAD_S)}")


def _servers_ok(row: dict) -> bool:
    loopback = all(a.startswith("127.0.0.1:") for a in row["listening"])
    return not row["listening"] or (row["explorer"] and loopback and len(row["listening"]) <= 2)


def _ok(good: bool) -> str:
    return "PASS" if good else "FAIL"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--notebooks", default=",".join(NOTEBOOKS))
    ap.add_argument("--idle", type=float, default=10.0, help="idle seconds measured")
    ap.add_argument("--fresh", action="store_true", help="postBuild into an empty cache first")
    ap.add_argument("--per-cell", action="store_true", help="time and RSS after each cell")
    args = ap.parse_args()
    cores = len(os.sched_getaffinity(0))
    print(f"cores: {cores} (pin with taskset -c 0 for Binder's one)")
    folder = tempfile.mkdtemp(prefix="hs_budget_") if args.fresh else None
    env = _env(folder)
    clients = []
    try:
        if folder:
            fresh_image(folder, env)
        print(f"{'notebook':>24} {'wall s':>7} {'peak MB':>8} {'limit':>6} {'idle cpu':>9}  checks")
        for name in [n for n in args.notebooks.split(",") if n]:
            row, client = run_notebook(name, env, args.idle, args.per_cell)
            clients.append((row, client))
            checks = [
                f"peak {_ok(row['peak'] < PEAK_MB.get(name, TOGETHER_MB))}",
                f"idle {_ok(row['idle_cpu'] < IDLE_CPU)}",
                f"time {_ok(row['wall'] < NOTEBOOK_S)}",
                # a shown explorer serves its view (trame, on loopback); nothing else may
                f"no process/server {_ok(not row['children'] and _servers_ok(row))}",
            ]
            print(
                f"{name:>24} {row['wall']:7.1f} {row['peak']:8.0f} {PEAK_MB.get(name, 0):6d} "
                f"{row['idle_cpu']:8.3f}s  " + ", ".join(checks),
                flush=True,
            )
            if row["children"] or row["listening"]:
                print(f"{'':>26}children {row['children']}, listening {row['listening']}")
        alive = sum(_status(r["pid"], "VmRSS") for r, _ in clients)
        print(
            f"{len(clients)} kernels alive together: {alive:.0f} MB (limit {TOGETHER_MB}): "
            f"{_ok(alive < TOGETHER_MB)}"
        )
    finally:
        for _, client in clients:
            client.km.shutdown_kernel(now=True)
        if folder:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
