"""Calls that return nothing because of their parameters say why, and messages that named a
fix the call does not take (issue 33, item 14)."""

import numpy as np
import pytest
import xarray as xr

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.field.container import from_arrays, uniaxial_q


@pytest.fixture(scope="module")
def loop():
    return datasets.disclination_loop(n=24)


@pytest.mark.parametrize(
    "options, match",
    [({"region": ("slab", "z", 5.0, 0.1)}, r"slab z = 5 \+- 0.05 holds no node.*spans"),
     ({"region": ("box", (2, 3), (2, 3), (2, 3))}, r"box x in \[2, 3\].*holds no node"),
     ({"near": 1e-9}, r"near=1e-09 .* less than the spacing")],
)  # fmt: skip
def test_an_empty_region_warns_with_the_reason(loop, options, match):
    hs.pipeline.forget()
    with pytest.warns(hs.HyperseedWarning, match=match):
        lines = loop.hyperseed.hyperstreamlines(**options)
    assert len(lines) == 0


def test_a_field_without_lines_warns_and_names_the_regions_that_draw():
    x = np.linspace(0.0, 1.0, 16)
    n = np.zeros((16, 16, 16, 3))
    n[..., 0] = 1.0
    uniform = from_arrays(uniaxial_q(n, 0.5), x=x, y=x, z=x)
    with pytest.warns(hs.HyperseedWarning, match="no resolved disclination lines.*region='all'"):
        assert len(uniform.hyperseed.hyperstreamlines()) == 0
    assert len(uniform.hyperseed.hyperstreamlines(region="all")) > 0


def test_3d_spacing_below_a_cell_does_not_suggest_force(loop):
    with pytest.raises(hs.ParameterError, match="below half a grid cell") as err:
        loop.hyperseed.hyperstreamlines(spacing=1e-4)
    assert "force" not in str(err.value)
    with pytest.raises(hs.ParameterError, match="force=True lets a 2-D placement"):
        loop.hyperseed.hyperstreamlines(spacing=1e-4, force=True)  # (was a 43 GiB MemoryError)


def test_3d_five_component_netcdf_is_read(loop, tmp_path):
    Q = loop["Q"]
    names = ("Qxx", "Qxy", "Qxz", "Qyy", "Qyz")
    index = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2))
    five = xr.Dataset({k: Q.isel(i=i, j=j, drop=True) for k, (i, j) in zip(names, index)})
    five.transpose("x", "y", "z").to_netcdf(tmp_path / "five.nc")  # as Fortran codes store it
    back = hs.open(tmp_path / "five.nc")
    assert back["Q"].dims == ("z", "y", "x", "i", "j")
    np.testing.assert_allclose(back["Q"].values, Q.values, atol=1e-12)
    assert len(back.hyperseed.defects()) == 1
