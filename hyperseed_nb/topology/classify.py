"""Classification of disclination lines: tangent T, rotation vector Omega, beta.

Omega and T come from the disclination density tensor of Schimming and Vinals,
``D_gi = eps_gmn eps_ikl d_k Q_ma d_l Q_na``: near a line ``D ~ Omega (x) T``, so
the leading left singular vector of D (summed over the nodes around a point,
Gaussian-weighted) is the axis of Omega. D alone has no reliable sign, and it is
non-zero in smooth double-twist regions too, so it never detects a line; the sign
of Omega comes from the rotation sense of the director around the line's own
pierced plaquette.
"""

from __future__ import annotations

import numpy as np

from .._numba import njit
from ..field.context import FieldContext


def tangents(lines: list[np.ndarray], shifts: list) -> np.ndarray:
    """Unit tangents of every polyline (central differences; a closed line wraps)."""
    out = []
    for p, shift in zip(lines, shifts):
        if p.shape[0] == 1:
            out.append(np.array([[0.0, 0.0, 1.0]]))
            continue
        if shift is not None and p.shape[0] > 2:
            ext = np.concatenate([p[-1:] - shift, p, p[:1] + shift])
            t = ext[2:] - ext[:-2]
        else:
            t = np.gradient(p, axis=0)
        out.append(t / np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300))
    return np.concatenate(out)


@njit(cache=True, inline="always")
def _wrap(v, n, periodic):  # pragma: no cover - compiled
    """Index v on an axis of n nodes: wrapped when periodic, else -1 outside."""
    if periodic:
        return v % n
    return v if 0 <= v < n else -1


