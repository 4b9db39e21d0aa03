import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.cli import CASES, main
from hyperseed_nb.evaluate.report import REPORT_METHODS


def _ink(path):
    from PIL import Image

    img = np.asarray(Image.open(path).convert("RGB")).astype(int)
    return float(np.mean(np.any(np.abs(img - 255) > 30, axis=-1)))


@pytest.mark.parametrize("command", [[], ["demo"], ["render"], ["info"], ["warmup"]])
def test_help_for_every_command(command, capsys):
    with pytest.raises(SystemExit) as e:
        main([*command, "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "usage: hyperseed-nb" in out
    expected = {
        (): "render",
        ("demo",): "--out",
        ("render",): "--time",
        ("info",): "--json",
        ("warmup",): "--parts",
    }
    assert expected[tuple(command)] in out


@pytest.fixture(scope="module")
def nc_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "many.nc"
    hs.write_field(datasets.many_defect_square(), path)
    return path


def test_info_lists_defects_per_snapshot(nc_file, capsys):
    assert main(["info", str(nc_file)]) == 0
    out = capsys.readouterr().out
    assert "grid 256 x 256" in out and "l_n = 0.008" in out
    for t, n in ((10, 74), (20, 36), (40, 24), (80, 20)):
        assert f"t = {t}: {n} defects" in out
    assert main(["info", str(nc_file), "--json"]) == 0
    import json

    info = json.loads(capsys.readouterr().out)
    assert [s["defects"] for s in info["snapshots"]] == [74, 36, 24, 20]
    assert all(s["total_charge"] == 0 for s in info["snapshots"])


def test_info_on_an_openqmin_3d_set(tmp_path, capsys):
    f = datasets.two_defect_disk().isel(t=-1)
    import xarray as xr

    cube = xr.Dataset(
        {"Q": (("z", "y", "x", "i", "j"), np.stack([f["Q"].values] * 3))},
        coords={"x": f.x, "y": f.y, "z": float(f.x[1] - f.x[0]) * np.arange(3)},
    )
    hs.io.write_openqmin(cube, tmp_path / "cube", ranks=(2, 1, 3))
    assert main(["info", str(tmp_path / "cube"), "--l-n", "2", "--z", "0"]) == 0
    out = capsys.readouterr().out
    assert "2 defects (2 x +0.5; total +1)" in out and "3-D lattice" in out
    # without --z: the whole lattice, whose two +1/2 point defects stack into wedge lines
    assert main(["info", str(tmp_path / "cube"), "--l-n", "2", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    snap = info["snapshots"][0]
    assert info["grid"][2] == 3 and snap["lines"] == 2 and snap["kinds"] == ["open", "open"]
    assert snap["mean_beta"] == pytest.approx([0, 0], abs=5)


@pytest.mark.render
def test_render_3d_png_and_line_vtk(tmp_path, capsys):
    pv = pytest.importorskip("pyvista")
    path = tmp_path / "loop.nc"
    hs.io.write_field(datasets.twist_loop(n=24), path)
    png = tmp_path / "out" / "loop.png"
    assert main(["render", str(path), "-o", str(png), "--size", "240", "--vtk", "--no-slices"]) == 0
    assert png.exists() and "wrote" in capsys.readouterr().out
    lines = pv.read(tmp_path / "out" / "loop_vtk" / "disclination_lines.vtp")
    assert lines.n_cells == 1 and {"tangent", "omega", "beta"} <= set(lines.point_data)
    assert np.mean(lines.point_data["beta"]) == pytest.approx(90, abs=5)  # a twist loop
    assert not (tmp_path / "out" / "loop_vtk" / "tubes_z.vtp").exists()  # --no-slices
    tubes = pv.read(tmp_path / "out" / "loop_vtk" / "streamtubes.vtp")  # the 3-D lines' tubes
    assert tubes.n_points > 0
    bare = tmp_path / "bare" / "loop.png"
    args = ["render", str(path), "-o", str(bare), "--size", "200", "--vtk"]
    assert main([*args, "--no-hyperstreamlines"]) == 0
    assert bare.exists() and not (tmp_path / "bare" / "loop_vtk" / "streamtubes.vtp").exists()


@pytest.mark.render
def test_render_png_all_snapshots_and_vtk(nc_file, tmp_path, capsys):
    one = tmp_path / "one.png"
    assert main(["render", str(nc_file), "-o", str(one), "--size", "300"]) == 0
    assert one.exists() and _ink(one) > 0.05
    paper = tmp_path / "paper.png"  # --no-fill: the paper's method, a different picture
    assert main(["render", str(nc_file), "-o", str(paper), "--size", "300", "--no-fill"]) == 0
    assert abs(_ink(paper) - _ink(one)) > 0.01
    frames = tmp_path / "frames"
    args = ["render", str(nc_file), "--time", "all", "-o", str(frames), "--size", "200"]
    assert main([*args, "--vtk", "--method", "boundary", "-q"]) == 0
    pngs = sorted(frames.glob("frame_*.png"))
    assert len(pngs) == 4 and all(_ink(p) > 0.02 for p in pngs)
    vtk = sorted(p.name for p in (frames / "frame_0003_vtk").iterdir())
    assert vtk == ["defects.vtp", "field.vti", "lines.vtp", "template.vtp", "tubes.vtp"]
    import pyvista as pv

    assert pv.read(frames / "frame_0003_vtk" / "defects.vtp").n_points == 20
    # the glyph view exports the glyphs it draws
    g = tmp_path / "glyphs.png"
    assert main(["render", str(nc_file), "-o", str(g), "--method", "glyphs", "--vtk"]) == 0
    assert pv.read(tmp_path / "glyphs_vtk" / "glyphs.vtp").n_points > 0
    assert not (tmp_path / "glyphs_vtk" / "lines.vtp").exists()
    # the last and first snapshots differ (74 -> 20 defects)
    a = np.asarray(pv.read(frames / "frame_0000_vtk" / "defects.vtp").n_points)
    assert a == 74


def test_bad_files_and_options(tmp_path, nc_file, capsys):
    assert main(["info", str(tmp_path / "missing.nc")]) == 2
    assert "No such file" in capsys.readouterr().err
    (tmp_path / "notes.md").write_text("hello")
    assert main(["info", str(tmp_path / "notes.md")]) == 2
    assert "Supported formats" in capsys.readouterr().err
    assert main(["render", str(nc_file), "--time", "7", "-o", str(tmp_path / "x.png")]) == 2
    assert "4 snapshot" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["render", str(nc_file)])  # -o is required


@pytest.mark.render
@pytest.mark.slow  # the whole demo: three cases, every method, the report
def test_demo_command_writes_the_report(tmp_path):
    """The README's main job, through the installed console script."""
    out = tmp_path / "demo"
    exe = [sys.executable, "-m", "hyperseed_nb.cli"]
    r = subprocess.run(
        [*exe, "demo", "--out", str(out), "--panel", "250", "-q"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    for name in CASES:
        assert _ink(out / f"{name}.png") > 0.02
        assert _ink(out / f"{name}_template.png") > 0.02  # axes, curves, defects
        assert f"- {name}:" in r.stdout
    with (out / "metrics.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {(r["case"], r["method"]) for r in rows} == {
        (c, m) for c in CASES for m in REPORT_METHODS
    }
    assert all(float(r["reversals"]) == 0 for r in rows)
    page = (out / "index.html").read_text()
    for name in CASES:
        assert f"src='{name}.png'" in page and f"src='{name}_template.png'" in page
        for m in REPORT_METHODS:
            assert f"<td>{name}</td><td>{m}</td>" in page
    # the numbers back the paper's claim where it holds: topological seeding draws
    # far less overlapping line length than uniform seeding
    by = {(r["case"], r["method"]): r for r in rows}
    for c in CASES:
        paper, filled = by[c, "topological (paper)"], by[c, "topological + fill"]
        assert float(paper["clutter"]) < float(by[c, "uniform"]["clutter"])
        # and the default placement covers the domain without clutter
        assert float(filled["coverage"]) > 0.95 and float(filled["clutter"]) < 0.05
        assert float(filled["coverage"]) >= float(paper["coverage"])


def test_damaged_files_and_bad_options_exit_2_naming_the_file(tmp_path, nc_file, capsys):
    import gzip

    (tmp_path / "bin.txt").write_bytes(bytes(range(256)) * 8)
    (tmp_path / "fake.txt.gz").write_text("not gzip")
    blob = gzip.compress(b"0 0 0 0.1 0 0 0 0 0 0\n" * 200)
    (tmp_path / "cut.txt.gz").write_bytes(blob[: len(blob) // 2])
    for name in ("bin.txt", "fake.txt.gz", "cut.txt.gz"):
        assert main(["info", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err
        assert name in err and "Traceback" not in err
    flat = tmp_path / "flat.nc"
    hs.write_field(datasets.analytic_defects(n=24), flat)
    assert main(["info", str(flat), "--z", "3"]) == 2
    assert "2-D field" in capsys.readouterr().err
    assert main(["render", str(flat), "-o", str(tmp_path / "out.jpg")]) == 2
    assert "PNG" in capsys.readouterr().err and not (tmp_path / "out.jpg").exists()


@pytest.mark.slow  # dask workers, a movie
def test_track_and_movie_commands(tmp_path, capsys):
    pytest.importorskip("pandas")
    pytest.importorskip("distributed")
    pytest.importorskip("imageio")
    path = tmp_path / "sq.nc"
    hs.io.write_field(datasets.many_defect_square(times=(10.0, 40.0)), path)
    assert main(["track", str(path), "-o", str(tmp_path / "tracks.csv")]) == 0
    rows = list(csv.DictReader(open(tmp_path / "tracks.csv")))
    assert set(rows[0]) == {"trajectory", "t", "x", "y", "charge"} and len(rows) > 20
    assert (tmp_path / "tracks_events.csv").exists() and "coarsening" in capsys.readouterr().out
    gif = tmp_path / "run.gif"
    assert main(["movie", str(path), "-o", str(gif), "--workers", "1"]) == 0
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames == 2
    assert main(["track", str(path), "-o", str(tmp_path / "t.txt")]) == 2
    assert main(["movie", str(path), "-o", str(tmp_path / "m.avi")]) == 2
