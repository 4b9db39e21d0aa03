"""The xarray backends engine="openqmin" and engine="hyperseed_vtk" (hyperseed_nb.io.backends)."""

import gzip
import inspect
import io
import json
import pickle

import numpy as np
import pytest
import xarray as xr

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.cli import main
from hyperseed_nb.io import openqmin, vtk
from hyperseed_nb.io.backends import OpenQminBackendEntrypoint, VtkBackendEntrypoint

from .openqmin_layout import saturn_ring_field, site_types, write_like_openqmin

ITERATIONS = (100, 200, 300)


@pytest.fixture(scope="module")
def field():
    return datasets.analytic_defects([(0.3, 0.5), (0.7, 0.5)], [0.5, -0.5], n=40, disk=True)


@pytest.fixture(scope="module")
def saturn():
    return saturn_ring_field(n=24, radius=4.0, ring=1.2)


def _h(field):
    return float(field.x[1] - field.x[0])


def _write_series(field, root, ranks=(2, 1, 1)):
    """Three snapshots (Q scaled 1, 0.8, 0.6, so they differ) of the prefix root / "run"."""
    for k, it in enumerate(ITERATIONS):
        snapshot = field.assign(Q=field["Q"] * (1 - 0.2 * k))
        hs.io.write_openqmin(snapshot, root / f"run_t{it}", ranks=ranks)
    return root / "run"


@pytest.fixture
def reads(monkeypatch):
    """The names of the open-Qmin files parsed, in order."""
    seen = []
    parse = openqmin._load_table

    def spy(path):
        seen.append(path.name)
        return parse(path)

    monkeypatch.setattr(openqmin, "_load_table", spy)
    return seen


# ------------------------------------------------------------------ registration


def test_engines_are_registered_with_their_options():
    engines = xr.backends.list_engines()
    assert isinstance(engines["openqmin"], OpenQminBackendEntrypoint)
    assert isinstance(engines["hyperseed_vtk"], VtkBackendEntrypoint)
    for engine in (OpenQminBackendEntrypoint, VtkBackendEntrypoint):
        params = list(inspect.signature(engine.open_dataset).parameters)[1:]  # (self)
        assert tuple(params) == engine.open_dataset_parameters
        assert engine.description and engine.url.startswith("https://")


# ------------------------------------------------------------------ open-Qmin: the same field


def _openqmin_case(name, field, saturn, root):
    """(path, options) of an open-Qmin save of each kind, written to root."""
    h = _h(field)
    if name == "one rank file":
        return hs.io.write_openqmin(field, root / "one")[0], {"lattice_spacing": h, "l_n": 0.02}
    if name == "plain file":
        Q, m = field["Q"].values, field["mask"].values
        rows = [
            [j, i, 0, *Q[i, j][[0, 0, 0, 1, 1], [0, 1, 2, 1, 2]], 0 if m[i, j] else 1, 0.5]
            for i in range(Q.shape[0])
            for j in range(Q.shape[1])
        ]
        np.savetxt(root / "plain.dat", np.array(rows))
        return root / "plain.dat", {"lattice_spacing": h}
    if name in ("multi-rank prefix", "multi-rank file", "folder", "glob", "gzipped"):
        hs.io.write_openqmin(field, root / "mr", ranks=(2, 3, 1))
        if name == "gzipped":
            for f in sorted(root.glob("mr_*.txt")):
                with open(f, "rb") as src, gzip.open(f"{f}.gz", "wb") as dst:
                    dst.write(src.read())
                f.unlink()
            return root / "mr_x1y0z0.txt.gz", {}
        path = {"multi-rank prefix": "mr", "multi-rank file": "mr_x1y2z0.txt", "folder": "."}
        return root / path.get(name, "mr_x*.txt"), {"lattice_spacing": h}
    if name == "3-D, open-Qmin's layout":
        Q, obj = saturn
        write_like_openqmin(root / "saturn", Q, site_types(obj, (2, 1, 2)), (2, 1, 2))
        return root / "saturn_x1y0z1.txt", {"lattice_spacing": 0.5}
    if name == "3-D series":
        ring = hs.open(_openqmin_case("3-D, open-Qmin's layout", field, saturn, root)[0])
        for it in (7, 9):
            hs.io.write_openqmin(ring, root / f"s3_t{it}", ranks=(1, 1, 2))
        return root / "s3", {}
    assert name == "series"
    return _write_series(field, root), {"lattice_spacing": h, "lattice": (40, 40, 1)}


