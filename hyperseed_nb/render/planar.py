"""The scene of a 2-D field: its frame's lines, glyphs and overlays as named pyvista meshes
with their ``add_mesh`` styling, for the figures and the explorer alike.

The computing happens in the field's stages (:class:`~hyperseed_nb.pipeline.Stages`);
this module only turns a frame into meshes.
"""

from __future__ import annotations

import time as _time
from typing import Any

import numpy as np

from .._validation import require
from ..field.eigen import (
    IN_PLANE_MIN,
    biaxiality_from_eigenvalues,
    eigh3,
    westin_from_eigenvalues,
)
from ..seeding.baselines import lattice_points, random_points
from .convert import outline_to_pyvista, paths_to_pyvista, template_to_pyvista
from .geometry import box_glyphs, defect_markers, elliptic_tubes, seed_markers, tube_scale
from .view import GLYPHS, VOLUME_ONLY, View

Frame = Any  # hyperseed_nb.pipeline.Frame (the render layer reads it, never imports it)
Stages = Any  # hyperseed_nb.pipeline.PlanarStages

_LABELS = {
    "lambda1": "major eigenvalue of D",
    "lambda2": "lambda2 of D",
    "lambda3": "lambda3 of D",
    "S": "S",
    "c_l": "c_l",
    "c_p": "c_p",
    "biaxiality": "biaxiality",
}


def scalars_of(lam_d: np.ndarray, name: str) -> np.ndarray:
    """Per-point colour values from eigenvalues of D (decreasing)."""
    if name in ("lambda1", "lambda2", "lambda3"):
        return lam_d[:, int(name[-1]) - 1]
    if name == "S":
        return 1.5 * (lam_d[:, 0] - 1.0 / 3.0)
    if name == "biaxiality":
        return biaxiality_from_eigenvalues(lam_d)
    return westin_from_eigenvalues(lam_d)[:, {"c_l": 0, "c_p": 1}[name]]


def colour_range(values: np.ndarray) -> list[float]:
    """The colour limits of a scalar array, widened around a constant one (a
    uniform field would otherwise map every value to the bottom colour)."""
    lo, hi = float(np.min(values)), float(np.max(values))
    pad = 1e-3 * max(abs(lo), abs(hi), 1.0)
    return [lo - pad, hi + pad] if hi - lo < pad else [lo, hi]


def tidy_scalar_bars(plotter: Any) -> None:
    """Keep scalar-bar titles off their labels: VTK draws a horizontal bar's title over
    its middle label and a vertical bar's over its top one (seen on the demo's figure
    and the 3-D explorer)."""
    for bar in plotter.scalar_bars.values():
        if bar.GetOrientation() == 0:  # horizontal: labels below the bar, title under them
            bar.SetTextPositionToPrecedeScalarBar()
        else:
            bar.SetVerticalTitleSeparation(12)


def _bar_args(title: str, values: np.ndarray) -> dict:
    """Scalar-bar options: three labels, two when the values (nearly) do not vary."""
    lo, hi = colour_range(values)
    narrow = hi - lo < 1e-2 * max(abs(lo), abs(hi), 1e-12)
    # three labels stay legible down to small figures (the demo's 250 px panels)
    return dict(title=title, n_labels=2 if narrow else 3, fmt="%.4g" if narrow else "%.3g")


def compute_frame(pipeline: Stages, k: int, opts: View) -> Frame:
    """The stages a view of snapshot k needs (lines, or glyph positions for the glyph view)."""
    p = pipeline.placement(opts.placement())
    if opts.method != GLYPHS:
        return pipeline.frame(k, p)
    t0 = _time.perf_counter()
    d = pipeline.defects(k)
    tpl = pipeline.template(k, p)
    t1 = _time.perf_counter()
    ctx = pipeline.ctx
    x0, x1, y0, y1 = ctx.bounds
    area = (x1 - x0) * (y1 - y0) * (np.mean(ctx.mask) if ctx.mask is not None else 1)
    count = int(np.clip(area / (1.5 * p.spacing) ** 2, 4, 20000))
    glyphs = random_points(pipeline.domain, count, opts.rng)
    timings = {"defects+template": t1 - t0, "seeds": _time.perf_counter() - t1}
    return pipeline.Frame(
        d, tpl, None, None, pipeline.index_of(k), glyphs, timings, cost=sum(timings.values())
    )


