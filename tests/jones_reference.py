"""A plain numpy Jones-matrix product, written apart from the package's optics: the
reference the tests and the benchmark compare against."""

import numpy as np


def reference_pom(Q, inside, light, ax, ay, thickness_um, lam_nm, n_o, n_e, pol_deg, ana_deg):
    """Intensity (A, B) through layers Q (L, A, B, 3, 3): explicit 2x2 Jones matrices,
    multiplied layer by layer."""
    w, v = np.linalg.eigh(np.where(np.isfinite(Q), Q, 0.0))
    n = v[..., :, -1]  # the major eigenvector (eigh sorts ascending)
    S = 1.5 * w[..., -1]
    ok = inside & np.isfinite(Q).all(axis=(-1, -2))
    s_eq = np.median(S[ok])
    L = Q.shape[0]
    d = 1000.0 * thickness_um / L
    theta = np.arctan2(n[..., ay], n[..., ax])
    cos_t = np.abs(n[..., light])
    n_eff = n_o * n_e / np.sqrt(n_e**2 * cos_t**2 + n_o**2 * (1 - cos_t**2))
    gamma = 2 * np.pi * (n_eff - n_o) * d / lam_nm * np.where(ok, S / s_eq, 0.0)
    c, s = np.cos(theta), np.sin(theta)
    M = np.zeros(Q.shape[1:3] + (2, 2), complex)
    M[..., 0, 0] = M[..., 1, 1] = 1.0
    for k in range(L):
        R = np.stack([np.stack([c[k], s[k]], -1), np.stack([-s[k], c[k]], -1)], -2)
        D = np.zeros(Q.shape[1:3] + (2, 2), complex)
        D[..., 0, 0] = np.exp(-0.5j * gamma[k])
        D[..., 1, 1] = np.exp(0.5j * gamma[k])
        J = np.swapaxes(R, -1, -2) @ D @ R
        M = J @ M
    p = np.deg2rad(pol_deg)
    a = np.deg2rad(ana_deg)
    E = M @ np.array([np.cos(p), np.sin(p)])
    out = np.abs(E[..., 0] * np.cos(a) + E[..., 1] * np.sin(a)) ** 2
    return np.where(ok.any(axis=0), out, np.nan)