OPENQMIN_CASES = [
    "one rank file",
    "plain file",
    "multi-rank prefix",
    "multi-rank file",
    "folder",
    "glob",
    "gzipped",
    "3-D, open-Qmin's layout",
    "3-D series",
    "series",
]


@pytest.mark.parametrize("case", OPENQMIN_CASES)
def test_openqmin_engine_gives_what_hs_open_gives(case, field, saturn, tmp_path):
    path, options = _openqmin_case(case, field, saturn, tmp_path)
    ds = xr.open_dataset(path, engine="openqmin", **options)
    want = hs.open(path, **options)
    xr.testing.assert_identical(ds, want)
    xr.testing.assert_identical(hs.io.read_openqmin(path, **options), want)
    assert ("z" in ds.dims) == case.startswith("3-D")
    if case.startswith("3-D"):
        Q, obj = saturn
        np.testing.assert_array_equal(ds["mask"].values, ~obj)
        if case == "3-D series":
            assert ds.sizes["t"] == 2 and ds["t"].values.tolist() == [7, 9]
        else:
            np.testing.assert_array_equal(ds["site_type"].values, site_types(obj, (2, 1, 2)))
            np.testing.assert_allclose(ds.x.values, 0.5 * np.arange(24))
    else:
        m = field["mask"].values
        Q = ds["Q"].values[-1 if "t" in ds.dims else ...]
        scale = 0.6 if case == "series" else 1.0
        np.testing.assert_allclose(Q[m], scale * field["Q"].values[m], atol=1e-8)


def test_openqmin_guesses_its_files(field, tmp_path):
    prefix = _write_series(field, tmp_path)
    (tmp_path / "plain.txt").write_text("0 0 0 0.1 0 0 -0.05 0 0 0.1\n")
    (tmp_path / "empty").mkdir()
    engine = OpenQminBackendEntrypoint()
    yes = [prefix, tmp_path / "run_t200", tmp_path / "run_t100_x1y0z0.txt", tmp_path,
           str(tmp_path / "run_t*_x0*.txt"), tmp_path / "other_x0y0z0.txt.gz"]  # fmt: skip
    no = [tmp_path / "plain.txt", tmp_path / "empty", tmp_path / "nothing", tmp_path / "f.nc",
          tmp_path / "run_*.vti", io.BytesIO(b"0 0 0"), 42, None]  # fmt: skip
    assert [engine.guess_can_open(p) for p in yes] == [True] * len(yes)
    assert [engine.guess_can_open(p) for p in no] == [False] * len(no)
    # without engine=, xarray picks it
    f = tmp_path / "run_t100_x1y0z0.txt"
    xr.testing.assert_identical(xr.open_dataset(f), hs.open(f))


# ------------------------------------------------------------------ open-Qmin: laziness


