import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.tracing import STOP_REASONS, Hyperstreamlines, TraceField, trace_arrays


def _field(ds):
    mask = ds["mask"].values if "mask" in ds else None
    return TraceField(ds["Q"].values, ds.x.values, ds.y.values, mask)


def _reversals(lines: Hyperstreamlines) -> int:
    count = 0
    for k in range(len(lines)):
        d = np.diff(lines.line(k)[:, :2], axis=0)
        count += int(np.sum(np.einsum("ij,ij->i", d[1:], d[:-1]) < 0))
    return count


def test_uniform_field_straight_parallel_lines():
    ds = datasets.uniform_field(0.3, n=65)
    f = _field(ds)
    seeds = np.array([(0.5, 0.5), (0.3, 0.6), (0.7, 0.2)])
    L = trace_arrays(f, seeds)
    n = np.array([np.cos(0.3), np.sin(0.3)])
    for k in range(len(L)):
        d = np.diff(L.line(k)[:, :2], axis=0)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        np.testing.assert_allclose(np.abs(d @ n), 1.0, atol=1e-12)
    assert set(L.reasons()) == {"boundary"}
    np.testing.assert_allclose(L.eigenvalues[:, 0], 1 / 3 + 2 * 0.6 / 3, atol=1e-12)


def test_follows_analytic_half_defect():
    ds = datasets.analytic_defects([(0.5, 0.5)], [0.5], n=201, l_n=0.02, phase=0.2)
    f = _field(ds)
    seeds = np.array([(0.8, 0.5), (0.5, 0.8), (0.3, 0.3), (0.7, 0.25)])
    L = trace_arrays(f, seeds, step=0.25, max_length=0.3)
    worst = 0.0
    for k in range(len(L)):
        p = L.line(k)[:, :2]
        d = np.diff(p, axis=0)
        t = d / np.linalg.norm(d, axis=1, keepdims=True)
        mid = 0.5 * (p[1:] + p[:-1])
        r = np.hypot(mid[:, 0] - 0.5, mid[:, 1] - 0.5)
        far = r > 0.1  # outside the core, where the analytic director holds
        theta = 0.5 * np.arctan2(mid[:, 1] - 0.5, mid[:, 0] - 0.5) + 0.2
        n = np.column_stack([np.cos(theta), np.sin(theta)])
        worst = max(worst, float(np.max(1 - np.abs(np.einsum("ij,ij->i", t, n))[far])))
    assert worst < 1e-3


@pytest.mark.parametrize("maker", ["uniform_disk", "two_defect_disk", "many_defect_square"])
@pytest.mark.parametrize("method", ["topological", "uniform", "evenly"])
def test_never_reverses_on_datasets(maker, method):
    ds = getattr(datasets, maker)().isel(t=-1)
    ls = 2 * ds.attrs["l_n"]
    L = ds.hyperseed.hyperstreamlines(spacing=ls, method=method)
    assert len(L) > 0
    assert _reversals(L) == 0


def test_stop_reasons_mask_and_defects():
    ds = datasets.two_defect_disk().isel(t=-1)
    L = ds.hyperseed.hyperstreamlines(spacing=0.05, method="uniform")
    d = ds.hyperseed.defects()
    ends = np.vstack([L.points[L.offsets[:-1], :2], L.points[L.offsets[1:] - 1, :2]])
    codes = np.concatenate([L.stop_start, L.stop_end])
    rim = np.linalg.norm(ends, axis=1)
    at_boundary = codes == STOP_REASONS.index("boundary")
    assert np.all(rim[at_boundary] > 0.45)
    near_defect = np.isin(codes, [STOP_REASONS.index("defect"), STOP_REASONS.index("degenerate")])
    assert near_defect.any()
    dist = np.min(np.linalg.norm(ends[near_defect][:, None] - d.positions[None], axis=-1), axis=1)
    assert np.all(dist < 3 * ds.attrs["l_n"])
    # no end stops at the defect core itself: they stop outside it
    assert np.all(dist > 0.5 * ds.attrs["l_n"])


