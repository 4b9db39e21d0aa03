import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hyperseed_nb as hs
from hyperseed_nb import datasets, metrics


def _csr(lines):
    pts = np.vstack(lines)
    off = np.concatenate([[0], np.cumsum([len(p) for p in lines])])
    return pts, off


def _parallel(d, n_lines, n_pts=201):
    """Horizontal lines y = d/2 + k d across the unit square."""
    x = np.linspace(0, 1, n_pts)
    return _csr([np.column_stack([x, np.full(n_pts, d / 2 + k * d)]) for k in range(n_lines)])


def _unit_square(step=0.002):
    g = np.arange(0.35 * step, 1, step)  # no node exactly l_s from a line
    X, Y = np.meshgrid(g, g)
    return np.column_stack([X.ravel(), Y.ravel()])


def test_parallel_lines_known_spacing():
    d = 0.1
    pts, off = _parallel(d, 10)
    dom = _unit_square()
    assert metrics.coverage(pts, off, dom, spacing=d / 2) == pytest.approx(1.0)
    # within l_s = d/4 of a line: half of every strip between lines
    assert metrics.coverage(pts, off, dom, spacing=d / 4) == pytest.approx(0.5, abs=0.01)
    mean, cv = metrics.spacing_stats(pts, off, spacing=d)
    assert mean == pytest.approx(d, rel=1e-3) and cv == pytest.approx(0.0, abs=1e-3)
    assert metrics.clutter(pts, off, spacing=d) == 0.0
    # l_s/4 > d: every point is cluttered
    assert metrics.clutter(pts, off, spacing=4.1 * d) == pytest.approx(1.0)
    np.testing.assert_allclose(metrics.line_lengths(pts, off), 1.0)
    assert metrics.reversals(pts, off) == 0


def test_uneven_spacing_raises_cv_and_partial_clutter():
    x = np.linspace(0, 1, 101)
    a = np.column_stack([x, np.full(101, 0.5)])
    b = np.column_stack([x, np.full(101, 0.51)])  # 0.01 above a
    c = np.column_stack([x[:51], np.full(51, 0.8)])  # half as long, far away
    pts, off = _csr([a, b, c])
    # a and b are both closer than l_s/4 = 0.025 to another line: 2 of 2.5 length units
    assert metrics.clutter(pts, off, spacing=0.1) == pytest.approx(2 / 2.5, abs=0.01)
    mean, cv = metrics.spacing_stats(pts, off, spacing=0.1)
    assert cv > 0.5  # 0.01 for a and b, 0.29 for c


def test_zigzag_reversals_and_alignment():
    zig = np.array([[0, 0], [1, 0], [0.5, 0], [1.5, 0], [1.4, 0]], float)
    pts, off = _csr([zig])
    assert metrics.reversals(pts, off) == 3
    # lines along x, director at 60 degrees: 1 - cos 60 = 0.5
    pts, off = _parallel(0.2, 3)
    mid = metrics.segment_midpoints(pts, off)
    assert len(mid) == len(pts) - 3
    n = np.tile([np.cos(np.pi / 3), np.sin(np.pi / 3)], (len(mid), 1))
    assert metrics.alignment_error(pts, off, n) == pytest.approx(0.5)
    assert metrics.alignment_error(pts, off, -n * 3) == pytest.approx(0.5)  # sign, length
    with pytest.raises(ValueError, match="one row per segment"):
        metrics.alignment_error(pts, off, n[:-1])


def test_line_through_a_defect_and_interior_ends():
    x = np.linspace(0.05, 0.95, 91)
    through = np.column_stack([x, np.full(91, 0.5)])
    short = np.column_stack([np.linspace(0.3, 0.6, 31), np.full(31, 0.2)])
    pts, off = _csr([through, short])
    cores = np.array([[0.5, 0.5, 0.02], [0.5, 0.9, 0.02]])
    assert metrics.lines_in_cores(pts, off, cores) == 1
    dist = metrics.boundary_distance_of(np.linspace(0, 1, 11), np.linspace(0, 1, 11), None)
    # `through` ends 0.05 from the walls; `short` ends in the interior twice
    assert metrics.interior_ends(pts, off, dist, margin=0.1) == 2
    assert metrics.interior_ends(pts, off, dist, margin=0.01) == 4
    # a defect at the short line's end makes that end legitimate
    assert (
        metrics.interior_ends(
            pts, off, dist, margin=0.1, defects=np.array([[0.62, 0.2]]), defect_radius=0.01
        )
        == 1
    )


