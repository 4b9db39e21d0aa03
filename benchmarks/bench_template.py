"""Defects + template on a 1024x1024 field with ~100 defects: wall time and stage fractions.

Run: python benchmarks/bench_template.py   (target: under 1 s on one core)
"""

from __future__ import annotations

import time

import numpy as np

from hyperseed_nb import datasets
from hyperseed_nb.field.context import FieldContext
from hyperseed_nb.field.eigen import eigh3, westin_from_eigenvalues
from hyperseed_nb.topology.defects import find_defects
from hyperseed_nb.topology.domain import Domain
from hyperseed_nb.topology.template import build_template


def main() -> None:
    import numba

    numba.set_num_threads(1)
    rng = np.random.default_rng(0)
    k = 100
    pos = rng.uniform(0.05, 0.95, size=(k, 2))
    charges = np.where(np.arange(k) % 2 == 0, 0.5, -0.5)
    ds = datasets.analytic_defects(pos, charges, n=1024, l_n=0.004, core="biaxial")
    Q = ds["Q"].values
    ctx = FieldContext.from_dataset(ds)
    dom = Domain.from_context(ctx)
    small = datasets.analytic_defects(pos[:4], charges[:4], n=64, l_n=0.02)
    find_defects(small["Q"].values, FieldContext.from_dataset(small))  # compile

    best = None
    for _ in range(3):
        t0 = time.perf_counter()
        lam, _ = eigh3(Q)
        w = westin_from_eigenvalues(lam + 1.0 / 3.0)
        t1 = time.perf_counter()
        found = find_defects(Q, ctx, c_l=w[..., 0], c_p=w[..., 1])
        t2 = time.perf_counter()
        T = build_template(found, dom, vertex_radius=2.5 * 0.004)
        t3 = time.perf_counter()
        stages = np.array([t1 - t0, t2 - t1, t3 - t2])
        if best is None or stages.sum() < best.sum():
            best = stages
    total = best.sum()
    print(
        f"1024x1024 field, {k} defects placed, {len(found)} found "
        f"(charges right: {np.sum(found.charges > 0)} + / {np.sum(found.charges < 0)} -), "
        f"{len(T.edges)} graph edges, {len(T.curves)} curves"
    )
    for name, t in zip(["eigen + Westin", "defects", "template"], best):
        print(f"  {name:>15}: {t:6.3f} s  ({t / total * 100:4.1f} %)")
    print(f"  {'total':>15}: {total:6.3f} s  (target < 1 s, one core)")


if __name__ == "__main__":
    main()
