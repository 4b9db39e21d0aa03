"""Director winding on the lattice: plaquette windings and connected core regions.

The director angle is defined mod pi, so differences are wrapped to [-pi/2, pi/2)
and the winding around a plaquette is a multiple of 1/2 (in units of 2 pi).
"""

from __future__ import annotations

import numpy as np


def _wrapped_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """b - a for director angles (mod pi), in [-pi/2, pi/2)."""
    return (b - a + np.pi / 2) % np.pi - np.pi / 2


def plaquette_winding(theta: np.ndarray, *, periodic: bool) -> np.ndarray:
    """Winding (in units of 2 pi) of the director angle around each grid plaquette.

    Returns an array of the shape of ``theta`` (periodic) or one smaller per axis;
    entries are multiples of 1/2. Each lattice edge's angle difference is computed
    once and enters its two plaquettes with opposite signs, so the windings of any
    set of plaquettes add up exactly to the winding around its outer loop (discrete
    Stokes), even where a difference is exactly pi/2 (a defect on a node, or an
    integer defect at a plaquette centre).
    """
    if periodic:
        dh = _wrapped_diff(theta, np.roll(theta, -1, axis=1))  # edge (i, j) -> (i, j+1)
        dv = _wrapped_diff(theta, np.roll(theta, -1, axis=0))  # edge (i, j) -> (i+1, j)
        w = dh + np.roll(dv, -1, axis=1) - np.roll(dh, -1, axis=0) - dv
    else:
        dh = _wrapped_diff(theta[:, :-1], theta[:, 1:])
        dv = _wrapped_diff(theta[:-1, :], theta[1:, :])
        w = dh[:-1, :] + dv[:, 1:] - dh[1:, :] - dv[:, :-1]
    return np.round(w / np.pi) / 2.0


def label_periodic(cand: np.ndarray, periodic: bool) -> tuple[np.ndarray, int]:
    from scipy import ndimage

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
    from scipy import ndimage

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
