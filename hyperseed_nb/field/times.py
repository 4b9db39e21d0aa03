"""Snapshot times: numbers, dates (datetime64) or durations (timedelta64).

Dates and durations stay what they are in every result and table (a snapshot's ``t``,
the rows of a track, the frame of ``hs.process``); fits over time (the coarsening
exponent) read :func:`elapsed`: seconds since the first snapshot for dates, seconds for
durations, the numbers themselves otherwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import FieldError


def is_clock(values: Any) -> bool:
    """The times are dates or durations (numpy's datetime64 or timedelta64)."""
    kind = np.asarray(values).dtype.kind
    return kind in "mM"


def checked_times(t: np.ndarray) -> tuple:
    """Snapshot times as a tuple (floats, or numpy datetime64/timedelta64 scalars), refused
    unless finite and strictly increasing (tracking and the coarsening fit read them in
    order)."""
    t = np.asarray(t)
    if is_clock(t):
        bad = np.isnat(t)
        v = (t - t[0]).astype("timedelta64[ns]").astype(float) if t.size else t.astype(float)
        v[bad] = np.nan
        shown = np.datetime_as_string if t.dtype.kind == "M" else str
        values: tuple = tuple(t[k] for k in range(t.size))
    elif np.issubdtype(t.dtype, np.number):
        v = t.astype(float)
        bad = ~np.isfinite(v)
        shown = "{:g}".format
        values = tuple(float(x) for x in v)
    else:
        raise FieldError(
            f"the t coordinate holds {t.dtype} values; snapshot times are numbers, dates "
            "(datetime64) or durations (timedelta64). Convert them, or number the "
            "snapshots: ds.assign_coords(t=range(ds.sizes['t']))."
        )
    if np.any(bad):
        raise FieldError(
            f"the t coordinate has NaN, NaT or infinite values ({int(np.sum(bad))} of them); "
            "give every snapshot a time, or drop those: ds.isel(t=...)."
        )
    d = np.diff(v)
    if np.any(d == 0):
        raise FieldError(
            f"the t coordinate repeats {shown(t[1:][d == 0][0])}: every snapshot needs its own "
            "time. Drop duplicates: ds.drop_duplicates('t')."
        )
    if np.any(d < 0):
        raise FieldError(
            "the t coordinate is not increasing: snapshots must be in time order. "
            "Sort them: ds.sortby('t')."
        )
    return values


def one_time(t: Any) -> Any:
    """A selected snapshot's scalar ``t``: a float, or a datetime64/timedelta64 scalar."""
    t = np.asarray(t)
    return t[()] if is_clock(t) else float(t)


def time_array(times: Any) -> np.ndarray:
    """The times as an array: datetime64/timedelta64 for dates and durations, else floats
    (NaN where a snapshot has no time)."""
    if is_clock(np.asarray([t for t in times if t is not None])) and None not in times:
        return np.asarray(times)
    return np.asarray([np.nan if v is None else v for v in times], float)


def elapsed(times: Any) -> np.ndarray:
    """Float times for fits: seconds since the first snapshot for dates, seconds for
    durations (from their own zero), the numbers themselves otherwise."""
    t = time_array(times)
    if t.dtype.kind == "M":
        return (t - t[0]) / np.timedelta64(1, "s") if t.size else np.zeros(0)
    if t.dtype.kind == "m":
        return t / np.timedelta64(1, "s")
    return t


def shown(t: Any) -> str:
    """A time as text: ``10``, ``2000-01-01T00:00:10``, ``10 seconds``."""
    if t is None:
        return ""
    if isinstance(t, np.datetime64):
        return str(np.datetime_as_string(t))
    if isinstance(t, np.timedelta64):
        return str(t)
    return f"{float(t):g}"


def json_time(t: Any) -> Any:
    """A time for JSON: a float, an ISO date string, or a duration in seconds."""
    if isinstance(t, np.datetime64):
        return str(np.datetime_as_string(t))
    if isinstance(t, np.timedelta64):
        return float(t / np.timedelta64(1, "s"))
    return None if t is None else float(t)