def test_bad_inputs():
    with pytest.raises(ValueError, match="points must have shape"):
        metrics.reversals(np.zeros((4, 4)), [0, 4])
    with pytest.raises(ValueError, match="point 2 is"):
        metrics.reversals(np.array([[0, 0], [1, 0], [np.nan, 0]]), [0, 3])
    with pytest.raises(ValueError, match="offsets must rise"):
        metrics.reversals(np.zeros((4, 2)), [0, 3])
    with pytest.raises(ValueError, match="spacing"):
        metrics.clutter(np.zeros((4, 2)), [0, 4], spacing=0)
    with pytest.raises(ValueError, match="domain_points is empty"):
        metrics.coverage(np.zeros((4, 2)), [0, 4], np.zeros((0, 2)), 0.1)
    pts, off = _csr([np.zeros((1, 2))])
    assert np.isnan(metrics.spacing_stats(pts, off, 0.1)[0])  # one (degenerate) line


def test_placement_metrics_rank_the_methods():
    ds = datasets.two_defect_disk().isel(t=-1)
    ls = 0.05
    res = {}
    for m, fill in (
        ("uniform", False),
        ("topological", False),
        ("evenly", False),
        ("filled", True),
    ):
        method = "topological" if m == "filled" else m
        L = ds.hyperseed.hyperstreamlines(spacing=ls, method=method, fill=fill)
        res[m] = hs.placement_metrics(L, ds)
        assert set(res[m]) == set(metrics.METRICS)
        assert res[m]["reversals"] == 0 and res[m]["alignment_error"] < 1e-3
        assert res[m]["lines_in_cores"] == 0
    # uniform seeding with full-length lines piles lines on top of each other
    assert res["uniform"]["clutter"] > 0.5 > res["topological"]["clutter"]
    assert res["evenly"]["clutter"] < 0.05 and res["evenly"]["coverage"] > 0.9
    # evenly-spaced lines stop in the interior by design, topological ones do not
    assert res["topological"]["interior_ends"] <= 2 < res["evenly"]["interior_ends"]
    assert res["topological"]["lines"] == len(ds.hyperseed.seeds(ls))
    # the default placement covers like the evenly-spaced one, without clutter
    assert res["filled"]["coverage"] > 0.95 > res["topological"]["coverage"]
    assert res["filled"]["clutter"] < 0.05 and res["filled"]["coverage_half"] > 0.85
    with pytest.raises(hs.FieldError):
        hs.placement_metrics(L, ds.drop_vars("Q"))


def test_accessor_metrics():
    ds = datasets.two_defect_disk()
    with pytest.raises(hs.FieldError, match=r"isel\(t=-1\)"):
        ds.hyperseed.metrics(spacing=0.05)
    snap = ds.isel(t=-1)
    m = snap.hyperseed.metrics(spacing=0.05, method="evenly")
    lines = snap.hyperseed.hyperstreamlines(spacing=0.05, method="evenly")
    assert m == hs.placement_metrics(lines, snap)
    assert m["lines"] == len(lines)


def test_measure_shares_work_but_not_definitions():
    """The one-pass measure (one sample tree, shared samples) gives exactly what each
    public measure gives on its own."""
    from hyperseed_nb.evaluate.metrics import measure
    from hyperseed_nb.pipeline import stages_of

    snap = datasets.two_defect_disk().isel(t=-1)
    pipe = stages_of(snap)
    sp = 0.05
    L = snap.hyperseed.hyperstreamlines(spacing=sp)
    m = measure(L, pipe, 0, sp)
    ctx = pipe.ctx
    stride = max(1, int(sp / (4 * ctx.h)))
    X, Y = np.meshgrid(ctx.x[::stride], ctx.y[::stride])
    inside = ctx.inside[::stride, ::stride]
    dom = np.column_stack([X[inside], Y[inside]])
    assert m["coverage"] == metrics.coverage(L.points, L.offsets, dom, sp)
    assert m["coverage_half"] == metrics.coverage(L.points, L.offsets, dom, sp / 2)
    assert m["clutter"] == metrics.clutter(L.points, L.offsets, sp)
    assert (m["mean_spacing"], m["spacing_cv"]) == metrics.spacing_stats(L.points, L.offsets, sp)
    assert m["lines_in_cores"] == metrics.lines_in_cores(L.points, L.offsets, pipe.cores(0))


