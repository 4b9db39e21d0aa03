"""Throughput of the batched 3x3 eigensolver against np.linalg.eigh, same run: on one core,
then the closed form on every core (as the pipeline runs it; eigh's batch is serial);
then the public ``ds.hyperseed.eigen()`` of a 512^2 field with every output read
(validation, the Dataset, eigenvalues, n, m, l, S and biaxiality), against eigh of its Q.

Run: python benchmarks/bench_eigen.py   (ratios: min-max over the rounds)
     python benchmarks/bench_eigen.py --public   (the public row only)
"""

from __future__ import annotations

import os
import time

import numpy as np


def _random_field(shape, rng):
    A = rng.normal(size=shape + (3, 3))
    A = 0.5 * (A + np.swapaxes(A, -1, -2))
    return A - np.trace(A, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3


def _best(f, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def public(rounds: int = 5) -> list[float]:
    """``ds.hyperseed.eigen()`` with all outputs read, as x np.linalg.eigh, per round."""
    import hyperseed_nb as hs

    ds = hs.datasets.analytic_defects(n=512, noise=0.05, rng=1)
    Q = ds["Q"].values

    def call():
        e = ds.hyperseed.eigen()
        for name in e.data_vars:
            np.asarray(e[name].values).sum()  # read every output

    def ref():
        vals, vecs = np.linalg.eigh(Q)
        vals.sum(), vecs.sum()

    call()  # compile / load the kernels
    ratios = []
    for _ in range(rounds):  # alternated, best of 3 each
        t_ref = _best(ref)
        ratios.append(t_ref / _best(call))
    span = f"{min(ratios):.2f}-{max(ratios):.2f}x eigh"
    print(f"{'512x512':>12} {'ds.hyperseed.eigen()':>22} {span:>18}")
    print(f"  target >= 10x: {'PASS' if np.median(ratios) >= 10 else 'FAIL'} (median)")
    return ratios


def main() -> None:
    import sys

    if "--public" in sys.argv:
        public()
        return
    import numba

    from hyperseed_nb.field.eigen import eigh3

    cores = numba.get_num_threads()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    rng = np.random.default_rng(0)
    eigh3(_random_field((4,), rng))  # compile
    eigh3(_random_field((4,), rng), backend="jacobi")
    print(f"{'field':>12} {'solver':>16} {'tensors/s':>12} {'x eigh (rounds)':>18}")
    solvers = [("closed", 1), ("jacobi", 1), ("closed", cores)]
    for shape in [(512, 512), (160, 160, 160)]:
        A = _random_field(shape, rng)
        N = A.size // 9
        ratios: dict = {s: [] for s in solvers}
        rates: dict = {s: [] for s in solvers}
        for _ in range(3):  # rounds: eigh and every solver, side by side
            t_ref = _best(lambda A=A: np.linalg.eigh(A), repeat=1)
            for backend, threads in solvers:
                numba.set_num_threads(threads)
                t = _best(lambda A=A, b=backend: eigh3(A, backend=b))
                ratios[backend, threads].append(t_ref / t)
                rates[backend, threads].append(N / t)
        label = "x".join(map(str, shape))
        for (backend, threads), r in ratios.items():
            name = f"{backend}, {threads} core{'s' if threads > 1 else ''}"
            rate = np.median(rates[backend, threads])
            print(f"{label:>12} {name:>16} {rate:12.3e} {min(r):8.2f}-{max(r):.2f}")
        del A
    public()


if __name__ == "__main__":
    main()
