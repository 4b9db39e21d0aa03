"""Batched eigen-analysis of Q / D = Q + I/3, Westin metrics, order and biaxiality.

Output order and signs (documented in the README):

* eigenvalues in decreasing order, ``lambda1 >= lambda2 >= lambda3``;
* eigenvectors ``n, m, l`` (major, secondary, tertiary) are unit vectors; ``n`` and
  ``m`` are signed so that their component of largest magnitude is positive, and
  ``l = n x m`` (a right-handed frame). The sign carries no physics (n = -n).
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .._numba import HAVE_NUMBA, njit, parallel_for
from .jacobi import _jacobi_range, _put_frame, _sym

IN_PLANE_MIN = 0.1
"""Below this length of its in-plane part (n within about 6 degrees of z) the director has
no in-plane direction: no in-plane line is traced there, and its lattice winding is not
resolved (the projected angle turns faster than the lattice samples it)."""


@njit(cache=True, inline="always")
def _eig3_fast(a00, a01, a02, a11, a12, a22):  # pragma: no cover - compiled
    """The most isolated eigenvalue in closed form + one exact plane rotation, accurate
    near degeneracy.

    The shifted, scaled matrix C = (A - q I) / p has eigenvalues 2 cos(phi + 2 pi k / 3)
    with spread >= 3, so the most isolated one has a gap >= 1.5: its eigenvector from
    a cross product of rows of C - mu I is accurate to round-off. The remaining 2x2
    block in the orthogonal plane is diagonalised exactly by one Jacobi rotation, so
    (nearly) degenerate pairs (uniaxial, planar Q) need no eigenvalue formula at all.

    Written with selects only (no branch, no early return; the isotropic and NaN
    cases are chosen at the end), and inlined: a loop over tensors calling it
    becomes vector code (:func:`_eig_block`, 2.7x the branching version on one core).
    """
    q = (a00 + a11 + a22) / 3.0
    b00 = a00 - q
    b11 = a11 - q
    b22 = a22 - q
    p2 = (b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0
    iso = not (p2 > 1e-300)
    p = math.sqrt(p2)
    ip = 1.0 / p
    c00 = b00 * ip
    c11 = b11 * ip
    c22 = b22 * ip
    c01 = a01 * ip
    c02 = a02 * ip
    c12 = a12 * ip
    det = (
        c00 * (c11 * c22 - c12 * c12)
        - c01 * (c01 * c22 - c12 * c02)
        + c02 * (c01 * c12 - c11 * c02)
    )
    r = 0.5 * det
    r = 1.0 if r > 1.0 else (-1.0 if r < -1.0 else r)
    ar = abs(r)
    c = 0.86609252 + ar * (0.16521472 + ar * (-0.04063051 + ar * 0.00937448))
    c -= (c * (4.0 * c * c - 3.0) - ar) / (12.0 * c * c - 3.0)
    c -= (c * (4.0 * c * c - 3.0) - ar) / (12.0 * c * c - 3.0)
    top = r >= 0.0
    mu = 2.0 * c if top else -2.0 * c
    r00, r01, r02 = c00 - mu, c01, c02
    r10, r11, r12 = c01, c11 - mu, c12
    r20, r21, r22 = c02, c12, c22 - mu
    x0 = r01 * r12 - r02 * r11
    x1 = r02 * r10 - r00 * r12
    x2 = r00 * r11 - r01 * r10
    nx = x0 * x0 + x1 * x1 + x2 * x2
    y0 = r01 * r22 - r02 * r21
    y1 = r02 * r20 - r00 * r22
    y2 = r00 * r21 - r01 * r20
    ny = y0 * y0 + y1 * y1 + y2 * y2
    z0 = r11 * r22 - r12 * r21
    z1 = r12 * r20 - r10 * r22
    z2 = r10 * r21 - r11 * r20
    nz = z0 * z0 + z1 * z1 + z2 * z2
    sy = ny > nx
    x0 = y0 if sy else x0
    x1 = y1 if sy else x1
    x2 = y2 if sy else x2
    nx = ny if sy else nx
    sz = nz > nx
    x0 = z0 if sz else x0
    x1 = z1 if sz else x1
    x2 = z2 if sz else x2
    nx = nz if sz else nx
    inv = 1.0 / math.sqrt(nx)
    e0, e1, e2 = x0 * inv, x1 * inv, x2 * inv
    ae0, ae1, ae2 = abs(e0), abs(e1), abs(e2)
    c0_ = (ae0 <= ae1) & (ae0 <= ae2)
    c1_ = ae1 <= ae2
    f0 = 0.0 if c0_ else (-e2 if c1_ else e1)
    f1 = e2 if c0_ else (0.0 if c1_ else -e0)
    f2 = -e1 if c0_ else (e0 if c1_ else 0.0)
    inv = 1.0 / math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    f0, f1, f2 = f0 * inv, f1 * inv, f2 * inv
    g0 = e1 * f2 - e2 * f1
    g1 = e2 * f0 - e0 * f2
    g2 = e0 * f1 - e1 * f0
    ce0 = c00 * e0 + c01 * e1 + c02 * e2
    ce1 = c01 * e0 + c11 * e1 + c12 * e2
    ce2 = c02 * e0 + c12 * e1 + c22 * e2
    cf0 = c00 * f0 + c01 * f1 + c02 * f2
    cf1 = c01 * f0 + c11 * f1 + c12 * f2
    cf2 = c02 * f0 + c12 * f1 + c22 * f2
    cg0 = c00 * g0 + c01 * g1 + c02 * g2
    cg1 = c01 * g0 + c11 * g1 + c12 * g2
    cg2 = c02 * g0 + c12 * g1 + c22 * g2
    nu_e = e0 * ce0 + e1 * ce1 + e2 * ce2
    bff = f0 * cf0 + f1 * cf1 + f2 * cf2
    bfg = f0 * cg0 + f1 * cg1 + f2 * cg2
    bgg = g0 * cg0 + g1 * cg1 + g2 * cg2
    zero = bfg == 0.0
    theta = (bgg - bff) / (2.0 * bfg)
    t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
    t = -t if theta < 0.0 else t
    cc = 1.0 / math.sqrt(t * t + 1.0)
    ss = t * cc
    cc = 1.0 if zero else cc
    ss = 0.0 if zero else ss
    nu_a = bff * cc * cc - 2.0 * bfg * cc * ss + bgg * ss * ss
    nu_b = bff * ss * ss + 2.0 * bfg * cc * ss + bgg * cc * cc
    a0, a1, a2 = cc * f0 - ss * g0, cc * f1 - ss * g1, cc * f2 - ss * g2
    d0, d1, d2 = ss * f0 + cc * g0, ss * f1 + cc * g1, ss * f2 + cc * g2
    sw = nu_b > nu_a
    na = nu_b if sw else nu_a
    nb = nu_a if sw else nu_b
    A0 = d0 if sw else a0
    A1 = d1 if sw else a1
    A2 = d2 if sw else a2
    D0 = a0 if sw else d0
    D1 = a1 if sw else d1
    D2 = a2 if sw else d2
    l0 = nu_e if top else na
    l1 = na if top else nb
    l2 = nb if top else nu_e
    u0 = e0 if top else A0
    u1 = e1 if top else A1
    u2 = e2 if top else A2
    v0 = A0 if top else D0
    v1 = A1 if top else D1
    v2 = A2 if top else D2
    # the largest component positive
    bu = u1 if abs(u1) > abs(u0) else u0
    bu = u2 if abs(u2) > abs(bu) else bu
    su = -1.0 if bu < 0.0 else 1.0
    u0, u1, u2 = su * u0, su * u1, su * u2
    bv = v1 if abs(v1) > abs(v0) else v0
    bv = v2 if abs(v2) > abs(bv) else bv
    sv = -1.0 if bv < 0.0 else 1.0
    v0, v1, v2 = sv * v0, sv * v1, sv * v2
    L0, L1, L2 = q + p * l0, q + p * l1, q + p * l2
    # isotropic (or NaN) tensors: any frame
    nan = p2 != p2
    L0 = q if iso else L0
    L1 = q if iso else L1
    L2 = q if iso else L2
    u0 = (math.nan if nan else 1.0) if iso else u0
    u1 = (math.nan if nan else 0.0) if iso else u1
    u2 = (math.nan if nan else 0.0) if iso else u2
    v0 = (math.nan if nan else 0.0) if iso else v0
    v1 = (math.nan if nan else 1.0) if iso else v1
    v2 = (math.nan if nan else 0.0) if iso else v2
    L0 = math.nan if nan else L0
    L1 = math.nan if nan else L1
    L2 = math.nan if nan else L2
    return L0, L1, L2, u0, u1, u2, v0, v1, v2


EIG_BLOCK = 64  # tensors per block of the closed-form batch


@njit(cache=True)
def _eig_blocks(A, lam, V, b0, b1):  # pragma: no cover - compiled
    """Blocks b0 to b1 (EIG_BLOCK tensors each) through :func:`_eig_block`."""
    N = A.shape[0]
    for b in range(b0, b1):
        _eig_block(A, lam, V, b * EIG_BLOCK, min(N, (b + 1) * EIG_BLOCK))


@njit(cache=True)
def _eig_block(A, lam, V, a, b):  # pragma: no cover - compiled
    """Tensors a to b through :func:`_eig3_fast` in one loop over a contiguous work
    array (one column per tensor, passed whole with a count: a sliced view would hide
    its unit stride from the vectoriser)."""
    w = np.empty((15, EIG_BLOCK))
    n = b - a
    _solve_block(A, w, a, n)
    for j in range(n):
        _put_frame(
            lam, V, a + j, w[6, j], w[7, j], w[8, j], w[9, j], w[10, j], w[11, j], w[12, j],
            w[13, j], w[14, j],
        )  # fmt: skip


@njit(cache=True, inline="always")
def _solve_block(A, w, a, n):  # pragma: no cover - compiled
    """Tensors a to a + n of A (their symmetric part) into rows 0-5 of the work array,
    solved into its rows 6-14 (eigenvalues, n, m)."""
    for j in range(n):
        k = a + j
        w[0, j], w[1, j], w[2, j] = A[k, 0, 0], _sym(A, k, 0, 1), _sym(A, k, 0, 2)
        w[3, j], w[4, j], w[5, j] = A[k, 1, 1], _sym(A, k, 1, 2), A[k, 2, 2]
    _eig_lanes(w, n)


@njit(cache=True)
def _eig_lanes(w, n):  # pragma: no cover - compiled
    for j in range(n):
        (
            w[6, j], w[7, j], w[8, j], w[9, j], w[10, j], w[11, j], w[12, j], w[13, j],
            w[14, j],
        ) = _eig3_fast(w[0, j], w[1, j], w[2, j], w[3, j], w[4, j], w[5, j])  # fmt: skip


def _fix_signs_numpy(vals: np.ndarray, vecs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """eigh output (ascending, columns) -> our convention (descending, rows n, m, l)."""
    vals = vals[..., ::-1]
    rows = np.swapaxes(vecs, -1, -2)[..., ::-1, :].copy()
    for r in (0, 1):
        v = rows[..., r, :]
        idx = np.argmax(np.abs(v), axis=-1)[..., None]
        sign = np.where(np.take_along_axis(v, idx, axis=-1) < 0, -1.0, 1.0)
        rows[..., r, :] = v * sign
    rows[..., 2, :] = np.cross(rows[..., 0, :], rows[..., 1, :])
    return vals, rows


def eigh3(A: np.ndarray, *, backend: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Eigen-decompose a batch of real symmetric 3x3 matrices.

    Parameters
    ----------
    A : ndarray, shape (..., 3, 3)
        Symmetric matrices (the symmetric part is used).
    backend : {"auto", "closed", "jacobi", "numpy"}
        ``"closed"``: compiled trigonometric solver with an exact plane rotation
        (needs numba, the fastest); ``"jacobi"``: compiled cyclic Jacobi;
        ``"numpy"``: ``np.linalg.eigh`` (the reference and the fallback without
        numba); ``"auto"`` picks ``"closed"`` when numba exists.

    Returns
    -------
    values : ndarray, shape (..., 3)
        Eigenvalues in decreasing order.
    vectors : ndarray, shape (..., 3, 3)
        ``vectors[..., r, :]`` is the r-th eigenvector (rows n, m, l), signed as the
        module docstring says; ``l = n x m``.
    """
    A = np.asarray(A, dtype=float)
    if A.shape[-2:] != (3, 3):
        raise ValueError(f"expected (..., 3, 3) matrices; got shape {A.shape}")
    if backend == "auto":
        backend = "closed" if HAVE_NUMBA else "numpy"
    lead = A.shape[:-2]
    if backend == "numpy":
        finite = np.isfinite(A).all(axis=(-1, -2))
        safe = np.where(finite[..., None, None], A, 0.0)
        vals, vecs = np.linalg.eigh(0.5 * (safe + np.swapaxes(safe, -1, -2)))
        vals, rows = _fix_signs_numpy(vals, vecs)
        vals = np.where(finite[..., None], vals, np.nan)
        rows = np.where(finite[..., None, None], rows, np.nan)
        return vals, rows
    if backend not in ("closed", "jacobi"):
        raise ValueError(
            f"unknown backend {backend!r}; expected 'auto', 'closed', 'jacobi' or 'numpy'"
        )
    flat = np.ascontiguousarray(A.reshape(-1, 3, 3))
    lam = np.empty((flat.shape[0], 3))
    V = np.empty_like(flat)
    if backend == "closed":
        blocks = (len(flat) + EIG_BLOCK - 1) // EIG_BLOCK
        parallel_for(_eig_blocks, blocks, flat, lam, V, grain=128)
    else:
        parallel_for(_jacobi_range, len(flat), flat, lam, V, grain=512)
    return lam.reshape(lead + (3,)), V.reshape(lead + (3, 3))


