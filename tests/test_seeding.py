import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.field.interpolate import TensorInterpolator
from hyperseed_nb.seeding import cumulative_weights, distribute, weighted_length
from hyperseed_nb.topology.defects import Defects
from hyperseed_nb.topology.domain import Domain
from hyperseed_nb.topology.template import Curve

LS = 0.05


def _uniform(angle=0.0, n=65):
    ds = datasets.uniform_field(angle, n=n, l_n=0.02)
    return ds, TensorInterpolator(ds["Q"].values, ds.x.values, ds.y.values)


def _line(p0, angle, length):
    d = np.array([np.cos(angle), np.sin(angle)])
    p0 = np.asarray(p0, float)
    return Curve(np.array([p0, p0 + length * d]), "edge", (0, 1))


H = 1.0 / 64


def test_parallel_curve_gets_one_seed_in_the_middle():
    _, f = _uniform(0.0)
    c = _line((0.2, 0.5), 0.0, 3 * LS)
    s = distribute(c, f, LS, H)
    assert len(s) == 1
    assert s[0] == pytest.approx(c.length / 2, abs=1e-9)


def test_orthogonal_curve_of_three_spacings_gets_four_seeds():
    _, f = _uniform(0.0)
    c = _line((0.5, 0.2), np.pi / 2, 3 * LS)
    s = distribute(c, f, LS, H)
    assert len(s) == 4
    np.testing.assert_allclose(np.diff(s), LS, atol=1e-9)
    np.testing.assert_allclose([s[0], s[-1]], [0.0, 3 * LS], atol=1e-9)


@pytest.mark.parametrize("length", [3 * LS, 5.3 * LS, 10 * LS])
def test_45_degrees_count(length):
    _, f = _uniform(0.0)
    c = _line((0.2, 0.2), np.pi / 4, length)
    Sp = (1 - np.cos(np.pi / 4)) * length
    assert weighted_length(c, f, H) == pytest.approx(Sp, rel=1e-10)
    s = distribute(c, f, LS, H)
    assert len(s) == int(np.floor(Sp / LS)) + 1
    # the fraction is split evenly between the two ends
    w = 1 - np.cos(np.pi / 4)
    assert s[0] * w == pytest.approx((Sp - (len(s) - 1) * LS) / 2, abs=1e-9)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")  # the reference's
def test_integral_between_seeds_is_ls_on_curved_field():
    ds = datasets.analytic_defects([(0.5, 0.5)], [0.5], n=101, l_n=0.02)
    f = TensorInterpolator(ds["Q"].values, ds.x.values, ds.y.values)
    h = float(ds.x[1] - ds.x[0])
    pts = np.array([(0.15, 0.3), (0.4, 0.45), (0.6, 0.8), (0.85, 0.7)])
    for c in (
        Curve(pts, "edge", (0, 1)),
        Curve(
            0.5
            + 0.12
            * np.column_stack(
                [
                    np.cos(np.linspace(0, 2 * np.pi, 80, endpoint=False)),
                    np.sin(np.linspace(0, 2 * np.pi, 80, endpoint=False)),
                ]
            ),
            "circle",
            (0,),
            closed=True,
        ),
    ):
        s = distribute(c, f, 0.02, h)
        assert len(s) >= 3

        def w(u, c=c):
            t = c.tangent(np.array([u]))[0]
            n = f.major(c.point(np.array([u])))[0, :2]
            return 1 - abs(t @ n)

        gaps = [
            integrate.quad(w, a, b, limit=400, epsabs=1e-10, epsrel=1e-10)[0]
            for a, b in zip(s[:-1], s[1:])
        ]
        step = 0.02 if not c.closed else weighted_length(c, f, h) / len(s)
        np.testing.assert_allclose(gaps, step, atol=1e-6)
        if c.closed:
            assert 0.02 * 2 / 3 <= step <= 0.02 * 2


def test_topological_seeds_two_defect_disk():
    ds = datasets.two_defect_disk().isel(t=-1)
    s = ds.hyperseed.seeds(0.04)
    assert set(s.kind) == {"circle", "edge"}
    T = s.template
    assert np.all(Domain.from_dataset(ds).inside(s.points))
    # circle seeds sit on their circle and leave it away from their defect
    circ = s.kind == "circle"
    r = np.linalg.norm(s.points[circ] - T.vertices[s.defect[circ]], axis=1)
    np.testing.assert_allclose(r, T.vertex_radius, rtol=1e-6)
    radial = s.points[circ] - T.vertices[s.defect[circ]]
    assert np.all(np.einsum("ij,ij->i", s.start_vector[circ], radial) >= 0)
    assert np.all(s.direction[circ] == 1) and np.all(s.direction[~circ] == 0)
    # start vectors are +-n
    f = TensorInterpolator(ds["Q"].values, ds.x.values, ds.y.values, ds["mask"].values)
    n = f.major(s.points)[:, :2]
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", n, s.start_vector)), 1, atol=1e-9)


