"""3-D hyperstreamlines: orientation-aware tracing, the template and the separated fill,
checked against the exact lines and directors of the analytic 3-D datasets."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.pipeline import stages_of
from hyperseed_nb.seeding.region3d import Region
from hyperseed_nb.sources.lines3d import _rebuild
from hyperseed_nb.topology.distance import _dense as _dense_truth
from hyperseed_nb.tracing.tracer3d import TraceField3D, place3d, trace3d

ANALYTIC = {
    "wedge": lambda: datasets.wedge_line(n=40),
    "twist": lambda: datasets.twist_line(n=40),
    "pair": lambda: datasets.wedge_pair(n=40),
    "twist loop": lambda: datasets.twist_loop(n=40),
    "tilted loop": lambda: datasets.disclination_loop(tilt=60, n=40),
}


def _reversals(lines):
    total = 0
    for k in range(len(lines)):
        d = np.diff(lines.line(k), axis=0)
        d = d[np.linalg.norm(d, axis=1) > 0]
        total += int(np.sum(np.einsum("ij,ij->i", d[1:], d[:-1]) < 0))
    return total


@pytest.mark.parametrize("name", list(ANALYTIC))
def test_lines_near_analytic_disclinations_meet_the_targets(name):
    ds = ANALYTIC[name]()
    ln = ds.attrs["l_n"]
    lines = ds.hyperseed.hyperstreamlines()
    assert len(lines) > 10
    # no line within l_n of a true disclination line
    truth = _dense_truth(datasets.true_lines(ds), 0.1 * ln)
    d, _ = cKDTree(truth).query(lines.points)
    assert d.min() > ln
    # aligned with the exact director far from the lines (3 l_n and more)
    director = _rebuild(ds.attrs["source"])
    mid = 0.5 * (lines.points[1:] + lines.points[:-1])
    t = np.diff(lines.points, axis=0)
    same = np.repeat(np.arange(len(lines)), np.diff(lines.offsets))
    same = same[1:] == same[:-1]
    far = same & (cKDTree(truth).query(mid)[0] > 3 * ln)
    t = t[far] / np.linalg.norm(t[far], axis=1, keepdims=True)
    err = 1 - np.abs(np.einsum("ij,ij->i", t, director(mid[far])))
    assert err.mean() < 1e-3
    assert _reversals(lines) == 0
    m = ds.hyperseed.metrics(lines, spacing=2 * ln)
    assert m["coverage"] >= 0.8 and m["clutter"] <= 0.1
    assert m["lines_in_cores"] == 0 and m["reversals"] == 0


def test_n_points_along_travel_and_tubes_follow_m_and_l():
    ds = datasets.twist_loop(n=32)
    lines = ds.hyperseed.hyperstreamlines()
    t = np.diff(lines.points, axis=0)
    same = np.repeat(np.arange(len(lines)), np.diff(lines.offsets))
    same = same[1:] == same[:-1]
    # n is the direction of travel (sign aligned), not just parallel to it
    assert np.all(np.einsum("ij,ij->i", t[same], lines.n[:-1][same]) > 0)
    np.testing.assert_allclose(np.linalg.norm(lines.l, axis=1), 1, atol=1e-6)
    pv = pytest.importorskip("pyvista")
    tubes = hs.render.geometry.elliptic_tubes(lines, spacing=0.08)
    assert isinstance(tubes, pv.PolyData) and tubes.n_points > 0


def test_closed_loops_around_a_vortex_line():
    x = np.linspace(0, 1, 32)
    Z, Y, X = np.meshgrid(x, x, x, indexing="ij")
    phi = np.arctan2(Y - 0.5, X - 0.5)
    n = np.stack([-np.sin(phi), np.cos(phi), 0 * phi], -1)
    S = 0.6 * np.tanh(np.hypot(X - 0.5, Y - 0.5) / 0.05)
    ds = hs.from_director(n, S, x=x, y=x, z=x, l_n=0.04)
    lines = ds.hyperseed.hyperstreamlines(region="all")
    closed = lines.stop_end == hs.StopReason.CLOSED
    assert closed.sum() > 20
    for k in np.flatnonzero(closed)[:10]:
        p = lines.line(k)
        r = np.hypot(p[:, 0] - 0.5, p[:, 1] - 0.5)
        assert np.ptp(r) < 0.02 and np.ptp(p[:, 2]) < 1e-6  # circles about the axis
        np.testing.assert_allclose(p[-1], p[0], atol=1e-12)  # closed on its seed


def test_periodic_lines_stay_in_the_box_and_the_mask_is_respected():
    q = datasets.quench3d().isel(t=1)
    lines = q.hyperseed.hyperstreamlines()
    ctx = q.hyperseed.context
    lo = np.array([ctx.x[0], ctx.y[0], ctx.z[0]])
    hi = lo + np.array([ctx.nx * ctx.dx, ctx.ny * ctx.dy, ctx.nz * ctx.dz])
    assert (lines.points >= lo - 1e-9).all() and (lines.points <= hi + 1e-9).all()
    seg = np.diff(lines.points, axis=0)
    same = np.repeat(np.arange(len(lines)), np.diff(lines.offsets))
    assert np.abs(seg[same[1:] == same[:-1]]).max() < 0.1  # no segment jumps across the box
    assert _reversals(lines) == 0
    col = datasets.saturn_ring()
    lines = col.hyperseed.hyperstreamlines()
    h = col.attrs["h"]
    idx = np.rint(lines.points / h).astype(int) % 64
    assert col["mask"].values[idx[:, 2], idx[:, 1], idx[:, 0]].all()


def test_regions_select_where_lines_go():
    ds = datasets.wedge_pair(n=32)
    p = stages_of(ds)

    def placed(region):
        f = p.frame(0, hs.Placement(region=region))
        return f.template, f.lines

    _, near = placed("near-lines")
    d = p.line_distance(0)
    idx = np.rint(near.points * 31).astype(int)
    assert (d[idx[:, 2], idx[:, 1], idx[:, 0]] <= 6 * ds.attrs["l_n"] + p.ctx.h).all()
    _, slab = placed(("slab", "z", 0.5, 0.2))
    assert np.abs(slab.points[:, 2] - 0.5).max() <= 0.1 + p.ctx.h
    _, box = placed(("box", (0.1, 0.5), (0.2, 0.8), (0.3, 0.7)))
    assert box.points[:, 0].max() <= 0.5 + p.ctx.h and box.points[:, 2].min() >= 0.3 - p.ctx.h
    tpl, planes = placed("planes")
    assert tpl is None and len(planes) > 10
    # every plane line lies in one of the three centre planes
    on = [np.abs(planes.points[:, a] - 0.5) < p.ctx.h for a in range(3)]
    assert np.all(on[0] | on[1] | on[2])
    with pytest.raises(hs.ParameterError, match="slab"):
        Region.of(("slab", "w", 0.5, 0.1))
    with pytest.raises(hs.ParameterError, match="region must be"):
        ds.hyperseed.hyperstreamlines(region="everywhere")


def test_template_rings_and_segments():
    ds = datasets.wedge_pair(n=40)
    p = stages_of(ds)
    tpl = p.template(0)
    rv = 2.5 * ds.attrs["l_n"]
    assert len(tpl.rings) == 2 * round(1.0 / (2 * ds.attrs["l_n"]))
    assert len(tpl.segments) == 1  # the two lines are 0.4 apart: one joining segment
    ring_seeds = tpl.seeds[tpl.kind == 0]
    truth = _dense_truth(datasets.true_lines(ds), 0.005)
    d, _ = cKDTree(truth).query(ring_seeds)
    np.testing.assert_allclose(d, rv, atol=p.ctx.h)  # the found line is within a cell
    assert set(np.unique(tpl.sign[tpl.kind == 1])) == {0}  # segment seeds: both ways


def test_independent_tracing_of_explicit_seeds_and_bad_input():
    ds = datasets.twist_loop(n=32)
    p = stages_of(ds)
    f = p.trace_field(0)
    seeds = np.random.default_rng(0).uniform(0.1, 0.9, (50, 3))
    lines = trace3d(f, seeds, r_core=p.r_core())
    assert len(lines) > 40 and _reversals(lines) == 0
    assert set(lines.seed) <= set(range(50))
    with pytest.raises(TypeError, match="region"):
        ds.hyperseed.hyperstreamlines(regoin="all")
    with pytest.raises(hs.ParameterError, match="seed_sign"):
        place3d(f, seeds, np.zeros(3), 0.08)
    with pytest.raises(hs.ParameterError, match="spacing"):
        place3d(f, seeds, None, 1e-4)


def test_explicit_seeds_of_a_3d_field_trace_the_analytic_director():
    # a +1/2 wedge line along z: n = (cos(phi/2), sin(phi/2), 0) about (0.52, 0.49), so
    # every line stays in its seed's z-plane and runs along that n
    ds = datasets.wedge_line(n=40)
    seeds = np.random.default_rng(1).uniform(0.15, 0.85, (30, 3))
    far = np.hypot(seeds[:, 0] - 0.52, seeds[:, 1] - 0.49) > 0.12
    lines = ds.hyperseed.hyperstreamlines(seeds=seeds)
    assert set(np.flatnonzero(far)) <= set(lines.seed) and _reversals(lines) == 0
    for r, s in enumerate(lines.seed):
        pts = lines.line(r)
        assert np.abs(pts[:, 2] - seeds[s, 2]).max() < 1e-6
        assert np.min(np.linalg.norm(pts - seeds[s], axis=1)) < 1e-9  # through its seed
        phi = np.arctan2(pts[:, 1] - 0.49, pts[:, 0] - 0.52)
        exact = np.column_stack([np.cos(phi / 2), np.sin(phi / 2)])
        n = lines.n[lines.offsets[r] : lines.offsets[r + 1], :2]
        r_line = np.hypot(pts[:, 0] - 0.52, pts[:, 1] - 0.49)
        away = r_line > 0.1
        assert np.all(np.abs(np.sum(n[away] * exact[away], axis=1)) > 0.995)

    # the lines stop outside the core (l_n) unless told not to
    def closest(ls):
        return np.hypot(ls.points[:, 0] - 0.52, ls.points[:, 1] - 0.49).min()

    free = ds.hyperseed.hyperstreamlines(seeds=seeds, stop_at_defects=False)
    assert closest(lines) > ds.attrs["l_n"] > closest(free)
    assert free.lengths().sum() > lines.lengths().sum()


def test_explicit_3d_seeds_outside_are_named_and_bad_seeds_refused():
    ds = datasets.wedge_line(n=24)
    seeds = np.array([[0.3, 0.3, 0.5], [1.5, 0.5, 0.5], [0.7, 0.2, 0.4], [np.nan, 0.5, 0.5]])
    with pytest.warns(hs.HyperseedWarning, match=r"2 of 4 seeds .*indices \[1, 3\]"):
        lines = ds.hyperseed.hyperstreamlines(seeds=seeds)
    assert sorted(lines.seed) == [0, 2]  # numbered as the seeds given
    with pytest.raises(hs.ParameterError, match=r"indices \[1, 3\].*on_outside='warn'"):
        ds.hyperseed.hyperstreamlines(seeds=seeds, on_outside="raise")
    as_list = ds.hyperseed.hyperstreamlines(seeds=[(0.3, 0.3, 0.5), (0.7, 0.2, 0.4)])
    assert len(as_list) == 2 and np.array_equal(as_list.points, lines.points)
    with pytest.raises(hs.ParameterError, match=r"\(N, 3\).*got shape \(4, 2\)"):
        ds.hyperseed.hyperstreamlines(seeds=seeds[:, :2])
    with pytest.raises(hs.ParameterError, match="fill=True"):
        ds.hyperseed.hyperstreamlines(seeds=seeds[:1], fill=True)
    with pytest.raises(TypeError, match=r"\['near'\] only apply"):
        ds.hyperseed.hyperstreamlines(seeds=seeds[:1], near=0.2)
    assert len(ds.hyperseed.hyperstreamlines(seeds=np.zeros((0, 3)))) == 0


def test_the_3d_inside_test_is_the_kernels_rule_and_wraps_a_periodic_box():
    Q = np.zeros((6, 6, 6, 3, 3))
    Q[..., 0, 0], Q[..., 1, 1], Q[..., 2, 2] = 0.4, -0.2, -0.2
    x = np.linspace(0, 1, 6)
    valid = np.ones((6, 6, 6), bool)
    valid[:, :, 0] = False  # x = 0 plane
    pts = np.array([[0.05, 0.5, 0.5], [0.15, 0.5, 0.5], [1.0, 1.0, 1.0], [1.05, 0.5, 0.5]])
    box = TraceField3D.from_arrays(Q, x, x, x, valid=valid, periodic=False)
    assert box.inside_points(pts).tolist() == [False, True, True, False]
    # periodic: nodes 0.2 apart wrap with period 1.2; 1.05 is nearest node 5, 1.15 node 0
    ring = TraceField3D.from_arrays(Q, x, x, x, valid=valid, periodic=True)
    wrapped = np.array([[1.05, 0.5, 0.5], [1.15, 0.5, 0.5], [-0.15, 0.5, 0.5]])
    assert ring.inside_points(wrapped).tolist() == [True, False, True]