def _styled(mesh: Any, label: str, values: np.ndarray, **extra: Any) -> tuple[Any, dict]:
    mesh.point_data[label] = values
    style = dict(scalars=label, cmap="viridis", clim=colour_range(values))
    style["scalar_bar_args"] = _bar_args(label, values)
    return mesh, {**style, **extra}


def frame_meshes(
    pipeline: Stages, frame: Frame, opts: View, pixel: float | None = None
) -> dict[str, tuple]:
    """pyvista meshes of a frame: name -> (mesh or None, add_mesh keyword arguments);
    ``pixel`` (world size of a screen pixel) for a figure whose zoom is fixed."""
    spacing = pipeline.placement(opts.placement()).spacing
    t0 = _time.perf_counter()
    out: dict[str, tuple[Any, dict]] = {}
    label = _LABELS[opts.color_by]
    L = frame.lines
    out["tubes"] = (None, {})
    if opts.show_lines and L is not None and len(L):
        scale = opts.tube_scale * tube_scale(L, spacing)
        # rings are placed adaptively (dense at bends and cores, sparse where straight)
        tubes = elliptic_tubes(
            L,
            scale=scale,
            sides=opts.sides,
            scalars=scalars_of(L.eigenvalues, opts.color_by),
            pixel=pixel,
        )
        out["tubes"] = _styled(tubes, label, tubes.point_data.pop("scalars"), smooth_shading=True)
    where = frame.glyph_points
    if where is None and opts.glyph_overlay:
        where = lattice_points(pipeline.domain, 2 * spacing)
    out["glyphs"] = (None, {})
    if where is not None and len(where):
        Qp = pipeline.trace_field(frame.index).tensor(where)
        lam_d = eigh3(Qp)[0] + 1.0 / 3.0
        size = 0.4 * spacing * opts.tube_scale / float(lam_d[:, 0].max())
        g = box_glyphs(where, Qp, scale=size)
        vals = np.repeat(scalars_of(lam_d, opts.color_by), 24)  # 24 vertices per box
        out["glyphs"] = _styled(g, label, vals, show_scalar_bar=L is None)
    out.update(_overlays(pipeline, frame, opts, spacing))
    frame.timings["meshes"] = _time.perf_counter() - t0
    return out


def tracks_of(pipeline: Stages):
    """The defect trajectories of a pipeline's field, computed once per pipeline."""
    from ..evaluate.track import track_defects

    return pipeline.memo(
        "tracks", lambda: track_defects(pipeline.each(pipeline.defects), pipeline.ctx)
    )


def _trails(pipeline: Stages, k: int) -> tuple[Any, dict]:
    """The defect trajectories up to snapshot k, as polylines coloured by charge (broken
    where a periodic field wraps), drawn above the tubes."""
    tracks = tracks_of(pipeline)
    x0, x1, y0, y1 = pipeline.ctx.bounds
    half = 0.5 * max(x1 - x0, y1 - y0)
    paths = tracks.paths(tracks.times[k], half)
    mesh = paths_to_pyvista([p for _, p in paths], z=0.1 * half)
    if mesh is None:
        return None, {}
    charge = {int(t): q for t, q in zip(tracks.rows["trajectory"], tracks.rows["charge"])}
    mesh.point_data["charge"] = np.concatenate([np.full(len(p), charge[t]) for t, p in paths])
    style = dict(scalars="charge", cmap=["#3b4cc0", "#b40426"], clim=[-0.5, 0.5], line_width=3)
    return mesh, {**style, "show_scalar_bar": False}


OUT_OF_PLANE_COLOUR = "#d5dbe3"


