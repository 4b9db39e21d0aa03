import importlib

import numpy as np
import pytest

from hyperseed_nb.errors import HyperseedWarning, ParameterError

from .winding import count_defects

sim = importlib.import_module("hyperseed_nb.sources.simulate")  # (hs.simulate: the function)
ldg = importlib.import_module("hyperseed_nb.sources.ldg")  # the model and its kernels


def test_parameters_closed_form():
    p = sim.LdGParameters()
    S = np.linspace(0.01, 1.2, 20001)
    f = p.bulk_energy(S)
    assert abs(S[np.argmin(f)] - p.S0) < 1e-4
    assert abs(p.l_n - np.sqrt(p.L1)) < 1e-15


@pytest.mark.parametrize("boundary", ["periodic", "dirichlet"])
def test_free_energy_never_increases(boundary):
    ds = sim.simulate(n=48, l_n=0.05, boundary=boundary, times=np.arange(0.5, 12, 0.5), rng=3)
    F = ds["free_energy"].values
    assert np.all(np.diff(F) <= 1e-12 * np.abs(F).max())
    assert F[-1] < F[0]


def test_free_energy_decreases_on_disk_with_large_dt():
    ds = sim.simulate(
        n=48,
        l_n=0.06,
        domain="disk",
        anchoring="planar",
        times=np.arange(1, 20.0),
        dt=0.9,
        rng=1,
        scheme="imex",
    )
    F = ds["free_energy"].values
    assert np.all(np.diff(F) <= 1e-12 * np.abs(F).max())


@pytest.mark.parametrize("boundary", ["periodic", "dirichlet"])
def test_uniform_stays_uniform(boundary):
    p = sim.LdGParameters()
    ds = sim.simulate(
        n=32, l_n=0.07, boundary=boundary, initial="uniform", angle=0.4, times=[1.0, 3.0]
    )
    Q = ds["Q"].values
    ref = sim.to_tensor(sim._director_q(np.array(0.4), p.S0))
    np.testing.assert_allclose(Q, np.broadcast_to(ref, Q.shape), atol=1e-12)


def test_bulk_order_relaxes_to_S0():
    p = sim.LdGParameters()
    n0 = np.array([np.cos(0.3), np.sin(0.3), 0.0])
    Q0 = 0.3 * (np.outer(n0, n0) - np.eye(3) / 3)
    Q0 = np.broadcast_to(Q0, (24, 24, 3, 3))
    ds = sim.simulate(n=24, l_n=0.09, initial=Q0, times=[40.0])
    S = 1.5 * np.linalg.eigvalsh(ds["Q"].values[0])[..., -1]
    assert np.max(np.abs(S - p.S0)) < 1e-3


def test_symmetric_traceless_and_metadata():
    ds = sim.simulate(n=32, l_n=0.07, out_of_plane=True, times=[2.0], rng=0)
    Q = ds["Q"].values
    np.testing.assert_allclose(Q, np.swapaxes(Q, -1, -2), atol=1e-12)
    np.testing.assert_allclose(np.trace(Q, axis1=-2, axis2=-1), 0, atol=1e-12)
    assert np.abs(Q[..., 0, 2]).max() > 0  # out-of-plane components evolve
    for k in ("a", "b", "c", "L1", "Gamma", "l_n", "S0", "dt", "tau"):
        assert k in ds.attrs
    assert ds["Q"].dims == ("t", "y", "x", "i", "j")
    assert ds["free_energy"].dims == ("t",)


def test_dirichlet_anchoring_held_exactly():
    ds = sim.simulate(
        n=40,
        l_n=0.07,
        domain="disk",
        anchoring="homeotropic",
        initial="random",
        times=[1.0, 4.0],
        rng=2,
    )
    mask = ds["mask"].values
    X, Y = np.meshgrid(ds.x.values, ds.y.values)
    phi = np.arctan2(Y, X)
    ref = sim.to_tensor(sim._director_q(phi, ds.attrs["S0"]))
    for k in range(2):
        np.testing.assert_array_equal(ds["Q"].values[k][~mask], ref[~mask])
    sq = sim.simulate(
        n=32, l_n=0.07, boundary="dirichlet", initial="random", times=[2.0], rng=4, amplitude=1.0
    )
    q0 = sim.simulate(
        n=32, l_n=0.07, boundary="dirichlet", initial="random", times=[0.0], rng=4, amplitude=1.0
    )
    for edge in (np.s_[0, :], np.s_[-1, :], np.s_[:, 0], np.s_[:, -1]):
        np.testing.assert_array_equal(sq["Q"].values[0][edge], q0["Q"].values[0][edge])


def test_free_anchoring_relaxes_to_uniform():
    ds = sim.simulate(
        n=40,
        l_n=0.07,
        domain="disk",
        anchoring="free",
        initial="defects",
        defects=([(0.05, 0.0)], [0.5]),
        times=[200.0],
    )
    assert count_defects(ds["Q"].values[0], mask=ds["mask"].values) == (0, 0)


def test_pair_annihilates():
    ds = sim.simulate(
        n=64,
        l_n=0.035,
        length=1.0,
        boundary="dirichlet",
        initial="defects",
        defects=([(0.45, 0.5), (0.55, 0.5)], [0.5, -0.5]),
        times=[0.5, 40.0],
    )
    assert count_defects(ds["Q"].values[0]) == (1, 1)
    assert count_defects(ds["Q"].values[1]) == (0, 0)


def test_same_rng_same_result():
    a = sim.simulate(n=32, l_n=0.07, times=[1.0], rng=7)
    b = sim.simulate(n=32, l_n=0.07, times=[1.0], rng=7)
    c = sim.simulate(n=32, l_n=0.07, times=[1.0], rng=8)
    np.testing.assert_array_equal(a["Q"].values, b["Q"].values)
    assert not np.array_equal(a["Q"].values, c["Q"].values)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(L1=-1.0), "L1 must be > 0"),
        (dict(dt=5.0), "cannot resolve the bulk relaxation time"),
        (dict(dt=0.0), "dt must be"),
        (dict(n=16, l_n=0.01), "cannot resolve l_n"),
        (dict(domain="disk", anchoring="sideways"), "Unknown anchoring"),
        (dict(domain="cube"), "Unknown domain"),
        (dict(a=1.0), "isotropic|no nematic"),
        (dict(times=[2.0, 1.0]), "strictly increasing"),
        (dict(initial="defects"), "defects="),
        (dict(boundary="dirichlet", mask=np.zeros((32, 32), bool)), "no interior"),
    ],
)
def test_bad_input_raises_before_work(kwargs, match):
    args = dict(n=32, l_n=0.07, times=[1.0])
    if "L1" in kwargs:
        del args["l_n"]
    args.update(kwargs)
    with pytest.raises(ParameterError, match=match):
        sim.simulate(**args)


def test_coarse_grid_warns():
    with pytest.warns(HyperseedWarning, match="under-resolved"):
        sim.simulate(n=32, l_n=0.04, times=[0.1])


def test_explicit_reference_agrees_with_bulk_kernel():
    rng = np.random.default_rng(0)
    q = 0.3 * rng.standard_normal((5, 6, 7))
    p = sim.LdGParameters()
    out = np.empty_like(q)
    ldg._bulk_rhs(q, out, p.a, p.b, p.c, p.Gamma, 0.0)
    np.testing.assert_allclose(-out, p.Gamma * ldg.bulk_force(q, p), atol=1e-14)