@settings(max_examples=15, deadline=None)
@given(
    angle=st.floats(0, 2 * np.pi),
    shift=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    scale=st.floats(0.2, 5.0),
)
def test_metrics_invariant_under_rigid_motions_and_scaling(angle, shift, scale):
    rng = np.random.default_rng(1)
    # wavy lines at uneven spacing, one short line
    x = np.linspace(0, 1, 120)
    lines = [np.column_stack([x, y0 + 0.03 * np.sin(6 * x + y0)]) for y0 in (0.1, 0.22, 0.3, 0.55)]
    lines.append(np.column_stack([np.linspace(0.2, 0.5, 40), np.full(40, 0.8)]))
    pts, off = _csr(lines)
    dom = rng.uniform(0, 1, size=(3000, 2))
    ls = 0.1
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])

    def moved(p):
        return scale * p @ R.T + np.asarray(shift)

    ref = (
        metrics.coverage(pts, off, dom, ls),
        metrics.clutter(pts, off, ls),
        metrics.spacing_stats(pts, off, ls)[1],
        metrics.reversals(pts, off),
    )
    got = (
        metrics.coverage(moved(pts), off, moved(dom), scale * ls),
        metrics.clutter(moved(pts), off, scale * ls),
        metrics.spacing_stats(moved(pts), off, scale * ls)[1],
        metrics.reversals(moved(pts), off),
    )
    assert got[3] == ref[3] == 0
    # sampling every l_s/10 moves with the lines, so the measures agree to round-off
    np.testing.assert_allclose(got[:3], ref[:3], atol=2e-3)
    np.testing.assert_allclose(
        metrics.line_lengths(moved(pts), off), scale * metrics.line_lengths(pts, off), rtol=1e-9
    )


def test_accessor_metrics_detect_the_defects_once(monkeypatch):
    import hyperseed_nb.pipeline.planar as pmod

    hs.pipeline.forget()  # (no field's stages kept from an earlier test)
    calls = []
    real = pmod.find_defects
    monkeypatch.setattr(pmod, "find_defects", lambda *a, **kw: calls.append(1) or real(*a, **kw))
    ds = datasets.two_defect_disk().isel(t=-1)
    m = ds.hyperseed.metrics(spacing=0.04)
    assert len(calls) == 1  # tracing and measuring share one pipeline
    lines = ds.hyperseed.hyperstreamlines(spacing=0.04)
    assert m == hs.placement_metrics(lines, ds)


@settings(max_examples=60, deadline=None)
@given(
    lengths=st.lists(st.integers(0, 6), max_size=7),
    step=st.floats(0.05, 2.0),
    seed=st.integers(0, 2**16),
    repeat=st.booleans(),
)
def test_resample_matches_per_line_interpolation(lengths, step, seed, repeat):
    """The one-pass resampling equals sampling each line by itself with np.interp
    (empty lines, one-point lines and zero-length segments included)."""
    from hyperseed_nb.evaluate.metrics import resample

    rng = np.random.default_rng(seed)
    off = np.concatenate([[0], np.cumsum(lengths)]).astype(int)
    pts = rng.normal(size=(off[-1], 2)).cumsum(axis=0)
    if repeat and len(pts) > 2:
        pts[1] = pts[0]
    want_s, want_l, want_w = [], [], []
    for k in range(len(lengths)):
        p = pts[off[k] : off[k + 1]]
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        if len(p) < 2 or arc[-1] <= 0:
            continue
        n = max(int(np.ceil(arc[-1] / step)), 1)
        u = (np.arange(n) + 0.5) * arc[-1] / n
        want_s.append(np.column_stack([np.interp(u, arc, p[:, 0]), np.interp(u, arc, p[:, 1])]))
        want_l += [k] * n
        want_w += [arc[-1] / n] * n
    s, line, w = resample(pts, off, step)
    assert s.shape == (len(want_l), 2)
    if want_l:
        np.testing.assert_allclose(s, np.vstack(want_s), atol=1e-12)
    np.testing.assert_array_equal(line, want_l)
    np.testing.assert_allclose(w, want_w)
    # the compiled path and the numpy one (without numba) agree to the bit
    import hyperseed_nb.evaluate.metrics as mod

    had, mod.HAVE_NUMBA = mod.HAVE_NUMBA, False
    try:
        plain = resample(pts, off, step)
    finally:
        mod.HAVE_NUMBA = had
    for a, b in zip(plain, (s, line, w)):
        assert a.dtype == b.dtype and np.array_equal(a, b)


