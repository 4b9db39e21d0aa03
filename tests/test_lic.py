"""LIC textures: the texture's own orientation follows the director, without seams."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

pytest.importorskip("rlic")
skimage_feature = pytest.importorskip("skimage.feature")

POS, CHARGES, L_N = [(0.3, 0.5), (0.7, 0.5)], [0.5, -0.5], 0.005


def _errors(ds, img, sigma=4.0, away=3):
    """Angle (deg) between the LIC image's stripes (perpendicular to its structure
    tensor's major axis, integrated over ``sigma`` pixels) and the director, more than
    ``away`` l_n from the defects and the walls."""
    Arr, Arc, Acc = skimage_feature.structure_tensor(np.nan_to_num(img), sigma=sigma, order="rc")
    stripes = 0.5 * np.arctan2(2 * Arc, Acc - Arr) + np.pi / 2
    Q = ds["Q"].values
    director = 0.5 * np.arctan2(2 * Q[..., 0, 1], Q[..., 0, 0] - Q[..., 1, 1])
    err = np.abs((stripes - director + np.pi / 2) % np.pi - np.pi / 2)
    X, Y = np.meshgrid(ds.x.values, ds.y.values)
    far = np.all([np.hypot(X - px, Y - py) > away * L_N * 2 for px, py in POS], axis=0)
    far &= (X > 0.03) & (X < 0.97) & (Y > 0.03) & (Y < 0.97)
    return np.rad2deg(err[far])


def test_texture_follows_the_director():
    ds = datasets.analytic_defects(POS, CHARGES, n=384, l_n=L_N)
    img = ds.hyperseed.lic()
    assert img.dims == ("y", "x") and np.nanmin(img) >= 0 and np.nanmax(img) <= 1
    err = _errors(ds, img.values)
    assert np.median(err) <= 3.0 and np.percentile(err, 90) <= 10.0


def test_sign_flips_leave_no_seams():
    """The same director stored with random signs gives the same texture."""
    ds = datasets.analytic_defects(POS, CHARGES, n=128, l_n=0.01)
    Q = ds["Q"].values
    th = 0.5 * np.arctan2(2 * Q[..., 0, 1], Q[..., 0, 0] - Q[..., 1, 1])
    n = np.stack([np.cos(th), np.sin(th)], -1)
    flips = np.where(np.random.default_rng(3).random(th.shape) < 0.5, -1.0, 1.0)[..., None]
    a = hs.from_director(n, S=0.6, x=ds.x.values, y=ds.y.values, l_n=0.01).hyperseed.lic()
    b = hs.from_director(n * flips, S=0.6, x=ds.x.values, y=ds.y.values, l_n=0.01)
    np.testing.assert_allclose(a.values, b.hyperseed.lic().values, atol=1e-12)


def test_mask_length_time_and_3d():
    disk = datasets.two_defect_disk()
    img = disk.hyperseed.lic(length=0.05, seed=1)
    assert img.dims == ("t", "y", "x") and img.attrs["length"] == 0.05
    assert np.isnan(img.isel(t=-1).values[~disk["mask"].values]).all()
    with pytest.raises(hs.ParameterError, match="slice"):
        datasets.wedge_pair(n=16).hyperseed.lic()
    with pytest.raises(hs.ParameterError, match="length"):
        disk.isel(t=-1).hyperseed.lic(length=-1.0)
