"""LC-PolScope images -> Q: the slow-axis azimuth is the director, the retardance the order.

An LC-PolScope (or any quantitative polarisation microscope) measures, per pixel, the
azimuth of the slow axis and the retardance (the optical path difference between the
two polarisations, in nm). For a nematic film with the director in the image plane the
slow axis is the director (positive birefringence) and the retardance is proportional to
the order (and the film's thickness):

    n = (cos a, sin a, 0),   S = retardance / reference,   Q = S (n n - I/3)

with the reference retardance the median over the domain (so the bulk has S ~ 1; only
ratios matter to the defect detector) or a given ``retardance_max`` (S = 1 there: the
retardance of perfect order, ``dn x thickness``, for an absolute scale). A director
tilted out of the plane lowers the retardance too, which reads as lower order.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from .._validation import check_choice, check_positive
from ..errors import FieldError
from ..field.container import from_director
from .image import _grid, _smooth, _weights, read_image

UNITS = ("nm", "waves", "rad")
DEFAULT_WAVELENGTH = 546.0  # nm, the green mercury line of the LC-PolScope
_TOL = 1e-6


def _azimuth_radians(az: np.ndarray, ok: np.ndarray, degrees: bool) -> np.ndarray:
    """The azimuth in radians, after checking its range against ``degrees``."""
    vals = az[ok]
    lo, hi = float(vals.min()), float(vals.max())
    if degrees:
        if lo < -180 - _TOL or hi > 360 + _TOL:
            raise FieldError(
                f"azimuth (degrees=True) must lie in [0, 180) degrees; got values in "
                f"[{lo:.4g}, {hi:.4g}]. Check the image's scaling (some software stores "
                "azimuth x 100 or as 0-65535)."
            )
        if hi - lo > 1e-9 and max(abs(lo), abs(hi)) <= np.pi + _TOL:
            raise FieldError(
                f"azimuth (degrees=True) lies within [{lo:.4g}, {hi:.4g}], inside [0, pi]: it "
                "looks like radians. Pass degrees=False (or, for degrees of a nearly uniform "
                "field, convert with np.deg2rad(azimuth) and pass degrees=False)."
            )
        return np.deg2rad(az)
    if lo < -np.pi - _TOL or hi > np.pi + _TOL:
        raise FieldError(
            f"azimuth must be in radians, [0, pi); got values in [{lo:.4g}, {hi:.4g}], beyond "
            "pi: they look like degrees. Pass degrees=True (or np.deg2rad(azimuth))."
        )
    return az


def _retardance_nm(ret: np.ndarray, ok: np.ndarray, unit: str | None, wavelength: float):
    """The retardance in nm (and the unit it was read in), after the unit checks."""
    vals = ret[ok]
    if float(vals.min()) < 0:
        raise FieldError(
            f"retardance must be >= 0 (a magnitude); got values down to {vals.min():.4g} "
            f"({int(np.sum(vals < 0))} pixels). A background correction can leave small "
            "negative values: clip them (np.clip(retardance, 0, None))."
        )
    if unit is None:
        if float(vals.max()) < 1.0:
            raise FieldError(
                f"retardance is in nm by default, but every value is below 1 (max "
                f"{vals.max():.3g}): it looks like radians or waves. Convert (nm = rad x "
                f"wavelength / (2 pi), nm = waves x wavelength), or pass unit='rad' or "
                f"unit='waves' (with wavelength=, default {DEFAULT_WAVELENGTH:g} nm), or "
                "unit='nm' if it really is nm (a weakly birefringent sample)."
            )
        unit = "nm"
    check_choice(unit, UNITS, name="unit")
    scale = {"nm": 1.0, "waves": wavelength, "rad": wavelength / (2.0 * np.pi)}[unit]
    return ret * scale, unit


def from_polscope(
    azimuth: Any,
    retardance: Any,
    *,
    x: Any = None,
    y: Any = None,
    t: Any = None,
    mask: Any = None,
    l_n: float | None = None,
    degrees: bool = False,
    unit: str | None = None,
    wavelength: float = DEFAULT_WAVELENGTH,
    retardance_max: float | None = None,
    sigma: float | None = None,
    nan: str = "raise",
) -> xr.Dataset:
    """An in-plane Q field from LC-PolScope azimuth and retardance images.

    ``n = (cos a, sin a, 0)`` (a the slow-axis azimuth, from x towards y), ``S =
    retardance / reference``, ``Q = S (n n - I/3)``; see the module docstring.

    Parameters
    ----------
    azimuth : array_like or path
        Slow-axis azimuth, ``(y, x)`` or ``(t, y, x)`` (or a TIFF / image file, or a list
        of them: a time series), in radians in [0, pi) (any range within [-pi, pi] is
        taken mod pi), or degrees with ``degrees=True``.
    retardance : array_like or path
        Retardance of the same shape, in nm (``unit`` for others); >= 0.
    x, y : array_like, optional
        Uniform increasing coordinates of the columns and rows (default pixel indices).
    t : array_like, optional
        Snapshot times of a stack (default 0, 1, ...).
    mask : array_like of bool, optional
        ``(y, x)``, True inside the domain (S = 0 outside).
    l_n : float, optional
        The defect-core size in the units of x, stored as the field's ``l_n`` attribute.
    degrees : bool
        The azimuth is in degrees, [0, 180).
    unit : {"nm", "waves", "rad"}, optional
        The retardance's unit. By default nm, and a retardance below 1 everywhere is
        refused as probably radians or waves; pass ``unit="nm"`` to accept it.
    wavelength : float
        The illumination wavelength in nm, to convert waves or radians to nm.
    retardance_max : float, optional
        The reference retardance (in nm) of S = 1; default the median retardance in the
        domain (over all frames), which gives the bulk S ~ 1.
    sigma : float, optional
        Smooth the Q components by a Gaussian of ``sigma`` (units of x; a normalised
        convolution over the mask) before building the field; default no smoothing.
    nan : {"raise", "mask"}
        NaN pixels (in either image) are refused, or treated as outside the mask.

    Returns
    -------
    xarray.Dataset
        The field, with attrs ``l_n`` (if given), ``retardance_reference`` (nm),
        ``reference`` ("median" or "retardance_max"), ``retardance_unit``, ``wavelength``,
        ``sigma`` (0: no smoothing), ``method`` and ``source``.

    Raises
    ------
    FieldError
        Shapes that differ, NaN (with ``nan="raise"``), an azimuth out of its range
        (degrees given as radians, or the reverse), a retardance that looks like radians
        or waves, negative retardance, a retardance of zero everywhere.
    """
    wavelength = check_positive(wavelength, name="wavelength")
    az, src_a = read_image(azimuth)
    ret, src_r = read_image(retardance)
    if az.shape != ret.shape:
        raise FieldError(
            f"azimuth and retardance must have the same shape; got {az.shape} and {ret.shape}."
        )
    ny, nx = az.shape[-2:]
    xs, dx = _grid("x", x, nx)
    ys, dy = _grid("y", y, ny)
    both = np.where(np.isfinite(az), ret, np.nan)
    weights, m = _weights(both, mask, nan, "azimuth and retardance images")
    az = _azimuth_radians(az, weights, bool(degrees))
    ret, unit = _retardance_nm(ret, weights, unit, wavelength)
    if retardance_max is None:
        reference, how = float(np.median(ret[weights])), "median"
    else:
        reference, how = check_positive(retardance_max, name="retardance_max"), "retardance_max"
    if not reference > 0:
        raise FieldError(
            "The median retardance in the domain is 0: there is no order to scale by. Pass "
            "retardance_max= (the retardance of S = 1, in nm)."
        )
    S = np.where(weights, ret / reference, 0.0)
    az = np.where(weights, az, 0.0)
    if sigma is not None:
        s = check_positive(sigma, name="sigma")
        a, b = S * np.cos(2 * az), S * np.sin(2 * az)
        frames_a = a if a.ndim == 3 else a[None]
        frames_b = b if b.ndim == 3 else b[None]
        ws = weights if weights.ndim == 3 else weights[None]
        px = (s / dy, s / dx)
        a = np.stack([_smooth(fa, w, px) for fa, w in zip(frames_a, ws)]).reshape(S.shape)
        b = np.stack([_smooth(fb, w, px) for fb, w in zip(frames_b, ws)]).reshape(S.shape)
        S = np.where(weights, np.hypot(a, b), 0.0)
        az = 0.5 * np.arctan2(b, a)
    n = np.stack([np.cos(az), np.sin(az)], axis=-1)
    if az.ndim == 2 and t is not None:
        raise FieldError("t was given but the images are single (y, x) frames; drop t.")
    times = (np.arange(az.shape[0], dtype=float) if t is None else t) if az.ndim == 3 else None
    attrs = {
        "retardance_reference": float(reference),
        "reference": how,
        "retardance_unit": unit,
        "wavelength": float(wavelength),
        "sigma": float(sigma) if sigma is not None else 0.0,
        "method": "LC-PolScope: n = slow axis, S = retardance / retardance_reference",
        "source": f"hyperseed_nb.from_polscope(azimuth: {src_a}, retardance: {src_r})",
    }
    return from_director(n, S, x=xs, y=ys, t=times, mask=m, l_n=l_n, attrs=attrs)
