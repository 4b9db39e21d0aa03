"""Line ends carried on to where they belong: the boundary, a defect, or a facing end.

A separated placement stops a line where it comes within d_test of another line, and
many of those stops lie in the interior, a little short of the boundary or of a
defect the line was heading for (converging lines run out of room first). After the
placement, :func:`extend_ends` traces each such end a little further, one way along
its own direction and with no separation test, and keeps the extension only when it
reaches the domain boundary, a defect core or the template circle of a defect, or a
facing free end of another line (which :func:`~hyperseed_nb.seeding.fill.join_ends`
then joins), all the while keeping at least ``min_gap`` from every other line and
from the extensions kept before it. An extension that would get closer, or that ends
nowhere, is dropped: the end stays where it was.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..tracing import StopReason, TraceField, TraceSettings, trace_arrays

REACH = 8.0  # l_s: how far an end may be carried on
JOIN_ANGLE = 30.0  # degrees: ends met or joined must point at each other within this
MIN_GAP = 0.3  # l_s: the closest an extension may come to another line (clutter: 0.25)


def _end_tangent(pts: np.ndarray, end: int, reach: float) -> np.ndarray:
    """Unit vector pointing out of the line at its start (0) or end (1), over ``reach``."""
    p = pts if end == 1 else pts[::-1]
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    back = np.cumsum(seg[::-1])
    k = int(np.searchsorted(back, reach))
    a = p[max(len(p) - 2 - k, 0)]
    v = p[-1] - a
    return v / max(np.linalg.norm(v), 1e-300)


def extend_ends(
    field: TraceField,
    polylines: list[np.ndarray],
    stops: np.ndarray,
    spacing: float,
    *,
    settings: TraceSettings,
    cores: np.ndarray | None = None,
    defect_reach: float = 0.0,
    reach: float = REACH,
    min_gap: float = MIN_GAP,
) -> tuple[list[np.ndarray], np.ndarray]:
    """Carry the ends that stopped next to another line (PROXIMITY) on to a destination.

    Parameters
    ----------
    field : TraceField
    polylines : list of (n_k, 2) arrays
        The placed lines.
    stops : ndarray (L, 2)
        Their stop codes (start, end).
    spacing : float
        l_s.
    settings : TraceSettings
        How the lines were integrated (the extensions are traced the same way).
    cores : ndarray (K, 3), optional
        (x, y, radius) of the defect cores; an extension that stops at one arrives.
    defect_reach : float
        An extension also arrives within this distance of a core's centre (the
        template circle, where lines converging on a defect end).
    reach, min_gap : float
        In units of l_s: the longest extension, and the closest it may come to another
        line.

    Returns
    -------
    (polylines, stops)
        The lines with their kept extensions; an extended end takes the stop code of
        where it arrived (BOUNDARY, DEFECT, or PROXIMITY at a facing end).
    """
    from scipy.spatial import cKDTree

    from ..evaluate.metrics import boundary_distance_of

    prox = int(StopReason.PROXIMITY)
    stops = np.array(stops, dtype=np.int64).reshape(-1, 2)
    ends = [(i, e) for i, st in enumerate(stops) for e in (0, 1) if st[e] == prox]
    if not ends:
        return polylines, stops
    lines = [np.asarray(p, float)[:, :2] for p in polylines]
    tips = np.array([lines[i][-1 if e else 0] for i, e in ends])
    tangents = np.array([_end_tangent(lines[i], e, 0.25 * spacing) for i, e in ends])
    ext = trace_arrays(
        field, tips, tangents, np.ones(len(ends), np.int64),
        settings=replace(settings, max_length=reach * spacing), cores=cores,
    )  # fmt: skip
    gap = min_gap * spacing
    margin = 0.5 * spacing
    owner = np.repeat(np.arange(len(lines)), [len(p) for p in lines])
    tree = cKDTree(np.vstack(lines))
    near_edge = boundary_distance_of(field.x, field.y, field.inside)
    centres = np.zeros((0, 2)) if cores is None else np.asarray(cores, float)[:, :2]
    tip_tree = cKDTree(tips)
    kept: list[np.ndarray] = []  # the extensions kept so far
    extension: dict[int, tuple[np.ndarray, int]] = {}  # end index -> (points, stop)
    used_tips: set[int] = set()
    # ends already at the boundary or at a defect stay as they are
    done = near_edge(tips) <= margin
    if len(centres) and defect_reach > 0:
        done |= np.min(np.linalg.norm(tips[:, None] - centres[None], axis=2), axis=1) <= (
            defect_reach + margin
        )
    for j, k in enumerate(ext.seed):
        if int(k) in used_tips or done[k]:  # (or reached by an earlier extension)
            continue
        i = ends[k][0]
        pts = ext.line(j)[1:, :2]  # (the first point is the end itself)
        arrive, code, met = _arrival(
            pts, int(ext.stop_end[j]), near_edge, margin, centres, defect_reach, tip_tree,
            tips, tangents, int(k), spacing,
        )  # fmt: skip
        if arrive < 0:
            continue
        pts = pts[: arrive + 1]
        if not _clear(pts, tree, owner, i, kept, gap):
            continue
        kept.append(pts)
        extension[int(k)] = (pts, code)
        used_tips.update((int(k), met))
    if not extension:
        return polylines, stops
    out = [np.asarray(p, float) for p in polylines]
    for k, (pts, code) in extension.items():
        i, e = ends[k]
        out[i] = np.vstack([out[i], pts]) if e == 1 else np.vstack([pts[::-1], out[i]])
        stops[i, e] = code
    return out, stops


def _arrival(pts, stop, near_edge, margin, centres, defect_reach, tip_tree, tips, tangents,
             k, spacing):  # fmt: skip
    """(index of the first point of ``pts`` that has arrived, its stop code, the facing end
    it met or -1), or (-1, 0, -1) when it arrives nowhere."""
    if not len(pts):
        return -1, 0, -1
    at_edge = np.flatnonzero(near_edge(pts) <= margin)
    first = len(pts)
    code, met = 0, -1
    if len(at_edge):
        first, code = int(at_edge[0]), int(StopReason.BOUNDARY)
    if len(centres) and defect_reach > 0:
        d = np.min(np.linalg.norm(pts[:, None, :] - centres[None], axis=2), axis=1)
        hit = np.flatnonzero(d <= defect_reach)
        if len(hit) and hit[0] < first:
            first, code = int(hit[0]), int(StopReason.DEFECT)
    # a free end of another line within half a spacing of the extension, facing it as
    # join_ends asks: ahead of the extension, its own direction pointing back at it
    cos_max = math.cos(math.radians(JOIN_ANGLE))
    hits = tip_tree.query_ball_point(pts[:first], 0.5 * spacing)
    for a in (a for a, b in enumerate(hits) if len(b) > (k in b)):  # (another end near)
        b = hits[a]
        u = tangents[k] if a == 0 else pts[a] - pts[a - 1]
        u = u / max(float(np.linalg.norm(u)), 1e-300)
        others = []
        for t in b:
            gap = tips[t] - pts[a]
            d = float(np.linalg.norm(gap))
            if t != k and d > 0 and u @ gap >= cos_max * d and tangents[t] @ -gap >= cos_max * d:
                others.append(t)
        if others:
            if a < first:
                first, code, met = a, int(StopReason.PROXIMITY), others[0]
            break
    if first < len(pts):
        return first, code, met
    if stop in (int(StopReason.BOUNDARY), int(StopReason.DEFECT)):
        return len(pts) - 1, stop, -1
    return -1, 0, -1


def _clear(pts, tree, owner, own, kept, gap) -> bool:
    """No point of ``pts`` within ``gap`` of another line or of a kept extension."""
    for hits in tree.query_ball_point(pts, gap):
        if any(owner[h] != own for h in hits):
            return False
    for other in kept:
        d = np.linalg.norm(pts[:, None, :] - other[None], axis=2)
        if np.min(d) <= gap:
            return False
    return True
