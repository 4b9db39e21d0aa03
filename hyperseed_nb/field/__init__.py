"""The field stage: container, validation, context, eigen-analysis, interpolation."""

from .container import from_arrays, from_components, from_director, uniaxial_q
from .context import FieldContext, check_time_dims, domain_mask, is_periodic, snapshot
from .eigen import biaxiality_of, eigen, eigh3, westin, westin_from_eigenvalues
from .slicing import plane, zslice
from .validation import DEFAULT_TOL, validate_field

__all__ = [
    "DEFAULT_TOL",
    "FieldContext",
    "biaxiality_of",
    "check_time_dims",
    "domain_mask",
    "eigen",
    "eigh3",
    "from_arrays",
    "from_components",
    "from_director",
    "is_periodic",
    "plane",
    "snapshot",
    "uniaxial_q",
    "validate_field",
    "westin",
    "westin_from_eigenvalues",
    "zslice",
]
