"""Meshes for rendering (needs pyvista): elliptic tubes, tensor glyphs, markers.

Everything is built vectorised for all lines / glyphs at once.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._numba import njit, parallel_for
from .._validation import check_positive, require
from ..field.eigen import eigh3, westin_from_eigenvalues
from ..tracing import Hyperstreamlines


def _pv():
    return require("pyvista", extra="viz", purpose="Mesh building")


def tube_scale(lines: Hyperstreamlines, spacing: float, fill: float = 0.8) -> float:
    """The global cross-section scale: the widest tube is ``fill * spacing`` across.

    Semi-axes are ``scale * lambda_m`` and ``scale * lambda_l``; with ``fill < 1``
    neighbouring tubes ``spacing`` apart never overlap.
    """
    spacing = check_positive(spacing, name="spacing")
    return _scale_for(_widest(lines), spacing, fill)


def _widest(lines: Hyperstreamlines) -> float:
    """The largest lambda_m of the lines (1 with no points)."""
    return float(np.max(lines.eigenvalues[:, 1])) if lines.n_points else 1.0


def _scale_for(lam_max: float, spacing: float, fill: float = 0.8) -> float:
    return 0.5 * fill * spacing / max(lam_max, 1e-12)


@njit(cache=True)
def _tube_kernel(pts, offsets, lam, mvec, scale, sides, verts, normals, i0, i1):  # pragma: no cover
    cos_t = np.cos(2.0 * np.pi * np.arange(sides) / sides)
    sin_t = np.sin(2.0 * np.pi * np.arange(sides) / sides)
    for li in range(i0, i1):
        a, b = offsets[li], offsets[li + 1]
        for k in range(a, b):
            # tangent: central difference inside the line, one-sided at its ends
            kp = k + 1 if k + 1 < b else k
            km = k - 1 if k > a else k
            t0 = pts[kp, 0] - pts[km, 0]
            t1 = pts[kp, 1] - pts[km, 1]
            t2 = pts[kp, 2] - pts[km, 2]
            tn = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
            if tn == 0.0:
                t0, t1, t2 = 1.0, 0.0, 0.0
            else:
                t0, t1, t2 = t0 / tn, t1 / tn, t2 / tn
            # section axis a: m normal to the tangent; z where m and l are degenerate
            if lam[k, 1] - lam[k, 2] < 1e-3 * max(lam[k, 0], 1e-12):
                a0, a1, a2 = 0.0, 0.0, 1.0
            else:
                a0, a1, a2 = mvec[k, 0], mvec[k, 1], mvec[k, 2]
            d = a0 * t0 + a1 * t1 + a2 * t2
            a0, a1, a2 = a0 - d * t0, a1 - d * t1, a2 - d * t2
            an = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            if an < 1e-9:  # fall back to any normal of t
                a0, a1, a2 = -t1, t0, 0.0
                an = math.sqrt(a0 * a0 + a1 * a1)
                if an < 1e-9:
                    a0, a1, a2, an = 0.0, -t2, t1, math.sqrt(t1 * t1 + t2 * t2)
            a0, a1, a2 = a0 / an, a1 / an, a2 / an
            b0 = t1 * a2 - t2 * a1
            b1 = t2 * a0 - t0 * a2
            b2 = t0 * a1 - t1 * a0
            A = scale * lam[k, 1]
            B = scale * lam[k, 2]
            p0, p1, p2 = pts[k, 0], pts[k, 1], pts[k, 2]
            for j in range(sides):
                c, s = cos_t[j], sin_t[j]
                v = k * sides + j
                verts[v, 0] = p0 + A * c * a0 + B * s * b0
                verts[v, 1] = p1 + A * c * a1 + B * s * b1
                verts[v, 2] = p2 + A * c * a2 + B * s * b2
                # a and b are orthonormal: |B c a + A s b| = sqrt((B c)^2 + (A s)^2)
                bc, as_ = B * c, A * s
                nn = math.sqrt(bc * bc + as_ * as_)
                inv = 1.0 / nn if nn > 0.0 else 0.0
                bc *= inv
                as_ *= inv
                normals[v, 0] = bc * a0 + as_ * b0
                normals[v, 1] = bc * a1 + as_ * b1
                normals[v, 2] = bc * a2 + as_ * b2


@njit(cache=True)
def _strip_kernel(offsets, sides, conn, strip_off, i0, i1):  # pragma: no cover - compiled
    """One triangle strip per line and side: ring k vertex j, j+1 alternating."""
    for li in range(i0, i1):
        a, b = offsets[li], offsets[li + 1]
        n = b - a
        for j in range(sides):
            cell = li * sides + j
            o = strip_off[cell]
            j1 = (j + 1) % sides
            for k in range(n):
                conn[o + 2 * k] = (a + k) * sides + j
                conn[o + 2 * k + 1] = (a + k) * sides + j1


def tube_arrays(lines: Hyperstreamlines, scale: float, sides: int = 12):
    """Vertices, outward unit normals and triangle strips of elliptic tubes (all lines).

    The cross-section at each point is an ellipse in the plane normal to the line,
    with semi-axes ``scale * lambda_m`` along m and ``scale * lambda_l`` along l
    (eigenvalues of D), m made normal to the line's tangent; where m and l are
    degenerate (a circular section) the z axis fixes the frame.

    Returns
    -------
    vertices, normals : (P * sides, 3) float32
    strip_offsets : (L * sides + 1,) int32 (int64 for huge meshes)
    strip_connectivity : (2 * sides * P,) int32 (int64 for huge meshes)
        Line k, side j is the strip ``connectivity[offsets[k*sides+j]:offsets[k*sides+j+1]]``;
        lines with a single point have empty strips.
    """
    return _tubes(lines.points, lines.offsets, lines.eigenvalues, lines.m, scale, sides)


def _tubes(points, offsets, lam, m, scale: float, sides: int):
    """:func:`tube_arrays` from the arrays it reads (points, offsets, eigenvalues, m)."""
    P = len(points)
    off = np.asarray(offsets, np.int64)
    verts = np.empty((P * sides, 3), np.float32)
    normals = np.empty((P * sides, 3), np.float32)
    parallel_for(
        _tube_kernel, len(off) - 1, np.ascontiguousarray(points), off,
        np.ascontiguousarray(lam), np.ascontiguousarray(m), float(scale), int(sides), verts,
        normals, grain=16,
    )  # fmt: skip
    per_line = 2 * np.diff(off)
    strip_len = np.repeat(per_line, sides)
    # 32-bit connectivity when it fits (VTK stores it as is: half the memory)
    itype = np.int32 if P * sides < 2**31 - 1 else np.int64
    strip_off = np.concatenate([[0], np.cumsum(strip_len)]).astype(itype)
    conn = np.empty(int(strip_off[-1]), itype)
    parallel_for(_strip_kernel, len(off) - 1, off, int(sides), conn, strip_off, grain=64)
    return verts, normals, strip_off, conn


def elliptic_tubes(
    lines: Hyperstreamlines,
    *,
    spacing: float | None = None,
    scale: float | None = None,
    sides: int = 12,
    scalars: str | np.ndarray = "lambda1",
    tolerance: float | None = None,
    pixel: float | None = None,
) -> Any:
    """Elliptic tubes of all lines as one pyvista PolyData, coloured by ``scalars``.

    Rings are placed adaptively: a traced point gets no ring where the tube
    through its neighbours' rings stays within ``tolerance`` of it (same centre
    line within the tolerance, semi-axes within 1 % of the widest, m turning by
    less than 5 degrees; see :meth:`Hyperstreamlines.simplified`). Straight,
    uniform stretches need few rings, bends and defect neighbourhoods keep all.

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
    tolerance : float, optional
        Largest distance of the centre line from the traced line; default 2 %
        of the widest semi-axis (far below a pixel at any zoom that shows the
        tube); 0 puts a ring at every traced point.
    pixel : float, optional
        The world size of one screen pixel, for a picture whose zoom is fixed (a static
        figure): rings and cross-section polygons are then kept only as fine as a
        quarter pixel shows. Without it the tubes stay fine at any zoom.
    """
    pv = _pv()
    lam_max = _widest(lines)  # (once: a strided pass over every point)
    if scale is None:
        if spacing is None:
            raise ValueError("give spacing (l_s) or scale for the tube cross-sections")
        scale = _scale_for(lam_max, check_positive(spacing, name="spacing"))
    sides = int(sides)
    if sides < 3:
        raise ValueError(f"sides must be >= 3; got {sides}")
    values = None
    if not isinstance(scalars, str):
        values = np.asarray(scalars, dtype=float).reshape(-1)
        if values.size != lines.n_points:
            raise ValueError(f"scalars must have one value per line point ({lines.n_points})")
    widest = scale * (lam_max if lines.n_points else 0.0)
    if tolerance is None:
        tolerance = 0.02 * widest
    if pixel is not None:
        pixel = check_positive(pixel, name="pixel")
        # a thin tube (the cluttered baselines: millions of vertices at 12 sides) costs
        # seconds of software rendering for detail no pixel shows
        # (the eigenvalue tolerance stays: the colour follows the eigenvalues)
        tolerance = max(float(tolerance), 0.25 * pixel)
        sides = min(sides, _sides_for(widest / pixel))
    kept = lines._simplify_mask(float(tolerance), 0.01 * lam_max, 5.0, 32)
    pts, off, lam, m = lines.points, lines.offsets, lines.eigenvalues, lines.m
    if kept is not None:  # (only what the tubes read: a fifth of a copy of every point)
        off, (pts, lam, m) = lines._kept_rows(*kept, [pts, lam, m])
        values = None if values is None else values[kept[0]]
    verts, normals, strip_off, conn = _tubes(pts, off, lam, m, scale, sides)
    keep = np.diff(strip_off) >= 4  # a strip needs two rings
    if not keep.any():
        return pv.PolyData()
    if not keep.all():
        starts = strip_off[:-1][keep]
        lens = np.diff(strip_off)[keep]
        conn = np.concatenate([conn[s : s + n] for s, n in zip(starts, lens)])
        strip_off = np.concatenate([[0], np.cumsum(lens)])
    mesh = pv.PolyData()  # (PolyData(points) would add a vertex cell per point)
    mesh.points = verts
    mesh.strips = pv.CellArray.from_arrays(strip_off, conn)
    mesh.point_data["Normals"] = normals
    mesh.point_data.active_normals_name = "Normals"
    if isinstance(scalars, str):
        names = {"lambda1": 0, "lambda2": 1, "lambda3": 2}
        if scalars not in names:
            raise ValueError(f"unknown scalars {scalars!r}; expected one of {list(names)}")
        values = lam[:, names[scalars]]
        name = scalars
    else:
        name = "scalars"
    mesh.point_data[name] = np.repeat(values.astype(np.float32), sides)  # colours: float32
    mesh.point_data.active_scalars_name = name
    return mesh


def _sides_for(radius_px: float, error_px: float = 0.25) -> int:
    """Polygon sides whose outline stays within ``error_px`` of a circle of that radius."""
    if radius_px <= error_px:
        return 4
    return int(np.clip(np.ceil(np.pi / np.arccos(1.0 - error_px / radius_px)), 4, 64))


def _glyph_frames(Q: np.ndarray):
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
    """Discs at the defects (z slightly above the plane) with a ``charge`` array, sized by
    their confidence (a doubtful one half the size)."""
    pv = _pv()
    pos = np.asarray(defects.positions, float).reshape(-1, 2)
    if not len(pos):
        return pv.PolyData()
    cloud = pv.PolyData(np.column_stack([pos, np.full(len(pos), 0.0)]))
    cloud.point_data["charge"] = np.asarray(defects.charges, float)
    # a doubtful defect is drawn smaller: half the size at confidence 0
    sure = np.asarray(getattr(defects, "confidence", np.ones(len(pos))), float)
    cloud.point_data["size"] = 0.5 + 0.5 * np.clip(sure, 0.0, 1.0)
    sphere = pv.Sphere(radius=radius, theta_resolution=16, phi_resolution=12)
    return cloud.glyph(geom=sphere, scale="size", orient=False)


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
