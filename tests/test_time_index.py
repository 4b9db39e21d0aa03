"""A snapshot index out of range is refused everywhere, never wrapped around."""

import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets


def test_out_of_range_time_is_refused():
    series = datasets.many_defect_square()  # 4 snapshots
    st = hs.stages_of(series)
    assert st.index_of(-1) == 3 and st.index_of(2) == 2
    for bad in (4, 99, 20, -5):
        with pytest.raises(hs.ParameterError, match="out of range"):
            st.index_of(bad)
    with pytest.raises(hs.ParameterError, match="out of range"):
        series.hyperseed.plot(time=99)
    with pytest.raises(hs.ParameterError, match="snapshot index"):
        st.index_of(float("nan"))


def test_the_explorer_refuses_it_and_keeps_its_state():
    pytest.importorskip("pyvista")
    ex = hs.Explorer(datasets.many_defect_square(), window_size=(100, 100))
    with pytest.raises(hs.ParameterError, match="out of range"):
        ex.set(time=99)
    with pytest.raises(hs.ParameterError):
        ex.set(spacing=30.0)  # larger than the domain: refused ...
    assert ex.set(time=2)["total"] >= 0 and ex.time_index == 2  # ... and nothing sticks
    ex.close()


def test_a_dask_chunk_wholly_outside_the_mask_is_fine():
    """Issue 33, item 4: chunks of a disk's corners hold no point inside the mask."""
    pytest.importorskip("dask.array")
    import numpy as np

    ds = datasets.two_defect_disk().isel(t=-1)
    lazy = ds.chunk({"x": 40, "y": 40}).hyperseed.defects()
    np.testing.assert_allclose(lazy.positions, ds.hyperseed.defects().positions)
