import numpy as np
import pytest
import xarray as xr

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.io import open_field


@pytest.fixture(scope="module")
def field():
    return datasets.analytic_defects([(0.3, 0.5), (0.7, 0.5)], [0.5, -0.5], n=40, disk=True)


def test_netcdf_roundtrip_with_Q_and_components(field, tmp_path):
    pytest.importorskip("netCDF4")
    f = field.copy()
    f["mask"] = f["mask"].astype("int8")  # netCDF has no bool
    f.attrs = {"l_n": 0.02}
    f.to_netcdf(tmp_path / "q.nc")
    back = open_field(tmp_path / "q.nc")
    np.testing.assert_allclose(back["Q"].values, field["Q"].values)
    assert back["mask"].dtype == bool and back.attrs["l_n"] == 0.02
    Q = field["Q"].values
    comps = xr.Dataset(
        {
            n: (("y", "x"), Q[..., i, j])
            for n, (i, j) in {
                "Qxx": (0, 0),
                "Qxy": (0, 1),
                "Qxz": (0, 2),
                "Qyy": (1, 1),
                "Qyz": (1, 2),
            }.items()
        },
        coords={"x": field.x, "y": field.y},
    )
    comps.to_netcdf(tmp_path / "c.nc")
    back = open_field(tmp_path / "c.nc", l_n=0.02)
    np.testing.assert_allclose(back["Q"].values, Q, atol=1e-15)
    # Q stored as (x, y, i, j) is put in the convention's order
    f2 = xr.Dataset(
        {"Q": (("x", "y", "i", "j"), np.swapaxes(Q, 0, 1))}, coords={"x": field.x, "y": field.y}
    )
    f2.to_netcdf(tmp_path / "xy.nc")
    np.testing.assert_allclose(open_field(tmp_path / "xy.nc")["Q"].values, Q)


def test_vtk_roundtrip(field, tmp_path):
    pv = pytest.importorskip("pyvista")
    Q = field["Q"].values
    ny, nx = Q.shape[:2]
    h = float(field.x[1] - field.x[0])
    img = pv.ImageData(dimensions=(nx, ny, 1), spacing=(h, h, 1), origin=(0, 0, 0))
    img.point_data["Q"] = Q.reshape(-1, 9)
    img.save(tmp_path / "q.vti")
    back = open_field(tmp_path / "q.vti", l_n=0.02)
    np.testing.assert_allclose(back["Q"].values, Q, atol=1e-12)
    np.testing.assert_allclose(back.x.values, field.x.values, atol=1e-12)
    assert len(back.hyperseed.defects()) == 2


def test_openqmin_text(field, tmp_path):
    Q = field["Q"].values
    ny, nx = Q.shape[:2]
    rows = []
    for i in range(ny):
        for j in range(nx):
            t = 0 if field["mask"].values[i, j] else 1  # open-Qmin: > 0 is an object site
            q = Q[i, j]
            rows.append([j, i, 0, q[0, 0], q[0, 1], q[0, 2], q[1, 1], q[1, 2], t, 0.5])
    np.savetxt(tmp_path / "cfg.txt", np.array(rows))
    back = open_field(tmp_path / "cfg.txt", lattice_spacing=1 / 39, l_n=0.02)
    m = field["mask"].values
    np.testing.assert_array_equal(back["mask"].values, m)
    np.testing.assert_allclose(back["Q"].values[m], Q[m], atol=1e-12)
    assert len(back.hyperseed.defects()) == 2


def test_bad_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        open_field(tmp_path / "missing.nc")
    (tmp_path / "x.xyz").write_text("1 2 3")
    with pytest.raises(hs.FieldError, match="unknown field file type.*Supported formats"):
        open_field(tmp_path / "x.xyz")
    (tmp_path / "short.txt").write_text("0 0 0 1 2\n")
    with pytest.raises(hs.FieldError, match=r"short.txt, line 1: 5 columns; expected 10"):
        open_field(tmp_path / "short.txt")
    pytest.importorskip("netCDF4")
    xr.Dataset({"P": ("x", np.zeros(3))}).to_netcdf(tmp_path / "p.nc")
    with pytest.raises(hs.FieldError, match="Qxx, Qxy"):
        open_field(tmp_path / "p.nc")


# ---------------------------------------------------------------- open-Qmin sets


