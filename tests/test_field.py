import numpy as np
import pytest
import xarray as xr

import hyperseed_nb as hs
from hyperseed_nb.errors import FieldError, FieldTypeError, HyperseedWarning


def _q(ny=6, nx=5, S=0.5):
    n = np.zeros((ny, nx, 3))
    n[..., 0] = 1.0
    return S * (n[..., :, None] * n[..., None, :] - np.eye(3) / 3)


def _xy(ny=6, nx=5):
    return np.linspace(0, 1, nx), np.linspace(0, 2, ny)


def test_from_arrays_roundtrip_and_copy():
    Q = _q()
    x, y = _xy()
    ds = hs.from_arrays(Q, x=x, y=y, l_n=0.1)
    assert ds["Q"].dims == ("y", "x", "i", "j")
    assert ds.attrs["l_n"] == 0.1
    np.testing.assert_array_equal(ds["Q"].values, Q)
    ds["Q"].values[0, 0, 0, 0] = 99.0
    assert Q[0, 0, 0, 0] != 99.0  # caller's array is not shared


def test_from_arrays_time_axis():
    Q = np.stack([_q(), _q(S=0.3)])
    x, y = _xy()
    ds = hs.from_arrays(Q, x=x, y=y, t=[0.0, 1.0])
    assert ds["Q"].dims == ("t", "y", "x", "i", "j")
    with pytest.raises(FieldError, match="no t was given"):
        hs.from_arrays(Q, x=x, y=y)


def test_from_director_uniaxial_and_biaxial():
    x, y = _xy()
    n = np.zeros((6, 5, 2))
    n[..., 1] = 2.0  # normalised inside
    ds = hs.from_director(n, 0.6, x=x, y=y)
    np.testing.assert_allclose(ds["Q"].values[0, 0], 0.6 * (np.diag([0, 1, 0]) - np.eye(3) / 3))
    m = np.zeros((6, 5, 3))
    m[..., 0] = 1.0
    ds = hs.from_director(n, 0.6, P=0.1, m=m, x=x, y=y)
    lam = np.linalg.eigvalsh(ds["Q"].values[0, 0])
    np.testing.assert_allclose(sorted(lam), sorted([0.4, -0.2 + 0.1, -0.2 - 0.1]), atol=1e-12)


def test_from_director_zero_vector():
    x, y = _xy()
    n = np.zeros((6, 5, 2))
    with pytest.raises(FieldError, match="zero-length"):
        hs.from_director(n, 0.6, x=x, y=y)


def test_from_components_matches_full():
    Q = _q()
    Q[..., 0, 1] = Q[..., 1, 0] = 0.05
    Q[..., 1, 2] = Q[..., 2, 1] = -0.02
    x, y = _xy()
    ds = hs.from_components(
        Q[..., 0, 0], Q[..., 0, 1], Q[..., 0, 2], Q[..., 1, 1], Q[..., 1, 2], x=x, y=y
    )
    np.testing.assert_allclose(ds["Q"].values, Q)
    with pytest.raises(FieldError, match="same shape"):
        hs.from_components(
            Q[..., 0, 0], Q[:-1, :, 0, 1], 0 * Q[..., 0, 0], Q[..., 1, 1], Q[..., 1, 2], x=x, y=y
        )


def test_wrong_shape():
    x, y = _xy()
    with pytest.raises(FieldError, match=r"\(ny, nx, 3, 3\)"):
        hs.from_arrays(np.zeros((6, 5, 9)), x=x, y=y)


def test_wrong_dims_message_names_fix():
    ds = hs.from_arrays(_q(), x=_xy()[0], y=_xy()[1])
    bad = ds.transpose("x", "y", "i", "j")
    with pytest.raises(FieldError, match="transpose"):
        hs.validate_field(bad)


def test_non_square_trailing_dims():
    x, y = _xy()
    ds = xr.Dataset({"Q": (("y", "x", "i", "j"), np.zeros((6, 5, 2, 2)))}, coords={"x": x, "y": y})
    with pytest.raises(FieldError, match="3 x 3"):
        hs.validate_field(ds)


def test_dataarray_and_other_types():
    with pytest.raises(FieldTypeError, match="to_dataset"):
        hs.validate_field(xr.DataArray(np.zeros(3)))
    with pytest.raises(FieldTypeError):
        hs.validate_field(np.zeros(3))


