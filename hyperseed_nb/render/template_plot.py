"""The template drawn with matplotlib over an image of the field (like the paper's figure)."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from .._validation import check_choice, require
from ..field.eigen import eigen, westin
from ..topology import Template

BACKGROUNDS = ("c_l", "c_p", "c_s", "S")
COLOURS = {"circle": "tab:orange", "edge": "tab:blue", "boundary": "tab:green"}


def plot_template(
    template: Template, ds: xr.Dataset | None = None, *, ax: Any = None, background: str = "c_l"
):
    """Draw a template: its curves, the graph edges and the defects (red +, purple -).

    Parameters
    ----------
    template : Template
    ds : xarray.Dataset, optional
        One snapshot of the field; its ``background`` is shown underneath.
    ax : matplotlib Axes, optional
    background : {"c_l", "c_p", "c_s", "S"}

    Returns
    -------
    matplotlib Axes
    """
    plt = require("matplotlib.pyplot", extra="viz", purpose="plot_template")
    check_choice(background, BACKGROUNDS, name="background")
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    T = template
    x0, x1, y0, y1 = T.domain.bounds
    if ds is not None:
        src = eigen(ds)["S"] if background == "S" else westin(ds)[background]
        img = np.asarray(src.values, dtype=float)
        if T.domain.mask is not None:
            img = np.where(T.domain.mask, img, np.nan)
        im = ax.imshow(img, origin="lower", extent=(x0, x1, y0, y1), cmap="Greys_r")
        ax.figure.colorbar(im, ax=ax, shrink=0.8, label=background)
    for c in T.curves:
        pts = c.points if not c.closed else np.vstack([c.points, c.points[:1]])
        ax.plot(pts[:, 0], pts[:, 1], color=COLOURS[c.kind], lw=1.5)
    for i, j in T.edges:
        p = T.vertices[[i, j]]
        ax.plot(p[:, 0], p[:, 1], color="tab:blue", lw=0.6, ls=":")
    if len(T.vertices):
        col = np.where(T.charges > 0, "tab:red", "tab:purple")
        ax.scatter(T.vertices[:, 0], T.vertices[:, 1], c=col, s=30, zorder=3)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_title(f"template: {len(T.vertices)} defects, {len(T.curves)} curves")
    return ax
