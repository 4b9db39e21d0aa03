"""Line ends carried on to the boundary, a defect or a facing end (seeding/ends.py)."""

from __future__ import annotations

import numpy as np

from hyperseed_nb import datasets
from hyperseed_nb.pipeline import stages_of
from hyperseed_nb.seeding.ends import extend_ends
from hyperseed_nb.seeding.fill import join_ends
from hyperseed_nb.tracing import StopReason, TraceField, TraceSettings

PROX, BOUNDARY, DEFECT = (int(StopReason.PROXIMITY), int(StopReason.BOUNDARY),
                          int(StopReason.DEFECT))  # fmt: skip
LS = 0.1  # l_s: the extensions reach 8 l_s


def _horizontal():
    """A uniform field with n along x on the unit square (lines run along x)."""
    ds = datasets.uniform_field(0.0, n=101)
    return TraceField(ds["Q"].values, ds.x.values, ds.y.values)


def _segment(x0, x1, y):
    x = np.linspace(x0, x1, 41)
    return np.column_stack([x, np.full_like(x, y)])


def test_an_end_that_can_go_on_reaches_the_boundary():
    field = _horizontal()
    lines, stops = extend_ends(
        field, [_segment(0.2, 0.5, 0.5)], np.array([[BOUNDARY, PROX]]), LS,
        settings=TraceSettings(step=0.5),
    )  # fmt: skip
    p = lines[0]
    # carried along x until within l_s / 2 of the right edge; the start is untouched
    assert stops[0].tolist() == [BOUNDARY, BOUNDARY]
    assert 1.0 - 0.5 * LS - 0.01 <= p[-1, 0] <= 1.0 - 0.5 * LS + 1e-9
    assert np.allclose(p[:, 1], 0.5) and np.all(np.diff(p[:, 0]) > 0)
    assert p[0, 0] == 0.2


def test_an_end_next_to_another_line_stays():
    field = _horizontal()
    # a parallel line 0.2 l_s away along the way: the extension would clutter, so none
    other = _segment(0.45, 0.9, 0.52)
    lines, stops = extend_ends(
        field, [_segment(0.2, 0.5, 0.5), other], np.array([[BOUNDARY, PROX], [PROX, PROX]]),
        LS, settings=TraceSettings(step=0.5),
    )  # fmt: skip
    assert np.array_equal(lines[0], _segment(0.2, 0.5, 0.5))
    assert stops[0].tolist() == [BOUNDARY, PROX]


def test_facing_ends_meet_and_are_joined():
    field = _horizontal()
    a, b = _segment(0.1, 0.4, 0.5), _segment(0.7, 0.9, 0.5)  # a gap of 3 l_s between them
    stops = np.array([[BOUNDARY, PROX], [PROX, BOUNDARY]])
    lines, st = extend_ends(field, [a, b], stops, LS, settings=TraceSettings(step=0.5))
    assert st[0, 1] == PROX  # arrived at b's facing end, b's own end is left for the join
    joined, jst = join_ends(lines, st, LS)
    assert len(joined) == 1 and jst[0].tolist() == [BOUNDARY, BOUNDARY]
    assert np.all(np.diff(joined[0][:, 0]) >= 0)


def test_an_end_reaches_a_defect_core():
    ds = datasets.analytic_defects([(0.5, 0.5)], [0.5], n=129, l_n=0.02)
    pipe = stages_of(ds)
    cores = pipe.cores(0)
    field = pipe.trace_field(0)
    # a +1/2's radial line: y = 0.5 for x > 0.5, where n points at the defect
    lines, stops = extend_ends(
        field, [_segment(0.95, 0.75, 0.5)], np.array([[BOUNDARY, PROX]]), LS,
        settings=TraceSettings(step=0.5), cores=cores, defect_reach=0.1,
    )  # fmt: skip
    end = lines[0][-1]
    assert stops[0, 1] == DEFECT
    assert np.hypot(*(end - 0.5)) <= 0.1 + 1e-9
    assert np.hypot(*(end - 0.5)) >= cores[0, 2]  # (never inside the core)


def test_default_placement_has_no_more_interior_ends_than_before_and_no_clutter():
    ds = datasets.two_defect_disk().isel(t=-1)
    m = ds.hyperseed.metrics(ds.hyperseed.hyperstreamlines())
    # a plain Jobard-Lefer leaves 21 on this field (benchmarks/bench_line_ends.py)
    assert m["interior_ends"] <= 21
    assert m["clutter"] == 0.0 and m["coverage"] > 0.99 and m["lines_in_cores"] == 0
