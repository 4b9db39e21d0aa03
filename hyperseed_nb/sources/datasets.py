"""Built-in fields: analytic defect fields with exact ground truth, and the paper's cases.

The paper's three cases (``uniform_disk``, ``two_defect_disk``,
``many_defect_square``) are produced by :mod:`hyperseed_nb.simulate`.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .._validation import check_choice, check_nonnegative, check_positive
from ..errors import HyperseedWarning, ParameterError
from ..field.container import _variable, assemble, from_arrays, uniaxial_q
from .lines3d import (  # noqa: F401  (the 3-D analytic datasets, in hs.datasets)
    disclination_loop,
    true_lines,
    twist_line,
    twist_loop,
    wedge_line,
    wedge_pair,
)
from .simulate import simulate
from .simulate3d import quench3d as _quench3d
from .simulate3d import saturn_ring as _saturn_ring
from .textures import filament_image  # noqa: F401  (hs.datasets.filament_image)

CORES = ("melted", "biaxial", "none")


def _disk_mask(X: np.ndarray, Y: np.ndarray, center: tuple[float, float], radius: float):
    return (X - center[0]) ** 2 + (Y - center[1]) ** 2 <= radius**2


def analytic_defects(
    positions: Any = ((0.3, 0.5), (0.7, 0.5)),
    charges: Any = (0.5, -0.5),
    *,
    n: int = 128,
    extent: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0),
    S0: float = 0.6,
    l_n: float = 0.02,
    core: str = "melted",
    core_radius: float | None = None,
    core_floor: float = 0.0,
    phase: float = 0.0,
    disk: bool = False,
    noise: float = 0.0,
    rng: Any = None,
) -> xr.Dataset:
    """An in-plane director field with point defects of given charges, exactly known.

    The director angle is ``theta = phase + sum_k q_k atan2(y - y_k, x - x_k)``.
    With ``core="melted"`` Q = S0 f (n n - I/3) with ``f = prod tanh(r_k / r_c)``
    (the order melts in the core); with ``core="biaxial"`` the core turns into the
    oblate state ``-S0/2 (z z - I/3)`` (planar in Westin terms, c_p -> S0), as in
    Landau-de Gennes simulations; ``"none"`` keeps S constant (singular director).

    Parameters
    ----------
    positions : array_like, shape (k, 2)
        Defect positions (x, y); may be empty.
    charges : array_like, shape (k,)
        Topological charges (multiples of 1/2).
    n : int
        Grid points per side.
    extent : (xmin, xmax, ymin, ymax)
        Domain rectangle.
    S0 : float
        Bulk scalar order.
    l_n : float
        Nematic correlation length (stored in attrs).
    core : {"melted", "biaxial", "none"}
        Core structure.
    core_radius : float, optional
        The radius r_c of the core profile; defaults to ``l_n``.
    core_floor : float
        The order left at a core centre, as a fraction of S0 (``f`` runs from
        ``core_floor`` to 1): 0.2 mimics simulators whose cores only partly melt.
    phase : float
        Global rotation of the director (radians).
    disk : bool
        Add a mask of the largest disk inscribed in ``extent``.
    noise : float
        Standard deviation of Gaussian noise added to every independent Q
        component, relative to S0 (0.03 means 3 %).
    rng : int or numpy.random.Generator, optional
        Randomness for the noise.

    Returns
    -------
    xarray.Dataset
        A field with ``attrs`` ``l_n``, and the ground truth ``defect_x``,
        ``defect_y``, ``defect_charge``.
    """
    pos = np.asarray(positions, dtype=float).reshape(-1, 2)
    q = np.asarray(charges, dtype=float).reshape(-1)
    if pos.shape[0] != q.shape[0]:
        raise ParameterError(
            f"positions and charges must have the same length; got {pos.shape[0]} positions "
            f"and {q.shape[0]} charges."
        )
    if np.any(np.abs(2 * q - np.round(2 * q)) > 1e-9):
        raise ParameterError(f"charges must be multiples of 1/2; got {q.tolist()}.")
    check_choice(core, CORES, name="core")
    n = int(n)
    if n < 4:
        raise ParameterError(f"n must be >= 4 grid points; got {n}.")
    S0 = check_positive(S0, name="S0")
    l_n = check_positive(l_n, name="l_n")
    rc = check_positive(core_radius, name="core_radius", allow_none=True) or l_n
    noise = check_nonnegative(noise, name="noise")
    x0, x1, y0, y1 = map(float, extent)
    x = np.linspace(x0, x1, n)
    y = np.linspace(y0, y1, n)
    X, Y = np.meshgrid(x, y)
    theta = np.full_like(X, float(phase))
    f = np.ones_like(X)
    for (px, py), qk in zip(pos, q):
        theta += qk * np.arctan2(Y - py, X - px)
        f *= np.tanh(np.hypot(X - px, Y - py) / rc)
    floor = check_nonnegative(core_floor, name="core_floor")
    if floor >= 1:
        raise ParameterError(f"core_floor must be < 1; got {floor}.")
    f = floor + (1.0 - floor) * f
    director = np.stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)], axis=-1)
    if core == "none":
        f = np.ones_like(X)
    Q = uniaxial_q(director, S0 * f)
    if core == "biaxial":
        zz = np.diag([0.0, 0.0, 1.0]) - np.eye(3) / 3.0
        Q = Q + (-0.5 * S0 * (1.0 - f))[..., None, None] * zz
    if noise > 0:
        gen = np.random.default_rng(rng)
        E = gen.normal(scale=noise * S0, size=Q.shape)
        E = 0.5 * (E + np.swapaxes(E, -1, -2))
        E -= np.trace(E, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3.0
        Q = Q + E
    mask = None
    if disk:
        c = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
        mask = _disk_mask(X, Y, c, 0.5 * min(x1 - x0, y1 - y0))
    attrs = {
        "defect_x": pos[:, 0].copy(),
        "defect_y": pos[:, 1].copy(),
        "defect_charge": q.copy(),
        "source": f"hyperseed_nb.datasets.analytic_defects(core={core!r})",
    }
    return from_arrays(Q, x=x, y=y, mask=mask, l_n=l_n, attrs=attrs)


def uniform_field(
    angle: float = 0.0,
    *,
    n: int = 64,
    S0: float = 0.6,
    l_n: float = 0.02,
    disk: bool = False,
    extent: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0),
) -> xr.Dataset:
    """A uniform uniaxial field with the director at ``angle`` (radians) in the plane."""
    return analytic_defects(
        np.zeros((0, 2)), [], n=n, S0=S0, l_n=l_n, phase=angle, disk=disk, extent=extent
    )


# ---------------------------------------------------------------- the paper's three cases


def _code_key() -> str:
    """A digest of the simulator's and the datasets' source: a cached field is only
    reused by the code that made it."""
    global _CODE_KEY
    if _CODE_KEY is None:
        h = hashlib.sha256()
        for mod in ("simulate.py", "simulate3d.py", "ldg.py", "stepper.py", "datasets.py"):
            h.update((Path(__file__).parent / mod).read_bytes())
        _CODE_KEY = h.hexdigest()[:12]
    return _CODE_KEY


_CODE_KEY: str | None = None


def _cache_dir(cache: Any) -> Path:
    if cache is True:
        root = os.environ.get("HYPERSEED_NB_CACHE") or Path.home() / ".cache" / "hyperseed_nb"
        return Path(root) / _code_key()
    return Path(cache)


def _cached(name: str, cache: Any, make) -> xr.Dataset:
    """Run ``make()`` or load its result from ``<cache>/<name>.npz``.

    A damaged file (a truncated write, a full disk) is simulated again and replaced; an
    unwritable cache folder only costs the caching, never a second simulation."""
    if not cache:
        return make()
    path = _cache_dir(cache) / f"{name}.npz"
    if path.exists():
        try:
            return _load(path)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
            warnings.warn(
                f"dataset cache {path} is damaged ({e}); simulating it again.",
                HyperseedWarning,
                3,
            )
    ds = make()
    try:
        return _store(path, ds)
    except OSError as e:
        warnings.warn(
            f"dataset cache {path} is not writable ({e}); the result is not cached. "
            "Set HYPERSEED_NB_CACHE to a writable folder, or pass cache=False.",
            HyperseedWarning,
            3,
        )
        return ds


def _load(path: Path) -> xr.Dataset:
    with np.load(path, allow_pickle=False) as z:
        attrs = {k[5:]: z[k][()] for k in z.files if k.startswith("attr_")}
        attrs = {k: (v.item() if np.ndim(v) == 0 else v) for k, v in attrs.items()}
        get = {k: z[k] for k in ("mask", "z", "t") if k in z.files}
        # (no second copy and no value checks: np.load's arrays are fresh, the zip's
        # checksums catch a damaged file, and the field was validated when stored)
        ds = assemble(
            z["Q"],
            x=z["x"],
            y=z["y"],
            z=get.get("z"),
            t=get.get("t"),
            mask=get.get("mask"),
            attrs=attrs,
        )
        if "free_energy" in z.files:
            ds["free_energy"] = _variable(("t",), z["free_energy"])
        return ds


def _store(path: Path, ds: xr.Dataset) -> xr.Dataset:
    path.parent.mkdir(parents=True, exist_ok=True)
    names = ("Q", "x", "y", "z", "t", "free_energy")
    arrays = {k: ds[k].values for k in names if k in ds.variables and (k != "t" or "t" in ds.dims)}
    if "mask" in ds:
        arrays["mask"] = ds["mask"].values
    arrays.update({f"attr_{k}": np.asarray(v) for k, v in ds.attrs.items()})
    # a temporary name of its own: two kernels simulating the same dataset at once
    # must not write into one file; the rename is atomic, so readers see whole files
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".npz", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return ds


def uniform_disk(*, n: int = 121, angle: float = 0.0, cache: Any = True) -> xr.Dataset:
    """The paper's first case: uniform, defect-free alignment in a disk of diameter 1.

    ``l_n = 0.02``; uniform anchoring along ``angle`` at the rim; two snapshots.

    Parameters
    ----------
    n : int
        Grid points per side (default 121: h ~ l_n / 2.2).
    angle : float
        Director angle in radians.
    cache : bool or path
        Load the result from, or store it as, ``.npz`` (default True: in
        ``$HYPERSEED_NB_CACHE`` or ``~/.cache/hyperseed_nb``, under a key of the
        simulator's source, so new code never reads an old result); False simulates.
    """

    def make():
        return simulate(
            n=n,
            domain="disk",
            anchoring="uniform",
            initial="uniform",
            angle=angle,
            l_n=0.02,
            times=(1.0, 5.0),
            margin=5,
        )

    return _cached(f"uniform_disk_{n}_{angle:.6f}", cache, make)


def two_defect_disk(*, n: int = 121, cache: Any = True) -> xr.Dataset:
    """The paper's second case: a disk of diameter 1 (l_n = 0.02) with two +1/2 defects.

    Homeotropic (radial) anchoring imposes total charge +1, which splits into
    two +1/2 defects; they start at x = +-0.15 and relax to t = 50 (three snapshots).
    """

    def make():
        return simulate(
            n=n,
            domain="disk",
            anchoring="homeotropic",
            initial="defects",
            defects=([(-0.15, 0.0), (0.15, 0.0)], [0.5, 0.5]),
            l_n=0.02,
            times=(5.0, 20.0, 50.0),
            margin=5,
        )

    return _cached(f"two_defect_disk_{n}", cache, make)


def many_defect_square(
    *, n: int = 256, times: Any = (10.0, 20.0, 40.0, 80.0), rng: Any = 0, cache: Any = True
) -> xr.Dataset:
    """The paper's third case: a unit square (periodic) with many defects, l_n = 0.008.

    An in-plane isotropic quench (seeded by ``rng``) coarsening; the default
    snapshots t = 10, 20, 40, 80 hold 74, 36, 24 and 20 defects (half of each sign).
    """
    times = tuple(float(t) for t in np.atleast_1d(times))

    def make():
        return simulate(
            n=n,
            domain="square",
            boundary="periodic",
            initial="random",
            l_n=0.008,
            times=times,
            rng=rng,
        )

    key = "_".join(f"{t:g}" for t in times)
    if not isinstance(rng, (int, np.integer)):  # a Generator is no cache key
        if cache is not True and cache:
            raise ParameterError("a cache folder needs an integer rng seed (the cache key).")
        cache = False
    return _cached(f"many_defect_square_{n}_{key}_{rng}", cache, make)


def saturn_ring(*, n: int = 64, cache: Any = True, **options: Any) -> xr.Dataset:
    """A colloid with strong homeotropic anchoring and its Saturn ring (3-D LdG, relaxed).

    See :func:`hyperseed_nb.sources.simulate3d.saturn_ring` for ``options``; the
    result is cached like the 2-D datasets (about 20 s to simulate at n = 64).
    """
    key = "saturn_ring_" + "_".join(f"{k}{v}" for k, v in sorted({"n": n, **options}.items()))
    return _cached(key, cache, lambda: _saturn_ring(n=n, **options))


def quench3d(*, n: int = 64, cache: Any = True, **options: Any) -> xr.Dataset:
    """A periodic 3-D isotropic-nematic quench whose disclination lines coarsen (t = 10-80).

    See :func:`hyperseed_nb.sources.simulate3d.quench3d` for ``options``; cached
    (about 10 s to simulate at n = 64).
    """
    key = "quench3d_" + "_".join(f"{k}{v}" for k, v in sorted({"n": n, **options}.items()))
    return _cached(key, cache, lambda: _quench3d(n=n, **options))
