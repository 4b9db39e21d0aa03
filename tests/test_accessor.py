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
