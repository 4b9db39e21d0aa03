"""The seeding stage: the paper's weighted distribution on the template, the baselines,
and placements that trace while they place (evenly spaced); one registry of methods."""

from .distribution import cumulative_weights, distribute, distribute_many, weighted_length
from .evenly import evenly_spaced
from .methods import METHODS, SeedingMethod, SeedSettings, get_method, register, seed_points
from .result import Seeds

__all__ = [
    "METHODS",
    "SeedSettings",
    "SeedingMethod",
    "Seeds",
    "cumulative_weights",
    "distribute",
    "distribute_many",
    "evenly_spaced",
    "get_method",
    "register",
    "seed_points",
    "weighted_length",
]
