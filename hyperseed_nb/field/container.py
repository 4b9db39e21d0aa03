"""The field container: building validated Q-tensor Datasets from numpy arrays."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from .._validation import check_positive
from ..errors import FieldError
from .validation import DEFAULT_TOL, SPATIAL_DIMS, TENSOR_DIMS, validate_field


def _coord(values: Any, name: str, n: int) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size != n:
        raise FieldError(
            f"Coordinate {name!r} must be 1-D with {n} values to match Q; got shape "
            f"{arr.shape}. Pass {name}=np.linspace({name}min, {name}max, {n})."
        )
    return arr.copy()


def _variable(dims: tuple[str, ...], data: np.ndarray) -> xr.Variable:
    """A Variable of a numpy array, made without xarray's duck-array checks: those
    import dask.array (about 0.2 s and 30 MB in a fresh process) to learn that a numpy
    array is not a dask one."""
    return xr.Variable(dims, data, fastpath=True)


def _index(name: str, values: np.ndarray) -> xr.IndexVariable:
    """A dimension coordinate, given to xarray as the pandas index it builds from it
    (from a numpy array it first asks dask whether the array is a dask collection,
    which imports dask: most of reading a built-in dataset in a fresh process)."""
    import pandas as pd  # (imported by xarray already)

    return xr.IndexVariable((name,), pd.Index(values))


def from_arrays(
    Q: Any,
    *,
    x: Any,
    y: Any,
    z: Any = None,
    t: Any = None,
    mask: Any = None,
    l_n: float | None = None,
    attrs: dict | None = None,
    project: bool = False,
    tol: float = DEFAULT_TOL,
) -> xr.Dataset:
    """Build a validated field Dataset from a numpy Q array.

    Parameters
    ----------
    Q : array_like
        Alignment tensor, shape ``(ny, nx, 3, 3)`` or ``(nt, ny, nx, 3, 3)``; with ``z``,
        ``(nz, ny, nx, 3, 3)`` or ``(nt, nz, ny, nx, 3, 3)``.
    x, y : array_like
        1-D uniform, increasing coordinates of lengths ``nx`` and ``ny``.
    z : array_like, optional
        The z coordinates of a 3-D field (length ``nz``). With ``nz = 1`` the field is
        the 2-D field of that plane.
    t : array_like, optional
        Times, required when Q has a leading time axis.
    mask : array_like of bool, optional
        ``(ny, nx)`` or, in 3-D, ``(nz, ny, nx)``; True inside the domain.
    l_n : float, optional
        Nematic correlation length, stored as the ``l_n`` attribute.
    attrs : dict, optional
        Extra attributes.
    project : bool
        Project Q onto symmetric-traceless tensors (with a warning) instead of
        raising when it is not.
    tol : float
        Tolerance for the symmetry/trace checks, relative to ``max |Q|``.

    Returns
    -------
    xarray.Dataset
        The field; the input arrays are copied, never modified.
    """
    Q = np.array(Q, dtype=float, copy=True)
    m = None if mask is None else np.array(mask, copy=True)
    ds = assemble(Q, x=x, y=y, z=z, t=t, mask=m, l_n=l_n, attrs=attrs)
    return validate_field(ds, project=project, tol=tol)


def assemble(
    Q: np.ndarray,
    *,
    x: Any,
    y: Any,
    z: Any = None,
    t: Any = None,
    mask: Any = None,
    l_n: float | None = None,
    attrs: dict | None = None,
) -> xr.Dataset:
    """The field Dataset of :func:`from_arrays`, holding ``Q`` and ``mask`` themselves
    (no copy) and with the shapes checked but not the values: for arrays the caller
    owns and knows valid (the package's own dataset cache, written from validated
    fields)."""
    Q = np.asarray(Q, dtype=float)
    grid: tuple[str, ...] = ("z",) + SPATIAL_DIMS if z is not None else SPATIAL_DIMS
    ng = len(grid)
    shape = (
        "(nz, ny, nx, 3, 3) or (nt, nz, ny, nx, 3, 3)"
        if z is not None
        else ("(ny, nx, 3, 3) or (nt, ny, nx, 3, 3)")
    )
    if Q.ndim not in (ng + 2, ng + 3) or Q.shape[-2:] != (3, 3):
        hint = (
            " A 3-D Q needs z=..." if z is None and Q.ndim == 5 and t is None else ""
        ) + " For the five independent components use hs.from_components(...)."
        raise FieldError(f"Q must have shape {shape}; got {Q.shape}.{hint}")
    coords: dict[str, Any] = {}
    for name, n in zip(grid, Q.shape[-2 - ng : -2]):
        coords[name] = _coord({"x": x, "y": y, "z": z}[name], name, n)
    dims: tuple[str, ...] = grid + TENSOR_DIMS
    if Q.ndim == ng + 3:
        if t is None:
            raise FieldError(
                f"Q has a leading time axis of length {Q.shape[0]} but no t was given; "
                "pass t=np.arange(nt) or the snapshot times."
            )
        coords["t"] = _coord(t, "t", Q.shape[0])
        dims = ("t",) + dims
    elif t is not None:
        raise FieldError(
            f"t was given but Q has no time axis (shape {Q.shape}); expected "
            f"{shape.split(' or ')[1]}, or drop t."
        )
    ds = xr.Dataset({"Q": _variable(dims, Q)}, coords={k: _index(k, v) for k, v in coords.items()})
    if mask is not None:
        m = np.asarray(mask)
        if m.shape != Q.shape[-2 - ng : -2]:
            raise FieldError(
                f"mask must have the grid's shape {Q.shape[-2 - ng : -2]} ({', '.join(grid)}); "
                f"got {m.shape}."
            )
        ds["mask"] = _variable(grid, m)
    if attrs:
        ds.attrs.update(attrs)
    if l_n is not None:
        ds.attrs["l_n"] = check_positive(l_n, name="l_n")
    return ds


def uniaxial_q(n: np.ndarray, S: Any) -> np.ndarray:
    """Q = S (n n - I/3) for unit vectors ``n`` (..., 3) and order ``S`` (...)."""
    S = np.asarray(S, dtype=float)
    return S[..., None, None] * (n[..., :, None] * n[..., None, :] - np.eye(3) / 3.0)


def _as_unit_vectors(v: Any, name: str) -> np.ndarray:
    v = np.array(v, dtype=float, copy=True)
    if v.shape[-1] == 2:
        v = np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)
    if v.shape[-1] != 3 or v.ndim < 3:
        raise FieldError(
            f"{name} must have shape (ny, nx, 2|3) or (nt, ny, nx, 2|3); got {v.shape}."
        )
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    bad = ~(norm[..., 0] > 0)
    if np.any(bad & np.isfinite(norm[..., 0])):
        raise FieldError(
            f"{name} has {int(np.sum(bad))} zero-length vectors; a director must be nonzero "
            "everywhere (set S = 0 there to describe isotropic points)."
        )
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / norm


def from_director(
    n: Any,
    S: Any = 1.0,
    *,
    x: Any,
    y: Any,
    z: Any = None,
    P: Any = None,
    m: Any = None,
    t: Any = None,
    mask: Any = None,
    l_n: float | None = None,
    attrs: dict | None = None,
) -> xr.Dataset:
    """Build a field from a director (and optionally a biaxial part).

    ``Q = S (n n - I/3) + P (m m - l l)`` with ``l = n x m``; with ``P=None``
    the field is uniaxial.

    Parameters
    ----------
    n : array_like
        Director, ``(ny, nx, 2|3)`` or ``(nt, ny, nx, 2|3)`` (2 components mean
        an in-plane director), with a ``nz`` axis before ``ny`` in 3-D; normalised here.
    S : float or array_like
        Scalar order parameter, broadcast to the grid.
    x, y, z
        As in :func:`from_arrays`.
    P : float or array_like, optional
        Biaxial order parameter.
    m : array_like, optional
        Secondary director (needed with ``P``); its component along ``n`` is removed.
    t, mask, l_n, attrs
        As in :func:`from_arrays`.
    """
    nn = _as_unit_vectors(n, "n")
    S = np.broadcast_to(np.asarray(S, dtype=float), nn.shape[:-1])
    Q = uniaxial_q(nn, S)
    if P is not None:
        if m is None:
            raise FieldError(
                "P (biaxial order) was given without m; pass the secondary director m."
            )
        mm = _as_unit_vectors(m, "m")
        mm = mm - np.sum(mm * nn, axis=-1, keepdims=True) * nn
        norm = np.linalg.norm(mm, axis=-1, keepdims=True)
        if np.any(norm < 1e-12):
            raise FieldError(
                "m is parallel to n somewhere; m must have a component orthogonal to n."
            )
        mm = mm / norm
        ll = np.cross(nn, mm)
        P = np.broadcast_to(np.asarray(P, dtype=float), nn.shape[:-1])[..., None, None]
        Q = Q + P * (mm[..., :, None] * mm[..., None, :] - ll[..., :, None] * ll[..., None, :])
    return from_arrays(Q, x=x, y=y, z=z, t=t, mask=mask, l_n=l_n, attrs=attrs)


def from_components(
    Qxx: Any,
    Qxy: Any,
    Qxz: Any,
    Qyy: Any,
    Qyz: Any,
    *,
    x: Any,
    y: Any,
    z: Any = None,
    t: Any = None,
    mask: Any = None,
    l_n: float | None = None,
    attrs: dict | None = None,
) -> xr.Dataset:
    """Build a field from the five independent components (Qzz = -Qxx - Qyy).

    Each component is an array of shape ``(ny, nx)`` or ``(nt, ny, nx)``; with ``z``,
    ``(nz, ny, nx)`` or ``(nt, nz, ny, nx)``.
    """
    comps = [np.asarray(c, dtype=float) for c in (Qxx, Qxy, Qxz, Qyy, Qyz)]
    shapes = {c.shape for c in comps}
    if len(shapes) != 1:
        raise FieldError(
            "The five components must have the same shape; got "
            + ", ".join(f"{k}{c.shape}" for k, c in zip(("Qxx", "Qxy", "Qxz", "Qyy", "Qyz"), comps))
            + "."
        )
    xx, xy, xz, yy, yz = comps
    zz = -xx - yy
    Q = np.stack(
        [np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2
    )
    return from_arrays(Q, x=x, y=y, z=z, t=t, mask=mask, l_n=l_n, attrs=attrs)
