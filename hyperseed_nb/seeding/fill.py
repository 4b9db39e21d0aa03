"""Separated placement: seeds traced in priority order, then the gaps filled at spacing l_s.

The topology-first placement of hyperseed_nb (``method="topological", fill=True``):

1. **Template lines.** The template's seeds are traced in priority order, circle
   seeds around defects first (one way, away from the defect), then Delaunay-edge
   seeds, then boundary seeds. Every line stops within ``d_test = l_s / 2`` of a
   line already placed, and closes as a loop when it comes back to its own seed.
2. **The gaps.** Candidate seeds ``d_sep = l_s`` to either side of the placed
   lines (Jobard & Lefer 1997), taken from the longest line first (Liu et al.
   2006), are traced when no line lies within ``l_s`` of them. Regions no
   candidate reaches get a seed from a lattice of pitch l_s, nearest the centre
   first. Lines shorter than a minimum length (default l_s) are dropped.
3. **Joins.** Two line ends that stopped at each other, each pointing at the
   other, are joined into one line, so fewer lines end in the interior.

Lines converging on a defect may run closer together (down to 0.3 l_s) within 2 l_s of
its template circle, so they end at the defect rather than in the interior.

One parameter (l_s), deterministic, one pass (no iteration over the placement);
lines never enter defect cores (the tracer stops there). With no seeds this is
the evenly-spaced method.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import replace

import numpy as np

from .._numba import njit
from .._validation import check_positive
from ..tracing import (
    Hyperstreamlines,
    SeparatedTracer,
    StopReason,
    Trace,
    TraceField,
    TraceSettings,
    assemble,
)
from ..tracing.layout import INV_DX, INV_DY, XMAX, XMIN, YMAX, YMIN
from .ends import JOIN_ANGLE, _end_tangent, extend_ends
from .result import Seeds

PRIORITY = {"circle": 0, "edge": 1, "boundary": 2}
CONVERGE_BAND = 2.0  # l_s: the band outside a defect's circle where lines may converge
CONVERGE_MIN = 0.4  # l_s: the separation they keep at the circle
CLEARANCE = 0.85  # l_s: a gap seed needs no line closer than this


class _Placement:
    """The lines placed so far and the queue of lines whose sides are still to fill."""

    def __init__(self, tracer: SeparatedTracer, min_length: float, max_lines: int) -> None:
        self.tracer = tracer
        self.min_length = min_length
        self.max_lines = max_lines
        self.lines: list[Trace] = []
        self.queue: list[tuple[float, int]] = []  # (-length, index): longest first

    @property
    def full(self) -> bool:
        return len(self.lines) >= self.max_lines

    def try_candidates(self, cands: np.ndarray, clearance: float) -> None:
        """:meth:`try_seed` on each candidate in order, the occupied ones skipped in one
        compiled pass (a seed occupied now stays occupied: lines are only added)."""
        k = self.first_kept(cands, clearance)
        while k < len(cands):
            k = self.first_kept(cands, clearance, k + 1)

    def first_kept(self, cands: np.ndarray, clearance: float, start: int = 0) -> int:
        """Try ``cands[start:]`` in order up to the first whose line is kept; its index
        (``len(cands)`` when none is)."""
        hash_ = self.tracer.hash
        k = hash_.first_free(cands, clearance, start)
        while k < len(cands) and not self.full:
            if self.try_seed(cands[k], clearance):
                return k
            k = hash_.first_free(cands, clearance, k + 1)
        return len(cands)

    def try_seed(self, p: np.ndarray, clearance: float, v=None, one_way: bool = False) -> bool:
        """Trace from ``p`` if no line lies within ``clearance``; keep it if long enough."""
        if self.full or not self.tracer.free(p, clearance):
            return False
        t = self.tracer.trace(p, v, one_way=one_way)
        if t is None:
            return False
        length = t.length
        if len(t.points) < 2 or length < self.min_length:
            self.tracer.reject(t)
            return False
        self.lines.append(t)
        heapq.heappush(self.queue, (-length, len(self.lines) - 1))
        return True


def place_separated(
    field: TraceField,
    spacing: float,
    *,
    seeds: Seeds | None = None,
    settings: TraceSettings | None = None,
    cores: np.ndarray | None = None,
    time: float | None = None,
    test_ratio: float = 0.5,
    min_length: float | None = None,
    join: bool = True,
    converge_radius: float | None = None,
    max_lines: int = 20000,
) -> Hyperstreamlines:
    """Lines at separation ``spacing``: ``seeds`` first (in template priority), then the gaps.

    Parameters
    ----------
    field : TraceField
    spacing : float
        ``d_sep = l_s``, the distance between neighbouring lines.
    seeds : Seeds, optional
        Traced first, circle seeds before edge seeds before boundary seeds (one-way
        seeds along their start vector only). None: the evenly-spaced method.
    settings : TraceSettings, optional
        How lines are integrated.
    cores : ndarray (K, 3), optional
        (x, y, radius) of defect cores lines stop in.
    time : float, optional
        Stored in the result.
    test_ratio : float
        ``d_test / d_sep``: a line stops closer than this fraction of l_s to another.
    min_length : float, optional
        Shorter lines are dropped (default l_s).
    join : bool
        Join line ends that stopped at each other.
    converge_radius : float, optional
        Lines converging on a defect run on to within this distance of its centre
        (the template circle): from ``converge_radius + 2 l_s`` inwards the separation
        they keep shrinks from d_test to 0.3 l_s, so they end at the defect rather
        than in the interior. None: d_test everywhere.
    max_lines : int
        Stop after this many lines.
    """
    spacing = check_positive(spacing, name="spacing")
    settings = settings or TraceSettings()
    if settings.max_length is None:  # closed orbits can be longer than the diagonal
        x0, x1, y0, y1 = field.bounds
        settings = replace(settings, max_length=2.0 * float((x1 - x0) + (y1 - y0)))
    d_test = test_ratio * spacing
    near = None
    if converge_radius is not None and cores is not None and len(cores):
        r0 = check_positive(converge_radius, name="converge_radius")
        near = (r0, r0 + CONVERGE_BAND * spacing, CONVERGE_MIN * spacing)
    tracer = SeparatedTracer(field, settings, d_test, cores=cores, near_defects=near)
    place = _Placement(tracer, spacing if min_length is None else min_length, max_lines)
    first, later = _ordered(seeds)
    for p, v, one_way in first:
        place.try_seed(p, d_test, v, one_way)
    clearance = CLEARANCE * spacing
    # where no candidate reaches: the later template seeds (the boundary), then a lattice
    later_iter = iter(later)
    lattice = _fallback_lattice(field, spacing)
    at = 0  # the next lattice point to try
    while not place.full:
        while place.queue and not place.full:
            _, k = heapq.heappop(place.queue)
            cands = _side_candidates(field, place.lines[k].points, spacing)
            place.try_candidates(cands, clearance)
        # (any() stops at the first fallback seed kept; the queue then runs again)
        if any(place.try_seed(p, clearance, v, w) for p, v, w in later_iter):
            continue
        at = place.first_kept(lattice, clearance, at) + 1
        if at > len(lattice):
            break
    polylines = [t.points for t in place.lines]
    stops = np.array([(t.stop_start, t.stop_end) for t in place.lines], dtype=np.int64)
    if join and polylines:
        polylines, stops = extend_ends(
            field, polylines, stops.reshape(-1, 2), spacing, settings=settings, cores=cores,
            defect_reach=0.0 if near is None else near[0],
        )  # fmt: skip
        polylines, stops = join_ends(polylines, stops.reshape(-1, 2), spacing)
    return assemble(
        field, polylines, np.asarray(stops).reshape(-1, 2), step=settings.step, time=time
    )


def _ordered(seeds: Seeds | None):
    """(first, later): the seeds traced before the gaps are filled (circles, then edges)
    and those kept for gaps nothing else reaches (the boundary), each as
    (point, start vector, one way)."""
    if seeds is None or not len(seeds):
        return [], []
    rank = np.array([PRIORITY.get(str(k), len(PRIORITY)) for k in seeds.kind])
    order = np.argsort(rank, kind="stable")
    rows = [(seeds.points[i], seeds.start_vector[i], bool(seeds.direction[i] != 0)) for i in order]
    n_first = int(np.sum(rank < PRIORITY["boundary"]))
    return rows[:n_first], rows[n_first:]


def _fallback_lattice(field: TraceField, spacing: float) -> np.ndarray:
    """Seeds for regions no candidate reaches: a lattice of pitch l_s, centre first."""
    x0, x1, y0, y1 = field.bounds
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    gx = np.arange(x0 + 0.5 * spacing, x1, spacing)
    gy = np.arange(y0 + 0.5 * spacing, y1, spacing)
    GX, GY = np.meshgrid(gx, gy)
    lattice = np.column_stack([GX.ravel(), GY.ravel()])
    lattice = lattice[field.inside_points(lattice)]
    return lattice[np.argsort((lattice[:, 0] - cx) ** 2 + (lattice[:, 1] - cy) ** 2)]


def _side_candidates(field: TraceField, pts: np.ndarray, spacing: float) -> np.ndarray:
    """Points l_s to either side of a line, every l_s/2 of its arc length, in the order
    along the line, left before right; those inside the field's domain (M, 2)."""
    pts = np.ascontiguousarray(pts[:, :2], dtype=float)
    if len(pts) < 2:
        return np.zeros((0, 2))
    x0, x1, y0, y1 = field.bounds
    eps = 1e-9 * max(x1 - x0, y1 - y0)
    return _side_kernel(pts, float(spacing), field.geom, eps, field.inside)


