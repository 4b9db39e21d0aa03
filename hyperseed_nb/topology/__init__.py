"""The topology stage: defects (their cores and charges), the domain, the template."""

from .defects import Defects, DefectSettings, find_defects
from .domain import Domain
from .template import Curve, Template, build_template, graph_edges

__all__ = [
    "Curve",
    "DefectSettings",
    "Defects",
    "Domain",
    "Template",
    "build_template",
    "find_defects",
    "graph_edges",
]
