"""The seeding stage: the paper's weighted distribution on the template, the baselines,
and the separated placement that traces while it places (the topological fill, and the
evenly-spaced method: the same placement without template seeds); one registry of
methods."""

from .distribution import cumulative_weights, distribute, distribute_many, weighted_length
from .fill import place_separated
from .methods import (
    METHODS,
    SeedingMethod,
    SeedSettings,
    default_fill,
    get_method,
    register,
    seed_points,
)
from .result import Seeds

__all__ = [
    "METHODS",
    "SeedSettings",
    "SeedingMethod",
    "Seeds",
    "cumulative_weights",
    "default_fill",
    "distribute",
    "distribute_many",
    "get_method",
    "place_separated",
    "register",
    "seed_points",
    "weighted_length",
]
