"""Meshes for rendering (needs pyvista): elliptic tubes, tensor glyphs, markers.

Everything is built vectorised for all lines / glyphs at once.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._validation import check_positive, require
from .tracing import Hyperstreamlines


def _pv():
    return require("pyvista", extra="viz", purpose="Mesh building")


def tube_scale(lines: Hyperstreamlines, spacing: float, fill: float = 0.8) -> float:
    """The global cross-section scale: the widest tube is ``fill * spacing`` across.

    Semi-axes are ``scale * lambda_m`` and ``scale * lambda_l``; with ``fill < 1``
    neighbouring tubes ``spacing`` apart never overlap.
    """
    spacing = check_positive(spacing, name="spacing")
    lam_max = float(np.max(lines.eigenvalues[:, 1])) if lines.n_points else 1.0
    return 0.5 * fill * spacing / max(lam_max, 1e-12)


def tube_arrays(lines: Hyperstreamlines, scale: float, sides: int = 12):
    """Vertices, outward unit normals and triangles of elliptic tubes along all lines.

    The cross-section at each point is an ellipse in the plane normal to the line,
    with semi-axes ``scale * lambda_m`` along m and ``scale * lambda_l`` along l
    (eigenvalues of D), m made normal to the line's tangent; where m and l are
    degenerate (a circular section) the z axis fixes the frame.

    Returns
    -------
    vertices : (P * sides, 3)
    normals : (P * sides, 3)
    triangles : (T, 3) int
    """
    P = lines.n_points
    pts = lines.points
    off = lines.offsets
    # tangents: central differences inside each line, one-sided at its ends
    tang = np.zeros((P, 3))
    same_next = np.ones(P, bool)
    same_next[off[1:] - 1] = False
    d = np.zeros((P, 3))
    d[:-1] = pts[1:] - pts[:-1]
    fwd = np.where(same_next[:, None], d, 0.0)
    bwd = np.zeros((P, 3))
    bwd[1:] = fwd[:-1]
    tang = fwd + bwd
    nrm = np.linalg.norm(tang, axis=1, keepdims=True)
    tang = np.where(nrm > 0, tang / np.where(nrm > 0, nrm, 1), lines.n)
    lam = lines.eigenvalues
    a = lines.m - np.einsum("ij,ij->i", lines.m, tang)[:, None] * tang
    degenerate = (lam[:, 1] - lam[:, 2]) < 1e-3 * np.maximum(lam[:, 0], 1e-12)
    ez = np.array([0.0, 0.0, 1.0])
    a_z = ez - tang[:, 2:3] * tang
    a = np.where(degenerate[:, None], a_z, a)
    an = np.linalg.norm(a, axis=1, keepdims=True)
    fallback = np.cross(tang, np.array([1.0, 0.0, 0.0]))
    a = np.where(an > 1e-9, a / np.where(an > 1e-9, an, 1), fallback)
    b = np.cross(tang, a)
    A = scale * lam[:, 1]
    B = scale * lam[:, 2]
    th = 2 * np.pi * np.arange(sides) / sides
    c, s = np.cos(th)[None, :, None], np.sin(th)[None, :, None]
    verts = (
        pts[:, None, :]
        + A[:, None, None] * c * a[:, None, :]
        + B[:, None, None] * s * b[:, None, :]
    )
    normals = B[:, None, None] * c * a[:, None, :] + A[:, None, None] * s * b[:, None, :]
    normals /= np.maximum(np.linalg.norm(normals, axis=-1, keepdims=True), 1e-300)
    # quads between rings k and k+1 of the same line, split into two triangles
    k = np.nonzero(same_next)[0]
    j = np.arange(sides)
    j1 = (j + 1) % sides
    v00 = (k[:, None] * sides + j[None, :]).ravel()
    v01 = (k[:, None] * sides + j1[None, :]).ravel()
    v10 = v00 + sides
    v11 = v01 + sides
    tris = np.concatenate([np.column_stack([v00, v10, v11]), np.column_stack([v00, v11, v01])])
    return verts.reshape(-1, 3), normals.reshape(-1, 3), tris


def elliptic_tubes(
    lines: Hyperstreamlines,
    *,
    spacing: float | None = None,
    scale: float | None = None,
    sides: int = 12,
    scalars: str | np.ndarray = "lambda1",
) -> Any:
    """Elliptic tubes of all lines as one pyvista PolyData, coloured by ``scalars``.

    Parameters
    ----------
    spacing : float, optional
        l_s; sets the global scale with :func:`tube_scale` when ``scale`` is None.
    scale : float, optional
        Cross-section scale (semi-axes = scale * lambda_m, scale * lambda_l).
    sides : int
        Vertices per cross-section.
    scalars : str or array (P,)
        "lambda1" (major eigenvalue, the paper's choice), "lambda2", "lambda3",
        or a per-point array of the lines.
    """
    pv = _pv()
    if scale is None:
        if spacing is None:
            raise ValueError("give spacing (l_s) or scale for the tube cross-sections")
        scale = tube_scale(lines, spacing)
    sides = int(sides)
    if sides < 3:
        raise ValueError(f"sides must be >= 3; got {sides}")
    verts, normals, tris = tube_arrays(lines, scale, sides)
    if not len(tris):
        return pv.PolyData()
    faces = np.column_stack([np.full(len(tris), 3), tris]).ravel()
    mesh = pv.PolyData(verts, faces)
    mesh.point_data["Normals"] = normals
    mesh.point_data.active_normals_name = "Normals"
    if isinstance(scalars, str):
        names = {"lambda1": 0, "lambda2": 1, "lambda3": 2}
        if scalars not in names:
            raise ValueError(f"unknown scalars {scalars!r}; expected one of {list(names)}")
        values = lines.eigenvalues[:, names[scalars]]
        name = scalars
    else:
        values = np.asarray(scalars, dtype=float).reshape(-1)
        if values.size != lines.n_points:
            raise ValueError(f"scalars must have one value per line point ({lines.n_points})")
        name = "scalars"
    mesh.point_data[name] = np.repeat(values, sides)
    mesh.point_data.active_scalars_name = name
    return mesh


def _glyph_frames(Q: np.ndarray):
    from .eigen import eigh3

    lam, vec = eigh3(Q)
    return lam + 1.0 / 3.0, vec


def box_glyphs(points: np.ndarray, Q: np.ndarray, *, scale: float) -> Any:
    """Rectangular tensor glyphs (the paper's baseline): boxes with half-sizes
    ``scale * lambda_k`` of D along n, m, l. Flat-shaded: 24 vertices per box."""
    pv = _pv()
    p = np.asarray(points, float).reshape(-1, 2)
    lam, vec = _glyph_frames(np.asarray(Q, float).reshape(-1, 3, 3))
    G = len(p)
    centre = np.column_stack([p, np.zeros(G)])
    half = scale * lam  # (G, 3)
    # unit cube faces: 6 faces x 4 corners in local coordinates (+-1)
    faces_local = []
    for axis in range(3):
        for sgn in (-1.0, 1.0):
            u, v = [k for k in range(3) if k != axis]
            quad = []
            for cu, cv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                c = np.zeros(3)
                c[axis], c[u], c[v] = sgn, cu, cv
                quad.append(c)
            if (sgn > 0) != (axis == 1):  # keep a consistent outward winding
                quad = quad[::-1]
            faces_local.append(quad)
    local = np.array(faces_local).reshape(24, 3)  # (24, 3)
    # world = centre + sum_k local_k * half_k * e_k, e_k = rows of vec (n, m, l)
    world = centre[:, None, :] + np.einsum("ck,gk,gkd->gcd", local, half, vec)
    quads = (np.arange(G)[:, None, None] * 24 + np.arange(24).reshape(6, 4)[None]).reshape(-1, 4)
    faces = np.column_stack([np.full(len(quads), 4), quads]).ravel()
    mesh = pv.PolyData(world.reshape(-1, 3), faces)
    mesh.point_data["lambda1"] = np.repeat(lam[:, 0], 24)
    mesh.point_data.active_scalars_name = "lambda1"
    return mesh


def superquadric_glyphs(
    points: np.ndarray, Q: np.ndarray, *, scale: float, gamma: float = 3.0, resolution: int = 12
) -> Any:
    """Kindlmann's superquadric tensor glyphs, shaped by the Westin metrics of D."""
    pv = _pv()
    from .eigen import westin_from_eigenvalues

    p = np.asarray(points, float).reshape(-1, 2)
    lam, vec = _glyph_frames(np.asarray(Q, float).reshape(-1, 3, 3))
    cw = westin_from_eigenvalues(lam)
    cl, cp = cw[:, 0], cw[:, 1]
    linear = cl >= cp
    alpha = np.where(linear, (1 - cp) ** gamma, (1 - cl) ** gamma)
    beta = np.where(linear, (1 - cl) ** gamma, (1 - cp) ** gamma)
    th = np.linspace(0, 2 * np.pi, 2 * resolution, endpoint=False)
    ph = np.linspace(0, np.pi, resolution + 1)
    TH, PH = np.meshgrid(th, ph)  # (r+1, 2r)

    def spow(x, e):
        return np.sign(x) * np.abs(x) ** e

    a_ = alpha[:, None, None]
    b_ = beta[:, None, None]
    # Kindlmann 2004: the symmetry axis is n for linear glyphs and l for planar ones
    u = spow(np.cos(PH)[None], b_)
    v = spow(np.cos(TH)[None], a_) * spow(np.sin(PH)[None], b_)
    w = spow(np.sin(TH)[None], a_) * spow(np.sin(PH)[None], b_)
    local = np.where(
        linear[:, None, None, None], np.stack([u, v, w], -1), np.stack([v, w, u], -1)
    )  # components along (n, m, l)
    half = scale * lam
    centre = np.column_stack([p, np.zeros(len(p))])
    world = centre[:, None, None, :] + np.einsum("gijk,gk,gkd->gijd", local, half, vec)
    R, C = ph.size, th.size
    i, j = np.meshgrid(np.arange(R - 1), np.arange(C), indexing="ij")
    q = np.stack(
        [i * C + j, i * C + (j + 1) % C, (i + 1) * C + (j + 1) % C, (i + 1) * C + j], -1
    ).reshape(-1, 4)
    G = len(p)
    quads = (np.arange(G)[:, None, None] * R * C + q[None]).reshape(-1, 4)
    faces = np.column_stack([np.full(len(quads), 4), quads]).ravel()
    mesh = pv.PolyData(world.reshape(-1, 3), faces)
    mesh.point_data["lambda1"] = np.repeat(lam[:, 0], R * C)
    return mesh


def defect_markers(defects: Any, *, radius: float) -> Any:
    """Discs at the defects (z slightly above the plane) with a ``charge`` array."""
    pv = _pv()
    pos = np.asarray(defects.positions, float).reshape(-1, 2)
    if not len(pos):
        return pv.PolyData()
    cloud = pv.PolyData(np.column_stack([pos, np.full(len(pos), 0.0)]))
    cloud.point_data["charge"] = np.asarray(defects.charges, float)
    sphere = pv.Sphere(radius=radius, theta_resolution=16, phi_resolution=12)
    return cloud.glyph(geom=sphere, scale=False, orient=False)


def seed_markers(seeds: Any, *, radius: float) -> Any:
    """Small spheres at the seed points."""
    pv = _pv()
    pts = np.asarray(getattr(seeds, "points", seeds), float).reshape(-1, 2)
    if not len(pts):
        return pv.PolyData()
    cloud = pv.PolyData(np.column_stack([pts, np.zeros(len(pts))]))
    return cloud.glyph(
        geom=pv.Sphere(radius=radius, theta_resolution=8, phi_resolution=6),
        scale=False,
        orient=False,
    )


def glyph_points(domain: Any, count: int, *, rng: Any = 0) -> np.ndarray:
    """Random points inside the domain for glyphs (the paper used a random distribution)."""
    from .seeding import _random_points

    return _random_points(domain, int(count), rng)
