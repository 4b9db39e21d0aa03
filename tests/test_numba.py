import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hyperseed_nb import _numba, datasets
from hyperseed_nb._numba import HAVE_NUMBA, parallel_for
from hyperseed_nb.field.eigen import eigh3
from hyperseed_nb.tracing import TraceField, trace_arrays


@given(n=st.integers(0, 300), t=st.integers(1, 5), grain=st.integers(1, 50))
@settings(max_examples=80, deadline=None)
def test_parallel_for_covers_every_row_once_in_ranges_of_at_least_grain_rows(n, t, grain):
    seen, ranges = [], []
    lock = threading.Lock()

    def kernel(tag, a, b):
        assert tag == "x" and 0 <= a < b <= n
        with lock:
            seen.extend(range(a, b))
            ranges.append((a, b, threading.current_thread()))

    old = _numba.threads
    _numba.threads = lambda: t
    try:
        parallel_for(kernel, n, "x", grain=grain)
    finally:
        _numba.threads = old
    assert sorted(seen) == list(range(n))
    if len(ranges) > 1:
        assert all(b - a >= grain for a, b, _ in ranges)
        assert len(ranges) <= _numba.PIECES_PER_THREAD * t
    elif n:  # one range: the whole, on the caller's thread
        assert ranges == [(0, n, threading.current_thread())]


def test_a_kernels_error_reaches_the_caller(monkeypatch):
    monkeypatch.setattr(_numba, "threads", lambda: 2)

    def kernel(a, b):
        if a > 0:
            raise ValueError(f"range {a}-{b}")

    with pytest.raises(ValueError, match="range"):
        parallel_for(kernel, 16)


def test_a_call_ends_without_waiting_for_another_callers_work(monkeypatch):
    """The pool's one worker is busy with another call's slow rows: a new call does its
    rows on its own thread and returns while that call still runs."""
    monkeypatch.setattr(_numba, "threads", lambda: 2)
    release = threading.Event()
    started = threading.Event()

    def slow(a, b):
        started.set()
        release.wait(30)

    other = threading.Thread(target=parallel_for, args=(slow, 2))
    other.start()
    try:
        assert started.wait(30)
        who = []
        parallel_for(lambda a, b: who.append(threading.current_thread()), 8)
        assert who == [threading.current_thread()] * 8 and other.is_alive()
    finally:
        release.set()
        other.join(30)


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba's thread count")
def test_results_do_not_depend_on_the_thread_count():
    import numba

    ds = datasets.analytic_defects([(0.3, 0.5), (0.7, 0.5)], [0.5, -0.5], n=64)
    Q = ds["Q"].values
    seeds = np.random.default_rng(0).uniform(0.05, 0.95, (300, 2))
    out = []
    for t in (1, numba.config.NUMBA_NUM_THREADS):
        numba.set_num_threads(t)
        try:
            lam, V = eigh3(Q)
            lines = trace_arrays(TraceField(Q, ds.x.values, ds.y.values), seeds)
        finally:
            numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        out.append((lam, V, lines.points, lines.offsets, lines.n, lines.m))
    for a, b in zip(*out):
        assert np.array_equal(a, b)
