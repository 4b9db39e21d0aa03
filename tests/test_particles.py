"""Particle simulations to Q fields: coarse-graining, conventions, errors and the readers."""

from __future__ import annotations

import gzip

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb.errors import FieldError, ParameterError
from hyperseed_nb.io.particles import (
    gsd_field,
    lammps_dump_field,
    read_gsd,
    read_lammps_dump,
    rotate,
)
from hyperseed_nb.sources.particles import from_particles, sample_particles
from hyperseed_nb.topology import DisclinationLines

PER_CELL = 40
SCATTER = 10.0  # degrees


# ----------------------------------------------------------------- synthetic particle sets
def defect_director(centres, charges):
    """The director of hs.datasets.analytic_defects at arbitrary points."""

    def director(p):
        th = sum(q * np.arctan2(p[:, 1] - b, p[:, 0] - a) for (a, b), q in zip(centres, charges))
        return np.stack([np.cos(th), np.sin(th)], axis=1)

    return director


def periodic_director(x0, y0):
    """A periodic director with four +-1/2 defects: theta = arg(psi) / 2 with
    psi = sin 2 pi (x - x0) + i sin 2 pi (y - y0) on the unit square."""

    def director(p):
        psi = np.sin(2 * np.pi * (p[:, 0] - x0)) + 1j * np.sin(2 * np.pi * (p[:, 1] - y0))
        th = 0.5 * np.angle(psi)
        return np.stack([np.cos(th), np.sin(th)], axis=1)

    pos = np.array([(x0, y0), (x0 + 0.5, y0 + 0.5), (x0 + 0.5, y0), (x0, y0 + 0.5)]) % 1.0
    return director, pos, np.array([0.5, 0.5, -0.5, -0.5])


def cells_box(ds):
    """The grid's cells, (d, 2)."""
    axes = [ds[c].values for c in (("x", "y", "z") if "z" in ds.dims else ("x", "y"))]
    return np.array([(v[0] - (v[1] - v[0]) / 2, v[-1] + (v[1] - v[0]) / 2) for v in axes])


def director_error(ds, truth):
    """Angle (degrees) between the directors of two fields, per node."""
    a, b = ds.hyperseed.eigen()["n"], truth.hyperseed.eigen()["n"]
    return np.degrees(np.arccos(np.clip(np.abs((a * b).sum("i").values), 0, 1)))


def distance_to(points, X, Y, period=np.inf):
    """Distance of every node to the nearest point (wrapped with a finite period)."""
    dx = [np.minimum(np.abs(X - px), period - np.abs(X - px)) for px, _ in points]
    dy = [np.minimum(np.abs(Y - py), period - np.abs(Y - py)) for _, py in points]
    return np.min(np.hypot(dx, dy), axis=0)


def match(found, pos, charges, radius, period=np.inf):
    """(precision, recall): one-to-one matches within ``radius`` with the right charge."""
    used, hits = set(), 0
    for p, q in zip(found.positions, found.charges):
        d = np.hypot(*np.minimum(np.abs(pos - p), period - np.abs(pos - p)).T)
        for j in np.argsort(d):
            if d[j] > radius:
                break
            if j not in used and np.isclose(charges[j], q):
                used.add(j)
                hits += 1
                break
    return hits / max(len(found.positions), 1), hits / len(pos)


CENTRES = np.array([(0.3, 0.3), (0.7, 0.32), (0.32, 0.7), (0.68, 0.68)])
CHARGES = np.array([0.5, -0.5, -0.5, 0.5])


@pytest.fixture(scope="module")
def planar():
    n, l_n = 96, 0.03
    truth = hs.datasets.analytic_defects(CENTRES, CHARGES, n=n, l_n=l_n)
    box = cells_box(truth)
    P, U = sample_particles(defect_director(CENTRES, CHARGES), box, PER_CELL * n * n, rng=1)
    ds = from_particles(P, U, x=truth.x.values, y=truth.y.values, l_n=l_n)
    return ds, truth, P, U


