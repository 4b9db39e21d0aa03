"""The render stage: tube and glyph geometry, scene styling, figures, pyvista conversion.
pyvista and matplotlib are imported only when a function needs them."""

from .convert import to_pyvista
from .figure import Figure, Panel
from .plots import FILL_PANEL, PAPER_PANELS
from .template_plot import plot_template
from .view import COLOR_BY, View, view_methods

ViewOptions = View  # the name before the 2-D and 3-D view options became one

__all__ = [
    "COLOR_BY",
    "FILL_PANEL",
    "Figure",
    "PAPER_PANELS",
    "Panel",
    "View",
    "ViewOptions",
    "plot_template",
    "to_pyvista",
    "view_methods",
]