def test_director_sign_of_field_changes_nothing():
    ds = datasets.analytic_defects([(0.3, 0.5), (0.7, 0.5)], [0.5, -0.5], n=96)
    Q = ds["Q"].values
    w, v = np.linalg.eigh(Q)
    a = hs.from_director(v[..., :, -1], 1.5 * w[..., -1], x=ds.x, y=ds.y, l_n=0.02)
    b = hs.from_director(-v[..., :, -1], 1.5 * w[..., -1], x=ds.x, y=ds.y, l_n=0.02)
    La = a.hyperseed.hyperstreamlines(spacing=0.05, method="uniform")
    Lb = b.hyperseed.hyperstreamlines(spacing=0.05, method="uniform")
    np.testing.assert_allclose(La.points, Lb.points, atol=1e-12)
    # reversing the start vector of a two-way seed gives the same line, reversed
    f = _field(a)
    s = np.array([(0.5, 0.8)])
    n0 = f.tensor(s)
    vec = np.linalg.eigh(n0)[1][0, :2, -1][None]
    L1 = trace_arrays(f, s, vec)
    L2 = trace_arrays(f, s, -vec)
    np.testing.assert_allclose(L1.line(0), L2.line(0)[::-1], atol=1e-12)


def test_circle_seeds_move_away_from_defect():
    ds = datasets.two_defect_disk().isel(t=-1)
    seeds = ds.hyperseed.seeds(0.04)
    L = ds.hyperseed.hyperstreamlines(seeds)
    circ = np.nonzero(seeds.kind == "circle")[0]
    for k in range(len(L)):
        s = L.seed[k]
        if s not in circ:
            continue
        centre = seeds.template.vertices[seeds.defect[s]]
        p = L.line(k)[:, :2]
        assert L.stop_start[k] == STOP_REASONS.index("seed")
        np.testing.assert_allclose(p[0], seeds.points[s])
        r = np.linalg.norm(p - centre, axis=1)
        assert r[1] > r[0] and r[-1] > 2 * r[0]


def _linear_field(n=33):
    x = np.linspace(0, 1, n)
    X, Y = np.meshgrid(x, x)
    Q = np.zeros((n, n, 3, 3))
    Q[..., 0, 0] = 0.2 + 0.1 * X
    Q[..., 1, 1] = -0.15 + 0.05 * Y
    Q[..., 0, 1] = Q[..., 1, 0] = 0.05 + 0.15 * Y - 0.1 * X
    Q[..., 2, 2] = -Q[..., 0, 0] - Q[..., 1, 1]
    return hs.from_arrays(Q, x=x, y=x)  # components linear: bilinear interpolation is exact


@pytest.mark.parametrize("integrator, order", [("rk4", 4), ("rk2", 2)])
def test_convergence_order(integrator, order):
    f = _field(_linear_field())
    seed = np.array([(0.2, 0.3)])
    ends = []
    for k, step in enumerate([1.0, 0.5, 0.25, 0.125]):
        n_steps = 12 * 2**k
        L = trace_arrays(
            f,
            seed,
            np.array([(1.0, 0.0)]),
            np.array([1]),
            step=step,
            max_length=10.0,
            max_steps=n_steps,
            integrator=integrator,
        )
        ends.append(L.line(0)[-1, :2])
    e = [np.linalg.norm(ends[i] - ends[-1]) for i in range(3)]
    ratio = e[0] / e[1]
    assert 2**order * 0.7 < ratio < 2**order * 1.4


def test_loop_closes_and_stops():
    n = 101
    x = np.linspace(-1, 1, n)
    X, Y = np.meshgrid(x, x)
    theta = np.arctan2(Y, X) + np.pi / 2  # concentric circles
    ds = hs.from_director(np.stack([np.cos(theta), np.sin(theta)], -1), 0.6, x=x, y=x)
    L = trace_arrays(_field(ds), np.array([(0.5, 0.0)]), step=0.25, max_length=5.0)
    assert L.stop_end[0] == STOP_REASONS.index("closed")
    p = L.line(0)[:, :2]
    np.testing.assert_allclose(p[0], p[-1])
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 0.5, atol=2e-3)
    assert _reversals(L) == 0  # the closing segment joins the seed going forwards
    for seed in [(0.3, 0.0), (0.0, 0.7), (-0.41, 0.2)]:  # wherever the last step falls
        L = trace_arrays(_field(ds), np.array([seed]), step=0.5, max_length=5.0)
        assert L.stop_end[0] == STOP_REASONS.index("closed") and _reversals(L) == 0


def test_max_angle_stop():
    ds = datasets.analytic_defects([(0.5, 0.5)], [0.5], n=65, core="none")
    L = trace_arrays(_field(ds), np.array([(0.52, 0.52)]), step=1.0, max_angle=2.0, cl_stop=0.0)
    assert STOP_REASONS.index("angle") in np.concatenate([L.stop_start, L.stop_end])