def _kd_nearest_other(samples, line):
    """The nearest other-line distance by brute force over a k-d tree's full sort."""
    from scipy.spatial import cKDTree

    d, j = cKDTree(samples).query(samples, k=len(samples))
    d, j = d.reshape(len(samples), -1), j.reshape(len(samples), -1)
    other = line[j] != line[:, None]
    return np.where(other.any(axis=1), d[np.arange(len(d)), np.argmax(other, axis=1)], np.inf)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.integers(1, 12),
    st.sampled_from([None, 1, 2]),
)
def test_grid_nearest_other_line_equals_the_kd_tree(seed, n_lines, decimals):
    """The compiled grid search gives exactly the k-d tree's distances: crowded or
    sparse lines, duplicate points and ties (rounded coordinates), a single line (inf)."""
    from hyperseed_nb.evaluate.nearest import nearest_other_2d

    rng = np.random.default_rng(seed)
    pts, lid = [], []
    for i in range(n_lines):
        n = int(rng.integers(1, 40))
        t = np.linspace(0.0, rng.uniform(0.01, 1.5), n)[:, None]
        pts.append(rng.uniform(-1, 1, 2) + t * rng.normal(size=2))
        lid += [i] * n
    samples, line = np.vstack(pts), np.array(lid)
    if decimals is not None:
        samples = np.round(samples, decimals)
    np.testing.assert_array_equal(nearest_other_2d(samples, line), _kd_nearest_other(samples, line))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([0.05, 0.1, 0.25, 1 / 3, 0.5]), st.booleans())
def test_grid_coverage_equals_the_kd_tree(seed, radius, on_a_lattice):
    """The compiled coverage count is the k-d tree's, strictly closer than the radius,
    also where points and samples sit on one lattice (distances of exactly the radius,
    and divisions that round across a cell edge)."""
    from scipy.spatial import cKDTree

    from hyperseed_nb.evaluate.nearest import covered_fraction_2d

    rng = np.random.default_rng(seed)
    samples = rng.uniform(-1, 1, size=(int(rng.integers(1, 300)), 2))
    points = rng.uniform(-1.5, 1.5, size=(300, 2))
    if on_a_lattice:
        samples, points = np.round(samples, 1), np.round(points, 1)
    d, _ = cKDTree(samples).query(points, distance_upper_bound=radius)
    assert covered_fraction_2d(samples, points, radius) == float(np.mean(np.isfinite(d)))


def test_without_numba_the_measures_and_the_fingerprint_fall_back(monkeypatch):
    """Without numba the grid searches would be plain Python loops: the k-d tree and
    hashlib take over, with the same measures and a key that still sees every edit."""
    import hyperseed_nb.evaluate.metrics as M
    import hyperseed_nb.evaluate.nearest as N
    import hyperseed_nb.field.fingerprint as F

    rng = np.random.default_rng(4)
    s, p = rng.uniform(size=(600, 2)), rng.uniform(size=(400, 2))
    line = np.repeat(np.arange(60), 10)
    compiled = N.covered_fraction_2d(s, p, 0.05), M.nearest_other_line(s, line)
    ds = datasets.analytic_defects([(0.5, 0.5)], [0.5], n=32)
    for mod in (M, N, F):
        monkeypatch.setattr(mod, "HAVE_NUMBA", False)
    assert N.covered_fraction_2d(s, p, 0.05) == compiled[0]
    np.testing.assert_array_equal(M.nearest_other_line(s, line), compiled[1])
    key = F.fingerprint(ds)
    assert F.fingerprint(ds.copy(deep=True)) == key
    edited = ds.copy(deep=True)
    edited["Q"].values[3, 3, 0, 1] += 1e-12
    assert F.fingerprint(edited) != key


def test_figure_and_report_of_a_field_trace_each_placement_once(monkeypatch):
    """The report reuses the lines of a figure of the same field (one field's stages,
    kept by content), and a report is reproducible: its random rows draw from rng=0."""
    pytest.importorskip("pyvista")
    from hyperseed_nb.pipeline.planar import PlanarStages

    hs.pipeline.forget()
    calls = []
    real = PlanarStages._frame
    monkeypatch.setattr(
        PlanarStages, "_frame", lambda self, k, p: calls.append(p.method) or real(self, k, p)
    )
    ds = datasets.two_defect_disk().isel(t=-1)
    hs.plot_comparison(ds, ("uniform", "boundary"), panel_size=64)
    assert calls == ["uniform", "boundary"]
    rows = hs.pipeline.compare_methods(ds, methods=("uniform", "boundary", "random"))
    assert calls == ["uniform", "boundary", "random"]  # one trace each
    assert all(r["seconds"] > 0 for r in rows)  # (the time the lines took when traced)
    again = hs.pipeline.compare_methods(ds, methods=("random",))
    assert {k: v for k, v in again[0].items() if k != "seconds"} == {
        k: v for k, v in rows[2].items() if k != "seconds"
    }
    edited = ds.copy(deep=True)
    edited.attrs["note"] = "a new field"
    fresh = hs.pipeline.compare_methods(edited, methods=("uniform",))
    assert fresh[0]["lines"] == rows[0]["lines"] and len(calls) == 4  # a new field: traced
    with pytest.raises(AttributeError, match="hs.pipeline.compare_methods"):
        hs.report.compare_methods  # noqa: B018  (the old name says where it went)


