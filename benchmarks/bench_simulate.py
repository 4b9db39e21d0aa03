"""Semi-implicit LdG stepper vs a plain explicit-Euler numpy stepper at its stability limit.

Both relax the same 256x256 in-plane isotropic quench (the many-defect case:
unit periodic square, l_n = 0.008, h = l_n / 2.05) to t = 10 tau. Printed: steps,
steps/s, wall time, final free energy, and the ratios. Run by hand:

    python benchmarks/bench_simulate.py
"""

from __future__ import annotations

import importlib
import time

import numpy as np

sim = importlib.import_module("hyperseed_nb.sources.simulate")  # (hs.simulate: the function)
ldg = importlib.import_module("hyperseed_nb.sources.ldg")  # the model and its kernels


N, LN, T_END, SEED, REPEAT = 256, 0.008, 10.0, 0, 3


def explicit_euler(q0: np.ndarray, p: sim.LdGParameters, h: float, t_end: float):
    """Forward Euler, periodic 5-point Laplacian with np.roll, dt at 0.95 x stability limit."""
    lam_max = p.Gamma * (8.0 * p.L1 / h**2 + p.lipschitz())
    dt = 0.95 * 2.0 / lam_max
    nsteps = int(np.ceil(t_end / dt))
    dt = t_end / nsteps
    q = q0.copy()
    for _ in range(nsteps):
        lap = (
            np.roll(q, 1, 1) + np.roll(q, -1, 1) + np.roll(q, 1, 2) + np.roll(q, -1, 2) - 4 * q
        ) / h**2
        q = q + dt * p.Gamma * (p.L1 * lap - ldg.bulk_force(q, p))
    return q, nsteps, dt


def main() -> None:
    p = sim.LdGParameters(L1=LN**2)
    h = 1.0 / N
    sim.simulate(n=32, l_n=0.07, times=[0.2], rng=SEED)  # compile the kernels
    t_semi = np.inf
    for _ in range(REPEAT):  # best of REPEAT: the machine is shared
        t0 = time.perf_counter()
        ds = sim.simulate(n=N, l_n=LN, times=[T_END], rng=SEED)
        t_semi = min(t_semi, time.perf_counter() - t0)
    steps_semi = int(np.ceil(T_END / ds.attrs["dt"]))
    F_semi = float(ds["free_energy"].values[-1])

    q0 = sim.simulate(n=N, l_n=LN, times=[0.0], rng=SEED)["Q"].values[0]
    q0 = sim.to_components(q0)
    t_exp = np.inf
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        q_exp, steps_exp, dt_exp = explicit_euler(q0, p, h, T_END)
        t_exp = min(t_exp, time.perf_counter() - t0)
    # a converged reference (strang, dt = 0.01) for the accuracy of both
    F_ref = float(sim.simulate(n=N, l_n=LN, times=[T_END], rng=SEED, dt=0.01)["free_energy"][-1])
    F_exp = sim.free_energy(q_exp, p, h, periodic=True)

    print(f"256x256 quench to t = {T_END} tau (l_n = {LN}, h = {h:.5f})")
    print(f"{'stepper':>16} {'dt':>8} {'steps':>6} {'steps/s':>9} {'wall s':>8} {'F(t_end)':>12}")
    print(
        f"{'explicit numpy':>16} {dt_exp:8.4f} {steps_exp:6d} {steps_exp / t_exp:9.1f} "
        f"{t_exp:8.2f} {F_exp:12.6g}"
    )
    print(
        f"{'strang split':>16} {ds.attrs['dt']:8.4f} {steps_semi:6d} "
        f"{steps_semi / t_semi:9.1f} {t_semi:8.2f} {F_semi:12.6g}"
    )
    print(f"speed-up to the same time: {t_exp / t_semi:.1f}x (target >= 10x)")
    print(
        f"relative free-energy difference: {abs(F_semi - F_exp) / abs(F_exp) * 100:.2f} % "
        "(target <= 1 %)"
    )
    print(
        f"error against a converged run (dt = 0.01, F = {F_ref:.6g}): explicit "
        f"{abs(F_exp - F_ref) / abs(F_ref) * 100:.2f} %, strang "
        f"{abs(F_semi - F_ref) / abs(F_ref) * 100:.2f} %"
    )


if __name__ == "__main__":
    main()