def test_result_layout_and_pyvista():
    ds = datasets.two_defect_disk().isel(t=-1)
    L = ds.hyperseed.hyperstreamlines(spacing=0.05)
    P = L.n_points
    assert L.points.shape == (P, 3) and L.offsets[-1] == P and L.offsets[0] == 0
    for a in (L.eigenvalues, L.n, L.m, L.l):
        assert a.shape == (P, 3) and np.all(np.isfinite(a))
    assert np.all(np.diff(L.eigenvalues, axis=1) <= 1e-12)
    np.testing.assert_allclose(np.cross(L.n, L.m), L.l, atol=1e-12)
    # n follows the direction of travel
    d = np.diff(L.line(0), axis=0)
    assert np.all(np.einsum("ij,ij->i", d, L.n[L.offsets[0] : L.offsets[1] - 1]) > 0)
    pv = pytest.importorskip("pyvista")
    from hyperseed_nb.render import to_pyvista

    poly = to_pyvista(L)
    assert isinstance(poly, pv.PolyData) and poly.n_lines == len(L)
    assert poly.point_data["eigenvalues"].shape == (P, 3)


def test_bad_inputs_and_outside_seeds():
    ds = datasets.uniform_field(0.0, n=33)
    with pytest.raises(hs.ParameterError, match="step"):
        ds.hyperseed.hyperstreamlines(np.array([(0.5, 0.5)]), step=0.0)
    with pytest.raises(hs.ParameterError, match="max_length"):
        ds.hyperseed.hyperstreamlines(np.array([(0.5, 0.5)]), max_length=-1.0)
    seeds = np.array([(0.5, 0.5), (1.5, 0.5), (0.2, -3.0)])
    with pytest.warns(hs.HyperseedWarning, match=r"2 of 3 seeds .*\[1, 2\]"):
        L = ds.hyperseed.hyperstreamlines(seeds)
    assert len(L) == 1 and L.seed.tolist() == [0]
    with pytest.raises(hs.ParameterError, match="outside the domain"):
        ds.hyperseed.hyperstreamlines(seeds, on_outside="raise")
    default = ds.hyperseed.hyperstreamlines()  # no seeds: placed at the default l_s = 2 l_n
    assert default.settings.spacing == pytest.approx(2 * ds.attrs["l_n"])
    with pytest.raises(hs.ParameterError, match="integrator"):
        ds.hyperseed.hyperstreamlines(seeds[:1], integrator="euler")


def test_evenly_spacing_respected():
    ds = datasets.two_defect_disk().isel(t=-1)
    ls = 0.05
    L = ds.hyperseed.hyperstreamlines(spacing=ls, method="evenly")
    assert len(L) > 20
    lines = [L.line(k)[:, :2] for k in range(len(L))]
    allp = np.vstack(lines)
    owner = np.repeat(np.arange(len(L)), np.diff(L.offsets))
    from scipy.spatial import cKDTree

    tree = cKDTree(allp)
    pairs = tree.query_pairs(0.3 * ls, output_type="ndarray")
    assert np.all(owner[pairs[:, 0]] == owner[pairs[:, 1]])  # only neighbours on the same line


def test_time_series():
    ds = datasets.two_defect_disk()
    out = ds.hyperseed.hyperstreamlines(spacing=0.05)
    assert isinstance(out, list) and len(out) == ds.sizes["t"]
    assert [o.time for o in out] == list(ds["t"].values)


@settings(max_examples=8, deadline=None)
@given(alpha=st.floats(0.0, 2 * np.pi))
def test_property_rotating_field_and_seed_rotates_the_line(alpha):
    # a +1/2 defect at the centre, rotated by alpha (director phase + alpha/2), and the seed
    # rotated with it: the traced line rotates too (up to grid interpolation)
    a = datasets.analytic_defects([(0.5, 0.5)], [0.5], n=129, l_n=0.02, phase=0.1)
    b = datasets.analytic_defects([(0.5, 0.5)], [0.5], n=129, l_n=0.02, phase=0.1 + alpha / 2)
    R = np.array([[np.cos(alpha), -np.sin(alpha)], [np.sin(alpha), np.cos(alpha)]])
    seed = np.array([[0.5 + 0.18, 0.5 + 0.05]])
    seed_b = (seed - 0.5) @ R.T + 0.5
    La = trace_arrays(_field(a), seed, max_length=0.15)
    Lb = trace_arrays(_field(b), seed_b, max_length=0.15)
    pa = (La.line(0)[:, :2] - 0.5) @ R.T + 0.5
    pb = Lb.line(0)[:, :2]
    d = np.min(np.linalg.norm(pa[:, None] - pb[None], axis=-1), axis=1)
    assert np.max(d) < 3e-3
    assert _reversals(La) == 0 and _reversals(Lb) == 0


