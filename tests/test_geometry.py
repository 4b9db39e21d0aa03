import numpy as np
import pytest

from hyperseed_nb import datasets
from hyperseed_nb.tracing import Hyperstreamlines

pv = pytest.importorskip("pyvista")
from hyperseed_nb.render.geometry import (  # noqa: E402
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
        mesh = elliptic_tubes(L, scale=0.1, sides=sides, tolerance=0)
        assert mesh.n_points == lines * n_pts * sides
        assert mesh.n_cells == sides * lines  # one triangle strip per line and side
        assert mesh.triangulate().n_cells == 2 * sides * (n_pts - 1) * lines  # none across lines
        assert np.all(np.isfinite(mesh.points))


def test_tubes_on_real_lines():
    ds = datasets.two_defect_disk().isel(t=-1)
    L = ds.hyperseed.hyperstreamlines(spacing=0.05, method="evenly")
    mesh = elliptic_tubes(L, spacing=0.05, tolerance=0)
    assert np.all(np.isfinite(mesh.points)) and mesh.n_points == 12 * L.n_points
    # adaptive rings (the default): far fewer vertices, same lines
    tol = 0.02 * tube_scale(L, 0.05) * L.eigenvalues[:, 1].max()
    ada = elliptic_tubes(L, spacing=0.05)
    assert ada.n_points == 12 * L.simplified(tol).n_points < 0.5 * mesh.n_points
    assert ada.n_cells == mesh.n_cells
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


def _lines_from(curves, lam=None):
    """Hyperstreamlines from a list of (n, 2) point arrays (m in-plane normal)."""
    pts = np.vstack([np.column_stack([c, np.zeros(len(c))]) for c in curves])
    offs = np.concatenate([[0], np.cumsum([len(c) for c in curves])])
    t = np.gradient(pts, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    m = np.column_stack([-t[:, 1], t[:, 0], np.zeros(len(t))])
    ev = np.tile([0.6, 0.3, 0.1], (len(pts), 1)) if lam is None else lam
    k = len(curves)
    z = np.zeros(k, int)
    return Hyperstreamlines(pts, offs, ev, t, m, np.cross(t, m), np.arange(k), z, z)


def _deviation(full, simple, keep_idx):
    """Largest distance of the dropped points from the simplified polyline."""
    worst = 0.0
    for a, b in zip(keep_idx[:-1], keep_idx[1:]):
        p, q = full[a], full[b]
        d = q - p
        for j in range(a + 1, b):
            u = np.clip(np.dot(full[j] - p, d) / np.dot(d, d), 0, 1)
            worst = max(worst, np.linalg.norm(full[j] - p - u * d))
    return worst


def test_simplified_straight_line_keeps_ends_and_gap():
    L = _straight(n_pts=101)
    S = L.simplified(1e-3, max_gap=32)
    np.testing.assert_allclose(S.points[[0, -1]], L.points[[0, -1]])
    np.testing.assert_allclose(S.points[:, 0], [0, 0.32, 0.64, 0.96, 1.0])  # kept points 32 apart
    assert L.simplified(0.0) is L
    np.testing.assert_array_equal(L.simplified(1e-3, max_gap=1).points, L.points)


@pytest.mark.parametrize("radius", [0.05, 0.2, 1.0])
def test_simplified_arc_stays_within_tolerance(radius):
    s = np.arange(0, 3.0, 0.002)  # 0.002 arc-length steps around the circle
    arc = radius * np.column_stack([np.cos(s / radius), np.sin(s / radius)])
    L = _lines_from([arc])
    tol = 1e-4
    S = L.simplified(tol)
    keep_idx = np.flatnonzero(np.isin(L.points[:, 0], S.points[:, 0]))
    assert len(keep_idx) == S.n_points
    assert _deviation(L.points, S.points, keep_idx) <= tol
    assert S.n_points < 0.6 * L.n_points  # the point of it
    # a tighter curve needs more rings than a wide one
    if radius == 0.05:
        wide = _lines_from([1.0 * np.column_stack([np.cos(s), np.sin(s)])]).simplified(tol)
        assert S.n_points > wide.n_points


def test_simplified_keeps_rings_where_the_section_changes():
    x = np.linspace(0, 1, 201)
    lam = np.tile([0.6, 0.3, 0.1], (201, 1))
    lam[100:, 1] = 0.2  # the section shrinks halfway
    lam[100:, 2] = 0.2
    L = _lines_from([np.column_stack([x, 0 * x])], lam=lam)
    S = L.simplified(1e-3)
    i = np.searchsorted(S.points[:, 0], 0.5)
    assert S.points[i - 1, 0] == pytest.approx(x[99]) and S.points[i, 0] == pytest.approx(0.5)
    # eigen-data travel with their points
    np.testing.assert_array_equal(S.eigenvalues[:, 1], np.where(S.points[:, 0] < 0.5, 0.3, 0.2))


def test_simplified_bad_parameters():
    L = _straight()
    for kw in (dict(tolerance=-1.0), dict(tolerance=np.nan)):
        with pytest.raises(ValueError, match="tolerance"):
            L.simplified(**kw)
    with pytest.raises(ValueError, match="angle"):
        L.simplified(1e-3, angle=0.0)
    with pytest.raises(ValueError, match="max_gap"):
        L.simplified(1e-3, max_gap=0)
