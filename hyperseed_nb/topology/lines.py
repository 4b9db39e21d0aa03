"""Disclination lines of 3-D fields: plaquette detection and connection into polylines.

Method:

1. **Detection.** Every lattice edge gets the sign of ``n_a . n_b`` (n the major
   eigenvector of D = Q + I/3). Transporting n around a plaquette and aligning its
   sign at each step flips it at the end exactly when the product of the four edge
   signs is negative: the plaquette is pierced by a disclination. All three
   plaquette orientations are tested; periodic fields wrap.
2. **Connection.** The product of the signs over a cube's six faces is +1, so a cube
   has 0, 2, 4 or 6 pierced faces: the pierced faces are linked through the cubes
   they share (at a cube with 4 or 6, the pairing that goes most straight through),
   and the chains are walked into polylines, unwrapped through periodic images.
   A chain that reaches a wall or a cube touching the mask ends there ("open").
3. **Smoothing.** Savitzky-Golay along each polyline, each point moved by at most one
   cell, so the line stays in the core the plaquettes located.
4. **Classification** (:mod:`.classify`): tangent, rotation vector and beta.
5. **Cross-check.** A line is kept when its points lie in a low-order tube: the
   median over its points of the lowest c_l around them is below ``threshold`` x
   the bulk c_l. Loops shorter than ``min_loop`` cells (a noise flip of one edge
   makes a loop of four plaquettes around it) are dropped too.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from .._validation import check_positive
from ..errors import ParameterError
from ..field.context import FieldContext
from ..field.eigen import eigh3, westin_from_eigenvalues
from .classify import core_order, density_tensor, rotation_vectors, tangents
from .disclinations import DisclinationLines

# plaquette normal a -> in-plane axes (b, c), (b, c, a) right-handed; array axes 0=z 1=y 2=x
_PLANES = {2: (1, 0), 1: (0, 2), 0: (2, 1)}  # x-normal: (y, z); y-normal: (z, x); z: (x, y)


@dataclass(frozen=True)
class LineSettings:
    """Options of the 3-D line detector, validated once.

    Attributes
    ----------
    threshold : float
        A line is kept when the median over its points of the lowest c_l around
        them is below ``threshold`` x the bulk (median) c_l; in (0, 1].
    min_loop : float
        Loops shorter than this many grid cells are dropped (noise flips).
    smooth : int
        Savitzky-Golay window in points (odd, >= 5); 0 keeps the plaquette centres.
    """

    threshold: float = 0.8
    min_loop: float = 6.0
    smooth: int = 7

    def __post_init__(self) -> None:
        if not 0.0 < float(self.threshold) <= 1.0:
            raise ParameterError(f"threshold must lie in (0, 1]; got {self.threshold}.")
        check_positive(self.min_loop, name="min_loop")
        s = self.smooth
        if not (isinstance(s, (int, np.integer)) and (s == 0 or (s >= 5 and s % 2 == 1))):
            raise ParameterError(
                f"smooth must be 0 (no smoothing) or an odd window >= 5 points; got {s!r}."
            )


def _up(a: np.ndarray, axis: int, periodic: bool, fill=False) -> np.ndarray:
    """``a`` at index + 1 along ``axis``; ``fill`` past the last index unless periodic."""
    out = np.roll(a, -1, axis=axis)
    if not periodic:
        idx = [slice(None)] * a.ndim
        idx[axis] = -1
        out[tuple(idx)] = fill
    return out


@dataclass
class _Faces:
    """Pierced plaquettes: normal axis, base node (k, j, i), centre, rotation sense."""

    axis: np.ndarray
    node: np.ndarray  # (F, 3) array indices (k, j, i)
    centre: np.ndarray  # (F, 3) x, y, z
    omega: np.ndarray  # (F, 3): sum of n_k x n_k+1 around the plaquette, CCW about +axis


def pierced(n: np.ndarray, valid: np.ndarray, periodic: bool):
    """(normal axis, base node (k, j, i), rotation sense) of the plaquettes around which the
    sign-aligned transport of ``n`` flips it. Without ``periodic`` the last nodes have
    no upper neighbour (a block of a chunked lattice passes its halo instead)."""
    per = periodic
    neg, ok = [], []
    for a in range(3):
        nb = _up(n, a, per, fill=0.0)
        neg.append(np.einsum("...c,...c->...", n, nb) < 0)
        ok.append(valid & _up(valid, a, per))
    axes, nodes, omegas = [], [], []
    for a, (b, c) in _PLANES.items():
        flip = neg[b] ^ _up(neg[c], b, per) ^ _up(neg[b], c, per) ^ neg[c]
        good = ok[b] & _up(ok[c], b, per) & _up(ok[b], c, per) & ok[c]
        idx = np.argwhere(flip & good)
        axes.append(np.full(len(idx), a))
        nodes.append(idx)
        omegas.append(_rotation_sense(n, idx, b, c, n.shape[:3]))
    return (
        np.concatenate(axes),
        np.concatenate(nodes).reshape(-1, 3),
        np.concatenate(omegas).reshape(-1, 3),
    )


def faces_of(axis: np.ndarray, node: np.ndarray, omega: np.ndarray, ctx: FieldContext) -> _Faces:
    """Pierced plaquettes with their centres in the field's coordinates, in one canonical
    order (by axis, then node), so the lines do not depend on how the lattice was split."""
    order = np.lexsort((node[:, 2], node[:, 1], node[:, 0], axis)) if axis.size else axis
    axis, node, omega = axis[order], node[order], omega[order]
    origin = np.array([ctx.z[0], ctx.y[0], ctx.x[0]])
    step = np.array([ctx.dz, ctx.dy, ctx.dx])
    half = np.full((axis.size, 3), 0.5)
    half[np.arange(axis.size), axis] = 0.0
    centre = (origin + (node + half) * step)[:, ::-1]  # (k, j, i) -> (x, y, z)
    return _Faces(axis, node, centre, omega)


def pierced_faces(n: np.ndarray, valid: np.ndarray, ctx: FieldContext) -> _Faces:
    """Plaquettes around which the sign-aligned transport of ``n`` flips it."""
    return faces_of(*pierced(n, valid, ctx.periodic), ctx)


def director_and_order(Q: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The major eigenvector n (..., 3) and c_l (NaN where not valid) of Q's nodes."""
    Qs = Q if valid.all() else np.where(valid[..., None, None], Q, 0.0)
    # Q and D = Q + I/3 share eigenvectors; their eigenvalues differ by 1/3 (no copy of D)
    lam, vec = eigh3(Qs)
    lam += 1.0 / 3.0
    n = np.ascontiguousarray(vec[..., 0, :])
    del vec
    c_l = westin_from_eigenvalues(lam)[..., 0]
    return n, np.where(valid, c_l, np.nan)


