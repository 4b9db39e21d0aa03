"""The packed arrays of the tracing kernels: one layout each, filled and read by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hyperseed_nb as hs
from hyperseed_nb.field.context import FieldContext
from hyperseed_nb.topology.domain import Domain
from hyperseed_nb.tracing import SampleHash, TraceField, TraceSettings, layout
from hyperseed_nb.tracing.hash3d import new_hash
from hyperseed_nb.tracing.layout import GRID2, LATTICE3, SETTINGS2, SETTINGS3, Layout
from hyperseed_nb.tracing.samples import NCX, NCY, X0, Y0
from hyperseed_nb.tracing.tracer3d import TraceField3D, _cfg

LAYOUTS = {"SETTINGS2": SETTINGS2, "SETTINGS3": SETTINGS3, "GRID2": GRID2, "LATTICE3": LATTICE3}


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_pack_refuses_a_missing_or_an_unknown_name(name):
    lay = LAYOUTS[name]
    full = {n: np.zeros(w) if w > 1 else 0.0 for n, w in lay.widths.items()}
    assert lay.pack(**full).shape == (lay.size,)
    first = lay.names[0]
    with pytest.raises(TypeError, match=f"missing \\['{first}'\\]"):
        lay.pack(**{k: v for k, v in full.items() if k != first})
    with pytest.raises(TypeError, match="unknown \\['stpe'\\]"):
        lay.pack(**full, stpe=1.0)
    with pytest.raises(TypeError):
        lay.pack()


def test_pack_refuses_a_value_of_the_wrong_width():
    lay = Layout("a", ("v", 3))
    assert lay.pack(a=True, v=(1, 2, 3)).tolist() == [1.0, 1.0, 2.0, 3.0]
    with pytest.raises(ValueError, match="3 values"):
        lay.pack(a=1.0, v=(1.0, 2.0))
    with pytest.raises(ValueError, match="a number"):
        lay.pack(a=(1.0,), v=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError):
        Layout("a", "a")  # a repeated name
    with pytest.raises(ValueError):
        lay.unpack(np.zeros(3))


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_each_slot_has_one_constant_and_unpack_inverts_pack(name):
    """The constants the kernels index with are the slots' indices, by name."""
    lay = LAYOUTS[name]
    for slot, start in lay.starts.items():
        assert getattr(layout, slot.upper()) == start
        assert slot.upper() in layout.__all__
    rng = np.random.default_rng(0)
    values = {n: rng.normal(size=w) if w > 1 else rng.normal() for n, w in lay.widths.items()}
    packed = lay.pack(**values)
    back = lay.unpack(packed)
    assert list(back) == list(lay.names)
    for n, v in values.items():
        np.testing.assert_array_equal(back[n], v)
    np.testing.assert_array_equal(lay.pack(**back), packed)


def test_the_3d_settings_extend_the_2d_ones():
    """SETTINGS3 keeps SETTINGS2's slots where they are: one STEP, one MAX_STEPS, ..."""
    assert SETTINGS3.names[: len(SETTINGS2.names)] == SETTINGS2.names
    for n, s in SETTINGS2.starts.items():
        assert SETTINGS3.starts[n] == s


def test_the_2d_settings_round_trip_by_name():
    st = TraceSettings(step=0.4, max_angle=30.0, cl_stop=0.2, integrator="rk4")
    h, diagonal, cl_bulk = 0.01, 2.5, 0.6
    cfg = st.kernel_config(h, diagonal, cl_bulk)
    got = SETTINGS2.unpack(cfg)
    assert got == {
        "step": 0.4 * h,
        "max_steps": float(math.ceil(diagonal / (0.4 * h)) + 1),
        "max_length": diagonal,
        "cl_stop": 0.2 * cl_bulk,
        "cos_max": math.cos(math.radians(30.0)),
        "rk4": 1.0,
    }
    assert SETTINGS2.unpack(TraceSettings().kernel_config(h, diagonal, cl_bulk))["rk4"] == 0.0
    np.testing.assert_array_equal(SETTINGS2.pack(**got), cfg)
    assert cfg[layout.MAX_STEPS] == got["max_steps"] and cfg[layout.COS_MAX] == got["cos_max"]


