"""What a view shows: one options object for 2-D and 3-D fields, with one set of defaults.

A field's stages read the options by name; those that only one dimension draws
(slice planes in 3-D, the out-of-plane shading in 2-D) are refused by the other
when they are set, so nothing is dropped silently.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

from .._validation import check_choice, check_positive
from ..errors import ParameterError
from ..seeding import METHODS
from ..seeding.placement import Placement, check_keywords
from ..seeding.region3d import Region

GLYPHS = "glyphs"  # the tensor-glyph view (not a seeding method)
COLOR_BY = ("lambda1", "lambda2", "lambda3", "S", "c_l", "c_p", "biaxiality")
SLICE_CONTENT = ("lines", "glyphs", "none")
UNDERLAYS = (None, "pom", "lic")
UNDERLAY_COLORS = (None, "S", "lambda1")
PLANE_ONLY = ("show_out_of_plane", "glyph_overlay")
VOLUME_ONLY = ("slices", "slice_content", "isosurface", "tube_radius", "region", "near")


def view_methods() -> tuple[str, ...]:
    """The seeding methods of the registry, and the glyph view."""
    return (*METHODS, GLYPHS)


@dataclass(frozen=True)
class View:
    """What a figure or the explorer shows. Lengths are in units of x.

    Attributes
    ----------
    method : str
        A seeding method ("topological", "uniform", "boundary", "random", "evenly") or
        "glyphs" (tensor glyphs instead of lines; 2-D, and the planes of a 3-D view).
    spacing, fill, vertex_radius, edge_ratio, rng
        The placement (:class:`~hyperseed_nb.seeding.placement.Placement`): l_s (default
        2 l_n), the gap fill (default: on for "topological"), r_v, the edge ratio, the
        random seed.
    tube_scale : float
        Hyperstreamline tube size, relative to the dimension's natural width (the widest
        tube 0.8 l_s across in 2-D, 0.4 l_s in 3-D, where lines cross in depth).
    color_by : str
        The tubes' colour: "lambda1" (major eigenvalue of D), "lambda2", "lambda3",
        "S", "c_l", "c_p" or "biaxiality".
    show_lines, show_defects, show_template, show_seeds, show_outline, show_trails : bool
        Draw the hyperstreamlines; the defects (points by charge, or disclination lines
        by beta); the template; the seed points; the domain outline (or the box); the
        defects' paths up to the snapshot shown.
    sides : int
        Vertices per tube cross-section.
    show_out_of_plane, glyph_overlay : bool
        2-D: shade where n leaves the plane; glyphs over the lines.
    slices : dict or None
        3-D: slice planes by axis, e.g. ``{"z": 0.5}``; default the three back walls;
        ``{}`` for none.
    slice_content : {"lines", "glyphs", "none"}
        3-D: what each slice plane carries.
    isosurface : float or None
        3-D: the translucent surface S = this value.
    tube_radius : float or None
        3-D: the disclination tubes' radius (default 0.6 l_n).
    region, near
        3-D: where the hyperstreamlines go (:class:`~hyperseed_nb.seeding.region3d.Region`).
    underlay : {None, "pom", "lic"}
        A picture under the lines (on a 3-D view's slice planes): the view between crossed
        polarisers, or a LIC texture of the director.
    underlay_color : {None, "S", "lambda1"}
        A LIC underlay coloured by the order S or the major eigenvalue of D (viridis, the
        texture as brightness); grey by default.
    thickness, wavelength, polarizer : float
        The crossed-polariser picture's sample thickness (micrometres; the default is a
        half-wave film at 550 nm for n_e - n_o = 0.2), wavelength (nm), and the angle of
        the polariser (degrees; the analyser crossed with it: rotating both together, as
        a microscope's stage does).
    """

    method: str = "topological"
    spacing: float | None = None
    fill: bool | None = None
    vertex_radius: float | None = None
    edge_ratio: float = 2.0
    rng: int = 0
    tube_scale: float = 1.0
    color_by: str = "lambda1"
    show_lines: bool = True
    show_defects: bool = True
    show_template: bool = False
    show_seeds: bool = False
    show_outline: bool = True
    show_trails: bool = False
    sides: int = 12
    show_out_of_plane: bool = True
    glyph_overlay: bool = False
    underlay: str | None = None
    underlay_color: str | None = None
    thickness: float = 1.375
    wavelength: float = 550.0
    polarizer: float = 0.0
    slices: dict | None = None
    slice_content: str = "lines"
    isosurface: float | None = None
    tube_radius: float | None = None
    region: Any = "near-lines"
    near: float | None = None

    def __post_init__(self) -> None:
        check_choice(self.method, view_methods(), name="method")
        check_choice(self.color_by, COLOR_BY, name="color_by")
        check_choice(self.slice_content, SLICE_CONTENT, name="slice_content")
        check_positive(self.edge_ratio, name="edge_ratio")
        check_positive(self.tube_scale, name="tube_scale")
        check_positive(self.spacing, name="spacing", allow_none=True)
        check_positive(self.vertex_radius, name="vertex_radius", allow_none=True)
        check_positive(self.isosurface, name="isosurface", allow_none=True)
        check_positive(self.tube_radius, name="tube_radius", allow_none=True)
        check_choice(self.underlay, UNDERLAYS, name="underlay")
        check_choice(self.underlay_color, UNDERLAY_COLORS, name="underlay_color")
        check_positive(self.thickness, name="thickness (micrometres)")
        check_positive(self.wavelength, name="wavelength (nm)")
        if self.slices is not None and (
            not isinstance(self.slices, dict) or set(self.slices) - {"x", "y", "z"}
        ):
            raise ParameterError(
                f"slices is a dict of axis -> coordinate, e.g. {{'z': 0.5}}; got {self.slices!r}."
            )
        if Region.of(self.region, distance=self.near).kind == "planes":
            raise ParameterError(
                "in a 3-D view the planes are the slices (slices={...}); choose region "
                "'near-lines', a slab, a box or 'all' for the 3-D lines."
            )

    @classmethod
    def of(cls, **options: Any) -> View:
        """Options from keywords; an unknown keyword is a TypeError naming the closest."""
        if "hyperstreamlines" in options:
            raise TypeError(
                "the view option hyperstreamlines= is now show_lines= (the disclination lines "
                "of a 3-D field are show_defects=, as point defects are in 2-D)."
            )
        check_keywords(options, cls.names(), "The view")
        return cls(**options)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The names of the view options."""
        return tuple(f.name for f in fields(cls))

    def changed(self, **changes: Any) -> View:
        """A copy with ``changes``, checked (the original is left as it was)."""
        check_keywords(changes, self.names(), "The view")
        return replace(self, **changes)

    def given(self) -> set[str]:
        """The names set to something else than the default."""
        base = View()
        return {n for n in self.names() if getattr(self, n) != getattr(base, n)}

    def refuse(self, names: tuple[str, ...], kind: str) -> View:
        """The view, or an error naming the options set here that a ``kind`` field does not
        draw."""
        bad = sorted(self.given() & set(names))
        if bad:
            raise ParameterError(f"view option(s) {bad} do not apply to a {kind} field; drop them.")
        return self

    def placement(self, *, method: str | None = None) -> Placement:
        """The lines' placement this view asks for (``method`` for a glyph view's planes)."""
        m = method or self.method
        return Placement(
            method="topological" if m == GLYPHS else m, spacing=self.spacing, fill=self.fill,
            vertex_radius=self.vertex_radius, edge_ratio=self.edge_ratio, rng=self.rng,
            region=Region.of(self.region, distance=self.near),
        )  # fmt: skip
