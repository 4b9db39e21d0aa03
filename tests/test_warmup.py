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


# compiles every warm-up part in a fresh cache, watching numba's compile events; prints
# each package kernel's signatures that differ from another of its signatures only by
# literal arguments against their plain types (a literal 0 where int64 came before):
# such a second compile of the same kernel is wasted time on every cold start
_LITERAL_TWINS = r"""
import json, sys
from numba.core import event, types
from hyperseed_nb import warmup

seen = {}

class Listener(event.Listener):
    def on_start(self, e):
        pass

    def on_end(self, e):
        d = e.data["dispatcher"]
        name = d.py_func.__module__ + "." + d.py_func.__qualname__
        if name.startswith("hyperseed_nb."):
            seen.setdefault(name, []).append(tuple(e.data["args"]))

event.register("numba:compile", Listener())
warmup.warm(list(warmup.PARTS))

def twins(a, b):
    if len(a) != len(b) or a == b:
        return False
    if any(types.unliteral(x) != types.unliteral(y) for x, y in zip(a, b)):
        return False  # other types: a compile of its own
    # the same plain types: a twin when one side has a literal the other has not
    return any(
        isinstance(x, types.Literal) != isinstance(y, types.Literal) for x, y in zip(a, b)
    )

out = [
    [name, str(a), str(b)]
    for name, sigs in seen.items()
    for i, a in enumerate(sigs)
    for b in sigs[i + 1 :]
    if twins(a, b)
]
print(json.dumps({"kernels": len(seen), "twins": out}))
"""


@needs_numba
@pytest.mark.slow
def test_no_kernel_compiles_twice_for_a_literal_argument(tmp_path):
    """A literal 0 passed where the kernel was compiled for int64 compiles it again (the
    eigen column solver and the 3-D line tracer did: 3.5 s and 3 x 3 s of a cold start)."""
    import json
    import os

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    r = subprocess.run(
        [sys.executable, "-c", _LITERAL_TWINS], capture_output=True, text=True, env=env,
        timeout=900,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert got["kernels"] >= 30  # every part compiled here, in a fresh cache
    assert got["twins"] == []
