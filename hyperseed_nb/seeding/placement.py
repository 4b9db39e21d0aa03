"""How lines are placed and traced: one settings object, validated once at the edge.

Every stage that seeds or traces reads a :class:`Placement` by name, and every
result it makes keeps the (resolved) placement as its ``settings``, so a metric or
a figure of the result needs nothing passed again.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from .._validation import check_positive
from ..errors import ParameterError
from ..tracing.settings import TraceSettings
from .methods import METHODS, SeedSettings, default_fill
from .region3d import Region


def check_keywords(options: dict, valid: tuple[str, ...] | list[str], where: str) -> None:
    """A TypeError naming an unknown keyword and the closest valid one."""
    for key in options:
        if key not in valid:
            close = difflib.get_close_matches(key, valid, n=1)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            raise TypeError(
                f"{where} got an unexpected keyword {key!r}.{hint} Valid: {', '.join(valid)}."
            )


@dataclass(frozen=True)
class Placement:
    """How hyperstreamlines are placed (seeded) and traced.

    Attributes
    ----------
    method : str
        A seeding method of :data:`~hyperseed_nb.seeding.METHODS` ("topological",
        "uniform", "boundary", "random", "evenly"). 3-D fields place from the
        topological template only.
    spacing : float or None
        The line spacing l_s, in units of x; None: 2 l_n.
    fill : bool or None
        Fill the gaps between the method's lines at spacing l_s; None: the method's
        default (on for "topological", off for the baselines and in 3-D explicit seeds).
    vertex_radius : float or None
        Template circle (ring) radius r_v; None: 2.5 l_n.
    edge_ratio : float
        Seed spacing along graph edges relative to l_s (the paper's 2).
    include_boundary : bool
        Add the domain boundary to the template even when there are defects.
    rng : int, numpy Generator or None
        For the random methods.
    force : bool
        Accept lengths below half a grid cell.
    region : Region
        Where 3-D lines go (:class:`~hyperseed_nb.seeding.region3d.Region`); 2-D
        fields take the whole domain.
    stop_at_defects : bool
        Lines stop in the defect cores.
    trace : TraceSettings
        The integration and stopping settings.
    """

    method: str = "topological"
    spacing: float | None = None
    fill: bool | None = None
    vertex_radius: float | None = None
    edge_ratio: float = 2.0
    include_boundary: bool = False
    rng: Any = None
    force: bool = False
    region: Region = Region()
    stop_at_defects: bool = True
    trace: TraceSettings = TraceSettings()

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ParameterError(f"method must be one of {tuple(METHODS)}; got {self.method!r}.")
        check_positive(self.spacing, name="spacing (l_s)", allow_none=True)
        check_positive(self.vertex_radius, name="vertex_radius", allow_none=True)
        check_positive(self.edge_ratio, name="edge_ratio")
        SeedSettings(1.0, rng=self.rng)  # (checks rng)
        if not isinstance(self.region, Region):
            object.__setattr__(self, "region", Region.of(self.region))
        if not isinstance(self.trace, TraceSettings):
            raise ParameterError(f"trace must be a TraceSettings; got {self.trace!r}.")

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Every keyword :meth:`of` takes: the fields, the trace settings, ``near``."""
        own = tuple(f.name for f in fields(cls) if f.name != "trace")
        return (*own, "near", *TraceSettings.fields())

    @classmethod
    def of(cls, where: str = "This call", **options: Any) -> Placement:
        """A placement from keywords (trace settings and ``near`` among them); an unknown
        keyword is a TypeError naming the closest valid one."""
        check_keywords(options, cls.names(), where)
        trace = {k: options.pop(k) for k in TraceSettings.fields() if k in options}
        near = options.pop("near", None)
        region = options.pop("region", None)
        if near is not None or region is not None:
            options["region"] = Region.of(region, distance=near)
        if "fill" in options and options["fill"] is not None:
            options["fill"] = bool(options["fill"])
        return cls(**options, trace=TraceSettings(**trace))

    def given(self) -> dict[str, Any]:
        """The options that differ from the defaults (for messages and checks)."""
        base = Placement()
        return {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if getattr(self, f.name) != getattr(base, f.name)
        }

    def resolved(self, ctx: Any) -> Placement:
        """The placement with the field's defaults filled in (spacing 2 l_n, r_v 2.5 l_n,
        the method's fill), checked against the field's size and resolution."""
        spacing = ctx.default_spacing if self.spacing is None else self.spacing
        s = SeedSettings(
            spacing, vertex_radius=self.vertex_radius, edge_ratio=self.edge_ratio,
            include_boundary=self.include_boundary, rng=self.rng, force=self.force,
        ).resolved(ctx)  # fmt: skip
        fill = default_fill(self.method) if self.fill is None else self.fill
        return replace(self, spacing=s.spacing, vertex_radius=s.vertex_radius, fill=fill)

    def seed_settings(self) -> SeedSettings:
        """The seeding part (of a resolved placement)."""
        return SeedSettings(
            self.spacing, vertex_radius=self.vertex_radius, edge_ratio=self.edge_ratio,
            include_boundary=self.include_boundary, rng=self.rng, force=True,
        )  # fmt: skip

    @property
    def reusable(self) -> bool:
        """The placement gives the same lines every time: no fresh random draws (an
        integer seed, or a method that draws nothing)."""
        return self.method != "random" or isinstance(self.rng, (int, np.integer))
