import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.topology.defects import Defects
from hyperseed_nb.topology.domain import Domain, contour
from hyperseed_nb.topology.template import Curve, build_template, graph_edges

LN = 0.02
R = 2.5 * LN


def _square(n=101):
    return datasets.uniform_field(0.0, n=n, l_n=LN)


def _check_invariants(T, r=R):
    for c in T.curves:
        assert T.domain.inside(c.points).all(), c.kind
        s, p = c.sample(c.length / 400)
        assert T.domain.inside(p).all()
        # arc length and tangents agree with the dense polyline
        pts = c.point(np.linspace(0, c.length, 2001))
        poly = np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))
        assert abs(poly - c.length) <= 1e-3 * c.length
        mid = np.linspace(0, c.length, 2001)
        fd = np.diff(c.point(mid), axis=0)
        fd /= np.linalg.norm(fd, axis=1, keepdims=True)
        tm = c.tangent(0.5 * (mid[1:] + mid[:-1]))
        assert np.max(np.linalg.norm(fd - tm, axis=1)) < 1e-3
        if c.kind == "circle":
            (m,) = c.defects
            np.testing.assert_allclose(np.linalg.norm(c.points - T.vertices[m], axis=1), r)


def test_zero_defects_rectangle_and_disk():
    T = _square().hyperseed.template()
    assert [c.kind for c in T.curves] == ["boundary"] * 4 and len(T.edges) == 0
    assert sum(c.length for c in T.curves) == pytest.approx(4.0)
    ds = datasets.uniform_disk().isel(t=0)
    T = ds.hyperseed.template()
    (b,) = T.curves
    assert b.kind == "boundary" and b.closed
    h = float(ds.x[1] - ds.x[0])
    assert np.pi * (1 - 4 * h) < b.length < np.pi
    _check_invariants(T)


def test_one_defect_circle():
    T = build_template(
        Defects([(0.5, 0.5)], [0.5]), Domain.from_dataset(_square()), vertex_radius=R
    )
    (c,) = T.curves
    assert c.kind == "circle" and c.closed and c.defects == (0,)
    assert c.length == pytest.approx(2 * np.pi * R, rel=1e-4)
    _check_invariants(T)


def test_two_defects_one_edge_endpoints_on_circles():
    V = [(0.3, 0.5), (0.7, 0.6)]
    T = build_template(Defects(V, [0.5, 0.5]), Domain.from_dataset(_square()), vertex_radius=R)
    assert T.edges.tolist() == [[0, 1]]
    (e,) = T.curves_of("edge")
    V = np.asarray(V)
    assert np.linalg.norm(e.points[0] - V[0]) == pytest.approx(R)
    assert np.linalg.norm(e.points[-1] - V[1]) == pytest.approx(R)
    assert e.length == pytest.approx(np.linalg.norm(V[1] - V[0]) - 2 * R, rel=1e-6)
    _check_invariants(T)


def test_collinear_defects_chain():
    V = np.array([(0.2, 0.2), (0.8, 0.8), (0.5, 0.5), (0.35, 0.35)])
    edges = graph_edges(V)
    assert sorted(map(tuple, edges.tolist())) == [(0, 3), (1, 2), (2, 3)]
    T = build_template(Defects(V, [0.5] * 4), Domain.from_dataset(_square()), vertex_radius=R)
    assert len(T.curves_of("edge")) == 3 and len(T.curves_of("circle")) == 4
    _check_invariants(T)


def test_delaunay_square_graph():
    V = np.array([(0.2, 0.2), (0.8, 0.2), (0.8, 0.8), (0.2, 0.8), (0.5, 0.5)])
    e = graph_edges(V)
    assert len(e) == 8  # 4 sides + 4 spokes


def test_overlapping_circles():
    V = np.array([(0.5, 0.5), (0.5 + 1.2 * R, 0.5)])
    T = build_template(Defects(V, [0.5, -0.5]), Domain.from_dataset(_square()), vertex_radius=R)
    assert T.curves_of("edge") == []
    arcs = T.curves_of("circle")
    assert len(arcs) == 2 and not any(c.closed for c in arcs)
    for c in arcs:
        (m,) = c.defects
        other = V[1 - m]
        assert np.all(np.linalg.norm(c.points - other, axis=1) >= R * (1 - 1e-9))
    _check_invariants(T)