def test_the_3d_settings_round_trip_by_name():
    sat = hs.datasets.saturn_ring(n=16, radius_cells=4)
    Q = sat["Q"].values
    f = TraceField3D.from_arrays(
        Q, sat.x.values, sat.y.values, sat.z.values, valid=np.isfinite(Q).all(axis=(-1, -2)),
        periodic=False,
    )  # fmt: skip
    st = TraceSettings(max_angle=40.0)
    spacing, r_core = 0.1, 0.02
    got = SETTINGS3.unpack(_cfg(f, st, r_core, spacing, True))
    base = SETTINGS2.unpack(st.kernel_config(f.h, 4.0 * f.diagonal, f.cl_bulk))
    assert {k: got[k] for k in base} == base
    hlen = base["step"]
    assert {k: got[k] for k in SETTINGS3.names if k not in base} == {
        "r_core": r_core,
        "d_test": spacing / 2,
        "d_sep": spacing,
        "lag": max(2 * spacing, 4 * hlen),
        "d_close": spacing / 2,
        "min_length": spacing,
        "fill": 1.0,
        "stride": float(max(1, round(spacing / hlen))),
    }
    assert SETTINGS3.unpack(_cfg(f, st, r_core, spacing, False))["fill"] == 0.0


def test_the_geometry_by_name_and_one_bounding_box_order():
    """The kernels' grids unpack by name; every Python-side box is (xmin, xmax, ymin, ymax)."""
    x = np.linspace(-1.0, 3.0, 41)
    y = np.linspace(0.5, 1.5, 21)
    X, Y = np.meshgrid(x, y)
    ds = hs.from_director(np.stack([np.cos(X), np.sin(X)], -1), np.full(X.shape, 0.5), x=x, y=y)
    field = TraceField(ds["Q"].values, x, y)
    g = GRID2.unpack(field.geom)
    assert (g["xmin"], g["ymin"], g["xmax"], g["ymax"]) == (-1.0, 0.5, 3.0, 1.5)
    assert (g["inv_dx"], g["inv_dy"]) == (1 / 0.1, 1 / 0.05)
    ctx = FieldContext.from_dataset(ds)
    assert field.bounds == ctx.bounds == Domain.from_context(ctx).bounds == (-1.0, 3.0, 0.5, 1.5)
    # the sample hash takes the same box: cells over x from -1 to 3, over y from 0.5 to 1.5
    hsh = SampleHash(field.bounds, 0.5, 16)
    assert (hsh.hc[X0], hsh.hc[Y0], hsh.hc[NCX], hsh.hc[NCY]) == (-1.0, 0.5, 9.0, 3.0)

    z = np.linspace(0.0, 0.6, 7)
    Q3 = np.zeros((7, 21, 41, 3, 3))
    Q3[..., 0, 0], Q3[..., 1, 1], Q3[..., 2, 2] = 1 / 3, -1 / 6, -1 / 6
    f3 = TraceField3D.from_arrays(Q3, x, y, z, valid=np.ones((7, 21, 41), bool), periodic=True)
    g3 = LATTICE3.unpack(f3.geo)
    np.testing.assert_array_equal(g3["origin"], [-1.0, 0.5, 0.0])
    np.testing.assert_allclose(g3["inv_spacing"], [10.0, 20.0, 10.0])
    np.testing.assert_allclose(g3["period"], [4.1, 1.05, 0.7])
    np.testing.assert_array_equal(g3["count"], [41, 21, 7])
    assert g3["periodic"] == 1.0 and f3.periodic
    np.testing.assert_array_equal(f3.origin, g3["origin"])
    np.testing.assert_array_equal(f3.period, g3["period"])
    hg = LATTICE3.unpack(new_hash(f3.origin, f3.period, 0.2, True, 8)[0])
    np.testing.assert_array_equal(hg["count"], np.floor(g3["period"] / 0.2))
    np.testing.assert_array_equal(hg["inv_spacing"], hg["count"] / g3["period"])


def test_a_kernel_reads_its_settings_by_name():
    """A cfg packed by name steers the compiled tracer: the step count stops the line."""
    from hyperseed_nb.tracing.kernels import STEPS, _trace_one
    from hyperseed_nb.tracing.samples import HC_SIZE

    x = np.linspace(0.0, 1.0, 21)
    X, _ = np.meshgrid(x, x)
    ds = hs.from_director(np.stack([np.ones_like(X), np.zeros_like(X)], -1), 0.5, x=x, y=x)
    field = TraceField(ds["Q"].values, x, x)
    cfg = SETTINGS2.pack(
        step=0.02, max_steps=3, max_length=10.0, cl_stop=0.0, cos_max=-1.0, rk4=False
    )
    head, si = np.full(1, -1, np.int64), np.zeros((1, 3), np.int64)
    sf, cnt, hc = np.zeros((1, 3)), np.zeros(1, np.int64), np.zeros(HC_SIZE)
    out = np.empty((10, 2))
    cores = np.zeros((0, 3))
    args = (field.q, field.trace_mask, field.geom, cfg, cores, head, si, sf, cnt, hc)
    n, code = _trace_one(*args, 0.2, 0.5, 1.0, 0.0, out)
    assert (n, code) == (4, STEPS)
    np.testing.assert_allclose(out[:n, 0], [0.2, 0.22, 0.24, 0.26])
