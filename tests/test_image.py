"""from_image: textures of analytic few-defect fields -> Q, scales, inputs, errors."""

from __future__ import annotations

import numpy as np
import pytest

import hyperseed_nb  # noqa: F401  (registers ds.hyperseed)
import hyperseed_nb as hs
from hyperseed_nb.errors import FieldError, ParameterError
from hyperseed_nb.sources.image import from_image, texture_scales

from . import textures as T

pytest.importorskip("skimage")


@pytest.fixture(scope="module")
def four():
    truth = T.truth_field()
    return truth, T.filament_texture(truth, blur=1.5, rng=1)


def _angle(ds):
    return T.director_angle(ds)


def _stripes(n=96, angle=0.4, period=10.0, rng=0):
    """Sinusoidal stripes running along ``angle`` (their wave vector is perpendicular)."""
    Y, X = np.mgrid[0:n, 0:n].astype(float)
    k = 2 * np.pi / period
    phase = k * (-X * np.sin(angle) + Y * np.cos(angle))
    return 10 + 5 * np.cos(phase) + np.random.default_rng(rng).normal(0, 0.5, (n, n))


def _assert_targets(ds, truth):
    err = T.director_error(ds, truth)
    assert np.median(err) <= 5.0 and np.percentile(err, 90) <= 12.0, (
        np.median(err),
        np.percentile(err, 90),
    )
    P, R = T.match_defects(ds.hyperseed.defects(), truth)
    assert P >= 0.9 and R >= 0.9, (P, R)


@pytest.mark.parametrize("given", [True, False], ids=["l_n given", "scales from the image"])
def test_four_defects_targets(four, given):
    truth, img = four
    ds = from_image(img, l_n=truth.l_n if given else None)
    _assert_targets(ds, truth)
    a = ds.attrs
    assert a["director"] == "along" and a["method"].startswith("structure tensor")
    assert a["sigma"] > 0 and a["rho"] > 0 and a["l_n"] > 0
    assert "from_image(array)" in a["source"]
    if given:
        assert a["rho"] == a["l_n"] == truth.l_n and "rho: l_n" in a["scale_method"]
        assert np.isnan(a["texture_length"])
    else:
        assert "rho: texture length" in a["scale_method"]
        assert truth.l_n <= a["rho"] <= 2.5 * truth.l_n and a["l_n"] == a["rho"]
    assert 1.0 <= a["texture_width"] <= 2.2  # the filaments' blur is 1.5 px
    assert a["sigma"] == pytest.approx(max(0.75, a["texture_width"] / 2))


@pytest.mark.parametrize("seed", [3, 4])
def test_six_and_five_defects_targets(seed):
    truth = T.truth_field(T.random_layout(5 + seed % 2, seed), phase=0.7 * seed)
    ds = from_image(T.filament_texture(truth, blur=1.5, rng=seed), l_n=truth.l_n)
    _assert_targets(ds, truth)


def test_stripes_director_along_and_across():
    img = _stripes(angle=0.4)
    along = from_image(img, l_n=8.0)
    across = from_image(img, l_n=8.0, director="across")
    inner = (slice(10, -10), slice(10, -10))
    d = (_angle(along)[inner] - 0.4 + np.pi / 2) % np.pi - np.pi / 2
    assert np.max(np.abs(d)) < np.deg2rad(1.0)  # the Sobel stencil's bias: 0.5 deg here
    d = (_angle(across)[inner] - _angle(along)[inner]) % np.pi
    assert np.allclose(d, np.pi / 2, atol=1e-6)
    # parallel stripes are coherent: S near s_max (noise lowers it a little)
    Q = along["Q"].values
    S = np.hypot(Q[..., 0, 0] - Q[..., 1, 1], 2 * Q[..., 0, 1])  # Q = S (n n - I/3)
    assert 0.8 < np.median(S[inner]) <= 1.0
    half = from_image(img, l_n=8.0, s_max=0.5)
    assert np.allclose(half["Q"].values, 0.5 * along["Q"].values)


def test_dark_or_bright_stripes_alike(four):
    truth, img = four
    a = from_image(img, l_n=8.0)
    b = from_image(img.max() - img.astype(float), l_n=8.0)
    assert np.allclose(a["Q"].values, b["Q"].values, atol=1e-9)


