"""3-D disclination lines: detection, connection and classification against exact lines."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.topology import DisclinationLines

ANALYTIC = {
    "wedge+": lambda **k: datasets.wedge_line(charge=0.5, **k),
    "wedge-": lambda **k: datasets.wedge_line(charge=-0.5, **k),
    "twist": datasets.twist_line,
    "pair": datasets.wedge_pair,
    "twist loop": datasets.twist_loop,
    "tilted loop": lambda **k: datasets.disclination_loop(tilt=60, **k),
}


def _dense(lines: DisclinationLines, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step`` along the polylines (closing segments included), with beta."""
    pts, beta = [], []
    for k in range(len(lines)):
        p = lines.line(k)
        b = lines.beta[lines.offsets[k] : lines.offsets[k + 1]]
        if lines.closed[k]:
            p, b = np.vstack([p, p[:1]]), np.append(b, b[0])
        for a in range(len(p) - 1):
            m = max(1, int(np.ceil(np.linalg.norm(p[a + 1] - p[a]) / step)))
            s = np.arange(m)[:, None] / m
            pts.append(p[a] + s * (p[a + 1] - p[a]))
            beta.append(np.full(m, b[a]))
        pts.append(p[-1:])
        beta.append(b[-1:])
    return np.vstack(pts), np.concatenate(beta)


def _score(found: DisclinationLines, truth: DisclinationLines, h: float):
    pt, bt = _dense(truth, h / 4)
    pf, bf = _dense(found, h / 4)
    d_true, _ = cKDTree(pf).query(pt)
    d_found, j = cKDTree(pt).query(pf)
    return np.mean(d_true < 2 * h), np.mean(d_found < 2 * h), np.mean(np.abs(bf - bt[j]))


@pytest.mark.parametrize("name", list(ANALYTIC))
@pytest.mark.parametrize("noise", [0.0, 0.03])
def test_analytic_lines_found_and_classified(name, noise):
    ds = ANALYTIC[name](noise=noise, rng=7)
    truth = datasets.true_lines(ds)
    found = ds.hyperseed.defects()
    h = ds.hyperseed.context.h
    assert len(found) == len(truth)
    assert sorted(found.kind) == sorted(truth.kind)
    np.testing.assert_array_equal(np.sort(found.closed), np.sort(truth.closed))
    recall, precision, beta_err = _score(found, truth, h)
    assert recall >= 0.95 and precision >= 0.95
    assert beta_err < (15.0 if noise == 0 else 20.0)
    # the lengths match the exact ones (noise adds sub-cell wiggles, which add length)
    rtol = 0.05 if noise == 0 else 0.25
    np.testing.assert_allclose(
        np.sort(found.lengths), np.sort(truth.lengths), atol=2 * h, rtol=rtol
    )


def test_wedge_and_twist_angles_are_exact_without_noise():
    assert datasets.wedge_line(charge=0.5).hyperseed.defects().mean_beta == pytest.approx(
        [0], abs=1
    )
    assert datasets.wedge_line(charge=-0.5).hyperseed.defects().mean_beta == pytest.approx(
        [180], abs=1
    )
    tw = datasets.twist_line().hyperseed.defects()
    assert tw.mean_beta == pytest.approx([90], abs=1)
    # omega of the twist line is along x (the axis the director turns about), normal to T
    assert np.abs(tw.omega[:, 0]).min() > 0.99 and np.abs(tw.tangent[:, 2]).min() > 0.99


def test_tilted_loop_beta_varies_along_the_loop():
    ds = datasets.disclination_loop(tilt=60)
    found = ds.hyperseed.defects()
    truth = datasets.true_lines(ds)
    # the exact beta runs between 90 - 60 and 90 + 60 degrees
    assert truth.beta.min() == pytest.approx(30, abs=1) and truth.beta.max() == pytest.approx(
        150, abs=1
    )
    assert found.beta.min() < 40 and found.beta.max() > 140
    _, j = cKDTree(truth.points).query(found.points)
    assert np.abs(found.beta - truth.beta[j]).max() < 10


