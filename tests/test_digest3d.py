"""Behaviour pin of the 3-D pipeline: disclination lines and hyperstreamlines do not change.

``tests/data/digest3d.npz`` was written by ``python tests/test_digest3d.py`` before the
3-D redesign; any later change to these numbers must be deliberate (regenerate the file
and say why in the commit). Per dataset it pins the disclination lines of ``defects()``,
the default placed lines of ``hyperstreamlines()`` and the lines through a fixed set of
explicit seeds, with the per-line digest of ``tests/test_digest.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from hyperseed_nb import datasets
from hyperseed_nb.sources import lines3d

from .test_digest import _line_digest

REFERENCE = Path(__file__).parent / "data" / "digest3d.npz"
CASES = {
    # a 32^3 quench at t = 10 (one loop; the later snapshots have coarsened to none)
    "quench3d": lambda: datasets.quench3d(n=32).isel(t=0),
    "saturn_ring": lambda: datasets.saturn_ring(n=32, radius_cells=6),
    "wedge_pair": lambda: lines3d.wedge_pair(n=32),
}
# explicit seeds (x, y, z), inside the unit box of every case and off the colloid
SEEDS = np.array(
    [
        [0.2, 0.3, 0.25],
        [0.7, 0.2, 0.4],
        [0.35, 0.75, 0.6],
        [0.8, 0.65, 0.8],
        [0.15, 0.5, 0.5],
        [0.6, 0.45, 0.15],
        [0.45, 0.15, 0.7],
        [0.25, 0.85, 0.3],
        [0.85, 0.35, 0.65],
        [0.5, 0.5, 0.85],
    ]
)


def digest(name: str, ds) -> dict[str, np.ndarray]:
    """The numbers pinned for one 3-D dataset."""
    d = ds.hyperseed.defects()
    out = {
        f"{name}/defect_points": d.points,
        f"{name}/defect_offsets": np.asarray(d.offsets, dtype=np.int64),
        f"{name}/defect_kind": np.asarray(d.kind, dtype=str),
        f"{name}/defect_mean_beta": d.mean_beta,
        f"{name}/defect_lengths": d.lengths,
    }
    runs = {
        "placed": ds.hyperseed.hyperstreamlines(),
        "seeded": ds.hyperseed.hyperstreamlines(SEEDS),
    }
    for run, lines in runs.items():
        for key, val in _line_digest(lines).items():
            out[f"{name}/{run}/{key}"] = val
    return out


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_pipeline3d_digest_unchanged(name, reference):
    got = digest(name, CASES[name]())
    want = {k: v for k, v in reference.items() if k.startswith(name + "/")}
    assert set(got) == set(want)
    for key, val in want.items():
        if val.dtype.kind in "iubU":
            np.testing.assert_array_equal(got[key], val, err_msg=key)
        else:
            np.testing.assert_allclose(got[key], val, rtol=1e-9, atol=1e-9, err_msg=key)


def test_digest3d_sees_a_changed_line():
    """The digest is sensitive: moving one seed by a tenth of a cell changes it (its ends
    and mean point; the 3-D lengths are whole steps and stay the same)."""
    ds = CASES["wedge_pair"]()
    moved = SEEDS.copy()
    moved[0] += [0.1 / 31, 0.0, 0.0]
    a = _line_digest(ds.hyperseed.hyperstreamlines(SEEDS))
    b = _line_digest(ds.hyperseed.hyperstreamlines(moved))
    for key in ("ends", "mean"):
        assert not np.allclose(a[key], b[key], rtol=1e-9, atol=1e-9), key


if __name__ == "__main__":  # regenerate the reference (only for a deliberate change)
    arrays = {}
    for case, make in CASES.items():
        arrays.update(digest(case, make()))
    REFERENCE.parent.mkdir(exist_ok=True)
    np.savez_compressed(REFERENCE, **arrays)
    print(f"wrote {REFERENCE} ({len(arrays)} arrays)", file=sys.stderr)
