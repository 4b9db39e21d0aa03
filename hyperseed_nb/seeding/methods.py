"""The seeding methods: one registry, used by the pipeline, the accessor, the CLI and
the explorer. Adding a method is one :func:`register` call.

A method either makes seed points (traced afterwards by the tracer) or places
whole lines itself, tracing while it places (the evenly-spaced method).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .._validation import check_choice, check_positive
from ..errors import ParameterError
from ..field.context import FieldContext
from ..field.interpolate import TensorInterpolator
from ..topology.domain import Domain
from ..topology.template import Curve, Template
from .baselines import lattice_points, random_points
from .distribution import distribute_many
from .fill import place_separated
from .result import Seeds


@dataclass(frozen=True)
class SeedSettings:
    """Seeding options, validated once.

    Attributes
    ----------
    spacing : float
        ``l_s``, the distance between hyperstreamlines (units of x).
    vertex_radius : float or None
        Template circle radius; None: the field's default ``2.5 l_n``.
    edge_ratio : float
        Seed spacing along graph edges relative to l_s (default 2, as in the paper).
    include_boundary : bool
        Add the domain boundary to the template even when there are defects.
    rng : int, Generator or None
        For the random methods.
    force : bool
        Accept lengths below half a grid cell (refused by default: they resolve
        nothing the grid holds and multiply the seeds and the memory).
    """

    spacing: float
    vertex_radius: float | None = None
    edge_ratio: float = 2.0
    include_boundary: bool = False
    rng: Any = None
    force: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "spacing", check_positive(self.spacing, name="spacing (l_s)"))
        check_positive(self.vertex_radius, name="vertex_radius", allow_none=True)
        check_positive(self.edge_ratio, name="edge_ratio")
        rng = self.rng
        if not (
            rng is None
            or isinstance(rng, np.random.Generator)
            or (isinstance(rng, (int, np.integer)) and not isinstance(rng, bool) and rng >= 0)
        ):
            raise ParameterError(
                f"rng must be None, a non-negative integer seed or a numpy Generator; got "
                f"{rng!r}. Example: rng=0."
            )

    def resolved(self, ctx: FieldContext) -> SeedSettings:
        """The settings with the field's defaults filled in, checked against its size."""
        x0, x1, y0, y1 = ctx.bounds
        if self.spacing > max(x1 - x0, y1 - y0):
            raise ParameterError(
                f"spacing l_s = {self.spacing:g} is larger than the domain ({x1 - x0:g} x "
                f"{y1 - y0:g}); choose l_s of a few l_n (the paper uses 2 l_n), e.g. "
                f"{ctx.default_spacing:.3g}."
            )
        out = (
            self
            if self.vertex_radius is not None
            else replace(self, vertex_radius=ctx.default_vertex_radius)
        )
        if out.vertex_radius > max(x1 - x0, y1 - y0):
            raise ParameterError(
                f"vertex_radius = {out.vertex_radius:g} is larger than the domain ({x1 - x0:g} "
                f"x {y1 - y0:g}): no circle around a defect would lie inside it. The paper's "
                f"radius is 2.5 l_n, here {ctx.default_vertex_radius:.3g}."
            )
        if not self.force:
            out._check_resolution(ctx)
        return out

    def _check_resolution(self, ctx: FieldContext) -> None:
        """Refuse lengths the grid cannot resolve, naming the estimate and the range."""
        h = ctx.h
        for name, value in (
            ("spacing (l_s)", self.spacing),
            ("vertex_radius", self.vertex_radius),
            ("edge_ratio x spacing", self.edge_ratio * self.spacing),
        ):
            if value < 0.5 * h:
                volume = ctx.ndim == 3
                per_cell = (h / max(value, 1e-300)) ** (3 if volume else 2)
                cells = ctx.nx * ctx.ny * (ctx.nz if volume else 1)
                # (3-D placements take no force=True: their buffers grow as l_s^-2 per cell)
                way = "" if volume else ", or pass force=True"
                raise ParameterError(
                    f"{name} = {value:.3g} is below half a grid cell (h = {h:.3g}): it resolves "
                    f"nothing the grid holds and asks for about {per_cell:.3g} seeds or samples "
                    f"per cell ({per_cell * cells:.3g} in all). Use lengths >= "
                    f"{0.5 * h:.3g} (l_s of 1-4 l_n, here {ctx.default_spacing:.3g}){way}."
                )


@dataclass(frozen=True)
class SeedingMethod:
    """One entry of the registry.

    Attributes
    ----------
    name : str
    summary : str
        One line for menus and ``--help``.
    needs_template : bool
        The topological template (defects, circles, edges) is built first.
    points : callable or None
        ``points(domain, settings, template, interp) -> (points, kind, curve, defect)``.
    place : callable or None
        ``place(field, spacing, settings=, cores=, time=) -> Hyperstreamlines`` for
        methods that trace while they place.
    """

    name: str
    summary: str
    needs_template: bool = False
    points: Callable | None = None
    place: Callable | None = None

    @property
    def traces(self) -> bool:
        """The method places lines itself (no seed points)."""
        return self.place is not None


METHODS: dict[str, SeedingMethod] = {}


