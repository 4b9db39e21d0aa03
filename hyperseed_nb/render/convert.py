"""pyvista conversion of the pipeline's results (lines, templates, defects, seeds, outlines)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import require
from ..errors import FieldError
from ..seeding import Seeds
from ..topology import Defects, DisclinationLines, Domain, Template
from ..topology.template import KINDS
from ..tracing import Hyperstreamlines


def _pv():
    return require("pyvista", extra="viz", purpose="Converting to pyvista")


def _polylines(curves: list[tuple[np.ndarray, bool]]) -> Any:
    """PolyData of 2-D polylines ``(points (m, 2), closed)`` at z = 0."""
    pv = _pv()
    pts, lines, off = [], [], 0
    for p, closed in curves:
        p = np.vstack([p, p[:1]]) if closed else p
        pts.append(np.column_stack([p, np.zeros(len(p))]))
        lines.append(np.concatenate([[len(p)], off + np.arange(len(p))]))
        off += len(p)
    if not pts:
        return pv.PolyData()
    return pv.PolyData(np.vstack(pts), lines=np.concatenate(lines))


def paths_to_pyvista(paths: list[np.ndarray], z: float = 0.0) -> Any:
    """PolyData of open polylines (m, 2) at height ``z``, or (m, 3); None without any."""
    if not paths:
        return None
    pts = [p if p.shape[1] == 3 else np.column_stack([p, np.full(len(p), z)]) for p in paths]
    sizes = [len(p) for p in pts]
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    cells = np.concatenate([np.concatenate([[n], a + np.arange(n)]) for n, a in zip(sizes, starts)])
    return _pv().PolyData(np.vstack(pts), lines=cells)


def lines_to_pyvista(lines: Hyperstreamlines) -> Any:
    """PolyData of the lines with point data (eigenvalues, lambda1, n, m, l) and cell data
    (seed, stop_start, stop_end)."""
    pv = _pv()
    counts = np.diff(lines.offsets)
    cells = np.insert(np.arange(lines.n_points), lines.offsets[:-1], counts)
    poly = pv.PolyData(lines.points.copy(), lines=cells if len(lines) else None)
    poly.point_data["eigenvalues"] = lines.eigenvalues
    poly.point_data["lambda1"] = lines.eigenvalues[:, 0]
    for name in ("n", "m", "l"):
        poly.point_data[name] = getattr(lines, name)
    poly.cell_data["seed"] = lines.seed
    poly.cell_data["stop_start"] = lines.stop_start
    poly.cell_data["stop_end"] = lines.stop_end
    return poly


def disclinations_to_pyvista(lines: DisclinationLines, *, wrap: bool = True) -> Any:
    """PolyData of disclination lines with point data tangent, omega, beta, c_l and cell
    data kind (index into ("loop", "spanning", "open")), length and mean_beta.

    With ``wrap`` the points of lines that wrap through a periodic box are folded back
    into it, the polyline broken where it crosses a face (one cell per piece, each
    carrying its line's cell data); closed lines are closed with their first point.
    """
    from ..topology.disclinations import KINDS as LINE_KINDS

    pv = _pv()
    per = np.where(lines.period > 0, lines.period, np.inf)
    origin = lines.origin
    pts, cells, owner, idx = [], [], [], []
    off = 0
    for k in range(len(lines)):
        a, b = lines.offsets[k], lines.offsets[k + 1]
        sel = np.arange(a, b)
        if lines.closed[k] and b - a > 2:
            sel = np.append(sel, a)
        p = lines.points[sel].copy()
        if lines.kind[k] == "spanning" and b - a > 2:
            p[-1] = lines.points[b - 1] + _closing(lines, k)
        pieces = [np.arange(len(p))]
        if wrap and np.any(lines.period > 0):
            cell = np.floor((p - origin) / per)
            p = p - cell * np.where(np.isfinite(per), per, 0.0)
            jump = np.flatnonzero(np.any(np.diff(cell, axis=0) != 0, axis=1)) + 1
            pieces = np.split(np.arange(len(p)), jump)
        for piece in pieces:
            if piece.size < 2:
                continue
            pts.append(p[piece])
            idx.append(sel[piece] if sel.size == len(p) else sel[np.minimum(piece, sel.size - 1)])
            cells.append(np.concatenate([[piece.size], off + np.arange(piece.size)]))
            owner.append(k)
            off += piece.size
    if not pts:
        return pv.PolyData()
    poly = pv.PolyData(np.vstack(pts), lines=np.concatenate(cells))
    at = np.concatenate(idx)
    for name in ("tangent", "omega", "beta", "c_l"):
        poly.point_data[name] = getattr(lines, name)[at]
    owner = np.asarray(owner)
    poly.cell_data["line"] = owner
    poly.cell_data["kind"] = np.asarray([LINE_KINDS.index(str(c)) for c in lines.kind[owner]])
    poly.cell_data["length"] = lines.lengths[owner]
    poly.cell_data["mean_beta"] = lines.mean_beta[owner]
    return poly


def _closing(lines: DisclinationLines, k: int) -> np.ndarray:
    """The closing step of a spanning line, from its last point back to its first image."""
    a, b = lines.offsets[k], lines.offsets[k + 1]
    d = lines.points[a] - lines.points[b - 1]
    per = np.where(lines.period > 0, lines.period, 1.0)
    return d - np.where(lines.period > 0, lines.period, 0.0) * np.round(d / per)


def template_to_pyvista(template: Template) -> Any:
    """PolyData of the template curves as lines (``kind`` cell array: index into KINDS)."""
    poly = _polylines([(c.points, c.closed) for c in template.curves])
    if template.curves:
        poly.cell_data["kind"] = np.asarray([KINDS.index(c.kind) for c in template.curves])
    return poly


def points_to_pyvista(obj: Defects | Seeds) -> Any:
    """PolyData of defect positions (with ``charge``) or seed points, at z = 0."""
    pv = _pv()
    pts = np.asarray(obj.points if isinstance(obj, Seeds) else obj.positions, float)
    poly = pv.PolyData(np.column_stack([pts, np.zeros(len(pts))]) if len(pts) else None)
    if isinstance(obj, Defects) and len(pts):
        poly.point_data["charge"] = np.asarray(obj.charges, float)
    return poly


def outline_to_pyvista(domain: Domain) -> Any:
    """PolyData of the domain boundary (the rectangle's sides or the mask contours)."""
    return _polylines(domain.boundary_curves())


def to_pyvista(obj: Any) -> Any:
    """Any result as a pyvista mesh: Hyperstreamlines, Template, Defects, Seeds or Domain
    (a pyvista mesh is returned as it is)."""
    pv = _pv()
    if isinstance(obj, pv.DataSet):
        return obj
    for kind, fn in (
        (Hyperstreamlines, lines_to_pyvista),
        (DisclinationLines, disclinations_to_pyvista),
        (Template, template_to_pyvista),
        ((Defects, Seeds), points_to_pyvista),
        (Domain, outline_to_pyvista),
    ):
        if isinstance(obj, kind):
            return fn(obj)
    raise FieldError(
        "to_pyvista takes Hyperstreamlines, DisclinationLines, a Template, Defects, Seeds, a "
        f"Domain or a pyvista mesh (tubes, glyphs); got {type(obj).__name__}."
    )