@njit(cache=True)
def _density(Q, valid, near, frac, periodic, inv_h, out):  # pragma: no cover - compiled
    """Gaussian-weighted sum of D over the 3x3x3 nodes around each point's nearest node
    ``near`` (integer grid indices; ``frac`` the point's offset from it)."""
    dims = valid.shape
    G = np.zeros((3, 3, 3))
    k = np.empty(3, np.int64)
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    for p in range(near.shape[0]):
        for off in range(27):
            r2 = 0.0
            ok = True
            for a in range(3):
                d = (off // 3**a) % 3 - 1
                node = near[p, a] + d
                r2 += (d - frac[p, a]) ** 2
                k[a] = _wrap(node, dims[a], periodic)
                ok = ok and k[a] >= 0
            if not ok or not valid[k[0], k[1], k[2]]:
                continue
            w = np.exp(-0.5 * r2)
            for d in range(3):  # G[d, m, a] = d_d Q_ma; the xyz axis d is array axis 2 - d
                ax = 2 - d
                lo[:] = k
                hi[:] = k
                span = 0.0
                v = _wrap(k[ax] - 1, dims[ax], periodic)
                if v >= 0:
                    lo[ax] = v
                    if valid[lo[0], lo[1], lo[2]]:
                        span += 1.0
                    else:
                        lo[ax] = k[ax]
                v = _wrap(k[ax] + 1, dims[ax], periodic)
                if v >= 0:
                    hi[ax] = v
                    if valid[hi[0], hi[1], hi[2]]:
                        span += 1.0
                    else:
                        hi[ax] = k[ax]
                scale = inv_h[d] / span if span > 0 else 0.0
                for m in range(3):
                    for a in range(3):
                        G[d, m, a] = (
                            Q[hi[0], hi[1], hi[2], m, a] - Q[lo[0], lo[1], lo[2], m, a]
                        ) * scale
            for g in range(3):
                m1 = (g + 1) % 3
                n1 = (g + 2) % 3
                for i in range(3):
                    k1 = (i + 1) % 3
                    l1 = (i + 2) % 3
                    s = 0.0
                    for a in range(3):
                        s += G[k1, m1, a] * G[l1, n1, a] - G[l1, m1, a] * G[k1, n1, a]
                    out[p, g, i] += 2.0 * w * s


def density_tensor(
    Q: np.ndarray, valid: np.ndarray, points: np.ndarray, ctx: FieldContext
) -> np.ndarray:
    """The disclination density tensor D (P, 3, 3) around each point (x, y, z)."""
    near, frac = nearest_nodes(points, ctx)
    out = np.zeros((points.shape[0], 3, 3))
    inv_h = np.array([1.0 / ctx.dx, 1.0 / ctx.dy, 1.0 / ctx.dz])
    _density(np.ascontiguousarray(Q), valid, near, frac, bool(ctx.periodic), inv_h, out)
    return out


def nearest_nodes(points: np.ndarray, ctx: FieldContext) -> tuple[np.ndarray, np.ndarray]:
    """Each point's nearest node (P, 3) int (k, j, i; unwrapped) and its offset from it."""
    u = _grid_units(points, ctx)
    near = np.floor(u + 0.5)
    return near.astype(np.int64), u - near


def _grid_units(points: np.ndarray, ctx: FieldContext) -> np.ndarray:
    """(k, j, i) fractional array indices of points (x, y, z)."""
    origin = np.array([ctx.z[0], ctx.y[0], ctx.x[0]])
    step = np.array([ctx.dz, ctx.dy, ctx.dx])
    return np.ascontiguousarray((points[:, ::-1] - origin) / step)


def _along(values: np.ndarray, offsets: np.ndarray, closed: np.ndarray, half: int) -> np.ndarray:
    """Moving sum over ``2 half + 1`` points along every line (wrapping closed lines)."""
    out = np.empty_like(values)
    for k in range(offsets.size - 1):
        v = values[offsets[k] : offsets[k + 1]]
        n = v.shape[0]
        h = min(half, (n - 1) // 2)
        if closed[k] and n > 2 * h:
            ext = np.concatenate([v[n - h :], v, v[:h]]) if h else v
        else:
            ext = np.concatenate([np.repeat(v[:1], h, 0), v, np.repeat(v[-1:], h, 0)])
        c = np.cumsum(np.concatenate([np.zeros_like(v[:1]), ext]), axis=0)
        out[offsets[k] : offsets[k + 1]] = c[2 * h + 1 :] - c[:n]
    return out


def rotation_vectors(
    D: np.ndarray,
    offsets: np.ndarray,
    closed: np.ndarray,
    tangent: np.ndarray,
    face_omega: np.ndarray,
    face_axis: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tangent T (P, 3), Omega (P, 3) and beta (P,) in degrees at every line point.

    ``D`` (P, 3, 3) is the density tensor summed over the nodes around each point
    (:func:`density_tensor`); it is summed here over two points either side
    along the line; its singular vectors give the axes of Omega and T. T is oriented
    along the polyline (whose own tangent is kept where D's disagrees), and Omega by
    the rotation sense of the point's plaquettes: ``face_omega`` is counter-clockwise
    about each plaquette's +normal (array axis ``face_axis``).
    """
    D = _along(D, offsets, closed, 2)
    U, sv, Vt = np.linalg.svd(D)
    axis = U[:, :, 0]
    t_d = Vt[:, 0, :]
    normal = 2 - face_axis  # array axis -> xyz component
    facing = np.sign(tangent[np.arange(len(tangent)), normal])
    facing[facing == 0] = 1.0
    sense = _along(face_omega * facing[:, None], offsets, closed, 2)  # about T, right-handed
    strong = sv[:, 0] > 1e-12 * max(float(sv[:, 0].max(initial=0.0)), 1e-300)
    axis[~strong] = sense[~strong]  # no gradients around the point: the plaquettes' axis
    along = np.einsum("ij,ij->i", t_d, tangent)
    agree = strong & (np.abs(along) > 0.7)
    tangent = np.where(agree[:, None], t_d * np.sign(along)[:, None], tangent)
    sign = np.sign(np.einsum("ij,ij->i", axis, sense))
    sign[sign == 0] = 1.0
    omega = axis * sign[:, None]
    omega /= np.maximum(np.linalg.norm(omega, axis=1, keepdims=True), 1e-300)
    cosb = np.clip(np.einsum("ij,ij->i", omega, tangent), -1.0, 1.0)
    return tangent, omega, np.degrees(np.arccos(cosb))


def core_order(c_l: np.ndarray, points: np.ndarray, ctx: FieldContext) -> np.ndarray:
    """The lowest c_l over the 3x3x3 nodes nearest each point (NaN outside the mask)."""
    u = _grid_units(points, ctx)
    c = np.floor(u + 0.5).astype(int)
    shape = np.asarray(ctx.shape)
    best = np.full(points.shape[0], np.inf)
    for d in np.ndindex(3, 3, 3):
        q = c + np.asarray(d) - 1
        q = q % shape if ctx.periodic else np.clip(q, 0, shape - 1)
        v = c_l[q[:, 0], q[:, 1], q[:, 2]]
        best = np.fmin(best, v)
    return np.where(np.isfinite(best), best, np.nan)
