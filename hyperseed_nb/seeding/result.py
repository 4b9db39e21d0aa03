"""The result of seeding: seed points and how to trace from them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from ..topology.template import Template


@dataclass(frozen=True, eq=False)
class Seeds:
    """Seed points and how to trace from them. ``N`` seeds.

    Attributes
    ----------
    points : ndarray (N, 2)
    direction : ndarray (N,) of int8
        +1: trace along ``start_vector`` only; -1 never occurs after
        normalisation (the sign is folded into ``start_vector``); 0: both ways.
    start_vector : ndarray (N, 2)
        The in-plane direction to leave the seed in (unit); for ``direction == 0``
        just the local n.
    curve : ndarray (N,) of int
        Index into ``template.curves`` (-1 for lattice, random and user seeds).
    kind : ndarray (N,) of str
        "circle", "edge", "boundary", "lattice", "random" or "user".
    defect : ndarray (N,) of int
        The defect a circle seed surrounds (-1 otherwise).
    spacing : float
    method : str
    template : Template or None
    """

    points: np.ndarray
    direction: np.ndarray
    start_vector: np.ndarray
    curve: np.ndarray
    kind: np.ndarray
    defect: np.ndarray
    spacing: float
    method: str
    template: Template | None = None
    time: float | None = None
    settings: Any = None
    context: Any = None

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def __repr__(self) -> str:
        kinds, counts = np.unique(self.kind, return_counts=True)
        parts = ", ".join(f"{k}: {c}" for k, c in zip(kinds, counts))
        return f"Seeds(method={self.method!r}, N={len(self)}, l_s={self.spacing:g}; {parts})"

    def to_xarray(self) -> xr.Dataset:
        """Dataset with dim ``seed``."""
        return xr.Dataset(
            {
                "x": ("seed", self.points[:, 0]),
                "y": ("seed", self.points[:, 1]),
                "direction": ("seed", self.direction),
                "kind": ("seed", self.kind.astype(str)),
                "curve": ("seed", self.curve),
                "defect": ("seed", self.defect),
            },
            attrs={"spacing": self.spacing, "method": self.method},
        )