# --------------------------------------------------------------------------- the targets
def test_2d_director_error_away_from_cores(planar):
    ds, truth, _, _ = planar
    X, Y = np.meshgrid(ds.x.values, ds.y.values)
    far = distance_to(CENTRES, X, Y) > 3 * ds.attrs["l_n"]
    err = director_error(ds, truth)[far]
    assert np.median(err) <= 3.0
    assert np.percentile(err, 90) <= 3.0
    # the order is <cos 2 delta> = exp(-2 sigma^2) of the scatter, as from_director's S
    S = ds.hyperseed.eigen()["S"].values[far]
    assert np.median(S) == pytest.approx(np.exp(-2 * np.radians(SCATTER) ** 2), abs=0.02)


def test_2d_defects_found_with_their_charges(planar):
    ds, _, _, _ = planar
    found = ds.hyperseed.defects()
    precision, recall = match(found, CENTRES, CHARGES, 2 * ds.attrs["l_n"])
    assert precision >= 0.9 and recall >= 0.9


def test_periodic_box_defect_near_the_wrap():
    n = 64
    L = 1.0
    x = (np.arange(n) + 0.5) * L / n
    director, pos, charges = periodic_director(0.02, 0.985)  # two defects on the edges
    P, U = sample_particles(director, [(0, L), (0, L)], PER_CELL * n * n, rng=2)
    P = P + np.random.default_rng(3).integers(-2, 3, P.shape) * L  # unwrapped coordinates
    l_n = 2.5 * L / n
    ds = from_particles(P, U, x=x, y=x, box=[(0, L), (0, L)], periodic=True, l_n=l_n)
    assert ds.attrs["periodic"] == 1 and "mask" not in ds
    found = ds.hyperseed.defects()
    precision, recall = match(found, pos, charges, 2 * l_n, period=L)
    assert precision >= 0.9 and recall >= 0.9
    X, Y = np.meshgrid(x, x)
    truth = hs.from_director(director(np.stack([X.ravel(), Y.ravel()], 1)).reshape(n, n, 2),
                             x=x, y=x)  # fmt: skip
    err = director_error(ds, truth)[distance_to(pos, X, Y, period=L) > 3 * l_n]
    assert np.median(err) <= 3.0


def wedge_director(p):
    th = 0.5 * np.arctan2(p[:, 1] - 0.49, p[:, 0] - 0.52)
    return np.stack([np.cos(th), np.sin(th), np.zeros_like(th)], axis=1)


def test_3d_wedge_line_director_and_line():
    n = 24
    truth = hs.datasets.wedge_line(n=n, l_n=0.06)
    P, U = sample_particles(wedge_director, cells_box(truth), PER_CELL * n**3, rng=4)
    ds = from_particles(P, U, x=truth.x.values, y=truth.y.values, z=truth.z.values, l_n=0.06)
    assert ds.Q.dims == ("z", "y", "x", "i", "j")
    Z, Y, X = np.meshgrid(truth.z.values, truth.y.values, truth.x.values, indexing="ij")
    far = np.hypot(X - 0.52, Y - 0.49) > 3 * 0.06
    err = director_error(ds, truth)[far]
    assert np.median(err) <= 3.0
    lines = ds.hyperseed.defects()
    assert isinstance(lines, DisclinationLines) and len(lines) == 1
    assert np.abs(lines.points[:, :2] - [0.52, 0.49]).max() < 2 * 0.06
    assert np.ptp(lines.points[:, 2]) > 0.8  # spans the box along z


# -------------------------------------------------------------------------- conventions
def test_headless_sign_flips_change_nothing(planar):
    ds, truth, P, U = planar
    flip = np.where(np.random.default_rng(5).random(len(U)) < 0.5, -1.0, 1.0)[:, None]
    again = from_particles(P, U * flip, x=ds.x.values, y=ds.y.values, l_n=ds.attrs["l_n"])
    np.testing.assert_array_equal(again.Q.values, ds.Q.values)
    np.testing.assert_array_equal(again["count"].values, ds["count"].values)
    # and unnormalised axes are normalised, not weighted by their length
    scaled = from_particles(P, U * 3.7, x=ds.x.values, y=ds.y.values, l_n=ds.attrs["l_n"])
    np.testing.assert_allclose(scaled.Q.values, ds.Q.values, atol=1e-12)


