"""The topology stage: defects (2-D points, 3-D disclination lines), the domain, the template."""

from .defects import Defects, DefectSettings, find_defects
from .disclinations import DisclinationLines
from .domain import Domain
from .lines import LineSettings, find_lines
from .template import Curve, Template, build_template, graph_edges

__all__ = [
    "Curve",
    "DefectSettings",
    "Defects",
    "DisclinationLines",
    "LineSettings",
    "Domain",
    "Template",
    "build_template",
    "find_defects",
    "find_lines",
    "graph_edges",
]
