"""The notebook explorer (pyvista + trame server-side rendering, ipywidgets controls)."""

from .explorer import Explorer, explore, proxy_settings
from .explorer3d import Explorer3D

__all__ = ["Explorer", "Explorer3D", "explore", "proxy_settings"]
