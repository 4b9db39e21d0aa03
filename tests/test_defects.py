import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb import datasets
from hyperseed_nb.topology.defects import Defects, DefectSettings, find_defects

from .winding import circle_charge, count_defects, plaquette_charges


def defects(ds, **options):
    return ds.hyperseed.defects(**options)


POS = [(0.3, 0.5), (0.7, 0.52), (0.5, 0.21), (0.45, 0.8)]
CH = [0.5, -0.5, 0.5, -0.5]
LN = 0.02


def _match(found: Defects, pos, ch, tol):
    pos = np.asarray(pos)
    assert len(found) == len(pos), found
    for p, q in zip(pos, ch):
        d = np.linalg.norm(found.positions - p, axis=1)
        k = int(np.argmin(d))
        assert d[k] < tol, (p, found.positions[k], d[k])
        assert found.charges[k] == q


@pytest.mark.parametrize("core", ["melted", "biaxial", "none"])
def test_analytic_cores(core):
    ds = datasets.analytic_defects(POS, CH, n=128, l_n=LN, core=core)
    _match(defects(ds), POS, CH, 0.5 * LN)


def test_partly_melted_core():
    ds = datasets.analytic_defects(POS, CH, n=128, l_n=LN, core_floor=0.2)
    found = defects(ds)
    _match(found, POS, CH, 0.5 * LN)
    assert np.all(found.strength > 0.5)  # c_l at the nearest nodes: 0.2 .. 0.4 of bulk


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noise_three_percent(seed):
    ds = datasets.analytic_defects(POS, CH, n=128, l_n=LN, noise=0.03, rng=seed)
    _match(defects(ds), POS, CH, 0.5 * LN)


def test_biaxial_core_metrics():
    ds = datasets.analytic_defects(POS, CH, n=128, l_n=LN, core="biaxial")
    found = defects(ds)
    assert np.all(found.c_p_max > 0.4)  # oblate (planar) centres
    assert np.all((found.core_radius > 0.2 * LN) & (found.core_radius < 2 * LN))
    x = found.to_xarray()
    assert x.sizes["defect"] == 4 and set(x.data_vars) >= {"x", "y", "charge", "core_radius"}


def test_integer_charge():
    ds = datasets.analytic_defects([(0.503, 0.497)], [1.0], n=96, l_n=LN)
    found = defects(ds)
    assert len(found) == 1 and found.charges[0] == 1.0


def test_uniform_field_has_none():
    assert len(defects(datasets.uniform_field(0.3, n=48))) == 0
    iso = hs.from_arrays(np.zeros((16, 16, 3, 3)), x=np.arange(16.0), y=np.arange(16.0))
    assert len(defects(iso)) == 0


def test_disk_homeotropic_no_rim_defects():
    ds = datasets.two_defect_disk().isel(t=-1)
    found = defects(ds)
    assert len(found) == 2 and np.all(found.charges == 0.5)
    # a weakly anchored rim: order melted in a layer of 2 cells -> still 2 defects
    mask = ds["mask"].values
    from scipy import ndimage

    rim = mask & ~ndimage.binary_erosion(mask, iterations=2)
    Q = ds["Q"].values.copy()
    Q[rim] *= 0.1
    melted = ds.copy()
    melted["Q"] = (ds["Q"].dims, Q)
    found = defects(melted)
    assert len(found) == 2 and np.all(found.charges == 0.5)
    r = np.linalg.norm(found.positions, axis=1)
    assert np.all(r < 0.4)


def test_periodic_wrap():
    # a defect pair straddling the periodic edge: the field is made periodic by symmetry
    n = 96
    x = (np.arange(n) + 0.5) / n
    X, Y = np.meshgrid(x, x)
    theta = np.zeros_like(X)
    for px, py, q in [(0.0, 0.5, 0.5), (0.5, 0.5, -0.5)]:
        for sx in (-1, 0, 1):  # periodic images
            for sy in (-1, 0, 1):
                theta += q * np.arctan2(Y - py - sy, X - px - sx)
    nvec = np.stack([np.cos(theta), np.sin(theta)], -1)
    ds = hs.from_director(nvec, 0.6, x=x, y=x, l_n=0.02, attrs={"periodic": "true"})
    found = defects(ds)
    assert sorted(found.charges.tolist()) == [-0.5, 0.5]
    by_charge = dict(zip(found.charges.tolist(), found.positions.tolist()))
    edge_x = by_charge[0.5][0]
    assert min(edge_x, 1.0 - edge_x) < 0.02  # found across the wrap, not split in two
    np.testing.assert_allclose(by_charge[-0.5], (0.5, 0.5), atol=0.02)


