"""No line enters a defect core: a noisy 20-defect field (2-D), a loop plus a line (3-D)."""

from __future__ import annotations

import numpy as np
import pytest

from hyperseed_nb import datasets
from hyperseed_nb.pipeline import stages_of
from hyperseed_nb.sources.lines3d import _field, _loop, _planar, _straight, _z_line


def _twenty_defects(noise: float):
    """20 alternating +-1/2 defects at random spots of the unit square, node noise."""
    pos = np.random.default_rng(3).uniform(0.1, 0.9, size=(20, 2))
    return datasets.analytic_defects(pos, [0.5, -0.5] * 10, n=256, l_n=0.01, noise=noise, rng=1)


def _loop_plus_line(noise: float):
    """A twist loop of radius 0.25 about the centre and a wedge line along z at
    (0.85, 0.5): their director angles add (both turn n about z)."""
    _, loop_distance, (e1, e2) = _loop(0.25, 0.0)
    _, line_distance = _straight([(0.85, 0.5)], [0.5], "wedge")

    def director(p):
        r = p - 0.5
        a = np.hypot(r @ e1, r @ e2) - 0.25
        phi = 0.5 * np.arctan2(r[..., 2], a) + 0.5 * np.arctan2(p[..., 1] - 0.5, p[..., 0] - 0.85)
        return _planar(phi)

    s = np.linspace(0, 2 * np.pi, 128, endpoint=False)
    ring = 0.5 + 0.25 * (np.cos(s)[:, None] * e1 + np.sin(s)[:, None] * e2)
    return _field(
        director, lambda p: np.minimum(loop_distance(p), line_distance(p)), 48, 0.04, 0.6,
        noise, 1, [ring, _z_line(0.85, 0.5)], [True, False], ["loop", "open"], "loop_plus_line",
    )  # fmt: skip


@pytest.mark.parametrize("noise", [0.0, 0.1])
def test_no_line_enters_a_core_of_a_noisy_twenty_defect_field(noise):
    ds = _twenty_defects(noise)
    cores = stages_of(ds).cores(0)
    assert len(cores) >= 20  # (noise may add pairs; each has its core)
    seeds = np.random.default_rng(0).uniform(0.02, 0.98, size=(2000, 2))
    for lines in (
        ds.hyperseed.hyperstreamlines(),  # the default placement
        ds.hyperseed.hyperstreamlines(method="evenly"),
        ds.hyperseed.hyperstreamlines(method="uniform"),
        ds.hyperseed.hyperstreamlines(seeds=seeds),
    ):
        assert ds.hyperseed.metrics(lines)["lines_in_cores"] == 0
        p = lines.points[:, :2]
        d = np.linalg.norm(p[:, None, :] - cores[None, :, :2], axis=2)
        assert np.all(d >= cores[None, :, 2])  # every point on or outside every core
    # (the measure sees lines that do run through the cores)
    free = ds.hyperseed.hyperstreamlines(seeds=seeds, stop_at_defects=False)
    assert ds.hyperseed.metrics(free)["lines_in_cores"] > 10


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_no_line_enters_the_core_of_a_loop_or_a_line(noise):
    ds = _loop_plus_line(noise)
    d = ds.hyperseed.defects()
    assert sorted(d.kind.tolist()) == ["loop", "open"]
    lines = ds.hyperseed.hyperstreamlines()
    m = ds.hyperseed.metrics(lines)
    assert m["lines"] > 50 and m["coverage"] > 0.95
    assert m["lines_in_cores"] == 0
