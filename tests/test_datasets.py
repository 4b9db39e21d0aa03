import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.errors import ParameterError

from .winding import count_defects, plaquette_charges


def _counts(ds):
    mask = ds["mask"].values if "mask" in ds else None
    periodic = bool(ds.attrs.get("periodic", 0))
    return [count_defects(q, periodic=periodic, mask=mask) for q in ds["Q"].values]


def test_uniform_disk():
    ds = datasets.uniform_disk()
    assert ds.attrs["l_n"] == pytest.approx(0.02)
    assert ds["x"].values[-1] - ds["x"].values[0] > 1.0
    assert ds["mask"].sum() > 0.7 * ds["mask"].size * np.pi / 4
    assert _counts(ds) == [(0, 0)] * ds.sizes["t"]


def test_two_defect_disk():
    ds = datasets.two_defect_disk()
    assert ds.attrs["l_n"] == pytest.approx(0.02)
    assert _counts(ds) == [(2, 0)] * ds.sizes["t"]


@pytest.mark.slow
def test_many_defect_square_and_cache(tmp_path):
    ds = datasets.many_defect_square(cache=tmp_path)
    assert ds.attrs["l_n"] == pytest.approx(0.008)
    counts = _counts(ds)
    assert all(p == m for p, m in counts)  # periodic: total charge 0
    assert counts[-1][0] + counts[-1][1] >= 10
    totals = [p + m for p, m in counts]
    assert totals == sorted(totals, reverse=True)  # coarsening
    again = datasets.many_defect_square(cache=tmp_path)  # loads from disk
    np.testing.assert_array_equal(again["Q"].values, ds["Q"].values)
    assert again.attrs["l_n"] == ds.attrs["l_n"]


def test_damaged_or_unwritable_cache_simulates_once(tmp_path, monkeypatch):
    """A truncated cache file is simulated again and replaced (no BadZipFile); a cache
    that cannot be written warns and simulates once, not twice."""
    import hyperseed_nb.sources.datasets as D

    runs = []
    real = D.simulate
    monkeypatch.setattr(D, "simulate", lambda **kw: runs.append(1) or real(**kw))
    first = datasets.uniform_disk(cache=tmp_path)
    (path,) = tmp_path.glob("*.npz")
    path.write_bytes(path.read_bytes()[:300])  # a truncated write
    with pytest.warns(hs.HyperseedWarning, match="damaged"):
        again = datasets.uniform_disk(cache=tmp_path)
    np.testing.assert_array_equal(again["Q"].values, first["Q"].values)
    loaded = datasets.uniform_disk(cache=tmp_path)  # the file was replaced: it loads
    np.testing.assert_array_equal(loaded["Q"].values, first["Q"].values)
    assert len(runs) == 2 and [p.name for p in tmp_path.iterdir()] == [path.name]
    blocked = tmp_path / "a_file"
    blocked.write_text("not a folder")
    with pytest.warns(hs.HyperseedWarning, match="not writable.*HYPERSEED_NB_CACHE"):
        datasets.uniform_disk(cache=blocked / "sub")
    assert len(runs) == 3


def test_analytic_defects_ground_truth():
    ds = datasets.analytic_defects([(0.25, 0.5), (0.75, 0.5)], [0.5, -0.5], n=64)
    np.testing.assert_allclose(ds.attrs["defect_charge"], [0.5, -0.5])
    assert count_defects(ds["Q"].values) == (1, 1)
    ds = datasets.analytic_defects([(0.503, 0.497)], [1.0], n=64)
    assert plaquette_charges(ds["Q"].values).sum() == 1.0
    ds = datasets.analytic_defects([(0.5, 0.5)], [0.5], n=65, core="biaxial", S0=0.6)
    w = ds.hyperseed.westin()
    assert float(w["c_p"].max()) == pytest.approx(0.6, abs=1e-12)  # oblate centre
    assert float(w["c_l"].values[32, 32]) == pytest.approx(0.0, abs=1e-12)


def test_analytic_bad_input():
    with pytest.raises(ParameterError, match="same length"):
        datasets.analytic_defects([(0.5, 0.5)], [0.5, 0.5])
    with pytest.raises(ParameterError, match="multiples of 1/2"):
        datasets.analytic_defects([(0.5, 0.5)], [0.3])
    with pytest.raises(ParameterError, match="Unknown core"):
        datasets.analytic_defects(core="hollow")
