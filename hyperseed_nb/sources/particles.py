"""Particle simulations to Q fields: coarse-graining particle orientations onto a grid.

:func:`from_particles` turns particle positions and orientations (rods, ellipsoids,
dipoles: any headless axis ``u``) into a field Dataset. Each particle is binned into the
cell of its nearest grid node (``count``, per cell), its ``u u`` is summed there, and both
sums are smoothed with one Gaussian kernel (``scipy.ndimage.gaussian_filter``; wrapped on
periodic axes) and divided: a normalised convolution, so a node's tensor is the
kernel-weighted mean over the particles near it, whatever their density.

Conventions (the package's, as :func:`~hyperseed_nb.field.container.from_director`):

* 3-D orientations give ``Q = <u u> - I/3``, so ``Q = S (n n - I/3)`` with ``S = <P2>``
  (1 for aligned particles, 0 for isotropic ones) and ``n`` the mean axis.
* In-plane orientations of 2-D particles (``(N, 2)`` arrays, or ``(N, 3)`` ones with
  every ``|u_z| <= 1e-6``) give, by default (``planar="uniaxial"``), the uniaxial
  ``Q = S2 (n n - I/3)`` with the 2-D order ``S2 = |<exp(2 i theta)>|`` and ``n`` at
  ``arg <exp(2 i theta)> / 2``: zz = -S2/3, as the package's 2-D simulations and analytic
  fields, so S and the eigen-analysis read as for them (cores melt, S -> 0).
  ``planar="confined"`` keeps the literal ``<u u> - I/3`` of vectors in the plane (zz =
  -1/3; the in-plane order then shows as biaxiality).
* ``u`` and ``-u`` are the same particle: the tensor is quadratic in ``u`` and the kernel
  weights depend on positions only (orientations are normalised, never weighted by length).

Kernel width: the Gaussian's standard deviation is ``width = l_n / 2`` by default, where
``l_n`` is the nematic correlation length given (else the package's default, 2 grid cells,
so ``width`` is one cell). A kernel of half the core size averages the particles of about
``4 pi width^2`` (2-D) or ``(4 pi)^(3/2) width^3`` (3-D) of area/volume without widening
the defect cores beyond ``l_n``. It is truncated at ``truncate`` standard deviations (4).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import xarray as xr

from .._validation import check_choice, check_nonnegative, check_positive
from ..errors import FieldError, ParameterError
from ..field.container import from_arrays

PLANAR = ("uniaxial", "confined")
DEFAULT_MIN_COUNT = 0.5
"""Default ``min_count``: cells with a filtered count below half a particle are outside."""
PLANAR_TOL = 1e-6
_AXES = ("x", "y", "z")


def _as_frames(positions: Any, orientations: Any) -> tuple[list, list, bool]:
    """(positions per frame, orientations per frame, is a time series)."""
    series = isinstance(positions, (list, tuple))
    if series != isinstance(orientations, (list, tuple)):
        raise FieldError(
            "positions and orientations must both be arrays or both be lists of per-snapshot "
            f"arrays; got a {type(positions).__name__} and a {type(orientations).__name__}."
        )
    if series:
        P = [np.asarray(p, dtype=float) for p in positions]
        U = [np.asarray(u, dtype=float) for u in orientations]
    else:
        p, u = np.asarray(positions, dtype=float), np.asarray(orientations, dtype=float)
        series = p.ndim == 3
        if p.ndim not in (2, 3) or u.ndim != p.ndim:
            raise FieldError(
                f"positions must be (N, 2|3) or (t, N, 2|3) with orientations of the same "
                f"rank; got positions {p.shape} and orientations {u.shape}."
            )
        P, U = (list(p), list(u)) if series else ([p], [u])
    if len(P) != len(U):
        raise FieldError(
            f"positions and orientations must have one entry per snapshot; got {len(P)} and "
            f"{len(U)} snapshots."
        )
    if not P:
        raise FieldError("No snapshots: positions is an empty list; pass at least one frame.")
    return P, U, series


def _check_frame(p: np.ndarray, u: np.ndarray, k: int, dim: int, series: bool) -> np.ndarray:
    """Check one frame; return its unit orientations."""
    at = f" (snapshot {k})" if series else ""
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise FieldError(f"positions{at} must have shape (N, 2) or (N, 3); got {p.shape}.")
    if p.shape[1] != dim:
        fix = (
            "pass z=... for a 3-D grid, or positions[:, :2] for the field of the xy-plane"
            if dim == 2
            else "drop z= for a 2-D grid, or give (N, 3) positions"
        )
        raise FieldError(
            f"positions{at} are {p.shape[1]}-D (shape {p.shape}) but the grid is {dim}-D; {fix}."
        )
    if u.ndim != 2 or u.shape[1] not in (2, 3) or (dim == 3 and u.shape[1] != 3):
        want = "(N, 3)" if dim == 3 else "(N, 2) or (N, 3)"
        raise FieldError(
            f"orientations{at} must have shape {want} for {dim}-D particles; got {u.shape}."
        )
    if u.shape[0] != p.shape[0]:
        raise FieldError(
            f"positions and orientations{at} must have the same length; got {p.shape[0]} "
            f"positions and {u.shape[0]} orientations. Pass one orientation per particle."
        )
    if p.shape[0] == 0:
        raise FieldError(f"No particles{at}: positions is empty; a field needs particles.")
    for name, a in (("positions", p), ("orientations", u)):
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            raise FieldError(
                f"{name}{at} hold {int(bad.sum())} of {len(a)} rows with NaN or inf (first at "
                f"index {int(np.argmax(bad))}). Expected finite values; drop those particles "
                "first, e.g. keep = np.isfinite(a).all(axis=1)."
            )
    norm = np.linalg.norm(u, axis=1)
    zero = norm <= 1e-12 * float(norm.max())
    if zero.any():
        raise FieldError(
            f"orientations{at} hold {int(zero.sum())} zero-length vectors (first at index "
            f"{int(np.argmax(zero))}); an orientation must be a nonzero axis. Drop those "
            "particles, or give their body axis."
        )
    return u / norm[:, None]


def _grid_axes(coords: list, box: Any, P: list, dim: int) -> tuple[list[np.ndarray], np.ndarray]:
    """The node coordinates per axis and the box (dim, 2); an int n means n cells over the box."""
    ints = [isinstance(c, (int, np.integer)) for c in coords]
    bounds = None if box is None else np.asarray(box, dtype=float)
    if bounds is not None:
        if bounds.shape != (dim, 2) or not np.all(np.isfinite(bounds)):
            raise ParameterError(
                f"box must be {dim} (lo, hi) pairs, shape ({dim}, 2); got "
                f"{np.asarray(box).tolist()}. Example: box=[(0, Lx), (0, Ly)]."
            )
        if np.any(bounds[:, 1] <= bounds[:, 0]):
            raise ParameterError(f"box must have hi > lo on every axis; got {bounds.tolist()}.")
    if any(ints) and bounds is None:
        allp = np.concatenate(P, axis=0)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        span = np.maximum(hi - lo, 1e-12 * np.maximum(np.abs(hi), 1.0))
        bounds = np.stack([lo, lo + span], axis=1)
    axes = []
    for a, (c, is_int) in enumerate(zip(coords, ints)):
        if is_int:
            n = int(c)
            if n < 2:
                raise ParameterError(f"{_AXES[a]} as a cell count must be >= 2; got {n}.")
            h = (bounds[a, 1] - bounds[a, 0]) / n
            axes.append(bounds[a, 0] + (np.arange(n) + 0.5) * h)
        else:
            v = np.asarray(c, dtype=float)
            if v.ndim != 1 or v.size < 2 or not np.all(np.isfinite(v)) or np.any(np.diff(v) <= 0):
                raise FieldError(
                    f"{_AXES[a]} must be increasing 1-D grid coordinates (>= 2 values) or a "
                    f"number of cells; got {np.asarray(c).shape if v.ndim else c!r}."
                )
            axes.append(v.copy())
    if bounds is None:  # the grid's cells
        bounds = np.array([[v[0] - _h(v) / 2, v[-1] + _h(v) / 2] for v in axes])
    return axes, bounds


def _h(v: np.ndarray) -> float:
    return float((v[-1] - v[0]) / (v.size - 1))


def _periodic_axes(periodic: Any, dim: int) -> tuple[bool, ...]:
    if isinstance(periodic, (bool, np.bool_, int, np.integer)):
        return (bool(periodic),) * dim
    flags = tuple(bool(f) for f in periodic)
    if len(flags) != dim:
        raise ParameterError(
            f"periodic must be a bool or one flag per axis ({dim}); got {list(periodic)}."
        )
    return flags


def _check_period(v: np.ndarray, lo: float, hi: float, name: str) -> None:
    L, n, h = hi - lo, v.size, _h(v)
    if abs(n * h - L) > 1e-5 * L:
        raise FieldError(
            f"A periodic box of length {L:.6g} along {name} needs a grid that tiles it (n * h = "
            f"L); got {n} nodes spaced {h:.6g} (n * h = {n * h:.6g}). Use {name} = {lo:.6g} + "
            f"(np.arange(n) + 0.5) * {L:.6g} / n, or {name}=n (a number of cells)."
        )


def _outside(p: np.ndarray, bounds: np.ndarray, per: tuple, k: int, series: bool) -> None:
    fixed = [a for a in range(len(per)) if not per[a]]
    if not fixed:
        return
    out = np.zeros(len(p), dtype=bool)
    for a in fixed:
        out |= (p[:, a] < bounds[a, 0]) | (p[:, a] > bounds[a, 1])
    if out.any():
        i = int(np.argmax(out))
        box = ", ".join(f"{_AXES[a]} in [{bounds[a, 0]:.6g}, {bounds[a, 1]:.6g}]" for a in fixed)
        at = f" in snapshot {k}" if series else ""
        raise FieldError(
            f"{int(out.sum())} of {len(p)} particles{at} lie outside the non-periodic box "
            f"({box}); the first is particle {i} at {np.round(p[i], 6).tolist()}. Expected "
            "positions inside the box: pass the simulation's box=..., periodic=True if it "
            "wraps, or drop the particles outside first."
        )


def _flat_index(
    p: np.ndarray, axes: list, bounds: np.ndarray, per: tuple, pad: list
) -> tuple[np.ndarray, np.ndarray]:
    """Flat index into the padded grid of every kept particle's nearest node, and the
    keep mask (particles farther off a non-periodic grid than the kernel reaches drop)."""
    idx, keep = [], np.ones(len(p), dtype=bool)
    for a in range(len(axes)):
        v, h, n = axes[a], _h(axes[a]), axes[a].size
        i = np.floor((p[:, a] - v[0]) / h + 0.5).astype(np.int64)
        if per[a]:
            i = np.mod(i, n)
        else:  # a particle on a box face goes into the cell inside the box
            first = int(np.floor((bounds[a, 0] - v[0]) / h + 0.5 + 1e-9))
            last = int(np.ceil((bounds[a, 1] - v[0]) / h + 0.5 - 1e-9)) - 1
            i = np.clip(i, first, last) + pad[a]
            keep &= (i >= 0) & (i < n + 2 * pad[a])
        idx.append(i)
    shape = tuple(axes[a].size + 2 * pad[a] for a in range(len(axes)))
    order = [idx[a][keep] for a in reversed(range(len(axes)))]  # (z,) y, x
    return np.ravel_multi_index(order, shape[::-1]), keep


def _smooth(arr: np.ndarray, sigma: list, per: tuple, pad: list, truncate: float) -> np.ndarray:
    """Gaussian-filtered ``arr`` (padded grid, dims (z,) y, x), cropped to the grid."""
    s, modes = sigma[::-1], ["wrap" if f else "constant" for f in per[::-1]]
    from scipy.ndimage import gaussian_filter  # (at first use: import hyperseed_nb stays light)

    out = gaussian_filter(arr, s, mode=modes, truncate=truncate) if max(s) > 0 else arr
    crop = tuple(slice(p, out.shape[d] - p) for d, p in enumerate(pad[::-1]))
    return out[crop]


def _q_frame(
    p: np.ndarray,
    u: np.ndarray,
    axes: list,
    bounds: np.ndarray,
    per: tuple,
    pad: list,
    sigma: list,
    truncate: float,
    planar: str | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Q, count, filtered count) of one snapshot."""
    flat, keep = _flat_index(p, axes, bounds, per, pad)
    u = u[keep]
    shape = tuple(axes[a].size + 2 * pad[a] for a in reversed(range(len(axes))))
    size = int(np.prod(shape))

    def deposit(w: np.ndarray | None = None) -> np.ndarray:
        return np.bincount(flat, weights=w, minlength=size).astype(float).reshape(shape)

    raw = deposit()
    count = _smooth(raw, sigma, per, pad, truncate)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = np.where(count > 0, 1.0 / count, np.nan)
    if planar is not None:
        c = _smooth(deposit(u[:, 0] ** 2 - u[:, 1] ** 2), sigma, per, pad, truncate) * inv
        s = _smooth(deposit(2 * u[:, 0] * u[:, 1]), sigma, per, pad, truncate) * inv
        Q = np.zeros(c.shape + (3, 3))
        if planar == "uniaxial":
            S2 = np.hypot(c, s)
            Q[..., 0, 0], Q[..., 1, 1], Q[..., 2, 2] = c / 2 + S2 / 6, -c / 2 + S2 / 6, -S2 / 3
        else:
            Q[..., 0, 0], Q[..., 1, 1] = (1 + c) / 2 - 1 / 3, (1 - c) / 2 - 1 / 3
            Q[..., 2, 2] = -1.0 / 3.0
        Q[..., 0, 1] = Q[..., 1, 0] = s / 2
    else:
        Q = np.empty(count.shape + (3, 3))
        for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
            m = _smooth(deposit(u[:, i] * u[:, j]), sigma, per, pad, truncate) * inv
            Q[..., i, j] = Q[..., j, i] = m - (1.0 / 3.0 if i == j else 0.0)
        tr = np.trace(Q, axis1=-2, axis2=-1) / 3.0  # round-off of |u| = 1
        Q -= tr[..., None, None] * np.eye(3)
    crop = tuple(slice(q, raw.shape[d] - q) for d, q in enumerate(pad[::-1]))
    return Q, raw[crop].astype(np.int64), count