def westin_from_eigenvalues(lam_d: np.ndarray) -> np.ndarray:
    """Westin metrics (c_l, c_p, c_s) from eigenvalues of D in decreasing order.

    ``c_l = l1 - l2, c_p = 2 (l2 - l3), c_s = 3 l3`` (they sum to tr D = 1). If
    Q is outside the physical range (l3 < 0), the metrics are clipped at 0 and
    renormalised to sum to 1, so they always lie in [0, 1].
    """
    l1, l2, l3 = lam_d[..., 0], lam_d[..., 1], lam_d[..., 2]
    c = np.stack([l1 - l2, 2.0 * (l2 - l3), 3.0 * l3], axis=-1)
    c = np.clip(c, 0.0, None)
    total = c.sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(total > 0, c / total, np.array([0.0, 0.0, 1.0]))
    return c


def biaxiality_of(Q: np.ndarray) -> np.ndarray:
    """Biaxiality ``beta^2 = 1 - 6 (tr Q^3)^2 / (tr Q^2)^3`` in [0, 1] (0 where Q = 0)."""
    return _biaxiality(
        np.einsum("...ij,...ji->...", Q, Q), np.einsum("...ij,...jk,...ki->...", Q, Q, Q)
    )


def biaxiality_from_eigenvalues(lam_d: np.ndarray) -> np.ndarray:
    """The biaxiality of :func:`biaxiality_of` from eigenvalues of D (..., 3)."""
    q = np.asarray(lam_d) - 1.0 / 3.0  # eigenvalues of Q
    return _biaxiality(np.sum(q**2, axis=-1), np.sum(q**3, axis=-1))