def _cube(field, nz=3):
    h = float(field.x[1] - field.x[0])
    Q = np.stack([field["Q"].values] * nz)
    inside = np.broadcast_to(field["mask"].values, Q.shape[:3]).copy()
    inside[0, 18:22, 18:22] = False  # an object in the bottom plane only
    return xr.Dataset(
        {"Q": (("z", "y", "x", "i", "j"), Q), "mask": (("z", "y", "x"), inside)},
        coords={"x": field.x, "y": field.y, "z": h * np.arange(nz)},
    )


def test_openqmin_multirank_snapshots(field, tmp_path):
    h = float(field.x[1] - field.x[0])
    for it in (100, 250):
        files = hs.io.write_openqmin(field, tmp_path / f"run_t{it}", ranks=(2, 3, 1))
        assert len(files) == 6
    # one rank file: that snapshot, every rank stitched together
    one = hs.open(tmp_path / "run_t100_x1y2z0.txt", lattice_spacing=h, l_n=0.02)
    assert one["Q"].dims == ("t", "y", "x", "i", "j") and one.t.values.tolist() == [100]
    m = field["mask"].values
    np.testing.assert_array_equal(one["mask"].values, m)
    np.testing.assert_allclose(one["Q"].values[0][m], field["Q"].values[m], atol=1e-8)
    np.testing.assert_allclose(one.x.values, field.x.values, atol=1e-12)
    # the prefix: every snapshot, in order
    both = hs.open(tmp_path / "run", lattice_spacing=h, l_n=0.02)
    assert both.t.values.tolist() == [100, 250] and both.attrs["t_units"] == "iteration"
    assert len(both.isel(t=1).hyperseed.defects()) == 2
    # one rank file with snapshots=True: the whole series
    assert hs.open(tmp_path / "run_t250_x0y0z0.txt", snapshots=True).sizes["t"] == 2


def test_openqmin_3d_lattice_and_zslice(field, tmp_path):
    h = float(field.x[1] - field.x[0])
    cube = _cube(field)
    hs.io.write_openqmin(cube, tmp_path / "cube", ranks=(1, 1, 3))
    ds = hs.open(tmp_path / "cube_x0y0z2.txt", lattice_spacing=h, l_n=0.02)
    assert ds["Q"].dims == ("z", "y", "x", "i", "j") and ds.sizes["z"] == 3
    np.testing.assert_array_equal(ds["mask"].values, cube["mask"].values)
    assert ds["site_type"].values.min() == -1
    assert "rings" in repr(ds.hyperseed.template())  # the 3-D template of the lattice
    mid = hs.io.zslice(ds)
    assert mid["Q"].dims == ("y", "x", "i", "j") and mid.attrs["z_slice"] == pytest.approx(h)
    assert len(mid.hyperseed.defects()) == 2
    bottom = hs.io.zslice(ds, z=0.0)
    assert not bottom["mask"].values[18:22, 18:22].any()
    assert mid["mask"].values[18:22, 18:22].all()
    with pytest.raises(hs.ParameterError, match="index"):
        hs.io.zslice(ds, index=7)
    assert "mask" in ds and ds.sizes["z"] == 3  # the user's Dataset is unchanged
    # the full lattice: the two point defects stacked in z are two wedge lines
    lines = ds.hyperseed.defects()
    assert len(lines) == 2 and set(lines.kind) == {"open"}
    assert sorted(np.round(lines.mean_beta / 90).astype(int).tolist()) == [0, 2]


def test_openqmin_lattice_skip_and_plain_file(field, tmp_path):
    Q = field["Q"].values
    rows = [
        [2 * j, 2 * i, 0, *Q[i, j][[0, 0, 0, 1, 1], [0, 1, 2, 1, 2]], 0, 0.5]
        for i in range(Q.shape[0])
        for j in range(Q.shape[1])
    ]
    np.savetxt(tmp_path / "skip.dat", np.array(rows))
    ds = hs.open(tmp_path / "skip.dat", lattice_spacing=0.5)
    assert ds.attrs["lattice_stride"] == 2
    np.testing.assert_allclose(ds.x.values, np.arange(Q.shape[1]))  # 0.5 * 2 * j
    np.testing.assert_allclose(ds["Q"].values, Q, atol=1e-12)


