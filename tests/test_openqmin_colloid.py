"""open-Qmin runs with boundary objects, read from files laid out as open-Qmin writes them."""

import numpy as np
import pytest

import hyperseed_nb as hs

from .openqmin_layout import saturn_ring_field, site_types, write_like_openqmin


@pytest.fixture(scope="module")
def saturn():
    return saturn_ring_field(n=48, radius=8.0, ring=1.2)


@pytest.mark.parametrize("ranks", [(1, 1, 1), (2, 1, 1), (2, 2, 1)])
def test_site_types_follow_openqmin(saturn, ranks, tmp_path):
    Q, obj = saturn
    types = site_types(obj, ranks)
    files = write_like_openqmin(tmp_path / "saturn", Q, types, ranks)
    ds = hs.open(files[0])
    # LC sites (type <= 0: bulk, next to the colloid, on a rank face) are the material
    np.testing.assert_array_equal(ds["mask"].values, types <= 0)
    np.testing.assert_array_equal(ds["site_type"].values, types)
    assert (types == -1).sum() == 714 and obj.sum() == 2103  # as in the real run
    lc = types <= 0
    np.testing.assert_allclose(ds["Q"].values[lc], Q[lc], atol=1e-5)  # written with %g
    assert not ds["Q"].values[obj].any()  # object sites hold anchoring, not a Q to show


@pytest.mark.parametrize("ranks", [(1, 1, 1), (2, 2, 1)])
def test_saturn_ring_is_one_closed_loop(saturn, ranks, tmp_path):
    Q, obj = saturn
    files = write_like_openqmin(tmp_path / "saturn", Q, site_types(obj, ranks), ranks)
    lines = hs.open(files[0]).hyperseed.defects()
    assert len(lines) == 1 and lines.kind.tolist() == ["loop"] and lines.closed.all()
    p = np.asarray(lines.points)
    rho = np.hypot(p[:, 0] - 24, p[:, 1] - 24)
    assert np.all(np.abs(rho - 9.6) < 0.75) and np.ptp(p[:, 2]) < 1.0  # 1.2 R, equator
    assert abs(lines.mean_beta[0] - 180) < 10  # a wedge loop
    assert lines.total_length == pytest.approx(2 * np.pi * 9.6, rel=0.1)


def test_writer_uses_openqmin_types(saturn, tmp_path):
    Q, obj = saturn
    files = write_like_openqmin(tmp_path / "saturn", Q, site_types(obj, (2, 1, 1)), (2, 1, 1))
    ds = hs.open(files[0])
    back = hs.open(hs.io.write_openqmin(ds, tmp_path / "again")[0])
    np.testing.assert_array_equal(back["site_type"].values, ds["site_type"].values)
    np.testing.assert_array_equal(back["mask"].values, ds["mask"].values)
    # a mask with no site types: objects outside it (1), their LC neighbours -1
    plain = ds.drop_vars("site_type")
    t = hs.open(hs.io.write_openqmin(plain, tmp_path / "plain")[0])["site_type"].values
    np.testing.assert_array_equal(t, site_types(obj, (1, 1, 1)))


def test_all_object_sites_is_refused(tmp_path):
    f = tmp_path / "solid_x0y0z0.txt"
    f.write_text("".join(f"{i}\t0\t0\t0\t0\t0\t0\t0\t1\t0\n" for i in range(4)))
    with pytest.raises(hs.FieldError, match="boundary object"):
        hs.open(f)


def test_plot_draws_the_colloid_surface(saturn, tmp_path):
    pytest.importorskip("pyvista")
    Q, obj = saturn
    ds = hs.open(write_like_openqmin(tmp_path / "s", Q, site_types(obj, (1, 1, 1)))[0])
    fig = hs.plot(ds, window_size=(200, 200), slices={}, show_lines=False)
    surface = fig.meshes["objects"]
    r = np.linalg.norm(np.asarray(surface.points) - 24.0, axis=1)
    assert 7.0 < r.min() and r.max() < 9.0  # the sphere of R = 8 between its sites and the LC
    bare = hs.plot(ds, window_size=(200, 200), slices={}, show_lines=False, show_outline=False)
    assert "objects" not in bare.meshes
