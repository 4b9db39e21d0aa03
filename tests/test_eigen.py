import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.field.eigen import biaxiality_of, eigh3, westin_from_eigenvalues

BACKENDS = ["closed", "jacobi", "numpy"]


def _random_q(rng, n):
    A = rng.normal(size=(n, 3, 3))
    A = 0.5 * (A + np.swapaxes(A, -1, -2))
    return A - np.trace(A, axis1=-2, axis2=-1)[:, None, None] * np.eye(3) / 3


def _uniaxial(rng, n, S=0.5):
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    return S * (v[:, :, None] * v[:, None, :] - np.eye(3) / 3)


def _test_set(rng):
    R = _random_q(rng, 2000)
    U = _uniaxial(rng, 500)
    Uo = _uniaxial(rng, 500, S=-0.3)  # oblate: degenerate top pair
    near = U + 1e-9 * R[:500]
    planar = np.zeros((3, 3, 3))
    for k in range(3):
        planar[k] = np.eye(3) / 3
        planar[k][k, k] = -2 / 3
    # equally spaced eigenvalues (det C = 0: where the closed form switches between the
    # top and the bottom eigenvalue as the isolated one), rotated, and just either side
    Rot = np.linalg.qr(rng.normal(size=(300, 3, 3)))[0]
    mid = np.einsum("nij,j,nkj->nik", Rot, [0.4, 0.0, -0.4], Rot)
    mid = np.concatenate([mid, mid + 1e-7 * R[:300], mid - 1e-7 * R[:300]])
    return np.concatenate([R, U, Uo, near, planar, mid, np.zeros((2, 3, 3))])