def test_mask_outside_never_bends_the_director(four):
    truth, img = four
    n = img.shape[0]
    Y, X = np.mgrid[0:n, 0:n]
    mask = (X - 128) ** 2 + (Y - 128) ** 2 <= 100**2
    garbage = img.astype(float).copy()
    garbage[~mask] = 200 * (np.sin(X[~mask] / 1.5) > 0)  # bright stripes across
    a = from_image(img, mask=mask, l_n=8.0)
    b = from_image(garbage, mask=mask, l_n=8.0)
    assert np.allclose(a["Q"].values, b["Q"].values, atol=1e-9)
    assert np.all(b["Q"].values[~mask] == 0) and b["mask"].values.tolist() == mask.tolist()
    # the scales from the image do not see outside either
    c = from_image(img, mask=mask)
    d = from_image(garbage, mask=mask)
    assert c.attrs["rho"] == pytest.approx(d.attrs["rho"]) and np.allclose(c["Q"], d["Q"])
    # and the rim is right: errors within 2 l_n of the mask's edge stay small
    rim = mask & ((X - 128) ** 2 + (Y - 128) ** 2 >= 84**2)
    err = np.rad2deg(np.abs((_angle(b) - truth.theta + np.pi / 2) % np.pi - np.pi / 2))
    assert np.median(err[rim]) < 6.0


def test_coordinates_scale_with_the_pixel_size(four):
    truth, img = four
    ny, nx = img.shape
    px = from_image(img, l_n=8.0, sigma=1.0)
    um = from_image(img, x=0.25 * np.arange(nx), y=0.25 * np.arange(ny), l_n=2.0, sigma=0.25)
    assert np.allclose(px["Q"].values, um["Q"].values, atol=1e-9)
    assert um.attrs["l_n"] == 2.0 and float(um.x[1] - um.x[0]) == 0.25
    auto_px, auto_um = from_image(img), from_image(img, x=0.25 * np.arange(nx),
                                                   y=0.25 * np.arange(ny))  # fmt: skip
    assert auto_um.attrs["rho"] == pytest.approx(0.25 * auto_px.attrs["rho"], rel=1e-6)


def test_time_series_array_tiff_and_files(tmp_path, four):
    truth, _ = four
    frames = np.stack([T.filament_texture(truth, blur=1.5, rng=s) for s in range(3)])
    ds = from_image(frames, l_n=8.0, sigma=1.0)
    assert ds["Q"].dims[0] == "t" and ds.sizes["t"] == 3 and ds.t.values.tolist() == [0, 1, 2]
    tracks = ds.hyperseed.track()  # the same four defects in every frame: four trajectories
    assert tracks.counts.tolist() == [4, 4, 4]
    assert np.unique(tracks.rows["trajectory"]).size == 4
    tifffile = pytest.importorskip("tifffile")
    tif = tmp_path / "stack.tif"
    tifffile.imwrite(tif, frames, photometric="minisblack")
    from_tif = from_image(tif, l_n=8.0, sigma=1.0, t=[0.0, 0.5, 1.0])
    assert np.allclose(from_tif["Q"].values, ds["Q"].values)
    assert from_tif.t.values.tolist() == [0.0, 0.5, 1.0] and "stack.tif" in from_tif.source
    iio = pytest.importorskip("imageio.v3")
    paths = []
    for k, f in enumerate(frames):
        paths.append(tmp_path / f"frame{k}.png")
        iio.imwrite(paths[-1], f.astype(np.uint16))
    from_png = from_image(paths, l_n=8.0, sigma=1.0)
    assert np.allclose(from_png["Q"].values, ds["Q"].values)
    one = from_image(str(paths[0]), l_n=8.0, sigma=1.0)
    assert "t" not in one.dims and np.allclose(one["Q"].values, ds["Q"].values[0])


