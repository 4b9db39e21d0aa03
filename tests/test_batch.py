"""hs.process on dask.distributed: process and thread LocalClusters, restarts, lazy input."""

import json

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

distributed = pytest.importorskip("distributed")
pytest.importorskip("pandas")


@pytest.fixture(scope="module")
def square():
    return datasets.many_defect_square(times=(10.0, 40.0, 80.0))


def _expected(ds):
    return sum(len(d) for d in ds.hyperseed.defects())


@pytest.mark.slow  # worker processes start and compile their kernels
def test_process_cluster_writes_results_and_restarts(square, tmp_path):
    df = hs.process(square, steps=("defects", "lines", "metrics"), workers=2, out=tmp_path,
                    progress=False)  # fmt: skip
    assert list(df.columns) == ["t", "x", "y", "charge", "confidence"]
    assert len(df) == _expected(square) and df.attrs["computed"] == 3
    first = square.isel(t=0).hyperseed.defects()
    got = df[df["t"] == 10.0][["x", "y"]].to_numpy()
    np.testing.assert_allclose(np.sort(got, axis=0), np.sort(first.positions, axis=0))
    for k in range(3):
        assert (tmp_path / f"lines_{k:04d}.zarr").exists()
        m = json.loads((tmp_path / f"metrics_{k:04d}.json").read_text())
        assert m["coverage"] > 0.8 and m["reversals"] == 0
    # a restart skips what is done; a lost record is recomputed alone
    (tmp_path / "done" / "0001.json").unlink()
    again = hs.process(square, steps=("defects", "lines", "metrics"), workers=1, out=tmp_path,
                       progress=False)  # fmt: skip
    assert again.attrs["computed"] == 1 and again.equals(df)


def test_threaded_client_and_lazy_input(square):
    pytest.importorskip("dask.array")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:  # fmt: skip
        with distributed.Client(cluster) as client:
            lazy = square.chunk({"t": 1})
            df = hs.process(lazy, client=client, progress=False)
    assert len(df) == _expected(square)


def test_3d_rows_and_bad_steps(tmp_path):
    q = hs.sources.simulate3d.quench3d(n=24, times=(8.0, 12.0), rng=3)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:  # fmt: skip
        with distributed.Client(cluster) as client:
            df = hs.process(q, client=client, progress=False)
    assert list(df.columns) == ["t", "x", "y", "z", "length", "kind", "beta"]
    assert len(df) == sum(len(L) for L in q.hyperseed.defects())
    with pytest.raises(hs.ParameterError, match="steps"):
        hs.process(q, steps=("draw",))
    with pytest.raises(hs.ParameterError, match="out="):
        hs.process(q, steps=("render",))


def test_open_lazily_with_chunks(square, tmp_path):
    pytest.importorskip("netCDF4")
    pytest.importorskip("dask.array")
    path = tmp_path / "square.nc"
    hs.write_field(square, path)
    lazy = hs.open(path, chunks={"t": 1})
    assert lazy["Q"].chunks is not None and lazy["Q"].data.chunks[0] == (1, 1, 1)
    d = lazy.isel(t=-1).hyperseed.defects()
    assert len(d) == len(square.isel(t=-1).hyperseed.defects())
    with pytest.raises(hs.FieldError, match="tensor dims"):
        hs.open(path, chunks={"t": 1, "i": 1})


def test_openqmin_series_opens_lazily_one_snapshot_per_task(tmp_path):
    pytest.importorskip("dask.array")
    q = hs.sources.simulate3d.quench3d(n=16, times=(6.0, 9.0, 12.0), rng=3)
    for k, it in enumerate((100, 200, 300)):
        hs.io.write_openqmin(q.isel(t=k), tmp_path / f"run_t{it}", ranks=(2, 1, 1))
    eager = hs.open(tmp_path / "run")
    lazy = hs.open(tmp_path / "run", chunks={"t": 1})
    assert lazy["Q"].chunks is not None and lazy.sizes["t"] == 3
    np.testing.assert_allclose(lazy["Q"].values, eager["Q"].values)
    # a damaged later snapshot is only found when that snapshot is computed
    bad = sorted(tmp_path.glob("run_t300_*.txt"))[0]
    bad.write_text("1 2 3\n")
    again = hs.open(tmp_path / "run", chunks={"t": 1})
    assert again.isel(t=0)["Q"].values.shape[:3] == (16, 16, 16)
    with pytest.raises(hs.FieldError):
        again.isel(t=2)["Q"].load()


def _die_once(block, marker=None):
    """A block function that kills its worker process the first time it runs."""
    import os
    from pathlib import Path

    m = Path(marker)
    if not m.exists():
        m.write_text("died")
        os._exit(1)
    return block


@pytest.mark.slow  # worker processes start and compile their kernels
def test_a_dying_worker_loses_only_its_snapshot(square, tmp_path):
    da = pytest.importorskip("dask.array")
    marker = tmp_path / "died"
    Q = square["Q"].data if square["Q"].chunks else da.from_array(square["Q"].values)
    Q = da.rechunk(Q, (1, -1, -1, -1, -1))
    # snapshot 1's data kills the worker that reads it, once
    blocks = [Q[k : k + 1] for k in range(3)]
    meta = np.empty((0,) * 5, Q.dtype)  # (without it dask would call _die_once here)
    blocks[1] = blocks[1].map_blocks(_die_once, marker=str(marker), dtype=Q.dtype, meta=meta)
    flaky = square.copy()
    flaky["Q"] = (square["Q"].dims, da.concatenate(blocks))
    df = hs.process(flaky, workers=2, out=tmp_path / "out", progress=False, retries=2)
    assert marker.exists()  # a worker did die
    assert len(df) == _expected(square) and df.attrs["computed"] == 3


def test_vtk_series_eager_and_lazy(square, tmp_path):
    pytest.importorskip("pyvista")
    pytest.importorskip("dask.array")
    hs.write_field(square, tmp_path / "run.vti")  # run_0000.vti, run_0001.vti, ...
    eager = hs.open(tmp_path / "run_*.vti")
    lazy = hs.open(tmp_path / "run_*.vti", chunks={"t": 1})
    assert eager.sizes["t"] == 3 and eager["t"].values.tolist() == [0.0, 1.0, 2.0]
    assert lazy["Q"].chunks is not None
    np.testing.assert_allclose(lazy["Q"].values, square["Q"].values, atol=1e-6)
    assert len(lazy.isel(t=-1).hyperseed.defects()) == len(square.isel(t=-1).hyperseed.defects())
    with pytest.raises(hs.ParameterError, match="series"):
        hs.open(tmp_path / "run_0000.vti", chunks={"t": 1})
