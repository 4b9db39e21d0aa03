"""Interior line ends of the default placement against a plain Jobard-Lefer, same fields.

The default is ``ds.hyperseed.hyperstreamlines()`` (topological seeds, then the gaps
filled, ends carried on and joined); the reference is the plain numpy Jobard-Lefer of
``bench_placement.py`` (d_sep = l_s, d_test = l_s / 2, the same cores), both measured
by the package's metrics (``interior_ends``: ends farther than l_s / 2 from the
boundary and from every defect's template circle). Also prints the default's coverage,
coverage within l_s / 2, clutter and spacing CV, which the ends must not be bought
with. Deterministic (no timing). Target: default / Jobard-Lefer <= 1.0. Run by hand:

    python benchmarks/bench_line_ends.py [--quick]
"""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np
from bench_placement import numpy_jl  # (benchmarks/ is the script's folder)

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.pipeline import forget, stages_of


def fields(quick: bool) -> dict:
    pair = [(0.47, 0.5), (0.53, 0.5)]
    four = [(0.3, 0.5), (0.7, 0.52), (0.5, 0.21), (0.45, 0.8)]
    rng = np.random.default_rng(3)
    twenty = rng.uniform(0.1, 0.9, size=(20, 2))
    out = {
        "two_defect_disk": datasets.two_defect_disk().isel(t=-1),
        "many_defect_square (20)": datasets.many_defect_square().isel(t=-1),
        "4 defects, noise 0.03": datasets.analytic_defects(
            four, [0.5, -0.5, 0.5, -0.5], n=256, l_n=0.01, noise=0.03, rng=1
        ),
        "20 defects, noise 0.1": datasets.analytic_defects(
            twenty, [0.5, -0.5] * 10, n=256, l_n=0.01, noise=0.1, rng=1
        ),
        "split +1, aster": datasets.analytic_defects(pair, [0.5, 0.5], n=256, l_n=0.01, disk=True),
    }
    if not quick:
        out["split vortex, noise 0.03"] = datasets.analytic_defects(
            pair, [0.5, 0.5], n=256, l_n=0.01, disk=True, phase=np.pi / 2, noise=0.03, rng=2
        )
    return out


def main() -> None:
    quick = "--quick" in sys.argv
    cols = ("coverage", "coverage_half", "clutter", "spacing_cv")
    print(f"{'field':26s} {'default':>8s} {'JL':>6s} {'ratio':>6s}   default: " + " ".join(cols))
    total_d = total_j = 0
    ratios = []
    for name, ds in fields(quick).items():
        forget()
        pipe = stages_of(ds)
        ls = pipe.ctx.default_spacing
        lines = pipe.lines(0, hs.Placement())
        m = pipe.metrics(0, lines)
        plain = replace(numpy_jl(pipe, ls), settings=hs.Placement(spacing=ls))
        ref = pipe.metrics(0, plain)
        d, j = m["interior_ends"], ref["interior_ends"]
        total_d += d
        total_j += j
        ratios.append(d / max(j, 1))
        vals = " ".join(f"{m[c]:.3f}" for c in cols)
        print(f"{name:26s} {d:8d} {j:6d} {d / max(j, 1):6.2f}   {vals}")
    print(
        f"all fields: {total_d} / {total_j} = {total_d / max(total_j, 1):.2f}x the Jobard-Lefer "
        f"interior ends (per field {min(ratios):.2f}-{max(ratios):.2f}x; target <= 1.0)"
    )


if __name__ == "__main__":
    main()
