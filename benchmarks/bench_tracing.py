"""Tracing on a 512x512 four-defect field, 1000 random seeds, step 0.5 cell, max length 1.

(a) vtkStreamTracer (RK2) on the major-eigenvector field as a vector array,
(b) a loop of vtkHyperStreamline filters, one per seed (tracing + tubes),
(c) hyperseed_nb: orientation-aware tracer (both cores), and tracer + elliptic tubes
    (adaptive rings, the default; also timed with a ring at every traced point),
    and the public call ds.hyperseed.hyperstreamlines(seeds=...) on the same Dataset.
(a) and (c) are timed in alternating rounds, after an untimed warm-up round of both;
the ratios are given as the range of the per-round ratios. Prints wall time,
points/s, ratios, and segment reversals; and, since wall time on a shared machine
depends on what else runs, the CPU time of each call (the process's, all threads) and
points per CPU-second, with the load average before and after. The public call is also
timed on one thread (``numba.set_num_threads(1)``). Run by hand:

    python benchmarks/bench_tracing.py [--hyper-seeds 1000] [--rounds 5]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from hyperseed_nb import datasets
from hyperseed_nb.field.eigen import eigh3
from hyperseed_nb.render.geometry import elliptic_tubes, tube_scale
from hyperseed_nb.tracing import TraceField, trace_arrays

N, SEEDS, STEP, MAX_LEN = 512, 1000, 0.5, 1.0


def reversals(lines: list[np.ndarray]) -> tuple[int, int]:
    """(reversing consecutive segment pairs, lines with at least one)."""
    total, bad = 0, 0
    for p in lines:
        d = np.diff(p[:, :2], axis=0)
        d = d[np.linalg.norm(d, axis=1) > 0]
        r = int(np.sum(np.einsum("ij,ij->i", d[1:], d[:-1]) < 0)) if len(d) > 1 else 0
        total += r
        bad += r > 0
    return total, bad


def centre_line_deviation(points: np.ndarray, offsets: np.ndarray, keep: np.ndarray) -> float:
    """Largest distance of a dropped point from the segment between its kept neighbours."""
    idx = np.flatnonzero(keep)
    line_of = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    nxt = np.searchsorted(idx, np.arange(len(points)))  # next kept index (or itself)
    drop = ~keep
    b = idx[nxt[drop]]
    a = idx[nxt[drop] - 1]
    assert np.all(line_of[a] == line_of[b])
    p, q, x = points[a], points[b], points[drop]
    d = q - p
    u = np.clip(np.einsum("ij,ij->i", x - p, d) / np.einsum("ij,ij->i", d, d), 0, 1)
    return float(np.max(np.linalg.norm(x - p - u[:, None] * d, axis=1), initial=0.0))


def vtk_lines(poly) -> list[np.ndarray]:
    pts = np.asarray(poly.points)
    lines = poly.lines
    out, i = [], 0
    while i < len(lines):
        n = lines[i]
        out.append(pts[lines[i + 1 : i + 1 + n]])
        i += n + 1
    return out


def stream_tracer(grid, seeds, step: float, max_len: float, h: float):
    """vtkStreamTracer (RK2, both directions) on the grid's active vectors from the seed
    points: ``step`` in cells, ``max_len`` per direction in units of x."""
    import vtk

    st = vtk.vtkStreamTracer()
    st.SetInputData(grid)
    st.SetSourceData(seeds)
    st.SetIntegratorTypeToRungeKutta2()
    st.SetIntegrationStepUnit(2)  # cell length
    st.SetInitialIntegrationStep(step)
    st.SetMaximumPropagation(max_len)
    st.SetMaximumNumberOfSteps(int(2 * max_len / (step * h)) + 10)
    st.SetIntegrationDirectionToBoth()
    st.SetComputeVorticity(False)
    return st


def main() -> None:
    import pyvista as pv
    import vtk

    ap = argparse.ArgumentParser()
    ap.add_argument(
        "--hyper-seeds",
        type=int,
        default=SEEDS,
        help="seeds for the vtkHyperStreamline loop (timed per seed, scaled)",
    )
    ap.add_argument("--rounds", type=int, default=5, help="paired rounds of (a) and (c)")
    args = ap.parse_args()
    pos = [(0.3, 0.3), (0.7, 0.7), (0.3, 0.7), (0.7, 0.3)]
    ds = datasets.analytic_defects(pos, [0.5, 0.5, -0.5, -0.5], n=N, l_n=0.01, core="biaxial")
    Q = ds["Q"].values
    x, y = ds.x.values, ds.y.values
    h = float(x[1] - x[0])
    rng = np.random.default_rng(0)
    seeds = rng.uniform(0.02, 0.98, size=(SEEDS, 2))

    # (a) vtkStreamTracer on the eigenvector field
    _, vec = eigh3(Q)
    grid = pv.ImageData(dimensions=(N, N, 1), spacing=(h, h, 1.0), origin=(x[0], y[0], 0.0))
    grid.point_data["n"] = vec[..., 0, :].reshape(-1, 3)
    grid.point_data.active_vectors_name = "n"
    src = pv.PolyData(np.column_stack([seeds, np.zeros(SEEDS)]))
    st = stream_tracer(grid, src, STEP, MAX_LEN, h)
    st.Update()
    out_a = pv.wrap(st.GetOutput())
    rev_a = reversals(vtk_lines(out_a))

    # (b) vtkHyperStreamline, one filter per seed
    D = Q + np.eye(3) / 3
    grid_t = pv.ImageData(dimensions=(N, N, 1), spacing=(h, h, 1.0), origin=(x[0], y[0], 0.0))
    grid_t.point_data["D"] = D.reshape(-1, 9)
    grid_t.GetPointData().SetActiveTensors("D")
    nh = min(args.hyper_seeds, SEEDS)
    pts_b = 0
    lines_b = []
    t0 = time.perf_counter()
    for p in seeds[:nh]:
        hs_ = vtk.vtkHyperStreamline()
        hs_.SetInputData(grid_t)
        hs_.SetStartPosition(p[0], p[1], 0.0)
        hs_.SetIntegrationEigenvectorToMajor()
        hs_.SetIntegrationDirectionToIntegrateBothDirections()
        hs_.SetIntegrationStepLength(STEP)  # fraction of a cell
        hs_.SetStepLength(STEP * h)
        hs_.SetMaximumPropagationDistance(MAX_LEN)
        hs_.SetNumberOfSides(12)
        hs_.SetRadius(0.5 * h)
        hs_.Update()
        o = hs_.GetOutput()
        pts_b += o.GetNumberOfPoints()
    t_b = (time.perf_counter() - t0) * SEEDS / nh
    del lines_b

    # (c) this tracer, paired round by round with (a); and the public call
    field = TraceField(Q, x, y)
    opts = dict(step=STEP, max_length=MAX_LEN, cl_stop=0.0)
    # compiled; then round 0 is an untimed warm-up round of both (a process's first
    # large calls fault their result memory in)
    elliptic_tubes(trace_arrays(field, seeds[:10], **opts), spacing=0.02, sides=12)
    import numba

    threads = numba.get_num_threads()
    load0 = os.getloadavg()
    t_as, t_cs, t_cts, t_ps, t_p1 = [], [], [], [], []
    c_as, c_ps, c_p1 = [], [], []  # CPU seconds (process_time: every thread's)
    for _ in range(args.rounds + 1):
        st.Modified()
        t0, c0 = time.perf_counter(), time.process_time()
        st.Update()
        t_as.append(time.perf_counter() - t0)
        c_as.append(time.process_time() - c0)
        t0 = time.perf_counter()
        L = trace_arrays(field, seeds, **opts)
        t1 = time.perf_counter()
        mesh = elliptic_tubes(L, spacing=0.02, sides=12)
        t2, c2 = time.perf_counter(), time.process_time()
        P = ds.hyperseed.hyperstreamlines(seeds=seeds, stop_at_defects=False, **opts)
        t3, c3 = time.perf_counter(), time.process_time()
        numba.set_num_threads(1)
        ds.hyperseed.hyperstreamlines(seeds=seeds, stop_at_defects=False, **opts)
        t4, c4 = time.perf_counter(), time.process_time()
        numba.set_num_threads(threads)
        t_cs.append(t1 - t0)
        t_cts.append(t2 - t0)
        t_ps.append(t3 - t2)
        t_p1.append(t4 - t3)
        c_ps.append(c3 - c2)
        c_p1.append(c4 - c3)
    load1 = os.getloadavg()
    t_as, t_cs, t_cts, t_ps, t_p1, c_as, c_ps, c_p1 = (
        np.array(v[1:]) for v in (t_as, t_cs, t_cts, t_ps, t_p1, c_as, c_ps, c_p1)
    )
    best_c, best_ct = float(np.median(t_cs)), float(np.median(t_cts))
    rev_c = reversals([L.line(k) for k in range(len(L))])
    # the same tubes with a ring at every traced point (what vtkHyperStreamline does)
    best_full = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        full = elliptic_tubes(L, spacing=0.02, sides=12, tolerance=0)
        best_full = min(best_full, time.perf_counter() - t0)
    # fidelity of the adaptive rings: distance of every dropped point from the
    # simplified centre line, in grid cells
    scale = tube_scale(L, 0.02)
    tol = 0.02 * scale * float(L.eigenvalues[:, 1].max())
    keep, _ = L._simplify_mask(tol, None, 5.0, 32)
    dev = centre_line_deviation(L.points, L.offsets, keep)

    print(
        f"512x512 four-defect field, {SEEDS} seeds, step {STEP} cell, max length {MAX_LEN}, "
        "both directions"
    )
    print(f"{'':>28} {'wall s':>8} {'points':>9} {'points/s':>10} {'reversals (lines)':>18}")
    print(
        f"{'(a) vtkStreamTracer RK2':>28} {np.median(t_as):8.3f} {out_a.n_points:9d} "
        f"{out_a.n_points / np.median(t_as):10.3g} {rev_a[0]:>10d} ({rev_a[1]})"
    )
    note = "" if nh == SEEDS else f"  [timed on {nh} seeds, scaled]"
    print(f"{'(b) vtkHyperStreamline loop':>28} {t_b:8.3f} {'':>9} {'':>10} {'(tubes)':>18}{note}")
    print(
        f"{'(c) hyperseed_nb tracer':>28} {best_c:8.3f} {L.n_points:9d} "
        f"{L.n_points / best_c:10.3g} {rev_c[0]:>10d} ({rev_c[1]})"
    )
    print(
        f"{'(c) tracer + elliptic tubes':>28} {best_ct:8.3f} {mesh.n_points:9d} vertices "
        f"(adaptive rings: {keep.mean():.1%} of the points; dropped points lie at most "
        f"{dev / h:.3f} cells = {dev / tol:.2f} x tolerance from the centre line)"
    )
    print(
        f"{'(c) tubes, ring every point':>28} {best_c + best_full:8.3f} {full.n_points:9d} vertices"
        f"  (vtkHyperStreamline: {pts_b * SEEDS // nh} vertices)"
    )

    def span(r: np.ndarray) -> str:
        return f"{r.min():.1f}-{r.max():.1f}x, median {np.median(r):.1f}x"

    def ms(label: str, rows: dict) -> None:
        print(
            label,
            " | ".join(f"{k} " + " ".join(f"{t * 1e3:.0f}" for t in v) for k, v in rows.items()),
        )

    ms("per round, ms:", {"(a)": t_as, "(c)": t_cs, "(c) + tubes": t_cts, "public": t_ps,
                          "public, 1 thread": t_p1})  # fmt: skip
    ms("CPU ms per round:", {"(a)": c_as, "public": c_ps, "public, 1 thread": c_p1})
    print(
        f"load average (1, 5, 15 min) before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
        f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}; {os.cpu_count()} cores, "
        f"{threads} numba threads"
    )
    print(f"medians over {args.rounds} rounds; ratios paired round by round (range):")
    print(f"  (a)/(c) tracing                {span(t_as / t_cs)} (target >= 8x)")
    print(
        f"  (a)/public hyperstreamlines()  {span(t_as / t_ps)} (target >= 8x quiet, >= 5x loaded)"
    )
    print(f"  (a)/public, one thread         {span(t_as / t_p1)}")
    pa, pp = out_a.n_points / c_as, P.n_points / c_ps
    print(
        f"  points per CPU-second: (a) {np.median(pa):.3g}, public {np.median(pp):.3g} "
        f"({span(pp / pa)}), public on one thread {np.median(P.n_points / c_p1):.3g} "
        f"({span(P.n_points / c_p1 / pa)})"
    )
    print(f"  (b)/(c) tracing + tubes        {span(t_b / t_cts)} (target >= 10x)")
    print(f"  (b)/(c) with a ring at every point {t_b / (best_c + best_full):.1f}x")


if __name__ == "__main__":
    main()
