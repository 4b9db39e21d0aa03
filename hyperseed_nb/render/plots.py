"""Figures of a field's stages, and of results a user holds (lines, defects, templates)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import require
from ..errors import FieldTypeError
from .figure import Figure, Panel
from .view import View

PAPER_PANELS = (
    "glyphs",
    "uniform",
    "boundary",
    {"method": "topological", "fill": False, "label": "topological (paper)"},
)
"""The paper's four panels: glyphs, uniform, boundary and topological seeding."""
FILL_PANEL = {"method": "topological", "fill": True, "label": "topological + fill"}
"""hyperseed_nb's default placement, for a fifth panel."""


def field_panel(stages: Any, k: int, view: View, label: str, height: int) -> Panel:
    """One panel of snapshot ``k`` of a field's stages."""
    meshes, frame = stages.scene(k, view, height=height)
    make = None if frame is None else (lambda: stages.vector(frame, view))
    return Panel(label, meshes, stages.camera, [], frame, make_vector=make)


def field_figure(stages: Any, k: int, view: View, *, window_size=(800, 800),
                 background: str = "white") -> Figure:  # fmt: skip
    """The figure of one view of snapshot ``k``."""
    panel = field_panel(stages, k, view, view.method, int(window_size[1]))
    return Figure([panel], window_size=window_size, background=background)


def comparison_figure(stages: Any, k: int, entries: tuple, common: dict, *,
                      panel_size: int = 400, background: str = "white") -> Figure:  # fmt: skip
    """One panel per entry: a method name, or a dict of view options with a ``label``."""
    panels = []
    for entry in entries:
        if isinstance(entry, str):
            label, opts = entry, View.of(**{**common, "method": entry})
        else:
            entry = dict(entry)
            label = str(entry.pop("label", entry.get("method", "topological")))
            opts = View.of(**{**common, **entry})
        panels.append(field_panel(stages, k, opts, label, panel_size))
    return Figure(panels, window_size=(panel_size, panel_size), background=background)


# ------------------------------------------------------------------ results a user holds


def _results(obj: Any) -> list:
    items = list(obj) if isinstance(obj, (list, tuple)) else [obj]
    if not items:
        raise FieldTypeError("hs.plot got an empty list; give a Dataset or results to draw.")
    return items


def results_figure(obj: Any, view: View, *, window_size=(800, 800),
                   background: str = "white") -> Figure:  # fmt: skip
    """A figure of results (Hyperstreamlines, Defects, DisclinationLines, Template, Seeds),
    overlaid in one panel, each drawn with the settings and the context it carries."""
    from . import vector
    from .convert import disclinations_to_pyvista, template_to_pyvista
    from .geometry import defect_markers, elliptic_tubes, seed_markers, tube_scale
    from .planar import _LABELS, _styled, scalars_of

    pv = require("pyvista", extra="viz", purpose="Rendering")
    meshes: dict[str, tuple] = {}
    shapes: list[dict] = []
    ctx = None
    for i, item in enumerate(_results(obj)):
        name = f"{type(item).__name__.lower()}_{i}"
        ctx = getattr(item, "context", None) or ctx
        l_n = ctx.l_n if ctx is not None else None
        kind = type(item).__name__
        if kind == "Hyperstreamlines":
            p = getattr(item, "settings", None)
            spacing = getattr(p, "spacing", None) or (2 * l_n if l_n else _guess(item))
            if not len(item):
                continue
            scale = view.tube_scale * tube_scale(item, spacing)
            values = scalars_of(item.eigenvalues, view.color_by)
            tubes = elliptic_tubes(item, scale=scale, sides=view.sides, scalars=values)
            label = _LABELS[view.color_by]
            meshes[name] = _styled(tubes, label, tubes.point_data.pop("scalars"),
                                   smooth_shading=True)  # fmt: skip
            if not np.ptp(item.points[:, 2]) > 0:
                shapes.append(vector.ribbons(item, scale, values, label))
        elif kind == "Defects":
            r = 0.6 * (l_n or 0.02 * _extent(ctx))
            style = dict(scalars="charge", cmap=["#3b4cc0", "#b40426"], clim=[-0.5, 0.5],
                         show_scalar_bar=False)  # fmt: skip
            meshes[name] = (defect_markers(item, radius=r), style)
            shapes.append(vector.markers(item.positions, item.charges, r, item.confidence))
        elif kind == "DisclinationLines":
            if len(item):
                r = 0.6 * (l_n or 0.01 * _extent(ctx))
                tubes = disclinations_to_pyvista(item).tube(radius=r, n_sides=12)
                meshes[name] = (tubes, {"scalars": "beta", "cmap": "coolwarm",
                                        "clim": [0.0, 180.0]})  # fmt: skip
        elif kind == "Template":
            meshes[name] = (template_to_pyvista(item), dict(color="orange", line_width=2))
            shapes.append(vector.curves([(c.points, c.closed) for c in item.curves], "orange", 1))
        elif kind == "Seeds":
            r = 0.3 * (l_n or 0.02 * _extent(ctx))
            meshes[name] = (seed_markers(item, radius=r), dict(color="red"))
        else:
            raise FieldTypeError(
                "hs.plot draws a Dataset, or results: Hyperstreamlines, Defects, "
                f"DisclinationLines, Template, Seeds (or a list of them); got {kind}."
            )
    if ctx is not None and view.show_outline:
        meshes["outline"] = (pv.Box(bounds=ctx.box).outline(), {"color": "gray"})
    flat = ctx is None or not ctx.box[5] > ctx.box[4]
    panel = Panel("results", meshes, _flat_camera if flat else _oblique_camera,
                  shapes if flat else [], None)  # fmt: skip
    return Figure([panel], window_size=window_size, background=background)


def _extent(ctx: Any) -> float:
    return 1.0 if ctx is None else max(ctx.box[1] - ctx.box[0], ctx.box[3] - ctx.box[2])


def _guess(lines: Any) -> float:
    """A spacing for lines that carry none: a fiftieth of their extent."""
    return float(np.ptp(lines.points[:, :2], axis=0).max() or 1.0) / 50.0


def _flat_camera(plotter: Any) -> None:
    plotter.view_xy()
    plotter.enable_parallel_projection()
    plotter.reset_camera()


def _oblique_camera(plotter: Any) -> None:
    plotter.view_isometric()
    plotter.reset_camera()