def test_missing_q_variable():
    with pytest.raises(FieldError, match="no variable 'Q'"):
        hs.validate_field(xr.Dataset({"P": ("x", np.zeros(3))}))


def test_nonfinite_inside_mask_but_allowed_outside():
    Q = _q()
    Q[0, 0] = np.nan
    x, y = _xy()
    Q0 = Q.copy()
    with pytest.raises(FieldError, match="non-finite"):
        hs.from_arrays(Q, x=x, y=y)
    mask = np.ones((6, 5), bool)
    mask[0, 0] = False
    ds = hs.from_arrays(Q, x=x, y=y, mask=mask)
    assert ds["mask"].dtype == bool
    np.testing.assert_array_equal(Q, Q0)


def test_asymmetric_and_trace_and_projection():
    Q = _q()
    Q[..., 0, 1] = 0.1
    x, y = _xy()
    Q0 = Q.copy()
    with pytest.raises(FieldError, match="asymmetry"):
        hs.from_arrays(Q, x=x, y=y)
    Q2 = _q() + 0.1 * np.eye(3)
    with pytest.raises(FieldError, match="trace"):
        hs.from_arrays(Q2, x=x, y=y)
    with pytest.raises(FieldError, match="far from symmetric"):  # not round-off: refused
        hs.from_arrays(Q, x=x, y=y, project=True)
    Q = _q()
    Q[..., 0, 1] += 1e-3  # round-off of another code: projected, with a warning
    Q0 = Q.copy()
    with pytest.warns(HyperseedWarning, match="projected"):
        ds = hs.from_arrays(Q, x=x, y=y, project=True)
    with pytest.warns(HyperseedWarning, match="projected"):  # a trace of any size goes
        hs.from_arrays(Q2, x=x, y=y, project=True)
    q = ds["Q"].values
    np.testing.assert_allclose(q, np.swapaxes(q, -1, -2))
    np.testing.assert_allclose(np.trace(q, axis1=-2, axis2=-1), 0, atol=1e-15)
    np.testing.assert_array_equal(Q, Q0)


def test_projection_does_not_modify_dataset():
    x, y = _xy()
    Q = _q() + 0.1 * np.eye(3)
    ds = xr.Dataset({"Q": (("y", "x", "i", "j"), Q)}, coords={"x": x, "y": y})
    before = ds["Q"].values.copy()
    with pytest.warns(HyperseedWarning):
        out = hs.validate_field(ds, project=True)
    np.testing.assert_array_equal(ds["Q"].values, before)
    assert out is not ds


@pytest.mark.parametrize(
    "x, match",
    [
        (np.array([0, 0.2, 0.1, 0.6, 0.8]), "strictly increasing"),
        (np.array([0.8, 0.6, 0.4, 0.2, 0.0]), "sortby"),
        (np.array([0, 0.1, 0.2, 0.5, 0.9]), "uniformly spaced"),
    ],
)
def test_bad_coordinates(x, match):
    with pytest.raises(FieldError, match=match):
        hs.from_arrays(_q(), x=x, y=_xy()[1])


def test_coordinate_length_mismatch():
    with pytest.raises(FieldError, match="5 values"):
        hs.from_arrays(_q(), x=np.linspace(0, 1, 4), y=_xy()[1])


def test_mask_wrong_shape_and_dtype_and_empty():
    x, y = _xy()
    with pytest.raises((FieldError, ValueError)):
        hs.from_arrays(_q(), x=x, y=y, mask=np.ones((5, 6), bool))
    with pytest.raises(FieldError, match="boolean"):
        hs.from_arrays(_q(), x=x, y=y, mask=np.ones((6, 5), int))
    with pytest.raises(FieldError, match="empty"):
        hs.from_arrays(_q(), x=x, y=y, mask=np.zeros((6, 5), bool))


def test_mask_wrong_dims_message():
    x, y = _xy()
    ds = hs.from_arrays(_q(), x=x, y=y)
    ds = ds.assign(mask=(("x", "y"), np.ones((5, 6), bool)))
    with pytest.raises(FieldError, match="mask must have dims"):
        hs.validate_field(ds)


def test_empty_domain_single_point():
    Q = _q(ny=1, nx=5)
    with pytest.raises(FieldError, match="empty along 'y'"):
        hs.from_arrays(Q, x=np.linspace(0, 1, 5), y=[0.0])


