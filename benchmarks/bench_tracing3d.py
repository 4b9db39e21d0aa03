"""3-D tracing: 2000 random seeds in a 128^3 field with a disclination loop and two wedge
lines, step 0.5 cell, max length 0.5, both directions.

(a) vtkStreamTracer (RK2) on the major-eigenvector field as a vector array (it cannot
    know that n and -n are the same direction: its lines reverse where the stored sign
    flips, and the benchmark counts those reversals),
(b) hyperseed_nb's 3-D tracer (trilinear Q, sign-aligned eigenvector, RK2), with no stop
    near the lines, so both trace comparable lengths.

Prints wall times over the runs (range, not the best), points per second, the ratio
measured in the same run and the reversals of each; and the CPU time of each call (the
process's, every thread) with points per CPU-second, and the load average, since on a
shared machine the wall times depend on what else runs. Target (issue 15): >= 3x. Run by
hand:

    python benchmarks/bench_tracing3d.py [--n 128] [--seeds 2000] [--runs 3]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from bench_tracing import stream_tracer, vtk_lines  # (benchmarks/ is the script's folder)

from hyperseed_nb.evaluate.metrics import reversals
from hyperseed_nb.field.eigen import eigh3
from hyperseed_nb.sources.lines3d import _field, _loop
from hyperseed_nb.tracing import TraceSettings
from hyperseed_nb.tracing.tracer3d import TraceField3D, trace3d

STEP, MAX_LEN = 0.5, 0.5


def csr_reversals(lines: list[np.ndarray]) -> int:
    """Reversing consecutive segment pairs of polylines (the package's 3-D measure)."""
    if not lines:
        return 0
    return reversals(np.vstack(lines), np.concatenate([[0], np.cumsum([len(p) for p in lines])]))


def main() -> None:
    import pyvista as pv

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=128)
    ap.add_argument("--seeds", type=int, default=2000)
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    director, distance, _ = _loop(0.25, 30.0)
    ds = _field(director, distance, args.n, 0.02, 0.6, 0.0, None, [np.zeros((1, 3))], [True],
                ["loop"], "bench")  # fmt: skip
    Q = ds["Q"].values
    x = ds.x.values
    h = float(x[1] - x[0])
    seeds = np.random.default_rng(0).uniform(0.05, 0.95, size=(args.seeds, 3))

    _, vec = eigh3(Q)
    grid = pv.ImageData(dimensions=(args.n,) * 3, spacing=(h, h, h), origin=(x[0],) * 3)
    grid.point_data["n"] = vec[..., 0, :].reshape(-1, 3)
    grid.point_data.active_vectors_name = "n"
    src = pv.PolyData(seeds)
    st = stream_tracer(grid, src, STEP, MAX_LEN, h)

    valid = np.ones(Q.shape[:3], bool)
    field = TraceField3D.from_arrays(Q, x, x, x, valid=valid, periodic=False)
    settings = TraceSettings(step=STEP, max_length=MAX_LEN, cl_stop=0.0)  # (max_angle 45)
    trace3d(field, seeds[:10], settings)  # compile once
    t_vtk, t_ours, c_vtk, c_ours = [], [], [], []
    load0 = os.getloadavg()
    for _ in range(args.runs):
        t0, c0 = time.perf_counter(), time.process_time()
        st.Modified()
        st.Update()
        t1, c1 = time.perf_counter(), time.process_time()
        ours = trace3d(field, seeds, settings)
        t2, c2 = time.perf_counter(), time.process_time()
        t_vtk.append(t1 - t0)
        t_ours.append(t2 - t1)
        c_vtk.append(c1 - c0)
        c_ours.append(c2 - c1)
    load1 = os.getloadavg()
    out = pv.wrap(st.GetOutput())
    rev_vtk = csr_reversals(vtk_lines(out))
    rev_ours = reversals(ours.points, ours.offsets)
    ratio = np.array(t_vtk) / np.array(t_ours)
    print(f"field {args.n}^3, {args.seeds} seeds, step {STEP} cell, max length {MAX_LEN}")
    print(
        f"vtkStreamTracer : {min(t_vtk):.3f}-{max(t_vtk):.3f} s, {out.n_points} points "
        f"({out.n_points / np.median(t_vtk) / 1e6:.2f} M/s), reversals {rev_vtk}"
    )
    print(
        f"hyperseed_nb    : {min(t_ours):.3f}-{max(t_ours):.3f} s, {ours.n_points} points "
        f"({ours.n_points / np.median(t_ours) / 1e6:.2f} M/s), reversals {rev_ours}"
    )
    print(
        "per round, ms   : vtk "
        + " ".join(f"{1e3 * t:.0f}" for t in t_vtk)
        + " | ours "
        + " ".join(f"{1e3 * t:.0f}" for t in t_ours)
    )
    print(
        f"ratio           : {ratio.min():.1f}-{ratio.max():.1f}x, median {np.median(ratio):.1f}x "
        "(paired round by round; target >= 3x)"
    )
    # vtkStreamTracer stops where the stored sign flips and the interpolated vector
    # vanishes (stagnation), so it traces fewer points for the same seeds
    pps = (ours.n_points / np.array(t_ours)) / (out.n_points / np.array(t_vtk))
    print(f"points per second: {pps.min():.1f}-{pps.max():.1f}x vtkStreamTracer's")
    cpu = np.array(c_vtk) / np.array(c_ours)
    ppc = (ours.n_points / np.array(c_ours)) / (out.n_points / np.array(c_vtk))
    print(
        "CPU ms per round: vtk " + " ".join(f"{1e3 * t:.0f}" for t in c_vtk)
        + " | ours " + " ".join(f"{1e3 * t:.0f}" for t in c_ours)
    )  # fmt: skip
    print(
        f"CPU time ratio  : {cpu.min():.1f}-{cpu.max():.1f}x, median {np.median(cpu):.1f}x; "
        f"points per CPU-second {ppc.min():.1f}-{ppc.max():.1f}x, median {np.median(ppc):.1f}x"
    )
    print(
        f"load average (1, 5, 15 min) before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
        f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}; {os.cpu_count()} cores"
    )


if __name__ == "__main__":
    main()