@njit(cache=True)
def _side_kernel(pts, spacing, geom, eps, inside):  # pragma: no cover - compiled
    """The candidates of :func:`_side_candidates`, kept by the rule of
    :func:`~hyperseed_nb.field.context.inside_points`. (Compiled:
    the fill asks for them once per placed line, and numpy's per-call overhead was
    most of the cost.) The arithmetic is numpy's, step for step (tested)."""
    n = pts.shape[0]
    s = np.empty(n)
    s[0] = 0.0
    for i in range(1, n):
        dx, dy = pts[i, 0] - pts[i - 1, 0], pts[i, 1] - pts[i - 1, 1]
        s[i] = s[i - 1] + math.sqrt(dx * dx + dy * dy)
    step = 0.5 * spacing
    m = int(math.ceil((s[n - 1] + 1e-12) / step))  # (np.arange's length)
    x0, x1, y0, y1 = geom[XMIN], geom[XMAX], geom[YMIN], geom[YMAX]
    idx, idy = geom[INV_DX], geom[INV_DY]
    ny, nx = inside.shape
    out = np.empty((2 * m, 2))
    count = 0
    j = 0
    for c in range(m):
        sc = c * step
        while j < n and s[j] < sc:  # (searchsorted, side="left")
            j += 1
        q = min(max(j, 1), n - 1)
        dx, dy = pts[q, 0] - pts[q - 1, 0], pts[q, 1] - pts[q - 1, 1]
        length = max(math.sqrt(dx * dx + dy * dy), 1e-300)
        t0, t1 = dx / length, dy / length
        bx = pts[q - 1, 0] + (sc - s[q - 1]) * t0
        by = pts[q - 1, 1] + (sc - s[q - 1]) * t1
        for side in (1.0, -1.0):
            if side > 0:
                px, py = bx + spacing * -t1, by + spacing * t0
            else:
                px, py = bx - spacing * -t1, by - spacing * t0
            ok = px >= x0 - eps and px <= x1 + eps and py >= y0 - eps and py <= y1 + eps
            if ok:
                jj = min(max(math.floor((px - x0) * idx + 0.5), 0.0), nx - 1.0)
                ii = min(max(math.floor((py - y0) * idy + 0.5), 0.0), ny - 1.0)
                ok = inside[int(ii), int(jj)]
            if ok:
                out[count, 0] = px
                out[count, 1] = py
                count += 1
    return out[:count]