def test_openqmin_malformed(field, tmp_path):
    files = hs.io.write_openqmin(field, tmp_path / "bad", ranks=(2, 2, 1))
    lines = files[1].read_text().splitlines()
    # a truncated line
    broken = lines[:6] + ["\t".join(lines[6].split("\t")[:7])] + lines[7:]
    files[1].write_text("\n".join(broken) + "\n")
    with pytest.raises(hs.FieldError, match=r"bad_x0y1z0.txt, line 7: 7 columns where"):
        hs.open(files[0])
    # words in a number column
    files[1].write_text("\n".join(lines[:3] + ["0 1 2 a b c d e 0 0"] + lines[4:]) + "\n")
    with pytest.raises(hs.FieldError, match=r"bad_x0y1z0.txt, line 4: not numbers"):
        hs.open(files[0])
    # a missing rank file
    files[1].unlink()
    with pytest.raises(hs.FieldError, match=r"missing: bad_x0y1z0.txt"):
        hs.open(files[0])
    # a hole in the lattice (lines missing): not uniform, named by axis
    full = tmp_path / "hole.txt"
    keep = [r for r in files[0].read_text().splitlines() if r.split("\t")[0] != "3"]
    full.write_text("\n".join(keep) + "\n")
    with pytest.raises(hs.FieldError, match=r"hole.txt: the lattice is not uniform along x"):
        hs.open(full)
    # sites missing from a block
    part = tmp_path / "part.txt"
    part.write_text("\n".join(files[0].read_text().splitlines()[:-5]) + "\n")
    with pytest.raises(hs.FieldError, match=r"part.txt: 5 of .* lattice sites are missing"):
        hs.open(part)
    # the same site twice
    dup = tmp_path / "dup.txt"
    first = next(r for r in files[0].read_text().splitlines() if not r.startswith("#"))
    dup.write_text(files[0].read_text() + first + "\n")
    with pytest.raises(hs.FieldError, match="more than once"):
        hs.open(dup)
    # non-integer sites
    frac = tmp_path / "frac.txt"
    frac.write_text("0.5 0 0 0.1 0 0 -0.05 0 0 0.1\n1 0 0 0.1 0 0 -0.05 0 0 0.1\n")
    with pytest.raises(hs.FieldError, match="not a lattice position"):
        hs.open(frac)
    with pytest.raises(FileNotFoundError, match="rank files"):
        hs.open(tmp_path / "nothing_here")


# ---------------------------------------------------------------- round trips


def test_netcdf_zarr_roundtrip_keeps_attrs(tmp_path):
    ds = datasets.two_defect_disk()
    ds.attrs["notes"] = {"run": 3, "ok": True}  # not storable in netCDF as is
    ds.attrs["flag"] = True
    before = ds.copy(deep=True)
    paths = [tmp_path / "f.nc"]
    if pytest.importorskip("zarr"):
        paths.append(tmp_path / "f.zarr")
    for p in paths:
        hs.write_field(ds, p)
        back = hs.open(p)
        xr.testing.assert_allclose(back["Q"], ds["Q"])
        np.testing.assert_array_equal(back["mask"].values, ds["mask"].values)
        assert back["mask"].dtype == bool
        for k, v in ds.attrs.items():
            if k == "flag":
                assert back.attrs[k] == 1
            elif isinstance(v, np.ndarray):
                np.testing.assert_array_equal(back.attrs[k], v)
            else:
                assert back.attrs[k] == v, k
    xr.testing.assert_identical(ds, before)  # nothing changed in place


