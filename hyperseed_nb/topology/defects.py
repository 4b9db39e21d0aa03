"""Defect detection: cores of low linear anisotropy, charge from the director winding.

Method (no prior knowledge of the field):

1. ``c_l`` (Westin linear anisotropy of D = Q + I/3) is compared with its bulk
   value, the median over the domain. Cores are where ``c_l < threshold * bulk``:
   biaxial cores (c_p -> 1, the paper's criterion) and melted cores (S -> 0)
   both have a small c_l, so one test covers both.
2. The candidate cells are split into connected components (8-connectivity,
   wrapping across the edges of periodic domains).
3. Each component's charge is the winding of the in-plane director around a loop
   enclosing it: by the discrete Stokes theorem, the sum of the plaquette
   windings over the component dilated by ``loop_cells`` (plaquettes assigned to
   the nearest component, so close cores do not share a loop). Components with a
   zero winding (boundary layers, noise, a neutral pair not yet resolved) are
   not defects and are dropped.
4. The position is the centroid weighted by the depth ``threshold * bulk - c_l``
   (sub-cell accuracy), the core radius is the radius of a disk of the same area.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from .._validation import check_positive
from ..errors import ParameterError
from ..field.context import FieldContext
from ..field.eigen import eigh3, westin_from_eigenvalues
from .confidence import defect_confidence
from .winding import (
    _wrapped_diff,
    assign_nearest,
    director_angle,
    label_periodic,
    plaquette_winding,
)


@dataclass(frozen=True)
class Defects:
    """Point defects of one snapshot. Plain arrays; ``k`` defects.

    Attributes
    ----------
    positions : ndarray (k, 2)
        (x, y) in the coordinates of the field.
    charges : ndarray (k,)
        Topological charges (+-1/2, +-1, ...).
    core_radius : ndarray (k,)
        Radius of the disk with the area of the core region.
    strength : ndarray (k,)
        Depth of the core, ``1 - min(c_l) / bulk c_l`` in [0, 1] (1: fully degenerate).
    c_p_max : ndarray (k,)
        Largest planar (biaxial) Westin metric in the core.
    confidence : ndarray (k,)
        How sure the detection is, in [0, 1]: a winding stable over several loop radii
        and a depleted core (:mod:`hyperseed_nb.topology.confidence`); 1 for defects
        given by hand.
    time : float or None
        The snapshot time, if the field had one.
    """

    positions: np.ndarray
    charges: np.ndarray
    core_radius: np.ndarray = field(default=None)  # type: ignore[assignment]
    strength: np.ndarray = field(default=None)  # type: ignore[assignment]
    c_p_max: np.ndarray = field(default=None)  # type: ignore[assignment]
    confidence: np.ndarray = field(default=None)  # type: ignore[assignment]
    time: float | None = None
    settings: Any = None
    context: Any = None

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions, dtype=float).reshape(-1, 2)
        ch = np.asarray(self.charges, dtype=float).reshape(-1)
        if ch.shape[0] != pos.shape[0]:
            raise ParameterError(
                f"Defects need one charge per position; got {pos.shape[0]} positions and "
                f"{ch.shape[0]} charges."
            )
        k = pos.shape[0]
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "charges", ch)
        for name in ("core_radius", "strength", "c_p_max"):
            v = getattr(self, name)
            v = np.full(k, np.nan) if v is None else np.asarray(v, dtype=float).reshape(-1)
            object.__setattr__(self, name, v)
        c = np.ones(k) if self.confidence is None else np.asarray(self.confidence, float)
        object.__setattr__(self, "confidence", c.reshape(-1))
        for name in ("core_radius", "strength", "c_p_max", "confidence"):
            if getattr(self, name).shape[0] != k:
                raise ParameterError(
                    f"Defects need one {name} per position; got {getattr(self, name).shape[0]} "
                    f"for {k} positions."
                )

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    @property
    def total_charge(self) -> float:
        """Sum of the charges."""
        return float(self.charges.sum())

    def to_xarray(self) -> xr.Dataset:
        """A Dataset with dim ``defect``: x, y, charge, core_radius, strength, c_p_max,
        confidence."""
        ds = xr.Dataset(
            {
                "x": ("defect", self.positions[:, 0]),
                "y": ("defect", self.positions[:, 1]),
                "charge": ("defect", self.charges),
                "core_radius": ("defect", self.core_radius),
                "strength": ("defect", self.strength),
                "c_p_max": ("defect", self.c_p_max),
                "confidence": ("defect", self.confidence),
            },
            coords={"defect": np.arange(len(self))},
        )
        if self.time is not None:
            ds = ds.assign_coords(t=self.time)
        return ds

    def summary(self) -> dict:
        """Plain numbers for a report: the count, the charges and their total."""
        return {"defects": len(self), "charges": [float(c) for c in self.charges],
                "total_charge": float(np.sum(self.charges)),
                "confidence": [round(float(c), 3) for c in self.confidence]}  # fmt: skip

    def describe(self) -> str:
        """One line: the count and the charges, e.g. ``2 defects (2 x +0.5; total +1)``."""
        c = np.asarray(self.charges, float)
        if not c.size:
            return "0 defects (none)"
        vals, counts = np.unique(c, return_counts=True)
        parts = ", ".join(f"{n} x {v:+g}" for v, n in zip(vals, counts))
        return f"{len(self)} defects ({parts}; total {c.sum():+g})"

    def table(self) -> dict:
        """Rows of plain numbers, one per defect: ``x, y, charge, confidence``."""
        rows = [
            [float(x), float(y), float(q), float(c)]
            for (x, y), q, c in zip(self.positions, self.charges, self.confidence)
        ]
        return {"columns": ["x", "y", "charge", "confidence"], "rows": rows}

    def __repr__(self) -> str:
        q = ", ".join(f"{c:+g}" for c in self.charges[:8])
        more = ", ..." if len(self) > 8 else ""
        sure = ""
        if len(self) and np.any(self.confidence < 1):
            sure = f", confidence {self.confidence.min():.2f}-{self.confidence.max():.2f}"
        return f"Defects(k={len(self)}, charges=[{q}{more}], total={self.total_charge:+g}{sure})"


MIN_CONFIDENCE = 0.5
"""The detector's default ``min_confidence``: a defect whose winding holds on at least half
its loops, or on all of them without a depleted core."""


@dataclass(frozen=True)
class DefectSettings:
    """Options of the detector, validated once.

    Attributes
    ----------
    threshold : float
        A cell is in a core where ``c_l < threshold * median(c_l)``; in (0, 1).
    loop_cells : float
        Distance (in cells) of the winding loop from the core region.
    min_strength : float
        Drop cores shallower than this depth (``1 - min(c_l)/bulk``).
    reach : float
        A defect's core is its low-c_l cells within ``reach * l_n`` (plus a cell) of its
        winding: position, core radius and strength are measured there.
    min_confidence : float
        Drop defects whose confidence (winding stability and core depletion, in [0, 1])
        is below this. The default keeps out the windings that noise makes in pairs.
    """

    threshold: float = 0.5
    loop_cells: float = 2.5
    min_strength: float = 0.0
    reach: float = 2.0
    min_confidence: float = MIN_CONFIDENCE

    def __post_init__(self) -> None:
        if not 0.0 < float(self.threshold) < 1.0:
            raise ParameterError(f"threshold must lie in (0, 1); got {self.threshold}.")
        check_positive(self.loop_cells, name="loop_cells")
        check_positive(self.reach, name="reach")
        if not 0.0 <= float(self.min_confidence) <= 1.0:
            raise ParameterError(f"min_confidence must lie in [0, 1]; got {self.min_confidence!r}.")


@dataclass(frozen=True)
class _Lattice:
    """Cell-index geometry of one snapshot, for centroids that may wrap."""

    nx: int
    ny: int
    periodic: bool

    def centroid(self, px: np.ndarray, py: np.ndarray, w: np.ndarray) -> tuple[float, float]:
        if w.sum() <= 0:
            w = np.ones_like(px)
        nx, ny = self.nx, self.ny
        if self.periodic:  # unwrap around the heaviest cell
            j = int(np.argmax(w))
            px = px[j] + (px - px[j] + nx / 2) % nx - nx / 2
            py = py[j] + (py - py[j] + ny / 2) % ny - ny / 2
        cx = float(np.sum(w * px) / np.sum(w))
        cy = float(np.sum(w * py) / np.sum(w))
        if self.periodic:
            cx, cy = cx % nx, cy % ny
        return cx, cy

    def offsets(self, px: np.ndarray, py: np.ndarray, centres: np.ndarray):
        """(dx, dy) in cells, (N, K), from each of ``centres`` to every cell (wrapped)."""
        ddx = px[:, None] - centres[None, :, 0]
        ddy = py[:, None] - centres[None, :, 1]
        if self.periodic:
            ddx = (ddx + self.nx / 2) % self.nx - self.nx / 2
            ddy = (ddy + self.ny / 2) % self.ny - self.ny / 2
        return ddx, ddy

    def distance2(self, px: np.ndarray, py: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """Squared distances (cells, (N, K)) from every cell to each of ``centres``."""
        ddx, ddy = self.offsets(px, py, centres)
        return ddx**2 + ddy**2

    def clamp(self, p: tuple[float, float], centre: np.ndarray, radius: float):
        """``p`` moved onto the disk of ``radius`` cells around ``centre`` if outside it:
        the depth centroid refines the winding's position but never leaves its plaquettes."""
        dx, dy = (
            float(v[0, 0]) for v in self.offsets(np.array([p[0]]), np.array([p[1]]), centre[None])
        )
        d = float(np.hypot(dx, dy))
        if d <= radius:
            return p
        cx, cy = centre[0] + dx * radius / d, centre[1] + dy * radius / d
        return (cx % self.nx, cy % self.ny) if self.periodic else (cx, cy)

    def nearest(self, px: np.ndarray, py: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """Index of the nearest of ``centres`` (cell units) for every cell."""
        return np.argmin(self.distance2(px, py, centres), axis=1)


def _westin_cl_cp(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    finite = np.isfinite(Q).all(axis=(-1, -2))
    lam, _ = eigh3(np.where(finite[..., None, None], Q, 0.0))
    w = westin_from_eigenvalues(lam + 1.0 / 3.0)
    return w[..., 0], w[..., 1]


def _cell_windings(Q: np.ndarray, inside: np.ndarray, periodic: bool) -> np.ndarray:
    """Plaquette windings on the cell lattice (plaquette (i, j) -> its lower-left cell)."""
    Qi = np.where(inside[..., None, None], Q, 0.0)
    theta = director_angle(Qi)
    wind = plaquette_winding(theta, periodic=periodic)
    if not periodic:  # only fully-inside plaquettes count
        full = inside[:-1, :-1] & inside[:-1, 1:] & inside[1:, 1:] & inside[1:, :-1]
        wind = np.where(full & ~_on_the_edge(Qi, theta), wind, 0.0)
        wind = np.pad(wind, ((0, 1), (0, 1)))
    return wind


def _on_the_edge(Q: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Plaquettes of a rectangle's rim whose winding is undefined: a defect exactly on the
    domain's edge (its charge half inside) makes the edge's angle difference exactly
    pi/2, or leaves Q isotropic on an edge node, where no loop inside the domain
    encloses it. Whether such a winding came out 0 or +-1/2 depended on which edge it
    was (the wrap's rounding, the arbitrary angle of Q = 0), so it is 0 on every edge;
    a defect any distance inside is unaffected."""
    ny, nx = theta.shape
    bad = np.zeros((ny - 1, nx - 1), bool)
    knife = np.pi / 2 - 1e-9  # (the wrap maps an exact +-pi/2 to -pi/2)

    def ambiguous(a, b):
        return np.abs(_wrapped_diff(a, b)) >= knife

    bad[0, :] |= ambiguous(theta[0, :-1], theta[0, 1:])
    bad[-1, :] |= ambiguous(theta[-1, :-1], theta[-1, 1:])
    bad[:, 0] |= ambiguous(theta[:-1, 0], theta[1:, 0])
    bad[:, -1] |= ambiguous(theta[:-1, -1], theta[1:, -1])
    aniso = np.hypot(Q[..., 0, 0] - Q[..., 1, 1], 2.0 * Q[..., 0, 1])
    flat = aniso <= 1e-12 * max(float(aniso.max()), 1e-300)  # no in-plane axis at all
    for rim, cells in (
        (flat[0, :], (0, slice(None))),
        (flat[-1, :], (-1, slice(None))),
        (flat[:, 0], (slice(None), 0)),
        (flat[:, -1], (slice(None), -1)),
    ):
        k = np.flatnonzero(rim)
        touch = np.zeros(len(rim) - 1, bool)
        touch[k[k < len(rim) - 1]] = True
        touch[k[k > 0] - 1] = True
        bad[cells] |= touch
    return bad


def find_defects(
    Q: np.ndarray,
    ctx: FieldContext,
    settings: DefectSettings | None = None,
    *,
    c_l: np.ndarray | None = None,
    c_p: np.ndarray | None = None,
    time: float | None = None,
) -> Defects:
    """Detect the defects of one snapshot; see the module docstring.

    Parameters
    ----------
    Q : ndarray (ny, nx, 3, 3)
        The alignment tensor.
    ctx : FieldContext
        The field's grid, mask and periodicity (windings wrap on periodic fields).
    settings : DefectSettings, optional
    c_l, c_p : ndarray (ny, nx), optional
        Precomputed Westin metrics (computed from Q when omitted).
    time : float, optional
        Stored in the result.
    """
    from scipy import ndimage

    s = settings or DefectSettings()
    periodic = ctx.periodic
    inside = ctx.inside
    if c_l is None or c_p is None:
        c_l, c_p = _westin_cl_cp(Q)
    bulk = float(np.median(c_l[inside]))
    empty = Defects(np.zeros((0, 2)), np.zeros(0), time=time)
    if not bulk > 1e-6:
        return empty  # an isotropic field has no orientational defects
    level = s.threshold * bulk
    labels, n = label_periodic((c_l < level) & inside, periodic)
    wind = _cell_windings(Q, inside, periodic)
    # the winding loop of a core: its region grown by loop_cells (+ the half-cell offset of
    # plaquette centres), each cell going to the nearest core so close cores do not share
    grown, near = assign_nearest(labels, (s.loop_cells + 0.75, 1.5), periodic)
    grown = np.where(inside, grown, 0)
    idx = np.arange(1, n + 1) if n else np.zeros(0, int)
    comp_charge = np.asarray(ndimage.sum(wind, grown, idx)) if n else np.zeros(0)

    # windings: adjacent non-zero plaquettes form a cluster (noise inside a core makes
    # adjacent +-1/2 pairs that cancel); clusters with a net winding are defects
    plab, npl = label_periodic(wind != 0, periodic)
    pcharge = np.asarray(ndimage.sum(wind, plab, np.arange(1, npl + 1))) if npl else np.zeros(0)
    box_p = ndimage.find_objects(plab)  # bounding boxes: each cluster on its own window
    clusters_of = _clusters_by_core(plab, pcharge, grown, box_p)

    lat = _Lattice(Q.shape[1], Q.shape[0], periodic)
    X, Y = np.meshgrid(np.arange(lat.nx, dtype=float), np.arange(lat.ny, dtype=float))

    def cluster_centre(c: int) -> tuple[float, float]:
        sl = box_p[c - 1]
        sel = plab[sl] == c
        return lat.centroid(X[sl][sel] + 0.5, Y[sl][sel] + 0.5, np.ones(int(sel.sum())))

    rows: list[tuple] = []  # (cx, cy, charge, core cells, strength, c_p max) in cell units
    reach_cells = s.reach * ctx.l_n / ctx.h + 1.0
    depth = np.clip(level - c_l, 0.0, None)
    box_n = ndimage.find_objects(near)

    def bare(cx: float, cy: float, qk: float) -> tuple:
        """A defect at a winding with no core cells of its own: measured at its centre."""
        i, j = int(round(cy)) % lat.ny, int(round(cx)) % lat.nx
        strength = float(np.clip(1.0 - c_l[i, j] / bulk, 0.0, 1.0))
        return (cx, cy, qk, 0, strength, float(c_p[i, j]))

    for comp, clist in clusters_of.items():
        if comp == 0:  # a winding outside every core (e.g. a director-only field)
            rows += [bare(*cluster_centre(c), pcharge[c - 1]) for c in clist]
            continue
        sl = box_n[comp - 1]
        region = labels[sl] == comp
        cells = near[sl] == comp
        centres = np.array([cluster_centre(c) for c in clist])
        if len(clist) == 1:
            parts = [cells]
            charges = [float(comp_charge[comp - 1])]
        else:  # several defects in one merged core: split it among the clusters
            owner = lat.nearest(X[sl][cells], Y[sl][cells], centres)
            ci, cj = np.nonzero(cells)
            parts = []
            for m in range(len(clist)):
                part = np.zeros_like(cells)
                part[ci[owner == m], cj[owner == m]] = True
                parts.append(part)
            charges = [float(pcharge[c - 1]) for c in clist]
        # a defect's own core: its cells within reach of its winding, not the whole of a
        # large low-c_l region (early in a quench cores merge into blobs many l_n wide)
        reach = lat.distance2(X[sl].ravel(), Y[sl].ravel(), centres) <= reach_cells**2
        for m, (part, qk) in enumerate(zip(parts, charges)):
            if abs(qk) < 0.25:
                continue
            own = part & reach[:, m].reshape(part.shape)
            part = own if own.any() else part
            if not part.any():  # every cell of the merged core is nearer another winding
                rows.append(bare(*centres[m], qk))
                continue
            cx, cy = lat.clamp(
                lat.centroid(X[sl][part], Y[sl][part], depth[sl][part]), centres[m], 1.0
            )
            core = part & region
            sub = core if core.any() else part
            strength = float(np.clip(1.0 - c_l[sl][sub].min() / bulk, 0.0, 1.0))
            rows.append((cx, cy, qk, int(core.sum()), strength, float(c_p[sl][sub].max())))
    if not rows:
        return empty
    a = np.asarray(rows, dtype=float)
    sure = defect_confidence(Q, ctx, a[:, :2], a[:, 2])
    return _assemble(rows, sure, ctx, s, time)


def _clusters_by_core(plab, pcharge, grown, box_p) -> dict[int, list[int]]:
    """Winding clusters with a net charge, grouped by the core (0: none) they lie in."""
    clusters_of: dict[int, list[int]] = {}
    for c in range(1, len(pcharge) + 1):
        if abs(pcharge[c - 1]) < 0.25:
            continue
        sl = box_p[c - 1]
        owners = grown[sl][plab[sl] == c]
        owners = owners[owners > 0]
        comp = int(np.bincount(owners).argmax()) if owners.size else 0
        clusters_of.setdefault(comp, []).append(c)
    return clusters_of


def _assemble(rows: list[tuple], sure, ctx: FieldContext, s: DefectSettings, time) -> Defects:
    """Defects in field coordinates, sorted by (y, x), shallow and doubtful ones dropped."""
    a = np.asarray(rows, dtype=float)
    dx, dy = ctx.dx, ctx.dy
    pos = np.column_stack([ctx.x[0] + a[:, 0] * dx, ctx.y[0] + a[:, 1] * dy])
    radius = np.sqrt(a[:, 3] * dx * dy / np.pi)
    order = np.lexsort((pos[:, 0], pos[:, 1]))
    strength = a[order, 4]
    keep = (strength >= s.min_strength) & (sure[order] >= s.min_confidence)
    return Defects(
        pos[order][keep],
        a[order, 2][keep],
        core_radius=radius[order][keep],
        strength=strength[keep],
        c_p_max=a[order, 5][keep],
        confidence=sure[order][keep],
        time=time,
    )
