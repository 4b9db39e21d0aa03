"""The explorer's controls: one per view option the field draws, wired to ``set``.

Which controls appear follows from the field's stages (the methods a view of it can
show, and the view options it draws), so one explorer serves 2-D and 3-D fields.
"""

from __future__ import annotations

from typing import Any

from ..render.view import COLOR_BY, SLICE_CONTENT

TOGGLES = {
    "show_lines": "hyperstreamlines",
    "show_defects": "defects",
    "show_template": "template graph",
    "show_seeds": "seed points",
    "show_outline": "outline",
    "show_out_of_plane": "n out of the plane (shaded)",
    "glyph_overlay": "glyph overlay",
    "show_trails": "defect trails",
}


def build_controls(ex: Any, w: Any) -> list:
    """The control rows of explorer ``ex`` (ipywidgets module ``w``), wired to it."""
    st, c = ex.pipeline, ex._controls
    ctx, o, placed = st.ctx, ex.options, ex.placement
    drawn = st.drawn_options
    ln = ctx.l_n
    unit = "l_n" if ctx.l_n_given else f"{ctx.l_n / ctx.h:g}h"  # l_n by default: 2 cells

    def apply(**change):
        if ex._syncing:
            return
        try:
            ex.set(**change)
        except Exception as exc:  # shown in the status line; the widget stays alive
            c["status"].value = f"<b>error:</b> {exc}"

    def slider(name, value, lo, hi, step, label, scale=1.0):
        c[name] = w.FloatSlider(value=value / scale, min=lo, max=hi, step=step,
                                description=label, continuous_update=False)  # fmt: skip
        c[name].observe(lambda ch: apply(**{name: ch["new"] * scale}), "value")
        return c[name]

    rows = []
    if len(st.view_methods) > 1:
        c["method"] = w.Dropdown(options=list(st.view_methods), value=o.method,
                                 description="method")  # fmt: skip
        c["method"].observe(lambda ch: apply(method=ch["new"]), "value")
        c["compare"] = w.Dropdown(options=["none", *st.view_methods],
                                  value=ex.compare or "none", description="compare")  # fmt: skip
        c["compare"].observe(
            lambda ch: apply(compare=None if ch["new"] == "none" else ch["new"]), "value"
        )
        rows += [c["method"], c["compare"]]
    rows += [
        slider("spacing", placed.spacing, 0.5, 10.0, 0.25, f"l_s / {unit}", ln),
        slider("vertex_radius", placed.vertex_radius, 0.5, 8.0, 0.25, f"r_v / {unit}", ln),
        slider("edge_ratio", o.edge_ratio, 0.5, 5.0, 0.25, "edge ratio"),
        slider("tube_scale", o.tube_scale, 0.2, 2.0, 0.1, "tube scale"),
    ]
    c["color_by"] = w.Dropdown(options=list(COLOR_BY), value=o.color_by, description="colour by")
    c["color_by"].observe(lambda ch: apply(color_by=ch["new"]), "value")
    c["fill"] = w.Checkbox(value=placed.fill, description="fill the gaps (l_s apart)",
                           indent=False)  # fmt: skip
    c["fill"].observe(lambda ch: apply(fill=ch["new"]), "value")
    rows += [c["color_by"], c["fill"]]
    for key, label in TOGGLES.items():
        if key in drawn:
            c[key] = w.Checkbox(value=getattr(o, key), description=label, indent=False)
            c[key].observe(lambda ch, key=key: apply(**{key: ch["new"]}), "value")
            rows.append(c[key])
    if "slices" in drawn:
        rows += _plane_rows(ex, w, apply)
    if "slice_content" in drawn:
        c["slice_content"] = w.Dropdown(options=list(SLICE_CONTENT), value=o.slice_content,
                                        description="planes show")  # fmt: skip
        c["slice_content"].observe(lambda ch: apply(slice_content=ch["new"]), "value")
        rows.append(c["slice_content"])
    if "isosurface" in drawn:
        c["iso"] = w.Checkbox(value=o.isosurface is not None, description="S surface",
                              indent=False, layout=_BESIDE)  # fmt: skip
        c["isosurface"] = w.FloatSlider(value=o.isosurface or 0.3, min=0.05, max=0.6, step=0.05,
                                        description="S =", continuous_update=False,
                                        **_narrow(w))  # fmt: skip
        c["iso"].observe(
            lambda ch: apply(isosurface=c["isosurface"].value if ch["new"] else None), "value"
        )
        c["isosurface"].observe(
            lambda ch: apply(isosurface=ch["new"]) if c["iso"].value else None, "value"
        )
        rows.append(w.HBox([c["iso"], c["isosurface"]]))
    if "region" in drawn:
        rows += _region_rows(ex, w, apply)
    if "underlay" in drawn:
        rows += _underlay_rows(ex, w, apply)
    return rows


