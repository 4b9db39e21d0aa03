"""The notebook explorer (pyvista + trame server-side rendering, ipywidgets controls)."""

from .explorer import Explorer, Explorer3D, explore, explorer_of, proxy_settings

__all__ = ["Explorer", "Explorer3D", "explore", "explorer_of", "proxy_settings"]