def test_a_series_reads_a_snapshot_only_when_it_is_selected(field, tmp_path, reads):
    prefix = _write_series(field, tmp_path)
    ds = xr.open_dataset(prefix, engine="openqmin")
    assert reads == ["run_t100_x0y0z0.txt", "run_t100_x1y0z0.txt"]  # the lattice, the mask
    eager = hs.open(prefix)
    reads.clear()
    np.testing.assert_array_equal(ds.isel(t=2)["Q"].values, eager.isel(t=2)["Q"].values)
    assert reads == ["run_t300_x0y0z0.txt", "run_t300_x1y0z0.txt"]
    for sel in [
        {"t": [2, 0], "x": [1, 3], "y": slice(2, 8, 2)},
        {"t": -1, "i": 0, "j": slice(None, None, -1)},
        {"t": slice(0, 0)},
        {"t": 0, "x": 5, "y": [7]},
    ]:
        reads.clear()
        np.testing.assert_array_equal(ds.isel(sel)["Q"].values, eager.isel(sel)["Q"].values)
        assert {f[:8] for f in reads} <= {"run_t300"}  # the first stays in memory
    reads.clear()
    xr.testing.assert_identical(ds.load(), eager)
    assert sorted(f[:8] for f in reads) == ["run_t200"] * 2 + ["run_t300"] * 2
    reads.clear()
    np.testing.assert_array_equal(ds.isel(t=2)["Q"], eager.isel(t=2)["Q"])  # in memory now
    assert reads == []


def test_a_damaged_later_snapshot_is_found_when_read(field, tmp_path):
    prefix = _write_series(field, tmp_path)
    (tmp_path / "run_t300_x1y0z0.txt").write_text("1 2 3\n")
    ds = xr.open_dataset(prefix, engine="openqmin")
    assert ds.isel(t=1)["Q"].shape == (40, 40, 3, 3)
    ds.isel(t=1)["Q"].load()
    with pytest.raises(hs.FieldError, match=r"run_t300_x1y0z0.txt, line 1: 3 columns"):
        ds.isel(t=2)["Q"].load()
    hs.io.write_openqmin(field.isel(x=slice(0, 30)), tmp_path / "run_t300", ranks=(2, 1, 1))
    with pytest.raises(hs.FieldError, match=r"lattice differs.*one at a time"):
        xr.open_dataset(prefix, engine="openqmin")["Q"].load()


@pytest.mark.parametrize("chunks", [{"t": 1}, {}])
def test_chunks_give_one_dask_task_per_snapshot(chunks, field, tmp_path, reads):
    pytest.importorskip("dask.array")
    prefix = _write_series(field, tmp_path)
    ds = xr.open_dataset(prefix, engine="openqmin", chunks=chunks)
    assert ds["Q"].data.chunks[0] == (1, 1, 1)
    reads.clear()
    np.testing.assert_array_equal(ds["Q"][1].values, hs.open(prefix)["Q"][1].values)
    assert reads[:2] == ["run_t200_x0y0z0.txt", "run_t200_x1y0z0.txt"]
    reads.clear()
    lazy = hs.open(prefix, chunks=chunks)  # validated block by block when computed
    assert lazy["Q"].chunks is not None and len(reads) == 2
    assert len(lazy.isel(t=1).hyperseed.defects()) == 2


def test_a_lazy_series_pickles_and_writes(field, tmp_path):
    prefix = _write_series(field, tmp_path)
    again = pickle.loads(pickle.dumps(xr.open_dataset(prefix, engine="openqmin")))
    xr.testing.assert_identical(again, hs.open(prefix))
    pytest.importorskip("netCDF4")
    hs.write_field(hs.open(prefix), tmp_path / "run.nc")  # (the engine's encoding is dropped)
    np.testing.assert_array_equal(hs.open(tmp_path / "run.nc")["Q"], hs.open(prefix)["Q"])


# ------------------------------------------------------------------ drop_variables


def test_drop_variables(field, tmp_path, reads):
    path, _ = _openqmin_case("multi-rank prefix", field, None, tmp_path)
    whole = hs.open(path)
    for drop in ("site_type", ["site_type", "mask"], ("mask", "no such variable")):
        want = whole.drop_vars([drop] if isinstance(drop, str) else list(drop), errors="ignore")
        xr.testing.assert_identical(
            xr.open_dataset(path, engine="openqmin", drop_variables=drop), want
        )
        xr.testing.assert_identical(hs.open(path, drop_variables=drop), want)
    prefix = _write_series(field, tmp_path)
    reads.clear()
    ds = xr.open_dataset(prefix, engine="openqmin", drop_variables="Q").load()
    assert "Q" not in ds and ds.sizes["t"] == 3 and {f[:8] for f in reads} == {"run_t100"}
    with pytest.raises(hs.FieldError, match="no variable 'Q'"):
        hs.open(prefix, drop_variables=["Q"])  # hs.open returns fields only
    with pytest.raises(TypeError, match=r"a variable name or a list of names.*got 3.*site_type"):
        xr.open_dataset(path, engine="openqmin", drop_variables=3)