def test_defects_detected_once_and_evenly_stops_at_cores(monkeypatch):
    import hyperseed_nb.pipeline.planar as pmod

    hs.pipeline.forget()  # (no field's stages kept from an earlier test)
    calls = []
    real = pmod.find_defects
    monkeypatch.setattr(pmod, "find_defects", lambda *a, **kw: calls.append(1) or real(*a, **kw))
    ds = datasets.two_defect_disk().isel(t=-1)
    ds.hyperseed.hyperstreamlines(spacing=0.04)
    assert len(calls) == 1  # seeding and the core stops share one detection
    L = ds.hyperseed.hyperstreamlines(spacing=0.04, method="evenly")
    assert "defect" in L.reasons()


@pytest.mark.parametrize(
    "options, match",
    [
        (dict(max_length=1e5), "diagonals"),
        (dict(step=1e-9), "step must be between"),
        (dict(step=5.0), "step must be between"),
        (dict(cl_stop=1.0), "cl_stop must be below 1"),
        (dict(cl_stop=float("nan")), "cl_stop"),
        (dict(max_angle=float("nan")), "max_angle"),
        (dict(max_angle=-3.0), "max_angle"),
    ],
)
def test_trace_settings_refuse_absurd_values_before_allocating(options, match):
    ds = datasets.two_defect_disk().isel(t=-1)
    with pytest.raises(hs.ParameterError, match=match):
        ds.hyperseed.hyperstreamlines(spacing=0.04, **options)


def test_many_seeds_are_traced_in_bounded_chunks(monkeypatch):
    import hyperseed_nb.tracing.tracer as tr

    ds = datasets.two_defect_disk().isel(t=-1)
    f = _field(ds)
    seeds = ds.hyperseed.seeds(0.04, method="uniform").points
    whole = trace_arrays(f, seeds)
    monkeypatch.setattr(tr, "BUFFER_BYTES", 32 * 400 * 7)  # a handful of seeds per chunk
    chunked = trace_arrays(f, seeds)
    np.testing.assert_array_equal(whole.points, chunked.points)
    np.testing.assert_array_equal(whole.seed, chunked.seed)
    np.testing.assert_array_equal(whole.stop_end, chunked.stop_end)


def test_mistyped_keywords_name_the_valid_one():
    ds = datasets.two_defect_disk().isel(t=-1)
    with pytest.raises(TypeError, match="max_length"):
        ds.hyperseed.hyperstreamlines(spacing=0.1, max_lenght=0.01)
    seeds = ds.hyperseed.seeds(0.04)
    with pytest.raises(TypeError, match="vertex_radius"):
        ds.hyperseed.hyperstreamlines(seeds, vertex_radius=0.05)


@pytest.mark.slow
def test_parallel_kernels_from_threads_under_workqueue():
    """numba's workqueue layer aborts the process (SIGABRT) on concurrent parallel
    regions; the kernels then serialise, so four threads tracing at once are safe."""
    import os
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent("""
        import threading, numba
        from hyperseed_nb import datasets
        ds = datasets.two_defect_disk().isel(t=-1)
        errors = []
        def run():
            try:
                for _ in range(3):
                    ds.hyperseed.hyperstreamlines(spacing=0.04)
            except Exception as e:
                errors.append(e)
        threads = [threading.Thread(target=run) for _ in range(4)]
        [t.start() for t in threads]
        [t.join() for t in threads]
        assert not errors, errors
        print(numba.threading_layer())
    """)
    env = {**os.environ, "NUMBA_THREADING_LAYER": "workqueue"}
    r = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "workqueue"