def from_particles(
    positions: Any,
    orientations: Any,
    *,
    x: Any,
    y: Any,
    z: Any = None,
    t: Any = None,
    box: Any = None,
    periodic: bool | Sequence[bool] = False,
    mask: Any = None,
    l_n: float | None = None,
    width: float | None = None,
    min_count: float = DEFAULT_MIN_COUNT,
    truncate: float = 4.0,
    planar: str = "uniaxial",
    attrs: dict | None = None,
) -> xr.Dataset:
    """Coarse-grain particle orientations into a Q field (see the module notes).

    Parameters
    ----------
    positions : array_like
        ``(N, 2)`` or ``(N, 3)`` particle positions; ``(t, N, d)`` or a list of
        ``(N_k, d)`` arrays (N may differ) for a time series.
    orientations : array_like
        Particle axes, one per particle and laid out as ``positions``: ``(N, 3)``, or for 2-D
        particles ``(N, 2)`` or ``(N, 3)``. Normalised here; ``u`` and ``-u`` are the same.
    x, y, z : array_like or int
        Uniform increasing node coordinates (``z`` for a 3-D field), or a number of cells:
        the box (or the particles' bounding box) is cut into that many, nodes at their centres.
    t : array_like, optional
        Snapshot times of a series (default ``0, 1, ...``).
    box : array_like, optional
        The simulation box, ``(d, 2)``: (lo, hi) per axis. Default: the grid's cells (each
        node the centre of a cell of the grid spacing), or with cell counts the particles'
        bounding box.
    periodic : bool or sequence of bool
        The box wraps (all axes, or per axis): positions are wrapped and so is the kernel;
        the grid must then tile the box (``n * h = L``). Non-periodic boxes refuse particles
        outside them.
    mask : array_like of bool, optional
        ``(ny, nx)`` or ``(nz, ny, nx)``, True inside; combined with the ``min_count`` mask.
    l_n : float, optional
        Nematic correlation length (stored in attrs); sets the default ``width``.
    width : float, optional
        Standard deviation of the Gaussian kernel, in units of x (0: no smoothing, cell
        means). Default ``l_n / 2``, or one grid cell without ``l_n``.
    min_count : float
        Nodes whose filtered count (kernel-weighted particles per cell) is below this, in
        any snapshot, are outside the mask.
    truncate : float
        The kernel is cut at this many standard deviations.
    planar : {"uniaxial", "confined"}
        The Q of in-plane orientations of 2-D particles (see the module notes).
    attrs : dict, optional
        Extra attributes.

    Returns
    -------
    xarray.Dataset
        The field: ``Q``, the per-cell particle ``count`` and the ``count_filtered``
        (both with the grid's dims, and ``t`` for a series), a ``mask`` when some nodes are
        outside, and attrs ``source``, ``kernel``, ``kernel_width``, ``kernel_rule``,
        ``kernel_truncate``, ``min_count``, ``n_particles``, ``box``, ``periodic``, ``planar``.

    Raises
    ------
    FieldError
        Wrong shapes or dims, mismatched lengths, NaN values, zero-length orientations,
        particles outside a non-periodic box, or no node with ``min_count`` particles.
    """
    P, U, series = _as_frames(positions, orientations)
    dim = 2 if z is None else 3
    U = [_check_frame(p, u, k, dim, series) for k, (p, u) in enumerate(zip(P, U))]
    check_choice(planar, PLANAR, name="planar")
    min_count = check_positive(min_count, name="min_count")
    truncate = check_positive(truncate, name="truncate")
    per = _periodic_axes(periodic, dim)
    if any(per) and box is None and any(isinstance(c, (int, np.integer)) for c in (x, y, z)):
        raise ParameterError(
            "A periodic grid given as a number of cells needs the box: pass box=[(lo, hi), ...]."
        )
    if t is not None and not series:
        raise FieldError("t was given for a single snapshot; pass (t, N, d) positions or a list.")
    axes, bounds = _grid_axes([x, y] + ([z] if dim == 3 else []), box, P, dim)
    for a in range(dim):
        if per[a]:
            _check_period(axes[a], bounds[a, 0], bounds[a, 1], _AXES[a])
    for k, p in enumerate(P):
        _outside(p, bounds, per, k, series)
    h = min(_h(v) for v in axes)
    l_n = check_positive(l_n, name="l_n", allow_none=True)
    if width is None:
        width = (l_n if l_n is not None else 2.0 * h) / 2.0
        rule = "l_n / 2" if l_n is not None else "one grid cell (l_n / 2, l_n = 2 cells)"
    else:
        width = check_nonnegative(width, name="width")
        rule = "given"
    sigma = [width / _h(v) for v in axes]
    pad = [0 if per[a] else int(truncate * sigma[a] + 0.5) for a in range(dim)]
    planar_in = dim == 2 and all(
        u.shape[1] == 2 or np.all(np.abs(u[:, 2]) <= PLANAR_TOL) for u in U
    )
    grid = ("z", "y", "x")[3 - dim :]
    Qs, counts, filtered = [], [], []
    for p, u in zip(P, U):
        Q, c, f = _q_frame(
            p, u, axes, bounds, per, pad, sigma, truncate, planar if planar_in else None
        )
        Qs.append(Q)
        counts.append(c)
        filtered.append(f)
    enough = np.all([f >= min_count for f in filtered], axis=0)
    if mask is not None and np.shape(mask) != enough.shape:
        raise FieldError(
            f"mask must have the grid's shape {enough.shape} ({', '.join(grid)}); got "
            f"{np.shape(mask)}."
        )
    inside = enough if mask is None else enough & np.asarray(mask, dtype=bool)
    if not inside.any():
        best = max(float(f.max()) for f in filtered)
        where = " inside the mask" if mask is not None and enough.any() else ""
        raise FieldError(
            f"No grid node{where} has a filtered particle count >= min_count={min_count:g} "
            f"(the largest anywhere is {best:.3g} particles per cell). Expected particles on "
            "the grid: use a coarser grid, a wider kernel (width=), a lower min_count, or "
            "check that the grid and the mask cover the particles."
        )
    for Q in Qs:
        Q[~inside] = 0.0
    info = {
        "source": "hyperseed_nb.from_particles",
        "kernel": "gaussian",
        "kernel_width": float(width),
        "kernel_rule": rule,
        "kernel_truncate": float(truncate),
        "binning": "nearest grid node",
        "min_count": float(min_count),
        "n_particles": np.array([len(p) for p in P], dtype=np.int64) if series else len(P[0]),
        "box": bounds.reshape(-1).copy(),
        "periodic": int(all(per)),
        "periodic_axes": np.array(per, dtype=np.int64),
        "planar": planar if planar_in else "3-D orientations",
    }
    info.update(attrs or {})
    Qa = np.stack(Qs) if series else Qs[0]
    tt = (np.arange(len(P)) if t is None else t) if series else None
    ds = from_arrays(
        Qa,
        x=axes[0],
        y=axes[1],
        z=axes[2] if dim == 3 else None,
        t=tt,
        mask=None if inside.all() else inside,
        l_n=l_n,
        attrs=info,
    )
    lead = ("t",) if series else ()
    ds["count"] = (lead + grid, np.stack(counts) if series else counts[0])
    ds["count_filtered"] = (lead + grid, np.stack(filtered) if series else filtered[0])
    return ds


