"""The result's compiled passes: simplifying lines for meshes and gathering rows."""

from __future__ import annotations

import math

from .._numba import njit, parallel_for


def _simplify_kernel(pts, offsets, lam, mvec, tol, lam_tol, cos_ang, max_gap, keep, counts) -> None:
    """:func:`_simplify_kernel_rows` over ``range(offsets.size - 1)``, in parallel."""
    parallel_for(
        _simplify_kernel_rows, offsets.size - 1, pts, offsets, lam, mvec, tol, lam_tol,
        cos_ang, max_gap, keep, counts, grain=64,
    )  # fmt: skip


@njit(cache=True)
def _simplify_kernel_rows(
    pts, offsets, lam, mvec, tol, lam_tol, cos_ang, max_gap, keep, counts, i0, i1
):  # pragma: no cover - compiled
    """Greedy ring selection in one pass per line.

    From the last kept point, points are dropped while the stretch up to the
    candidate has arc length S and total turning T with S * T / 4 <= tol (a bound
    on the distance of every dropped point from the chord), T below the angle,
    lambda_m and lambda_l varying by at most ``lam_tol`` and m turning by less
    than the angle (``cos_ang``) from the last kept point.
    """
    ang = math.acos(cos_ang)
    for li in range(i0, i1):
        a, b = offsets[li], offsets[li + 1]
        if b - a <= 2:
            for k in range(a, b):
                keep[k] = True
            counts[li] = b - a
            continue
        keep[a] = True
        n_keep = 1
        last = a
        S = 0.0
        T = 0.0
        lo1, hi1, lo2, hi2 = lam[a, 1], lam[a, 1], lam[a, 2], lam[a, 2]
        p0, p1, p2 = 0.0, 0.0, 0.0  # previous segment direction
        k = a + 1
        while k < b:
            d0 = pts[k, 0] - pts[k - 1, 0]
            d1 = pts[k, 1] - pts[k - 1, 1]
            d2 = pts[k, 2] - pts[k - 1, 2]
            dn = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if dn > 0.0:
                d0, d1, d2 = d0 / dn, d1 / dn, d2 / dn
            turn = 0.0
            if k - 1 > last:  # the turn at k - 1 lies inside the stretch
                e0, e1, e2 = d0 - p0, d1 - p1, d2 - p2
                c = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)  # 2 sin(angle / 2)
                turn = c * (1.0 + c * c / 16.0)  # >= the angle for angles below 1 rad
            S2 = S + dn
            T2 = T + turn
            lo1, hi1 = min(lo1, lam[k, 1]), max(hi1, lam[k, 1])
            lo2, hi2 = min(lo2, lam[k, 2]), max(hi2, lam[k, 2])
            mm = mvec[k, 0] * mvec[last, 0] + mvec[k, 1] * mvec[last, 1]
            mm += mvec[k, 2] * mvec[last, 2]
            ok = (
                k - last <= max_gap
                and 0.25 * S2 * T2 <= tol
                and T2 <= ang
                and hi1 - lo1 <= lam_tol
                and hi2 - lo2 <= lam_tol
                and abs(mm) >= cos_ang
            )
            if ok or k - 1 == last:
                S, T = S2, T2
            else:  # keep k - 1 and restart the stretch there
                last = k - 1
                keep[last] = True
                n_keep += 1
                S, T = dn, 0.0
                lo1, hi1 = min(lam[last, 1], lam[k, 1]), max(lam[last, 1], lam[k, 1])
                lo2, hi2 = min(lam[last, 2], lam[k, 2]), max(lam[last, 2], lam[k, 2])
            p0, p1, p2 = d0, d1, d2
            k += 1
        if not keep[b - 1]:
            keep[b - 1] = True
            n_keep += 1
        counts[li] = n_keep


def _take_rows(idx, src, dst) -> None:
    """:func:`_take_row_range` over ``range(idx.size)``, in parallel."""
    parallel_for(_take_row_range, idx.size, idx, src, dst, grain=32768)


@njit(cache=True)
def _take_row_range(idx, src, dst, i0, i1):  # pragma: no cover - compiled
    """``dst[i] = src[idx[i]]`` for rows of three columns, in parallel."""
    for i in range(i0, i1):
        k = idx[i]
        dst[i, 0] = src[k, 0]
        dst[i, 1] = src[k, 1]
        dst[i, 2] = src[k, 2]
