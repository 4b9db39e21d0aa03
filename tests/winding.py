"""Independent references for defect charges, computed differently from the library.

The library wraps director-angle differences mod pi around each plaquette. Here the
winding is that of the complex order parameter psi = Qxx - Qyy + 2i Qxy (phase
2 theta), from the phases of products psi_{k+1} conj(psi_k): no angle is wrapped
by hand. ``circle_charge`` integrates it along a circle through bilinear
interpolation of psi, with no lattice plaquettes at all.
"""

import numpy as np
from scipy import ndimage


def _psi(Q2d):
    return (Q2d[..., 0, 0] - Q2d[..., 1, 1]) + 2j * Q2d[..., 0, 1]


def _turn(a, b):
    """Phase increment from a to b in (-pi, pi]."""
    return np.angle(b * np.conj(a))


def plaquette_charges(Q2d, periodic=False, mask=None):
    """Charge (multiples of 1/2) of every plaquette of an in-plane field Q (ny, nx, 3, 3)."""
    p = _psi(Q2d)
    if periodic:
        p00, p10 = p, np.roll(p, -1, axis=1)
        p11, p01 = np.roll(p10, -1, axis=0), np.roll(p, -1, axis=0)
    else:
        p00, p10, p11, p01 = p[:-1, :-1], p[:-1, 1:], p[1:, 1:], p[1:, :-1]
    w = _turn(p00, p10) + _turn(p10, p11) + _turn(p11, p01) + _turn(p01, p00)
    ch = np.round(w / (2 * np.pi)) / 2  # psi winds twice per director turn
    if mask is not None:
        m = mask if periodic else (mask[:-1, :-1] & mask[:-1, 1:] & mask[1:, 1:] & mask[1:, :-1])
        ch = np.where(m, ch, 0)
    return ch


def count_defects(Q2d, periodic=False, mask=None):
    ch = plaquette_charges(Q2d, periodic, mask)
    return int(np.sum(ch > 0)), int(np.sum(ch < 0))


def circle_charge(ds, centre, radius, samples=720):
    """The charge enclosed by a circle: the winding of psi along it, / 2."""
    x, y = ds.x.values, ds.y.values
    Q = ds["Q"].values
    phi = np.linspace(0, 2 * np.pi, samples, endpoint=False)
    px = centre[0] + radius * np.cos(phi)
    py = centre[1] + radius * np.sin(phi)
    coords = np.vstack([(py - y[0]) / (y[1] - y[0]), (px - x[0]) / (x[1] - x[0])])
    mode = "grid-wrap" if bool(ds.attrs.get("periodic", 0)) else "nearest"
    p = _psi(Q)
    vals = ndimage.map_coordinates(p.real, coords, order=1, mode=mode) + 1j * (
        ndimage.map_coordinates(p.imag, coords, order=1, mode=mode)
    )
    w = np.sum(_turn(vals, np.roll(vals, -1)))
    return float(np.round(w / (2 * np.pi)) / 2)