def test_colour_images_need_a_channel(four):
    _, img = four
    rgb = np.stack([img, np.zeros_like(img), img // 2], axis=-1)
    with pytest.raises(FieldError, match=r"colour.*rgb2gray.*channel="):
        from_image(rgb)
    with pytest.raises(FieldError, match="colour"):
        from_image(np.concatenate([rgb, rgb[..., :1]], axis=-1))  # RGBA
    grey = from_image(img, l_n=8.0)
    assert np.allclose(from_image(rgb, channel=0, l_n=8.0)["Q"].values, grey["Q"].values)
    assert np.allclose(from_image(rgb, channel=2, l_n=8.0)["Q"], grey["Q"], atol=0.05)
    assert from_image(rgb, channel="grey", l_n=8.0).sizes["x"] == img.shape[1]
    with pytest.raises(ParameterError, match="channel"):
        from_image(rgb, channel=3)
    with pytest.raises(ParameterError, match="no colour axis"):
        from_image(img, channel=0)


def test_nan_pixels_refused_or_masked(four):
    _, img = four
    bad = img.astype(float)
    bad[10:20, 30:40] = np.nan
    with pytest.raises(FieldError, match=r"100 NaN.*nan='mask'"):
        from_image(bad)
    ds = from_image(bad, nan="mask", l_n=8.0)
    m = ds["mask"].values
    assert not m[10:20, 30:40].any() and m.sum() == m.size - 100
    assert np.all(np.isfinite(ds["Q"].values))
    with pytest.raises(ParameterError, match="nan"):
        from_image(bad, nan="zero")


@pytest.mark.parametrize(
    ("image", "kwargs", "match"),
    [
        (np.full((64, 64), 7.0), {}, "constant"),
        (np.ones(64), {}, r"\(y, x\) or \(t, y, x\)"),
        (np.ones((2, 3, 64, 64)), {}, r"image\[:, c\]"),
        (np.ones((4, 4)), {}, "too small"),
        (np.array([["a"] * 16] * 16), {}, "numbers"),
    ],
)
def test_bad_images(image, kwargs, match):
    with pytest.raises((FieldError, TypeError), match=match):
        from_image(image, **kwargs)


def test_bad_arguments(four):
    _, img = four
    with pytest.raises(FieldError, match=r"mask must have the image's \(y, x\) shape"):
        from_image(img, mask=np.ones((10, 10), bool))
    with pytest.raises(FieldError, match="no pixel"):
        from_image(img, mask=np.zeros(img.shape, bool))
    with pytest.raises(FieldError, match="x must be 1-D with 256"):
        from_image(img, x=np.arange(10))
    with pytest.raises(FieldError, match="increasing"):
        from_image(img, y=-np.arange(256.0))
    with pytest.raises(FieldError, match="t was given"):
        from_image(img, t=[0.0])
    with pytest.raises(ParameterError, match="director"):
        from_image(img, director="normal")
    with pytest.raises(ParameterError, match="rho"):
        from_image(img, rho=-1)
    with pytest.raises(FieldError, match="No image file"):
        from_image("/nonexistent/image.tif")
    const = np.stack([img, np.full_like(img, 3)])
    with pytest.raises(FieldError, match=r"frame 1\) is constant"):
        from_image(const, l_n=8.0)


def test_texture_scales_track_the_filaments():
    widths, lengths = [], []
    for blur, length in ((1.0, 2.0), (2.0, 4.0)):
        truth = T.truth_field(l_n=8.0)
        img = T.filament_texture(truth, blur=blur, length=length, rng=2).astype(float)
        w, ell, capped = texture_scales(img, np.ones(img.shape, bool))
        widths.append(w)
        lengths.append(ell)
        assert not capped
        assert w == pytest.approx(blur, rel=0.35)
    assert lengths[1] > 1.3 * lengths[0]


def test_the_command_line_reads_images(tmp_path, capsys):
    """hyperseed-nb info and render take a microscope image (a TIFF stack too)."""
    import json

    import tifffile

    from hyperseed_nb.cli import main

    from .textures import filament_texture, truth_field

    truth = truth_field(n=192, l_n=8.0)
    frames = np.stack([filament_texture(truth, rng=s) for s in (0, 1)]).astype(np.float32)
    tifffile.imwrite(tmp_path / "stack.tif", frames)
    assert main(["info", str(tmp_path / "stack.tif"), "--l-n", "8", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert [s["defects"] for s in info["snapshots"]] == [4, 4]
    assert main(["render", str(tmp_path / "stack.tif"), "--l-n", "8", "--time", "0",
                 "-o", str(tmp_path / "f.png"), "--size", "160"]) == 0  # fmt: skip
    assert (tmp_path / "f.png").stat().st_size > 1000


def test_filament_images_of_a_field_read_back():
    """hs.datasets.filament_image draws a field's director as a texture that the image
    reader turns back into the same defects."""
    ds = hs.datasets.analytic_defects(
        [(0.3, 0.3), (0.7, 0.32), (0.32, 0.7), (0.68, 0.68)], [0.5, -0.5, -0.5, 0.5],
        n=192, l_n=0.03,
    )  # fmt: skip
    img = hs.datasets.filament_image(ds, rng=1)
    assert img.shape == (192, 192) and img.dtype == np.uint16
    d = hs.from_image(img, x=ds.x.values, y=ds.y.values).hyperseed.defects()
    assert sorted(d.charges.tolist()) == [-0.5, -0.5, 0.5, 0.5]
    with pytest.raises(hs.FieldError, match="one snapshot"):
        hs.datasets.filament_image(hs.datasets.two_defect_disk())
