"""Inputs built by hand: big-endian and narrow floats, snapshot times, plane positions
(issue 33, items 10 and 14)."""

import numpy as np
import pytest
import xarray as xr

import hyperseed_nb as hs
from hyperseed_nb import datasets


def test_big_endian_and_float16_q_are_converted_not_refused():
    pair = datasets.wedge_pair(n=16)
    big = xr.Dataset({"Q": (pair["Q"].dims, pair["Q"].values.astype(">f8"))}, coords=pair.coords)
    lines = big.hyperseed.defects()
    assert len(lines) == len(pair.hyperseed.defects()) == 2
    assert big["Q"].dtype == np.dtype(">f8")  # the user's Dataset is left as it was
    disk = datasets.two_defect_disk().isel(t=-1)
    half = disk.copy()
    half["Q"] = half["Q"].astype(np.float16)  # float16 round-off is not a trace
    assert len(half.hyperseed.defects()) == 2


@pytest.mark.parametrize(
    "times, match",
    [((40.0, 20.0, 10.0, 5.0), "not increasing"), ((10.0, 10.0, 20.0, 40.0), "repeats"),
     ((10.0, np.nan, 20.0, 40.0), "NaN")],
)  # fmt: skip
def test_snapshot_times_must_be_increasing_and_finite(times, match):
    series = datasets.many_defect_square().assign_coords(t=list(times))
    with pytest.raises(hs.FieldError, match=match):
        series.hyperseed.track()


def test_slice_takes_one_number():
    pair = datasets.wedge_pair(n=16)
    with pytest.raises(hs.ParameterError, match="one coordinate"):
        pair.hyperseed.slice(z=[0.5])
