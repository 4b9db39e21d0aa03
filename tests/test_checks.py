"""The one-pass value checks of validation: the compiled pass and numpy's agree, and a
large field (the compiled path) is refused for the same reasons as a small one."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb.errors import FieldError
from hyperseed_nb.field import checks

pytest.importorskip("numba")


def _field(rng, shape):
    A = rng.normal(size=shape + (3, 3))
    A = 0.5 * (A + np.swapaxes(A, -1, -2))
    return A - np.trace(A, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3


@pytest.mark.parametrize("with_mask", [False, True])
def test_compiled_stats_equal_numpy(with_mask):
    rng = np.random.default_rng(3)
    q = _field(rng, (2, 70, 90))
    q[0, 5, 5, 0, 1] += 0.25  # an asymmetric tensor
    q[1, 60, 80, 2, 2] += 0.5  # a trace
    q[1, 10, 10] *= 40.0  # the peak
    mask = rng.random((70, 90)) > 0.3 if with_mask else None
    if with_mask:
        mask[5, 5] = mask[60, 80] = mask[10, 10] = True
        q[:, ~mask] = np.nan  # outside the mask anything goes
    got = checks._compiled(q, mask)
    ref = checks._numpy(q, mask)
    assert got[0] == ref[0] == 0
    np.testing.assert_allclose(got[1:], ref[1:], rtol=1e-15)
    np.testing.assert_allclose(got[2], 0.25, rtol=1e-12)
    np.testing.assert_allclose(got[3], 0.5 + abs(np.trace(q[1, 60, 80]) - 0.5), rtol=1e-12)


def test_compiled_counts_non_finite_tensors():
    q = _field(np.random.default_rng(4), (80, 80))
    q[3, 4, 0, 0] = np.nan
    q[7, 7, 1, 2] = np.inf
    q[7, 7, 2, 1] = -np.inf  # one tensor, two bad entries
    assert checks._compiled(q, None)[0] == 2
    mask = np.ones((80, 80), bool)
    mask[3, 4] = False
    assert checks._compiled(q, mask)[0] == 1


def _large(Q):
    x = np.linspace(0, 1, Q.shape[1])
    return hs.from_arrays(Q, x=x, y=np.linspace(0, 1, Q.shape[0]))


def test_large_fields_are_refused_as_small_ones():
    import numba  # noqa: F401  (loaded: validation takes the compiled pass)

    good = hs.datasets.analytic_defects(n=96)["Q"].values
    assert good.size // 9 >= checks.COMPILED_MIN
    _large(good)  # valid
    bad = good.copy()
    bad[40, 40, 0, 0] = np.nan
    with pytest.raises(FieldError, match="1 non-finite tensor"):
        _large(bad)
    bad = good.copy()
    bad[10, 20, 0, 1] += 0.1
    with pytest.raises(FieldError, match="asymmetry"):
        _large(bad)
    bad = good.copy()
    bad[10, 20, 1, 1] += 0.1
    with pytest.raises(FieldError, match="trace"):
        _large(bad)
    with pytest.raises(FieldError, match="reaches"):
        _large(good * 1e7)