def test_beta_is_invariant_under_n_to_minus_n_and_rotation():
    ds = datasets.disclination_loop(tilt=45)
    base = ds.hyperseed.defects()
    flipped = ds.copy()
    flipped["Q"] = ds["Q"] * 1.0  # Q is quadratic in n: n -> -n leaves it as it is
    assert np.allclose(flipped.hyperseed.defects().beta, base.beta)
    # rotating the whole field by 90 degrees about z (grid and tensor) keeps every beta
    q = np.asarray(ds["Q"].values)
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    qr = np.rot90(q, k=1, axes=(2, 1))  # (z, y, x): x' = -y, y' = x
    qr = np.einsum("ab,...bc,dc->...ad", R, qr, R)
    rot = hs.from_arrays(qr, x=ds.x.values, y=ds.y.values, z=ds.z.values, l_n=ds.attrs["l_n"])
    got = rot.hyperseed.defects()
    assert len(got) == 1 and got.kind[0] == "loop"
    assert got.mean_beta == pytest.approx(base.mean_beta, abs=3)
    assert got.lengths == pytest.approx(base.lengths, rel=0.03)


def test_periodic_box_lines_are_spanning_and_closed():
    # a +1/2, -1/2 pair along z in a box periodic in every direction: both wrap through z
    ds = datasets.wedge_pair(separation=0.4, n=32)
    per = ds.assign_attrs(periodic=1)
    x = ds.x.values
    per = per.assign_coords(x=x, y=x, z=x)
    lines = per.hyperseed.defects()
    assert sorted(lines.kind) == ["spanning", "spanning"] and lines.closed.all()
    # unwrapped through the wrap, each spans one box length
    period = x.size * (x[1] - x[0])
    np.testing.assert_allclose(lines.lengths, period, rtol=0.02)


def test_linking_numbers_of_two_linked_loops():
    s = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    a = np.stack([np.cos(s), np.sin(s), 0 * s], -1)
    b = np.stack([1 + np.cos(s), 0 * s, np.sin(s)], -1)  # through the first loop's disk
    c = np.stack([5 + np.cos(s), np.sin(s), 0 * s], -1)  # far away
    pts = np.vstack([a, b, c])
    z = np.zeros_like(pts)
    lines = DisclinationLines(
        pts,
        [0, 64, 128, 192],
        [True] * 3,
        ["loop"] * 3,
        z + [0, 0, 1],
        z + [0, 0, 1],
        0 * s.repeat(3),
    )
    L = lines.linking_numbers()
    assert abs(L[0, 1]) == 1 and L[0, 2] == 0 and L[1, 2] == 0 and L[0, 0] == 0


def test_lines_touching_the_mask_end_open():
    ds = datasets.wedge_line(n=32)
    inside = np.ones((32, 32, 32), bool)
    x = ds.x.values
    X = x[None, None, :]
    Y = x[None, :, None]
    inside[14:18] &= ~(np.hypot(X - 0.52, Y - 0.49) < 0.12)  # an object on the line
    masked = ds.assign(mask=(("z", "y", "x"), inside))
    lines = masked.hyperseed.defects()
    assert len(lines) == 2 and set(lines.kind) == {"open"}
    assert (lines.lengths < 0.6).all()


def test_results_convert_and_repr():
    lines = datasets.twist_loop(n=32).hyperseed.defects()
    x = lines.to_xarray()
    assert x.sizes["point"] == lines.points.shape[0] and x.sizes["line"] == 1
    assert x["kind"].values.tolist() == ["loop"]
    assert "1 loop" in repr(lines) and len(repr(lines)) < 120