def _underlay_rows(ex: Any, w: Any, apply) -> list:
    """The picture under the lines, and the microscope's controls: the crossed polarisers
    turned together (as a microscope's stage), the sample's thickness, the wavelength."""
    c, o = ex._controls, ex.options
    c["underlay"] = w.Dropdown(options=["none", "pom", "lic"], value=o.underlay or "none",
                               description="under lines")  # fmt: skip
    c["underlay"].observe(
        lambda ch: apply(underlay=None if ch["new"] == "none" else ch["new"]), "value"
    )
    c["underlay_color"] = w.Dropdown(options=["grey", "S", "lambda1"],
                                     value=o.underlay_color or "grey",
                                     description="LIC colour")  # fmt: skip
    c["underlay_color"].observe(
        lambda ch: apply(underlay_color=None if ch["new"] == "grey" else ch["new"]), "value"
    )
    specs = (
        ("polarizer", o.polarizer, 0.0, 180.0, 5.0, "polarisers"),
        ("thickness", o.thickness, 0.1, 10.0, 0.05, "thickness um"),
        ("wavelength", o.wavelength, 400.0, 700.0, 10.0, "lambda nm"),
    )
    rows = [c["underlay"], c["underlay_color"]]
    for name, value, lo, hi, step, label in specs:
        c[name] = w.FloatSlider(value=value, min=lo, max=hi, step=step, description=label,
                                continuous_update=False)  # fmt: skip
        c[name].observe(lambda ch, name=name: apply(**{name: ch["new"]}), "value")
        rows.append(c[name])
    return rows


# A checkbox and a slider share a row of the 360 px panel. Left to flexbox, the slider
# (300 px by default, with an 80 px description) shrinks its track to 0 px: it could
# only be typed into. Both get fixed widths that fit.
_BESIDE = {"width": "90px", "flex": "0 0 auto"}


def _narrow(w: Any) -> dict:
    """A slider's layout beside a checkbox: a short description, a track that stays."""
    return {"layout": w.Layout(width="255px", flex="0 0 auto"),
            "style": {"description_width": "30px"}}  # fmt: skip


def _plane_rows(ex: Any, w: Any, apply) -> list:
    """A checkbox and a position slider per slice plane."""
    from ..render.volume import planes

    c, ctx = ex._controls, ex.pipeline.ctx
    shown = planes(ex.options, ctx)
    rows = []
    for axis, coord in (("x", ctx.x), ("y", ctx.y), ("z", ctx.z)):
        c[f"show_{axis}"] = w.Checkbox(value=axis in shown, description=f"{axis} plane",
                                       indent=False, layout=_BESIDE)  # fmt: skip
        c[axis] = w.FloatSlider(
            value=shown.get(axis, float(coord[0])), min=float(coord[0]), max=float(coord[-1]),
            step=float(coord[1] - coord[0]), description=axis, continuous_update=False,
            readout_format=".3g", **_narrow(w),
        )  # fmt: skip
        c[axis].observe(
            lambda ch, a=axis: apply(**{a: ch["new"]}) if c[f"show_{a}"].value else None, "value"
        )
        c[f"show_{axis}"].observe(
            lambda ch, a=axis: apply(**{a: c[a].value if ch["new"] else None}), "value"
        )
        rows.append(w.HBox([c[f"show_{axis}"], c[axis]]))
    return rows


def _region_rows(ex: Any, w: Any, apply) -> list:
    """Where the lines go: near the defect lines, a slab, or everywhere."""
    c, ctx, o = ex._controls, ex.pipeline.ctx, ex.options
    ln = ctx.l_n
    kind = o.region if isinstance(o.region, str) else str(o.region[0])
    c["region"] = w.Dropdown(
        options=["near-lines", "slab", "all"],
        value=kind if kind != "box" else "all",
        description="region",
    )
    c["near"] = w.FloatSlider(
        value=(o.near or 6 * ln) / ln,
        min=2.0,
        max=20.0,
        step=1.0,
        description="near / l_n",
        continuous_update=False,
    )
    c["slab_axis"] = w.Dropdown(options=["x", "y", "z"], value="z", description="slab axis")
    c["slab_at"] = w.FloatSlider(
        value=0.5, min=0.0, max=1.0, step=0.02, description="slab at", continuous_update=False
    )
    c["slab_width"] = w.FloatSlider(value=0.2, min=0.02, max=1.0, step=0.02,
                                    description="thickness", continuous_update=False)  # fmt: skip

    def region(_change=None):
        values = (c[k].value for k in ("region", "near", "slab_axis", "slab_at", "slab_width"))
        apply(**region_change(ctx, *values))

    for name in ("region", "near", "slab_axis", "slab_at", "slab_width"):
        c[name].observe(region, "value")
    return [c["region"], c["near"], c["slab_axis"], c["slab_at"], c["slab_width"]]


def region_change(ctx: Any, kind: str, near: float, axis: str, at: float, width: float) -> dict:
    """The view changes the region controls ask for.

    Parameters
    ----------
    ctx : FieldContext
        The field's context (its axes and l_n).
    kind : {"near-lines", "slab", "all"}
        Where the lines go.
    near : float
        The near-lines distance in units of l_n.
    axis : {"x", "y", "z"}
        The slab's normal.
    at, width : float
        The slab's centre and thickness as fractions of the field's extent along ``axis``.

    Returns
    -------
    dict
        ``region`` and ``near`` for :meth:`Explorer.set`.
    """
    if kind == "slab":
        lo, hi = {"x": ctx.x, "y": ctx.y, "z": ctx.z}[axis][[0, -1]]
        slab = ("slab", axis, float(lo + at * (hi - lo)), width * (hi - lo))
        return {"region": slab, "near": None}
    return {"region": kind, "near": near * ctx.l_n if kind == "near-lines" else None}
