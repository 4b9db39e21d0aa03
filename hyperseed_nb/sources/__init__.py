"""Sources of fields: the Landau-de Gennes simulator, the built-in datasets, and the
measured data people hold (microscope images, LC-PolScope maps, particle simulations)."""

from . import datasets
from .image import from_image
from .particles import from_particles, sample_particles
from .polscope import from_polscope
from .simulate import simulate

__all__ = [
    "datasets",
    "from_image",
    "from_particles",
    "from_polscope",
    "sample_particles",
    "simulate",
]