def register(method: SeedingMethod) -> SeedingMethod:
    """Add a method to the registry (the pipeline, CLI and explorer then offer it)."""
    if (method.points is None) == (method.place is None):
        raise ParameterError(f"method {method.name!r} needs exactly one of points= and place=.")
    METHODS[method.name] = method
    return method


def default_fill(method: str) -> bool:
    """Whether a method fills the gaps by default: the topological method does (the
    default picture); the baselines show themselves as they are."""
    return method == "topological"


def get_method(name: str) -> SeedingMethod:
    """The registered method called ``name``, or an error listing them."""
    check_choice(name, METHODS, name="seeding method")
    return METHODS[name]


# ---------------------------------------------------------------- seed point methods

_Draft = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # points, kind, curve, defect


def _on_curves(
    curves: list[tuple[int, Curve]], settings: SeedSettings, domain: Domain, interp
) -> _Draft:
    """The weighted distribution on template curves, kept where inside the domain."""
    sps = [settings.spacing * (settings.edge_ratio if c.kind == "edge" else 1.0) for _, c in curves]
    arcs = distribute_many([c for _, c in curves], sps, interp, domain.h)
    pts, kind, curve_ix, defect = [], [], [], []
    for (ci, c), s in zip(curves, arcs):
        p = c.point(s)
        ok = domain.inside(p)
        k = int(ok.sum())
        pts.append(p[ok])
        kind += [c.kind] * k
        curve_ix += [ci] * k
        defect += [c.defects[0] if c.kind == "circle" else -1] * k
    return _draft(pts, kind, curve_ix, defect)


def _draft(pts: list, kind: list, curve_ix: list, defect: list) -> _Draft:
    P = np.vstack(pts) if pts else np.zeros((0, 2))
    return P, np.asarray(kind, dtype="<U8"), np.asarray(curve_ix, int), np.asarray(defect, int)


def _plain(points: np.ndarray, kind: str) -> _Draft:
    n = len(points)
    return _draft([points], [kind] * n, [-1] * n, [-1] * n)


def _topological(domain, settings, template, interp) -> _Draft:
    return _on_curves(list(enumerate(template.curves)), settings, domain, interp)


def _random(domain, settings, template, interp) -> _Draft:
    count = len(_topological(domain, settings, template, interp)[0])
    return _plain(random_points(domain, count, settings.rng), "random")


def _boundary(domain, settings, template, interp) -> _Draft:
    curves = [Curve(p, "boundary", (), closed=c) for p, c in domain.boundary_curves()]
    return _on_curves([(-1, c) for c in curves], settings, domain, interp)


def _uniform(domain, settings, template, interp) -> _Draft:
    return _plain(lattice_points(domain, settings.spacing), "lattice")


register(
    SeedingMethod(
        "topological",
        "the paper's weighted seeds on the template (circles, Delaunay edges, boundary)",
        needs_template=True,
        points=_topological,
    )
)
register(SeedingMethod("uniform", "a lattice of pitch l_s", points=_uniform))
register(SeedingMethod("boundary", "the weighted seeds on the domain boundary", points=_boundary))
register(
    SeedingMethod(
        "random",
        "uniform random seeds, as many as the topological method's",
        needs_template=True,
        points=_random,
    )
)
# the evenly-spaced method is the separated placement without template seeds
register(
    SeedingMethod("evenly", "evenly-spaced lines (Jobard & Lefer 1997)", place=place_separated)
)


def _directions(points, kind, defect, vertices, interp):
    """Start vectors: n at each seed; circle seeds one way only, away from their defect."""
    n = interp.major(points)[:, :2]
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    direction = np.zeros(len(points), dtype=np.int8)
    start = n.copy()
    circ = kind == "circle"
    if circ.any():
        radial = points[circ] - vertices[defect[circ]]
        sgn = np.sign(np.einsum("ij,ij->i", n[circ], radial))
        sgn[sgn == 0] = 1.0
        start[circ] = n[circ] * sgn[:, None]
        direction[circ] = 1
    return direction, start


def seed_points(
    method: str,
    domain: Domain,
    settings: SeedSettings,
    interp: TensorInterpolator,
    *,
    template: Template | None = None,
    time: float | None = None,
) -> Seeds:
    """The seeds of one snapshot by a registered seed-point method.

    Parameters
    ----------
    method : str
        A name in :data:`METHODS` whose entry makes points.
    domain : Domain
    settings : SeedSettings
        Resolved (:meth:`SeedSettings.resolved`).
    interp : TensorInterpolator
        The snapshot's smooth interpolation (for the weights and start vectors).
    template : Template, optional
        Needed by the methods with ``needs_template``.
    """
    m = get_method(method)
    if m.traces:
        raise ParameterError(f"method {method!r} places lines itself; it makes no seed points.")
    if m.needs_template and template is None:
        raise ParameterError(f"method {method!r} needs the template.")
    P, kind, curve, defect = m.points(domain, settings, template, interp)
    vertices = template.vertices if template is not None else np.zeros((0, 2))
    direction, start = _directions(P, kind, defect, vertices, interp)
    return Seeds(
        P, direction, start, curve, kind, defect, float(settings.spacing), method, template, time
    )