def test_vti_roundtrip_field_and_meshes(tmp_path):
    pytest.importorskip("pyvista")
    ds = datasets.two_defect_disk()
    paths = hs.write_field(ds, tmp_path / "f.vti")
    assert [p.name for p in paths] == [f"f_{k:04d}.vti" for k in range(ds.sizes["t"])]
    back = hs.open(paths[-1])
    np.testing.assert_allclose(back["Q"].values, ds["Q"].values[-1], atol=1e-12)
    np.testing.assert_array_equal(back["mask"].values, ds["mask"].values)
    assert back.attrs["l_n"] == ds.attrs["l_n"] and back.attrs["domain"] == "disk"
    snap = ds.isel(t=-1)
    lines = snap.hyperseed.hyperstreamlines(spacing=0.05)
    from hyperseed_nb.render.geometry import box_glyphs, elliptic_tubes

    tubes = elliptic_tubes(lines, spacing=0.05)
    glyphs = box_glyphs(np.array([[0.0, 0.0], [0.1, 0.2]]), snap["Q"].values[:2, 0], scale=0.02)
    written = hs.io.write_vtk(
        {
            "lines": lines,
            "tubes": tubes,
            "glyphs": glyphs,
            "defects": snap.hyperseed.defects(),
            "template": snap.hyperseed.template(),
            "field": snap,
        },
        tmp_path / "out",
    )
    import pyvista as pv

    names = sorted(p.name for p in written)
    assert names == sorted(
        ["lines.vtp", "tubes.vtp", "glyphs.vtp", "defects.vtp", "template.vtp", "field.vti"]
    )
    L = pv.read(tmp_path / "out" / "lines.vtp")
    assert L.n_points == lines.n_points and L.n_lines == len(lines)
    np.testing.assert_allclose(L.point_data["lambda1"], lines.eigenvalues[:, 0])
    T = pv.read(tmp_path / "out" / "tubes.vtp")
    assert T.n_points == tubes.n_points and "lambda1" in T.point_data
    D = pv.read(tmp_path / "out" / "defects.vtp")
    np.testing.assert_allclose(D.point_data["charge"], [0.5, 0.5])
    with pytest.raises(hs.FieldError, match=".vtp"):
        hs.io.write_vtp(lines, tmp_path / "lines.obj")
    with pytest.raises(hs.FieldError, match="write_vtp takes"):
        hs.io.write_vtp(42, tmp_path / "x.vtp")


def test_vtk_six_components_rectilinear_and_3d(field, tmp_path):
    pv = pytest.importorskip("pyvista")
    Q = field["Q"].values
    ny, nx = Q.shape[:2]
    six = np.stack(
        [Q[..., 0, 0], Q[..., 1, 1], Q[..., 2, 2], Q[..., 0, 1], Q[..., 1, 2], Q[..., 0, 2]], -1
    )
    g = pv.RectilinearGrid(field.x.values, field.y.values, np.zeros(1))
    g.point_data["tensor"] = six.reshape(-1, 6)
    g.save(tmp_path / "q.vtr")
    back = hs.open(tmp_path / "q.vtr", l_n=0.02)
    np.testing.assert_allclose(back["Q"].values, Q, atol=1e-12)
    # a legacy .vtk with three z planes keeps z
    h = float(field.x[1] - field.x[0])
    img = pv.ImageData(dimensions=(nx, ny, 3), spacing=(h, h, h))
    img.point_data["Q"] = np.stack([Q] * 3).reshape(-1, 9)
    img.save(tmp_path / "q3.vtk")
    cube = hs.open(tmp_path / "q3.vtk", l_n=0.02)
    assert cube.sizes["z"] == 3 and len(hs.io.zslice(cube).hyperseed.defects()) == 2
    # a non-uniform rectilinear grid is refused, naming the axis
    xs = field.x.values.copy()
    xs[5:] += 0.01
    bad = pv.RectilinearGrid(xs, field.y.values, np.zeros(1))
    bad.point_data["Q"] = Q.reshape(-1, 9)
    bad.save(tmp_path / "bad.vtr")
    with pytest.raises(hs.FieldError, match="x coordinates are not uniform"):
        hs.open(tmp_path / "bad.vtr")
    with pytest.raises(hs.FieldError, match="no point array 'nope'"):
        hs.open(tmp_path / "q.vtr", array="nope")


def test_vtk_cell_data_and_structured_grids(field, tmp_path):
    pv = pytest.importorskip("pyvista")
    Q = field["Q"].values
    ny, nx = Q.shape[:2]
    h = float(field.x[1] - field.x[0])
    # cell data on an image one node larger: the cell centres are the field's nodes
    img = pv.ImageData(dimensions=(nx + 1, ny + 1, 1), spacing=(h, h, 1), origin=(-h / 2,) * 3)
    img.cell_data["Q_cells"] = Q.reshape(-1, 9)
    img.save(tmp_path / "cells.vti")
    back = hs.open(tmp_path / "cells.vti", l_n=0.02)
    np.testing.assert_allclose(back["Q"].values, Q, atol=1e-12)
    np.testing.assert_allclose(back.x.values, field.x.values, atol=1e-12)
    # an axis-aligned structured grid is a lattice; a sheared one is refused
    X, Y, Z = np.meshgrid(field.x.values, field.y.values, [0.0], indexing="ij")
    sg = pv.StructuredGrid(X, Y, Z)
    sg.point_data["Q"] = Q.reshape(-1, 9)
    sg.save(tmp_path / "sg.vtk")
    back = hs.open(tmp_path / "sg.vtk", l_n=0.02)
    np.testing.assert_allclose(back["Q"].values, Q, atol=1e-12)
    sheared = pv.StructuredGrid(X + 0.3 * Y, Y, Z)
    sheared.point_data["Q"] = Q.reshape(-1, 9)
    sheared.save(tmp_path / "sheared.vtk")
    with pytest.raises(hs.FieldError, match="curvilinear"):
        hs.open(tmp_path / "sheared.vtk")
    (tmp_path / "junk.vti").write_text("not xml")
    with pytest.raises(hs.FieldError, match="junk.vti"):
        hs.open(tmp_path / "junk.vti")


