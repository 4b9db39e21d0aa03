import subprocess
import sys

import pytest

from hyperseed_nb import warmup
from hyperseed_nb._numba import HAVE_NUMBA
from hyperseed_nb.cli import main
from hyperseed_nb.errors import ParameterError

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba compiles nothing without numba")


def test_unknown_parts_are_refused_naming_the_valid_ones(capsys):
    with pytest.raises(ParameterError, match=r"unknown warm-up part\(s\) \['tube'\].*'tubes'"):
        warmup.check_parts(["metrics", "tube"])
    assert main(["warmup", "--parts", "metrics,nope"]) == 2
    err = capsys.readouterr().err
    assert "nope" in err and "tracing" in err


@needs_numba
def test_a_part_lands_in_the_kernel_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not warmup.compiled("metrics")
    r = subprocess.run(
        [sys.executable, "-m", "hyperseed_nb.warmup", "--parts", "metrics"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert "metrics:" in r.stdout and "1 of 1 parts" in r.stdout
    assert warmup.compiled("metrics") and not warmup.compiled("tubes")
    # compiled already: no helper starts
    with warmup.background(("metrics",)) as helper:
        assert helper is None


@needs_numba
@pytest.mark.skipif(warmup._cores() < 2, reason="a helper needs a second core")
def test_the_background_helper_compiles_and_is_stopped_with_its_job(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "a"))
    with warmup.background(("metrics",)) as helper:
        assert helper is not None
        assert helper.wait(timeout=300) == 0
    assert warmup.compiled("metrics")
    # a job that ends first stops its helper
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "b"))
    with warmup.background(("metrics", "fill")) as helper:
        assert helper is not None and helper.poll() is None
    assert helper.returncode is not None
    # nowhere to keep the kernels: no helper
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "c"))
    monkeypatch.setattr(warmup.os, "access", lambda path, mode: False)
    assert not warmup._writable(str(tmp_path / "c" / "sub"))
    with warmup.background(("metrics",)) as helper:
        assert helper is None


def test_old_kernel_folders_are_pruned_on_a_versions_first_use(tmp_path):
    import os

    from hyperseed_nb import _numba

    root = tmp_path / "numba"
    names = [f"{k:012x}" for k in range(7)]
    for age, name in enumerate(names):  # names[0] the most recently used
        (root / name).mkdir(parents=True)
        (root / name / "kernel.nbi").write_text("x")
        os.utime(root / name, (1e9 - age * 1000, 1e9 - age * 1000))
    (root / "notes").mkdir()  # not a version folder: never removed
    current = root / "abcdefabcdef"
    _numba._prune(str(current))
    kept = sorted(p.name for p in root.iterdir())
    assert kept == sorted(names[: _numba.KEEP_OTHER_VERSIONS] + ["notes"])
    # a version already in use is only marked used: nothing else goes
    current.mkdir()
    (root / "0000000000ff").mkdir()
    os.utime(root / "0000000000ff", (1.0, 1.0))
    _numba._prune(str(current))
    assert (root / "0000000000ff").is_dir() and current.stat().st_mtime > 1e9
