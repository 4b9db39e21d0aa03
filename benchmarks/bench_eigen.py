"""Throughput of the batched 3x3 eigensolver against np.linalg.eigh, same run, one core.

Run: python benchmarks/bench_eigen.py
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


def main() -> None:
    import numba

    from hyperseed_nb.field.eigen import eigh3

    numba.set_num_threads(1)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    rng = np.random.default_rng(0)
    eigh3(_random_field((4,), rng))  # compile
    eigh3(_random_field((4,), rng), backend="jacobi")
    print(f"{'field':>10} {'solver':>10} {'tensors/s':>12} {'x eigh':>8}")
    for shape in [(512, 512), (160, 160, 160)]:
        A = _random_field(shape, rng)
        N = A.size // 9
        t_ref = _best(lambda A=A: np.linalg.eigh(A), repeat=2)
        label = "x".join(map(str, shape))
        print(f"{label:>10} {'eigh':>10} {N / t_ref:12.3e} {1.0:8.2f}")
        for backend in ("closed", "jacobi"):
            t = _best(lambda A=A, b=backend: eigh3(A, backend=b))
            print(f"{label:>10} {backend:>10} {N / t:12.3e} {t_ref / t:8.2f}")
        del A


if __name__ == "__main__":
    main()
