import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

pytest.importorskip("pyvista")
pytestmark = pytest.mark.render


def _ink(img, background=255):
    """Fraction of pixels that differ from the white background."""
    return float(np.mean(np.any(np.abs(img.astype(int) - background) > 30, axis=-1)))


@pytest.fixture(scope="module")
def disk():
    return datasets.two_defect_disk().isel(t=-1)


def test_plot_topological_image(disk, tmp_path):
    path = tmp_path / "fig.png"
    img = hs.plot(disk, filename=path, window_size=(400, 400)).to_numpy()
    assert img.shape == (400, 400, 3) and path.exists()
    ink = _ink(img)
    assert 0.02 < ink < 0.5  # tubes drawn, not a filled square
    # the picture is mirror-symmetric about the vertical axis (two defects at +-x)
    diff = np.mean(np.abs(img.astype(int) - img[:, ::-1].astype(int)) > 60)
    assert diff < 0.08


def test_methods_differ_and_uniform_is_cluttered(disk):
    imgs = {
        m: hs.plot(disk, m, window_size=(300, 300), fill=False).to_numpy()
        for m in ("uniform", "topological")
    }
    assert _ink(imgs["uniform"]) > 2 * _ink(imgs["topological"])
    filled = _ink(
        hs.plot(disk, "topological", window_size=(300, 300)).to_numpy()
    )  # the default: fill
    assert _ink(imgs["topological"]) < 0.6 * filled < _ink(imgs["uniform"])


def test_glyph_view_and_colour_by(disk):
    g = hs.plot(disk, "glyphs", window_size=(300, 300)).to_numpy()
    assert _ink(g) > 0.02
    a = disk.hyperseed.plot(window_size=(300, 300), color_by="lambda1").to_numpy()
    b = disk.hyperseed.plot(window_size=(300, 300), color_by="c_p").to_numpy()
    assert np.mean(np.abs(a.astype(int) - b.astype(int)) > 30) > 0.005


def test_comparison_panels(disk, tmp_path):
    img = hs.plot_comparison(disk, panel_size=250, filename=tmp_path / "cmp.png").to_numpy()
    assert img.shape == (250, 1000, 3)
    inks = [_ink(img[:, 250 * i : 250 * (i + 1)]) for i in range(4)]
    assert all(i > 0.01 for i in inks)  # every panel drawn (glyphs included)


def test_bad_view_option(disk):
    with pytest.raises(TypeError, match="unexpected keyword"):
        hs.plot(disk, colour="red")
    with pytest.raises(hs.ParameterError, match="method"):
        hs.plot(disk, "spiral")


def _tube_pictures(meshes, size, camera, clim):
    """Screenshots of tube meshes drawn alike (white, smooth-shaded, coloured by lambda1)."""
    import pyvista as pv

    from hyperseed_nb.render.figure import render_environment

    imgs = []
    for mesh in meshes:
        with render_environment():
            p = pv.Plotter(off_screen=True, window_size=(size, size))
        p.set_background("white")
        p.add_mesh(
            mesh,
            scalars="lambda1",
            cmap="viridis",
            clim=clim,
            show_scalar_bar=False,
            smooth_shading=True,
        )
        camera(p)
        imgs.append(p.screenshot(return_img=True))
        p.close()
    return imgs


def _differ(a, b):
    """Fraction of pixels that change visibly."""
    return np.mean(np.any(np.abs(a.astype(int) - b.astype(int)) > 40, axis=-1))


def test_adaptive_rings_draw_the_same_picture(disk):
    """Tubes with adaptive rings look like tubes with a ring at every traced point."""
    from hyperseed_nb.render.geometry import elliptic_tubes

    lines = disk.hyperseed.hyperstreamlines(spacing=0.06)
    meshes = [elliptic_tubes(lines, spacing=0.06, tolerance=tol) for tol in (0.0, None)]
    imgs = _tube_pictures(meshes, 500, lambda p: p.view_xy(), (0.3, 0.8))
    assert meshes[1].n_points < 0.5 * meshes[0].n_points
    assert _ink(imgs[0]) > 0.05
    assert _differ(*imgs) < 0.005  # under half a percent of the pixels change visibly


@pytest.mark.slow  # the uniform method's 3,661 lines, drawn twice
def test_pixel_sized_tubes_draw_the_same_picture():
    """A static figure's tubes are only as fine as its pixels show: far fewer vertices
    on a dense figure, the same picture (and the figures use them)."""
    from hyperseed_nb.pipeline import stages_of
    from hyperseed_nb.render.geometry import elliptic_tubes, tube_scale
    from hyperseed_nb.render.planar import pixel_size, set_camera

    ds = datasets.many_defect_square().isel(t=-1)
    pipe = stages_of(ds)
    lines = ds.hyperseed.hyperstreamlines(spacing=pipe.ctx.default_spacing, method="uniform")
    scale = tube_scale(lines, pipe.ctx.default_spacing)
    meshes = [
        elliptic_tubes(lines, scale=scale, pixel=px) for px in (None, pixel_size(pipe.ctx, 400))
    ]
    imgs = _tube_pictures(meshes, 400, lambda p: set_camera(p, pipe.ctx), (0.4, 0.75))
    assert meshes[1].n_points < 0.5 * meshes[0].n_points
    assert _ink(imgs[0]) > 0.5
    assert _differ(*imgs) < 0.01
    with pytest.raises(hs.ParameterError, match="pixel"):
        elliptic_tubes(lines, scale=scale, pixel=-1.0)


