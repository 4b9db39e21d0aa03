"""Six-component VTK tensors in either common order, and files with several tensor-sized
arrays (issue 33, item 8). The files are written by VTK itself (vtkXMLImageDataWriter,
vtkDataSetWriter), as simulation tools write them."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

vtk = pytest.importorskip("vtk")
pytest.importorskip("pyvista")
from vtk.util.numpy_support import numpy_to_vtk  # noqa: E402

ROWS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))  # xx, xy, xz, yy, yz, zz
VTK = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))  # xx, yy, zz, xy, yz, xz


@pytest.fixture(scope="module")
def loop():
    return datasets.disclination_loop(n=20)


def _write(ds, path, arrays, legacy=False):
    """An image of ``ds``'s grid with named point arrays (columns of Q), written by VTK."""
    x, y, z = (ds[c].values for c in "xyz")
    img = vtk.vtkImageData()
    img.SetDimensions(len(x), len(y), len(z))
    img.SetOrigin(x[0], y[0], z[0])
    img.SetSpacing(x[1] - x[0], y[1] - y[0], z[1] - z[0])
    for name, cols in arrays.items():
        a = numpy_to_vtk(np.ascontiguousarray(cols.reshape(len(x) * len(y) * len(z), -1)), deep=1)
        a.SetName(name)
        img.GetPointData().AddArray(a)
    w = vtk.vtkDataSetWriter() if legacy else vtk.vtkXMLImageDataWriter()
    w.SetFileName(str(path))
    w.SetInputData(img)
    if legacy:
        w.SetFileTypeToBinary()
    else:
        w.SetDataModeToAppended()
    assert w.Write() == 1
    return path


def _columns(Q, order):
    return np.stack([Q[..., i, j] for i, j in order], -1).astype(np.float32)


@pytest.mark.parametrize("legacy", [False, True])
def test_row_order_is_found_and_named(loop, tmp_path, legacy):
    Q = loop["Q"].values  # (z, y, x, 3, 3): VTK's x-fastest point order
    path = _write(
        loop, tmp_path / ("rows.vtk" if legacy else "rows.vti"), {"Q": _columns(Q, ROWS)}, legacy
    )
    with pytest.warns(hs.HyperseedWarning, match="row order xx, xy, xz, yy, yz, zz"):
        back = hs.open(path)
    np.testing.assert_allclose(back["Q"].values, Q, atol=1e-6)
    assert len(back.hyperseed.defects()) == len(loop.hyperseed.defects()) == 1  # the loop is kept
    same = hs.open(path, order="rows")  # said: no warning needed
    np.testing.assert_allclose(same["Q"].values, Q, atol=1e-6)


def test_vtk_order_is_read_silently(loop, tmp_path, recwarn):
    Q = loop["Q"].values
    back = hs.open(_write(loop, tmp_path / "vtk.vti", {"tensor": _columns(Q, VTK)}))
    np.testing.assert_allclose(back["Q"].values, Q, atol=1e-6)
    assert not [w for w in recwarn if issubclass(w.category, hs.HyperseedWarning)]


def test_an_array_traceless_in_neither_order_is_refused(loop, tmp_path):
    cols = _columns(loop["Q"].values, VTK)
    cols[..., 2] = 0.3 * np.sin(np.arange(cols.shape[0]))[:, None, None]  # zz: not Q
    path = _write(loop, tmp_path / "neither.vti", {"Q": cols})
    with pytest.raises(hs.FieldError, match="both common orders.*order='vtk' or order='rows'"):
        hs.open(path)


def test_two_tensor_arrays_must_be_named(loop, tmp_path):
    Q = loop["Q"].values
    path = _write(loop, tmp_path / "two.vti", {"Qtensor": _columns(Q, VTK),
                                               "stress": Q.reshape(*Q.shape[:3], 9)})  # fmt: skip
    with pytest.raises(hs.FieldError, match=r"2 arrays could be Q \('Qtensor', 'stress'.*array="):
        hs.open(path)
    back = hs.open(path, array="Qtensor")
    np.testing.assert_allclose(back["Q"].values, Q, atol=1e-6)