def test_aligned_particles_match_from_director():
    rng = np.random.default_rng(6)
    x = np.linspace(0, 1, 12)
    n3 = np.array([1.0, 2.0, 2.0]) / 3
    P = rng.uniform(-0.045, 1.045, (20000, 3))
    ds = from_particles(P, np.tile(n3, (len(P), 1)), x=x, y=x, z=x)
    ref = hs.from_director(np.broadcast_to(n3, (12, 12, 12, 3)), 1.0, x=x, y=x, z=x)
    np.testing.assert_allclose(ds.Q.values, ref.Q.values, atol=1e-12)
    # in-plane particles: the uniaxial S2 (n n - I/3) of from_director, or the confined tensor
    P2 = P[:, :2]
    th = 0.4 + rng.normal(0, 0.2, len(P))
    U2 = np.stack([np.cos(th), np.sin(th)], 1)
    uni = from_particles(P2, U2, x=x, y=x, width=0)
    conf = from_particles(P2, np.column_stack([U2, np.zeros(len(P))]), x=x, y=x, width=0,
                          planar="confined")  # fmt: skip
    c2 = np.hypot(np.cos(2 * th).mean(), np.sin(2 * th).mean())
    assert uni.attrs["planar"] == "uniaxial" and conf.attrs["planar"] == "confined"
    S = uni.hyperseed.eigen()["S"].values
    assert np.median(S) == pytest.approx(c2, abs=0.03)
    np.testing.assert_allclose(uni.Q.values[..., 2, 2], -S / 3, atol=1e-12)
    np.testing.assert_allclose(conf.Q.values[..., 2, 2], -1 / 3, atol=1e-12)
    assert float(uni.hyperseed.eigen()["biaxiality"].max()) < 1e-6


def test_counts_mask_and_provenance():
    rng = np.random.default_rng(7)
    x = np.linspace(0, 1, 21)
    P = rng.uniform([-0.025, -0.025], [0.5, 1.025], (30000, 2))  # the left half only
    U = np.tile([1.0, 0.0], (len(P), 1))
    user = np.ones((21, 21), bool)
    user[:3] = False
    ds = from_particles(P, U, x=x, y=x, mask=user, min_count=2.0)
    assert ds["count"].dtype.kind == "i" and int(ds["count"].sum()) == len(P)
    assert ds["count"].dims == ("y", "x") and ds["count_filtered"].dims == ("y", "x")
    m = ds["mask"].values
    assert m[10, 2] and not m[10, -3] and not m[1, 2]  # empty half and the user's rows out
    np.testing.assert_array_equal(m, user & (ds["count_filtered"].values >= 2.0))
    assert np.all(ds.Q.values[~m] == 0)
    a = ds.attrs
    assert a["source"] == "hyperseed_nb.from_particles" and a["kernel"] == "gaussian"
    assert a["kernel_width"] == pytest.approx(x[1] - x[0])  # one cell: l_n = 2 cells
    assert a["min_count"] == 2.0 and a["n_particles"] == len(P) and "l_n" not in a
    wide = from_particles(P, U, x=x, y=x, l_n=0.2)
    assert wide.attrs["kernel_width"] == pytest.approx(0.1) and wide.attrs["l_n"] == 0.2


def test_periodic_kernel_wraps_and_fixed_does_not():
    x = (np.arange(20) + 0.5) / 20
    P = np.column_stack([np.full(500, 0.01), np.full(500, 0.5)])  # on the left edge
    U = np.tile([1.0, 0.0], (500, 1))
    per = from_particles(P, U, x=x, y=x, box=[(0, 1), (0, 1)], periodic=True, width=0.05,
                         min_count=1e-3)  # fmt: skip
    fixed = from_particles(P, U, x=x, y=x, box=[(0, 1), (0, 1)], width=0.05, min_count=1e-3)
    c_per, c_fixed = per["count_filtered"].values, fixed["count_filtered"].values
    assert c_per[10, -1] == pytest.approx(c_per[10, 1], rel=1e-9) and c_per[10, -1] > 1
    assert c_fixed[10, -1] == 0
    assert c_per.sum() == pytest.approx(500, rel=1e-9)  # nothing lost across the wrap


