"""Defects through time: trajectories, events and the coarsening exponent."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

pytest.importorskip("pandas")


def _moving_pair(v=0.02, n_t=6):
    """A +1/2 and a -1/2 approaching at speed v each, then gone (annihilated)."""
    qs = []
    for k in range(n_t):
        d = datasets.analytic_defects([(0.3 + v * k, 0.5), (0.7 - v * k, 0.5)], [0.5, -0.5], n=64)
        qs.append(d["Q"].values)
    qs.append(datasets.analytic_defects([], [], n=64)["Q"].values)
    x = d.x.values
    return hs.from_arrays(np.stack(qs), x=x, y=x, t=np.arange(n_t + 1.0), l_n=0.02)


def test_a_pair_moving_at_a_known_speed_then_annihilating():
    ds = _moving_pair()
    tr = ds.hyperseed.track()
    assert tr.n_trajectories == 2
    table = tr.table
    assert list(table.columns[:5]) == ["trajectory", "t", "x", "y", "charge"]
    for k in range(2):
        traj = tr.trajectory(k)
        assert len(traj["t"]) == 6 and len(set(traj["charge"])) == 1
        speed = np.polyfit(traj["t"], traj["x"], 1)[0]
        assert speed == pytest.approx(0.02 if traj["charge"][0] > 0 else -0.02, abs=2e-3)
    ev = tr.events
    assert ev["event"].tolist() == ["annihilation"]
    assert ev["t"].iloc[0] == 6.0 and ev["x"].iloc[0] == pytest.approx(0.5, abs=0.02)
    assert "annihilation" in repr(tr)


def test_quench_coarsens_with_an_exponent():
    square = datasets.many_defect_square(times=(10.0, 20.0, 40.0, 80.0))
    tr = square.hyperseed.track()
    nu, _ = tr.coarsening()
    assert np.all(np.diff(tr.counts) <= 0) and 0.3 < nu < 2.0
    assert (tr.events["event"] == "annihilation").sum() >= 1
    pytest.importorskip("matplotlib")
    ax = tr.plot()
    assert ax.get_xscale() == "log" and len(ax.get_lines()) == 2


def test_3d_lines_tracked_by_centroid():
    q = hs.sources.simulate3d.quench3d(n=32, times=(8.0, 12.0, 20.0), rng=3)
    tr = q.hyperseed.track()
    table = tr.table
    assert {"trajectory", "t", "x", "y", "z", "kind", "length", "beta"} <= set(table.columns)
    assert tr.lengths[0] > tr.lengths[-1]
    assert set(tr.events["event"]) <= {"collapse", "creation", "shrinkage", "disappearance"}
    assert len(tr.events) >= 1


def test_track_needs_time():
    with pytest.raises(hs.FieldError, match="snapshots"):
        datasets.two_defect_disk().isel(t=-1).hyperseed.track()
    with pytest.raises(hs.ParameterError, match="max_distance"):
        _moving_pair().hyperseed.track(max_distance=-1)


def test_trails_drawn_in_plots_and_the_explorer():
    pytest.importorskip("pyvista")
    ds = _moving_pair()
    on = hs.plot(ds, time=5, window_size=(300, 300), show_trails=True, method="glyphs").to_numpy()
    off = hs.plot(ds, time=5, window_size=(300, 300), method="glyphs").to_numpy()
    assert np.mean(np.abs(on.astype(int) - off.astype(int)) > 40) > 0.0005
    pytest.importorskip("trame_pyvista")
    ex = hs.Explorer(ds, time=5, window_size=(200, 200), show_trails=True)
    trail = ex.meshes[0]["trails"]
    assert trail.n_cells == 2 and trail.n_points == 12  # two trajectories of six snapshots
    ex.close()
