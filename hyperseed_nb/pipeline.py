"""The cached pipeline behind the static figures and the explorer.

One validated field; per time step the expensive, parameter-free stages
(interpolation arrays, defects, templates per circle radius) are cached, the
cheap ones (seeds, lines, meshes) are recomputed on demand. Pure numpy results;
meshes need pyvista.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import xarray as xr

from ._validation import check_choice, check_positive
from .defects import Defects, find_defects
from .domain import Domain
from .eigen import eigh3
from .field import check_time_dims, domain_mask, grid_of, is_periodic, validate_field
from .interpolate import TensorInterpolator
from .seeding import Seeds, seeds_for
from .template import Template, build_template
from .tracing import Hyperstreamlines, TraceField, core_stops, trace_arrays

METHODS = ("topological", "uniform", "boundary", "random", "evenly", "glyphs")
COLOR_BY = ("lambda1", "S", "c_l", "c_p", "biaxiality")


@dataclass(frozen=True)
class ViewOptions:
    """What to show. Lengths in units of x; ``spacing`` None means 2 l_n."""

    method: str = "topological"
    spacing: float | None = None
    vertex_radius: float | None = None
    edge_ratio: float = 2.0
    tube_scale: float = 1.0
    color_by: str = "lambda1"
    show_defects: bool = True
    show_template: bool = False
    show_seeds: bool = False
    show_outline: bool = True
    glyph_overlay: bool = False
    sides: int = 12
    rng: int = 0

    def checked(self) -> ViewOptions:
        check_choice(self.method, METHODS, name="method")
        check_choice(self.color_by, COLOR_BY, name="color_by")
        check_positive(self.edge_ratio, name="edge_ratio")
        check_positive(self.tube_scale, name="tube_scale")
        check_positive(self.spacing, name="spacing", allow_none=True)
        check_positive(self.vertex_radius, name="vertex_radius", allow_none=True)
        return self


def _colour_range(values: np.ndarray) -> list[float]:
    """The colour limits of a scalar array, widened around a constant one (a
    uniform field would otherwise map every value to the bottom colour)."""
    lo, hi = float(np.min(values)), float(np.max(values))
    pad = 1e-3 * max(abs(lo), abs(hi), 1.0)
    return [lo - pad, hi + pad] if hi - lo < pad else [lo, hi]


def _bar_args(title: str, values: np.ndarray) -> dict:
    """Scalar-bar options: three labels, two when the values (nearly) do not vary."""
    lo, hi = _colour_range(values)
    narrow = hi - lo < 1e-2 * max(abs(lo), abs(hi), 1e-12)
    # three labels stay legible down to small figures (the demo's 250 px panels)
    return dict(title=title, n_labels=2 if narrow else 3, fmt="%.4g" if narrow else "%.3g")


def scalars_of(lam_d: np.ndarray, name: str) -> np.ndarray:
    """Per-point colour values from eigenvalues of D (decreasing)."""
    l1, l2, l3 = lam_d[:, 0], lam_d[:, 1], lam_d[:, 2]
    if name == "lambda1":
        return l1
    if name == "S":
        return 1.5 * (l1 - 1.0 / 3.0)
    if name == "c_l":
        return l1 - l2
    if name == "c_p":
        return 2.0 * (l2 - l3)
    q = lam_d - 1.0 / 3.0  # eigenvalues of Q
    q2 = np.sum(q**2, axis=1)
    q3 = np.sum(q**3, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        b = np.where(q2 > 1e-300, 1.0 - 6.0 * q3**2 / np.maximum(q2, 1e-300) ** 3, 0.0)
    return np.clip(b, 0.0, 1.0)


@dataclass
class Frame:
    """Everything computed for one time step and one set of options."""

    defects: Defects
    template: Template | None
    seeds: Seeds | None
    lines: Hyperstreamlines | None
    glyph_points: np.ndarray | None
    index: int = 0
    timings: dict = field(default_factory=dict)


class Pipeline:
    """Cached stages of one field (validated once)."""

    def __init__(self, ds: xr.Dataset) -> None:
        ds = validate_field(ds)
        Q = ds["Q"]
        lead = Q.dims[:-4]
        check_time_dims(Q, "The explorer and the figures")
        self.ds = ds
        self.grid = grid_of(ds)
        self.mask = domain_mask(ds) if "mask" in ds.variables else None
        self.domain = Domain.from_dataset(ds)
        self.periodic = is_periodic(ds)
        self.l_n = float(ds.attrs["l_n"]) if "l_n" in ds.attrs else None
        self._arrays = [np.asarray(Q.values)] if not lead else list(np.asarray(Q.values))
        self.times = [None] if not lead else [float(t) for t in ds["t"].values]
        self._field: dict[int, TraceField] = {}
        self._interp: dict[int, TensorInterpolator] = {}
        self._defects: dict[int, Defects] = {}
        self._template: dict[tuple, Template] = {}

    @property
    def n_times(self) -> int:
        return len(self._arrays)

    def default_spacing(self) -> float:
        """2 l_n (the paper's choice), or 1/50 of the larger side without l_n."""
        if self.l_n is not None:
            return 2.0 * self.l_n
        x0, x1, y0, y1 = self.grid.bounds
        return max(x1 - x0, y1 - y0) / 50.0

    def trace_field(self, k: int) -> TraceField:
        if k not in self._field:
            self._field[k] = TraceField(self._arrays[k], self.grid.x, self.grid.y, self.mask)
        return self._field[k]

    def interp(self, k: int) -> TensorInterpolator:
        if k not in self._interp:
            self._interp[k] = TensorInterpolator(
                self._arrays[k], self.grid.x, self.grid.y, self.mask
            )
        return self._interp[k]

    def defects(self, k: int) -> Defects:
        if k not in self._defects:
            self._defects[k] = find_defects(
                self._arrays[k],
                self.grid.x,
                self.grid.y,
                mask=self.mask,
                periodic=self.periodic,
                time=self.times[k],
            )
        return self._defects[k]

    def template(self, k: int, vertex_radius: float) -> Template:
        key = (k, float(vertex_radius))
        if key not in self._template:
            self._template[key] = build_template(
                self.defects(k), self.domain, vertex_radius=vertex_radius
            )
        return self._template[key]

    def _cores(self, d: Defects):
        return core_stops(d, self.l_n or 2 * self.grid.h)

    def resolve(self, opts: ViewOptions) -> ViewOptions:
        """Fill the defaults (spacing, circle radius) of the options."""
        opts = opts.checked()
        sp = opts.spacing or self.default_spacing()
        vr = opts.vertex_radius or (2.5 * self.l_n if self.l_n else 1.25 * sp)
        return replace(opts, spacing=sp, vertex_radius=vr)

    def frame(self, k: int, opts: ViewOptions) -> Frame:
        """Compute (or fetch) the stages for time index k."""
        if not 0 <= k < self.n_times:
            raise IndexError(f"time index {k} out of range 0..{self.n_times - 1}")
        opts = self.resolve(opts)
        t = {}
        t0 = _time.perf_counter()
        d = self.defects(k)
        tpl = self.template(k, opts.vertex_radius)
        t["defects+template"] = _time.perf_counter() - t0
        f = self.trace_field(k)
        seeds = lines = glyph_pts = None
        t0 = _time.perf_counter()
        if opts.method == "glyphs":
            from .seeding import _random_points

            x0, x1, y0, y1 = self.grid.bounds
            area = (x1 - x0) * (y1 - y0) * (np.mean(self.mask) if self.mask is not None else 1)
            count = int(np.clip(area / (1.5 * opts.spacing) ** 2, 4, 20000))
            glyph_pts = _random_points(self.domain, count, opts.rng)
            t["seeds"] = _time.perf_counter() - t0
        elif opts.method == "evenly":
            from .evenly import evenly_spaced

            t["seeds"] = 0.0
            t0 = _time.perf_counter()
            lines = evenly_spaced(f, opts.spacing, cores=self._cores(d), time=self.times[k])
            t["lines"] = _time.perf_counter() - t0
        else:
            seeds = seeds_for(
                self._arrays[k],
                self.domain,
                opts.spacing,
                method=opts.method,
                template=tpl,
                edge_ratio=opts.edge_ratio,
                rng=opts.rng,
                interp=self.interp(k),
                time=self.times[k],
            )
            t["seeds"] = _time.perf_counter() - t0
            t0 = _time.perf_counter()
            lines = trace_arrays(
                f,
                seeds.points,
                seeds.start_vector,
                seeds.direction,
                cores=self._cores(d),
                time=self.times[k],
            )
            t["lines"] = _time.perf_counter() - t0
        return Frame(d, tpl, seeds, lines, glyph_pts, k, t)

    def meshes(self, frame: Frame, opts: ViewOptions) -> dict[str, tuple[Any, dict]]:
        """pyvista meshes of a frame: name -> (mesh or None, add_mesh keyword arguments)."""
        import pyvista as pv

        from .geometry import box_glyphs, defect_markers, elliptic_tubes, seed_markers, tube_scale

        opts = self.resolve(opts)
        out: dict[str, tuple[Any, dict]] = {}
        t0 = _time.perf_counter()
        cmap = "viridis"
        label = {
            "lambda1": "major eigenvalue of D",
            "S": "S",
            "c_l": "c_l",
            "c_p": "c_p",
            "biaxiality": "biaxiality",
        }[opts.color_by]
        L = frame.lines
        if L is not None and len(L):
            scale = opts.tube_scale * tube_scale(L, opts.spacing)
            # rings are placed adaptively (dense at bends and cores, sparse where straight)
            tubes = elliptic_tubes(
                L, scale=scale, sides=opts.sides, scalars=scalars_of(L.eigenvalues, opts.color_by)
            )
            tubes.point_data[label] = tubes.point_data.pop("scalars")
            out["tubes"] = (
                tubes,
                dict(
                    scalars=label,
                    cmap=cmap,
                    clim=_colour_range(tubes.point_data[label]),
                    smooth_shading=True,
                    scalar_bar_args=_bar_args(label, tubes.point_data[label]),
                ),
            )
        else:
            out["tubes"] = (None, {})
        k_glyph = frame.glyph_points
        if k_glyph is None and opts.glyph_overlay:
            from .seeding import _lattice

            k_glyph = _lattice(self.domain, 2 * opts.spacing)
        if k_glyph is not None and len(k_glyph):
            Qp = self.trace_field(frame.index).tensor(k_glyph)
            lam_d = eigh3(Qp)[0] + 1.0 / 3.0
            g = box_glyphs(
                k_glyph, Qp, scale=0.4 * opts.spacing * opts.tube_scale / float(lam_d[:, 0].max())
            )
            vals = np.repeat(scalars_of(lam_d, opts.color_by), 24)  # 24 vertices per box
            g.point_data[label] = vals
            out["glyphs"] = (
                g,
                dict(
                    scalars=label,
                    cmap=cmap,
                    clim=_colour_range(vals),
                    show_scalar_bar=L is None,
                    scalar_bar_args=_bar_args(label, vals),
                ),
            )
        else:
            out["glyphs"] = (None, {})
        d = frame.defects
        r_mark = 0.6 * (self.l_n or opts.spacing / 2)
        if opts.show_defects and len(d):
            mk = defect_markers(d, radius=r_mark)
            out["defects"] = (
                mk,
                dict(
                    scalars="charge",
                    cmap=["#3b4cc0", "#b40426"],
                    clim=[-0.5, 0.5],
                    show_scalar_bar=False,
                ),
            )
        else:
            out["defects"] = (None, {})
        if opts.show_template and frame.template is not None and frame.template.curves:
            out["template"] = (frame.template.to_pyvista(), dict(color="orange", line_width=2))
        else:
            out["template"] = (None, {})
        if opts.show_seeds and frame.seeds is not None and len(frame.seeds):
            out["seeds"] = (seed_markers(frame.seeds, radius=0.5 * r_mark), dict(color="red"))
        else:
            out["seeds"] = (None, {})
        if opts.show_outline:
            pts, lines, off = [], [], 0
            for p, closed in self.domain.boundary_curves():
                p = np.vstack([p, p[:1]]) if closed else p
                pts.append(np.column_stack([p, np.zeros(len(p))]))
                lines.append(np.concatenate([[len(p)], off + np.arange(len(p))]))
                off += len(p)
            out["outline"] = (
                pv.PolyData(np.vstack(pts), lines=np.concatenate(lines)),
                dict(color="gray", line_width=1),
            )
        else:
            out["outline"] = (None, {})
        frame.timings["meshes"] = _time.perf_counter() - t0
        return out
