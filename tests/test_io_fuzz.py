"""Fuzzing the readers: damaged files give the library's own errors naming the file,
quickly and without memory far beyond the file's size."""

from __future__ import annotations

import gzip
import time
import tracemalloc

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hyperseed_nb as hs
from hyperseed_nb import datasets

FIELD = datasets.analytic_defects([(0.4, 0.5)], [0.5], n=12, l_n=0.1)


def _open_checked(path, size: int):
    """hs.open on a damaged file: a field, or a HyperseedError / missing-file error that
    names the file; bounded in time and memory."""
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        ds = hs.open(path)
        assert "Q" in ds
    except (hs.HyperseedError, FileNotFoundError) as e:
        assert path.name in str(e) or str(path) in str(e), str(e)
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert time.perf_counter() - t0 < 30.0  # a hang guard, not a benchmark
    assert peak < 64 * 2**20 + 400 * size, (peak, size)


@pytest.fixture(scope="module")
def qmin_text(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "good.txt"
    (f,) = hs.io.write_openqmin(FIELD, path.with_suffix(""))
    return f.read_bytes()


def FLIPS(n):  # noqa: N802 - a strategy factory
    """Up to n (position in [0, 1], new byte) pairs."""
    return st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)), max_size=n)


SETTINGS = dict(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@settings(**SETTINGS)
@given(
    cut=st.floats(0.0, 1.0),
    flips=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)), max_size=6),
)
def test_openqmin_text_truncated_and_flipped(qmin_text, tmp_path, cut, flips):
    data = bytearray(qmin_text[: int(cut * len(qmin_text))])
    for pos, byte in flips:
        if data:
            data[min(int(pos * len(data)), len(data) - 1)] = byte
    path = tmp_path / "fuzz.txt"
    path.write_bytes(bytes(data))
    _open_checked(path, len(data))


@settings(**SETTINGS)
@given(line=st.floats(0, 1), op=st.sampled_from(["drop", "dup", "word", "huge", "neg"]))
def test_openqmin_columns_changed(qmin_text, tmp_path, line, op):
    lines = qmin_text.decode().splitlines()
    data = [i for i, r in enumerate(lines) if not r.startswith("#")]  # (not the header)
    k = data[min(int(line * len(data)), len(data) - 1)]
    cols = lines[k].split("\t")
    if op == "drop":
        cols = cols[:-1]
    elif op == "dup":
        cols = cols + cols[-1:]
    elif op == "word":
        cols[3] = "nan?"
    elif op == "huge":
        cols[0] = "99999999999"
    else:
        cols[1] = "-7"
    lines[k] = "\t".join(cols)
    path = tmp_path / "cols.txt"
    path.write_text("\n".join(lines) + "\n")
    _open_checked(path, path.stat().st_size)


@settings(**SETTINGS)
@given(
    cut=st.floats(0.0, 1.0),
    flips=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)), max_size=4),
)
def test_openqmin_gzip_damage(qmin_text, tmp_path, cut, flips):
    data = bytearray(gzip.compress(qmin_text))
    data = data[: max(1, int(cut * len(data)))]
    for pos, byte in flips:
        data[min(int(pos * len(data)), len(data) - 1)] = byte
    path = tmp_path / "fuzz.txt.gz"
    path.write_bytes(bytes(data))
    _open_checked(path, len(data))


@settings(**{**SETTINGS, "max_examples": 15})
@given(cut=st.floats(0.05, 0.95))
def test_netcdf_truncated(tmp_path, cut):
    pytest.importorskip("netCDF4")
    good = tmp_path / "good.nc"
    hs.write_field(FIELD, good)
    data = good.read_bytes()
    path = tmp_path / "cut.nc"
    path.write_bytes(data[: int(cut * len(data))])
    _open_checked(path, len(data))