def test_3d_field_conventions_and_errors():
    ds = datasets.twist_line(n=16)
    q = ds["Q"].values
    one = hs.from_arrays(q[:1], x=ds.x.values, y=ds.y.values, z=ds.z.values[:1])
    assert one["Q"].dims == ("y", "x", "i", "j") and "z_slice" in one.attrs  # nz = 1 is 2-D
    zz = ds.z.values.copy()
    zz[3] += 0.01
    with pytest.raises(hs.FieldError, match="uniformly spaced"):
        hs.from_arrays(q, x=ds.x.values, y=ds.y.values, z=zz)
    with pytest.raises(hs.FieldError, match="mask must have"):
        hs.from_arrays(q, x=ds.x.values, y=ds.y.values, z=ds.z.values, mask=np.ones((16, 16), bool))
    assert "rings" in repr(ds.hyperseed.template())  # one call, the dimension's template
    with pytest.raises(hs.ParameterError, match="include_boundary applies to 2-D"):
        ds.hyperseed.template(include_boundary=True)
    with pytest.raises(TypeError, match="min_loop"):
        ds.hyperseed.defects(min_lop=3)
    with pytest.raises(hs.ParameterError, match="smooth"):
        ds.hyperseed.defects(smooth=4)
    assert ds.hyperseed.context.ndim == 3 and ds.hyperseed.context.shape == (16, 16, 16)


def test_slices_feed_the_2d_pipeline():
    ds = datasets.wedge_pair(n=32)
    mid = ds.hyperseed.slice(z=0.5)
    assert mid["Q"].dims == ("y", "x", "i", "j") and mid.attrs["plane"].startswith("z=")
    d = mid.hyperseed.defects()
    assert sorted(d.charges.tolist()) == [-0.5, 0.5]
    # an x-plane through the +1/2 line's side: the plane's axes are (y, z), no point defect
    side = ds.hyperseed.slice(x=0.1)
    assert side.attrs["plane_axes"] == "yz" and len(side.hyperseed.defects()) == 0
    with pytest.raises(hs.ParameterError, match="exactly one"):
        ds.hyperseed.slice(x=0.1, z=0.2)
    with pytest.raises(hs.ParameterError, match="outside"):
        ds.hyperseed.slice(y=3.0)


@pytest.mark.parametrize("ext", [".nc", ".vti", ".zarr"])
def test_readers_keep_the_3d_lattice_and_its_lines(tmp_path, ext):
    if ext == ".nc":
        pytest.importorskip("netCDF4")
    if ext == ".vti":
        pytest.importorskip("pyvista")
    if ext == ".zarr":
        pytest.importorskip("zarr")
    ds = datasets.disclination_loop(tilt=30, n=24)
    inside = np.ones((24, 24, 24), bool)
    inside[:, :3, :3] = False  # a corner object: the mask is (z, y, x)
    ds = ds.assign(mask=(("z", "y", "x"), inside))
    paths = hs.write_field(ds, tmp_path / f"loop{ext}")
    back = hs.open(paths[0])
    assert back["Q"].dims == ("z", "y", "x", "i", "j")
    np.testing.assert_array_equal(back["mask"].values, inside)
    a, b = ds.hyperseed.defects(), back.hyperseed.defects()
    assert len(b) == len(a) == 1 and b.kind[0] == "loop"
    np.testing.assert_allclose(b.points, a.points, atol=1e-6)
    np.testing.assert_allclose(b.beta, a.beta, atol=1e-3)


@pytest.mark.parametrize(
    "make",
    [
        lambda: datasets.quench3d().isel(t=0),  # periodic: lines wrap through the box
        lambda: datasets.saturn_ring(),  # a mask
        lambda: datasets.disclination_loop(tilt=40),
    ],
)
def test_chunked_lattice_equals_the_in_memory_result(make):
    pytest.importorskip("dask.array")
    ds = make()
    full = ds.hyperseed.defects()
    lazy = ds.chunk({"z": 20, "y": 24, "x": 30})  # blocks the lines cross
    assert lazy["Q"].chunks is not None
    part = lazy.hyperseed.defects()
    assert list(part.kind) == list(full.kind)
    np.testing.assert_array_equal(part.offsets, full.offsets)
    np.testing.assert_array_equal(part.points, full.points)
    np.testing.assert_array_equal(part.beta, full.beta)
