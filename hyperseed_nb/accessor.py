"""The ``ds.hyperseed`` accessor: validates the keywords and calls the field's stages.

It stores nothing (xarray makes a new accessor for every new object): the stages of an
unchanged field are kept by :func:`~hyperseed_nb.pipeline.stages_of`, by content.
"""

from __future__ import annotations

import copy
import warnings
from dataclasses import replace
from typing import Any

import numpy as np
import xarray as xr

from ._validation import check_window_size
from .errors import FieldError, HyperseedWarning, ParameterError
from .evaluate.track import track_defects
from .field.context import FieldContext
from .field.eigen import eigen as _eigen_of
from .field.eigen import westin as _westin_of
from .field.slicing import plane
from .field.validation import DEFAULT_TOL, validate_field
from .pipeline import Stages, stages_of
from .render.plots import PAPER_PANELS, comparison_figure, field_figure
from .render.view import View
from .seeding import Seeds
from .seeding.placement import Placement, check_keywords

_PLACING = ("vertex_radius", "edge_ratio", "rng", "include_boundary", "force", "region", "near")


def _seed_input(seeds: Any) -> Any:
    """Seeds as given: a list of (x, y) pairs or (x, y, z) triples is one array of points,
    not one entry per snapshot (those are lists of Seeds or of (N, 2) or (N, 3) arrays)."""
    if (
        isinstance(seeds, (list, tuple))
        and seeds
        and all(not isinstance(s, Seeds) and np.ndim(s) == 1 for s in seeds)
        and len({np.size(s) for s in seeds}) == 1
        and np.size(seeds[0]) in (2, 3)
    ):
        return np.asarray(seeds, dtype=float)
    if isinstance(seeds, tuple):
        return list(seeds)
    return seeds


def _split(options: dict) -> tuple[dict, dict]:
    """(placement keywords, detector keywords) of a call's options."""
    names = set(Placement.names())
    return {k: v for k, v in options.items() if k in names}, {
        k: v for k, v in options.items() if k not in names
    }


