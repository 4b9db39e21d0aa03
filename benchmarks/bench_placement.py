"""Placement quality and time of every method, side by side, on a set of fields.

Methods: the baselines (uniform, boundary), the paper's topological seeding, the
default topology-first placement (topological + fill), the evenly-spaced method, and
a plain numpy/Python Jobard-Lefer written here as the reference (d_sep = l_s,
d_test = l_s/2, RK2 at half a cell, the same defect cores and degeneracy stop).

Fields: the built-in datasets, a +1 split into two close +1/2 (vortex and aster far
fields), noisy analytic fields (sigma 0.03 per component) and a periodic random
quench from the simulator. l_s = 2 l_n everywhere.

Run: python benchmarks/bench_placement.py [--quick]   (times: min-max over 3 runs)
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from dataclasses import replace

import numpy as np

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.evaluate import metrics
from hyperseed_nb.pipeline import PlanarStages, forget, stages_of
from hyperseed_nb.tracing import assemble

METHODS = (
    ("uniform", "uniform", False),
    ("boundary", "boundary", False),
    ("topological (paper)", "topological", False),
    ("topological + fill", "topological", True),
    ("evenly", "evenly", False),
)


def fields(quick: bool) -> dict:
    pair = [(0.47, 0.5), (0.53, 0.5)]
    four = [(0.3, 0.5), (0.7, 0.52), (0.5, 0.21), (0.45, 0.8)]
    out = {
        "uniform_disk": datasets.uniform_disk().isel(t=-1),
        "two_defect_disk": datasets.two_defect_disk().isel(t=-1),
        "many_defect_square (20)": datasets.many_defect_square().isel(t=-1),
        "split +1, vortex": datasets.analytic_defects(
            pair, [0.5, 0.5], n=256, l_n=0.01, disk=True, phase=np.pi / 2
        ),
        "split +1, aster": datasets.analytic_defects(pair, [0.5, 0.5], n=256, l_n=0.01, disk=True),
        "4 defects, noise 0.03": datasets.analytic_defects(
            four, [0.5, -0.5, 0.5, -0.5], n=256, l_n=0.01, noise=0.03, rng=1
        ),
        "split vortex, noise 0.03": datasets.analytic_defects(
            pair, [0.5, 0.5], n=256, l_n=0.01, disk=True, phase=np.pi / 2, noise=0.03, rng=2
        ),
    }
    if not quick:
        out["periodic quench t=20"] = hs.simulate(
            n=256, l_n=0.008, boundary="periodic", initial="random", times=(20.0,), rng=3
        ).isel(t=0)
    return out


# ------------------------------------------------------------------ numpy Jobard-Lefer


class NumpyJobardLefer:
    """A plain (no numba) evenly-spaced placement: the reference the issue measured."""

    def __init__(self, pipe: PlanarStages, spacing: float) -> None:
        ctx = pipe.ctx
        Q = np.asarray(pipe.ds["Q"].values, float)
        self.xx, self.xy, self.yy = Q[..., 0, 0], Q[..., 0, 1], Q[..., 1, 1]
        self.x0, self.y0, self.dx, self.dy = ctx.x[0], ctx.y[0], ctx.dx, ctx.dy
        self.nx, self.ny = ctx.nx, ctx.ny
        self.inside = ctx.inside & np.isfinite(Q).all(axis=(-1, -2))
        order = np.hypot(self.xx - self.yy, 2 * self.xy)
        self.order_stop = 0.3 * float(np.median(order[self.inside]))
        cores = pipe.cores(0)
        self.cores = [] if cores is None else [tuple(c) for c in cores]
        self.h = 0.5 * ctx.h
        self.d_sep, self.d_test = spacing, 0.5 * spacing
        self.cell = self.d_test
        self.grid: dict[tuple[int, int], list] = {}
        x0, x1, y0, y1 = ctx.bounds
        self.bounds = (x0, x1, y0, y1)
        self.max_steps = int(2 * ((x1 - x0) + (y1 - y0)) / self.h)

    def _dir(self, px, py, rx, ry):
        fx, fy = (px - self.x0) / self.dx, (py - self.y0) / self.dy
        j, i = min(int(fx), self.nx - 2), min(int(fy), self.ny - 2)
        tx, ty = fx - j, fy - i
        w = ((1 - tx) * (1 - ty), tx * (1 - ty), (1 - tx) * ty, tx * ty)
        idx = ((i, j), (i, j + 1), (i + 1, j), (i + 1, j + 1))
        a = sum(wk * self.xx[c] for wk, c in zip(w, idx))
        b = sum(wk * self.xy[c] for wk, c in zip(w, idx))
        d = sum(wk * self.yy[c] for wk, c in zip(w, idx))
        if math.hypot(a - d, 2 * b) < self.order_stop:
            return None
        th = 0.5 * math.atan2(2 * b, a - d)
        vx, vy = math.cos(th), math.sin(th)
        return (vx, vy) if vx * rx + vy * ry >= 0 else (-vx, -vy)

    def _ok(self, px, py):
        x0, x1, y0, y1 = self.bounds
        if not (x0 <= px <= x1 and y0 <= py <= y1):
            return False
        if not self.inside[int(round((py - y0) / self.dy)), int(round((px - x0) / self.dx))]:
            return False
        return all((px - cx) ** 2 + (py - cy) ** 2 >= r * r for cx, cy, r in self.cores)

    def _near(self, px, py, radius, own=-1):
        ci, cj = int((py - self.bounds[2]) / self.cell), int((px - self.bounds[0]) / self.cell)
        ring = int(math.ceil(radius / self.cell))
        for a in range(ci - ring, ci + ring + 1):
            for b in range(cj - ring, cj + ring + 1):
                for sx, sy, lid in self.grid.get((a, b), ()):
                    if lid != own and (sx - px) ** 2 + (sy - py) ** 2 < radius * radius:
                        return True
        return False

    def _one_way(self, px, py, vx, vy, own):
        pts = []
        for _ in range(self.max_steps):
            k1 = self._dir(px, py, vx, vy)
            if k1 is None:
                break
            ax, ay = px + self.h * k1[0], py + self.h * k1[1]
            if not self._ok(ax, ay):
                break
            k2 = self._dir(ax, ay, k1[0], k1[1])
            if k2 is None:
                break
            vx, vy = 0.5 * (k1[0] + k2[0]), 0.5 * (k1[1] + k2[1])
            n = math.hypot(vx, vy)
            vx, vy = vx / n, vy / n
            nx_, ny_ = px + self.h * vx, py + self.h * vy
            if not self._ok(nx_, ny_) or self._near(nx_, ny_, self.d_test, own):
                break
            px, py = nx_, ny_
            pts.append((px, py))
        return pts

    def trace(self, p, own):
        v = self._dir(p[0], p[1], 1.0, 0.0)
        if v is None:
            return None
        fwd = self._one_way(p[0], p[1], v[0], v[1], own)
        bwd = self._one_way(p[0], p[1], -v[0], -v[1], own)
        return np.array(bwd[::-1] + [tuple(p)] + fwd)

    def place(self):
        lines, queue = [], deque()
        x0, x1, y0, y1 = self.bounds
        gx, gy = np.meshgrid(np.arange(x0 + self.d_sep / 2, x1, self.d_sep),
                             np.arange(y0 + self.d_sep / 2, y1, self.d_sep))  # fmt: skip
        lattice = np.column_stack([gx.ravel(), gy.ravel()])
        c = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
        lattice = lattice[np.argsort(np.linalg.norm(lattice - c, axis=1))]

        def accept(p):
            if not self._ok(*p) or self._near(p[0], p[1], self.d_sep):
                return False
            pts = self.trace(p, len(lines))
            if pts is None or len(pts) < 2:
                return False
            if np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)) < self.d_sep:
                return False
            for sx, sy in pts:
                key = (int((sy - y0) / self.cell), int((sx - x0) / self.cell))
                self.grid.setdefault(key, []).append((sx, sy, len(lines)))
            lines.append(pts)
            queue.append(pts)
            return True

        for p in lattice:
            if not accept(p):
                continue
            while queue:
                pts = queue.popleft()
                for k in range(0, len(pts) - 1, max(1, int(0.5 * self.d_sep / self.h))):
                    t = pts[k + 1] - pts[k]
                    t = t / np.linalg.norm(t)
                    nrm = np.array([-t[1], t[0]])
                    for side in (1, -1):
                        accept(pts[k] + side * self.d_sep * nrm)
        return lines


def numpy_jl(pipe: PlanarStages, spacing: float):
    polylines = NumpyJobardLefer(pipe, spacing).place()
    return assemble(pipe.trace_field(0), polylines, np.zeros((len(polylines), 2), np.int64))


# ------------------------------------------------------------------ the run


def measure(ds, label, method, fill, runs):
    ls = stages_of(ds).ctx.default_spacing
    times = []
    for _ in range(runs):
        forget()  # a fresh field: every stage counts
        pipe = stages_of(ds)
        t0 = time.perf_counter()
        if method == "numpy":
            L = numpy_jl(pipe, ls)
        else:
            pipe.defects(0)
            L = pipe.lines(0, hs.Placement(method=method, spacing=ls, fill=fill))
        times.append(time.perf_counter() - t0)
    L = replace(L, settings=hs.Placement(spacing=ls))  # (the numpy lines know no spacing)
    m = pipe.metrics(0, L)
    # coverage within l_s/2 of the area where the field has an in-plane director (a
    # quench leaves regions with n along z, where no in-plane line can exist)
    ok = in_plane(ds)
    m["half_in_plane"] = metrics.coverage(L.points, L.offsets, ok, ls / 2) if len(ok) else 1.0
    return {"method": label, "t_min": min(times), "t_max": max(times), **m}


def in_plane(ds) -> np.ndarray:
    """Grid points (every second node) where n has an in-plane direction and c_l is high."""
    e, w = ds.hyperseed.eigen(), ds.hyperseed.westin()
    nxy = np.hypot(e["n"].values[..., 0], e["n"].values[..., 1])
    cl = w["c_l"].values
    inside = ds["mask"].values if "mask" in ds else np.ones(cl.shape, bool)
    ok = inside & (nxy >= 0.1) & (cl >= 0.3 * np.median(cl[inside]))
    X, Y = np.meshgrid(ds.x.values, ds.y.values)
    return np.column_stack([X[ok], Y[ok]])[::2]


def main() -> None:
    quick = "--quick" in sys.argv
    runs = 1 if quick else 3
    # compile the kernels once
    warm = datasets.two_defect_disk().isel(t=-1)
    for _, m, f in METHODS:
        warm.hyperseed.hyperstreamlines(spacing=0.04, method=m, fill=f)
    rows = []
    cols = ("lines", "coverage", "coverage_half", "half_in_plane", "clutter", "spacing_cv",
            "interior_ends", "lines_in_cores", "reversals")  # fmt: skip
    head = f"{'field':26s} {'method':20s} " + " ".join(f"{c[:9]:>9s}" for c in cols)
    print(head + "   time s (min-max)")
    for fname, ds in fields(quick).items():
        for label, method, fill in METHODS + (("numpy Jobard-Lefer", "numpy", False),):
            r = measure(ds, label, method, fill, 1 if method == "numpy" else runs)
            r["field"] = fname
            rows.append(r)
            vals = " ".join(f"{r[c]:9d}" if isinstance(r[c], int) else f"{r[c]:9.3f}" for c in cols)
            print(f"{fname:26s} {label:20s} {vals}   {r['t_min']:.2f}-{r['t_max']:.2f}")
        print()
    summary(rows)


def summary(rows):
    def mean(label, key):
        return float(np.mean([r[key] for r in rows if r["method"] == label]))

    fill, even, jl = "topological + fill", "evenly", "numpy Jobard-Lefer"
    half = [r["coverage_half"] for r in rows if r["method"] == fill]
    half_ip = [r["half_in_plane"] for r in rows if r["method"] == fill]
    print("means over the fields:")
    for label in (m[0] for m in METHODS + (("numpy Jobard-Lefer", 0, 0),)):
        print(
            f"  {label:20s} coverage {mean(label, 'coverage'):.3f}  within l_s/2 "
            f"{mean(label, 'coverage_half'):.3f}  clutter {mean(label, 'clutter'):.3f}  "
            f"CV {mean(label, 'spacing_cv'):.3f}  interior ends {mean(label, 'interior_ends'):.1f}"
        )
    print("targets (topological + fill):")
    print(
        f"  coverage within l_s/2 mean {np.mean(half):.3f} (>= 0.9), min {min(half):.3f} (>= 0.8)"
    )
    print(
        f"    of the area with an in-plane director: mean {np.mean(half_ip):.3f}, "
        f"min {min(half_ip):.3f}"
    )
    print(f"  clutter {mean(fill, 'clutter'):.3f} (<= 0.05)")
    print(f"  spacing CV {mean(fill, 'spacing_cv'):.3f} (<= 0.3)")
    ratio = mean(fill, "interior_ends") / max(mean(even, "interior_ends"), 1e-9)
    print(f"  interior ends {mean(fill, 'interior_ends'):.1f} = {ratio:.2f} x evenly's (<= 0.5)")
    cores = sum(r["lines_in_cores"] + r["reversals"] for r in rows if r["method"] == fill)
    print(f"  lines in cores + reversals: {cores} (0)")
    t20 = [r for r in rows if r["field"].startswith("many_defect") and r["method"] in (fill, jl)]
    if len(t20) == 2:
        a, b = (t20[0], t20[1]) if t20[0]["method"] == fill else (t20[1], t20[0])
        print(
            f"  time on the 256^2 field with 20 defects: {a['t_min']:.2f}-{a['t_max']:.2f} s, "
            f"numpy Jobard-Lefer {b['t_min']:.2f} s ({b['t_min'] / a['t_max']:.1f}x slower)"
        )


if __name__ == "__main__":
    main()
