"""The cyclic Jacobi eigensolver of symmetric 3x3 tensors (``eigh3(backend="jacobi")``),
and the helpers the batch kernels share to read a tensor and store its frame."""

from __future__ import annotations

import math

from .._numba import njit


@njit(cache=True, inline="always")
def _largest_positive(v0, v1, v2):  # pragma: no cover - compiled
    """The sign convention: the component of largest magnitude is positive."""
    big = v1 if abs(v1) > abs(v0) else v0
    big = v2 if abs(v2) > abs(big) else big
    sgn = -1.0 if big < 0.0 else 1.0
    return sgn * v0, sgn * v1, sgn * v2


@njit(cache=True)
def _rot(app, aqq, apq, arp, arq, vp0, vp1, vp2, vq0, vq1, vq2):  # pragma: no cover
    """One Jacobi rotation zeroing a_pq; r is the third index. Returns updated values."""
    if apq == 0.0:
        return app, aqq, arp, arq, vp0, vp1, vp2, vq0, vq1, vq2
    theta = (aqq - app) / (2.0 * apq)
    if abs(theta) > 1e150:
        t = 0.5 / theta
    else:
        t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
        if theta < 0.0:
            t = -t
    c = 1.0 / math.sqrt(t * t + 1.0)
    s = t * c
    tau = s / (1.0 + c)
    app = app - t * apq
    aqq = aqq + t * apq
    g, h = arp, arq
    arp = g - s * (h + g * tau)
    arq = h + s * (g - h * tau)
    g, h = vp0, vq0
    vp0 = g - s * (h + g * tau)
    vq0 = h + s * (g - h * tau)
    g, h = vp1, vq1
    vp1 = g - s * (h + g * tau)
    vq1 = h + s * (g - h * tau)
    g, h = vp2, vq2
    vp2 = g - s * (h + g * tau)
    vq2 = h + s * (g - h * tau)
    return app, aqq, arp, arq, vp0, vp1, vp2, vq0, vq1, vq2


@njit(cache=True)
def _eig3(a00, a01, a02, a11, a12, a22):  # pragma: no cover - compiled
    """Cyclic Jacobi on one symmetric 3x3; returns sorted (l0, l1, l2, n, m) scalars."""
    # columns of V: u (col 0), v (col 1), w (col 2)
    u0, u1, u2 = 1.0, 0.0, 0.0
    v0, v1, v2 = 0.0, 1.0, 0.0
    w0, w1, w2 = 0.0, 0.0, 1.0
    diag = a00 * a00 + a11 * a11 + a22 * a22
    for _sweep in range(50):
        off = a01 * a01 + a02 * a02 + a12 * a12
        if off <= 1e-30 * (diag + off) or not (off == off):
            break
        # (p, q, r) = (0, 1, 2)
        a00, a11, a02, a12, u0, u1, u2, v0, v1, v2 = _rot(
            a00, a11, a01, a02, a12, u0, u1, u2, v0, v1, v2
        )
        a01 = 0.0
        # (0, 2, 1)
        a00, a22, a01, a12, u0, u1, u2, w0, w1, w2 = _rot(
            a00, a22, a02, a01, a12, u0, u1, u2, w0, w1, w2
        )
        a02 = 0.0
        # (1, 2, 0)
        a11, a22, a01, a02, v0, v1, v2, w0, w1, w2 = _rot(
            a11, a22, a12, a01, a02, v0, v1, v2, w0, w1, w2
        )
        a12 = 0.0
    l0, l1, l2 = a00, a11, a22
    # sort descending, carrying the vectors
    if l1 > l0:
        l0, l1 = l1, l0
        u0, u1, u2, v0, v1, v2 = v0, v1, v2, u0, u1, u2
    if l2 > l1:
        l1, l2 = l2, l1
        v0, v1, v2, w0, w1, w2 = w0, w1, w2, v0, v1, v2
        if l1 > l0:
            l0, l1 = l1, l0
            u0, u1, u2, v0, v1, v2 = v0, v1, v2, u0, u1, u2
    u0, u1, u2 = _largest_positive(u0, u1, u2)
    v0, v1, v2 = _largest_positive(v0, v1, v2)
    return l0, l1, l2, u0, u1, u2, v0, v1, v2



@njit(cache=True)
def _jacobi_range(A, lam, V, k0, k1):  # pragma: no cover - compiled
    """Tensors k0 to k1 through the cyclic Jacobi solver :func:`_eig3`."""
    for k in range(k0, k1):
        l0, l1, l2, n0, n1, n2, m0, m1, m2 = _eig3(
            A[k, 0, 0], _sym(A, k, 0, 1), _sym(A, k, 0, 2), A[k, 1, 1], _sym(A, k, 1, 2),
            A[k, 2, 2],
        )  # fmt: skip
        _put_frame(lam, V, k, l0, l1, l2, n0, n1, n2, m0, m1, m2)


@njit(cache=True, inline="always")
def _sym(A, k, i, j):  # pragma: no cover - compiled
    return 0.5 * (A[k, i, j] + A[k, j, i])


@njit(cache=True, inline="always")
def _put_frame(lam, V, k, l0, l1, l2, n0, n1, n2, m0, m1, m2):  # pragma: no cover
    lam[k, 0], lam[k, 1], lam[k, 2] = l0, l1, l2
    V[k, 0, 0], V[k, 0, 1], V[k, 0, 2] = n0, n1, n2
    V[k, 1, 0], V[k, 1, 1], V[k, 1, 2] = m0, m1, m2
    V[k, 2, 0] = n1 * m2 - n2 * m1
    V[k, 2, 1] = n2 * m0 - n0 * m2
    V[k, 2, 2] = n0 * m1 - n1 * m0
