"""from_polscope: azimuth and retardance images -> in-plane Q; units, ranges, errors."""

from __future__ import annotations

import numpy as np
import pytest

import hyperseed_nb  # noqa: F401  (registers ds.hyperseed)
from hyperseed_nb.errors import FieldError, ParameterError
from hyperseed_nb.sources.polscope import from_polscope

from . import textures as T


@pytest.fixture(scope="module")
def four():
    truth = T.truth_field()
    az, ret = T.polscope_images(truth, noise_deg=2.0, rng=0)
    return truth, az, ret


def _S(ds):
    Q = ds["Q"].values
    return np.hypot(Q[..., 0, 0] - Q[..., 1, 1], 2 * Q[..., 0, 1])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_targets_with_two_degrees_of_noise(seed):
    k = 4 + seed
    truth = T.truth_field(T.random_layout(k, seed), phase=0.7 * seed)
    az, ret = T.polscope_images(truth, noise_deg=2.0, rng=seed)
    ds = from_polscope(az, ret, l_n=truth.l_n)
    err = T.director_error(ds, truth)
    assert np.median(err) <= 1.5
    P, R = T.match_defects(ds.hyperseed.defects(), truth)
    assert P >= 0.95 and R >= 0.95, (P, R)


def test_order_is_retardance_over_the_reference(four):
    truth, az, ret = four
    ds = from_polscope(az, ret, l_n=8.0)
    a = ds.attrs
    assert a["reference"] == "median" and a["retardance_reference"] == pytest.approx(np.median(ret))
    assert np.allclose(_S(ds), ret / np.median(ret))
    assert a["retardance_unit"] == "nm" and a["wavelength"] == 546.0 and a["sigma"] == 0.0
    assert a["l_n"] == 8.0 and "from_polscope" in a["source"]
    fixed = from_polscope(az, ret, retardance_max=40.0)
    assert np.allclose(_S(fixed), ret / 40.0) and fixed.attrs["reference"] == "retardance_max"
    d = (T.director_angle(ds) - az + np.pi / 2) % np.pi - np.pi / 2
    assert np.allclose(d, 0.0, atol=1e-9)  # the director is the slow axis, unchanged


def test_degrees_and_units_agree(four):
    _, az, ret = four
    ref = from_polscope(az, ret)
    deg = from_polscope(np.rad2deg(az), ret, degrees=True)
    assert np.allclose(deg["Q"].values, ref["Q"].values)
    sym = from_polscope(np.where(az > np.pi / 2, az - np.pi, az), ret)  # (-pi/2, pi/2]
    assert np.allclose(sym["Q"].values, ref["Q"].values)
    waves = from_polscope(az, ret / 546.0, unit="waves")
    rad = from_polscope(az, ret / 546.0 * 2 * np.pi, unit="rad")
    other = from_polscope(az, ret / 633.0, unit="waves", wavelength=633.0)
    for ds in (waves, rad, other):
        assert np.allclose(ds["Q"].values, ref["Q"].values)
    assert rad.attrs["retardance_unit"] == "rad"


def test_unit_and_range_mistakes_are_refused(four):
    _, az, ret = four
    with pytest.raises(FieldError, match=r"below 1.*radians or waves.*unit='rad'"):
        from_polscope(az, ret / 546.0 * 2 * np.pi / 10)  # max < 1: radians
    weak = from_polscope(az, ret / 100, unit="nm")  # a weakly birefringent sample, in nm
    assert weak.attrs["retardance_unit"] == "nm"
    with pytest.raises(FieldError, match="look like degrees. Pass degrees=True"):
        from_polscope(np.rad2deg(az), ret)
    with pytest.raises(FieldError, match="looks like radians. Pass degrees=False"):
        from_polscope(az, ret, degrees=True)
    with pytest.raises(FieldError, match=r"\[0, 180\) degrees"):
        from_polscope(np.rad2deg(az) * 100, ret, degrees=True)
    with pytest.raises(FieldError, match=">= 0"):
        from_polscope(az, ret - 5.0)
    with pytest.raises(FieldError, match="retardance_max"):
        from_polscope(az, np.zeros_like(ret), unit="nm")
    with pytest.raises(ParameterError, match="unit"):
        from_polscope(az, ret, unit="pm")


def test_shapes_nan_and_mask(four):
    truth, az, ret = four
    with pytest.raises(FieldError, match="same shape"):
        from_polscope(az, ret[:-1])
    bad = az.copy()
    bad[5:10, 5:10] = np.nan
    with pytest.raises(FieldError, match=r"25 NaN.*nan='mask'"):
        from_polscope(bad, ret)
    ds = from_polscope(bad, ret, nan="mask")
    assert ds["mask"].values.sum() == az.size - 25 and not ds["mask"].values[5:10, 5:10].any()
    assert np.all(_S(ds)[5:10, 5:10] == 0)
    n = az.shape[0]
    Y, X = np.mgrid[0:n, 0:n]
    disk = (X - 128) ** 2 + (Y - 128) ** 2 <= 110**2
    masked = from_polscope(az, ret, mask=disk)
    assert np.all(_S(masked)[~disk] == 0)
    assert masked.attrs["retardance_reference"] == pytest.approx(np.median(ret[disk]))
    with pytest.raises(FieldError, match="mask must have"):
        from_polscope(az, ret, mask=disk[:10])


def test_smoothing_lowers_the_noise():
    truth = T.truth_field()
    az, ret = T.polscope_images(truth, noise_deg=6.0, rng=3)
    raw = np.median(T.director_error(from_polscope(az, ret), truth))
    smooth = from_polscope(az, ret, sigma=1.5)
    assert np.median(T.director_error(smooth, truth)) < 0.5 * raw
    assert smooth.attrs["sigma"] == 1.5


def test_time_series_and_coordinates(four):
    truth, az, ret = four
    stack = from_polscope(np.stack([az, az]), np.stack([ret, ret]), t=[0.0, 2.0], l_n=8.0)
    assert stack.sizes["t"] == 2 and stack.t.values.tolist() == [0.0, 2.0]
    assert [len(d) for d in stack.hyperseed.defects()] == [4, 4]
    um = from_polscope(az, ret, x=0.5 * np.arange(256), y=0.5 * np.arange(256), l_n=4.0)
    assert float(um.x[-1]) == 127.5 and um.attrs["l_n"] == 4.0
    with pytest.raises(FieldError, match="t was given"):
        from_polscope(az, ret, t=[0.0])