def test_edge_ratio_reading():
    ds = datasets.analytic_defects(
        [(0.25, 0.5), (0.75, 0.5)], [0.5, 0.5], n=129, l_n=0.01, core="biaxial"
    )
    s1 = ds.hyperseed.seeds(0.01, edge_ratio=1.0)
    s2 = ds.hyperseed.seeds(0.01, edge_ratio=2.0)
    assert np.sum(s1.kind == "circle") == np.sum(s2.kind == "circle")
    e1, e2 = np.sum(s1.kind == "edge"), np.sum(s2.kind == "edge")
    assert e2 < e1 and abs(e1 / e2 - 2) < 0.5


def test_baselines():
    ds = datasets.two_defect_disk().isel(t=-1)
    dom = Domain.from_dataset(ds)
    u = ds.hyperseed.seeds(0.05, method="uniform")
    assert set(u.kind) == {"lattice"} and np.all(dom.inside(u.points))
    d = np.linalg.norm(u.points[:, None] - u.points[None], axis=-1)
    d[d == 0] = np.inf
    np.testing.assert_allclose(d.min(axis=1), 0.05, rtol=1e-9)
    b = ds.hyperseed.seeds(0.05, method="boundary")
    assert set(b.kind) == {"boundary"} and len(b) > 10 and np.all(dom.inside(b.points))
    rim = np.linalg.norm(b.points, axis=1)
    assert np.all(rim > 0.45)
    topo = ds.hyperseed.seeds(0.05)
    r1 = ds.hyperseed.seeds(0.05, method="random", rng=1)
    r2 = ds.hyperseed.seeds(0.05, method="random", rng=1)
    assert len(r1) == len(topo)
    np.testing.assert_array_equal(r1.points, r2.points)
    assert np.all(dom.inside(r1.points))


def test_uniform_field_uses_boundary():
    ds = datasets.uniform_disk().isel(t=-1)
    s = ds.hyperseed.seeds(0.04)
    assert set(s.kind) == {"boundary"}
    # (n along x): the rim crosses n at the left and right, where lines meet it
    ys = np.abs(s.points[:, 1])
    assert np.sum(ys < 0.3) > 3 * np.sum(ys > 0.4)


def test_time_series_one_seed_set_per_snapshot():
    ds = datasets.two_defect_disk()
    out = ds.hyperseed.seeds(0.04)
    assert isinstance(out, list) and len(out) == ds.sizes["t"]
    assert [o.time for o in out] == list(ds["t"].values)


def test_bad_inputs():
    ds = datasets.uniform_field(0.0, n=33)
    for bad in (0.0, -1.0):
        with pytest.raises(hs.ParameterError, match="spacing"):
            ds.hyperseed.seeds(bad)
    with pytest.raises(hs.ParameterError, match="larger than the domain"):
        ds.hyperseed.seeds(5.0)
    with pytest.raises(hs.ParameterError, match="'topological', 'uniform', 'boundary'"):
        ds.hyperseed.seeds(0.05, method="spiral")


def test_seeds_on_their_curves_and_to_xarray():
    ds = datasets.many_defect_square(times=(80.0,)).isel(t=0)
    s = ds.hyperseed.seeds(0.016)
    for k in np.unique(s.curve):
        c = s.template.curves[k]
        dense = c.point(np.linspace(0, c.length, 4000))
        p = s.points[s.curve == k]
        dist = np.min(np.linalg.norm(p[:, None] - dense[None], axis=-1), axis=1)
        assert dist.max() < 1e-3 * c.length
    x = s.to_xarray()
    assert x.sizes["seed"] == len(s)


angles = st.floats(0.0, 2 * np.pi, allow_nan=False)