@pytest.fixture(scope="module")
def vtk_files(tmp_path_factory):
    """The field as XML image data and as legacy ASCII and binary files."""
    pv = pytest.importorskip("pyvista")
    folder = tmp_path_factory.mktemp("vtkfuzz")
    (vti,) = hs.write_field(FIELD, folder / "good.vti")
    mesh = pv.read(vti)
    mesh.save(folder / "ascii.vtk", binary=False)
    mesh.save(folder / "binary.vtk", binary=True)
    return {k: (folder / k).read_bytes() for k in ("good.vti", "ascii.vtk", "binary.vtk")}


@settings(**{**SETTINGS, "max_examples": 60})
@given(
    name=st.sampled_from(["good.vti", "ascii.vtk", "binary.vtk"]),
    cut=st.floats(0.0, 1.0),
    flips=FLIPS(6),
)
def test_vtk_damage_never_crashes_the_process(vtk_files, tmp_path, name, cut, flips):
    """VTK's own readers segfault on some damaged files (found by this test: truncated
    or byte-flipped legacy and XML files); hs.open must give an error instead."""
    good = vtk_files[name]
    data = bytearray(good if cut > 0.5 else good[: max(1, int(2 * cut * len(good)))])
    for pos, byte in flips:
        data[min(int(pos * len(data)), len(data) - 1)] = byte
    path = tmp_path / f"fuzz{name[name.index('.') :]}"
    path.write_bytes(bytes(data))
    _open_checked(path, len(data))


def test_vtk_file_that_crashes_vtk_gives_an_error(vtk_files, tmp_path):
    """A legacy file whose data VTK's reader dies on (a truncated ASCII array after a
    damaged field-data header) is a FieldError naming it; the next file reads."""
    text = vtk_files["ascii.vtk"].decode()
    k = text.index("double\n", text.index("FIELD"))
    bad = text[:k] + "double%" + text[k + 7 :]
    bad = bad[: bad.index("LOOKUP_TABLE") + 200]
    path = tmp_path / "crash.vtk"
    path.write_text(bad)
    with pytest.raises(hs.FieldError, match=r"crash\.vtk.*VTK's reader crashed"):
        hs.open(path)
    good = tmp_path / "good.vtk"
    good.write_bytes(vtk_files["ascii.vtk"])
    assert hs.open(good)["Q"].shape == FIELD["Q"].shape


def test_vtk_reader_that_hangs_gives_an_error(vtk_files, tmp_path, monkeypatch):
    """A file VTK would read forever is an error after the time limit, not a hung
    kernel; the next file gets a fresh helper."""
    from hyperseed_nb.io import vtk as vtk_io

    path = tmp_path / "slow.vti"
    path.write_bytes(vtk_files["good.vti"])
    monkeypatch.setattr(vtk_io, "_HELPER", None)
    monkeypatch.setattr(vtk_io, "_PROBE_SECONDS", 0.5)
    monkeypatch.setattr(
        vtk_io, "_HELPER_CODE", "import sys, time\nfor line in sys.stdin:\n    time.sleep(60)\n"
    )
    t0 = time.perf_counter()
    with pytest.raises(hs.FieldError, match=r"slow\.vti.*did not finish"):
        hs.open(path)
    assert time.perf_counter() - t0 < 10
    monkeypatch.undo()
    vtk_io._HELPER = None  # (the real helper, started afresh; an older one ends at exit)
    assert hs.open(path)["Q"].shape == FIELD["Q"].shape


def test_fuzz_helper_catches_foreign_errors(tmp_path):
    """The check is not vacuous: a reader that raised a bare numpy error would fail it."""
    path = tmp_path / "x.txt"
    path.write_text("1 2 3\n")
    with pytest.raises(AssertionError):
        _open_checked_with(lambda p: (_ for _ in ()).throw(ValueError("bare")), path)


def _open_checked_with(opener, path):
    try:
        opener(path)
    except (hs.HyperseedError, FileNotFoundError):
        return
    except Exception as e:
        raise AssertionError(f"foreign error {type(e).__name__}") from e