def _out_of_plane(pipeline: Stages, k: int, spacing: float) -> tuple[Any, dict]:
    """The cells around nodes whose director points out of the plane, shaded flat under
    the tubes: there no in-plane line exists, and an empty patch would look like a gap
    in the placement (a 2-D quench's escaped regions). None when there are none."""

    def make():
        field = pipeline.trace_field(k)
        part = np.where(field.inside, field.in_plane_part(), 1.0)  # (outside: no shade)
        if not (part < IN_PLANE_MIN).any():
            return None
        ctx = pipeline.ctx
        pv = require("pyvista", extra="viz", purpose="Rendering")
        grid = pv.ImageData(
            dimensions=(len(ctx.x), len(ctx.y), 1),
            spacing=(ctx.x[1] - ctx.x[0], ctx.y[1] - ctx.y[0], 1.0),
            origin=(ctx.x[0], ctx.y[0], 0.0),
        )
        grid.point_data["in_plane"] = part.ravel()  # x fastest, as (ny, nx)
        # the region's edge interpolated between nodes: where the tracer's lines stop
        region = grid.clip_scalar(scalars="in_plane", value=IN_PLANE_MIN, invert=True)
        return region.extract_surface(algorithm="dataset_surface") if region.n_cells else None

    mesh = pipeline.memo(("out_of_plane", pipeline.index_of(k)), make)
    if mesh is None:
        return None, {}
    # below the widest tube (0.4 l_s), so the lines stay on top
    mesh = mesh.translate((0.0, 0.0, -0.5 * spacing), inplace=False)
    style = dict(color=OUT_OF_PLANE_COLOUR, lighting=False, show_scalar_bar=False)
    return mesh, style


def underlay_image(pipeline: Stages, k: int, opts: View) -> np.ndarray | None:
    """The picture (ny, nx) under the lines: crossed polarisers or LIC (None for none)."""
    if opts.underlay is None:
        return None
    if opts.underlay == "lic":
        return pipeline.memo(("lic", k), lambda: pipeline.lic(k))
    from .optics import Optics, pom_image

    optics = Optics(opts.thickness, opts.wavelength, polarizer=opts.polarizer,
                    analyzer=opts.polarizer + 90.0)  # fmt: skip
    Q, inside, axes, _ = pipeline.optical_stack(k)
    return pom_image(Q, inside, axes, optics, s_eq=pipeline.ds.attrs.get("S_eq"))


def _underlay(pipeline: Stages, k: int, opts: View, spacing: float) -> tuple[Any, dict]:
    """The underlay as a flat image under the tubes, grey, blank outside the mask."""
    img = underlay_image(pipeline, k, opts)
    if img is None:
        return None, {}
    pv = require("pyvista", extra="viz", purpose="Rendering")
    ctx = pipeline.ctx
    grid = pv.ImageData(
        dimensions=(ctx.nx, ctx.ny, 1), spacing=(ctx.dx, ctx.dy, 1.0),
        origin=(ctx.x[0], ctx.y[0], -0.6 * spacing),
    )  # fmt: skip
    if opts.underlay == "lic" and opts.underlay_color is not None:
        grid.point_data["underlay"] = _coloured(pipeline, k, img, opts.underlay_color)
        style = dict(scalars="underlay", rgb=True, show_scalar_bar=False, lighting=False)
    else:
        grid.point_data["underlay"] = np.asarray(img, float).ravel()  # x fastest: (ny, nx)
        style = dict(scalars="underlay", cmap="gray", clim=[0.0, 1.0], show_scalar_bar=False,
                     lighting=False, nan_opacity=0.0)  # fmt: skip
    return grid.extract_surface(algorithm="dataset_surface"), style


def _coloured(pipeline: Stages, k: int, texture: np.ndarray, by: str) -> np.ndarray:
    """RGB (N, 3) uint8: viridis of S or lambda1 with the LIC texture as brightness, white
    outside the domain."""
    from matplotlib import colormaps

    from ..field.context import snapshot
    from .optics import directors

    _, S = directors(snapshot(pipeline.ds, k))
    value = S if by == "S" else S / 1.5 + 1.0 / 3.0  # lambda1 of D = Q + I/3
    inside = np.isfinite(texture)
    lo, hi = np.percentile(value[inside], [1, 99]) if inside.any() else (0.0, 1.0)
    rgb = colormaps["viridis"](np.clip((value - lo) / max(hi - lo, 1e-12), 0, 1))[..., :3]
    rgb = rgb * (0.35 + 0.65 * np.nan_to_num(texture))[..., None]
    rgb[~inside] = 1.0
    return (255 * rgb).astype(np.uint8).reshape(-1, 3)


