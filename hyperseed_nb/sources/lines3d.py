"""Analytic 3-D fields with disclination lines whose geometry and type are known exactly.

Every field stores its true lines in ``attrs`` (``true_line_points`` flattened,
``true_line_offsets``, ``true_line_kind``); :func:`true_lines` returns them as
:class:`~hyperseed_nb.topology.DisclinationLines`, with the rotation vector of
each true point measured on a small circle of the analytic director around it
(not on the lattice).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import xarray as xr

from .._validation import check_nonnegative, check_positive
from ..errors import FieldError, ParameterError
from ..field.container import from_arrays, uniaxial_q
from ..topology.disclinations import DisclinationLines

Director = Callable[[np.ndarray], np.ndarray]  # (..., 3) points -> (..., 3) director


def _grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    n = int(n)
    if n < 8:
        raise ParameterError(f"n must be >= 8 grid points per side; got {n}.")
    x = np.linspace(0.0, 1.0, n)
    Z, Y, X = np.meshgrid(x, x, x, indexing="ij")
    return x, np.stack([X, Y, Z], axis=-1)


def _planar(angle: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=-1)


def _straight(centres, charges, kind: str) -> tuple[Director, Callable]:
    """Lines along z through ``centres`` (x, y); wedge profiles or a twist about x."""
    centres = np.asarray(centres, float).reshape(-1, 2)

    def director(p):
        phi = sum(
            q * np.arctan2(p[..., 1] - cy, p[..., 0] - cx) for (cx, cy), q in zip(centres, charges)
        )
        if kind == "twist":
            return np.stack([np.zeros_like(phi), np.cos(phi), np.sin(phi)], axis=-1)
        return _planar(phi)

    def distance(p):
        d = [np.hypot(p[..., 0] - cx, p[..., 1] - cy) for cx, cy in centres]
        return np.min(d, axis=0)

    return director, distance


def _loop(radius: float, tilt: float) -> tuple[Director, Callable, np.ndarray]:
    """A loop of ``radius`` about the centre, in a plane tilted by ``tilt`` degrees about y;
    the director turns about z by pi around it."""
    c = np.radians(tilt)
    e1 = np.array([np.cos(c), 0.0, -np.sin(c)])
    e2 = np.array([0.0, 1.0, 0.0])
    nu = np.array([np.sin(c), 0.0, np.cos(c)])

    def local(p):
        r = p - 0.5
        u, v, w = r @ e1, r @ e2, r @ nu
        return np.hypot(u, v) - radius, w

    def director(p):
        a, w = local(p)
        return _planar(0.5 * np.arctan2(w, a))

    def distance(p):
        a, w = local(p)
        return np.hypot(a, w)

    return director, distance, np.stack([e1, e2])


def _field(
    director: Director,
    distance: Callable,
    n: int,
    l_n: float,
    S0: float,
    noise: float,
    rng: Any,
    truth: list[np.ndarray],
    closed: list[bool],
    kind: list[str],
    name: str,
) -> xr.Dataset:
    l_n = check_positive(l_n, name="l_n")
    S0 = check_positive(S0, name="S0")
    noise = check_nonnegative(noise, name="noise")
    x, P = _grid(n)
    S = S0 * np.tanh(distance(P) / l_n)
    Q = uniaxial_q(director(P), S)
    if noise > 0:
        E = np.random.default_rng(rng).normal(scale=noise, size=Q.shape)
        E = 0.5 * (E + np.swapaxes(E, -1, -2))
        Q += E - np.trace(E, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3.0
    pts = np.concatenate(truth)
    attrs = {
        "true_line_points": pts.reshape(-1),
        "true_line_offsets": np.concatenate([[0], np.cumsum([len(t) for t in truth])]),
        "true_line_closed": np.asarray(closed, dtype=np.int8),
        "true_line_kind": ",".join(kind),
        "source": f"hyperseed_nb.datasets.{name}",
    }
    return from_arrays(Q, x=x, y=x, z=x, l_n=l_n, attrs=attrs)


def _z_line(cx: float, cy: float, m: int = 65) -> np.ndarray:
    z = np.linspace(0.0, 1.0, m)
    return np.stack([np.full(m, cx), np.full(m, cy), z], axis=-1)


def wedge_line(
    *,
    charge: float = 0.5,
    n: int = 48,
    l_n: float = 0.04,
    S0: float = 0.6,
    noise: float = 0.0,
    rng: Any = None,
) -> xr.Dataset:
    """A straight wedge line along z through (0.52, 0.49) in the unit cube.

    Parameters
    ----------
    charge : {0.5, -0.5}
        The profile: +1/2 (beta 0) or -1/2 (beta 180).
    n : int
        Nodes per side.
    l_n : float
        Core size: ``S = S0 tanh(r / l_n)`` with r the distance to the line.
    S0 : float
        Bulk order.
    noise : float
        Standard deviation of Gaussian noise on every independent Q component
        (absolute; 0.03 is 5 % of S0 = 0.6).
    rng : int or numpy.random.Generator, optional
        Randomness of the noise.
    """
    if charge not in (0.5, -0.5):
        raise ParameterError(f"charge must be 0.5 or -0.5; got {charge!r}.")
    centre = (0.52, 0.49)
    d, dist = _straight([centre], [charge], "wedge")
    return _field(
        d,
        dist,
        n,
        l_n,
        S0,
        noise,
        rng,
        [_z_line(*centre)],
        [False],
        ["open"],
        f"wedge_line(charge={charge})",
    )


def twist_line(
    *, n: int = 48, l_n: float = 0.04, S0: float = 0.6, noise: float = 0.0, rng: Any = None
) -> xr.Dataset:
    """A straight twist line along z through (0.52, 0.49): the director turns about x
    (beta 90). Options as in :func:`wedge_line`."""
    centre = (0.52, 0.49)
    d, dist = _straight([centre], [0.5], "twist")
    return _field(
        d, dist, n, l_n, S0, noise, rng, [_z_line(*centre)], [False], ["open"], "twist_line()"
    )


def wedge_pair(
    *,
    separation: float = 0.4,
    n: int = 48,
    l_n: float = 0.04,
    S0: float = 0.6,
    noise: float = 0.0,
    rng: Any = None,
) -> xr.Dataset:
    """A +1/2 and a -1/2 wedge line along z, ``separation`` apart about x = 0.5.
    Options as in :func:`wedge_line`."""
    separation = check_positive(separation, name="separation")
    if separation >= 0.9:
        raise ParameterError(f"separation must be < 0.9 (the unit cube); got {separation}.")
    cs = [(0.5 - separation / 2, 0.49), (0.5 + separation / 2, 0.49)]
    d, dist = _straight(cs, [0.5, -0.5], "wedge")
    return _field(
        d,
        dist,
        n,
        l_n,
        S0,
        noise,
        rng,
        [_z_line(*c) for c in cs],
        [False, False],
        ["open", "open"],
        f"wedge_pair(separation={separation})",
    )


def disclination_loop(
    *,
    radius: float = 0.25,
    tilt: float = 0.0,
    n: int = 48,
    l_n: float = 0.04,
    S0: float = 0.6,
    noise: float = 0.0,
    rng: Any = None,
) -> xr.Dataset:
    """A disclination loop about the cube's centre; the director turns about z by pi
    around it.

    With ``tilt=0`` the loop lies in the xy-plane: Omega = z is normal to the tangent
    everywhere, a pure twist loop (beta 90). Tilting its plane about y by ``tilt``
    degrees makes beta vary along it between 90 - tilt and 90 + tilt (wedge-twist).
    Other options as in :func:`wedge_line`.
    """
    radius = check_positive(radius, name="radius")
    if radius > 0.4:
        raise ParameterError(f"radius must be <= 0.4 (inside the unit cube); got {radius}.")
    tilt = float(tilt)
    if not 0.0 <= tilt <= 80.0:
        raise ParameterError(f"tilt must lie in [0, 80] degrees; got {tilt}.")
    d, dist, (e1, e2) = _loop(radius, tilt)
    s = np.linspace(0.0, 2 * np.pi, 128, endpoint=False)
    ring = 0.5 + radius * (np.cos(s)[:, None] * e1 + np.sin(s)[:, None] * e2)
    name = f"disclination_loop(radius={radius:g}, tilt={tilt:g})"
    return _field(d, dist, n, l_n, S0, noise, rng, [ring], [True], ["loop"], name)


def twist_loop(**options: Any) -> xr.Dataset:
    """A pure twist loop (beta 90) in the xy-plane: :func:`disclination_loop` with tilt 0."""
    return disclination_loop(tilt=0.0, **options)


def true_lines(ds: xr.Dataset) -> DisclinationLines:
    """The exact lines of an analytic 3-D dataset, with tangents, Omega and beta.

    Omega is measured on a small circle (radius 1e-4) of the analytic director
    around each true point, right-handed about the tangent.
    """
    a = ds.attrs
    if "true_line_points" not in a:
        raise FieldError(
            "This field has no true lines (attrs 'true_line_points'): only the analytic "
            "3-D datasets (hs.datasets.wedge_line, twist_line, wedge_pair, disclination_loop, "
            "twist_loop) carry them."
        )
    pts = np.asarray(a["true_line_points"], float).reshape(-1, 3)
    off = np.asarray(a["true_line_offsets"], int)
    closed = np.asarray(a["true_line_closed"], bool)
    kind = str(a["true_line_kind"]).split(",")
    director = _rebuild(str(a.get("source", "")))
    tangent = np.zeros_like(pts)
    for k in range(len(off) - 1):
        p = pts[off[k] : off[k + 1]]
        t = (np.roll(p, -1, 0) - np.roll(p, 1, 0)) if closed[k] else np.gradient(p, axis=0)
        tangent[off[k] : off[k + 1]] = t / np.linalg.norm(t, axis=1, keepdims=True)
    omega = _omega_on_circles(director, pts, tangent)
    beta = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", omega, tangent), -1, 1)))
    return DisclinationLines(pts, off, closed, kind, tangent, omega, beta)


def _rebuild(source: str) -> Director:
    """The analytic director of a dataset, from the call recorded in its ``source``."""
    call = source.removeprefix("hyperseed_nb.datasets.")
    name, _, args = call.partition("(")
    kw = {}
    for item in filter(None, args.rstrip(")").split(",")):
        k, _, v = item.partition("=")
        kw[k.strip()] = float(v)
    if name == "wedge_line":
        return _straight([(0.52, 0.49)], [kw["charge"]], "wedge")[0]
    if name == "twist_line":
        return _straight([(0.52, 0.49)], [0.5], "twist")[0]
    if name == "wedge_pair":
        s = kw["separation"]
        return _straight([(0.5 - s / 2, 0.49), (0.5 + s / 2, 0.49)], [0.5, -0.5], "wedge")[0]
    if name == "disclination_loop":
        return _loop(kw["radius"], kw["tilt"])[0]
    raise FieldError(f"Cannot rebuild the analytic director of {source!r}.")


def _omega_on_circles(director: Director, pts: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """The rotation vector of the director on a small right-handed circle about each point."""
    e1 = np.cross(tangent, [0.0, 0.0, 1.0])
    bad = np.linalg.norm(e1, axis=1) < 1e-6
    e1[bad] = np.cross(tangent[bad], [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(tangent, e1)
    r = 1e-4
    ang = np.linspace(0.0, 2 * np.pi, 73)
    ring = pts[:, None, :] + r * (
        np.cos(ang)[None, :, None] * e1[:, None, :] + np.sin(ang)[None, :, None] * e2[:, None, :]
    )
    n = director(ring)
    omega = np.zeros_like(pts)
    cur = n[:, 0]
    for k in range(1, ang.size):
        v = n[:, k] * np.where(np.einsum("ij,ij->i", cur, n[:, k]) < 0, -1.0, 1.0)[:, None]
        omega += np.cross(cur, v)
        cur = v
    return omega / np.linalg.norm(omega, axis=1, keepdims=True)


__all__ = [
    "disclination_loop",
    "true_lines",
    "twist_line",
    "twist_loop",
    "wedge_line",
    "wedge_pair",
]