@pytest.mark.parametrize("backend", BACKENDS)
def test_matches_eigh(backend):
    rng = np.random.default_rng(1)
    A = _test_set(rng)
    lam, V = eigh3(A, backend=backend)
    ref = np.linalg.eigvalsh(A)[:, ::-1]
    np.testing.assert_allclose(lam, ref, atol=1e-10, rtol=0)
    # orthonormal, right-handed
    np.testing.assert_allclose(
        np.einsum("nki,nli->nkl", V, V), np.broadcast_to(np.eye(3), A.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(V), 1.0, atol=1e-12)
    # reconstruction A = sum_k lam_k v_k v_k (valid also for degenerate pairs)
    rec = np.einsum("nki,nk,nkj->nij", V, lam, V)
    np.testing.assert_allclose(rec, A, atol=1e-12)
    # eigenvectors of separated eigenvalues agree with eigh up to sign
    w, U = np.linalg.eigh(A)
    U = U[:, :, ::-1]
    w = w[:, ::-1]
    for k in range(3):
        gaps = np.min(np.abs(w[:, [k]] - np.delete(w, k, axis=1)), axis=1)
        ok = gaps > 1e-3
        dots = np.abs(np.einsum("ni,ni->n", V[ok, k], U[ok, :, k]))
        np.testing.assert_allclose(dots, 1.0, atol=1e-10)


@pytest.mark.parametrize("backend", BACKENDS)
def test_sign_convention(backend):
    rng = np.random.default_rng(2)
    _, V = eigh3(_random_q(rng, 200), backend=backend)
    for r in (0, 1):
        v = V[:, r]
        big = np.take_along_axis(v, np.argmax(np.abs(v), axis=1)[:, None], axis=1)
        assert np.all(big > 0)
    np.testing.assert_allclose(V[:, 2], np.cross(V[:, 0], V[:, 1]), atol=1e-14)


def test_nan_input_gives_nan():
    A = np.full((2, 3, 3), np.nan)
    A[1] = 0.0
    for backend in BACKENDS:
        lam, _ = eigh3(A, backend=backend)
        assert np.all(np.isnan(lam[0]))
        np.testing.assert_allclose(lam[1], 0.0)


def test_westin_textbook():
    # eigenvalues of D for isotropic, uniaxial (S=1) and planar (S=-1/2 -> oblate) tensors
    iso = westin_from_eigenvalues(np.array([1 / 3, 1 / 3, 1 / 3]))
    uni = westin_from_eigenvalues(np.array([1.0, 0.0, 0.0]))
    pla = westin_from_eigenvalues(np.array([0.5, 0.5, 0.0]))
    np.testing.assert_allclose(iso, [0, 0, 1], atol=1e-12)  # (c_l, c_p, c_s)
    np.testing.assert_allclose(uni, [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(pla, [0, 1, 0], atol=1e-12)


def test_westin_field_sums_to_one_in_range():
    rng = np.random.default_rng(3)
    Q = _random_q(rng, 400).reshape(20, 20, 3, 3) * 0.1
    ds = hs.from_arrays(Q, x=np.arange(20.0), y=np.arange(20.0))
    w = ds.hyperseed.westin()
    tot = w["c_l"] + w["c_p"] + w["c_s"]
    np.testing.assert_allclose(tot.values, 1.0, atol=1e-12)
    for k in ("c_l", "c_p", "c_s"):
        assert float(w[k].min()) >= 0 and float(w[k].max()) <= 1


def test_westin_textbook_fields():
    x = np.arange(3.0)
    iso = hs.from_arrays(np.zeros((3, 3, 3, 3)), x=x, y=x).hyperseed.westin()
    n = np.zeros((3, 3, 3))
    n[..., 2] = 1
    uni = hs.from_director(n, 1.0, x=x, y=x).hyperseed.westin()
    pla = hs.from_director(n, -0.5, x=x, y=x).hyperseed.westin()
    for w, ref in ((iso, (1, 0, 0)), (uni, (0, 1, 0)), (pla, (0, 0, 1))):
        got = [float(w[k].mean()) for k in ("c_s", "c_l", "c_p")]
        np.testing.assert_allclose(got, ref, atol=1e-12)


def test_eigen_dataset_layout_and_order():
    ds = datasets.analytic_defects(n=32)
    e = ds.hyperseed.eigen()
    assert e["eigenvalues"].dims == ("y", "x", "eig")
    assert e["n"].dims == ("y", "x", "i")
    lam = e["eigenvalues"].values
    assert np.all(np.diff(lam, axis=-1) <= 1e-15)
    np.testing.assert_allclose(lam.sum(-1), 1.0, atol=1e-12)  # trace of D
    far = e["S"].values[0, 0]
    assert abs(far - 0.6) < 0.01
    assert float(e["biaxiality"].max()) < 1e-10  # melted uniaxial core


def test_eigen_time_and_dask():
    pytest.importorskip("dask")
    ds = datasets.analytic_defects(n=16)
    Qt = np.stack([ds["Q"].values, 0.5 * ds["Q"].values])
    dt = hs.from_arrays(Qt, x=ds.x, y=ds.y, t=[0, 1])
    eager = dt.hyperseed.eigen()
    lazy = dt.chunk({"t": 1}).hyperseed.eigen()
    assert lazy["eigenvalues"].chunks is not None
    np.testing.assert_allclose(lazy["eigenvalues"].compute(), eager["eigenvalues"])
    np.testing.assert_allclose(lazy["n"].compute(), eager["n"])
    w = dt.chunk({"t": 1}).hyperseed.westin()
    assert w["c_l"].dims == ("t", "y", "x")


def test_biaxiality_values():
    n = np.array([1.0, 0, 0])
    U = 0.5 * (np.outer(n, n) - np.eye(3) / 3)
    B = np.diag([0.3, 0.0, -0.3])  # maximal biaxiality: det = 0
    np.testing.assert_allclose(
        biaxiality_of(np.stack([U, B, np.zeros((3, 3))])), [0, 1, 0], atol=1e-12
    )


def _rotation(a, b, c):
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    Rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    Rx = np.array([[1, 0, 0], [0, cc, -sc], [0, sc, cc]])
    return Rz @ Ry @ Rx


angles = st.floats(-np.pi, np.pi, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(a=angles, b=angles, c=angles, seed=st.integers(0, 2**31 - 1))
def test_rotation_invariance_equivariance(a, b, c, seed):
    rng = np.random.default_rng(seed)
    A = _random_q(rng, 16)
    R = _rotation(a, b, c)
    B = R @ A @ R.T
    la, Va = eigh3(A)
    lb, Vb = eigh3(B)
    np.testing.assert_allclose(lb, la, atol=1e-12)
    w = np.linalg.eigvalsh(A)[:, ::-1]
    gap = np.min(np.abs(np.diff(w, axis=1)), axis=1) > 1e-4
    for k in range(3):
        rotated = Va[:, k] @ R.T
        dots = np.abs(np.einsum("ni,ni->n", rotated[gap], Vb[gap, k]))
        np.testing.assert_allclose(dots, 1.0, atol=1e-8)


@settings(max_examples=30, deadline=None)
@given(S=st.floats(0.01, 1.0), a=angles, b=angles)
def test_uniaxial_major_eigenvector_is_director(S, a, b):
    n = np.array([np.cos(a) * np.cos(b), np.sin(a) * np.cos(b), np.sin(b)])
    Q = S * (np.outer(n, n) - np.eye(3) / 3)
    lam, V = eigh3(Q[None])
    assert abs(abs(V[0, 0] @ n) - 1) < 1e-12
    np.testing.assert_allclose(lam[0], [2 * S / 3, -S / 3, -S / 3], atol=1e-12)


def test_blocked_batch_equals_one_tensor_at_a_time():
    """The batch runs blocks of tensors through one vectorised loop; every tensor must
    come out exactly as the solver gives it alone, special ones too (isotropic, NaN,
    uniaxial, tiny), wherever they fall in a block, and for counts that do not fill one."""
    from hyperseed_nb.field.eigen import EIG_BLOCK, _eig3_fast

    rng = np.random.default_rng(11)
    n = 3 * EIG_BLOCK + 5
    A = rng.normal(size=(n, 3, 3))
    A = 0.5 * (A + np.swapaxes(A, 1, 2))
    for k in (0, EIG_BLOCK - 1, EIG_BLOCK, n - 1):
        A[k] = 0.0  # isotropic
    A[7, 1, 1] = np.nan
    A[EIG_BLOCK + 3] = np.diag([0.4, -0.2, -0.2])  # uniaxial: a degenerate pair
    A[2 * EIG_BLOCK + 1] = np.diag([1e-200, 0.0, 0.0])
    lam, vec = eigh3(A)
    for k in range(n):
        a = A[k]
        one = _eig3_fast(a[0, 0], a[0, 1], a[0, 2], a[1, 1], a[1, 2], a[2, 2])
        np.testing.assert_array_equal(lam[k], one[:3])
        np.testing.assert_array_equal(vec[k, :2].ravel(), one[3:])
    assert np.isnan(lam[7]).all() and np.isnan(vec[7]).all()
    np.testing.assert_array_equal(vec[0], np.eye(3))
    for size in (1, 5, EIG_BLOCK + 1):
        np.testing.assert_array_equal(eigh3(A[:size])[0], lam[:size])


@pytest.mark.parametrize("kind", ["random", "uniaxial", "isotropic"])
def test_public_eigen_matches_eigh(kind):
    """ds.hyperseed.eigen() (the fused kernel) against np.linalg.eigh of the same Q, on
    random, uniaxial (a degenerate pair) and isotropic (all equal) tensors."""
    rng = np.random.default_rng(5)
    shape = (40, 50)
    if kind == "random":
        Q = _random_q(rng, 2000).reshape(shape + (3, 3)) * 0.2
    elif kind == "uniaxial":
        Q = _uniaxial(rng, 2000, S=0.4).reshape(shape + (3, 3))
    else:
        Q = np.zeros(shape + (3, 3))
    ds = hs.from_arrays(Q, x=np.linspace(0, 1, 50), y=np.linspace(0, 1, 40))
    e = ds.hyperseed.eigen()
    w, U = np.linalg.eigh(Q)
    lam = e["eigenvalues"].values
    np.testing.assert_allclose(lam, w[..., ::-1] + 1 / 3, atol=1e-12)
    np.testing.assert_allclose(e["S"].values, 1.5 * w[..., -1], atol=1e-12)
    np.testing.assert_allclose(e["biaxiality"].values, biaxiality_of(Q), atol=1e-9)
    n, m, l = (e[k].values for k in ("n", "m", "l"))
    frame = np.stack([n, m, l], axis=-2)
    np.testing.assert_allclose(np.linalg.det(frame), 1.0, atol=1e-12)
    rec = np.einsum("...ki,...k,...kj->...ij", frame, lam - 1 / 3, frame)
    np.testing.assert_allclose(rec, Q, atol=1e-12)
    if kind == "uniaxial":  # the isolated eigenvector is eigh's, up to sign
        np.testing.assert_allclose(np.abs(np.sum(n * U[..., :, -1], -1)), 1.0, atol=1e-10)
    if kind == "isotropic":
        np.testing.assert_array_equal(n, np.broadcast_to([1.0, 0, 0], n.shape))
        assert float(np.abs(e["biaxiality"]).max()) == 0.0
    assert e["n"].dims == ("y", "x", "i") and e["S"].dims == ("y", "x")
    np.testing.assert_array_equal(e["x"].values, ds["x"].values)
