"""The scene of a 3-D field: disclination lines as tubes coloured by beta, the placed
hyperstreamlines, an S isosurface, and slice planes carrying their own 2-D scenes."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import require
from ..field.eigen import eigh3
from ..field.slicing import _FRAMES
from .convert import disclinations_to_pyvista, paths_to_pyvista
from .planar import compute_frame, frame_meshes, scalars_of, tidy_scalar_bars, tracks_of
from .view import GLYPHS, PLANE_ONLY, View

Stages = Any  # hyperseed_nb.pipeline.VolumeStages (read, never imported)

BETA_CMAP = "coolwarm"
"""beta 0 (a +1/2-profile wedge) blue, 90 (twist) white, 180 (a -1/2 wedge) red."""


def planes(view: View, ctx: Any) -> dict[str, float]:
    """The slice planes of a view, defaulting to the box's three back walls."""
    if view.slices is not None:
        return {k: float(v) for k, v in view.slices.items()}
    return {a: float(v[0]) for a, v in (("x", ctx.x), ("y", ctx.y), ("z", ctx.z))}


def _to_3d(mesh: Any, axis: str, value: float) -> Any:
    """Move a mesh drawn in a plane's own 2-D frame (at z = 0) into the 3-D box."""
    _, _, R = _FRAMES[axis]
    out = mesh.copy()
    p = np.asarray(out.points)
    q = p @ R  # rows of R are the plane's axes: old = R^T new
    q[:, "xyz".index(axis)] += value
    out.points = q
    return out


def plane_meshes(pipeline: Stages, k: int, axis: str, value: float, opts: View) -> dict:
    """Meshes of one slice plane of snapshot ``k``: the plane and its 2-D lines or glyphs,
    moved into the box; name -> (mesh, add_mesh options). The planes' 2-D stages are kept
    by the field (:meth:`~hyperseed_nb.pipeline.VolumeStages.plane_stages`)."""
    pv = require("pyvista", extra="viz", purpose="3-D scenes")
    sub = pipeline.plane_stages(k, axis, value)
    ctx = pipeline.ctx
    coords = {"x": ctx.x, "y": ctx.y, "z": ctx.z}
    a, b, _ = _FRAMES[axis]
    x, y = coords[a], coords[b]
    actual = float(coords[axis][np.argmin(np.abs(coords[axis] - float(value)))])
    patch = pv.Plane(
        center=(0.5 * (x[0] + x[-1]), 0.5 * (y[0] + y[-1]), 0.0),
        i_size=x[-1] - x[0],
        j_size=y[-1] - y[0],
    )
    out = {f"plane_{axis}": (_to_3d(patch, axis, actual), {"color": "lightgrey", "opacity": 0.25})}
    if opts.slice_content == "none" or sub is None:  # (a plane outside the mask: no lines)
        return out
    view = View(
        method=GLYPHS if opts.slice_content == "glyphs" else opts.placement().method,
        spacing=opts.spacing,
        fill=opts.fill,
        show_defects=False,
        show_outline=False,
        show_out_of_plane=False,
        tube_scale=0.5 * opts.tube_scale,
        underlay=opts.underlay,
        thickness=opts.thickness,
        wavelength=opts.wavelength,
        polarizer=opts.polarizer,
    )
    frame = compute_frame(sub, 0, view)
    for name, (mesh, kw) in frame_meshes(sub, frame, view).items():
        if mesh is None or mesh.n_points == 0 or name not in ("tubes", "glyphs", "underlay"):
            continue
        # one muted colour: the planes give context, the lines' beta colours stand out
        style = kw if name == "underlay" else {"color": "slategray"}
        out[f"{name}_{axis}"] = (_to_3d(mesh, axis, actual), style)
    return out


def slice_meshes(pipeline: Stages, k: int, opts: View) -> dict[str, tuple]:
    """Meshes of every slice plane of snapshot ``k``: name -> (mesh, add_mesh options)."""
    out: dict[str, tuple] = {}
    # what a plane's meshes depend on (moving another plane, or the 3-D lines, does not
    # change them)
    view = _fields(opts, "slice_content", "method", "spacing", "fill", "tube_scale",
                   "vertex_radius", "edge_ratio", "rng", "underlay", "thickness",
                   "wavelength", "polarizer")  # fmt: skip
    for axis, value in planes(opts, pipeline.ctx).items():
        key = ("plane meshes", k, axis, value, view)
        make = lambda a=axis, v=value: plane_meshes(pipeline, k, a, v, opts)  # noqa: E731
        out.update(pipeline.recent(key, make))
    return out


