"""3-D scenes: disclination lines as tubes coloured by beta, an S isosurface, and slice
planes carrying the 2-D pipeline's hyperstreamlines (or glyphs) of each plane."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from .._validation import check_positive, require
from ..errors import ParameterError
from ..field.eigen import eigh3
from ..field.slicing import _FRAMES, plane
from ..pipeline import Pipeline
from ..seeding import SeedSettings
from ..seeding.region3d import Region
from .convert import disclinations_to_pyvista, paths_to_pyvista
from .scene import ViewOptions, compute_frame, frame_meshes, tidy_scalar_bars, tracks_of

BETA_CMAP = "coolwarm"
"""beta 0 (a +1/2-profile wedge) blue, 90 (twist) white, 180 (a -1/2 wedge) red."""
SLICE_CONTENT = ("lines", "glyphs", "none")
STREAM_COLOURS = ("lambda1", "lambda2", "lambda3")


@dataclass(frozen=True)
class View3D:
    """What a 3-D scene shows.

    Attributes
    ----------
    slices : dict
        Slice planes by axis, e.g. ``{"z": 0.5}`` (a coordinate); an empty dict
        shows none. Default: the three back walls of the box (lowest x, y and z),
        which do not hide the lines.
    slice_content : {"lines", "glyphs", "none"}
        What each plane carries: the 2-D pipeline's hyperstreamlines (default
        placement), tensor glyphs of the in-plane field, or only the plane.
    method, spacing, fill
        The 2-D placement on each plane (see :class:`ViewOptions`).
    isosurface : float or None
        Draw the surface S = this value (translucent), e.g. 0.3; None for none.
    tube_radius : float or None
        Radius of the line tubes (default 0.6 l_n).
    show_lines, show_outline : bool
        Draw the disclination lines, the box.
    hyperstreamlines : bool
        Draw the 3-D hyperstreamlines placed from the lines' template in ``region``
        (elliptic tubes coloured by ``color_by``).
    region : str or tuple
        Where they go (:class:`~hyperseed_nb.seeding.region3d.Region`): "near-lines"
        (default, within ``near`` of the lines, 6 l_n), a slab, a box, "all".
    near : float or None
        The near-lines distance.
    color_by : {"lambda1", "lambda2", "lambda3"}
        Colour of the hyperstreamline tubes.
    tube_scale : float
        Size of the hyperstreamline tubes: the widest is ``0.8 tube_scale l_s`` across
        (default 0.5: thin, so the lines inside stay visible).
    show_trails : bool
        Draw the paths of the lines' centroids up to the shown snapshot (a time series).
    """

    slices: dict | None = None
    slice_content: str = "lines"
    method: str = "topological"
    spacing: float | None = None
    fill: bool | None = None
    isosurface: float | None = None
    tube_radius: float | None = None
    show_lines: bool = True
    show_outline: bool = True
    hyperstreamlines: bool = True
    region: Any = "near-lines"
    near: float | None = None
    color_by: str = "lambda1"
    tube_scale: float = 0.5
    show_trails: bool = False

    @classmethod
    def of(cls, **options: Any) -> View3D:
        known = {f.name for f in fields(cls)}
        bad = sorted(set(options) - known)
        if bad:
            raise TypeError(
                f"3-D views got unexpected option(s) {bad}; valid: {', '.join(sorted(known))}."
            )
        return cls(**options).checked()

    def checked(self) -> View3D:
        if self.slice_content not in SLICE_CONTENT:
            raise ParameterError(
                f"slice_content must be one of {SLICE_CONTENT}; got {self.slice_content!r}."
            )
        if self.slices is not None:
            if not isinstance(self.slices, dict) or set(self.slices) - {"x", "y", "z"}:
                raise ParameterError(
                    "slices is a dict of axis -> coordinate, e.g. {'z': 0.5}; got "
                    f"{self.slices!r}."
                )
        if self.isosurface is not None:
            check_positive(self.isosurface, name="isosurface")
        if self.tube_radius is not None:
            check_positive(self.tube_radius, name="tube_radius")
        check_positive(self.tube_scale, name="tube_scale")
        if self.color_by not in STREAM_COLOURS:
            raise ParameterError(
                f"color_by must be one of {STREAM_COLOURS} in 3-D; got {self.color_by!r}."
            )
        region = Region.of(self.region, distance=self.near)
        if region.kind == "planes":
            raise ParameterError(
                "in a 3-D scene the planes are the slices (slices={...}); choose region "
                "'near-lines', a slab, a box or 'all' for the 3-D lines."
            )
        return self

    @property
    def region_spec(self) -> Region:
        return Region.of(self.region, distance=self.near)

    def planes(self, pipeline: Pipeline) -> dict[str, float]:
        """The slice planes, defaulting to the box's three back walls."""
        if self.slices is not None:
            return {k: float(v) for k, v in self.slices.items()}
        c = pipeline.ctx
        return {a: float(v[0]) for a, v in (("x", c.x), ("y", c.y), ("z", c.z))}


