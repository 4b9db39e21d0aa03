"""Defect confidence: stable windings and depleted cores are sure; noise pairs are not."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

POS = [(0.3, 0.3), (0.7, 0.3), (0.3, 0.7), (0.7, 0.7), (0.5, 0.5)]
CHARGES = [0.5, -0.5, -0.5, 0.5, 0.5]


def _noisy(noise_deg, seed=0, n=128, l_n=0.015):
    """The analytic five-defect field with Gaussian noise on every node's director angle
    and 20 % noise on its order."""
    rng = np.random.default_rng(seed)
    base = datasets.analytic_defects(POS, CHARGES, n=n, l_n=l_n)
    Q = base["Q"].values
    th = 0.5 * np.arctan2(2 * Q[..., 0, 1], Q[..., 0, 0] - Q[..., 1, 1])
    S = np.hypot(Q[..., 0, 0] - Q[..., 1, 1], 2 * Q[..., 0, 1])
    th = th + np.deg2rad(noise_deg) * rng.standard_normal(th.shape)
    S = 0.6 * np.clip(S * (1 + 0.2 * rng.standard_normal(S.shape)) / S.max(), 0.01, 1)
    n_ = np.stack([np.cos(th), np.sin(th)], -1)
    return hs.from_director(n_, S=S, x=base.x.values, y=base.y.values, l_n=l_n)


def test_true_defects_are_sure():
    d = datasets.analytic_defects(POS, CHARGES, n=128, l_n=0.015).hyperseed.defects()
    assert len(d) == 5 and d.confidence.min() > 0.9
    sim = datasets.many_defect_square()
    for k, want in enumerate((74, 36, 24, 20)):  # every simulated defect is kept
        assert len(sim.isel(t=k).hyperseed.defects()) == want


def test_noise_windings_are_kept_out_by_default():
    ds = _noisy(30)
    everything = ds.hyperseed.defects(min_confidence=0.0)
    kept = ds.hyperseed.defects()
    assert len(everything) > 30 and len(kept) <= 0.2 * len(everything)
    assert kept.confidence.min() >= 0.5 and everything.confidence.min() < 0.1
    clean = _noisy(10).hyperseed.defects()  # moderate noise: all five, and nothing else
    assert sorted(clean.charges.tolist()) == sorted(CHARGES)


def test_a_tight_pair_without_a_core_is_doubtful():
    x = np.linspace(0, 1, 96)
    X, Y = np.meshgrid(x, x)
    h = x[1] - x[0]
    a, b = (0.5 - 1.5 * h, 0.5), (0.5 + 1.5 * h, 0.5)  # 3 cells apart, constant order
    th = 0.5 * np.arctan2(Y - a[1], X - a[0]) - 0.5 * np.arctan2(Y - b[1], X - b[0])
    ds = hs.from_director(np.stack([np.cos(th), np.sin(th)], -1), S=0.6, x=x, y=x, l_n=0.02)
    d = ds.hyperseed.defects(min_confidence=0.0)
    assert len(d) == 2 and d.confidence.max() < 0.5
    assert len(ds.hyperseed.defects()) == 0


def test_confidence_in_repr_tables_and_settings():
    d = _noisy(20).hyperseed.defects(min_confidence=0.0)
    assert "confidence" in repr(d) and "confidence" in d.to_xarray()
    assert d.table()["columns"][-1] == "confidence" and len(d.summary()["confidence"]) == len(d)
    assert d.settings.min_confidence == 0.0
    given = hs.Defects(np.zeros((1, 2)), [0.5])
    assert given.confidence.tolist() == [1.0]  # defects given by hand are trusted
    with pytest.raises(hs.ParameterError, match="min_confidence"):
        datasets.two_defect_disk().isel(t=-1).hyperseed.defects(min_confidence=2)
