"""Regions of a 3-D field where hyperstreamlines are placed: a whole volume of lines is
unreadable, so the 3-D placement is selective."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError

KINDS = ("near-lines", "slab", "box", "planes", "all")
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Region:
    """Where the 3-D lines go.

    ``Region.of`` reads what users type:

    - ``"near-lines"``: within ``distance`` (default 6 l_n) of the disclination lines;
    - ``("slab", axis, position, thickness)``, e.g. ``("slab", "z", 0.5, 0.1)``;
    - ``("box", (x0, x1), (y0, y1), (z0, z1))``;
    - ``"planes"``: the three slice planes through the centre (or ``("planes", {"z": 0.3})``),
      each through the 2-D pipeline;
    - ``"all"``: the whole volume.
    """

    kind: str = "near-lines"
    distance: float | None = None
    axis: str = "z"
    position: float = 0.0
    thickness: float = 0.0
    bounds: tuple = ()
    planes: tuple = ()

    @classmethod
    def of(cls, spec: Any = None, *, distance: float | None = None) -> Region:
        if isinstance(spec, Region):
            return spec
        if spec is None or spec == "near-lines":
            if distance is not None and not (np.isfinite(distance) and distance > 0):
                raise ParameterError(f"the region distance must be > 0; got {distance!r}.")
            return cls("near-lines", distance=distance)
        if spec in ("all", "planes"):
            return cls(spec)
        if isinstance(spec, (tuple, list)) and spec and spec[0] == "slab" and len(spec) == 4:
            _, axis, pos, thick = spec
            if axis not in AXES or not float(thick) > 0:
                raise ParameterError(
                    f"a slab is ('slab', axis in {AXES}, position, thickness > 0); got {spec!r}."
                )
            return cls("slab", axis=axis, position=float(pos), thickness=float(thick))
        if isinstance(spec, (tuple, list)) and spec and spec[0] == "box" and len(spec) == 4:
            try:
                bounds = tuple((float(a), float(b)) for a, b in spec[1:])
            except (TypeError, ValueError):
                bounds = ()
            if len(bounds) != 3 or any(b <= a for a, b in bounds):
                raise ParameterError(
                    "a box is ('box', (x0, x1), (y0, y1), (z0, z1)) with x0 < x1, ...; got "
                    f"{spec!r}."
                )
            return cls("box", bounds=bounds)
        if isinstance(spec, (tuple, list)) and len(spec) == 2 and spec[0] == "planes":
            planes = dict(spec[1])
            if not planes or set(planes) - set(AXES):
                raise ParameterError(f"planes take {{axis: coordinate}}; got {spec[1]!r}.")
            return cls("planes", planes=tuple((a, float(v)) for a, v in planes.items()))
        raise ParameterError(
            f"region must be 'near-lines', ('slab', axis, position, thickness), ('box', (x0, x1), "
            f"(y0, y1), (z0, z1)), 'planes' or 'all'; got {spec!r}."
        )

    def mask(self, ctx, distance: np.ndarray | None) -> np.ndarray:
        """(nz, ny, nx) bool: the nodes of the region (not for "planes")."""
        shape = ctx.shape
        if self.kind == "all":
            return np.ones(shape, bool)
        if self.kind == "near-lines":
            reach = self.reach(ctx)
            return np.zeros(shape, bool) if distance is None else distance <= reach
        Z, Y, X = np.meshgrid(ctx.z, ctx.y, ctx.x, indexing="ij", sparse=True)
        coords = {"x": X, "y": Y, "z": Z}
        if self.kind == "slab":
            c = coords[self.axis]
            return np.broadcast_to(np.abs(c - self.position) <= 0.5 * self.thickness, shape).copy()
        if self.kind == "box":
            m = np.ones(shape, bool)
            for (a, b), c in zip(self.bounds, (X, Y, Z)):
                m &= (c >= a) & (c <= b)
            return m
        raise ParameterError("the 'planes' region has no volume mask; it is drawn plane by plane.")

    def reach(self, ctx) -> float:
        """The near-lines distance (default 6 l_n)."""
        return 6.0 * ctx.l_n if self.distance is None else float(self.distance)

    def plane_positions(self, ctx) -> dict[str, float]:
        if self.planes:
            return dict(self.planes)
        return {a: float(0.5 * (v[0] + v[-1])) for a, v in zip(AXES, (ctx.x, ctx.y, ctx.z))}