def test_bad_l_n():
    x, y = _xy()
    with pytest.raises(ValueError, match="l_n"):
        hs.from_arrays(_q(), x=x, y=y, l_n=-1)


def test_lazy_q_is_checked_block_by_block_on_compute():
    pytest.importorskip("dask")
    ds = hs.datasets.analytic_defects(n=32)
    Q = ds["Q"].values.copy()
    Q[5, 5, 0, 0] = np.nan
    nan = ds.copy()
    nan["Q"] = (ds["Q"].dims, Q)
    Q = ds["Q"].values.copy()
    Q[20, 3, 0, 1] += 0.3
    asym = ds.copy()
    asym["Q"] = (ds["Q"].dims, Q)
    for bad, match in ((nan, "non-finite"), (asym, "symmetric")):
        lazy = bad.chunk({"y": 16})
        checked = lazy.hyperseed.validate()  # stays lazy
        assert checked["Q"].chunks is not None
        with pytest.raises(FieldError, match=match):
            checked["Q"].compute()
        with pytest.raises(FieldError, match=match):
            lazy.hyperseed.defects()
    all_nan = ds.copy()
    all_nan["Q"] = ds["Q"] * np.nan
    with pytest.raises(FieldError, match="non-finite"):  # (was: cannot convert NaN to int)
        all_nan.chunk({"y": 16}).hyperseed.hyperstreamlines(spacing=0.1)
    ok = ds.chunk({"y": 16})
    assert ok.hyperseed.defects().charges.tolist() == ds.hyperseed.defects().charges.tolist()
    with pytest.raises(FieldError, match=r"\('i', 'j'\) of a lazy Q must not be chunked"):
        ds.chunk({"i": 1}).hyperseed.validate()


@pytest.mark.parametrize("factor", [1e150, 1e155, 1e200])
def test_absurd_magnitudes_are_refused(factor):
    ds = hs.datasets.analytic_defects(n=24)
    with pytest.raises(FieldError, match="Rescale"):
        hs.from_arrays(ds["Q"].values * factor, x=ds.x, y=ds.y)


def test_empty_time_dim_gets_a_clear_error():
    ds = hs.datasets.analytic_defects(n=24)
    empty = ds.expand_dims(t=[0.0]).isel(t=slice(0, 0)).transpose("t", ...)
    with pytest.raises(FieldError, match="dim 't' has length 0"):
        empty.hyperseed.defects()


@pytest.mark.parametrize("periodic", [True, False])
def test_sample_q3d_matches_map_coordinates(periodic):
    """The compiled trilinear sampling equals scipy's linear map_coordinates (wrapped, or
    the nearest wall's values inside the box) and is NaN outside a non-periodic box."""
    from types import SimpleNamespace

    from scipy import ndimage

    from hyperseed_nb.field.interpolate import sample_q3d

    rng = np.random.default_rng(0)
    x, y, z = np.linspace(0, 1, 9), np.linspace(0, 2, 7), np.linspace(-1, 1, 5)
    ctx = SimpleNamespace(
        x=x, y=y, z=z, dx=x[1] - x[0], dy=y[1] - y[0], dz=z[1] - z[0],
        periodic=periodic, shape=(5, 7, 9),
    )  # fmt: skip
    A = rng.normal(size=(5, 7, 9, 3, 3))
    Q = 0.5 * (A + np.swapaxes(A, -1, -2))
    pts = np.column_stack(
        [rng.uniform(-0.2, 1.2, 400), rng.uniform(-0.2, 2.2, 400), rng.uniform(-1.2, 1.2, 400)]
    )
    u = np.stack([(pts[:, 2] + 1) / ctx.dz, pts[:, 1] / ctx.dy, pts[:, 0] / ctx.dx])
    ref = np.empty((400, 3, 3))
    for a in range(3):
        for b in range(3):
            mode = "grid-wrap" if periodic else "nearest"
            ref[:, a, b] = ndimage.map_coordinates(Q[..., a, b], u, order=1, mode=mode)
    if not periodic:
        outside = np.any((u < -1e-9) | (u > np.array([4, 6, 8])[:, None] + 1e-9), axis=0)
        assert outside.any() and not outside.all()
        ref[outside] = np.nan
    got = sample_q3d(Q, ctx, pts)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
    np.testing.assert_allclose(got, ref, atol=1e-12, equal_nan=True)
