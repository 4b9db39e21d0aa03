import numpy as np
import pytest
import xarray as xr

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.io import open_field


@pytest.fixture(scope="module")
def field():
    return datasets.analytic_defects([(0.3, 0.5), (0.7, 0.5)], [0.5, -0.5], n=40, disk=True)


def test_netcdf_roundtrip_with_Q_and_components(field, tmp_path):
    pytest.importorskip("netCDF4")
    f = field.copy()
    f["mask"] = f["mask"].astype("int8")  # netCDF has no bool
    f.attrs = {"l_n": 0.02}
    f.to_netcdf(tmp_path / "q.nc")
    back = open_field(tmp_path / "q.nc")
    np.testing.assert_allclose(back["Q"].values, field["Q"].values)
    assert back["mask"].dtype == bool and back.attrs["l_n"] == 0.02
    Q = field["Q"].values
    comps = xr.Dataset(
        {
            n: (("y", "x"), Q[..., i, j])
            for n, (i, j) in {
                "Qxx": (0, 0),
                "Qxy": (0, 1),
                "Qxz": (0, 2),
                "Qyy": (1, 1),
                "Qyz": (1, 2),
            }.items()
        },
        coords={"x": field.x, "y": field.y},
    )
    comps.to_netcdf(tmp_path / "c.nc")
    back = open_field(tmp_path / "c.nc", l_n=0.02)
    np.testing.assert_allclose(back["Q"].values, Q, atol=1e-15)
    # Q stored as (x, y, i, j) is put in the convention's order
    f2 = xr.Dataset(
        {"Q": (("x", "y", "i", "j"), np.swapaxes(Q, 0, 1))}, coords={"x": field.x, "y": field.y}
    )
    f2.to_netcdf(tmp_path / "xy.nc")
    np.testing.assert_allclose(open_field(tmp_path / "xy.nc")["Q"].values, Q)


def test_vtk_roundtrip(field, tmp_path):
    pv = pytest.importorskip("pyvista")
    Q = field["Q"].values
    ny, nx = Q.shape[:2]
    h = float(field.x[1] - field.x[0])
    img = pv.ImageData(dimensions=(nx, ny, 1), spacing=(h, h, 1), origin=(0, 0, 0))
    img.point_data["Q"] = Q.reshape(-1, 9)
    img.save(tmp_path / "q.vti")
    back = open_field(tmp_path / "q.vti", l_n=0.02)
    np.testing.assert_allclose(back["Q"].values, Q, atol=1e-12)
    np.testing.assert_allclose(back.x.values, field.x.values, atol=1e-12)
    assert len(back.hyperseed.defects()) == 2


def test_openqmin_text(field, tmp_path):
    Q = field["Q"].values
    ny, nx = Q.shape[:2]
    rows = []
    for i in range(ny):
        for j in range(nx):
            t = 0 if field["mask"].values[i, j] else -1
            q = Q[i, j]
            rows.append([j, i, 0, q[0, 0], q[0, 1], q[0, 2], q[1, 1], q[1, 2], t, 0.5])
    np.savetxt(tmp_path / "cfg.txt", np.array(rows))
    back = open_field(tmp_path / "cfg.txt", spacing=1 / 39, l_n=0.02)
    m = field["mask"].values
    np.testing.assert_array_equal(back["mask"].values, m)
    np.testing.assert_allclose(back["Q"].values[m], Q[m], atol=1e-12)
    assert len(back.hyperseed.defects()) == 2


def test_bad_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        open_field(tmp_path / "missing.nc")
    (tmp_path / "x.xyz").write_text("1 2 3")
    with pytest.raises(hs.FieldError, match="Unknown field file type"):
        open_field(tmp_path / "x.xyz")
    (tmp_path / "short.txt").write_text("0 0 0 1 2\n")
    with pytest.raises(hs.FieldError, match="at least 8 columns"):
        open_field(tmp_path / "short.txt")
    pytest.importorskip("netCDF4")
    xr.Dataset({"P": ("x", np.zeros(3))}).to_netcdf(tmp_path / "p.nc")
    with pytest.raises(hs.FieldError, match="Qxx, Qxy"):
        open_field(tmp_path / "p.nc")