def _rotation_sense(n, idx, b, c, shape) -> np.ndarray:
    """Sum of the cross products of the sign-aligned director around each plaquette."""
    shape = np.asarray(shape)
    corners = [(0, 0), (1, 0), (1, 1), (0, 1)]  # counter-clockwise in (b, c)
    vecs = []
    for db, dc in corners:
        q = idx.copy()
        q[:, b] += db
        q[:, c] += dc
        q %= shape  # (a non-periodic plaquette never reaches past the last node)
        vecs.append(n[q[:, 0], q[:, 1], q[:, 2]])
    vecs.append(vecs[0])
    omega = np.zeros((len(idx), 3))
    cur = vecs[0]
    for v in vecs[1:]:
        v = v * np.where(np.einsum("ij,ij->i", cur, v) < 0, -1.0, 1.0)[:, None]
        omega += np.cross(cur, v)
        cur = v
    return omega


def _cells(valid: np.ndarray, per: bool) -> np.ndarray:
    """Cubes whose eight nodes are all valid (indexed by their lowest node)."""
    out = valid.copy()
    for a in range(3):
        out &= _up(out, a, per)
    return out


def _link(faces: _Faces, cells: np.ndarray, per: bool) -> tuple[np.ndarray, np.ndarray]:
    """Partner of every face through each of its two cubes: (F, 2) face index or -1, and the
    partner's slot for the same cube."""
    F = faces.axis.size
    shape = np.asarray(cells.shape)
    above = faces.node.copy()
    below = faces.node.copy()
    below[np.arange(F), faces.axis] -= 1
    ids = []
    for q in (above, below):
        inside = np.all((q >= 0) & (q < shape), axis=1)
        qq = q % shape if per else np.clip(q, 0, shape - 1)
        good = (per | inside) & cells[qq[:, 0], qq[:, 1], qq[:, 2]]
        lin = np.ravel_multi_index(qq.T, cells.shape)
        ids.append(np.where(good, lin, -1))
    cell = np.concatenate(ids)  # incidence j: face j % F through slot j // F
    inc = np.flatnonzero(cell >= 0)
    order = inc[np.argsort(cell[inc], kind="stable")]
    _, start, count = np.unique(cell[order], return_index=True, return_counts=True)
    partner = np.full(2 * F, -1)
    for s, m in zip(start, count):
        group = order[s : s + m]
        for j1, j2 in _pairs(group, faces.centre, F) if m != 2 else [(group[0], group[1])]:
            partner[j1], partner[j2] = j2, j1
    link = np.where(partner >= 0, partner % F, -1).reshape(2, F).T
    slot = np.where(partner >= 0, partner // F, -1).reshape(2, F).T
    return link, slot


def _pairs(group: np.ndarray, centre: np.ndarray, F: int) -> list[tuple[int, int]]:
    """Pair the pierced faces of one cube (4 or 6) so the lines go most straight through."""
    best, best_d = [], -1.0
    items = list(group)

    def pairings(rest):
        if not rest:
            yield []
            return
        first = rest[0]
        for k in range(1, len(rest)):
            for more in pairings(rest[1:k] + rest[k + 1 :]):
                yield [(first, rest[k])] + more

    for p in pairings(items) if len(items) % 2 == 0 else []:
        d = sum(float(np.linalg.norm(centre[a % F] - centre[b % F])) for a, b in p)
        if d > best_d + 1e-12:
            best, best_d = p, d
    if len(items) % 2:  # a cube at an invalid neighbour; cannot happen for valid cubes
        best = list(combinations(items[:-1], 2))[:1]
    return best


def _walk(link: np.ndarray, slot: np.ndarray) -> list[tuple[list[int], bool]]:
    """Chains of faces: (face indices in order, closed)."""
    F = link.shape[0]
    seen = np.zeros(F, bool)
    L, S = link.tolist(), slot.tolist()
    chains = []

    def run(start: int, out_slot: int) -> tuple[list[int], bool]:
        path = [start]
        seen[start] = True
        cur, s = start, out_slot
        while True:
            nxt = L[cur][s]
            if nxt < 0:
                return path, False
            if nxt == start:
                return path, True
            if seen[nxt]:  # (cannot happen: every face has two slots)
                return path, False
            s = 1 - S[cur][s]
            path.append(nxt)
            seen[nxt] = True
            cur = nxt

    ends = [f for f in range(F) if L[f][0] < 0 or L[f][1] < 0]
    for f in ends:
        if not seen[f]:
            chains.append(run(f, 1 if L[f][0] < 0 else 0))
    for f in range(F):
        if not seen[f]:
            chains.append(run(f, 0))
    return chains


def _unwrap(p: np.ndarray, period: np.ndarray) -> np.ndarray:
    if not np.any(period > 0):
        return p
    d = np.diff(p, axis=0)
    per = np.where(period > 0, period, 1.0)
    d -= np.where(period > 0, period, 0.0) * np.round(d / per)
    return np.concatenate([p[:1], p[:1] + np.cumsum(d, axis=0)])


def _smooth(p: np.ndarray, shift: np.ndarray, closed: bool, window: int, h: float) -> np.ndarray:
    """Savitzky-Golay smoothing, each point moved by at most one cell ``h``."""
    from scipy.signal import savgol_filter  # (scipy.signal costs 0.5 s to import: lazily)

    n = p.shape[0]
    if window == 0 or n < 5:
        return p
    w = min(window, n if n % 2 else n - 1)
    if closed:
        ext = np.concatenate([p[-w:] - shift, p, p[:w] + shift])
        s = savgol_filter(ext, w, 2, axis=0, mode="interp")[w:-w]
    else:
        s = savgol_filter(p, w, 2, axis=0, mode="interp")
    d = s - p
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    return p + d * np.minimum(1.0, h / np.maximum(norm, 1e-300))


def find_lines(
    Q: np.ndarray,
    ctx: FieldContext,
    settings: LineSettings | None = None,
    *,
    time: float | None = None,
) -> DisclinationLines:
    """Disclination lines of one 3-D snapshot.

    Parameters
    ----------
    Q : ndarray (nz, ny, nx, 3, 3)
        The alignment tensor (NaN allowed outside the mask).
    ctx : FieldContext
        The field's 3-D context.
    settings : LineSettings, optional
        Detector options.
    time : float, optional
        Stored on the result.

    Returns
    -------
    DisclinationLines
    """
    settings = settings or LineSettings()
    if ctx.ndim != 3 or Q.shape[:3] != ctx.shape:
        raise ParameterError(
            f"find_lines needs a 3-D Q of the grid's shape {ctx.shape} + (3, 3); got {Q.shape}."
        )
    valid = ctx.inside & np.isfinite(Q).all(axis=(-1, -2))
    n, c_l = director_and_order(Q, valid)
    faces = pierced_faces(n, valid, ctx)
    del n
    Qs = Q if valid.all() else np.where(valid[..., None, None], Q, 0.0)
    return assemble_lines(
        faces, valid, c_l, ctx, settings, time, lambda pts: density_tensor(Qs, valid, pts, ctx)
    )


def assemble_lines(
    faces: _Faces,
    valid: np.ndarray,
    c_l: np.ndarray,
    ctx: FieldContext,
    settings: LineSettings,
    time: float | None,
    density,
) -> DisclinationLines:
    """Pierced plaquettes -> classified, cross-checked polylines (``density``: points ->
    the disclination density tensor there)."""
    bulk = float(np.nanmedian(c_l)) if valid.any() else float("nan")
    per = ctx.periodic
    period = np.array([ctx.nx * ctx.dx, ctx.ny * ctx.dy, ctx.nz * ctx.dz]) if per else np.zeros(3)
    origin = np.array([ctx.x[0], ctx.y[0], ctx.z[0]])
    link, slot = _link(faces, _cells(valid, per), per)
    lines, kinds, shifts, face_lists = [], [], [], []
    h = ctx.h
    for chain, closed in _walk(link, slot):
        idx = np.asarray(chain)
        raw = _unwrap(faces.centre[idx], period)
        shift = np.zeros(3)
        if closed and per:  # what one turn gains: a period along the axes a spanning line wraps
            shift = -period * np.round((raw[0] - raw[-1]) / np.where(period > 0, period, 1.0))
        spanning = closed and bool(np.any(shift != 0))
        length = float(np.linalg.norm(np.diff(raw, axis=0), axis=1).sum())
        if closed and not spanning and length + h < settings.min_loop * h:
            continue
        lines.append(_smooth(raw, shift, closed, settings.smooth, h))
        kinds.append("spanning" if spanning else ("loop" if closed else "open"))
        shifts.append(shift if closed else None)
        face_lists.append(idx)
    if not lines:
        return _empty(bulk, period, origin, time)
    points = np.concatenate(lines)
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in lines])])
    fidx = np.concatenate(face_lists)
    tangent = tangents(lines, shifts)
    closed = np.array([s is not None for s in shifts])
    tangent, omega, beta = rotation_vectors(
        density(points), offsets, closed, tangent, faces.omega[fidx], faces.axis[fidx]
    )
    core = core_order(c_l, points, ctx)
    out = DisclinationLines(
        points,
        offsets,
        closed,
        kinds,
        tangent,
        omega,
        beta,
        c_l=core,
        bulk_c_l=bulk,
        period=period,
        origin=origin,
        time=time,
    )
    return _confirmed(out, settings.threshold)


