"""Many given seeds: traced in batches of bounded memory, the same lines as one batch, and
refused up front (naming the number that fits) when the lines would not fit (issue 33,
item 2)."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.pipeline import batches


def _same(a, b):
    assert len(a) == len(b) and a.n_points == b.n_points
    for name in ("points", "offsets", "eigenvalues", "n", "m", "l", "seed", "stop_start"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("dim", [2, 3])
def test_batched_lines_equal_one_batch(dim, monkeypatch):
    rng = np.random.default_rng(1)
    if dim == 3:
        ds, seeds = datasets.wedge_pair(n=16), rng.random((2000, 3))
    else:
        ds = datasets.two_defect_disk().isel(t=-1)
        seeds = 0.5 * (rng.random((2000, 2)) - 0.5)
    whole = ds.hyperseed.hyperstreamlines(seeds=seeds, max_length=0.3)
    calls = []
    trace = batches.traced_in_batches

    def counted(fn, *a, **k):
        return trace(lambda i: calls.append(len(i)) or fn(i), *a, **k)

    monkeypatch.setattr(batches, "FIRST_BATCH", 50)
    monkeypatch.setattr(batches, "BATCH_BYTES", 2000 * batches.POINT_BYTES)
    monkeypatch.setattr(hs.pipeline.planar, "traced_in_batches", counted)
    monkeypatch.setattr(hs.pipeline.volume, "traced_in_batches", counted)
    hs.pipeline.forget()
    parts = ds.hyperseed.hyperstreamlines(seeds=seeds, max_length=0.3)
    assert len(calls) > 3 and sum(calls) == 2000  # several batches, every seed once
    _same(whole, parts)


def test_arrays_grow_when_the_first_batch_had_short_lines(monkeypatch):
    ds = datasets.two_defect_disk().isel(t=-1)
    rng = np.random.default_rng(4)
    core = ds.hyperseed.defects().positions[0]
    # the first batch sits in a defect core (no lines): the result's arrays must grow
    seeds = np.vstack([core + 1e-4 * rng.random((50, 2)), 0.5 * (rng.random((1500, 2)) - 0.5)])
    whole = ds.hyperseed.hyperstreamlines(seeds=seeds, max_length=0.3)
    monkeypatch.setattr(batches, "FIRST_BATCH", 50)
    monkeypatch.setattr(batches, "BATCH_BYTES", 2000 * batches.POINT_BYTES)
    hs.pipeline.forget()
    _same(whole, ds.hyperseed.hyperstreamlines(seeds=seeds, max_length=0.3))


def test_lines_that_would_not_fit_are_refused_naming_the_seeds(monkeypatch):
    ds = datasets.wedge_pair(n=16)
    seeds = np.random.default_rng(2).random((20_000, 3))
    monkeypatch.setattr(batches, "available_bytes", lambda: 40 * 2**20)
    with pytest.raises(hs.ParameterError, match=r"20000 seeds would give .* at most about \d+"):
        ds.hyperseed.hyperstreamlines(seeds=seeds)


_CHILD = """
import json, resource
import numpy as np
from hyperseed_nb import datasets
ds = datasets.wedge_pair(n=40)
seeds = np.random.default_rng(3).random((100_000, 3))
ds.hyperseed.hyperstreamlines(seeds=seeds[:10], max_length=0.2)  # prepare the field
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
lines = ds.hyperseed.hyperstreamlines(seeds=seeds, max_length=0.2)
added = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - before
out = sum(a.nbytes for a in (lines.points, lines.eigenvalues, lines.n, lines.m, lines.l))
print(json.dumps([added, out]))
"""


def test_peak_memory_is_the_lines_and_a_bounded_batch():
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    run = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True,
                         env=env, check=True)  # fmt: skip
    added, out = json.loads(run.stdout.splitlines()[-1])
    assert out > 250 * 2**20
    # one batch held every line twice and more (the chunks' pieces and their join): 2.4x
    assert added < out + 2 * batches.BATCH_BYTES + 64 * 2**20
