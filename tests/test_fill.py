"""The separated placement (seeding/fill.py): template lines first, gaps filled at l_s."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.evaluate import metrics
from hyperseed_nb.seeding.fill import join_ends
from hyperseed_nb.tracing import StopReason

CLOSED = int(StopReason.CLOSED)


def _reversals(L):
    return metrics.reversals(L.points, L.offsets)


def test_vortex_gives_concentric_closed_loops():
    ds = datasets.analytic_defects([(0.5, 0.5)], [1.0], n=129, l_n=0.01, disk=True, phase=np.pi / 2)
    ls = 0.05
    L = ds.hyperseed.hyperstreamlines(spacing=ls)
    closed = (L.stop_start == CLOSED) & (L.stop_end == CLOSED)
    assert closed.all(), L.reasons()
    radii = []
    for k in range(len(L)):
        p = L.line(k)[:, :2]
        np.testing.assert_allclose(p[0], p[-1], atol=1e-12)  # the loop closes exactly
        r = np.hypot(p[:, 0] - 0.5, p[:, 1] - 0.5)
        assert r.std() < 0.02 * r.mean()  # a circle
        radii.append(r.mean())
    gaps = np.diff(np.sort(radii))
    np.testing.assert_allclose(gaps, ls, rtol=0.25)  # spaced about l_s
    assert np.sort(radii)[-1] > 0.5 - ls  # out to the rim
    assert hs.placement_metrics(L, ds)["interior_ends"] == 0
    assert _reversals(L) == 0  # the closing segment never points back


def test_uniform_disk_gives_parallel_chords():
    ds = datasets.uniform_field(0.4, n=129, disk=True)
    ls = 0.05
    L = ds.hyperseed.hyperstreamlines(spacing=ls)
    d = np.array([np.cos(0.4), np.sin(0.4)])
    normal = np.array([-d[1], d[0]])
    offs = []
    for k in range(len(L)):
        p = L.line(k)[:, :2]
        off = (p - 0.5) @ normal
        assert np.ptp(off) < 1e-6  # straight, along the director
        offs.append(off.mean())
    offs = np.sort(offs)
    gaps = np.diff(offs)
    assert np.all(gaps > 0.45 * ls) and np.all(gaps < 1.3 * ls)
    assert len(L) >= 0.9 * 1.0 / ls
    assert set(L.reasons()) == {"boundary"}  # chords run rim to rim


def test_two_defect_disk_is_covered_without_clutter():
    ds = datasets.two_defect_disk().isel(t=-1)
    ls = 2 * ds.attrs["l_n"]
    paper = hs.placement_metrics(ds.hyperseed.hyperstreamlines(spacing=ls, fill=False), ds)
    L = ds.hyperseed.hyperstreamlines(spacing=ls)  # the default: topological + fill
    m = hs.placement_metrics(L, ds)
    assert paper["coverage"] < 0.6 < 0.98 < m["coverage"]
    assert m["coverage_half"] > 0.9 and m["clutter"] < 0.05 and m["spacing_cv"] < 0.35
    assert m["lines_in_cores"] == 0 and _reversals(L) == 0
    # the template's circle lines come first: every circle seed that starts clear is traced
    circle = ds.hyperseed.seeds(ls)
    assert np.sum(L.stop_start == int(StopReason.SEED)) >= 0.5 * np.sum(circle.kind == "circle")


def test_fill_is_deterministic_and_stops_at_cores():
    ds = datasets.many_defect_square(times=(80.0,)).isel(t=0)
    a = ds.hyperseed.hyperstreamlines(spacing=0.016)
    b = ds.hyperseed.hyperstreamlines(spacing=0.016)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.offsets, b.offsets)
    m = hs.placement_metrics(a, ds)
    assert m["lines_in_cores"] == 0 and m["clutter"] < 0.05 and _reversals(a) == 0


def test_fill_false_is_the_papers_method():
    ds = datasets.two_defect_disk().isel(t=-1)
    s = ds.hyperseed.seeds(0.04)
    paper = ds.hyperseed.hyperstreamlines(spacing=0.04, fill=False)
    direct = ds.hyperseed.hyperstreamlines(s)
    np.testing.assert_array_equal(paper.points, direct.points)
    with pytest.raises(hs.ParameterError, match="explicit seeds"):
        ds.hyperseed.hyperstreamlines(s, fill=True)


def test_baselines_do_not_fill_unless_asked():
    ds = datasets.two_defect_disk().isel(t=-1)
    plain = ds.hyperseed.hyperstreamlines(spacing=0.04, method="uniform")
    filled = ds.hyperseed.hyperstreamlines(spacing=0.04, method="uniform", fill=True)
    assert metrics.clutter(plain.points, plain.offsets, 0.04) > 0.5
    assert metrics.clutter(filled.points, filled.offsets, 0.04) < 0.05


def test_join_ends_joins_facing_ends_only():
    prox = int(StopReason.PROXIMITY)
    bnd = int(StopReason.BOUNDARY)
    a = np.column_stack([np.linspace(0, 0.4, 41), np.zeros(41)])
    b = np.column_stack([np.linspace(0.43, 1.0, 58), np.zeros(58)])  # facing a's end
    c = np.column_stack([np.full(20, 0.45), np.linspace(0.2, 0.5, 20)])  # across, not facing
    lines, stops = join_ends([a, b[::-1], c], np.array([[bnd, prox], [bnd, prox], [bnd, bnd]]), 0.1)
    assert len(lines) == 2
    joined = max(lines, key=len)
    np.testing.assert_allclose(joined[[0, -1], 0], [0.0, 1.0])
    assert np.all(np.diff(joined[:, 0]) > 0)  # one direction, no reversal at the join
    assert stops.tolist()[0] == [bnd, bnd]
    # ends that do not point at each other stay apart
    d = np.column_stack([np.full(20, 0.43), np.linspace(0.05, 0.3, 20)])
    lines, _ = join_ends([a, d], np.array([[bnd, prox], [prox, bnd]]), 0.1)
    assert len(lines) == 2


def _numpy_side_candidates(field, pts, spacing):
    """The fill's candidates in plain numpy (the compiled kernel's reference)."""
    seg = np.diff(pts, axis=0)
    length = np.linalg.norm(seg, axis=1)
    s = np.concatenate([[0.0], np.cumsum(length)])
    sc = np.arange(0.0, s[-1] + 1e-12, 0.5 * spacing)
    q = np.clip(np.searchsorted(s, sc), 1, len(pts) - 1)
    t = seg[q - 1] / np.maximum(length[q - 1], 1e-300)[:, None]
    base = pts[q - 1] + (sc - s[q - 1])[:, None] * t
    normal = np.column_stack([-t[:, 1], t[:, 0]])
    c = np.stack([base + spacing * normal, base - spacing * normal], axis=1).reshape(-1, 2)
    return c[field.inside_points(c)]


def test_compiled_side_candidates_are_numpys():
    """Candidates l_s to either side of a placed line, inside a disk's mask: the same
    points in the same order as the numpy arithmetic, zero-length segments included."""
    from hyperseed_nb.seeding.fill import _side_candidates
    from hyperseed_nb.tracing import TraceField

    ds = datasets.two_defect_disk().isel(t=-1)
    field = TraceField(ds["Q"].values, ds.x.values, ds.y.values, ds["mask"].values)
    rng = np.random.default_rng(2)
    for k in range(120):
        pts = np.cumsum(rng.normal(0, 0.01, size=(int(rng.integers(2, 150)), 2)), axis=0)
        pts += rng.uniform(-0.9, 0.9, 2)
        if k % 4 == 0:
            pts[2:5] = pts[1]
        sp = float(rng.choice([0.02, 0.05, 0.1]))
        np.testing.assert_array_equal(
            _side_candidates(field, pts, sp), _numpy_side_candidates(field, pts, sp)
        )