def test_time_series_stack_and_ragged_list(planar):
    ds, _, P, U = planar
    grid = {"x": 24, "y": 24, "box": cells_box(ds)}  # 24 cells over the same box
    stack = from_particles(np.stack([P[:50000], P[50000:100000]]),
                           np.stack([U[:50000], U[50000:100000]]), **grid)  # fmt: skip
    assert stack.Q.dims[0] == "t" and stack.sizes["t"] == 2
    assert stack["count"].dims == ("t", "y", "x")
    ragged = from_particles([P[:40000], P[40000:100000]], [U[:40000], U[40000:100000]],
                            t=[0.5, 1.5], **grid)  # fmt: skip
    np.testing.assert_array_equal(ragged.t.values, [0.5, 1.5])
    np.testing.assert_array_equal(ragged.attrs["n_particles"], [40000, 60000])
    np.testing.assert_array_equal(ragged["count"].sum(("y", "x")).values, [40000, 60000])
    assert len(ragged.hyperseed.defects()) == 2


# ------------------------------------------------------------------------------- errors
X = np.linspace(0, 1, 8)
GOOD_P = np.random.default_rng(8).uniform(0, 1, (400, 2))
GOOD_U = np.tile([1.0, 0.0], (400, 1))


def _with(arr, index, value):
    out = arr.copy()
    out[index] = value
    return out


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"positions": GOOD_P + [0.3, 0]}, r"lie outside the non-periodic box \(x in"),
        ({"orientations": GOOD_U[:-1]}, "same length; got 400 positions and 399"),
        ({"positions": _with(GOOD_P, (3, 0), np.nan)}, "positions hold 1 of 400 rows with NaN"),
        ({"orientations": _with(GOOD_U, 5, np.inf)}, "orientations hold 1 of 400 rows"),
        ({"orientations": _with(GOOD_U, 7, 0.0)}, "1 zero-length vectors"),
        ({"positions": np.column_stack([GOOD_P, GOOD_P[:, 0]])}, "grid is 2-D; pass z="),
        ({"positions": GOOD_P[:, :1]}, r"must have shape \(N, 2\) or \(N, 3\)"),
        ({"orientations": np.ones((400, 4))}, "orientations must have shape"),
        ({"min_count": 1e6}, "No grid node has a filtered particle count >= min_count"),
        ({"mask": np.zeros((8, 8), bool)}, "No grid node inside the mask"),
        ({"mask": np.ones((3, 3), bool)}, "mask must have the grid's shape"),
        ({"t": [0.0]}, "t was given for a single snapshot"),
        ({"periodic": True, "box": [(0, 1.5), (0, 1.5)]}, "needs a grid that tiles it"),
        ({"box": [1, 1]}, "box must be 2"),
        ({"planar": "flat"}, "Unknown planar"),
        ({"x": 8, "y": 8, "periodic": True}, "needs the box"),
        ({"positions": np.ones((4, 3)), "orientations": np.ones((4, 2)), "z": X}, "3-D particles"),
        ({"positions": [GOOD_P]}, "both be arrays or both be lists"),
        (
            {"positions": _with(GOOD_P, (slice(0, 7), 1), 2.0)},
            r"7 of 400 particles lie outside .* y in \[-0.0714286, 1.07143\]\); .*periodic=True",
        ),
    ],
)
def test_errors_say_what_was_expected(kwargs, pattern):
    args = {"positions": GOOD_P, "orientations": GOOD_U, "x": X, "y": X} | kwargs
    with pytest.raises((FieldError, ParameterError), match=pattern):
        from_particles(args.pop("positions"), args.pop("orientations"), **args)


