"""A shared session's budget: what the image builds ahead, and what frees a kernel."""

import inspect
import json
import re
from pathlib import Path

import numpy as np

import hyperseed_nb as hs
from hyperseed_nb import _numba, pipeline, warmup

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
CACHED = ("uniform_disk", "two_defect_disk", "many_defect_square", "saturn_ring", "quench3d")


def test_postbuild_builds_every_cached_dataset_a_notebook_reads():
    """Each call of a cached dataset in the notebooks is in warmup.DATASETS (what
    postBuild simulates into the image), so no notebook simulates on a first run."""

    def call(name, opts):  # every argument, defaults filled in
        bound = inspect.signature(getattr(hs.datasets, name)).bind(**opts)
        bound.apply_defaults()
        return name, repr(sorted(bound.arguments.items()))

    built = {call(name, opts) for name, opts in warmup.DATASETS}
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        cells = json.loads(path.read_text())["cells"]
        code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
        for name, args in re.findall(r"datasets\.(\w+)\(([^()]*(?:\([^()]*\))?[^()]*)\)", code):
            if name not in CACHED:
                continue
            opts = eval(f"dict({args})")  # (keyword arguments written in the notebook)
            assert call(name, opts) in built, f"{path.name}: {name}({args})"
    assert "warmup --datasets" in (NOTEBOOKS.parent / "postBuild").read_text()


def test_build_datasets_fills_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HYPERSEED_NB_CACHE", str(tmp_path))
    monkeypatch.setattr(warmup, "DATASETS", (("uniform_disk", {"angle": 0.5}),))
    lines = []
    took = warmup.build_datasets(log=lines.append)
    assert list(took) == ["uniform_disk(angle=0.5)"] and len(lines) == 1
    assert len(list(tmp_path.glob("*/uniform_disk_121_0.500000.npz"))) == 1
    again = hs.datasets.uniform_disk(angle=0.5)  # read from the cache: the same field
    fresh = hs.datasets.uniform_disk(angle=0.5, cache=False)
    np.testing.assert_array_equal(again["Q"].values, fresh["Q"].values)


def test_forget_frees_kept_stages_and_blocks():
    ds = hs.datasets.analytic_defects(n=48)
    first = pipeline.stages_of(ds)
    assert pipeline.stages_of(ds) is first  # kept
    block = _numba.pooled((2**18,))
    del block  # back to the pool
    with _numba.scratch((1000,)):
        pass
    assert _numba._POOL_BYTES[0] > 0 and _numba._SCRATCH[0] is not None
    hs.forget()
    assert pipeline.stages_of(ds) is not first
    assert _numba._POOL_BYTES[0] == 0 and _numba._SCRATCH[0] is None
