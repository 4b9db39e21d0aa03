import json
import subprocess
import sys

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets


def test_import_does_not_load_rendering_stack():
    code = (
        "import sys, json, hyperseed_nb, xarray as xr;"
        "import numpy as np;"
        "assert hasattr(xr.Dataset, 'hyperseed');"
        "print(json.dumps(sorted(m for m in sys.modules "
        "if m.split('.')[0] in ('pyvista','vtk','vtkmodules','trame','ipywidgets','matplotlib'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_import_leaves_numba_and_scipy_submodules_for_first_use():
    """``import hyperseed_nb`` stays light (numba alone takes ~0.2 s); the first kernel
    call loads numba and compiles (or reads) the real kernels, which then run in parallel."""
    code = (
        "import sys, json, hyperseed_nb as hs;"
        "heavy = ('numba', 'scipy.ndimage', 'scipy.spatial', 'scipy.interpolate', 'scipy.fft');"
        "before = sorted(m for m in heavy if m in sys.modules);"
        "import importlib, numpy as np; E = importlib.import_module('hyperseed_nb.field.eigen');"
        "lam, V = E.eigh3(np.diag([0.2, -0.05, -0.15])[None]);"
        "import numba;"
        "print(json.dumps([before, lam.round(6).tolist(), type(E._eig_blocks).__name__,"
        " type(E._eig3_fast).__name__, numba.config.CACHE_DIR != '']))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    before, lam, batch, helper, cached = json.loads(out.stdout.strip().splitlines()[-1])
    assert before == []
    assert lam == [[0.2, -0.05, -0.15]]
    # the stand-ins were rebound to numba's dispatchers
    assert batch == helper == "CPUDispatcher" and cached


def test_accessor_delegates_and_validates():
    ds = datasets.analytic_defects(n=24)
    e = ds.hyperseed.eigen()
    np.testing.assert_allclose(e["eigenvalues"].values, hs.eigen(ds)["eigenvalues"].values)
    assert ds.hyperseed.grid.nx == 24
    s = ds.hyperseed.summary()
    assert s["shape"]["x"] == 24 and 0 < s["S_mean"] <= 0.6
    bad = ds.copy()
    bad["Q"] = bad["Q"] + 1.0  # adds a trace
    with pytest.raises(hs.FieldError, match="traceless"):
        bad.hyperseed.eigen()


def test_prepared_pipeline_follows_every_change_to_the_field():
    """The accessor keeps the prepared stages of an unchanged field; any change (the
    numbers in place, a replaced variable, an attribute) is a new field, and nothing
    handed out can alter what is kept."""
    ds = datasets.analytic_defects([(0.3, 0.5)], [0.5], n=64, l_n=0.03)
    acc = ds.hyperseed
    first = acc.defects()
    assert acc.stages() is ds.hyperseed.stages()  # kept while unchanged, by content
    np.testing.assert_allclose(first.positions, [[0.3, 0.5]], atol=0.02)

    first.positions[:] = 0.0  # the caller's copy, not the kept one
    first.charges[:] = 7.0
    again = acc.defects()
    np.testing.assert_allclose(again.positions, [[0.3, 0.5]], atol=0.02)
    assert again.charges.tolist() == [0.5]

    moved = datasets.analytic_defects([(0.7, 0.4)], [-0.5], n=64, l_n=0.03)
    ds["Q"].values[...] = moved["Q"].values  # in place: same objects, new numbers
    d = acc.defects()
    np.testing.assert_allclose(d.positions, [[0.7, 0.4]], atol=0.02)
    assert d.charges.tolist() == [-0.5]

    r1 = acc.template()
    ds.attrs["l_n"] = 0.06  # the default circle radius is 2.5 l_n
    r2 = ds.hyperseed.template()
    assert r2.vertex_radius == pytest.approx(2 * r1.vertex_radius)

    given = hs.Defects(np.zeros((0, 2)), np.zeros(0))
    ds.hyperseed.seeds(0.1, defects=given)  # defects of the caller's own ...
    assert len(ds.hyperseed.defects().charges) == 1  # ... are not kept for later calls


def test_fingerprint_is_content_and_refuses_what_it_should_not_keep():
    from hyperseed_nb.field.fingerprint import fingerprint

    ds = datasets.analytic_defects([(0.5, 0.5)], [0.5], n=32)
    key = fingerprint(ds)
    assert key is not None and fingerprint(ds.copy(deep=True)) == key
    other = ds.copy(deep=True)
    other["Q"].values[5, 7, 0, 1] = np.nextafter(other["Q"].values[5, 7, 0, 1], 1.0)
    assert fingerprint(other) != key  # one ulp anywhere is a new field
    mirrored = ds.copy(deep=True)
    mirrored["Q"].values[..., 0, 1] *= -1  # two sign bits per node flip: Q_xy and Q_yx
    mirrored["Q"].values[..., 1, 0] *= -1
    assert fingerprint(mirrored) != key
    assert fingerprint(ds.assign_coords(x=ds.x + 1.0)) != key
    long = ds.copy(deep=True)
    long.attrs["weights"] = np.zeros(5000)
    before = fingerprint(long)
    long.attrs["weights"][2500] = 1.0  # (an array's repr elides its middle)
    assert fingerprint(long) != before
    series = xr_concat_t(ds)
    assert fingerprint(series) not in (None, key)  # a small series is kept too
    assert fingerprint(ds.chunk({"x": 16})) is None  # lazy: hashing would compute it


def xr_concat_t(ds):
    import xarray as xr

    return xr.concat([ds, ds], dim="t").assign_coords(t=[0.0, 1.0])