def sample_particles(
    director: Callable[[np.ndarray], np.ndarray],
    box: Any,
    n: int,
    *,
    scatter: float = 10.0,
    rng: Any = None,
) -> tuple[np.ndarray, np.ndarray]:
    """A synthetic particle set of a known director field: positions uniform in ``box``,
    each particle along the local director tilted by a Gaussian angle, with a random sign.

    Parameters
    ----------
    director : callable
        ``director(points (N, d)) -> (N, 2|3)`` axes (need not be unit).
    box : array_like, shape (d, 2)
        (lo, hi) per axis; d = 2 or 3.
    n : int
        Number of particles.
    scatter : float
        Standard deviation of the tilt, in degrees: in the plane for in-plane directors of
        2-D particles, else a 2-D Gaussian tilt about the director.
    rng : int or numpy.random.Generator, optional
        Randomness.

    Returns
    -------
    positions, orientations : ndarray
        ``(n, d)`` and unit ``(n, 2)`` (in-plane) or ``(n, 3)`` vectors.
    """
    gen = np.random.default_rng(rng)
    b = np.asarray(box, dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] not in (2, 3) or np.any(b[:, 1] <= b[:, 0]):
        raise ParameterError(f"box must be 2 or 3 (lo, hi) pairs; got {np.asarray(box).tolist()}.")
    n = int(n)
    if n < 1:
        raise ParameterError(f"n must be >= 1 particles; got {n}.")
    sd = np.radians(check_nonnegative(scatter, name="scatter"))
    pos = b[:, 0] + gen.random((n, b.shape[0])) * (b[:, 1] - b[:, 0])
    d = np.asarray(director(pos), dtype=float)
    sign = gen.choice([-1.0, 1.0], size=(n, 1))
    if d.shape[1] == 2 or (b.shape[0] == 2 and np.all(d[:, 2] == 0)):
        th = np.arctan2(d[:, 1], d[:, 0]) + gen.normal(0.0, sd, n)
        return pos, sign * np.stack([np.cos(th), np.sin(th)], axis=1)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    e1 = np.cross(d, gen.normal(size=(n, 3)))
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(d, e1)
    g = gen.normal(0.0, sd, (n, 2))
    ang = np.hypot(g[:, 0], g[:, 1])[:, None]
    tilt = (g[:, :1] * e1 + g[:, 1:] * e2) / np.maximum(ang, 1e-300)
    return pos, sign * (d * np.cos(ang) + tilt * np.sin(ang))