def test_kept_frames_are_reused_for_reproducible_seeding_only():
    from hyperseed_nb.pipeline import FRAMES_KEPT, stages_of

    hs.pipeline.forget()
    pipe = stages_of(datasets.two_defect_disk().isel(t=-1))
    P = hs.Placement
    a = pipe.frame(0, P(method="uniform", spacing=0.05, rng=0))
    a.timings["meshes"] = 1.0  # (a caller's own timings do not reach the kept frame)
    b = pipe.frame(0, P(method="uniform", spacing=0.05, rng=0))
    assert b.lines is a.lines and "meshes" not in b.timings
    assert b.timings == dict.fromkeys(("defects+template", "seeds", "lines"), 0.0)
    assert b.reused and not a.reused and b.cost == a.cost > 0
    assert not a.lines.points.flags.writeable  # shared: nobody can change what is kept
    # a fresh draw every call: nothing kept
    r1 = pipe.frame(0, P(method="random", spacing=0.05, rng=None))
    r2 = pipe.frame(0, P(method="random", spacing=0.05, rng=None))
    assert r1.lines is not r2.lines and not np.array_equal(r1.seeds.points, r2.seeds.points)
    # the same settings resolved (the default circle radius given explicitly) match
    r_v = pipe.ctx.default_vertex_radius
    assert (
        pipe.frame(0, P(method="uniform", spacing=0.05, rng=0, vertex_radius=r_v)).lines is a.lines
    )
    for k in range(FRAMES_KEPT):  # the oldest frames go first
        pipe.frame(0, P(method="uniform", spacing=0.06 + 0.001 * k, rng=0))
    assert pipe.frame(0, P(method="uniform", spacing=0.05, rng=0)).lines is not a.lines


def test_kept_frames_hold_a_bounded_amount_of_data(monkeypatch):
    import hyperseed_nb.pipeline.base as base
    from hyperseed_nb.pipeline import stages_of

    def placement(r=2.0):
        return hs.Placement(method="uniform", spacing=0.05, rng=0, edge_ratio=r)

    hs.pipeline.forget()
    pipe = stages_of(datasets.two_defect_disk().isel(t=-1))
    first = pipe.frame(0, placement())
    size = base._frame_bytes(first)
    assert size >= first.lines.points.nbytes + first.seeds.points.nbytes > 0
    # room for two such frames: a third pushes the oldest out
    monkeypatch.setattr(base, "FRAMES_KEPT_BYTES", int(2.5 * size))
    hs.pipeline.forget()
    pipe = stages_of(datasets.two_defect_disk().isel(t=-1))
    f = [pipe.frame(0, placement(r)) for r in (1, 2, 3)]
    assert sum(b for _, b in pipe._kept.values()) <= 2.5 * size and len(pipe._kept) == 2
    assert pipe.frame(0, placement(3)).lines is f[2].lines
    assert pipe.frame(0, placement(1)).lines is not f[0].lines
    # a frame larger than the budget is not kept at all
    monkeypatch.setattr(base, "FRAMES_KEPT_BYTES", size // 2)
    hs.pipeline.forget()
    pipe = stages_of(datasets.two_defect_disk().isel(t=-1))
    g = pipe.frame(0, placement())
    assert not pipe._kept and pipe.frame(0, placement()).lines is not g.lines


def test_accessor_metrics_takes_defects_of_the_callers():
    ds = datasets.two_defect_disk().isel(t=-1)
    lines = ds.hyperseed.hyperstreamlines(spacing=0.04)
    none = hs.Defects(np.zeros((0, 2)), np.zeros(0))
    m = ds.hyperseed.metrics(lines, defects=none)  # (it was sent to the detector: TypeError)
    assert m["lines_in_cores"] == 0 and m == hs.placement_metrics(lines, ds, defects=none)