def test_star_import_keeps_builtin_open():
    ns: dict = {}
    exec("from hyperseed_nb import *", ns)
    assert "open" not in ns and "open_field" in ns and callable(hs.open)


def test_netcdf_from_another_code(field, tmp_path):
    """float32, a 'time' dim, (x, y) order, an integer 'inside' and round-off in Q."""
    Q = np.stack([field["Q"].values] * 2).astype(np.float32)
    Q[..., 2, 2] += 1e-4  # a trace far above round-off
    f = xr.Dataset(
        {
            "Q": (("time", "x", "y", "i", "j"), np.swapaxes(Q, 1, 2)),
            "inside": (("x", "y"), field["mask"].values.T.astype("int32")),
        },
        coords={"x": field.x, "y": field.y, "time": [0.0, 5.0]},
        attrs={"l_n": 0.02},
    )
    f.to_netcdf(tmp_path / "other.nc")
    with pytest.warns(hs.HyperseedWarning, match="projected"):
        ds = hs.open(tmp_path / "other.nc")
    assert ds["Q"].dims == ("t", "y", "x", "i", "j") and ds.t.values.tolist() == [0.0, 5.0]
    np.testing.assert_array_equal(ds["mask"].values, field["mask"].values)
    np.testing.assert_allclose(np.trace(ds["Q"].values, axis1=-2, axis2=-1), 0, atol=1e-7)
    assert [len(d) for d in ds.hyperseed.defects()] == [2, 2]
    with pytest.raises(hs.FieldError, match="traceless"):
        hs.io.read_netcdf(tmp_path / "other.nc", project=False)


def test_openqmin_gzipped_rank_files(field, tmp_path):
    import gzip

    h = float(field.x[1] - field.x[0])
    for f in hs.io.write_openqmin(field, tmp_path / "z_t5", ranks=(2, 1, 1)):
        with open(f, "rb") as src, gzip.open(f"{f}.gz", "wb") as dst:
            dst.write(src.read())
        f.unlink()
    ds = hs.open(tmp_path / "z_t5_x1y0z0.txt.gz", lattice_spacing=h)
    m = field["mask"].values
    np.testing.assert_allclose(ds["Q"].values[0][m], field["Q"].values[m], atol=1e-8)
    (tmp_path / "z_t5_x0y0z0.txt.gz").unlink()
    with pytest.raises(hs.FieldError, match=r"missing: z_t5_x0y0z0.txt.gz"):
        hs.open(tmp_path / "z_t5_x1y0z0.txt.gz")
    with gzip.open(tmp_path / "cut.txt.gz", "wt") as fh:
        fh.write("0\t0\t0\t0.1\t0\t0\t-0.05\t0\t0\t0.1\n1\t0\t0\t0.1\t0\n")
    with pytest.raises(hs.FieldError, match=r"cut.txt.gz, line 2: 5 columns"):
        hs.open(tmp_path / "cut.txt.gz")


def test_sparse_openqmin_lattice_is_refused_before_allocating(tmp_path):
    k = np.arange(1000)  # sites (k, k, k): a 10^9-site box from 34 KB
    rows = np.column_stack([k, k, k, np.zeros((1000, 5)), np.zeros(1000), np.zeros(1000)])
    np.savetxt(tmp_path / "diag.txt", rows, fmt="%g")
    with pytest.raises(hs.FieldError, match=r"1000 x 1000 x 1000 lattice \(1,000,000,000 sites"):
        hs.open(tmp_path / "diag.txt")


