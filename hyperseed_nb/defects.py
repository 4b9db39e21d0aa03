"""Defect detection: cores of low linear anisotropy, charge from the director winding.

Method (no prior knowledge of the field):

1. ``c_l`` (Westin linear anisotropy of D = Q + I/3) is compared with its bulk
   value, the median over the domain. Cores are where ``c_l < threshold * bulk``:
   biaxial cores (c_p -> 1, the paper's criterion) and melted cores (S -> 0)
   both have a small c_l, so one test covers both.
2. The candidate cells are split into connected components (8-connectivity,
   wrapping across the edges of periodic domains).
3. Each component's charge is the winding of the in-plane director around a loop
   enclosing it: by the discrete Stokes theorem, the sum of the plaquette
   windings over the component dilated by ``loop_cells`` (plaquettes assigned to
   the nearest component, so close cores do not share a loop). Components with a
   zero winding (boundary layers, noise, a neutral pair not yet resolved) are
   not defects and are dropped.
4. The position is the centroid weighted by the depth ``threshold * bulk - c_l``
   (sub-cell accuracy), the core radius is the radius of a disk of the same area.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr
from scipy import ndimage

from ._validation import check_positive
from .eigen import eigh3, westin_from_eigenvalues
from .errors import FieldError, ParameterError
from .field import check_time_dims, domain_mask, grid_of, is_periodic


@dataclass(frozen=True)
class Defects:
    """Point defects of one snapshot. Plain arrays; ``k`` defects.

    Attributes
    ----------
    positions : ndarray (k, 2)
        (x, y) in the coordinates of the field.
    charges : ndarray (k,)
        Topological charges (+-1/2, +-1, ...).
    core_radius : ndarray (k,)
        Radius of the disk with the area of the core region.
    strength : ndarray (k,)
        Depth of the core, ``1 - min(c_l) / bulk c_l`` in [0, 1] (1: fully degenerate).
    c_p_max : ndarray (k,)
        Largest planar (biaxial) Westin metric in the core.
    time : float or None
        The snapshot time, if the field had one.
    """

    positions: np.ndarray
    charges: np.ndarray
    core_radius: np.ndarray = field(default=None)  # type: ignore[assignment]
    strength: np.ndarray = field(default=None)  # type: ignore[assignment]
    c_p_max: np.ndarray = field(default=None)  # type: ignore[assignment]
    time: float | None = None

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions, dtype=float).reshape(-1, 2)
        ch = np.asarray(self.charges, dtype=float).reshape(-1)
        if ch.shape[0] != pos.shape[0]:
            raise ParameterError(
                f"Defects need one charge per position; got {pos.shape[0]} positions and "
                f"{ch.shape[0]} charges."
            )
        k = pos.shape[0]
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "charges", ch)
        for name in ("core_radius", "strength", "c_p_max"):
            v = getattr(self, name)
            v = np.full(k, np.nan) if v is None else np.asarray(v, dtype=float).reshape(-1)
            object.__setattr__(self, name, v)

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    @property
    def total_charge(self) -> float:
        """Sum of the charges."""
        return float(self.charges.sum())

    def to_xarray(self) -> xr.Dataset:
        """A Dataset with dim ``defect``: x, y, charge, core_radius, strength, c_p_max."""
        ds = xr.Dataset(
            {
                "x": ("defect", self.positions[:, 0]),
                "y": ("defect", self.positions[:, 1]),
                "charge": ("defect", self.charges),
                "core_radius": ("defect", self.core_radius),
                "strength": ("defect", self.strength),
                "c_p_max": ("defect", self.c_p_max),
            },
            coords={"defect": np.arange(len(self))},
        )
        if self.time is not None:
            ds = ds.assign_coords(t=self.time)
        return ds

    def __repr__(self) -> str:
        q = ", ".join(f"{c:+g}" for c in self.charges[:8])
        more = ", ..." if len(self) > 8 else ""
        return f"Defects(k={len(self)}, charges=[{q}{more}], total={self.total_charge:+g})"


def _wrapped_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """b - a for director angles (mod pi), in [-pi/2, pi/2].

    A difference of exactly pi/2 (e.g. next to a defect sitting on a grid node) is
    given the sign of ``b - a`` so that ``d(a, b) = -d(b, a)`` always: then the
    windings of adjacent plaquettes add up to the winding of their outer loop.
    """
    r = (b - a + np.pi / 2) % np.pi - np.pi / 2
    tie = np.abs(r + np.pi / 2) < 1e-12
    return np.where(tie, np.where(b > a, np.pi / 2, -np.pi / 2), r)


def plaquette_winding(theta: np.ndarray, *, periodic: bool) -> np.ndarray:
    """Winding (in units of 2 pi) of the director angle around each grid plaquette.

    Returns an array of the shape of ``theta`` (periodic) or one smaller per axis;
    entries are multiples of 1/2.
    """
    if periodic:
        t00 = theta
        t10 = np.roll(theta, -1, axis=1)
        t01 = np.roll(theta, -1, axis=0)
        t11 = np.roll(t10, -1, axis=0)
    else:
        t00, t10, t11, t01 = theta[:-1, :-1], theta[:-1, 1:], theta[1:, 1:], theta[1:, :-1]
    w = _wrapped_diff(t00, t10) + _wrapped_diff(t10, t11)
    w += _wrapped_diff(t11, t01) + _wrapped_diff(t01, t00)
    return np.round(w / np.pi) / 2.0


def _label_periodic(cand: np.ndarray, periodic: bool) -> tuple[np.ndarray, int]:
    structure = np.ones((3, 3), dtype=bool)
    labels, n = ndimage.label(cand, structure=structure)
    if not periodic or n == 0:
        return labels, n
    parent = np.arange(n + 1)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def union(a, b):
        for u, v in zip(a.ravel(), b.ravel()):
            if u and v:
                ru, rv = find(u), find(v)
                if ru != rv:
                    parent[max(ru, rv)] = min(ru, rv)

    # 8-connectivity across the wrap: neighbours at offsets -1, 0, +1 along the edge
    for s in (-1, 0, 1):
        union(labels[0, :], np.roll(labels[-1, :], s))
        union(labels[:, 0], np.roll(labels[:, -1], s))
    roots = np.array([find(i) for i in range(n + 1)])
    uniq, new = np.unique(roots, return_inverse=True)
    labels = new[labels]
    return labels, int(uniq.size - 1)


def _assign_nearest(labels: np.ndarray, radii: tuple[float, ...], periodic: bool):
    """Grow labels by up to each of ``radii`` cells, each cell to its nearest component."""
    pad = int(np.ceil(max(radii))) + 1 if periodic else 0
    lab = np.pad(labels, pad, mode="wrap") if pad else labels
    dist, (iy, ix) = ndimage.distance_transform_edt(lab == 0, return_indices=True)
    nearest = lab[iy, ix]
    out = []
    for radius in radii:
        grown = np.where(dist <= radius, nearest, 0)
        out.append(grown[pad:-pad, pad:-pad] if pad else grown)
    return out


def _director_angle(Q: np.ndarray) -> np.ndarray:
    """In-plane director angle from the 2x2 block of Q (mod pi)."""
    return 0.5 * np.arctan2(2.0 * Q[..., 0, 1], Q[..., 0, 0] - Q[..., 1, 1])


def find_defects(
    Q: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    *,
    mask: np.ndarray | None = None,
    periodic: bool = False,
    threshold: float = 0.5,
    loop_cells: float = 2.5,
    min_strength: float = 0.0,
    c_l: np.ndarray | None = None,
    c_p: np.ndarray | None = None,
    time: float | None = None,
) -> Defects:
    """Detect defects in one snapshot given as arrays; see the module docstring.

    Parameters
    ----------
    Q : ndarray (ny, nx, 3, 3)
        The alignment tensor.
    x, y : ndarray
        Uniform coordinates.
    mask : ndarray of bool (ny, nx), optional
        True inside the domain.
    periodic : bool
        Wrap connectivity and winding loops across the edges.
    threshold : float
        A cell is in a core where ``c_l < threshold * median(c_l)``; in (0, 1).
    loop_cells : float
        Distance (in cells) of the winding loop from the core region.
    min_strength : float
        Drop cores shallower than this depth (``1 - min(c_l)/bulk``).
    c_l, c_p : ndarray (ny, nx), optional
        Precomputed Westin metrics (computed from Q when omitted).
    time : float, optional
        Stored in the result.
    """
    if not 0.0 < threshold < 1.0:
        raise ParameterError(f"threshold must lie in (0, 1); got {threshold}.")
    loop_cells = check_positive(loop_cells, name="loop_cells")
    ny, nx = Q.shape[:2]
    inside = np.ones((ny, nx), bool) if mask is None else np.asarray(mask, bool)
    if c_l is None or c_p is None:
        finite = np.isfinite(Q).all(axis=(-1, -2))
        lam, _ = eigh3(np.where(finite[..., None, None], Q, 0.0))
        w = westin_from_eigenvalues(lam + 1.0 / 3.0)
        c_l, c_p = w[..., 0], w[..., 1]
    bulk = float(np.median(c_l[inside]))
    empty = Defects(np.zeros((0, 2)), np.zeros(0), time=time)
    if not bulk > 1e-6:
        return empty  # an isotropic field has no orientational defects
    level = threshold * bulk
    cand = (c_l < level) & inside
    labels, n = _label_periodic(cand, periodic)

    theta = _director_angle(np.where(inside[..., None, None], Q, 0.0))
    wind = plaquette_winding(theta, periodic=periodic)
    if not periodic:  # plaquette (i, j) -> its lower-left cell; only fully-inside plaquettes
        full = inside[:-1, :-1] & inside[:-1, 1:] & inside[1:, 1:] & inside[1:, :-1]
        wind = np.pad(np.where(full, wind, 0.0), ((0, 1), (0, 1)))
    # the winding loop of a core: its region grown by loop_cells (+ the half-cell offset of
    # plaquette centres), each cell going to the nearest core so close cores do not share
    grown, near = _assign_nearest(labels, (loop_cells + 0.75, 1.5), periodic)
    grown = np.where(inside, grown, 0)
    idx = np.arange(1, n + 1) if n else np.zeros(0, int)
    comp_charge = np.asarray(ndimage.sum(wind, grown, idx)) if n else np.zeros(0)
    depth = np.clip(level - c_l, 0.0, None)

    # windings: adjacent non-zero plaquettes form a cluster (noise inside a core makes
    # adjacent +-1/2 pairs that cancel); clusters with a net winding are defects
    plab, npl = _label_periodic(wind != 0, periodic)
    pidx = np.arange(1, npl + 1)
    pcharge = np.asarray(ndimage.sum(wind, plab, pidx)) if npl else np.zeros(0)
    dx = (x[-1] - x[0]) / (nx - 1)
    dy = (y[-1] - y[0]) / (ny - 1)
    X, Y = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float))

    out_pos, out_q, out_r, out_s, out_cp = [], [], [], [], []

    def centroid(px, py, w):
        if w.sum() <= 0:
            w = np.ones_like(px)
        if periodic:  # unwrap around the heaviest cell
            j = int(np.argmax(w))
            px = px[j] + (px - px[j] + nx / 2) % nx - nx / 2
            py = py[j] + (py - py[j] + ny / 2) % ny - ny / 2
        cx = float(np.sum(w * px) / np.sum(w))
        cy = float(np.sum(w * py) / np.sum(w))
        if periodic:
            cx, cy = cx % nx, cy % ny
        return cx, cy

    # bounding boxes, so that each component is handled on its own small window
    box_p = ndimage.find_objects(plab)
    box_n = ndimage.find_objects(near)
    clusters_of: dict[int, list[int]] = {}
    for c in range(1, npl + 1):
        if abs(pcharge[c - 1]) < 0.25:
            continue
        sl = box_p[c - 1]
        owners = grown[sl][plab[sl] == c]
        owners = owners[owners > 0]
        comp = int(np.bincount(owners).argmax()) if owners.size else 0
        clusters_of.setdefault(comp, []).append(c)

    for comp, clist in clusters_of.items():
        if comp == 0:  # a winding outside every core (e.g. a director-only field)
            for c in clist:
                sl = box_p[c - 1]
                sel = plab[sl] == c
                cx, cy = centroid(X[sl][sel] + 0.5, Y[sl][sel] + 0.5, np.ones(int(sel.sum())))
                i, j = int(round(cy)) % ny, int(round(cx)) % nx
                out_pos.append((x[0] + cx * dx, y[0] + cy * dy))
                out_q.append(pcharge[c - 1])
                out_r.append(0.0)
                out_s.append(float(np.clip(1.0 - c_l[i, j] / bulk, 0.0, 1.0)))
                out_cp.append(float(c_p[i, j]))
            continue
        sl = box_n[comp - 1]
        region = labels[sl] == comp
        cells = near[sl] == comp
        Xs, Ys, depth_s, cl_s, cp_s = X[sl], Y[sl], depth[sl], c_l[sl], c_p[sl]
        if len(clist) == 1:
            parts = [cells]
            charges = [float(comp_charge[comp - 1])]
        else:  # several defects in one merged core: split it among the clusters
            cpos = []
            for c in clist:
                slc = box_p[c - 1]
                sel = plab[slc] == c
                cpos.append(centroid(X[slc][sel] + 0.5, Y[slc][sel] + 0.5, np.ones(int(sel.sum()))))
            cpos = np.array(cpos)
            px_, py_ = Xs[cells], Ys[cells]  # global cell indices, in the order of nonzero
            ddx = px_[:, None] - cpos[None, :, 0]
            ddy = py_[:, None] - cpos[None, :, 1]
            if periodic:
                ddx = (ddx + nx / 2) % nx - nx / 2
                ddy = (ddy + ny / 2) % ny - ny / 2
            owner = np.argmin(ddx**2 + ddy**2, axis=1)
            parts = []
            ci, cj = np.nonzero(cells)
            for m in range(len(clist)):
                part = np.zeros_like(cells)
                part[ci[owner == m], cj[owner == m]] = True
                parts.append(part)
            charges = [float(pcharge[c - 1]) for c in clist]
        for part, qk in zip(parts, charges):
            if abs(qk) < 0.25:
                continue
            cx, cy = centroid(Xs[part], Ys[part], depth_s[part])
            core = part & region
            out_pos.append((x[0] + cx * dx, y[0] + cy * dy))
            out_q.append(qk)
            out_r.append(float(np.sqrt(core.sum() * dx * dy / np.pi)))
            sub = core if core.any() else part
            out_s.append(float(np.clip(1.0 - cl_s[sub].min() / bulk, 0.0, 1.0)))
            out_cp.append(float(cp_s[sub].max()))

    if not out_pos:
        return empty
    pos = np.asarray(out_pos)
    order = np.lexsort((pos[:, 0], pos[:, 1]))
    strength = np.asarray(out_s)[order]
    keep = strength >= min_strength
    return Defects(
        pos[order][keep],
        np.asarray(out_q)[order][keep],
        core_radius=np.asarray(out_r)[order][keep],
        strength=strength[keep],
        c_p_max=np.asarray(out_cp)[order][keep],
        time=time,
    )


def defects(ds: xr.Dataset, **options: Any) -> Defects | list[Defects]:
    """Detect the defects of a validated field; one :class:`Defects` per time step.

    Parameters
    ----------
    ds : xarray.Dataset
        A field; with a ``t`` dim the result is a list (one per snapshot).
    **options
        ``threshold``, ``loop_cells``, ``min_strength``, ``periodic`` (default:
        ``ds.attrs["periodic"]``), see :func:`find_defects`.
    """
    Q = ds["Q"]
    lead = Q.dims[:-4]
    g = grid_of(ds)
    mask = domain_mask(ds) if "mask" in ds.variables else None
    options.setdefault("periodic", is_periodic(ds))
    if options["periodic"] and mask is not None:
        raise FieldError("A periodic field cannot have a mask; drop one of the two.")
    if not lead:
        t = float(ds["t"]) if "t" in ds.coords and ds["t"].ndim == 0 else None
        return find_defects(np.asarray(Q.values), g.x, g.y, mask=mask, time=t, **options)
    check_time_dims(Q, "defects()")
    return [
        find_defects(
            np.asarray(Q.values[k]), g.x, g.y, mask=mask, time=float(ds["t"].values[k]), **options
        )
        for k in range(Q.shape[0])
    ]
