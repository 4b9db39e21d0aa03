"""Sources of fields: the Landau-de Gennes simulator and the built-in datasets."""

from . import datasets
from .simulate import simulate

__all__ = ["datasets", "simulate"]