def _empty(bulk: float, period: np.ndarray, origin: np.ndarray, time) -> DisclinationLines:
    z3 = np.zeros((0, 3))
    return DisclinationLines(
        z3, [0], [], [], z3, z3, [], bulk_c_l=bulk, period=period, origin=origin, time=time
    )


def _confirmed(lines: DisclinationLines, threshold: float) -> DisclinationLines:
    """The lines whose points lie in a low-c_l tube (median below threshold x bulk)."""
    if not len(lines):
        return lines
    med = np.array(
        [np.nanmedian(lines.c_l[a:b]) for a, b in zip(lines.offsets[:-1], lines.offsets[1:])]
    )
    keep = ~(med >= threshold * lines.bulk_c_l)  # (NaN, for lines all in NaN cells: kept)
    if keep.all():
        return lines
    pts = np.repeat(keep, np.diff(lines.offsets))
    sizes = np.diff(lines.offsets)[keep]
    if not keep.any():
        return _empty(lines.bulk_c_l, lines.period, lines.origin, lines.time)
    return DisclinationLines(
        lines.points[pts],
        np.concatenate([[0], np.cumsum(sizes)]),
        lines.closed[keep],
        lines.kind[keep],
        lines.tangent[pts],
        lines.omega[pts],
        lines.beta[pts],
        c_l=lines.c_l[pts],
        bulk_c_l=lines.bulk_c_l,
        period=lines.period,
        origin=lines.origin,
        time=lines.time,
    )


__all__ = ["LineSettings", "find_lines", "pierced_faces"]