def line_meshes(pipeline: Stages, k: int, opts: View) -> dict[str, tuple]:
    """The disclination lines as tubes coloured by beta, the outline and the isosurface."""
    pv = require("pyvista", extra="viz", purpose="3-D scenes")
    ctx = pipeline.ctx
    out: dict[str, tuple] = {}
    lines = pipeline.defects(k)
    if opts.show_defects and len(lines):
        poly = disclinations_to_pyvista(lines)
        r = opts.tube_radius or max(
            0.6 * ctx.l_n, 0.006 * max(ctx.x[-1] - ctx.x[0], ctx.z[-1] - ctx.z[0])
        )
        tubes = poly.tube(radius=r, n_sides=12)
        out["disclinations"] = (
            tubes,
            {
                "scalars": "beta",
                "cmap": BETA_CMAP,
                "clim": [0.0, 180.0],
                # (labels below the bar, then the title: see tidy_scalar_bars)
                "scalar_bar_args": {
                    "title": "beta (deg)",
                    "n_labels": 3,
                    "fmt": "%.0f",
                    # bottom left; the lines' bar is bottom right, the box above both
                    "position_x": 0.04,
                    "position_y": 0.01,
                    "width": 0.42,
                    "height": 0.1,
                },
            },
        )
    if opts.show_trails and pipeline.n_times > 1:
        trails = _line_trails(pipeline, k)
        if trails is not None:
            out["trails"] = (trails, {"color": "black", "line_width": 3})
    bounds = (ctx.x[0], ctx.x[-1], ctx.y[0], ctx.y[-1], ctx.z[0], ctx.z[-1])
    if opts.show_outline:
        out["outline"] = (pv.Box(bounds=bounds).outline(), {"color": "black"})
        surface = pipeline.memo("object surface", lambda: _mask_surface(pv, ctx))
        if surface is not None:  # the outline of the domain: colloids, walls, inclusions
            out["objects"] = (surface, {"color": "#9aa0a6", "smooth_shading": True})
    if opts.isosurface is not None:
        S = pipeline.memo(("S", pipeline.index_of(k)), lambda: _order(pipeline, k))
        grid = pv.ImageData(
            dimensions=(ctx.nx, ctx.ny, ctx.nz),
            spacing=(ctx.dx, ctx.dy, ctx.dz),
            origin=(ctx.x[0], ctx.y[0], ctx.z[0]),
        )
        grid.point_data["S"] = S.ravel()  # (z, y, x) in C order: x fastest, as VTK wants
        iso = grid.contour([float(opts.isosurface)], scalars="S")
        if iso.n_points:
            out["isosurface"] = (iso, {"color": "gold", "opacity": 0.35, "smooth_shading": True})
    return out


def _mask_surface(pv: Any, ctx: Any):
    """The surface between the domain and what the mask leaves out (a colloid's sites,
    walls): the isosurface 1/2 of the mask; None without a mask or when it is empty."""
    if ctx.mask is None or ctx.mask.all():
        return None
    grid = pv.ImageData(
        dimensions=(ctx.nx, ctx.ny, ctx.nz),
        spacing=(ctx.dx, ctx.dy, ctx.dz),
        origin=(ctx.x[0], ctx.y[0], ctx.z[0]),
    )
    grid.point_data["inside"] = ctx.mask.astype(np.float32).ravel()  # x fastest, as VTK
    surface = grid.contour([0.5], scalars="inside")
    return surface if surface.n_points else None


def _order(pipeline: Stages, k: int) -> np.ndarray:
    """S of the leading eigenvalue at every node (the bulk value outside the domain, so
    the isosurface closes around the field rather than along its walls)."""
    S = 1.5 * eigh3(pipeline.finite_q(k))[0][..., 0]  # (D = Q + I/3 has Q's eigenvectors)
    return np.where(pipeline.ctx.inside, S, np.max(S))


def _line_trails(pipeline: Stages, k: int):
    """Polylines of the lines' centroid trajectories up to snapshot k (broken where a
    periodic box wraps), or None."""
    tracks = tracks_of(pipeline)
    c = pipeline.ctx
    half = 0.5 * min(c.x[-1] - c.x[0], c.y[-1] - c.y[0], c.z[-1] - c.z[0])
    return paths_to_pyvista([p for _, p in tracks.paths(tracks.times[k], half)])