def _to_3d(mesh: Any, axis: str, value: float) -> Any:
    """Move a mesh drawn in a plane's own 2-D frame (at z = 0) into the 3-D box."""
    _, _, R = _FRAMES[axis]
    out = mesh.copy()
    p = np.asarray(out.points)
    q = p @ R  # rows of R are the plane's axes: old = R^T new
    q[:, "xyz".index(axis)] += value
    out.points = q
    return out


def plane_meshes(
    pipeline: Pipeline, k: int, axis: str, value: float, opts: View3D, pipes: dict | None = None
) -> dict:
    """Meshes of one slice plane of snapshot ``k``: the plane and its 2-D lines or glyphs,
    moved into the box; name -> (mesh, add_mesh options). ``pipes`` caches the planes'
    2-D pipelines (their defects and templates) by (snapshot, axis, position)."""
    pv = require("pyvista", extra="viz", purpose="3-D scenes")
    pipes = {} if pipes is None else pipes
    key = (k, axis, value)
    if key not in pipes:
        snap = pipeline.ds.isel(t=k) if pipeline.ctx.has_time else pipeline.ds
        pipes[key] = Pipeline(plane(snap, **{axis: value}), what="a slice plane")
    sub = pipes[key]
    cut = sub.ds
    actual = float(cut.attrs["plane"].split("=")[1])
    x, y = cut.x.values, cut.y.values
    patch = pv.Plane(
        center=(0.5 * (x[0] + x[-1]), 0.5 * (y[0] + y[-1]), 0.0),
        i_size=x[-1] - x[0],
        j_size=y[-1] - y[0],
    )
    out = {f"plane_{axis}": (_to_3d(patch, axis, actual), {"color": "lightgrey", "opacity": 0.25})}
    if opts.slice_content == "none":
        return out
    view = ViewOptions.of(
        method="glyphs" if opts.slice_content == "glyphs" else opts.method,
        spacing=opts.spacing,
        fill=opts.fill,
        show_defects=False,
        show_outline=False,
        show_out_of_plane=False,
        tube_scale=0.5,
    )
    frame = compute_frame(sub, 0, view)
    for name, (mesh, _) in frame_meshes(sub, frame, view).items():
        if mesh is None or mesh.n_points == 0 or name not in ("tubes", "glyphs"):
            continue
        # one muted colour: the planes give context, the lines' beta colours stand out
        out[f"{name}_{axis}"] = (_to_3d(mesh, axis, actual), {"color": "slategray"})
    return out


def slice_meshes(pipeline: Pipeline, k: int, opts: View3D) -> dict[str, tuple]:
    """Meshes of every slice plane of snapshot ``k``: name -> (mesh, add_mesh options)."""
    out: dict[str, tuple] = {}
    for axis, value in opts.planes(pipeline).items():
        out.update(plane_meshes(pipeline, k, axis, value, opts))
    return out


