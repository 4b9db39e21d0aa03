"""The 3-D explorer: slice planes, lines, isosurface and time, scripted and through its controls."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

pytest.importorskip("pyvista")
pytest.importorskip("ipywidgets")
pytest.importorskip("trame_pyvista")
from hyperseed_nb.widget import Explorer3D  # noqa: E402

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def quench():
    return hs.sources.simulate3d.quench3d(n=24, times=(10.0, 40.0), rng=2)


def test_explorer_dispatches_3d_and_shows_lines_and_planes(quench):
    ex = hs.Explorer(quench, window_size=(240, 240))
    assert isinstance(ex, Explorer3D)
    actors = set(ex.plotter.renderer.actors)
    assert {"disclinations", "plane_x", "plane_y", "plane_z", "tubes_z"} <= actors
    beta = ex._shown["disclinations"].point_data["beta"]
    assert 0 <= beta.min() and beta.max() <= 180
    assert "spanning" in ex.status or "loop" in ex.status
    # the beta bar's labels go below it, so VTK's title cannot cover the middle one
    bar = ex.plotter.scalar_bars["beta (deg)"]
    assert bar.GetOrientation() == 0 and bar.GetTextPosition() == bar.PrecedeScalarBar
    ex.close()


def test_moving_hiding_planes_and_time(quench):
    ex = Explorer3D(quench, window_size=(200, 200))
    before = ex._shown["tubes_z"]
    ex.set(z=0.5)
    moved = ex._shown["tubes_z"]
    assert moved is not before
    assert np.allclose(ex._shown["plane_z"].points[:, 2], quench.z.values[12])
    ex.set(z=float(quench.z[0]))  # back to a position seen: the cached meshes
    assert ex._shown["tubes_z"] is before
    ex.set(x=None)
    assert "plane_x" not in ex.plotter.renderer.actors
    length0 = ex.pipeline.defects(0).total_length
    ex.set(time=1)
    assert ex.pipeline.defects(1).total_length < length0  # the lines coarsen
    ex.set(isosurface=0.3, slice_content="glyphs")
    assert "glyphs_z" in ex.plotter.renderer.actors and "tubes_z" not in ex.plotter.renderer.actors
    with pytest.raises(hs.ParameterError, match="outside"):
        ex.set(z=5.0)
    with pytest.raises(TypeError, match="Valid"):
        ex.set(colour="red")
    assert ex.time_index == 1  # a refused change changes nothing
    ex.close()


def test_controls_drive_the_scene_and_export(quench, tmp_path):
    ex = Explorer3D(quench, window_size=(200, 200))
    ex.widget()
    c = ex.controls
    assert {"x", "y", "z", "show_x", "spacing", "time", "iso", "status"} <= set(c)
    c["show_y"].value = False
    assert "plane_y" not in ex.plotter.renderer.actors
    c["show_y"].value = True
    c["y"].value = float(quench.y[10])
    assert np.allclose(ex._shown["plane_y"].points[:, 1], quench.y.values[10])
    c["show_defects"].value = False
    assert "disclinations" not in ex.plotter.renderer.actors
    paths = ex.export_vtk(tmp_path / "v")
    assert any(p.name == "disclination_lines.vtp" for p in paths)
    assert ex.view_url is not None
    ex.close()


def test_one_explorer_refuses_what_the_field_does_not_draw():
    ex = hs.widget.Explorer(datasets.twist_line(n=16), window_size=(120, 120))
    assert ex is not None and "disclinations" in ex.plotter.renderer.actors
    with pytest.raises(hs.ParameterError, match="show_out_of_plane.*3-D"):
        ex.set(show_out_of_plane=False)
    ex.close()
    with pytest.raises(hs.ParameterError, match="isosurface.*2-D"):
        hs.widget.Explorer(datasets.two_defect_disk().isel(t=-1), isosurface=0.3)


def test_hyperstreamlines_and_region_controls(quench):
    ex = Explorer3D(quench, window_size=(200, 200))
    assert "streamtubes" in ex.plotter.renderer.actors  # the default: lines near the lines
    near = ex._shown["streamtubes"].n_points
    ex.widget()
    c = ex.controls
    c["region"].value = "slab"
    assert ex.options.region[0] == "slab" and ex.options.region[1] == "z"
    slab = ex._shown["streamtubes"]
    zs = quench.z.values
    half = 0.5 * ex.options.region[3]
    assert np.abs(slab.points[:, 2] - ex.options.region[2]).max() <= half + 0.2 * (zs[-1] - zs[0])
    c["slab_width"].value = 0.1
    assert ex.options.region[3] == pytest.approx(0.1 * (zs[-1] - zs[0]))
    c["region"].value = "near-lines"
    c["near"].value = 3.0
    assert ex.options.near == pytest.approx(3.0 * quench.attrs["l_n"])
    assert ex._shown["streamtubes"].n_points < near  # a thinner tube of lines
    c["show_lines"].value = False
    assert "streamtubes" not in ex.plotter.renderer.actors
    ex.close()


def test_trails_of_the_lines_through_time():
    q = hs.sources.simulate3d.quench3d(n=32, times=(8.0, 10.0, 12.0), rng=3)
    tracks = q.hyperseed.track()
    long = [k for k in range(tracks.n_trajectories) if len(tracks.trajectory(k)["t"]) == 3]
    assert long  # lines followed through all three snapshots
    ex = Explorer3D(q, time=2, window_size=(200, 200), show_trails=True, show_lines=False)
    trail = ex._shown["trails"]
    assert trail.n_cells >= len(long) and trail.n_points >= 3 * len(long)
    ex.set(show_trails=False)
    assert "trails" not in ex.plotter.renderer.actors
    ex.close()