@pytest.mark.parametrize("maker", ["uniform_disk", "two_defect_disk", "many_defect_square"])
def test_datasets_match_independent_count(maker):
    ds = getattr(datasets, maker)()
    mask = ds["mask"].values if "mask" in ds else None
    periodic = bool(ds.attrs.get("periodic", 0))
    for k, found in enumerate(defects(ds)):
        plus, minus = count_defects(ds["Q"].values[k], periodic=periodic, mask=mask)
        assert int(np.sum(found.charges > 0)) == plus
        assert int(np.sum(found.charges < 0)) == minus
        assert found.time == float(ds["t"].values[k])
        # each isolated defect: the contour integral on a circle around it gives its charge
        snap = ds.isel(t=k)
        r = 3 * ds.attrs["l_n"]
        for p, q in zip(found.positions, found.charges):
            others = np.linalg.norm(found.positions - p, axis=1)
            if np.sum(others < 2.5 * r) > 1 or not _circle_inside(snap, p, r):
                continue
            assert circle_charge(snap, p, r) == q, (maker, k, p, q)


def test_merged_cores_keep_each_defect_at_its_winding():
    """Early in a quench low-c_l regions merge into blobs many l_n wide: each defect is
    still placed at its own winding (the independent reference's plaquette), and its
    core radius is that of its own core, not of the blob."""
    ds = datasets.many_defect_square(times=(10.0,)).isel(t=0)
    found = defects(ds)
    ch = plaquette_charges(ds["Q"].values, periodic=True)
    i, j = np.nonzero(ch)
    h = float(ds.x[1] - ds.x[0])
    ref = np.column_stack([ds.x.values[j] + h / 2, ds.y.values[i] + h / 2])
    ln = ds.attrs["l_n"]
    for p, q in zip(found.positions, found.charges):
        d = np.abs(ref - p)
        d = np.minimum(d, 1.0 - d)  # periodic unit square
        same = ch[i, j] == q
        assert np.min(np.hypot(d[same, 0], d[same, 1])) < 1.5 * ln, (p, q)
    assert np.max(found.core_radius) < 3 * ln


def _circle_inside(ds, p, r):
    x, y = ds.x.values, ds.y.values
    if bool(ds.attrs.get("periodic", 0)):
        return True
    if not (x[0] + r < p[0] < x[-1] - r and y[0] + r < p[1] < y[-1] - r):
        return False
    if "mask" not in ds:
        return True
    phi = np.linspace(0, 2 * np.pi, 64)
    c = p + r * np.column_stack([np.cos(phi), np.sin(phi)])
    j = np.rint((c[:, 0] - x[0]) / (x[1] - x[0])).astype(int)
    i = np.rint((c[:, 1] - y[0]) / (y[1] - y[0])).astype(int)
    return bool(ds["mask"].values[i, j].all())


def test_circle_reference_on_analytic_charges():
    """The independent reference itself: circles around analytic +-1/2 and +-1 defects."""
    for q in (0.5, -0.5, 1.0, -1.0):
        ds = datasets.analytic_defects([(0.5, 0.5)], [q], n=64, l_n=0.02)
        assert circle_charge(ds, (0.5, 0.5), 0.2) == q
        assert circle_charge(ds, (0.15, 0.15), 0.1) == 0.0


def test_find_defects_bad_threshold():
    ds = datasets.analytic_defects(n=32)
    with pytest.raises(ValueError, match="threshold"):
        find_defects(ds["Q"].values, ds.hyperseed.context, DefectSettings(threshold=1.5))
    with pytest.raises(ValueError, match="threshold"):
        ds.hyperseed.defects(threshold=0.0)
    with pytest.raises(TypeError, match="threshold"):
        ds.hyperseed.defects(treshold=0.4)  # a typo names the valid keyword


def test_defects_dataclass_validation():
    with pytest.raises(ValueError, match="one charge per position"):
        Defects(np.zeros((2, 2)), [0.5])


