"""The 3-D Landau-de Gennes simulator: the Saturn ring and a coarsening quench."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb.sources.simulate3d import quench3d


def test_saturn_ring_radius_and_type():
    ds = hs.datasets.saturn_ring()
    R = float(ds.attrs["colloid_radius"])
    c = np.asarray(ds.attrs["colloid_centre"])
    lines = ds.hyperseed.defects()
    assert len(lines) == 1 and lines.kind[0] == "loop" and lines.closed[0]
    p = lines.line(0) - c
    rho = np.hypot(p[:, 0], p[:, 1])
    # the known Saturn ring: in the equatorial plane, just outside the colloid
    # (1.1-1.3 R in the literature for small colloids); here 1.07 R at R = 9.3 l_n
    assert 1.03 * R < rho.mean() < 1.3 * R
    assert rho.std() < 0.05 * R and np.abs(p[:, 2]).max() < 0.1 * R
    # a -1/2 wedge line: Omega antiparallel to T
    assert lines.mean_beta[0] > 165
    assert lines.lengths[0] == pytest.approx(2 * np.pi * rho.mean(), rel=0.08)
    # the colloid is masked out and its anchoring is radial on the surface
    assert not ds["mask"].values[tuple(np.rint(c / ds.attrs["h"]).astype(int))[::-1]]


def test_quench_lines_coarsen():
    ds = quench3d(n=32, times=(10.0, 20.0, 60.0), rng=3)
    assert ds["Q"].dims == ("t", "z", "y", "x", "i", "j") and ds.attrs["periodic"] == 1
    per = [lines.total_length for lines in ds.hyperseed.defects()]
    assert per[0] > 0 and per[-1] < per[0]
    for lines in ds.hyperseed.defects():
        # periodic: every line closes (a loop, or a line spanning the box through the wrap)
        assert lines.closed.all() and set(lines.kind) <= {"loop", "spanning"}


def test_simulator_refuses_bad_sizes():
    with pytest.raises(hs.ParameterError, match="n must be"):
        quench3d(n=4)
    with pytest.raises(hs.ParameterError, match="256"):
        quench3d(n=1000)
    with pytest.raises(hs.ParameterError, match="times"):
        quench3d(n=16, times=(5.0, 1.0))
    with pytest.raises(hs.ParameterError, match="radius_cells"):
        hs.datasets.saturn_ring(n=32, radius_cells=20, cache=False)