@xr.register_dataset_accessor("hyperseed")
class HyperseedAccessor:
    """The pipeline of a Q-tensor field Dataset, 2-D or 3-D, with or without ``t``.

    Every method gets the field's stages from :func:`~hyperseed_nb.pipeline.stages_of`
    (one implementation per dimension, chosen there) and returns their results, which
    carry the settings they were made with (``lines.settings.spacing``).
    """

    def __init__(self, ds: xr.Dataset) -> None:
        self._ds = ds

    def stages(self, **detect: Any) -> Stages:
        """The field's stages (kept while the field is unchanged); ``detect``: the
        detector's options (see :meth:`defects`)."""
        return stages_of(self._ds, detect=detect, what="ds.hyperseed")

    def _with(self, what: str, detect: dict, defects: Any = None) -> Stages:
        st = stages_of(self._ds, detect=detect, what=what, also=Placement.names())
        return st if defects is None else st.with_defects(defects)

    # -- field ---------------------------------------------------------------
    def validate(self, *, project: bool = False, tol: float = DEFAULT_TOL) -> xr.Dataset:
        """Validate the field; see :func:`hyperseed_nb.field.validate_field`."""
        return validate_field(self._ds, project=project, tol=tol)

    @property
    def context(self) -> FieldContext:
        """The field's grid, mask, periodicity and l_n, resolved once."""
        return self.stages().ctx

    @property
    def grid(self) -> FieldContext:
        """The same as :attr:`context` (x, y, dx, dy, h, bounds, ...)."""
        return self.context

    def eigen(self) -> xr.Dataset:
        """Eigenvalues (decreasing) and eigenvectors n, m, l of D = Q + I/3, S, biaxiality."""
        return _eigen_of(self.validate())

    def westin(self) -> xr.Dataset:
        """Westin metrics c_l, c_p, c_s of D."""
        return _westin_of(self.validate())

    # -- topology --------------------------------------------------------------
    def defects(self, **options: Any):
        """Detect defects: one :class:`~hyperseed_nb.topology.Defects` per snapshot, or
        for a 3-D field one :class:`~hyperseed_nb.topology.DisclinationLines`.

        2-D options: ``threshold`` (cores where c_l < threshold x its median, default
        0.5), ``loop_cells`` (distance of the winding loop, 2.5), ``min_strength`` (0),
        ``reach``. 3-D options: ``threshold`` (a line's points have c_l below threshold x
        the bulk, 0.8), ``min_loop`` (shortest loop kept, in cells, 6), ``smooth`` (7).
        """
        st = self._with("defects()", options)
        return st.each(lambda k: copy.deepcopy(st.defects(k)))  # the caller's own

    def track(self, *, max_distance: float | None = None, **options: Any):
        """Defects through time: :class:`~hyperseed_nb.evaluate.track.Tracks` (trajectories,
        events, the coarsening law) of a field with a ``t`` dim.

        ``max_distance``: the farthest a defect moves between snapshots (default the
        larger of 5 l_n and half the median distance between neighbouring defects).
        Other options go to the detector (as in :meth:`defects`).
        """
        st = self._with("track()", options)
        if not st.ctx.has_time or st.n_times < 2:
            raise FieldError(
                "track() links defects across snapshots; this field has none or one (no 't' "
                "dim of length >= 2). Give a time series, e.g. hs.datasets.many_defect_square()."
            )
        return track_defects(st.each(st.defects), st.ctx, max_distance)

    def slice(
        self, *, x: float | None = None, y: float | None = None, z: float | None = None
    ) -> xr.Dataset:
        """The 2-D field of one plane of a 3-D field (the nearest grid plane), for the
        whole 2-D pipeline; see :func:`hyperseed_nb.field.plane`."""
        return plane(self.validate(), x=x, y=y, z=z)

    def template(self, defects: Any = None, **options: Any):
        """The topological template: circles (rings in 3-D) of radius ``vertex_radius``
        (default 2.5 l_n) around the defects, the graph's edges (segments), and in 2-D the
        boundary without defects (``include_boundary``). Other options go to the
        detector."""
        placing, detect = _split(options)
        st = self._with("template()", detect, defects)
        p = Placement.of("template()", **placing)
        return st.each(lambda k: copy.deepcopy(st.template(k, p)))

    def seeds(self, spacing: float | None = None, *, method: str = "topological",
              defects: Any = None, **options: Any):  # fmt: skip
        """Seed points at target spacing ``spacing`` (l_s, default 2 l_n) by ``method``
        (:data:`~hyperseed_nb.seeding.METHODS`); options: vertex_radius, edge_ratio, rng,
        include_boundary, and the detector's options."""
        placing, detect = _split(options)
        st = self._with("seeds()", detect, defects)
        p = Placement.of("seeds()", spacing=spacing, method=method, **placing)
        return st.each(lambda k: st.seeds(k, p))

    # -- lines -------------------------------------------------------------------
    def hyperstreamlines(
        self,
        seeds: Any = None,
        *,
        spacing: float | None = None,
        method: str = "topological",
        fill: bool | None = None,
        stop_at_defects: bool = True,
        on_outside: str = "warn",
        defects: Any = None,
        **options: Any,
    ):
        """Orientation-aware hyperstreamlines, one result per snapshot.

        Parameters
        ----------
        seeds : Seeds, (N, 2) or (N, 3) array, or a list of them (one per snapshot)
            Trace independent lines from these (3-D fields take (x, y, z) points); or
            leave None and the lines are placed by ``method`` at ``spacing``.
        spacing : float, optional
            The spacing l_s of the placement (default 2 l_n).
        method : str
            A name of :data:`~hyperseed_nb.seeding.METHODS` ("topological", "uniform",
            "boundary", "random", "evenly"); 3-D fields place from their template.
        fill : bool, optional
            Fill the gaps at spacing l_s after the method's lines (kept l_s/2 apart).
            Default: True for "topological", False for the baselines; ``fill=False``
            with "topological" is the paper's method exactly.
        stop_at_defects : bool
            Lines stop in the defect cores.
        on_outside : {"warn", "raise"}
            Given seeds outside the domain: skipped with a warning naming them, or an error.
        defects : Defects or list, optional
            Use these instead of detecting them.
        **options
            Trace settings (step, max_length, max_steps, integrator, cl_stop, max_angle),
            placement settings (vertex_radius, edge_ratio, rng, include_boundary, force;
            in 3-D region and near) and the detector's options.

        Returns
        -------
        Hyperstreamlines or list
            Its ``settings`` hold the placement they were made with.
        """
        if on_outside not in ("warn", "raise"):
            raise ParameterError(f"on_outside must be 'warn' or 'raise'; got {on_outside!r}.")
        placing, detect = _split(options)
        st = self._with("hyperstreamlines()", detect, defects)
        p = Placement.of(
            "hyperstreamlines()", spacing=spacing, method=method, fill=fill,
            stop_at_defects=stop_at_defects, **placing,
        )  # fmt: skip
        if seeds is None:
            return st.each(lambda k: _placed(st, k, p))
        if fill:
            raise ParameterError(
                "fill=True places lines from the method's seeds (spacing=...); explicit seeds "
                "are traced as they are."
            )
        given = sorted(set(placing) & set(_PLACING))
        if given:
            raise TypeError(
                f"{given} only apply when the lines are placed (spacing=...); explicit seeds "
                "were given."
            )
        get = st.per_snapshot(_seed_input(seeds), "seeds")
        return st.each(lambda k: st.trace_seeds(k, get(k), p, on_outside=on_outside))

    def metrics(self, lines: Any = None, **options: Any) -> dict[str, float]:
        """Placement measures (coverage, clutter, ...) of ``lines`` at the spacing they were
        placed at (``lines.settings``), placing them first (with ``options``, as
        :meth:`hyperstreamlines`) when none are given. One snapshot only."""
        defects = options.pop("defects", None)
        placing, detect = _split(options)
        st = self._with("metrics()", detect, defects)
        if st.ctx.has_time:
            raise FieldError(
                f"metrics() measures one snapshot; this field has {st.n_times} (dim 't'). "
                "Select one: ds.isel(t=-1).hyperseed.metrics(...)."
            )
        if lines is None:
            lines = st.lines(0, Placement.of("metrics()", **placing))
        elif placing.get("spacing") is not None:  # measure at another spacing than placed
            p = lines.settings if isinstance(lines.settings, Placement) else Placement()
            lines = replace(lines, settings=replace(p, spacing=float(placing["spacing"])))
        return st.metrics(0, lines)

    # -- pictures ----------------------------------------------------------------
    def plot(self, method: str | None = None, spacing: float | None = None, *, time: int = -1,
             window_size=(800, 800), background: str = "white", filename: Any = None,
             **view: Any):  # fmt: skip
        """A :class:`~hyperseed_nb.render.Figure` of one snapshot (a notebook cell shows
        it; ``.save("fig.png" | ".svg" | ".pdf" | ".html")``). ``view``: fields of
        :class:`~hyperseed_nb.render.View` (method, spacing, color_by, show_template,
        slices, isosurface, ...)."""
        view.update({k: v for k, v in (("method", method), ("spacing", spacing)) if v is not None})
        window_size = check_window_size(window_size)
        st = self.stages()
        fig = field_figure(st, st.index_of(time), View.of(**view), window_size=window_size,
                           background=background)  # fmt: skip
        if filename is not None:
            fig.save(filename)
        return fig

    def plot_comparison(self, methods: Any = PAPER_PANELS, *, time: int = -1,
                        panel_size: int = 400, background: str = "white", filename: Any = None,
                        **view: Any):  # fmt: skip
        """The paper-style panels, one per method (a method name, or a dict of view options
        with an optional ``"label"``), cameras linked: a Figure."""
        check_window_size((panel_size, panel_size), name="panel_size")
        check_window_size(
            (panel_size * len(tuple(methods)), panel_size), name="panel_size x panels"
        )
        st = self.stages()
        fig = comparison_figure(st, st.index_of(time), tuple(methods), view,
                                panel_size=panel_size, background=background)  # fmt: skip
        if filename is not None:
            fig.save(filename)
        return fig

    def pom(
        self, thickness: float, *, wavelength: float = 550.0, n_o: float = 1.5,
        n_e: float = 1.7, polarizer: float = 0.0, analyzer: float = 90.0,
        waveplate: str | None = None, color: bool = False, axis: str = "z",
    ) -> xr.DataArray:  # fmt: skip
        """The view between crossed polarisers (Jones calculus; see
        :mod:`hyperseed_nb.render.optics`).

        Parameters
        ----------
        thickness : float
            The sample's thickness in micrometres (a 2-D field: the film; a 3-D field: the
            sample along ``axis``, each node one layer).
        wavelength : float
            In nm (ignored with ``color``).
        n_o, n_e : float
            Ordinary and extraordinary indices; the birefringence scales with S / S_eq
            (``attrs["S_eq"]``, else the median S inside the mask).
        polarizer, analyzer : float
            Angles in degrees from x of the picture.
        waveplate : {None, "full"}
            "full" adds a 530 nm plate at 45 degrees (tells the sign of splay and bend).
        color : bool
            A (..., rgb) image of the Michel-Levy colours instead of one wavelength.
        axis : {"z", "y", "x"}
            The light's direction through a 3-D field.

        Returns
        -------
        xarray.DataArray
            Transmitted intensity (1: all the light the polariser passes), NaN outside the
            mask; dims of the picture (with ``t`` for a time series, and ``rgb``).
        """
        from .render.optics import Optics, pom_image

        optics = Optics(thickness, wavelength, n_o, n_e, polarizer, analyzer, waveplate)
        st = self.stages()
        s_eq = st.ds.attrs.get("S_eq")

        def one(k):
            Q, inside, axes, dims = st.optical_stack(k, axis)
            img = pom_image(Q, inside, axes, optics, color=color, s_eq=s_eq)
            coords = {d: st.ds[d].values for d in dims}
            return xr.DataArray(img, dims=dims + (("rgb",) if color else ()), coords=coords)

        out = st.each(one)
        if isinstance(out, list):
            out = xr.concat(out, dim="t").assign_coords(t=st.ds["t"].values)
        out.attrs = {
            "thickness_um": float(thickness), "wavelength_nm": float(wavelength),
            "n_o": n_o, "n_e": n_e, "polarizer_deg": polarizer, "analyzer_deg": analyzer,
            "waveplate": str(waveplate), "axis": axis,
        }  # fmt: skip
        out.name = "pom"
        return out

    def lic(self, length: float | None = None, *, seed: int = 0) -> xr.DataArray:
        """A line-integral-convolution texture of the director, in [0, 1] and NaN outside
        the mask (orientation-aware: n = -n leaves no seams; see
        :mod:`hyperseed_nb.render.lic`). ``length``: the convolution length along the
        lines, in units of x (default 2 l_s, at least 16 grid cells); ``seed``: the noise
        texture's."""
        st = self.stages()

        def one(k):
            img = st.lic(k, length, seed)
            return xr.DataArray(img, dims=("y", "x"), coords={"x": st.ctx.x, "y": st.ctx.y})

        out = st.each(one)
        if isinstance(out, list):
            out = xr.concat(out, dim="t").assign_coords(t=st.ds["t"].values)
        out.name = "lic"
        default = max(2.0 * st.ctx.default_spacing, 16.0 * st.ctx.h)
        out.attrs = {"length": float(default if length is None else length), "seed": int(seed)}
        return out

    def explore(self, **options: Any):
        """The interactive explorer widget; see :class:`hyperseed_nb.widget.Explorer`."""
        from .widget import explore

        return explore(self._ds, **options)

    def summary(self) -> dict[str, Any]:
        """A dict of headline numbers of the field (grid, l_n, means of S and Westin metrics)."""
        ctx = self.context
        ds = self.stages().ds
        e = _eigen_of(ds)
        w = _westin_of(ds)
        sel = xr.DataArray(ctx.inside, dims=("z", "y", "x")[-len(ctx.shape) :])
        return {
            "shape": dict(ds["Q"].sizes),
            **dict(zip(("dx", "dy", "dz"), ctx.spacings)),
            "l_n": ctx.l_n if ctx.l_n_given else None,
            "S_mean": float(e["S"].where(sel).mean()),
            "c_l_mean": float(w["c_l"].where(sel).mean()),
            "c_p_max": float(w["c_p"].where(sel).max()),
            "c_s_mean": float(w["c_s"].where(sel).mean()),
        }


__all__ = ["HyperseedAccessor", "check_keywords"]


def _placed(st: Any, k: int, p: Placement):
    """The lines of snapshot k, with a warning naming the reason when the placement's
    own parameters leave none (figures and explorers draw such a region quietly)."""
    lines = st.lines(k, p)
    if not len(lines):
        why = st.why_no_lines(k, p)
        if why:  # (stacklevel: the caller of hyperstreamlines())
            warnings.warn(why, HyperseedWarning, stacklevel=6)
    return lines
