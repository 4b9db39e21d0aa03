"""hs.process reuses saved results only for the same snapshot, steps and spacing, and
checks its workers and retries."""

import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

distributed = pytest.importorskip("distributed")
pytest.importorskip("pandas")


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:  # fmt: skip
        with distributed.Client(cluster) as c:
            yield c


def test_a_restart_on_another_field_recomputes(client, tmp_path):
    square = datasets.many_defect_square(times=(10.0, 80.0))
    disk = datasets.two_defect_disk()
    first = hs.process(square, out=tmp_path, client=client, progress=False)
    again = hs.process(square, out=tmp_path, client=client, progress=False)
    assert again.attrs["computed"] == 0 and again.equals(first)  # the same field: reused
    with pytest.warns(hs.HyperseedWarning, match="a different field"):
        other = hs.process(disk.isel(t=[0, -1]), out=tmp_path, client=client, progress=False)
    assert other.attrs["computed"] == 2
    n_disk = sum(len(d) for d in disk.isel(t=[0, -1]).hyperseed.defects())
    assert len(other) == n_disk != len(first)


def test_new_steps_or_spacing_recompute(client, tmp_path):
    disk = datasets.two_defect_disk().isel(t=[-1])
    hs.process(disk, out=tmp_path, client=client, progress=False)
    with pytest.warns(hs.HyperseedWarning, match="steps"):
        more = hs.process(disk, steps=("defects", "lines"), out=tmp_path, client=client,
                          progress=False)  # fmt: skip
    assert more.attrs["computed"] == 1 and (tmp_path / "lines_0000.zarr").exists()
    with pytest.warns(hs.HyperseedWarning, match="spacing"):
        again = hs.process(disk, steps=("lines",), spacing=0.05, out=tmp_path, client=client,
                           progress=False)  # fmt: skip
    assert again.attrs["computed"] == 1
    assert hs.process(disk, steps="defects", out=tmp_path, client=client,
                      progress=False).attrs["computed"] == 0  # a string is one step  # fmt: skip


@pytest.mark.parametrize("bad", [0, 1.5, "2", True, -1])
def test_workers_and_retries_are_checked(bad):
    disk = datasets.two_defect_disk().isel(t=[-1])
    with pytest.raises(hs.ParameterError, match="workers must be a whole number"):
        hs.process(disk, workers=bad, progress=False)
    with pytest.raises(hs.ParameterError, match="retries"):
        hs.process(disk, retries=-1, progress=False)