def test_time_dim_must_be_called_t():
    ds = datasets.analytic_defects(n=32)
    Qt = np.stack([ds["Q"].values] * 2)
    bad = hs.from_arrays(Qt, x=ds.x, y=ds.y, t=[0, 1]).rename(t="time")
    with pytest.raises(hs.FieldError, match=r"rename\(\{'time': 't'\}\)"):
        defects(bad)
    with pytest.raises(hs.FieldError, match="rename"):
        bad.hyperseed.seeds(0.1)


@pytest.mark.parametrize("charge", [1.0, -1.0, 1.5, -1.5])
@pytest.mark.parametrize("n", [64, 65])  # the centre on a plaquette centre, or on a node
def test_integer_and_three_half_charges_are_one_defect(charge, n):
    """Edge differences of exactly pi/2 (an integer defect at a plaquette centre, any
    defect on a node) used to give +2 for +1 and miss -1: each edge now counts once."""
    ds = datasets.analytic_defects([(0.5, 0.5)], [charge], n=n, l_n=0.02)
    found = defects(ds)
    assert found.charges.tolist() == [charge]
    np.testing.assert_allclose(found.positions[0], (0.5, 0.5), atol=1.0 / n)
    assert circle_charge(ds, (0.5, 0.5), 0.2) == charge


@pytest.mark.parametrize("s", [1, -1])
def test_integer_defect_of_a_director_field(s):
    x = np.linspace(0, 1, 64)
    X, Y = np.meshgrid(x, x)
    th = np.arctan2(Y - 0.5, X - 0.5)
    S = 0.6 * np.tanh(np.hypot(X - 0.5, Y - 0.5) / 0.03)
    n = np.stack([np.cos(s * th), np.sin(s * th)], -1)
    found = hs.from_director(n, S=S, x=x, y=x, l_n=0.03).hyperseed.defects()
    assert found.charges.tolist() == [float(s)]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_many_defects_with_cores_below_a_cell(seed):
    """60 defects of alternating charge whose cores are smaller than a cell (l_n < h):
    merged cores where a winding owns no cell used to raise a numpy reduction error."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.05, 0.95, size=(60, 2))
    ch = np.where(np.arange(60) % 2 == 0, 0.5, -0.5)
    ds = datasets.analytic_defects(pos, ch, n=128, l_n=0.005)
    # (pairs 2-4 cells apart with cores below a cell look like noise pairs: the default
    # confidence doubts them, the raw detector finds them)
    found = ds.hyperseed.defects(min_confidence=0.0)
    assert 50 <= len(found) <= 60 and found.total_charge == 0
    assert np.all(np.isfinite(found.positions)) and np.all(np.abs(found.charges) == 0.5)
    lines = ds.hyperseed.hyperstreamlines(spacing=0.02)  # the later stages work too
    assert len(lines) > 50


@pytest.mark.parametrize("n", [64, 65])
@pytest.mark.parametrize("q", [0.5, -0.5, 1.0])
def test_a_defect_on_the_domain_edge_is_treated_alike_on_every_edge(n, q):
    """Exactly on the rectangle's edge a defect is only half inside, and every edge
    treats it alike: a +-1/2 is enclosed by no loop in the domain and reported on none
    (it used to be found on some edges and missed on others, by the wrap's rounding or
    Q = 0 on an edge node; n = 65 puts it on a node, n = 64 between two). Any distance
    inside, it is found on every edge with its charge."""
    h = 1.0 / (n - 1)
    # (an integer defect closer than about half a cell turns the edge's director by more
    # than pi/2 in one cell: half its winding is then outside, alike on every edge)
    for inset in (0.0, 0.3 * h, 0.6 * h) if abs(q) == 0.5 else (0.0, 0.6 * h):
        found = []
        for pos in [(inset, 0.5), (1 - inset, 0.5), (0.5, inset), (0.5, 1 - inset)]:
            d = datasets.analytic_defects([pos], [q], n=n, l_n=0.03).hyperseed.defects()
            found.append(tuple(d.charges))
        if inset > 0.0:
            assert found == [(q,)] * 4, (inset, found)
        else:  # the same on every edge; a half charge on the edge is not enclosed at all
            assert len(set(found)) == 1, found
            assert abs(q) != 0.5 or found == [()] * 4, found
