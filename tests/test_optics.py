"""Crossed polarisers by Jones calculus: the textbook cases, brushes and an independent
reference."""

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets

from .jones_reference import reference_pom

pytest.importorskip("colour")
X = np.linspace(0.0, 1.0, 32)
HALF_WAVE_UM = 0.55 / 2 / 0.2  # (n_e - n_o) d = lambda / 2 at 550 nm, n_e - n_o = 0.2


def _uniform(angle, S=0.6):
    n = np.stack([np.full((32, 32), np.cos(angle)), np.full((32, 32), np.sin(angle))], -1)
    return hs.from_director(n, S=S, x=X, y=X, l_n=0.05)


def test_uniform_half_wave_films():
    assert float(_uniform(np.pi / 4).hyperseed.pom(HALF_WAVE_UM).mean()) == pytest.approx(1.0)
    assert float(_uniform(0.0).hyperseed.pom(HALF_WAVE_UM).max()) < 1e-12
    # rotating the crossed polarisers together by 45 degrees darkens the 45-degree film
    img = _uniform(np.pi / 4).hyperseed.pom(HALF_WAVE_UM, polarizer=45.0, analyzer=135.0)
    assert float(img.max()) < 1e-12
    assert img.dims == ("y", "x") and img.attrs["thickness_um"] == HALF_WAVE_UM


def test_michel_levy_colours():
    grey = _uniform(np.pi / 4).hyperseed.pom(0.25 / 0.2, color=True).values[5, 5]
    red = _uniform(np.pi / 4).hyperseed.pom(0.53 / 0.2, color=True).values[5, 5]
    assert grey.min() > 0.85  # 250 nm of retardance: near white
    assert red[1] < 0.1 < min(red[0], red[2]) and red[1] == red.min()  # first-order red
    plate = _uniform(0.0).hyperseed.pom(0.5, color=True, waveplate="full").values[5, 5]
    assert plate[1] == plate.min()  # a film along the polariser shows the plate's red


def test_mauguin_twisted_cell():
    z = np.linspace(0.0, 1.0, 40)
    Z = z[:, None, None] * np.ones((1, 8, 8))
    d = np.stack([np.cos(0.5 * np.pi * Z), np.sin(0.5 * np.pi * Z), 0 * Z], -1)
    Q = 0.6 * (d[..., :, None] * d[..., None, :] - np.eye(3) / 3)
    cell = hs.from_arrays(Q, x=X[:8], y=X[:8], z=z, l_n=0.05)
    assert float(cell.hyperseed.pom(20.0).mean()) > 0.99  # many waves: guided through 90 deg
    side = cell.hyperseed.pom(20.0, axis="x")
    assert side.dims == ("z", "y")


def _brushes(img, ds, centre, radius):
    """Dark brushes on a circle about a defect: runs below a tenth of the circle's max."""
    t = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    px, py = centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t)
    v = img.interp(x=("s", px), y=("s", py)).values
    dark = v < 0.1 * np.nanmax(v)
    return int(np.sum(dark & ~np.roll(dark, 1)))


@pytest.mark.parametrize("charges", [(0.5, 0.5), (1.0, -1.0)])
def test_four_k_dark_brushes_around_each_defect(charges):
    pos = [(0.3, 0.5), (0.7, 0.5)]
    ds = datasets.analytic_defects(pos, list(charges), n=128, l_n=0.01)
    img = ds.hyperseed.pom(HALF_WAVE_UM)
    for p, k in zip(pos, charges):
        assert _brushes(img, ds, p, 0.08) == 4 * abs(k)