# ------------------------------------------------------------------------------ readers
def quaternions_for(u):
    """Unit quaternions (w, i, j, k) rotating z onto the unit vectors u (N, 3)."""
    q = np.column_stack([1.0 + u[:, 2], np.cross([0.0, 0.0, 1.0], u)])  # (u = -z: none here)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_rotate_quaternions():
    half_x = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0]  # 90 degrees about x
    np.testing.assert_allclose(rotate([half_x], [0, 0, 1]), [[0, -1, 0]], atol=1e-12)
    np.testing.assert_allclose(rotate([[2.0, 0, 0, 0]], [1, 0, 0]), [[1, 0, 0]])
    u = np.random.default_rng(9).normal(size=(50, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    np.testing.assert_allclose(rotate(quaternions_for(u), [0, 0, 1]), u, atol=1e-12)
    with pytest.raises(FieldError, match="zero or not finite"):
        rotate([[0, 0, 0, 0]], [0, 0, 1])


@pytest.fixture(scope="module")
def wedge_particles():
    n = 16
    P, U = sample_particles(wedge_director, [(0, 1), (0, 1), (0, 1)], PER_CELL * n**3, rng=10)
    return n, P, U


def write_gsd(path, frames, *, dimensions=3, L=1.0, shapes=None, types=("A",), tilt=0.0):
    import gsd.hoomd

    with gsd.hoomd.open(str(path), mode="w") as f:
        for step, (P, Q, tid) in frames:
            fr = gsd.hoomd.Frame()
            c, p = fr.configuration, fr.particles
            c.step, c.dimensions, c.box = (
                step,
                dimensions,
                [L, L, L * (dimensions == 3), tilt, 0, 0],
            )
            p.N, p.types, p.typeid, p.position, p.orientation = len(P), list(types), tid, P, Q
            if shapes is not None:
                fr.particles.type_shapes = shapes
            f.append(fr)


def test_read_gsd_frames_and_field(tmp_path, wedge_particles):
    n, P, U = wedge_particles
    Pc = P - 0.5  # HOOMD boxes are centred on the origin
    Q = quaternions_for(U)
    tid = (np.arange(len(P)) % 2).astype(np.uint32)
    frames = [(0, (Pc, Q, tid)), (500, (Pc[: len(P) // 2], Q[: len(P) // 2], tid[: len(P) // 2]))]
    write_gsd(tmp_path / "run.gsd", frames, types=("A", "B"))
    last = read_gsd(tmp_path / "run.gsd")
    assert last.steps == 500 and last.positions.shape == (len(P) // 2, 3)
    np.testing.assert_allclose(last.box, [[-0.5, 0.5]] * 3)
    assert last.periodic == (True, True, True)
    cos = np.sum(last.orientations * U[: len(P) // 2], 1)
    np.testing.assert_allclose(np.abs(cos), 1, atol=1e-6)
    both = read_gsd(tmp_path / "run.gsd", None, types="B")
    assert both.series and [len(p) for p in both.positions] == [len(P) // 2, len(P) // 4]
    ds = gsd_field(tmp_path / "run.gsd", 0, x=n, y=n, z=n, l_n=0.12, periodic=False)
    assert ds.attrs["step"] == 0 and "run.gsd" in ds.attrs["particle_source"]
    assert len(ds.hyperseed.defects()) == 1  # the wedge line
    series = read_gsd(tmp_path / "run.gsd", slice(None)).to_field(x=8, y=8, z=8)
    np.testing.assert_array_equal(series.t.values, [0, 500])


def test_read_gsd_2d_and_shapes(tmp_path):
    rng = np.random.default_rng(11)
    P = np.column_stack([rng.uniform(-5, 5, (4000, 2)), np.zeros(4000)])
    th = 0.7 + rng.normal(0, 0.05, 4000)
    about_z = np.column_stack([np.cos(th / 2), np.zeros((4000, 2)), np.sin(th / 2)])
    write_gsd(tmp_path / "flat.gsd", [(7, (P, about_z, np.zeros(4000, np.uint32)))],
              dimensions=2, L=10.0)  # fmt: skip
    flat = read_gsd(tmp_path / "flat.gsd")
    assert flat.positions.shape == (4000, 2) and flat.orientations.shape == (4000, 2)
    c, s = np.cos(th), np.sin(th)
    np.testing.assert_allclose(flat.orientations, np.column_stack([c, s]), atol=1e-6)
    ds = flat.to_field(x=10, y=10)
    assert ds.attrs["planar"] == "uniaxial" and ds.attrs["periodic"] == 1
    # an ellipsoid long along y: the body axis comes from particles/type_shapes
    shapes = [{"type": "Ellipsoid", "a": 0.5, "b": 2.0, "c": 0.5}]
    write_gsd(tmp_path / "ell.gsd", [(0, (P, about_z, np.zeros(4000, np.uint32)))], dimensions=2,
              L=10.0, shapes=shapes)  # fmt: skip
    ell = read_gsd(tmp_path / "ell.gsd")
    np.testing.assert_allclose(ell.body_axis, [0, 1, 0])
    np.testing.assert_allclose(ell.orientations, np.column_stack([-s, c]), atol=1e-6)


def test_read_gsd_refuses_tilted_boxes_and_missing_frames(tmp_path):
    one = (np.zeros((1, 3)), np.array([[1.0, 0, 0, 0]]), np.zeros(1, np.uint32))
    write_gsd(tmp_path / "tilt.gsd", [(0, one)], L=4.0, tilt=0.5)
    with pytest.raises(FieldError, match="triclinic box"):
        read_gsd(tmp_path / "tilt.gsd")
    with pytest.raises(ParameterError, match="frame 5 does not exist; the file holds 1"):
        read_gsd(tmp_path / "tilt.gsd", 5)
    with pytest.raises(FileNotFoundError):
        read_gsd(tmp_path / "none.gsd")


def write_dump(path, snapshots, columns, *, bounds="pp pp pp", box=((0, 1),) * 3, time=False):
    """A LAMMPS `dump custom` text file, laid out as LAMMPS writes it."""
    opener = gzip.open if str(path).endswith(".gz") else open
    with opener(path, "wt") as f:
        for step, data in snapshots:
            if time:
                f.write(f"ITEM: TIME\n{step * 0.005:.16g}\n")
            f.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(data)}\n")
            f.write(f"ITEM: BOX BOUNDS {bounds}\n")
            tilt = "xy" in bounds
            for lo, hi in box:
                f.write(f"{lo:.16e} {hi:.16e}" + (" 0.0000000000000000e+00\n" if tilt else "\n"))
            f.write("ITEM: ATOMS " + " ".join(columns) + "\n")
            for k, row in enumerate(data):
                f.write(f"{k + 1} 1 " + " ".join(f"{v:g}" for v in row) + "\n")


def test_read_lammps_dump_quaternions_timesteps(tmp_path, wedge_particles):
    n, P, U = wedge_particles
    Q = quaternions_for(U)
    m = len(P) // 2
    cols = ["id", "type", "x", "y", "z", "quatw", "quati", "quatj", "quatk"]
    snaps = [(0, np.column_stack([P[:m], Q[:m]])), (100, np.column_stack([P[m:], Q[m:]]))]
    write_dump(tmp_path / "dump.lammpstrj", snaps, cols, bounds="ff ff pp", time=True)
    last = read_lammps_dump(tmp_path / "dump.lammpstrj")
    assert last.steps == 100 and last.times == pytest.approx(0.5) and last.positions.shape[1] == 3
    np.testing.assert_allclose(np.abs(np.sum(last.orientations * U[m:], 1)), 1, atol=1e-4)
    ds = lammps_dump_field(tmp_path / "dump.lammpstrj", None, x=n, y=n, z=n, l_n=0.12)
    assert ds.sizes["t"] == 2 and ds.attrs["periodic"] == 0
    np.testing.assert_array_equal(ds.attrs["periodic_axes"], [0, 0, 1])
    np.testing.assert_allclose(ds.t.values, [0.0, 0.5])
    lines = ds.isel(t=0).hyperseed.defects()
    assert len(lines) >= 1 and np.abs(lines.points[:, 0] - 0.52).max() < 0.15


def test_read_lammps_dump_dipoles_scaled_flags_gz(tmp_path):
    rng = np.random.default_rng(12)
    box = ((-2.0, 2.0), (0.0, 4.0), (-0.5, 0.5))
    s = rng.uniform(0, 1, (3000, 2))
    mu = np.column_stack([np.full(3000, 0.0), np.full(3000, 2.5), np.zeros(3000)])
    data = np.column_stack([s, np.full(3000, 0.5), mu])
    cols = ["id", "type", "xs", "ys", "zs", "mux", "muy", "muz"]
    write_dump(tmp_path / "d.dump.gz", [(5, data)], cols, bounds="xy xz yz pp ff pp", box=box)
    r = read_lammps_dump(tmp_path / "d.dump.gz")
    assert r.positions.shape == (3000, 2) and r.orientations.shape == (3000, 2)  # 2-D: one z
    np.testing.assert_allclose(r.positions[:, 0], -2 + 4 * s[:, 0], atol=1e-5)
    np.testing.assert_allclose(r.box, [[-2, 2], [0, 4]])
    assert r.periodic == (True, False) and r.body_axis is None
    ds = r.to_field(x=8, y=8)
    assert ds.attrs["periodic"] == 0 and list(ds.attrs["periodic_axes"]) == [1, 0]
    np.testing.assert_allclose(np.abs(ds.hyperseed.eigen()["n"].values[..., 1]), 1, atol=1e-9)


def test_read_lammps_dump_refusals(tmp_path):
    cols = ["id", "type", "x", "y", "z", "vx"]
    write_dump(tmp_path / "v.dump", [(0, np.ones((3, 4)))], cols)
    with pytest.raises(FieldError, match="orientation columns"):
        read_lammps_dump(tmp_path / "v.dump")
    p = tmp_path / "tri.dump"
    p.write_text(
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS xy xz yz pp pp pp\n"
        "0 5 0.5\n0 5 0\n0 5 0\nITEM: ATOMS id type x y z mux muy muz\n1 1 1 1 1 1 0 0\n"
    )
    with pytest.raises(FieldError, match="triclinic"):
        read_lammps_dump(p)
    (tmp_path / "empty.dump").write_text("")
    with pytest.raises(FieldError, match="no frames"):
        read_lammps_dump(tmp_path / "empty.dump")


def test_read_lammps_dump_types_unwrapped_and_plain_bounds(tmp_path):
    p = tmp_path / "u.dump"
    atoms = "1 1 0.25 0.5 0.5 1 0 0\n2 2 1.75 0.5 0.5 0 1 0\n3 1 -0.25 0.5 0.5 1 0 0\n"
    one = "ITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS\n0 1\n0 1\n0 1\n"
    cols = "ITEM: ATOMS id type xu yu zu mux muy muz\n"
    p.write_text(f"ITEM: TIMESTEP\n10\n{one}{cols}{atoms}ITEM: TIMESTEP\n20\n{one}{cols}{atoms}")
    r = read_lammps_dump(p, [0], types=1, dimensions=3)
    assert r.series and r.periodic == (True, True, True)  # no flags: LAMMPS' default p p p
    np.testing.assert_array_equal(r.steps, [10])
    np.testing.assert_allclose(r.positions[0][:, 0], [0.25, -0.25])
    np.testing.assert_allclose(r.orientations[0], [[1, 0, 0], [1, 0, 0]])
    ds = r.to_field(x=2, y=2, z=2, width=0, min_count=1e-9)
    assert int(ds["count"].sum()) == 2 and int(ds["count"].isel(t=0, z=1, y=1, x=1)) == 1


def test_particles_on_box_faces_and_cell_grids():
    P = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.5, 0.5]])
    U = np.tile([1.0, 0.0], (4, 1))
    ds = from_particles(P, U, x=4, y=4, box=[(0, 1), (0, 1)], width=0, min_count=1e-9)
    c = ds["count"].values
    assert c[0, 0] == 1 and c[-1, -1] == 1 and c[0, -1] == 1 and c.sum() == 4
    assert "mask" in ds and ds["mask"].values.sum() == 4  # only the cells with a particle
    np.testing.assert_allclose(ds.x.values, [0.125, 0.375, 0.625, 0.875])
    ds = from_particles(GOOD_P, GOOD_U, x=10, y=5, box=[(0, 1), (0, 1)])
    np.testing.assert_allclose(ds.y.values, (np.arange(5) + 0.5) / 5)
    assert int(ds["count"].sum()) == 400


def test_sample_particles_scatter():
    P, U = sample_particles(lambda p: np.tile([0.0, 0.0, 1.0], (len(p), 1)),
                            [(0, 1), (0, 2), (0, 3)], 40000, scatter=10, rng=13)  # fmt: skip
    assert P.shape == (40000, 3) and P[:, 2].max() > 2.9 and U.shape == (40000, 3)
    tilt = np.degrees(np.arccos(np.abs(U[:, 2])))
    assert np.median(tilt) == pytest.approx(10 * np.sqrt(2 * np.log(2)), rel=0.03)  # Rayleigh
    assert 0.45 < np.mean(U[:, 2] > 0) < 0.55  # headless: random signs
    P2, U2 = sample_particles(lambda p: np.tile([1.0, 0.0], (len(p), 1)), [(0, 1), (0, 1)], 40000,
                              scatter=10, rng=14)  # fmt: skip
    assert U2.shape == (40000, 2)
    ang = np.degrees(np.arctan2(U2[:, 1], U2[:, 0]))
    assert np.std((ang + 90) % 180 - 90) == pytest.approx(10, rel=0.03)
    with pytest.raises(ParameterError, match="box must be 2 or 3"):
        sample_particles(lambda p: p, [(0, 1)], 10)
