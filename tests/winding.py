"""Independent reference: count defects by the director winding around grid plaquettes."""

import numpy as np


def plaquette_charges(Q2d, periodic=False, mask=None):
    """Charge (multiples of 1/2) of every plaquette of an in-plane field Q (ny, nx, 3, 3)."""
    theta = 0.5 * np.arctan2(2 * Q2d[..., 0, 1], Q2d[..., 0, 0] - Q2d[..., 1, 1])

    def d(a, b):
        return (b - a + np.pi / 2) % np.pi - np.pi / 2

    if periodic:
        t00 = theta
        t10 = np.roll(theta, -1, axis=1)
        t11 = np.roll(t10, -1, axis=0)
        t01 = np.roll(theta, -1, axis=0)
    else:
        t00, t10, t11, t01 = theta[:-1, :-1], theta[:-1, 1:], theta[1:, 1:], theta[1:, :-1]
    w = d(t00, t10) + d(t10, t11) + d(t11, t01) + d(t01, t00)
    ch = np.round(w / (2 * np.pi) * 2) / 2
    if mask is not None:
        m = mask if periodic else (mask[:-1, :-1] & mask[:-1, 1:] & mask[1:, 1:] & mask[1:, :-1])
        ch = np.where(m, ch, 0)
    return ch


def count_defects(Q2d, periodic=False, mask=None):
    ch = plaquette_charges(Q2d, periodic, mask)
    return int(np.sum(ch > 0)), int(np.sum(ch < 0))
