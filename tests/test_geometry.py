import numpy as np
import pytest

from hyperseed_nb import datasets
from hyperseed_nb.tracing import Hyperstreamlines

pv = pytest.importorskip("pyvista")
from hyperseed_nb.geometry import (  # noqa: E402
    box_glyphs,
    defect_markers,
    elliptic_tubes,
    superquadric_glyphs,
    tube_arrays,
    tube_scale,
)


def _straight(lam=(0.6, 0.3, 0.1), n_pts=11, lines=1):
    pts, offs = [], [0]
    for k in range(lines):
        x = np.linspace(0, 1, n_pts)
        pts.append(np.column_stack([x, np.full(n_pts, 0.1 * k), np.zeros(n_pts)]))
        offs.append(offs[-1] + n_pts)
    P = lines * n_pts
    pts = np.vstack(pts)
    ev = np.tile(lam, (P, 1))
    n = np.tile([1.0, 0, 0], (P, 1))
    m = np.tile([0, 1.0, 0], (P, 1))
    l = np.tile([0, 0, 1.0], (P, 1))
    return Hyperstreamlines(
        pts,
        np.array(offs),
        ev,
        n,
        m,
        l,
        np.arange(lines),
        np.zeros(lines, int),
        np.zeros(lines, int),
    )


def test_cross_sections_are_ellipses_with_requested_axes():
    L = _straight()
    scale, sides = 0.2, 24
    verts, normals, strip_off, conn = tube_arrays(L, scale, sides)
    assert len(strip_off) == sides + 1 and len(conn) == 2 * sides * L.n_points
    A, B = scale * 0.3, scale * 0.1
    for k in range(L.n_points):
        ring = verts[k * sides : (k + 1) * sides]
        c = L.points[k]
        np.testing.assert_allclose(ring[:, 0], c[0], atol=1e-14)  # normal plane of the line
        y, z = ring[:, 1] - c[1], ring[:, 2] - c[2]
        np.testing.assert_allclose((y / A) ** 2 + (z / B) ** 2, 1.0, atol=1e-12)
        assert np.ptp(y) == pytest.approx(2 * A) and np.ptp(z) == pytest.approx(2 * B)
        # outward unit normals
        nr = normals[k * sides : (k + 1) * sides]
        np.testing.assert_allclose(np.linalg.norm(nr, axis=1), 1.0)
        assert np.all(np.einsum("ij,ij->i", nr, ring - c) > 0)
        # the normal is the gradient of (y/A)^2 + (z/B)^2
        grad = np.column_stack([np.zeros(sides), y / A**2, z / B**2])
        grad /= np.linalg.norm(grad, axis=1, keepdims=True)
        np.testing.assert_allclose(nr, grad, atol=1e-12)


def test_mesh_size_linear_in_points_and_sides():
    for n_pts, lines, sides in [(11, 1, 8), (21, 1, 8), (11, 3, 16)]:
        L = _straight(n_pts=n_pts, lines=lines)
        mesh = elliptic_tubes(L, scale=0.1, sides=sides)
        assert mesh.n_points == lines * n_pts * sides
        assert mesh.n_cells == sides * lines  # one triangle strip per line and side
        assert mesh.triangulate().n_cells == 2 * sides * (n_pts - 1) * lines  # none across lines
        assert np.all(np.isfinite(mesh.points))


def test_tubes_on_real_lines():
    ds = datasets.two_defect_disk().isel(t=-1)
    L = ds.hyperseed.hyperstreamlines(spacing=0.05, method="evenly")
    mesh = elliptic_tubes(L, spacing=0.05)
    assert np.all(np.isfinite(mesh.points)) and mesh.n_points == 12 * L.n_points
    assert "lambda1" in mesh.point_data and "Normals" in mesh.point_data
    # no tube wider than 0.8 l_s
    assert tube_scale(L, 0.05) * L.eigenvalues[:, 1].max() == pytest.approx(0.02)
    np.testing.assert_allclose(np.linalg.norm(mesh.point_data["Normals"], axis=1), 1.0, atol=1e-6)


def test_box_glyph_orientation_and_size():
    n = np.array([np.cos(0.4), np.sin(0.4), 0.0])
    Q = 0.6 * (np.outer(n, n) - np.eye(3) / 3)
    g = box_glyphs(np.array([[0.2, 0.3]]), Q[None], scale=0.1)
    P = g.points - np.array([0.2, 0.3, 0.0])
    lam = np.array([1 / 3 + 0.4, 1 / 3 - 0.2, 1 / 3 - 0.2])
    ext_n = np.abs(P @ n).max()
    assert ext_n == pytest.approx(0.1 * lam[0])
    m = np.array([-n[1], n[0], 0.0])
    assert np.abs(P @ m).max() == pytest.approx(0.1 * lam[1])
    assert g.n_cells == 6 and g.n_points == 24


def test_superquadric_and_markers():
    n = np.array([1.0, 0.0, 0.0])
    Q = np.stack([0.6 * (np.outer(n, n) - np.eye(3) / 3), np.diag([0.1, 0.1, -0.2])])
    g = superquadric_glyphs(np.array([[0, 0], [1, 0]]), Q, scale=0.1)
    assert np.all(np.isfinite(g.points)) and g.n_points == 2 * 13 * 24
    d = datasets.two_defect_disk().isel(t=-1).hyperseed.defects()
    mk = defect_markers(d, radius=0.01)
    assert mk.n_points > 0 and "charge" in mk.point_data