def line_meshes(pipeline: Pipeline, k: int, opts: View3D) -> dict[str, tuple]:
    """The disclination lines as tubes coloured by beta, the outline and the isosurface."""
    pv = require("pyvista", extra="viz", purpose="3-D scenes")
    ctx = pipeline.ctx
    out: dict[str, tuple] = {}
    lines = pipeline.defects(k)
    if opts.show_lines and len(lines):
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
                    "position_x": 0.12,
                    "position_y": 0.01,
                    "width": 0.6,
                    "height": 0.13,
                },
            },
        )
    if opts.show_trails and pipeline.n_times > 1:
        trails = _trails3d(pipeline, k)
        if trails is not None:
            out["trails"] = (trails, {"color": "black", "line_width": 3})
    bounds = (ctx.x[0], ctx.x[-1], ctx.y[0], ctx.y[-1], ctx.z[0], ctx.z[-1])
    if opts.show_outline:
        out["outline"] = (pv.Box(bounds=bounds).outline(), {"color": "black"})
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


def _order(pipeline: Pipeline, k: int) -> np.ndarray:
    """S of the leading eigenvalue at every node (the bulk value outside the domain, so
    the isosurface closes around the field rather than along its walls)."""
    S = 1.5 * eigh3(pipeline.finite_q(k))[0][..., 0]  # (D = Q + I/3 has Q's eigenvectors)
    return np.where(pipeline.ctx.inside, S, np.max(S))


def _trails3d(pipeline: Pipeline, k: int):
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


def stream_meshes(pipeline: Pipeline, k: int, opts: View3D) -> dict[str, tuple]:
    """The 3-D hyperstreamlines of the region as elliptic tubes (empty when off)."""
    if not opts.hyperstreamlines:
        return {}
    from .geometry import elliptic_tubes

    s = SeedSettings(opts.spacing or pipeline.ctx.default_spacing)
    _, lines = pipeline.lines3d(
        k, s, opts.region_spec, fill=True if opts.fill is None else opts.fill
    )
    if not len(lines):
        return {}
    tubes = elliptic_tubes(
        lines, spacing=opts.tube_scale * s.spacing, scalars=opts.color_by, sides=STREAM_SIDES
    )
    return {
        "streamtubes": (
            tubes,
            {
                "scalars": opts.color_by,
                "cmap": "viridis",
                "smooth_shading": True,
                "scalar_bar_args": {
                    "title": opts.color_by,
                    "vertical": True,
                    "n_labels": 3,
                    "fmt": "%.3g",
                    "position_x": 0.86,
                    "position_y": 0.25,
                    "width": 0.1,
                    "height": 0.5,
                },
            },
        )
    }


def scene3d_meshes(pipeline: Pipeline, k: int, opts: View3D) -> dict[str, tuple]:
    """Every mesh of a 3-D scene of snapshot ``k``."""
    return {
        **line_meshes(pipeline, k, opts),
        **stream_meshes(pipeline, k, opts),
        **slice_meshes(pipeline, k, opts),
    }


SCENE_ACTORS = (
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


def add_scene3d(plotter: Any, pipeline: Pipeline, k: int, opts: View3D) -> dict[str, Any]:
    """Add (or replace) the named actors of a 3-D scene; returns name -> mesh shown."""
    return show_meshes(plotter, scene3d_meshes(pipeline, k, opts))


def set_camera3d(plotter: Any, pipeline: Pipeline) -> None:
    """An oblique view of the whole box."""
    plotter.view_isometric()
    plotter.reset_camera()
    plotter.camera.zoom(1.1)


def with_options(opts: View3D, **changes: Any) -> View3D:
    """A copy of ``opts`` with ``changes``, checked."""
    return replace(opts, **changes).checked()