def _overlays(pipeline: Stages, frame: Frame, opts: View, spacing: float) -> dict[str, tuple]:
    """Defects, template, seeds and the domain outline (each None when hidden)."""
    d = frame.defects
    r_mark = 0.6 * pipeline.ctx.l_n
    out: dict[str, tuple[Any, dict]] = {
        k: (None, {}) for k in ("defects", "template", "seeds", "outline", "trails", "out_of_plane")
    }
    if opts.show_out_of_plane and opts.method != GLYPHS:
        out["out_of_plane"] = _out_of_plane(pipeline, frame.index, spacing)
    out["underlay"] = _underlay(pipeline, frame.index, opts, spacing)
    if opts.show_trails and pipeline.n_times > 1:
        out["trails"] = _trails(pipeline, frame.index)
    if opts.show_defects and len(d):
        style = dict(scalars="charge", cmap=["#3b4cc0", "#b40426"], clim=[-0.5, 0.5])
        out["defects"] = (defect_markers(d, radius=r_mark), {**style, "show_scalar_bar": False})
    if opts.show_template and frame.template is not None and frame.template.curves:
        out["template"] = (template_to_pyvista(frame.template), dict(color="orange", line_width=2))
    if opts.show_seeds and frame.seeds is not None and len(frame.seeds):
        out["seeds"] = (seed_markers(frame.seeds, radius=0.5 * r_mark), dict(color="red"))
    if opts.show_outline:
        out["outline"] = (outline_to_pyvista(pipeline.domain), dict(color="gray", line_width=1))
    return out


def scene_meshes(
    pipeline: Stages, k: int, opts: View, height: int | None = None
) -> tuple[dict[str, tuple], Frame]:
    """The meshes of a view of snapshot ``k`` of a 2-D field, and the frame they show;
    ``height``: the picture's height in pixels when its zoom is fixed (a figure)."""
    opts.refuse(VOLUME_ONLY, "2-D")
    frame = compute_frame(pipeline, k, opts)
    pixel = None if height is None else pixel_size(pipeline.ctx, height)
    return frame_meshes(pipeline, frame, opts, pixel), frame


def vector_items(pipeline: Stages, frame: Frame, opts: View) -> list[dict]:
    """The frame as vector shapes: ribbons, defect markers, template, seeds, outline."""
    from . import vector

    spacing = pipeline.placement(opts.placement()).spacing
    items = []
    L = frame.lines
    if opts.show_outline:
        items.append(vector.curves(pipeline.domain.boundary_curves(), "gray", 0.6))
    if opts.show_lines and L is not None and len(L):
        scale = opts.tube_scale * tube_scale(L, spacing)
        values = scalars_of(L.eigenvalues, opts.color_by)
        items.append(vector.ribbons(L, scale, values, _LABELS[opts.color_by]))
    if opts.show_template and frame.template is not None:
        paths = [(c.points, c.closed) for c in frame.template.curves]
        items.append(vector.curves(paths, "orange", 1.0))
    d = frame.defects
    if opts.show_defects and len(d):
        items.append(vector.markers(d.positions, d.charges, 0.6 * pipeline.ctx.l_n, d.confidence))
    if opts.show_seeds and frame.seeds is not None and len(frame.seeds):
        s = frame.seeds.points
        items.append({"kind": "markers", "xy": s, "sign": np.zeros(len(s)),
                      "radius": 0.3 * pipeline.ctx.l_n})  # fmt: skip
    return items


_HALF_VIEW = 0.52  # half the view's height, in units of the field's larger side


def set_camera(plotter: Any, ctx: Any) -> None:
    """Look down on the field's rectangle (parallel projection, a small margin)."""
    plotter.view_xy()
    plotter.enable_parallel_projection()
    x0, x1, y0, y1 = ctx.bounds
    plotter.reset_camera()
    plotter.camera.focal_point = (0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0)
    plotter.camera.position = (0.5 * (x0 + x1), 0.5 * (y0 + y1), 10.0 * max(x1 - x0, y1 - y0))
    plotter.camera.parallel_scale = _HALF_VIEW * max(x1 - x0, y1 - y0)
    plotter.reset_camera_clipping_range()


def pixel_size(ctx: Any, height_px: int) -> float:
    """The world size of one pixel in a figure ``height_px`` high framed by set_camera."""
    x0, x1, y0, y1 = ctx.bounds
    return 2.0 * _HALF_VIEW * max(x1 - x0, y1 - y0) / height_px