def _biaxiality(q2: np.ndarray, q3: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        b = 1.0 - 6.0 * q3**2 / q2**3
    b = np.where(q2 > 1e-300, b, 0.0)
    return np.clip(b, 0.0, 1.0)


@njit(cache=True)
def _field_blocks(A, lam, n, m, l, S, beta, b0, b1):  # pragma: no cover - compiled
    """Blocks b0 to b1 (EIG_BLOCK tensors each) of the public eigen-analysis: the
    eigenvalues of D = Q + I/3, the frame n, m, l, S and the biaxiality, each written
    straight into its own output (no frame array to copy the vectors out of)."""
    N = A.shape[0]
    w = np.empty((15, EIG_BLOCK))
    for blk in range(b0, b1):
        a = blk * EIG_BLOCK
        cnt = min(N, a + EIG_BLOCK) - a
        _solve_block(A, w, a, cnt)
        for j in range(cnt):
            k = a + j
            q0, q1, q2 = w[6, j], w[7, j], w[8, j]
            lam[k, 0], lam[k, 1], lam[k, 2] = q0 + 1.0 / 3.0, q1 + 1.0 / 3.0, q2 + 1.0 / 3.0
            n0, n1, n2 = w[9, j], w[10, j], w[11, j]
            m0, m1, m2 = w[12, j], w[13, j], w[14, j]
            n[k, 0], n[k, 1], n[k, 2] = n0, n1, n2
            m[k, 0], m[k, 1], m[k, 2] = m0, m1, m2
            l[k, 0] = n1 * m2 - n2 * m1
            l[k, 1] = n2 * m0 - n0 * m2
            l[k, 2] = n0 * m1 - n1 * m0
            S[k] = 1.5 * q0
            # beta^2 = 1 - 6 (tr Q^3)^2 / (tr Q^2)^3, from the eigenvalues of Q
            t2 = q0 * q0 + q1 * q1 + q2 * q2
            t3 = q0 * q0 * q0 + q1 * q1 * q1 + q2 * q2 * q2
            b = 0.0
            if t2 > 1e-300:
                b = min(1.0, max(0.0, 1.0 - 6.0 * t3 * t3 / (t2 * t2 * t2)))
            beta[k] = b


def _analyse(Q: np.ndarray) -> tuple[np.ndarray, ...]:
    """Eigenvalues of D, n, m, l, S and biaxiality of a batch Q (..., 3, 3)."""
    lead = Q.shape[:-2]
    if not HAVE_NUMBA:
        lam, vec = eigh3(Q)
        lam_d = lam + 1.0 / 3.0
        vecs = [np.ascontiguousarray(vec[..., r, :]) for r in range(3)]
        return lam_d, *vecs, 1.5 * lam[..., 0], biaxiality_from_eigenvalues(lam_d)
    flat = np.ascontiguousarray(Q, dtype=float).reshape(-1, 3, 3)
    N = flat.shape[0]
    lam, n, m, l = (np.empty((N, 3)) for _ in range(4))
    S, beta = np.empty(N), np.empty(N)
    blocks = (N + EIG_BLOCK - 1) // EIG_BLOCK
    parallel_for(_field_blocks, blocks, flat, lam, n, m, l, S, beta, grain=128)
    vec = lead + (3,)
    return (
        lam.reshape(vec),
        n.reshape(vec),
        m.reshape(vec),
        l.reshape(vec),
        *(v.reshape(lead) for v in (S, beta)),
    )


_NAMES = ("eigenvalues", "n", "m", "l", "S", "biaxiality")
_ATTRS = {"tensor": "D = Q + I/3", "order": "decreasing", "frame": "l = n x m"}


def eigen(ds: xr.Dataset) -> xr.Dataset:
    """Eigen-analysis of D = Q + I/3 of a (validated) field.

    Returns
    -------
    xarray.Dataset
        ``eigenvalues`` of dims ``(..., y, x, "eig")`` (eig = 1, 2, 3, decreasing),
        ``n``, ``m``, ``l`` of dims ``(..., y, x, "i")``, plus ``S`` (3/2 of the
        largest eigenvalue of Q) and ``biaxiality``. Lazy (dask) input gives lazy output.
    """
    Q = ds["Q"]
    lead = Q.dims[:-2]
    core = [("eig",), ("i",), ("i",), ("i",), (), ()]
    if Q.chunks is not None:
        outs = xr.apply_ufunc(
            _analyse,
            Q,
            input_core_dims=[["i", "j"]],
            output_core_dims=[list(c) for c in core],
            dask="parallelized",
            output_dtypes=[float] * 6,
            dask_gufunc_kwargs={"output_sizes": {"eig": 3, "i": 3}},
        )
        out = xr.Dataset(dict(zip(_NAMES, outs)), coords={"eig": [1, 2, 3]}, attrs=_ATTRS)
        return out
    # numpy data: the Dataset is assembled directly (apply_ufunc's alignment and
    # duck-array checks cost as much as the solve on a 512^2 field)
    arrays = _analyse(np.asarray(Q.values))
    data = {k: xr.Variable(lead + c, a, fastpath=True) for k, c, a in zip(_NAMES, core, arrays)}
    coords = {k: v.variable for k, v in Q.coords.items() if set(v.dims) <= set(lead)}
    coords["eig"] = xr.Variable(("eig",), np.array([1, 2, 3]), fastpath=True)
    return xr.Dataset(data, coords=coords, attrs=dict(_ATTRS))


def westin(ds: xr.Dataset) -> xr.Dataset:
    """Westin metrics ``c_l``, ``c_p``, ``c_s`` of D = Q + I/3 (sum 1, each in [0, 1])."""
    lam = eigen(ds)["eigenvalues"]
    c = xr.apply_ufunc(
        westin_from_eigenvalues,
        lam,
        input_core_dims=[["eig"]],
        output_core_dims=[["eig"]],
        dask="parallelized",
        output_dtypes=[float],
    )
    return xr.Dataset(
        {
            "c_l": c.isel(eig=0, drop=True),
            "c_p": c.isel(eig=1, drop=True),
            "c_s": c.isel(eig=2, drop=True),
        }
    )
