"""Date and duration time axes (issue 33, item 6): datetime64 and timedelta64 ``t`` work in
defects(), track(), hs.process and ``hyperseed-nb info``; dates stay dates in results and
tables, and the coarsening exponent is fitted in elapsed time."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

START = np.datetime64("2000-01-01T00:00:00")


def _dated(series, unit):
    seconds = series["t"].values.astype("int64") * np.timedelta64(1, "s")
    if unit.startswith("timedelta"):
        return series.assign_coords(t=seconds.astype(unit))
    return series.assign_coords(t=(START + seconds).astype(unit))


@pytest.fixture(scope="module")
def square():
    return datasets.many_defect_square(times=(10.0, 20.0, 40.0, 80.0))


@pytest.mark.parametrize("unit", ["datetime64[us]", "datetime64[ns]", "timedelta64[s]"])
def test_dates_and_durations_keep_their_type_and_fit_in_elapsed_time(square, unit):
    ds = _dated(square, unit)
    found = ds.hyperseed.defects()
    plain = square.hyperseed.defects()
    assert [len(d) for d in found] == [len(d) for d in plain]
    assert found[1].time == ds["t"].values[1]  # a date, not nanoseconds since 1970
    assert isinstance(found[1].time, (np.datetime64, np.timedelta64))
    tracks = ds.hyperseed.track()
    assert tracks.rows["t"].dtype.kind == np.dtype(unit).kind
    assert tracks.event_rows["t"].dtype.kind == np.dtype(unit).kind
    nu, _ = tracks.coarsening()
    if unit.startswith("timedelta"):  # seconds from their own zero: the numeric fit
        assert nu == pytest.approx(square.hyperseed.track().coarsening()[0])
    else:  # seconds since the first snapshot: t = 10, 30, 70 s for N = 36, 24, 20
        n = np.array([len(d) for d in plain[1:]], float)
        want = -np.polyfit(np.log([10.0, 30.0, 70.0]), np.log(n), 1)[0]
        assert nu == pytest.approx(want) and nu > 0.2


def test_a_date_snapshot_with_nat_is_refused(square):
    ds = _dated(square, "datetime64[ns]")
    t = ds["t"].values.copy()
    t[2] = np.datetime64("NaT")
    with pytest.raises(hs.FieldError, match="NaT"):
        ds.assign_coords(t=t).hyperseed.defects()


def test_info_prints_dates(square, tmp_path, capsys):
    from hyperseed_nb import cli

    path = tmp_path / "dated.nc"
    _dated(square.isel(t=[0, 1]), "datetime64[ns]").to_netcdf(path)
    assert cli.main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "t = 2000-01-01T00:00:10" in out and "e+17" not in out and "e17" not in out


def test_process_keeps_dates(square):
    distributed = pytest.importorskip("distributed")
    pytest.importorskip("pandas")
    ds = _dated(square.isel(t=[0, -1]), "datetime64[us]")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:  # fmt: skip
        with distributed.Client(cluster) as client:
            frame = hs.process(ds, client=client, progress=False)
    assert frame["t"].dtype.kind == "M"
    want = {np.datetime64("2000-01-01T00:00:10"), np.datetime64("2000-01-01T00:01:20")}
    assert set(frame["t"]) == want
