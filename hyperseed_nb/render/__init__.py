"""The render stage: tube and glyph geometry, scene styling, static figures, pyvista
conversion. pyvista and matplotlib are imported only when a function needs them."""

from .convert import to_pyvista
from .figures import plot, plot_comparison, render_frame
from .scene import COLOR_BY, ViewOptions, compute_frame, frame_meshes, view_methods
from .template_plot import plot_template

__all__ = [
    "COLOR_BY",
    "ViewOptions",
    "compute_frame",
    "frame_meshes",
    "plot",
    "plot_comparison",
    "plot_template",
    "render_frame",
    "to_pyvista",
    "view_methods",
]
