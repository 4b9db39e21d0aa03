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
        "print(json.dumps([before, lam.round(6).tolist(), type(E._eig_batch).__name__,"
        " type(E._eig3_fast).__name__, numba.config.CACHE_DIR != '']))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    before, lam, batch, helper, cached = json.loads(out.stdout.strip().splitlines()[-1])
    assert before == []
    assert lam == [[0.2, -0.05, -0.15]]
    # the stand-ins were rebound to numba's dispatchers (the parallel one behind its lock)
    assert batch == "_Serialised" and helper == "CPUDispatcher" and cached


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
