"""Microscope images -> Q: a texture's local orientation and its coherence.

A fluorescence or bright-field image of an oriented texture (microtubule or actin
bundles, elongated cells of a monolayer, the stripes of a liquid-crystal film) holds the
director in the orientation of its stripes. :func:`from_image` measures it with the
structure tensor ``J = G_rho * (grad I grad I^T)`` of the image ``I`` pre-smoothed at
``sigma`` (``skimage.feature.structure_tensor`` for the Sobel gradient products,
``scipy.ndimage`` for the Gaussians):

* the director is the eigenvector of J's **smaller** eigenvalue: along the stripes,
  perpendicular to the intensity gradient (``director="along"``, filaments and fibres);
  ``director="across"`` takes the larger one, along the gradient (normal to the stripes:
  the layer normal of a smectic, the helical axis of a cholesteric fingerprint);
* the order is the coherence ``c = (l1 - l2) / (l1 + l2)`` of J's eigenvalues
  ``l1 >= l2`` (1: parallel stripes, 0: no preferred orientation), ``S = s_max * c``;
  ``Q = S (n n - I/3)`` with the in-plane director n.

Both Gaussians are normalised convolutions over the mask (``G * (f w) / G * w``, with
the gradient products weighted by the mask eroded by the Sobel stencil), so the image
outside the mask, or beyond the image's edge, never bends the director inside.

Bright or dark stripes give the same result (J is quadratic in the gradient).

Scales (reported in ``attrs``: ``sigma``, ``rho``, ``l_n``, ``scale_method``):

* ``sigma``, the derivative scale: given, or half the filament width ``w`` measured from
  the image (at least 0.75 pixel): small enough to keep neighbouring filaments apart,
  the noise being averaged out at ``rho``;
* ``rho``, the integration scale: given, or ``l_n`` when l_n is given (the cores of the
  result are then about l_n wide), or else the texture's straight length ``ell`` (at
  least ``2 sigma``), and ``l_n = rho``;
* ``w`` and ``ell`` come from the intensity autocorrelation across and along the local
  director (:func:`texture_scales`): the lags where it falls to one half.

The Sobel stencil is not quite isotropic: the angle of fine stripes is biased by up to
0.5 degree at a period of 10 pixels, 1.4 degrees at 6 pixels (none along the axes and
diagonals).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .._validation import check_choice, check_positive, require
from ..errors import FieldError, FieldTypeError, ParameterError
from ..field.container import from_director

DIRECTORS = ("along", "across")
NAN_POLICIES = ("raise", "mask")
MIN_SIGMA_PX = 0.75  # the derivative scale never goes below 3/4 pixel
SAMPLES = 40_000  # pixels sampled for the texture's autocorrelations


def _colour_hint(shape: tuple[int, ...]) -> str:
    return (
        f"The image has shape {shape}: a colour (RGB/RGBA) image, but a grey image is "
        "expected. Convert it (skimage.color.rgb2gray(image)) or pass channel=0, 1 or 2 "
        "(e.g. the fluorescence channel), or channel='grey' for the luminance."
    )


def _grey(arr: np.ndarray, channel: int | str | None) -> np.ndarray:
    """A grey image (or stack) from ``arr``; colour only with an explicit ``channel``."""
    colour = arr.ndim in (3, 4) and arr.shape[-1] in (3, 4)
    if not colour:
        if channel is not None:
            raise ParameterError(
                f"channel={channel!r} was given but the image of shape {arr.shape} has no "
                "colour axis (a last axis of size 3 or 4); drop channel=."
            )
        return arr
    if channel is None:
        raise FieldError(_colour_hint(arr.shape))
    if isinstance(channel, str):
        check_choice(channel, ("grey", "gray"), name="channel")
        color = require("skimage.color", extra="image", purpose="channel='grey'")
        return color.rgb2gray(arr[..., :3].astype(float))
    c = int(channel)
    if not 0 <= c < arr.shape[-1]:
        raise ParameterError(
            f"channel must be one of 0..{arr.shape[-1] - 1} for an image of shape "
            f"{arr.shape}; got {channel!r}."
        )
    return arr[..., c]


def _read_file(path: Path) -> np.ndarray:
    if not path.exists():
        raise FieldError(f"No image file at {str(path)!r}.")
    if path.suffix.lower() in (".tif", ".tiff"):
        tifffile = require("tifffile", extra="image", purpose="Reading TIFF images")
        return np.asarray(tifffile.imread(path))
    iio = require("imageio.v3", extra="image", purpose="Reading image files")
    return np.asarray(iio.imread(path))


def read_image(image: Any, *, channel: int | str | None = None) -> tuple[np.ndarray, str]:
    """The grey pixels of ``image`` as floats, ``(y, x)`` or ``(t, y, x)``, and a
    description of where they came from.

    ``image`` is an array (``(y, x)``, ``(t, y, x)``, or with a colour axis of 3 or 4 and
    ``channel``), a path (TIFF stacks by ``tifffile``, other formats by ``imageio``) or a
    sequence of paths or arrays of one shape (a time series, in that order).
    """
    if isinstance(image, (str, Path)):
        arr, source = _read_file(Path(image)), f"image file {str(image)!r}"
    elif isinstance(image, Sequence) and len(image) and isinstance(image[0], (str, Path)):
        frames = [_grey(_read_file(Path(p)), channel) for p in image]
        shapes = {f.shape for f in frames}
        if len(shapes) != 1:
            raise FieldError(
                f"The images of a time series must have one shape; got {sorted(shapes)}."
            )
        arr = np.stack(frames)
        source, channel = f"{len(frames)} image files, first {str(image[0])!r}", None
    elif isinstance(image, Sequence) and len(image) and not np.isscalar(image[0]):
        try:
            arr = np.stack([np.asarray(f) for f in image])
        except ValueError:
            raise FieldError("The images of a time series must have one shape.") from None
        source = f"{len(image)} arrays"
    else:
        arr, source = np.asarray(image), "array"
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.bool_)
    ):
        raise FieldTypeError(f"The image must hold numbers; got dtype {arr.dtype}.")
    arr = _grey(arr, channel)
    if arr.ndim not in (2, 3):
        hint = (
            " A multi-channel stack (t, c, y, x)? Pick a channel: image[:, c]."
            if arr.ndim == 4
            else ""
        )
        raise FieldError(
            f"The image must be (y, x) or (t, y, x) (a colour axis of 3 or 4 last, with "
            f"channel=); got shape {arr.shape}.{hint}"
        )
    if min(arr.shape[-2:]) < 8:
        raise FieldError(f"The image is too small for a texture: shape {arr.shape}.")
    return arr.astype(float), source


def _grid(name: str, values: Any, n: int) -> tuple[np.ndarray, float]:
    """A 1-D increasing coordinate (pixel indices by default) and its step."""
    if values is None:
        return np.arange(n, dtype=float), 1.0
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size != n:
        per = "column" if name == "x" else "row"
        raise FieldError(
            f"{name} must be 1-D with {n} values (one per image {per}); got shape "
            f"{v.shape}. Pass {name}=np.arange({n}) * pixel_size."
        )
    step = (v[-1] - v[0]) / (n - 1)
    if not (np.all(np.isfinite(v)) and step > 0 and np.all(np.diff(v) > 0)):
        raise FieldError(
            f"{name} must be finite and strictly increasing (rows are y, columns x; flip the "
            f"image, image[::-1], for a y axis pointing the other way); got {v[:3]}..."
        )
    return v.copy(), float(step)


def _weights(
    arr: np.ndarray, mask: Any, nan: str, what: str = "image"
) -> tuple[np.ndarray, np.ndarray | None]:
    """Per-frame weights (True where a pixel counts) and the field's mask (or None)."""
    check_choice(nan, NAN_POLICIES, name="nan")
    shape2 = arr.shape[-2:]
    m = None
    if mask is not None:
        m = np.asarray(mask)
        if m.shape != shape2:
            raise FieldError(f"mask must have the {what}'s (y, x) shape {shape2}; got {m.shape}.")
        if m.dtype != bool:
            if not np.all(np.isin(m, (0, 1))):
                raise FieldError("mask must be boolean (True inside the domain) or 0/1.")
            m = m.astype(bool)
    finite = np.isfinite(arr)
    if not finite.all():
        if nan == "raise":
            raise FieldError(
                f"{int(np.sum(~finite))} NaN or infinite pixels in the {what}. Replace them, "
                "or pass nan='mask' to treat them as outside the mask."
            )
        inside = finite.all(axis=0) if arr.ndim == 3 else finite
        m = inside if m is None else (m & inside)
    w = finite if m is None else (finite & m)
    if m is not None and not m.any():
        raise FieldError(f"The mask leaves no pixel of the {what} inside.")
    return w, m