def test_defect_near_boundary_clipped():
    V = np.array([(0.01, 0.5), (0.5, 0.5)])
    T = build_template(Defects(V, [0.5, -0.5]), Domain.from_dataset(_square()), vertex_radius=R)
    arcs = [c for c in T.curves_of("circle") if c.defects == (0,)]
    assert len(arcs) == 1 and not arcs[0].closed
    assert arcs[0].length < 2 * np.pi * R * 0.75
    _check_invariants(T)


def test_edge_leaving_nonconvex_domain():
    ds = _square()
    X, Y = np.meshgrid(ds.x.values, ds.y.values)
    mask = ~((X > 0.4) & (X < 0.6) & (Y < 0.8))  # a U shape: a wall in the middle
    ds = ds.assign(mask=(("y", "x"), mask))
    V = np.array([(0.2, 0.3), (0.8, 0.3)])
    T = ds.hyperseed.template(Defects(V, [0.5, 0.5]))
    edges = T.curves_of("edge")
    assert len(edges) == 2  # the straight edge is cut where it crosses the wall
    assert sum(c.length for c in edges) < 0.6 - 2 * R - 0.19
    _check_invariants(T)


def test_template_from_detected_defects_and_time():
    ds = datasets.two_defect_disk()
    Ts = ds.hyperseed.template()
    assert isinstance(Ts, list) and len(Ts) == ds.sizes["t"]
    T = Ts[-1]
    assert len(T.vertices) == 2 and len(T.curves_of("circle")) == 2
    assert len(T.curves_of("edge")) == 1
    _check_invariants(T)
    T2 = ds.isel(t=-1).hyperseed.template(include_boundary=True)
    assert len(T2.curves_of("boundary")) == 1


def test_many_defects_invariants():
    ds = datasets.many_defect_square(times=(80.0,))
    T = ds.isel(t=0).hyperseed.template()
    assert len(T.vertices) >= 10
    _check_invariants(T, r=2.5 * 0.008)


def test_bad_inputs():
    ds = _square(21)
    no_ln = ds.copy()
    del no_ln.attrs["l_n"]
    # without l_n: l_n is 2 grid cells, the same default for every stage
    h = float(ds.x[1] - ds.x[0])
    assert no_ln.hyperseed.template().vertex_radius == pytest.approx(2.5 * 2 * h)
    assert no_ln.hyperseed.context.l_n == pytest.approx(2 * h)
    with pytest.raises(hs.ParameterError, match="vertex_radius"):
        ds.hyperseed.template(vertex_radius=0.0)
    with pytest.raises(hs.ParameterError, match="vertex_radius"):
        ds.hyperseed.template(vertex_radius=-1.0)
    Q = ds["Q"].values.copy()
    X, Y = np.meshgrid(ds.x.values, ds.y.values)
    Q[(X - 0.5) ** 2 + (Y - 0.5) ** 2 > 0.2] = np.nan  # a disk given by NaNs, no mask
    bad = ds.copy()
    bad["Q"] = (ds["Q"].dims, Q)
    with pytest.raises(hs.FieldError, match="mask"):
        bad.hyperseed.template()
    with pytest.raises(ValueError, match="at least 2 points"):
        Curve(np.zeros((1, 2)), "edge")
    with pytest.raises(ValueError, match="Unknown curve kind"):
        Curve(np.zeros((3, 2)), "spiral")


def test_contour_of_disk_is_closed_circle():
    n = 64
    X, Y = np.meshgrid(np.arange(n), np.arange(n))
    F = np.hypot(X - 31.5, Y - 31.5)
    ((line, closed),) = contour(F, 20.0)
    assert closed
    r = np.hypot(line[:, 0] - 31.5, line[:, 1] - 31.5)
    assert np.max(np.abs(r - 20.0)) < 0.05


def test_plot_and_pyvista():
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    ds = datasets.two_defect_disk().isel(t=-1)
    T = ds.hyperseed.template()
    ax = hs.plot_template(T, ds)
    assert len(ax.lines) >= 3
    pv = pytest.importorskip("pyvista")
    from hyperseed_nb.render import to_pyvista

    poly = to_pyvista(T)
    assert isinstance(poly, pv.PolyData) and poly.n_cells == len(T.curves)
    assert len(repr(T)) < 200 and "circle: 2" in repr(T)  # a short repr, not every point