# sides of the 3-D hyperstreamline tubes: a volume holds thousands of thin ones, and at
# 8 sides a 128^3 quench's view at 2.5 l_n renders in 0.34-0.36 s instead of 0.44-0.45 s
# (0.95 M vertices instead of 1.43 M), with no difference to see even zoomed 2.5x
STREAM_SIDES = 8
# the widest 3-D tube is 0.8 x this x l_s across: thin, so the lines inside stay visible
STREAM_WIDTH = 0.5


def stream_meshes(pipeline: Stages, k: int, opts: View) -> dict[str, tuple]:
    """The 3-D hyperstreamlines of the region as elliptic tubes (empty when off)."""
    if not opts.show_lines:
        return {}
    from .geometry import elliptic_tubes

    p = pipeline.placement(opts.placement())
    lines = pipeline.lines(k, p)
    if not len(lines):
        return {}
    tubes = elliptic_tubes(
        lines, spacing=STREAM_WIDTH * opts.tube_scale * p.spacing,
        scalars=scalars_of(lines.eigenvalues, opts.color_by), sides=STREAM_SIDES,
    )  # fmt: skip
    tubes.point_data[opts.color_by] = tubes.point_data.pop("scalars")
    return {
        "streamtubes": (
            tubes,
            {
                "scalars": opts.color_by,
                "cmap": "viridis",
                "smooth_shading": True,
                "scalar_bar_args": {
                    "title": opts.color_by,
                    "n_labels": 3,
                    "fmt": "%.3g",
                    "position_x": 0.54,
                    "position_y": 0.01,
                    "width": 0.42,
                    "height": 0.1,
                },
            },
        )
    }


def _fields(opts: View, *names: str) -> str:
    """A cache key of some view options (their values' reprs: a region may be a list)."""
    return repr([getattr(opts, n) for n in names])


def scene_meshes(pipeline: Stages, k: int, opts: View) -> tuple[dict[str, tuple], Any]:
    """Every mesh of a 3-D scene of snapshot ``k``, and the frame of its lines (None when
    they are hidden)."""
    opts.refuse(PLANE_ONLY, "3-D")
    lines = _fields(opts, "show_defects", "show_outline", "isosurface", "tube_radius",
                    "show_trails")  # fmt: skip
    streams = _fields(opts, "show_lines", "region", "near", "spacing", "fill", "tube_scale",
                      "color_by", "vertex_radius", "edge_ratio", "rng")  # fmt: skip
    meshes = {
        **pipeline.recent(("line meshes", k, lines), lambda: line_meshes(pipeline, k, opts), 8),
        **pipeline.recent(
            ("stream meshes", k, streams), lambda: stream_meshes(pipeline, k, opts), 8
        ),
        **slice_meshes(pipeline, k, opts),
    }
    frame = pipeline.frame(k, pipeline.placement(opts.placement()))
    return meshes, frame


SCENE_ACTORS = (
    "underlay_",
    "objects",
    "trails",
    "plane_",
    "tubes_",
    "glyphs_",
    "disclinations",
    "isosurface",
    "outline",
    "streamtubes",
)


def show_meshes(
    plotter: Any, meshes: dict[str, tuple], shown: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Replace the plotter's scene actors by ``meshes`` (name -> (mesh, options)).

    ``shown`` (name -> mesh, as returned before) skips meshes already on screen.
    """
    shown = shown or {}
    stale = [n for n in list(plotter.renderer.actors) if n not in meshes]
    for name in stale:
        if name.startswith(SCENE_ACTORS):
            plotter.renderer.remove_actor(name, reset_camera=False, render=False)
    for name, (mesh, kw) in meshes.items():
        if shown.get(name) is not mesh:
            plotter.add_mesh(mesh, name=name, render=False, **kw)
    tidy_scalar_bars(plotter)
    return {n: m for n, (m, _) in meshes.items()}


def set_camera(plotter: Any, ctx: Any) -> None:
    """An oblique view of the whole box, raised to clear the colour bars along the
    bottom (a bar's title over the box hides lines)."""
    plotter.view_isometric()
    plotter.reset_camera()
    cam = plotter.camera
    fp, pos, up = (np.asarray(v, float) for v in (cam.focal_point, cam.position, cam.up))
    half = np.linalg.norm(pos - fp) * np.tan(np.radians(cam.view_angle) / 2)
    shift = 0.12 * half * up / np.linalg.norm(up)  # the box moves up by 6 % of the view
    cam.focal_point, cam.position = tuple(fp - shift), tuple(pos - shift)
    cam.zoom(1.0)