def _smooth(f: np.ndarray, w: np.ndarray, sigma_px: tuple[float, float]):
    """The normalised convolution ``G * (f w) / G * w`` (0 where no weight reaches)."""
    from scipy import ndimage

    wf = w.astype(float)
    num = ndimage.gaussian_filter(np.where(w, f, 0.0), sigma_px, mode="constant")
    den = ndimage.gaussian_filter(wf, sigma_px, mode="constant")
    ok = den > 1e-8
    return np.where(ok, num / np.where(ok, den, 1.0), 0.0)


def structure(
    frame: np.ndarray,
    w: np.ndarray,
    sigma_px: tuple[float, float],
    rho_px: tuple[float, float],
    steps: tuple[float, float] = (1.0, 1.0),
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The structure tensor ``(Jxx, Jxy, Jyy)`` of one frame, in the units of x, y.

    Pre-smoothing at ``sigma_px`` and averaging at ``rho_px`` (per axis, (y, x) pixels)
    are normalised convolutions over the weights ``w``; the Sobel gradient products are
    those of ``skimage.feature.structure_tensor`` (at no smoothing of its own) and count
    only where the whole 3 x 3 stencil lies inside ``w``; ``steps`` are (dx, dy).
    """
    from scipy import ndimage

    feature = require("skimage.feature", extra="image", purpose="from_image")
    sm = _smooth(frame, w, sigma_px)
    Arr, Arc, Acc = feature.structure_tensor(sm, sigma=0, mode="nearest", order="rc")
    wj = ndimage.binary_erosion(w, np.ones((3, 3), bool), border_value=0)
    if not wj.any():
        raise FieldError("The mask is too thin: no 3 x 3 block of pixels lies inside it.")
    dx, dy = steps
    return (
        _smooth(Acc / dx**2, wj, rho_px),
        _smooth(Arc / (dx * dy), wj, rho_px),
        _smooth(Arr / dy**2, wj, rho_px),
    )


def orientation(J: tuple[np.ndarray, ...], director: str = "along"):
    """(director angle in radians, coherence in [0, 1]) of a structure tensor."""
    Jxx, Jxy, Jyy = J
    phi = 0.5 * np.arctan2(2.0 * Jxy, Jxx - Jyy)  # the gradient's axis
    tr = Jxx + Jyy
    aniso = np.hypot(Jxx - Jyy, 2.0 * Jxy)
    ok = tr > 1e-300
    coherence = np.clip(np.where(ok, aniso / np.where(ok, tr, 1.0), 0.0), 0.0, 1.0)
    theta = phi + np.pi / 2 if director == "along" else phi
    return theta, coherence


def _autocorrelation(a, ok, theta, lags, steps, stride) -> np.ndarray:
    """``<a(p) a(p + r e(p))> / <a(p) a(p + r0 e(p))>`` over sampled pixels p, with e the
    unit vector at angle ``theta(p)``, for the lags r (coordinate units; r0 = lags[0]) up
    to the first where it is <= 1/2 (the rest are not computed)."""
    from scipy import ndimage

    iy, ix = np.nonzero(ok)
    iy, ix = iy[::stride], ix[::stride]
    th = theta[iy, ix]
    a0 = a[iy, ix]
    ey, ex = np.sin(th) / steps[1], np.cos(th) / steps[0]
    src = np.where(ok, a, np.nan)
    out: list[float] = []
    for r in lags:
        v = ndimage.map_coordinates(src, [iy + r * ey, ix + r * ex], order=1, cval=np.nan)
        good = np.isfinite(v)
        out.append(float(np.mean(a0[good] * v[good])) if good.any() else 0.0)
        if not out[0] > 0:
            return np.zeros(1)
        if out[-1] <= 0.5 * out[0]:
            break
    return np.asarray(out) / out[0]


def _half(lags: np.ndarray, c: np.ndarray) -> tuple[float, bool]:
    """The first lag where ``c`` falls to 1/2 (interpolated); (last lag, False) if never."""
    below = np.flatnonzero(~(c > 0.5))
    if below.size == 0:
        return float(lags[len(c) - 1]), False
    i = int(below[0])
    if i == 0:
        return float(lags[0]), True
    c0, c1 = c[i - 1], c[i]
    return float(lags[i - 1] + (lags[i] - lags[i - 1]) * (c0 - 0.5) / max(c0 - c1, 1e-12)), True


def texture_scales(
    frame: np.ndarray,
    w: np.ndarray,
    steps: tuple[float, float] = (1.0, 1.0),
    rho: float | None = None,
) -> tuple[float, float, bool]:
    """The filament width and the straight length of a texture, in the units of x, y.

    From the intensity autocorrelation (less a background smoothed at the largest lag)
    along and across the local director, normalised at a lag of 1.5 pixels (shorter
    lags hold the pixel noise): across, it falls to 1/2 at ``r`` with ``width = sqrt((r^2
    - (1.5 px)^2) / (4 ln 2))`` (exact for a Gaussian cross profile of that standard
    deviation); along, it falls to 1/2 at ``length`` (half the length of straight
    filament pieces, at most a quarter of the shorter side). The director is that of a
    structure tensor at 1 and 4 pixels, then at the scales found (sigma = width / 2, rho
    = length); with ``rho`` given, at that rho only, and the length is not measured
    (NaN). Returns ``(width, length, capped)``, capped when the length reached its cap.
    """
    h = max(steps)
    ny, nx = frame.shape
    rmax = max(0.25 * min(nx * steps[0], ny * steps[1]), 4.5 * h)
    lags = np.concatenate([np.arange(1.5, 4.0, 0.25) * h, np.geomspace(4.0 * h, rmax, 48)])
    a = frame - _smooth(frame, w, (rmax / steps[1], rmax / steps[0]))
    stride = max(1, int(w.sum()) // SAMPLES)
    width, length, capped = h, float("nan"), False
    sig, r = 1.0 * h, (4.0 * h if rho is None else rho)
    for _ in range(2 if rho is None else 1):
        J = structure(frame, w, (sig / steps[1], sig / steps[0]), (r / steps[1], r / steps[0]),
                      steps)  # fmt: skip
        theta, _ = orientation(J, "along")
        r_perp, _ = _half(lags, _autocorrelation(a, w, theta + np.pi / 2, lags, steps, stride))
        width = math.sqrt(max(r_perp**2 - (1.5 * h) ** 2, 0.0) / (4.0 * math.log(2.0)))
        sig = max(0.5 * width, MIN_SIGMA_PX * h)
        if rho is None:
            length, found = _half(lags, _autocorrelation(a, w, theta, lags, steps, stride))
            capped = not found
            r = max(length, 2.0 * sig)
    return width, length, capped


def _scales(arr, weights, steps, l_n, sigma, rho):
    """(sigma, rho, l_n, method, width, length) by the rule of :func:`from_image`."""
    h = max(steps)
    sigma = check_positive(sigma, name="sigma", allow_none=True)
    rho = check_positive(rho, name="rho", allow_none=True)
    l_n = check_positive(l_n, name="l_n", allow_none=True)
    width = length = float("nan")
    method = []
    if sigma is None or (rho is None and l_n is None):
        frames = arr if arr.ndim == 3 else arr[None]
        ws = weights if weights.ndim == 3 else weights[None]
        pick = np.unique(np.linspace(0, len(frames) - 1, min(3, len(frames))).astype(int))
        known = rho if rho is not None else l_n
        est = np.array([texture_scales(frames[k], ws[k], steps, known) for k in pick], float)
        width, length = float(np.median(est[:, 0])), float(np.median(est[:, 1]))
        if known is None and np.all(est[:, 2]):
            method.append("length capped at a quarter of the image")
    if sigma is None:
        sigma = max(0.5 * width, MIN_SIGMA_PX * h)
        method.append("sigma: half the filament width")
    else:
        method.append("sigma: given")
    if rho is None:
        rho = l_n if l_n is not None else max(length, 2.0 * sigma)
        method.append("rho: l_n" if l_n is not None else "rho: texture length")
    else:
        method.append("rho: given")
    if l_n is None:
        l_n = rho
    return sigma, rho, l_n, "; ".join(method), width, length


def from_image(
    image: Any,
    *,
    x: Any = None,
    y: Any = None,
    t: Any = None,
    mask: Any = None,
    l_n: float | None = None,
    sigma: float | None = None,
    rho: float | None = None,
    director: str = "along",
    s_max: float = 1.0,
    channel: int | str | None = None,
    nan: str = "raise",
) -> xr.Dataset:
    """A Q field from a microscope image of an oriented texture.

    The director is the texture's local orientation, the order its coherence (see the
    module docstring: structure tensor, ``S = s_max * (l1 - l2) / (l1 + l2)``).

    Parameters
    ----------
    image : array_like, path or sequence of paths/arrays
        A grey ``(y, x)`` image, a ``(t, y, x)`` stack, a TIFF (stack) path, or a list of
        image files (one frame each, in order) -> a time series with a ``t`` dim, ready
        for ``ds.hyperseed.track()`` (one set of scales for all frames, measured as the
        median over the first, middle and last). Rows are y (row i at ``y[i]``), columns
        x; the director angle is measured from x towards y (flip the image, ``image[::-1]``,
        for y pointing up on screen). Colour images need ``channel``.
    x, y : array_like, optional
        Uniform increasing coordinates of the columns and rows; pixel indices by default.
        ``l_n``, ``sigma`` and ``rho`` are in their units.
    t : array_like, optional
        Snapshot times of a stack (default the frame numbers 0, 1, ...).
    mask : array_like of bool, optional
        ``(y, x)``, True inside the domain; the structure tensor is a normalised
        convolution over it, and S = 0 outside.
    l_n : float, optional
        The defect-core size; stored as the field's ``l_n`` attribute and, unless ``rho`` is given,
        the integration scale ``rho = l_n``.
    sigma : float, optional
        The derivative (noise) scale: the image is smoothed by a Gaussian of ``sigma``
        before its Sobel gradient is taken. Default: half the filament width measured
        from the image (:func:`texture_scales`), at least 0.75 pixel.
    rho : float, optional
        The integration scale: the Gaussian that averages the gradient products. Default
        ``l_n``; without l_n, the texture's straight length (where the intensity
        autocorrelation along the local director falls to 1/2; :func:`texture_scales`),
        at least ``2 sigma``; ``l_n`` is then set to ``rho`` (the cores of the result
        are about rho wide).
    director : {"along", "across"}
        "along" the stripes (perpendicular to the intensity gradient: filaments, fibres,
        elongated cells), or "across" them (along the gradient: layer normals).
    s_max : float
        The order of a perfectly coherent texture: ``S = s_max * coherence``.
    channel : int or "grey", optional
        For colour images ``(..., y, x, 3|4)``: the channel to use, or "grey" for the
        luminance (``skimage.color.rgb2gray``).
    nan : {"raise", "mask"}
        NaN (or infinite) pixels are refused, or (``"mask"``) outside the mask (for a
        stack, a pixel NaN in any frame is outside the field's mask).

    Returns
    -------
    xarray.Dataset
        The field, with attrs ``l_n``, ``sigma``, ``rho`` (units of x), ``scale_method``
        (how each scale was chosen), ``texture_width`` and ``texture_length`` (the
        measured scales, NaN when not measured), ``director``, ``s_max``, ``method``
        and ``source``.

    Raises
    ------
    FieldError
        A colour image without ``channel``, wrong dims, a mask of another shape, NaN
        pixels (with ``nan="raise"``), a constant image, coordinates of the wrong length.
    FieldTypeError
        An image that does not hold numbers.
    ParameterError
        An unknown ``director`` or ``nan``, a scale that is not a positive number.

    Examples
    --------
    >>> um = 0.1 * np.arange(512)  # 0.1 um pixels
    >>> ds = hs.from_image("actin.tif", x=um, y=um)  # doctest: +SKIP
    >>> ds.attrs["rho"], ds.attrs["scale_method"]  # doctest: +SKIP
    >>> ds.hyperseed.defects()  # doctest: +SKIP
    """
    check_choice(director, DIRECTORS, name="director")
    s_max = check_positive(s_max, name="s_max")
    arr, source = read_image(image, channel=channel)
    if t is not None and arr.ndim == 2:
        raise FieldError("t was given but the image is a single (y, x) frame; drop t.")
    ny, nx = arr.shape[-2:]
    xs, dx = _grid("x", x, nx)
    ys, dy = _grid("y", y, ny)
    weights, m = _weights(arr, mask, nan)
    frames = arr if arr.ndim == 3 else arr[None]
    ws = weights if weights.ndim == 3 else weights[None]
    for k, (f, w) in enumerate(zip(frames, ws)):
        vals = f[w]
        if vals.size == 0 or np.ptp(vals) == 0:
            where = f" (frame {k})" if arr.ndim == 3 else ""
            raise FieldError(
                f"The image{where} is constant inside the domain: it has no texture, so no "
                "orientation. Check that the right file, channel or mask was given."
            )
    sigma, rho, l_n, how, width, length = _scales(arr, weights, (dx, dy), l_n, sigma, rho)
    thetas, orders = [], []
    for f, w in zip(frames, ws):
        J = structure(f, w, (sigma / dy, sigma / dx), (rho / dy, rho / dx), (dx, dy))
        th, coh = orientation(J, director)
        thetas.append(th)
        orders.append(np.where(m, s_max * coh, 0.0) if m is not None else s_max * coh)
    theta, S = np.stack(thetas), np.stack(orders)
    n = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    if arr.ndim == 2:
        n, S = n[0], S[0]
        times = None
    else:
        times = np.arange(arr.shape[0], dtype=float) if t is None else t
    attrs = {
        "sigma": float(sigma),
        "rho": float(rho),
        "scale_method": how,
        "texture_width": width,
        "texture_length": length,
        "director": director,
        "s_max": float(s_max),
        "method": "structure tensor (skimage.feature.structure_tensor), S = s_max x coherence",
        "source": f"hyperseed_nb.from_image({source})",
    }
    return from_director(n, S, x=xs, y=ys, t=times, mask=m, l_n=l_n, attrs=attrs)