def _one_line_reference(field, seeds, starts, dirs, cfg, cores):
    """Each trace on its own through the one-line kernel (no lanes), joined as the
    batch joins them: reversed backward trace without its seed, then forward."""
    from hyperseed_nb.tracing.kernels import CLOSED, SEED, _trace_one
    from hyperseed_nb.tracing.samples import HC_SIZE

    buf = int(cfg[1]) + 2
    head, si = np.full(1, -1, np.int64), np.zeros((1, 3), np.int64)
    sf, cnt, hc = np.zeros((1, 3)), np.zeros(1, np.int64), np.zeros(HC_SIZE)
    lines, ends = [], []
    for (px, py), (vx, vy), d in zip(seeds, starts, dirs):
        fwd, bwd = np.empty((buf, 2)), np.empty((buf, 2))
        args = (field.q, field.inside, field.geom, cfg, cores, head, si, sf, cnt, hc, px, py)
        nf, rf = _trace_one(*args, vx, vy, fwd)
        if d == 0 and rf != CLOSED:
            nb, rb = _trace_one(*args, -vx, -vy, bwd)
        else:
            nb, rb = 1, SEED if d != 0 else CLOSED
        if nf + nb - 1 >= 2:
            lines.append(np.vstack([bwd[1:nb][::-1], fwd[:nf]]))
            ends.append((rb, rf))
    return lines, np.array(ends)


@pytest.mark.parametrize("integrator", ["rk2", "rk4"])
def test_lanes_trace_exactly_as_one_line_at_a_time(integrator):
    """The batch kernel advances several lines per thread, stage by stage, and hands a
    lane the next trace when its line ends; every line must be the one the one-line
    tracer draws, to the bit, whatever ends its neighbours (cores, edges, angles,
    degenerate spots, out-of-plane parts, closed loops, one-way seeds)."""
    n = 97
    x = np.linspace(-1, 1, n)
    X, Y = np.meshgrid(x, x)
    theta = np.arctan2(Y, X) + np.pi / 2 + 0.4 * np.exp(-((X - 0.5) ** 2 + Y**2) / 0.05)
    S = 0.6 * np.tanh(np.hypot(X + 0.4, Y - 0.4) / 0.08)  # a low-order spot
    ds = hs.from_director(np.stack([np.cos(theta), np.sin(theta)], -1), S, x=x, y=x)
    Q = ds["Q"].values.copy()
    tilt = 0.08 * np.where(X > 0.6, 1.0, 0.0)  # out-of-plane parts on a strip
    Q[..., 0, 2] = Q[..., 2, 0] = tilt
    field = TraceField(Q, x, x)
    rng = np.random.default_rng(3)
    seeds = rng.uniform(-0.95, 0.95, size=(157, 2))
    cores = np.array([[0.0, 0.0, 0.08], [-0.6, -0.6, 0.1]])
    dirs = (rng.uniform(size=len(seeds)) < 0.2).astype(np.int64)
    starts = field.major(seeds)
    settings = hs.TraceSettings(step=0.7, max_length=4.0, integrator=integrator, max_angle=30)
    L = trace_arrays(field, seeds, starts, dirs, settings=settings, cores=cores)
    cfg = settings.kernel_config(field.h, field.diagonal, field.cl_bulk)
    ref, ends = _one_line_reference(field, seeds, starts, dirs, cfg, cores)
    assert len(L) == len(ref) > 100
    for k, line in enumerate(ref):
        np.testing.assert_array_equal(L.line(k)[:, :2], line)
    np.testing.assert_array_equal(np.column_stack([L.stop_start, L.stop_end]), ends)
    reasons = {STOP_REASONS[r] for r in ends.ravel()}
    assert {"closed", "defect", "boundary", "seed"} <= reasons, reasons


def test_major_at_one_point_is_major():
    """The fill's one-seed start direction is exactly the batch's (a different path:
    one compiled call instead of the sampled tensor through eigh3)."""
    ds = datasets.many_defect_square().isel(t=-1)
    field = _field(ds)
    pts = np.random.default_rng(5).uniform(ds.x.values[0], ds.x.values[-1], size=(2000, 2))
    np.testing.assert_array_equal(np.array([field.major_at(p) for p in pts]), field.major(pts))