def test_openqmin_missing_highest_ranks_caught_with_the_lattice_size(field, tmp_path):
    h = float(field.x[1] - field.x[0])
    files = hs.io.write_openqmin(field, tmp_path / "run", ranks=(2, 1, 1))
    files[1].unlink()  # the highest x rank: the names alone cannot tell
    half = hs.open(tmp_path / "run", lattice_spacing=h)
    assert half.sizes["x"] < field.sizes["x"]
    with pytest.raises(hs.FieldError, match=r"highest ranks are missing"):
        hs.open(
            tmp_path / "run", lattice_spacing=h, lattice=(field.sizes["x"], field.sizes["y"], 1)
        )


def test_write_openqmin_refuses_what_its_reader_would_and_keeps_l_n(field, tmp_path):
    for ranks in [(0, 1, 1), (1000, 1, 1), (1.5, 1, 1), "x"]:
        with pytest.raises(hs.ParameterError, match="ranks"):
            hs.io.write_openqmin(field, tmp_path / "r", ranks=ranks)
    stretched = field.assign_coords(y=field.y * 2)
    with pytest.raises(hs.FieldError, match="cubic"):
        hs.io.write_openqmin(stretched, tmp_path / "s")
    h = float(field.x[1] - field.x[0])
    hs.io.write_openqmin(field, tmp_path / "keep", ranks=(2, 2, 1))
    back = hs.open(tmp_path / "keep", lattice_spacing=h)
    assert back.attrs["l_n"] == pytest.approx(field.attrs["l_n"])
    back = hs.open(tmp_path / "keep", lattice_spacing=2 * h)  # lattice units scale with spacing
    assert back.attrs["l_n"] == pytest.approx(2 * field.attrs["l_n"])


def test_vtk_reader_passes_project_and_refuses_large_asymmetry(field, tmp_path):
    pv = pytest.importorskip("pyvista")
    Q = field["Q"].values.copy()
    ny, nx = Q.shape[:2]
    h = float(field.x[1] - field.x[0])

    def save(q, name):
        img = pv.ImageData(dimensions=(nx, ny, 1), spacing=(h, h, 1))
        img.point_data["Q"] = q.reshape(-1, 9)
        img.save(tmp_path / name)
        return tmp_path / name

    off = Q.copy()
    off[..., 0, 1] += 1e-4  # round-off of another code
    with pytest.warns(hs.HyperseedWarning, match="projected"):
        hs.open(save(off, "roundoff.vti"))
    with pytest.raises(hs.FieldError, match="symmetric"):
        hs.open(tmp_path / "roundoff.vti", project=False)
    wrong = Q.copy()
    wrong[..., 0, 1] = 0.5  # a wrong component order, not round-off
    with pytest.raises(hs.FieldError, match="far from symmetric"):
        hs.open(save(wrong, "wrong.vti"))


def test_globs_and_folders_get_clear_answers(field, tmp_path):
    hs.write_field(field, tmp_path / "run_0.nc")
    assert hs.open(tmp_path / "run_*").sizes["x"] == field.sizes["x"]  # one match: opened
    hs.write_field(field, tmp_path / "run_1.nc")
    with pytest.raises(hs.FieldError, match="matches 2 files"):
        hs.open(tmp_path / "run_*")
    with pytest.raises(FileNotFoundError, match="No file matches"):
        hs.open(tmp_path / "nothing_*")
    (tmp_path / "empty").mkdir()
    with pytest.raises(hs.FieldError, match="no open-Qmin .txt files"):
        hs.open(tmp_path / "empty")


def test_damaged_zarr_chunk_names_the_store(field, tmp_path):
    pytest.importorskip("zarr")
    store = tmp_path / "f.zarr"
    hs.write_field(field, store)
    chunks = [p for p in (store / "Q").rglob("*") if p.is_file() and p.name[0].isdigit()]
    chunks += (
        [p for p in (store / "Q" / "c").rglob("*") if p.is_file()]
        if (store / "Q" / "c").exists()
        else []
    )
    assert chunks
    for c in chunks:
        c.write_bytes(b"garbage" * 10)
    with pytest.raises(hs.FieldError, match="f.zarr: not a readable zarr store"):
        hs.open(store)


def test_a_field_error_of_a_read_file_names_the_file(tmp_path):
    # one lattice row: the field check (a domain of one point along y) names the file
    path = tmp_path / "row.txt"
    path.write_text("".join(f"{i} 0 0 0.1 0 0 -0.05 0 0 0.4\n" for i in range(4)))
    with pytest.raises(hs.FieldError, match="row.txt.*empty along 'y'"):
        hs.open(path)
