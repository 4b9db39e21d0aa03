"""pyvista conversion of the pipeline's results (lines, templates, defects, seeds, outlines)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import require
from ..errors import FieldError
from ..seeding import Seeds
from ..topology import Defects, Domain, Template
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
        (Template, template_to_pyvista),
        ((Defects, Seeds), points_to_pyvista),
        (Domain, outline_to_pyvista),
    ):
        if isinstance(obj, kind):
            return fn(obj)
    raise FieldError(
        f"to_pyvista takes Hyperstreamlines, a Template, Defects, Seeds, a Domain or a pyvista "
        f"mesh (tubes, glyphs); got {type(obj).__name__}."
    )
