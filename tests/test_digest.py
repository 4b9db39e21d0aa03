"""Behaviour pin: the defects, seeds and lines of the built-in datasets do not change.

``tests/data/digest.npz`` was written by the code before the package was split into
stage subpackages (commit 376b044, ``python tests/test_digest.py``); any later change
to these numbers must be deliberate (regenerate the file and say why in the commit).
The evenly-spaced lines were pinned too until the separated placement replaced the
raster Jobard-Lefer (issue 13); the paper's method (``fill=False``) and the uniform
baseline still match the first version exactly.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from hyperseed_nb import datasets

REFERENCE = Path(__file__).parent / "data" / "digest.npz"
CASES = {
    "uniform_disk": lambda: datasets.uniform_disk().isel(t=-1),
    "two_defect_disk": lambda: datasets.two_defect_disk().isel(t=-1),
    "many_defect_square": lambda: datasets.many_defect_square(times=(80.0,)).isel(t=0),
}
METHODS = ("topological", "uniform")  # the paper's method and a baseline, unfilled


def _line_digest(lines) -> dict[str, np.ndarray]:
    """Per line: point count, length, both end points, the mean point and the stop codes."""
    off = lines.offsets
    first = lines.points[off[:-1]] if len(lines) else np.zeros((0, 3))
    last = lines.points[off[1:] - 1] if len(lines) else np.zeros((0, 3))
    sums = np.add.reduceat(lines.points, off[:-1], axis=0) if len(lines) else np.zeros((0, 3))
    return {
        "counts": np.diff(off),
        "lengths": lines.lengths(),
        "ends": np.hstack([first, last]),
        "mean": sums / np.maximum(np.diff(off), 1)[:, None],
        "stops": np.column_stack([lines.stop_start, lines.stop_end]).astype(np.int64),
        "lam_mean": np.add.reduceat(lines.eigenvalues, off[:-1], axis=0)
        / np.maximum(np.diff(off), 1)[:, None]
        if len(lines)
        else np.zeros((0, 3)),
    }


def digest(name: str, ds) -> dict[str, np.ndarray]:
    """The numbers pinned for one dataset."""
    spacing = 2 * float(ds.attrs["l_n"])
    d = ds.hyperseed.defects()
    s = ds.hyperseed.seeds(spacing)
    out = {
        f"{name}/defect_positions": d.positions,
        f"{name}/defect_charges": d.charges,
        f"{name}/seed_points": s.points,
        f"{name}/seed_direction": s.direction.astype(np.int64),
    }
    for method in METHODS:
        lines = ds.hyperseed.hyperstreamlines(spacing=spacing, method=method, fill=False)
        for key, val in _line_digest(lines).items():
            out[f"{name}/{method}/{key}"] = val
    return out


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_pipeline_digest_unchanged(name, reference):
    got = digest(name, CASES[name]())
    want = {k: v for k, v in reference.items() if k.startswith(name + "/")}
    assert set(got) == set(want)
    for key, val in want.items():
        if val.dtype.kind in "iub":
            np.testing.assert_array_equal(got[key], val, err_msg=key)
        else:
            np.testing.assert_allclose(got[key], val, rtol=1e-9, atol=1e-9, err_msg=key)


def test_digest_sees_a_changed_line():
    """The digest is sensitive: moving one seed by a tenth of a cell changes it."""
    ds = CASES["two_defect_disk"]()
    s = ds.hyperseed.seeds(0.04)
    a = _line_digest(ds.hyperseed.hyperstreamlines(s.points))
    b = _line_digest(ds.hyperseed.hyperstreamlines(s.points + [0.1 * 1 / 120, 0.0]))
    assert not np.allclose(a["lengths"], b["lengths"], rtol=1e-9, atol=1e-9)


if __name__ == "__main__":  # regenerate the reference (only for a deliberate change)
    arrays = {}
    for case, make in CASES.items():
        arrays.update(digest(case, make()))
    REFERENCE.parent.mkdir(exist_ok=True)
    np.savez_compressed(REFERENCE, **arrays)
    print(f"wrote {REFERENCE} ({len(arrays)} arrays)", file=sys.stderr)