@settings(max_examples=15, deadline=None)
@given(theta=angles, phi=angles, length=st.floats(0.2, 0.6))
def test_property_halving_spacing_doubles_count(theta, phi, length):
    _, f = _uniform(theta)
    c = _line((0.5 - 0.5 * length * np.cos(phi), 0.5 - 0.5 * length * np.sin(phi)), phi, length)
    Sp = weighted_length(c, f, H)
    if Sp < 4 * 0.02:
        return
    n1 = len(distribute(c, f, 0.02, H))
    n2 = len(distribute(c, f, 0.01, H))
    assert 1.7 <= (n2 - 1) / (n1 - 1) <= 2.3


@settings(max_examples=10, deadline=None)
@given(alpha=angles)
def test_property_rotation_equivariance(alpha):
    # a +1/2 defect at the centre rotated by alpha: director phase + alpha/2
    pos = [(0.5, 0.5)]
    a = datasets.analytic_defects(pos, [0.5], n=129, l_n=0.02, phase=0.3)
    b = datasets.analytic_defects(pos, [0.5], n=129, l_n=0.02, phase=0.3 + alpha / 2)
    d = Defects(pos, [0.5])
    sa = a.hyperseed.seeds(0.03, defects=d)
    sb = b.hyperseed.seeds(0.03, defects=d)
    R = np.array([[np.cos(alpha), -np.sin(alpha)], [np.sin(alpha), np.cos(alpha)]])
    rot = (sa.points - 0.5) @ R.T + 0.5
    assert len(sa) == len(sb)
    # compare the well-conditioned seeds: where w is small, W(s) is flat and a seed's
    # arc length is sensitive to round-off of the (grid-interpolated) field
    f = TensorInterpolator(a["Q"].values, a.x.values, a.y.values)
    c = sa.template.curves[0]
    s_a = np.arctan2(sa.points[:, 1] - 0.5, sa.points[:, 0] - 0.5) % (2 * np.pi)
    t = np.column_stack([-np.sin(s_a), np.cos(s_a)])
    w = 1 - np.abs(np.einsum("ij,ij->i", t, f.major(sa.points)[:, :2]))
    assert c.kind == "circle"
    good = w > 0.3
    dist = np.min(np.linalg.norm(rot[good][:, None] - sb.points[None], axis=-1), axis=1)
    assert good.sum() >= 2 and dist.max() < 2e-3


def test_property_director_sign_changes_nothing():
    ds = datasets.analytic_defects([(0.3, 0.5), (0.7, 0.5)], [0.5, -0.5], n=96)
    Q = ds["Q"].values
    n = np.linalg.eigh(Q)[1][..., :, -1]
    S = 1.5 * np.linalg.eigvalsh(Q)[..., -1]
    a = hs.from_director(n, S, x=ds.x, y=ds.y, l_n=0.02)
    b = hs.from_director(-n, S, x=ds.x, y=ds.y, l_n=0.02)
    sa, sb = a.hyperseed.seeds(0.04), b.hyperseed.seeds(0.04)
    np.testing.assert_allclose(sa.points, sb.points, atol=1e-12)
    np.testing.assert_allclose(sa.start_vector, sb.start_vector, atol=1e-12)


def test_cumulative_weights_batched_equals_single():
    ds, f = _uniform(0.4)
    curves = [_line((0.2, 0.2), a, 0.4) for a in (0.0, 0.7, 1.9)]
    W = cumulative_weights(curves, f, H)
    for k, c in enumerate(curves):
        assert W.total(k) == pytest.approx(weighted_length(c, f, H), rel=1e-12)
        assert W.total(k) == pytest.approx(
            (1 - abs(np.cos(0.4 - [0.0, 0.7, 1.9][k]))) * 0.4, rel=1e-10
        )


@pytest.mark.parametrize(
    "options",
    [
        dict(spacing=1e-6),
        dict(spacing=1e-9),
        dict(spacing=0.05, vertex_radius=1e-9),
        dict(spacing=0.05, edge_ratio=1e-9),
    ],
)
def test_lengths_below_half_a_cell_are_refused_before_allocating(options):
    ds = datasets.analytic_defects(n=48)
    with pytest.raises(hs.ParameterError, match="below half a grid cell") as e:
        ds.hyperseed.seeds(**options)
    assert "force=True" in str(e.value) and "in all" in str(e.value)  # names the estimate
    with pytest.raises(hs.ParameterError, match="below half a grid cell"):
        ds.hyperseed.hyperstreamlines(**options)
    # force=True accepts a length just below the limit
    h = float(ds.x[1] - ds.x[0])
    assert len(ds.hyperseed.seeds(0.4 * h, method="uniform", force=True)) > 0
