"""Vector copies of 2-D pictures (SVG, PDF) through matplotlib: tubes as filled ribbons
in their colours, defects as markers, curves as paths, the colour bar as text."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._validation import require

CHUNK = 12  # segments per ribbon polygon: the colour follows the line in steps this long
CHARGE_COLOURS = {1: "#b40426", -1: "#3b4cc0"}


def ribbons(lines: Any, scale: float, values: np.ndarray, label: str) -> dict:
    """The lines as filled ribbons (half-width ``scale * lambda_m`` across the line, in the
    plane), cut into polygons of :data:`CHUNK` segments, each coloured by its mean value."""
    polys, vals = [], []
    pts, off = lines.points[:, :2], lines.offsets
    half = scale * lines.eigenvalues[:, 1]
    for a, b in zip(off[:-1], off[1:]):
        if b - a < 2:
            continue
        p = pts[a:b]
        t = np.gradient(p, axis=0)
        t /= np.maximum(np.linalg.norm(t, axis=1), 1e-300)[:, None]
        side = np.column_stack([-t[:, 1], t[:, 0]]) * half[a:b, None]
        for s in range(0, b - a - 1, CHUNK):
            e = min(b - a, s + CHUNK + 1)
            left, right = p[s:e] + side[s:e], p[s:e] - side[s:e]
            polys.append(np.vstack([left, right[::-1]]))
            vals.append(float(np.mean(values[a + s : a + e])))
    return {"kind": "ribbons", "polys": polys, "values": np.asarray(vals), "label": label}


def markers(positions: np.ndarray, charges: np.ndarray, radius: float, confidence=None) -> dict:
    """Defects as discs coloured by the sign of their charge, sized by their confidence."""
    k = len(np.asarray(charges))
    sure = np.ones(k) if confidence is None else np.clip(np.asarray(confidence, float), 0, 1)
    return {"kind": "markers", "xy": np.asarray(positions, float).reshape(-1, 2),
            "sign": np.sign(np.asarray(charges, float)),
            "radius": radius * (0.5 + 0.5 * sure)}  # fmt: skip


def curves(paths: list[tuple[np.ndarray, bool]], color: str, width: float) -> dict:
    """Polylines (points (n, 2), closed) drawn as strokes."""
    return {"kind": "curves", "paths": paths, "color": color, "width": width}


def save_vector(figure: Any, path: Path, **options: Any) -> None:
    """Write the figure's panels as vector shapes (the format from the extension)."""
    require("matplotlib", extra="viz", purpose="Vector figures")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import PatchCollection, PolyCollection
    from matplotlib.figure import Figure as MplFigure
    from matplotlib.patches import Circle

    n = len(figure.panels)
    w, h = figure.window_size
    fig = MplFigure(figsize=(n * w / 100, h / 100 + 0.6))
    FigureCanvasAgg(fig)
    for i, panel in enumerate(figure.panels):
        ax = fig.add_subplot(1, n, i + 1)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_facecolor(figure.background)
        if n > 1:
            ax.set_title(panel.label, fontsize=9)
        for item in panel.shapes():
            kind = item["kind"]
            if kind == "ribbons" and item["polys"]:
                v = item["values"]
                lo, hi = float(v.min()), float(v.max())
                pc = PolyCollection(item["polys"], array=v, cmap="viridis", linewidths=0)
                pc.set_clim(lo, hi if hi > lo else lo + 1e-3 * max(abs(lo), 1.0))
                ax.add_collection(pc)
                bar = fig.colorbar(pc, ax=ax, orientation="horizontal", fraction=0.04, pad=0.02,
                                   label=item["label"])  # fmt: skip
                bar.solids.set_rasterized(False)  # (matplotlib embeds a bitmap by default)
                bar.solids.set_edgecolor("face")
            elif kind == "markers" and len(item["xy"]):
                r = np.broadcast_to(item["radius"], (len(item["xy"]),))
                discs = [Circle(tuple(p), float(ri)) for p, ri in zip(item["xy"], r)]
                colours = [CHARGE_COLOURS.get(int(s), "black") for s in item["sign"]]
                ax.add_collection(PatchCollection(discs, facecolors=colours, zorder=3))
            elif kind == "curves":
                for pts, closed in item["paths"]:
                    xy = np.vstack([pts, pts[:1]]) if closed else pts
                    ax.plot(xy[:, 0], xy[:, 1], color=item["color"], lw=item["width"], zorder=2)
        ax.autoscale_view()
    fig.savefig(path, **{"bbox_inches": "tight", **options})
