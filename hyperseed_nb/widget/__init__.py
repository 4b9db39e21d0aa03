"""The notebook explorer (pyvista + trame server-side rendering, ipywidgets controls)."""

from .explorer import Explorer, explore, proxy_settings

__all__ = ["Explorer", "explore", "proxy_settings"]