# ------------------------------------------------------------------ the keyword's new name


@pytest.mark.parametrize(
    "call",
    [
        lambda p: hs.open(p, spacing=0.5),
        lambda p: hs.io.open_field(p, spacing=0.5),
        lambda p: hs.io.read_openqmin(p, spacing=0.5),
        lambda p: xr.open_dataset(p, engine="openqmin", spacing=0.5),
        lambda p: xr.open_dataset(p, engine=OpenQminBackendEntrypoint, spacing=0.5),
    ],
    ids=["hs.open", "open_field", "read_openqmin", "engine name", "engine class"],
)
def test_spacing_is_refused_naming_lattice_spacing(call, field, tmp_path):
    path = hs.io.write_openqmin(field, tmp_path / "one")[0]
    with pytest.raises(TypeError, match=r"got spacing=0.5.*Pass lattice_spacing=0.5 instead"):
        call(path)
    with pytest.raises(hs.HyperseedError, match="now called lattice_spacing="):
        call(path)


def test_cli_lattice_spacing_reaches_the_reader(field, tmp_path, capsys):
    path = hs.io.write_openqmin(field, tmp_path / "one")[0]
    assert main(["info", str(path), "--lattice-spacing", "0.5", "--l-n", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["x"] == [0.0, 0.5 * 39]


# ------------------------------------------------------------------ bad input


def test_bad_input_says_what_was_expected_and_how_to_fix_it(field, tmp_path):
    path = hs.io.write_openqmin(field, tmp_path / "one")[0]
    with pytest.raises(TypeError, match=r"reads files by name.*got a BytesIO.*pass its path"):
        xr.open_dataset(io.BytesIO(path.read_bytes()), engine="openqmin")
    for bad in (0, -1.0, float("nan"), "a", None):
        with pytest.raises(hs.ParameterError, match=r"positive number.*got .*lattice_spacing=1"):
            xr.open_dataset(path, engine="openqmin", lattice_spacing=bad)
    with pytest.raises(TypeError, match=r"unknown option mask='inside'.*lattice_spacing.*spelling"):
        xr.open_dataset(path, engine="openqmin", mask="inside")
    with pytest.raises(TypeError, match=r"read_openqmin got an unknown option lattice_spacin"):
        hs.io.read_openqmin(path, lattice_spacin=0.5)
    (tmp_path / "f.vti").write_text("not open-Qmin")
    with pytest.raises(
        hs.FieldError, match=r"reads open-Qmin text.*got a .vti file.*hyperseed_vtk"
    ):
        xr.open_dataset(tmp_path / "f.vti", engine="openqmin")
    with pytest.raises(FileNotFoundError, match=r"No such file.*nor open-Qmin rank files"):
        xr.open_dataset(tmp_path / "missing", engine="openqmin")
    with pytest.raises(hs.FieldError, match=r"reads VTK grids.*got '.txt'.*engine='openqmin'"):
        xr.open_dataset(path, engine="hyperseed_vtk")
    with pytest.raises(FileNotFoundError, match=r"No such file"):
        xr.open_dataset(tmp_path / "missing.vti", engine="hyperseed_vtk")
    with pytest.raises(FileNotFoundError, match=r"No file matches.*expected VTK files"):
        xr.open_dataset(tmp_path / "run_*.vtr", engine="hyperseed_vtk")
    with pytest.raises(hs.FieldError, match=r"one_x0y0z0.txt, not a VTK file.*Narrow the pattern"):
        xr.open_dataset(tmp_path / "*", engine="hyperseed_vtk")


# ------------------------------------------------------------------ VTK


def _vtk_files(field, saturn, root):
    """VTK files of each kind: {name: (path, hs.open options)}."""
    pv = pytest.importorskip("pyvista")
    hs.write_field(field, root / "one.vti")
    Q, obj = saturn
    write_like_openqmin(root / "saturn", Q, site_types(obj, (1, 1, 1)))
    hs.write_field(hs.open(root / "saturn_x0y0z0.txt"), root / "cube.vti")
    x, y = field.x.values, field.y.values
    grid = pv.RectilinearGrid(x, y, np.zeros(1))
    grid.point_data["Q"] = field["Q"].values.reshape(-1, 9)
    grid.point_data["mask"] = field["mask"].values.reshape(-1).astype(np.uint8)
    grid.save(root / "grid.vtr")
    grid.cast_to_structured_grid().save(root / "grid.vts")
    pv.read(root / "one.vti").save(root / "legacy.vtk")
    return {
        "image": (root / "one.vti", {}),
        "3-D image": (root / "cube.vti", {}),
        "rectilinear": (root / "grid.vtr", {}),
        "structured": (root / "grid.vts", {"format": "vtk"}),
        "legacy": (root / "legacy.vtk", {}),
    }


def test_vtk_engine_gives_what_hs_open_gives(field, saturn, tmp_path):
    for name, (path, options) in _vtk_files(field, saturn, tmp_path).items():
        ds = xr.open_dataset(path, engine="hyperseed_vtk")
        xr.testing.assert_identical(ds, hs.open(path, **options))
        xr.testing.assert_identical(xr.open_dataset(path), ds)  # guessed by the extension
        assert ("z" in ds.dims) == (name == "3-D image"), name
        if name != "3-D image":
            m = field["mask"].values
            np.testing.assert_allclose(ds["Q"].values[m], field["Q"].values[m], atol=1e-6)
    one = tmp_path / "one.vti"
    xr.testing.assert_identical(
        xr.open_dataset(one, engine="hyperseed_vtk", drop_variables="mask", l_n=0.5),
        hs.open(one, l_n=0.5).drop_vars("mask"),
    )
    engine = VtkBackendEntrypoint()
    assert all(engine.guess_can_open(tmp_path / f"a{s}") for s in (".vti", ".VTR", ".vts", ".vtk"))
    assert not any(engine.guess_can_open(p) for p in ("a.txt", "a.vtp", "a.nc", io.BytesIO(), 1))


def test_vtk_series_is_read_one_file_at_a_time(field, tmp_path, monkeypatch):
    pytest.importorskip("pyvista")
    series = xr.concat([field.assign(Q=field["Q"] * s) for s in (1.0, 0.8, 0.6)], dim="t")
    series = series.assign_coords(t=[0.0, 1.0, 2.0]).assign(mask=field["mask"])
    hs.write_field(series, tmp_path / "run.vti")  # run_0000.vti, run_0001.vti, run_0002.vti
    eager = hs.open(tmp_path / "run_*.vti")
    xr.testing.assert_identical(eager, hs.io.read_vtk_series(sorted(tmp_path.glob("run_*"))))
    seen = []
    read_mesh = vtk._read_mesh
    monkeypatch.setattr(vtk, "_read_mesh", lambda s: seen.append(s[-8:]) or read_mesh(s))
    ds = xr.open_dataset(tmp_path / "run_*.vti", engine="hyperseed_vtk")
    assert seen == ["0000.vti"]
    np.testing.assert_array_equal(ds.isel(t=2)["Q"].values, eager.isel(t=2)["Q"].values)
    assert seen == ["0000.vti", "0002.vti"]
    xr.testing.assert_identical(ds, eager)
    (tmp_path / "run_0003.vti").write_bytes(b"<VTKFile damaged")
    ds = xr.open_dataset(tmp_path / "run_*.vti", engine="hyperseed_vtk")  # opens: not read yet
    with pytest.raises(hs.FieldError, match=r"run_0003.vti: not a readable VTK file"):
        ds.isel(t=3)["Q"].load()
