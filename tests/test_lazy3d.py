"""A dask-chunked 3-D field (issue 33, item 13): defects() reads each chunk once per pass
(every block re-read its neighbours: 8x the reads and checks), and tracing a lazy field
too large for memory is refused before anything is read, naming the sizes and the fix."""

import threading

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.pipeline import volume

da = pytest.importorskip("dask.array")


def _counted(ds, chunk):
    """``ds`` chunked, with a counter of the chunks read."""
    reads = []
    lock = threading.Lock()

    def read(block):
        if block.size:  # (not dask's probe of the output type)
            with lock:
                reads.append(block.shape[:3])
        return block

    lazy = ds.chunk({"x": chunk, "y": chunk, "z": chunk})
    lazy["Q"] = lazy["Q"].copy(data=lazy["Q"].data.map_blocks(read, dtype=float))
    return lazy, reads


def test_chunked_defects_read_each_chunk_once_per_pass():
    ds = datasets.disclination_loop(n=32)
    lazy, reads = _counted(ds, 16)
    hs.pipeline.forget()
    found = lazy.hyperseed.defects()
    want = ds.hyperseed.defects()
    assert len(found) == len(want) == 1
    np.testing.assert_allclose(found.lengths, want.lengths, rtol=1e-9)
    # 8 chunks: one pass finds the pierced plaquettes, one the density at the line points
    assert len(reads) <= 2 * 8, len(reads)


def test_a_lazy_field_too_big_to_trace_is_refused_before_reading(monkeypatch):
    lazy, reads = _counted(datasets.disclination_loop(n=32), 16)
    hs.pipeline.forget()
    monkeypatch.setattr(volume, "available_bytes", lambda: 2 * 2**20)
    with pytest.raises(hs.ParameterError, match=r"lazy 32 x 32 x 32 field whole.*isel\(x=slice"):
        lazy.hyperseed.hyperstreamlines()
    with pytest.raises(hs.ParameterError, match="GiB of memory is free"):
        lazy.hyperseed.hyperstreamlines(seeds=np.full((3, 3), 0.5))
    assert reads == []  # refused up front, nothing read
    assert len(lazy.hyperseed.defects()) == 1  # defects read it block by block all the same