@pytest.mark.parametrize("size", [(-5, -5), (0, 300), (300, 10**6), (300.5, 300), "big", (300,)])
def test_window_sizes_are_checked_before_rendering(disk, size):
    with pytest.raises(hs.ParameterError, match="pixels"):
        hs.plot(disk, window_size=size)


def test_cli_size_out_of_range_exits_2(tmp_path, capsys):
    from hyperseed_nb.cli import main

    with pytest.raises(SystemExit) as e:
        main(["render", str(tmp_path / "f.nc"), "-o", str(tmp_path / "d.png"), "--size", "-5"])
    assert e.value.code == 2 and "16-8192" in capsys.readouterr().err


def test_binder_apt_txt_lists_the_rendering_libraries_ci_installs():
    """repo2docker installs apt.txt; without the GL/EGL runtime `import vtk` fails on
    Binder (libGL.so.1). .ci/run installs the same list."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    listed = {line.strip() for line in (root / "apt.txt").read_text().splitlines()} - {""}
    listed = {p for p in listed if not p.startswith("#")}
    assert {"libgl1", "libegl1", "libegl-mesa0", "libgl1-mesa-dri", "libosmesa6"} <= listed
    assert "$(grep -v '^#' apt.txt)" in (root / ".ci" / "run").read_text()
    # and postBuild compiles the kernels into the image (an executable script)
    post = root / "postBuild"
    assert post.stat().st_mode & 0o111 and "hyperseed-nb warmup" in post.read_text()


R1, R0 = 0.1, 0.25


def _escaped_vortex(n=96):
    """A +1 vortex escaped into the third dimension: n is along z within r1 of the centre
    and tilts into the plane by r0, so |n_xy| = sin(theta), theta rising linearly."""
    x = np.linspace(0.0, 1.0, n)
    X, Y = np.meshgrid(x, x)
    r, phi = np.hypot(X - 0.5, Y - 0.5), np.arctan2(Y - 0.5, X - 0.5)
    theta = 0.5 * np.pi * np.clip((r - R1) / (R0 - R1), 0.0, 1.0)
    director = np.stack(
        [np.sin(theta) * -np.sin(phi), np.sin(theta) * np.cos(phi), np.cos(theta)], -1
    )
    return hs.from_director(director, S=0.6, x=x, y=x, l_n=0.02), r, theta


def test_out_of_plane_regions_are_shaded_under_the_lines():
    """Where n is within ~6 degrees of z no in-plane line exists; the figure shades that
    disk instead of leaving a gap that looks like a failed placement, and the lines stop
    at its edge."""
    from hyperseed_nb.field.eigen import IN_PLANE_MIN
    from hyperseed_nb.pipeline import stages_of
    from hyperseed_nb.render.planar import OUT_OF_PLANE_COLOUR

    ds, r, theta = _escaped_vortex()
    part = stages_of(ds).trace_field(0).in_plane_part()
    np.testing.assert_allclose(part, np.sin(theta), atol=1e-9)
    radius = R1 + (R0 - R1) * np.arcsin(IN_PLANE_MIN) / (0.5 * np.pi)  # |n_xy| = 0.1
    lines = ds.hyperseed.hyperstreamlines(spacing=0.04)
    assert np.min(np.hypot(lines.points[:, 0] - 0.5, lines.points[:, 1] - 0.5)) > 0.8 * radius
    grey = tuple(int(OUT_OF_PLANE_COLOUR[i : i + 2], 16) for i in (1, 3, 5))
    shaded = hs.plot(ds, window_size=(400, 400), show_defects=False).to_numpy()
    plain = hs.plot(
        ds, window_size=(400, 400), show_defects=False, show_out_of_plane=False
    ).to_numpy()
    share = lambda im: np.mean(np.all(np.abs(im.astype(int) - grey) < 12, axis=-1))  # noqa: E731
    # the disk's share of the picture (the field fills 1 / 1.04 of its height)
    disk = np.pi * (radius / 1.04) ** 2
    assert 0.8 * disk < share(shaded) - share(plain) < 1.2 * disk
    assert share(plain) < 0.2 * disk  # (tube edges blended with white come near the grey)


def test_a_figure_shows_itself_and_saves_by_extension(disk, tmp_path):
    fig = hs.plot(disk, window_size=(240, 240))
    png = fig._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and "Figure" in repr(fig)
    assert fig.to_numpy().shape == (240, 240, 3) and fig.plotter is fig.plotter
    for ext in ("png", "svg", "pdf", "html"):
        assert fig.save(tmp_path / f"f.{ext}").stat().st_size > 1000
    svg = (tmp_path / "f.svg").read_text()
    assert svg.count("<path") > 300 and "<image" not in svg  # true vectors, no bitmap
    assert (tmp_path / "f.pdf").read_bytes()[:4] == b"%PDF"
    with pytest.raises(hs.ParameterError, match=r"\.png, \.svg, \.pdf or \.html"):
        fig.save(tmp_path / "f.bmp")


def test_plot_of_results_the_user_holds(disk, tmp_path):
    lines = disk.hyperseed.hyperstreamlines(spacing=0.04)
    assert lines.settings.spacing == 0.04 and lines.context.l_n == disk.attrs["l_n"]
    alone = hs.plot(lines, window_size=(200, 200))
    over = hs.plot([lines, disk.hyperseed.defects(), disk.hyperseed.template()],
                   window_size=(200, 200))  # fmt: skip
    assert _ink(alone.to_numpy()) > 0.02 and _ink(over.to_numpy()) >= _ink(alone.to_numpy())
    over.save(tmp_path / "o.svg")
    assert (tmp_path / "o.svg").read_text().count("<path") > 300
    with pytest.raises(hs.FieldTypeError, match="Hyperstreamlines"):
        hs.plot([1, 2])
