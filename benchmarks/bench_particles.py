"""Particle sets -> Q fields: director error, defect precision/recall and timings.

Particles are sampled from analytic director fields (uniform positions, 40 per grid cell on
average, each along the local director tilted by a Gaussian of 10 degrees, random signs),
coarse-grained with hs from_particles (default kernel: width = l_n / 2), and compared with
the truth: the director error at nodes farther than 3 l_n from every defect, and the
defects of ds.hyperseed.defects() matched one-to-one within 2 l_n with the right charge.

Run: python benchmarks/bench_particles.py
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

import hyperseed_nb as hs
from hyperseed_nb.io.particles import read_gsd, read_lammps_dump
from hyperseed_nb.sources.particles import from_particles, sample_particles

PER_CELL = 40


def defect_director(centres, charges):
    def director(p):
        th = sum(
            q * np.arctan2(p[:, 1] - cy, p[:, 0] - cx) for (cx, cy), q in zip(centres, charges)
        )
        return np.stack([np.cos(th), np.sin(th)], axis=1)

    return director


def random_defects(k, rng, margin=0.12, apart=0.16):
    pts = []
    while len(pts) < k:
        p = rng.uniform(margin, 1 - margin, 2)
        if all(np.hypot(*(p - q)) > apart for q in pts):
            pts.append(p)
    return np.array(pts), np.array([0.5, -0.5] * (k // 2))


def periodic_director(x0, y0):
    def director(p):
        psi = np.sin(2 * np.pi * (p[:, 0] - x0)) + 1j * np.sin(2 * np.pi * (p[:, 1] - y0))
        th = 0.5 * np.angle(psi)
        return np.stack([np.cos(th), np.sin(th)], axis=1)

    pos = np.array([(x0, y0), (x0 + 0.5, y0 + 0.5), (x0 + 0.5, y0), (x0, y0 + 0.5)]) % 1.0
    return director, pos, np.array([0.5, 0.5, -0.5, -0.5])


def angle_error(n_got, n_true):
    return np.degrees(np.arccos(np.clip(np.abs(np.sum(n_got * n_true, axis=-1)), 0, 1)))


def match(found, pos, charges, radius, period=None):
    """(true positives, detections, truths): one-to-one within radius, same charge."""
    used, hits = set(), 0
    for p, q in zip(found.positions, found.charges):
        d = np.abs(pos - p)
        if period is not None:
            d = np.minimum(d, period - d)
        d = np.hypot(d[:, 0], d[:, 1])
        for j in np.argsort(d):
            if d[j] > radius:
                break
            if j not in used and np.isclose(charges[j], q):
                used.add(j)
                hits += 1
                break
    return hits, len(found.positions), len(pos)


def timed(f):
    t = time.perf_counter()
    out = f()
    return out, time.perf_counter() - t


def planar_case(seeds=5, n=128, l_n=0.02, k=8, per_cell=PER_CELL, scatter=10.0):
    errs, tp, det, tru, t_cg, t_def, npart = [], 0, 0, 0, [], [], 0
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        centres, charges = random_defects(k, rng)
        truth = hs.datasets.analytic_defects(centres, charges, n=n, l_n=l_n)
        x, y = truth.x.values, truth.y.values
        h = x[1] - x[0]
        box = [(x[0] - h / 2, x[-1] + h / 2), (y[0] - h / 2, y[-1] + h / 2)]
        director = defect_director(centres, charges)
        P, U = sample_particles(director, box, per_cell * n * n, scatter=scatter, rng=rng)
        npart = len(P)
        ds, t = timed(lambda: from_particles(P, U, x=x, y=y, l_n=l_n))  # noqa: B023
        t_cg.append(t)
        X, Y = np.meshgrid(x, y)
        d = np.min([np.hypot(X - cx, Y - cy) for cx, cy in centres], axis=0)
        e = angle_error(ds.hyperseed.eigen()["n"].values, truth.hyperseed.eigen()["n"].values)
        errs.append(e[d > 3 * l_n])
        found, t = timed(ds.hyperseed.defects)
        t_def.append(t)
        a, b, c = match(found, centres, charges, 2 * l_n)
        tp, det, tru = tp + a, det + b, tru + c
    e = np.concatenate(errs)
    return e, tp / det, tp / tru, np.median(t_cg), np.median(t_def), npart, tru


def periodic_case(seeds=3, n=128):
    L, l_n = 1.0, 2.5 / n
    x = (np.arange(n) + 0.5) * L / n
    X, Y = np.meshgrid(x, x)
    errs, tp, det, tru, t_cg = [], 0, 0, 0, []
    for seed in range(seeds):
        rng = np.random.default_rng(100 + seed)
        x0, y0 = rng.uniform(-0.02, 0.02, 2) % 1.0  # defects within 2 % of the box edges
        director, pos, charges = periodic_director(x0, y0)
        P, U = sample_particles(director, [(0, L), (0, L)], PER_CELL * n * n, rng=rng)
        P = P + rng.integers(-3, 4, P.shape) * L  # unwrapped coordinates
        kw = {"x": x, "y": x, "box": [(0, L), (0, L)], "periodic": True, "l_n": l_n}
        ds, t = timed(lambda: from_particles(P, U, **kw))  # noqa: B023
        t_cg.append(t)
        nodes = np.stack([X.ravel(), Y.ravel()], axis=1)
        true_n = np.column_stack([director(nodes), np.zeros(len(nodes))]).reshape(n, n, 3)
        dx = [np.minimum(np.abs(X - px), L - np.abs(X - px)) for px, _ in pos]
        dy = [np.minimum(np.abs(Y - py), L - np.abs(Y - py)) for _, py in pos]
        d = np.min([np.hypot(a, b) for a, b in zip(dx, dy)], axis=0)
        e = angle_error(ds.hyperseed.eigen()["n"].values, true_n)
        errs.append(e[d > 3 * l_n])
        a, b, c = match(ds.hyperseed.defects(), pos, charges, 2 * l_n, period=L)
        tp, det, tru = tp + a, det + b, tru + c
    return np.concatenate(errs), tp / det, tp / tru, np.median(t_cg), tru


def wedge_case(n=40, l_n=0.04):
    truth = hs.datasets.wedge_line(n=n, l_n=l_n)
    x = truth.x.values
    h = x[1] - x[0]

    def director(p):
        th = 0.5 * np.arctan2(p[:, 1] - 0.49, p[:, 0] - 0.52)
        return np.stack([np.cos(th), np.sin(th), np.zeros_like(th)], axis=1)

    box = [(x[0] - h / 2, x[-1] + h / 2)] * 3
    P, U = sample_particles(director, box, PER_CELL * n**3, rng=7)
    ds, t_cg = timed(lambda: from_particles(P, U, x=x, y=x, z=x, l_n=l_n))
    Z, Y, X = np.meshgrid(x, x, x, indexing="ij")
    far = np.hypot(X - 0.52, Y - 0.49) > 3 * l_n
    e = angle_error(ds.hyperseed.eigen()["n"].values, truth.hyperseed.eigen()["n"].values)[far]
    lines, t_def = timed(ds.hyperseed.defects)
    off = np.hypot(lines.points[:, 0] - 0.52, lines.points[:, 1] - 0.49)
    return e, lines, off, t_cg, t_def, len(P)


def readers(n=64):
    import gsd.hoomd

    rng = np.random.default_rng(3)
    P = rng.uniform(0, 1, (PER_CELL * n * n, 3)) * [1, 1, 0.1]
    th = rng.uniform(0, np.pi, len(P))
    q = np.column_stack([np.cos(th / 2), np.zeros((len(P), 2)), np.sin(th / 2)])
    with tempfile.TemporaryDirectory() as tmp:
        g = Path(tmp) / "run.gsd"
        with gsd.hoomd.open(str(g), mode="w") as f:
            fr = gsd.hoomd.Frame()
            fr.configuration.box = [1, 1, 1, 0, 0, 0]
            fr.particles.N = len(P)
            fr.particles.position = P - 0.5
            fr.particles.orientation = q
            f.append(fr)
        _, t_gsd = timed(lambda: read_gsd(g, body_axis=(1, 0, 0)))
        d = Path(tmp) / "dump.lammpstrj"
        rows = np.column_stack([np.arange(1, len(P) + 1), np.ones(len(P)), P, q])
        head = (
            f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{len(P)}\nITEM: BOX BOUNDS pp pp pp\n"
            "0 1\n0 1\n0 0.1\nITEM: ATOMS id type x y z quatw quati quatj quatk"
        )
        np.savetxt(
            d, rows, fmt="%d %d %.6g %.6g %.6g %.6g %.6g %.6g %.6g", header=head, comments=""
        )
        _, t_dump = timed(lambda: read_lammps_dump(d, body_axis=(1, 0, 0)))
    return len(P), t_gsd, t_dump


def warm_up() -> None:
    """Compile the detectors first, so that the timings below are of the runs alone."""
    hs.datasets.analytic_defects(n=32).hyperseed.defects()
    hs.datasets.wedge_line(n=12).hyperseed.defects()


def main() -> None:
    warm_up()
    print("2-D, 8 defects per field, 5 fields, 128^2 grid, l_n = 2.56 cells, width = l_n / 2")
    e, p, r, t_cg, t_def, npart, tru = planar_case()
    print(f"  director error (> 3 l_n from cores): median {np.median(e):.2f} deg, "
          f"90th pct {np.percentile(e, 90):.2f} deg, max {e.max():.2f} deg")  # fmt: skip
    print(f"  defects within 2 l_n, right charge: precision {p:.3f}, recall {r:.3f} ({tru} true)")
    print(f"  from_particles {t_cg * 1e3:.0f} ms for {npart} particles "
          f"({npart / t_cg / 1e6:.1f} M/s), defects() {t_def * 1e3:.0f} ms")  # fmt: skip

    print("2-D periodic, 4 defects within 2 % of the edges, 3 fields, 128^2, unwrapped input")
    e, p, r, t_cg, tru = periodic_case()
    print(f"  director error: median {np.median(e):.2f} deg, 90th pct {np.percentile(e, 90):.2f}"
          f" deg; precision {p:.3f}, recall {r:.3f} ({tru} true); from_particles "
          f"{t_cg * 1e3:.0f} ms")  # fmt: skip

    print("3-D wedge line (+1/2 along z), 40^3 grid, l_n = 0.04")
    e, lines, off, t_cg, t_def, npart = wedge_case()
    print(f"  director error (> 3 l_n from the line): median {np.median(e):.2f} deg, "
          f"90th pct {np.percentile(e, 90):.2f} deg")  # fmt: skip
    print(f"  defects(): {lines!r}; max distance to the true line {off.max():.4f} "
          f"(2 l_n = 0.08)")  # fmt: skip
    print(f"  from_particles {t_cg:.2f} s for {npart} particles "
          f"({npart / t_cg / 1e6:.1f} M/s), defects() {t_def:.2f} s")  # fmt: skip

    print("2-D sensitivity (5 fields of 8 defects each): particles per cell, scatter")
    for per_cell, scatter in ((40, 10.0), (10, 10.0), (5, 20.0), (2, 30.0), (1, 30.0)):
        e, p, r, *_ = planar_case(per_cell=per_cell, scatter=scatter)
        q90 = np.percentile(e, 90)
        print(f"  {per_cell:3d} per cell, {scatter:4.0f} deg: median {np.median(e):5.2f} deg, "
              f"90th pct {q90:5.2f} deg, precision {p:.3f}, recall {r:.3f}")  # fmt: skip

    npart, t_gsd, t_dump = readers()
    print(f"readers, {npart} particles: read_gsd {t_gsd * 1e3:.0f} ms, "
          f"read_lammps_dump {t_dump:.2f} s")  # fmt: skip


if __name__ == "__main__":
    main()