def join_ends(
    polylines: list[np.ndarray], stops: np.ndarray, spacing: float
) -> tuple[list[np.ndarray], np.ndarray]:
    """Join pairs of line ends that stopped at each other (proximity), each pointing at the
    other within :data:`JOIN_ANGLE`, closest pairs first; a line whose two ends meet closes."""
    from scipy.spatial import cKDTree

    prox = int(StopReason.PROXIMITY)
    ends = [(i, e) for i, st in enumerate(stops) for e in (0, 1) if st[e] == prox]
    if len(ends) < 2:
        return polylines, stops
    pos = np.array([polylines[i][-1 if e else 0] for i, e in ends])
    tan = np.array([_end_tangent(polylines[i], e, 0.25 * spacing) for i, e in ends])
    cos_max = math.cos(math.radians(JOIN_ANGLE))
    pairs = []
    for a, b in cKDTree(pos).query_pairs(spacing):
        gap = pos[b] - pos[a]
        d = float(np.linalg.norm(gap))
        if d == 0.0 or (tan[a] @ gap) / d < cos_max or (tan[b] @ -gap) / d < cos_max:
            continue
        same = ends[a][0] == ends[b][0]
        if same and _length(polylines[ends[a][0]]) < 3 * spacing:
            continue
        pairs.append((d, a, b))
    partner: dict[tuple[int, int], tuple[int, int]] = {}
    for _, a, b in sorted(pairs):
        if ends[a] in partner or ends[b] in partner:
            continue
        partner[ends[a]] = ends[b]
        partner[ends[b]] = ends[a]
    if not partner:
        return polylines, stops
    return _chains(polylines, stops, partner)


def _length(p: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))


def _chains(polylines, stops, partner):
    """Walk the joined lines into chains (paths, or loops when every end is joined)."""
    closed = int(StopReason.CLOSED)
    seen = [False] * len(polylines)
    out, out_stops = [], []
    starts = [i for i in range(len(polylines)) if (i, 0) not in partner or (i, 1) not in partner]
    starts += list(range(len(polylines)))  # then the loops
    for i0 in starts:
        if seen[i0]:
            continue
        # enter at a free end (paths), or at the start (loops)
        e0 = 0 if (i0, 0) not in partner else (1 if (i0, 1) not in partner else 0)
        parts, first_stop, last_stop = [], stops[i0][e0], None
        i, e = i0, e0
        loop = False
        while True:
            seen[i] = True
            p = polylines[i] if e == 0 else polylines[i][::-1]
            parts.append(p)
            last_stop = stops[i][1 - e]
            nxt = partner.get((i, 1 - e))
            if nxt is None:
                break
            i, e = nxt
            if seen[i]:  # back at the first line: a loop
                loop = True
                break
        pts = np.vstack(parts)
        if loop:
            pts = np.vstack([pts, pts[:1]])
            first_stop = last_stop = closed
        out.append(pts)
        out_stops.append((first_stop, last_stop))
    return out, np.array(out_stops, dtype=np.int64)