def test_reused_work_array_leaves_no_trace_between_calls():
    """The trace buffer is kept between calls (page faults cost a fifth of a call): a
    long trace, then a short one, must give exactly what a fresh buffer gives, and a
    second thread asking while it is held must get its own."""
    import threading

    from hyperseed_nb import _numba

    ds = datasets.analytic_defects([(0.4, 0.5), (0.6, 0.5)], [0.5, -0.5], n=96, l_n=0.02)
    f = _field(ds)
    rng = np.random.default_rng(4)
    many, few = rng.uniform(0.05, 0.95, (300, 2)), rng.uniform(0.05, 0.95, (7, 2))
    trace_arrays(f, many, max_length=2.0)  # fills the kept array with long lines
    reused = trace_arrays(f, few, max_length=0.3)
    _numba._SCRATCH[0] = None
    fresh = trace_arrays(f, few, max_length=0.3)
    np.testing.assert_array_equal(reused.points, fresh.points)
    np.testing.assert_array_equal(reused.offsets, fresh.offsets)
    # held by one caller: another gets a distinct array, and the kept one survives
    got = {}
    with _numba.scratch((4, 5)) as a:
        t = threading.Thread(target=lambda: got.update(b=_numba.scratch((4, 5)).__enter__()))
        t.start()
        t.join()
        assert not np.shares_memory(a, got["b"])
    with _numba.scratch((2, 3)) as c:
        assert np.shares_memory(a, c)  # the kept array, reused
    with _numba.scratch((_numba.SCRATCH_KEEP // 8 + 1,)) as big:
        assert not np.shares_memory(big, _numba._SCRATCH[0])  # too large to keep


def test_result_blocks_are_reused_only_once_every_view_is_gone(monkeypatch):
    """Large result arrays come from a pool (fresh pages cost a third of a 1 M-point
    call): a block is handed out again only when nothing made from it is alive, never
    one much larger than asked for, the pool never keeps more than POOL_KEEP bytes, and
    a result from pooled blocks is an ordinary array (writable, C-ordered, picklable)
    whose lines equal a fresh trace's."""
    import gc
    import pickle

    from hyperseed_nb import _numba

    gc.collect()
    _numba.release_pool()
    n = 2 * _numba.POOL_MIN // 8 // 3  # (n, 3) float64: twice the pool's minimum
    a = _numba.pooled((n, 3))
    assert a.shape == (n, 3) and a.dtype == np.float64 and a.flags.c_contiguous
    assert a.flags.writeable
    a[:] = 1.0
    view = a[5:9]
    addr = a.ctypes.data
    del a
    b = _numba.pooled((n, 3))
    assert b.ctypes.data != addr  # a view was alive: the block was not free
    del view
    half = _numba.pooled((6 * n // 10, 3))
    assert half.ctypes.data != addr  # a block of 1.67x the request is not handed out
    c = _numba.pooled((n - 7, 3))
    assert c.ctypes.data == addr  # the freed block, reused
    assert not isinstance(_numba.pooled((2, 3)).base, _numba._Owner)  # small: malloc
    # the cap holds as blocks die, before any later call
    monkeypatch.setattr(_numba, "POOL_KEEP", 2 * 3 * n * 8)
    many = [_numba.pooled((n, 3)) for _ in range(5)]
    del many, b, c, half
    assert 0 < _numba._POOL_BYTES[0] <= _numba.POOL_KEEP
    assert _numba._POOL_BYTES[0] == sum(x.nbytes for x in _numba._POOL)
    assert _numba.release_pool() > 0 and not _numba._POOL
    monkeypatch.undo()
    # lines traced into reused blocks: the same numbers, and they survive a pickle
    ds = datasets.analytic_defects([(0.4, 0.5), (0.6, 0.5)], [0.5, -0.5], n=200, l_n=0.01)
    f = _field(ds)
    seeds = np.random.default_rng(5).uniform(0.05, 0.95, (400, 2))
    first = trace_arrays(f, seeds, max_length=2.0)
    assert isinstance(first.n.base, _numba._Owner)
    ref = {k: getattr(first, k).copy() for k in ("points", "eigenvalues", "n", "m", "l")}
    del first
    again = trace_arrays(f, seeds, max_length=2.0)
    assert isinstance(again.n.base, _numba._Owner) and _numba._POOL_BYTES[0] == 0
    for k, v in ref.items():
        np.testing.assert_array_equal(getattr(again, k), v)
    back = pickle.loads(pickle.dumps(again))
    np.testing.assert_array_equal(back.m, ref["m"])


def test_blocked_frames_equal_one_point_at_a_time():
    """The eigen-data along lines are solved a block of points at a time (in-plane closed
    form and general solver side by side, chosen per point); every number must be what
    one point at a time through the scalar solvers gives, signs included: n along the
    travel, m continuous. Lines of 1, 2, 63-65 and 200 points, tensors in and out of the
    plane."""
    from hyperseed_nb.field.eigen import _eig3_fast
    from hyperseed_nb.tracing import kernels, tracer

    def one_point(xx, xy, yy, xz, yz):
        if xz != 0.0 or yz != 0.0:
            return _eig3_fast(xx, xy, xz, yy, yz, -xx - yy)
        return kernels._inplane_sorted(xx, xy, yy)

    ds = datasets.analytic_defects([(0.4, 0.5), (0.6, 0.5)], [0.5, -0.5], n=64, l_n=0.03)
    Q = ds["Q"].values.copy()
    X = np.meshgrid(ds.x.values, ds.y.values)[0]
    Q[..., 1, 2] = Q[..., 2, 1] = np.where(X > 0.55, 0.05, 0.0)  # a tilted half
    field = TraceField(Q, ds.x.values, ds.y.values)
    rng = np.random.default_rng(6)
    sizes = [1, 2, 63, 64, 65, 200, 129]
    walk = [
        np.cumsum(rng.normal(0, 0.01, (s, 2)), axis=0) + rng.uniform(0.2, 0.8, 2) for s in sizes
    ]
    pts = np.clip(np.vstack(walk), 0.01, 0.99)
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    lam, n, m, l = tracer.frames(field, pts, offsets)
    g = field.geom
    for li in range(len(sizes)):
        a, b = offsets[li], offsets[li + 1]
        pm = np.zeros(3)
        for k in range(a, b):
            c = kernels._bilinear(field.q, pts[k, 0], pts[k, 1], g[0], g[1], g[4], g[5])
            e = np.array(one_point(*c))
            t = pts[min(k + 1, b - 1)] - pts[max(k - 1, a) if k + 1 == b else k]
            t = e[3:5] if b - a == 1 else t
            nn = -e[3:6] if e[3:5] @ t < 0 else e[3:6]
            mm = -e[6:9] if k > a and e[6:9] @ pm < 0 else e[6:9]
            pm = mm
            np.testing.assert_array_equal(lam[k], e[:3] + 1.0 / 3.0)
            np.testing.assert_array_equal(n[k], nn)
            np.testing.assert_array_equal(m[k], mm)
            np.testing.assert_array_equal(l[k], np.cross(nn, mm))
    assert np.any(n[:, 2] != 0) and np.any(n[:, 2] == 0)  # both solvers took part
    # and an independent solver agrees (both paths share the scalar closed forms)
    from hyperseed_nb.field.eigen import eigh3

    ref, vec = eigh3(field.tensor(pts), backend="numpy")
    np.testing.assert_allclose(lam, ref + 1.0 / 3.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", n, vec[:, 0])), 1.0, atol=1e-9)


def test_in_plane_field_stored_as_three_components_traces_the_same():
    """A field with xz = yz = 0 everywhere is stored as three components a node (the
    kernels read less memory); the lines, eigen-data and sampled tensors must be exactly
    those of the five-component layout, and one out-of-plane node anywhere keeps five."""
    ds = datasets.analytic_defects([(0.4, 0.5), (0.6, 0.5)], [0.5, -0.5], n=80, l_n=0.02)
    f3 = _field(ds)
    assert f3.q.shape == (80, 80, 3)
    f5 = _field(ds)
    f5.q = np.ascontiguousarray(np.concatenate([f3.q, np.zeros((80, 80, 2))], -1))
    seeds = np.random.default_rng(6).uniform(0.05, 0.95, (200, 2))
    cores = np.array([[0.4, 0.5, 0.03]])
    for integrator in ("rk2", "rk4"):
        a = trace_arrays(f3, seeds, integrator=integrator, cores=cores)
        b = trace_arrays(f5, seeds, integrator=integrator, cores=cores)
        assert len(a) > 150
        for name in ("points", "offsets", "eigenvalues", "n", "m", "l", "stop_end"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(f3.tensor(seeds), f5.tensor(seeds))
    np.testing.assert_array_equal(f3.in_plane_part(), f5.in_plane_part())
    assert all(np.array_equal(f3.major_at(p), f5.major_at(p)) for p in seeds[:40])
    Q = ds["Q"].values.copy()
    Q[3, 7, 0, 2] = Q[3, 7, 2, 0] = 1e-3
    assert TraceField(Q, ds.x.values, ds.y.values).q.shape == (80, 80, 5)


def test_field_with_every_node_inside_skips_the_mask_and_traces_the_same():
    """With every node inside, the kernels test the rectangle only (an empty mask); the
    lines must be those the full all-True mask gives, and a masked field keeps its mask."""
    ds = datasets.analytic_defects([(0.4, 0.5), (0.6, 0.5)], [0.5, -0.5], n=80, l_n=0.02)
    f = _field(ds)
    assert f.trace_mask.size == 0 and f.inside.all()
    full = _field(ds)
    full.trace_mask = full.inside
    seeds = np.random.default_rng(7).uniform(0.0, 1.0, (200, 2))  # some on the edges
    a, b = trace_arrays(f, seeds, max_length=3.0), trace_arrays(full, seeds, max_length=3.0)
    assert "boundary" in set(a.reasons())
    for name in ("points", "offsets", "stop_start", "stop_end"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    mask = np.ones((80, 80), bool)
    mask[30:50, 30:50] = False
    g = TraceField(ds["Q"].values, ds.x.values, ds.y.values, mask)
    assert g.trace_mask is g.inside and not g.inside[40, 40]
    c = trace_arrays(g, seeds)
    assert len(c) > 150
    assert not np.any((np.abs(c.points[:, 0] - 0.5) < 0.1) & (np.abs(c.points[:, 1] - 0.5) < 0.1))


def test_seeds_are_traced_in_an_order_that_keeps_near_seeds_together():
    """The batch takes seeds in Z-order (lanes side by side read the same cells); the
    order is a permutation whose neighbours are near, whatever the seeds (outside the
    rectangle, NaN), and the lines come back in the caller's order."""
    from hyperseed_nb.tracing.tracer import locality_order

    lo, span = np.array([0.0, 0.0]), np.array([2.0, 1.0])
    p = np.random.default_rng(8).uniform([0, 0], [2, 1], (5000, 2))
    o = locality_order(p, lo, span)
    np.testing.assert_array_equal(np.sort(o), np.arange(5000))
    step = np.linalg.norm(np.diff(p[o], axis=0), axis=1)
    assert np.median(step) < 0.1 * np.median(np.linalg.norm(np.diff(p, axis=0), axis=1))
    odd = np.array([[np.nan, 0.5], [-3.0, 9.0], [1.0, 0.5]])
    np.testing.assert_array_equal(np.sort(locality_order(odd, lo, span)), [0, 1, 2])
    p3 = np.random.default_rng(8).uniform(0, 1, (4000, 3))
    o3 = locality_order(p3, np.zeros(3), np.ones(3))
    np.testing.assert_array_equal(np.sort(o3), np.arange(4000))
    step3 = np.linalg.norm(np.diff(p3[o3], axis=0), axis=1)
    assert np.median(step3) < 0.25 * np.median(np.linalg.norm(np.diff(p3, axis=0), axis=1))
    ds = datasets.analytic_defects([(0.4, 0.5), (0.6, 0.5)], [0.5, -0.5], n=64, l_n=0.02)
    f = _field(ds)
    seeds = np.random.default_rng(9).uniform(0.05, 0.95, (100, 2))
    L = trace_arrays(f, seeds, max_length=0.2)
    np.testing.assert_array_equal(L.seed, np.arange(100))
    for k in (0, 37, 99):
        assert np.min(np.linalg.norm(L.line(k)[:, :2] - seeds[k], axis=1)) < 1e-12


def test_kept_rows_are_the_masked_rows_line_by_line():
    """The parallel gather behind ``simplified`` and the tubes gives exactly a[keep]."""
    ds = datasets.analytic_defects([(0.4, 0.5), (0.6, 0.5)], [0.5, -0.5], n=64, l_n=0.02)
    L = trace_arrays(_field(ds), np.random.default_rng(10).uniform(0.1, 0.9, (40, 2)))
    keep = np.random.default_rng(11).uniform(size=L.n_points) < 0.2
    counts = np.add.reduceat(keep.astype(np.int64), L.offsets[:-1])
    offsets, (p, n) = L._kept_rows(keep, counts, [L.points, L.n])
    np.testing.assert_array_equal(p, L.points[keep])
    np.testing.assert_array_equal(n, L.n[keep])
    np.testing.assert_array_equal(np.diff(offsets), counts)
    S = L.simplified(tolerance=1e-3)
    assert S.n_points < L.n_points and len(S) == len(L)
