"""Director winding on the lattice: plaquette windings and connected core regions.

The director angle is defined mod pi, so differences are wrapped to [-pi/2, pi/2]
and the winding around a plaquette is a multiple of 1/2 (in units of 2 pi).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def _wrapped_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """b - a for director angles (mod pi), in [-pi/2, pi/2].

    A difference of exactly pi/2 (e.g. next to a defect sitting on a grid node) is
    given the sign of ``b - a`` so that ``d(a, b) = -d(b, a)`` always: then the
    windings of adjacent plaquettes add up to the winding of their outer loop.
    """
    r = (b - a + np.pi / 2) % np.pi - np.pi / 2
    tie = np.abs(r + np.pi / 2) < 1e-12
    return np.where(tie, np.where(b > a, np.pi / 2, -np.pi / 2), r)


def plaquette_winding(theta: np.ndarray, *, periodic: bool) -> np.ndarray:
    """Winding (in units of 2 pi) of the director angle around each grid plaquette.

    Returns an array of the shape of ``theta`` (periodic) or one smaller per axis;
    entries are multiples of 1/2.
    """
    if periodic:
        t00 = theta
        t10 = np.roll(theta, -1, axis=1)
        t01 = np.roll(theta, -1, axis=0)
        t11 = np.roll(t10, -1, axis=0)
    else:
        t00, t10, t11, t01 = theta[:-1, :-1], theta[:-1, 1:], theta[1:, 1:], theta[1:, :-1]
    w = _wrapped_diff(t00, t10) + _wrapped_diff(t10, t11)
    w += _wrapped_diff(t11, t01) + _wrapped_diff(t01, t00)
    return np.round(w / np.pi) / 2.0


def label_periodic(cand: np.ndarray, periodic: bool) -> tuple[np.ndarray, int]:
    structure = np.ones((3, 3), dtype=bool)
    labels, n = ndimage.label(cand, structure=structure)
    if not periodic or n == 0:
        return labels, n
    parent = np.arange(n + 1)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def union(a, b):
        for u, v in zip(a.ravel(), b.ravel()):
            if u and v:
                ru, rv = find(u), find(v)
                if ru != rv:
                    parent[max(ru, rv)] = min(ru, rv)

    # 8-connectivity across the wrap: neighbours at offsets -1, 0, +1 along the edge
    for s in (-1, 0, 1):
        union(labels[0, :], np.roll(labels[-1, :], s))
        union(labels[:, 0], np.roll(labels[:, -1], s))
    roots = np.array([find(i) for i in range(n + 1)])
    uniq, new = np.unique(roots, return_inverse=True)
    labels = new[labels]
    return labels, int(uniq.size - 1)


def assign_nearest(labels: np.ndarray, radii: tuple[float, ...], periodic: bool):
    """Grow labels by up to each of ``radii`` cells, each cell to its nearest component."""
    pad = int(np.ceil(max(radii))) + 1 if periodic else 0
    lab = np.pad(labels, pad, mode="wrap") if pad else labels
    dist, (iy, ix) = ndimage.distance_transform_edt(lab == 0, return_indices=True)
    nearest = lab[iy, ix]
    out = []
    for radius in radii:
        grown = np.where(dist <= radius, nearest, 0)
        out.append(grown[pad:-pad, pad:-pad] if pad else grown)
    return out


def director_angle(Q: np.ndarray) -> np.ndarray:
    """In-plane director angle from the 2x2 block of Q (mod pi)."""
    return 0.5 * np.arctan2(2.0 * Q[..., 0, 1], Q[..., 0, 0] - Q[..., 1, 1])
