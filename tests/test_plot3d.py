"""3-D scenes: disclination tubes coloured by beta, slice planes, the isosurface, VTK export."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

pv = pytest.importorskip("pyvista")
pytestmark = pytest.mark.render


def _share(img, rgb, tol=40):
    """Fraction of pixels within ``tol`` of a colour."""
    return float(np.mean(np.all(np.abs(img.astype(int) - np.asarray(rgb)) < tol, axis=-1)))


def _hue(img, which):
    """Fraction of clearly red or blue pixels above the colour bar (the lowest 20 %)."""
    top = img[: int(0.8 * img.shape[0])].astype(int)
    r, b = top[..., 0], top[..., 2]
    return float(np.mean(r > b + 60 if which == "red" else b > r + 60))


@pytest.fixture(scope="module")
def pair():
    return datasets.wedge_pair(n=32)


def test_wedge_pair_scene_colours_the_two_lines_apart(pair):
    img = hs.plot(pair, window_size=(400, 400), slices={}, show_lines=False).to_numpy()
    assert img.shape == (400, 400, 3)
    # one line blue (+1/2, beta 0) and one red (-1/2, beta 180): both colours present
    assert _hue(img, "blue") > 0.003 and _hue(img, "red") > 0.003
    # without lines, neither colour is drawn
    bare = hs.plot(
        pair, window_size=(400, 400), slices={}, show_defects=False, show_lines=False
    ).to_numpy()
    assert _hue(bare, "blue") < 1e-4 and _hue(bare, "red") < 1e-4
    # the default scene adds the 3-D hyperstreamlines near the lines: much more ink
    full = hs.plot(pair, window_size=(400, 400), slices={}).to_numpy()
    ink = lambda im: np.mean(np.any(np.abs(im.astype(int) - 255) > 30, axis=-1))  # noqa: E731
    assert ink(full) > 2 * ink(img)


def test_slices_carry_the_planes_lines(pair):
    off = {"show_defects": False, "show_lines": False}
    none = hs.plot(pair, window_size=(300, 300), slices={}, **off).to_numpy()
    with_planes = hs.plot(pair, window_size=(300, 300), **off).to_numpy()
    grey = (112, 128, 144)  # slategray: the planes' hyperstreamlines
    assert _share(with_planes, grey, 30) > 5 * max(_share(none, grey, 30), 1e-4)
    glyphs = hs.plot(pair, window_size=(300, 300), slice_content="glyphs", **off).to_numpy()
    assert np.mean(np.abs(glyphs.astype(int) - with_planes.astype(int)) > 30) > 0.01


def test_isosurface_and_bad_options(pair):
    a = hs.plot(pair, window_size=(300, 300), slices={}, show_lines=False).to_numpy()
    # (S = 0.45: a sheath wider than the line tubes, which would hide a thinner one)
    b = hs.plot(
        pair, window_size=(300, 300), slices={}, show_lines=False, isosurface=0.45
    ).to_numpy()
    assert np.mean(np.abs(a.astype(int) - b.astype(int)) > 30) > 0.01
    with pytest.raises(TypeError, match="slices"):
        hs.plot(pair, slice=3)
    with pytest.raises(hs.ParameterError, match="slice_content"):
        hs.plot(pair, slice_content="arrows")
    with pytest.raises(hs.ParameterError, match="slices"):
        hs.plot(pair, slices={"w": 0.5})
    with pytest.raises(hs.ParameterError, match="region"):
        hs.plot(pair, region="everywhere")


def test_disclinations_to_pyvista_and_vtp(tmp_path, pair):
    lines = pair.hyperseed.defects()
    poly = hs.render.to_pyvista(lines)
    assert poly.n_cells == 2 and poly.n_points == lines.points.shape[0]
    for name in ("tangent", "omega", "beta"):
        assert name in poly.point_data
    path = hs.io.write_vtp(lines, tmp_path / "lines.vtp")
    back = pv.read(path)
    np.testing.assert_allclose(np.sort(back.point_data["beta"]), np.sort(lines.beta))


def test_periodic_lines_are_folded_into_the_box():
    q = hs.sources.simulate3d.quench3d(n=24, times=(15.0,), rng=1)
    lines = q.isel(t=0).hyperseed.defects()
    poly = hs.render.to_pyvista(lines)
    lo, hi = lines.origin, lines.origin + lines.period
    assert (poly.points >= lo - 1e-9).all() and (poly.points <= hi + 1e-9).all()
    # folding breaks lines where they wrap; no segment jumps across the box
    for k in range(poly.n_cells):
        seg = np.diff(poly.get_cell(k).points, axis=0)
        assert np.abs(seg).max() < 0.25 * lines.period.max()


def test_walls_outside_the_mask_are_drawn_without_lines():
    """Issue 33, item 5: the default slice planes (the back walls) hold no material here;
    the scene still draws, those planes without lines, the others with theirs."""
    pair = datasets.wedge_pair(n=24)
    inside = np.ones((24, 24, 24), bool)
    inside[0], inside[:, 0], inside[:, :, 0] = False, False, False
    walled = pair.assign(mask=(("z", "y", "x"), inside))
    fig = hs.plot(walled, window_size=(120, 120))
    assert {"plane_x", "plane_y", "plane_z", "disclinations"} <= set(fig.meshes)
    assert not any(k.startswith("tubes_") for k in fig.meshes)
    moved = hs.plot(walled, window_size=(120, 120), slices={"z": 0.5})
    assert "tubes_z" in moved.meshes
    assert len(walled.hyperseed.hyperstreamlines(region="planes")) > 10
