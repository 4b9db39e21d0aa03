"""Files laid out exactly as open-Qmin writes them, independent of the package's writer.

Follows open-Qmin's source (sussmanLab/open-Qmin):

- ``multirankSimulation::saveState``: one file ``<prefix>_x#y#z#.txt`` per rank, a line
  per site, ``x y z Qxx Qxy Qxz Qyy Qyz type d`` separated by tabs, the coordinates in the
  global frame, numbers in C++'s default stream format (``%g``, 6 significant digits), no
  header;
- ``multirankQTensorLatticeModel``: a rank's sites on a face shared with another rank
  start as type -2;
- ``cubicLattice::createBoundaryObject``: the sites of object j (1-based) get type j, and
  their six nearest neighbours that are not object sites get -1;
- ``qTensorLatticeModel::createSimpleSpherialColloid``: the sphere's sites are those with
  ``|r - c|^2 < R^2``, holding the anchoring Q.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def site_types(object_sites: np.ndarray, ranks: tuple[int, int, int]) -> np.ndarray:
    """open-Qmin's type of every site of a (nz, ny, nx) periodic lattice."""
    nz, ny, nx = object_sites.shape
    types = np.zeros(object_sites.shape, np.int64)
    for axis, r in zip((2, 1, 0), ranks):  # x, y, z
        if r > 1:
            n = object_sites.shape[axis]
            for block in np.array_split(np.arange(n), r):
                for face in (block[0], block[-1]):
                    idx = [slice(None)] * 3
                    idx[axis] = face
                    types[tuple(idx)] = -2
    types[object_sites] = 1
    near = np.zeros_like(object_sites)
    for axis in range(3):
        for shift in (-1, 1):
            near |= np.roll(object_sites, shift, axis=axis)
    types[near & ~object_sites] = -1
    return types


def _g(v: float) -> str:
    return f"{v:g}"


def write_like_openqmin(
    prefix: Path, Q: np.ndarray, types: np.ndarray, ranks: tuple[int, int, int] = (1, 1, 1)
) -> list[Path]:
    """Q of shape (nz, ny, nx, 3, 3), types (nz, ny, nx) -> open-Qmin rank files."""
    nz, ny, nx = types.shape
    lam = np.linalg.eigvalsh(Q)[..., -1]
    blocks = [np.array_split(np.arange(n), r) for n, r in zip((nx, ny, nz), ranks)]
    out = []
    for a, bx in enumerate(blocks[0]):
        for b, by in enumerate(blocks[1]):
            for c, bz in enumerate(blocks[2]):
                lines = []
                # the rank's own sites in its index order: x fastest (Index3D)
                for k in bz:
                    for j in by:
                        for i in bx:
                            q = Q[k, j, i]
                            vals = (q[0, 0], q[0, 1], q[0, 2], q[1, 1], q[1, 2])
                            lines.append(
                                f"{i}\t{j}\t{k}\t"
                                + "\t".join(_g(v) for v in vals)
                                + f"\t{types[k, j, i]}\t{_g(lam[k, j, i])}\n"
                            )
                f = Path(f"{prefix}_x{a}y{b}z{c}.txt")
                f.write_text("".join(lines))
                out.append(f)
    return out


def sphere_sites(n: int, centre: float, radius: float) -> np.ndarray:
    """The sites open-Qmin's createSimpleSpherialColloid puts in a sphere."""
    k = np.arange(n)
    Z, Y, X = np.meshgrid(k, k, k, indexing="ij")
    return (X - centre) ** 2 + (Y - centre) ** 2 + (Z - centre) ** 2 < radius**2


def saturn_ring_field(n: int = 48, radius: float = 8.0, ring: float = 1.2, core: float = 1.0):
    """An analytic Saturn ring of a homeotropic sphere in a z-aligned nematic, as open-Qmin
    would hold it: Q (n, n, n, 3, 3) and the sphere's sites.

    In a meridional plane the director angle from the radial axis is
    ``phi_0 - phi_+/2 - phi_-/2 + pi/2``: a +1 radial point at the centre and -1/2
    points at ``rho = +-ring * radius``; the far field is along z and the axis is smooth.
    Rotated about z this is one -1/2 wedge loop of radius ``ring * radius``. The order
    drops in a core of ``core`` sites around the loop. The sphere's sites hold the
    radial anchoring Q, as ``createSimpleSpherialColloid`` sets it.
    """
    c = n // 2
    k = np.arange(n, dtype=float) - c
    Z, Y, X = np.meshgrid(k, k, k, indexing="ij")
    rho = np.hypot(X, Y)
    r0 = ring * radius
    alpha = (
        np.arctan2(Z, rho)
        - 0.5 * np.arctan2(Z, rho - r0)
        - 0.5 * np.arctan2(Z, rho + r0)
        + np.pi / 2
    )
    safe = np.maximum(rho, 1e-12)
    er = np.stack([X / safe, Y / safe, np.zeros_like(X)], -1)
    er[rho < 1e-12] = 0.0
    ez = np.array([0.0, 0.0, 1.0])
    nvec = np.cos(alpha)[..., None] * er + np.sin(alpha)[..., None] * ez
    d_ring = np.hypot(rho - r0, Z)
    S0 = 0.5
    S = S0 * np.tanh(d_ring / core)
    Q = S[..., None, None] * (nvec[..., :, None] * nvec[..., None, :] - np.eye(3) / 3.0)
    obj = sphere_sites(n, c, radius)
    r = np.stack([X, Y, Z], -1)
    rn = r / np.maximum(np.linalg.norm(r, axis=-1), 1e-12)[..., None]
    radial = 1.5 * S0 * (rn[..., :, None] * rn[..., None, :] - np.eye(3) / 3.0)
    Q[obj] = radial[obj]
    return Q, obj