def test_against_an_independent_jones_product():
    ds = datasets.two_defect_disk().isel(t=-1)
    for thickness, pol in ((HALF_WAVE_UM, 0.0), (3.3, 20.0)):
        img = ds.hyperseed.pom(thickness, polarizer=pol, analyzer=pol + 90.0).values
        Q = ds["Q"].values[None]
        ref = reference_pom(Q, ds["mask"].values[None], 2, 0, 1, thickness, 550.0, 1.5, 1.7,
                            pol, pol + 90.0)  # fmt: skip
        d = ds.hyperseed.defects()
        X_, Y_ = np.meshgrid(ds.x.values, ds.y.values)
        far = np.min(np.hypot(X_[..., None] - d.positions[:, 0], Y_[..., None] - d.positions[:, 1]),
                     axis=-1) > 3 * ds.attrs["l_n"]  # fmt: skip
        ok = far & np.isfinite(ref)
        assert np.nanmax(np.abs(img[ok] - ref[ok])) < 0.02
        assert np.isnan(img[~ds["mask"].values]).all()
    # a 3-D field, tilted directors, light along y
    pair = datasets.wedge_pair(n=24)
    img = pair.hyperseed.pom(5.0, axis="y").values
    Q = np.moveaxis(pair["Q"].values, 1, 0)
    ref = reference_pom(Q, np.ones(Q.shape[:3], bool), 1, 0, 2, 5.0, 550.0, 1.5, 1.7, 0.0, 90.0)
    assert np.nanmedian(np.abs(img - ref)) < 0.02


def test_bad_optics_are_refused():
    ds = _uniform(0.3)
    with pytest.raises(hs.ParameterError, match="nm"):
        ds.hyperseed.pom(1.0, wavelength=0.55)
    with pytest.raises(hs.ParameterError, match="along z"):
        ds.hyperseed.pom(1.0, axis="x")
    with pytest.raises(hs.ParameterError, match="waveplate"):
        ds.hyperseed.pom(1.0, waveplate="quarter")
    with pytest.raises(hs.ParameterError, match="thickness"):
        ds.hyperseed.pom(-1.0)


def test_a_time_series_gives_a_movie_stack():
    series = datasets.many_defect_square()
    img = series.hyperseed.pom(HALF_WAVE_UM)
    assert img.dims == ("t", "y", "x") and img.sizes["t"] == series.sizes["t"]


def test_pom_and_lic_under_the_lines(tmp_path):
    pytest.importorskip("pyvista")
    ds = datasets.two_defect_disk().isel(t=-1)
    plain = hs.plot(ds, window_size=(160, 160)).to_numpy().astype(int)
    pom = hs.plot(ds, underlay="pom", window_size=(160, 160))
    assert "underlay" in pom.meshes and np.mean(np.abs(pom.to_numpy() - plain) > 40) > 0.05
    lic = hs.plot(datasets.wedge_pair(n=24), underlay="lic", show_lines=False,
                  window_size=(160, 160))  # fmt: skip
    assert {"underlay_x", "underlay_y", "underlay_z"} <= set(lic.meshes)  # on the planes
    from hyperseed_nb.cli import main

    ds.to_netcdf(tmp_path / "f.nc")
    assert main(["render", str(tmp_path / "f.nc"), "-o", str(tmp_path / "p.png"), "--pom",
                 "1.375", "--polarizer", "30", "--size", "120"]) == 0  # fmt: skip
    assert (tmp_path / "p.png").stat().st_size > 1000
    with pytest.raises(hs.ParameterError, match="underlay"):
        hs.plot(ds, underlay="dic")


def test_a_crossed_polariser_movie(tmp_path):
    pytest.importorskip("imageio")
    from hyperseed_nb.cli import main

    datasets.many_defect_square().to_netcdf(tmp_path / "sq.nc")
    out = tmp_path / "pom.gif"
    assert main(["movie", str(tmp_path / "sq.nc"), "-o", str(out), "--pom", "1.375"]) == 0
    import imageio.v2 as imageio

    frames = imageio.mimread(out)
    assert len(frames) == 4 and np.ptp(np.asarray(frames[0], float)) > 100


def test_a_movie_into_a_folder_or_an_unwritable_place_is_an_error(tmp_path, capsys):
    pytest.importorskip("imageio")
    from hyperseed_nb.cli import main

    datasets.many_defect_square().to_netcdf(tmp_path / "sq.nc")
    (tmp_path / "dir").mkdir()
    for target in (tmp_path / "dir", tmp_path / "dir.gif", "/proc/nope/run.gif"):
        if str(target).endswith("dir.gif"):
            target.mkdir()
        rc = main(["movie", str(tmp_path / "sq.nc"), "-o", str(target), "--pom", "1.375"])
        err = capsys.readouterr()
        assert rc == 2 and "wrote" not in err.out and "error" in err.err
