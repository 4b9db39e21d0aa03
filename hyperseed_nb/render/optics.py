"""The microscope's view between crossed polarisers, by Jones calculus.

Light travels along one axis through a stack of layers (a 2-D field is one layer, a
3-D field one layer per node along the axis). Each layer is a linear retarder whose
slow axis is the in-plane projection of the local director (the major eigenvector of
Q) and whose retardance is ``2 pi (n_eff - n_o) d / lambda`` scaled by ``S / S_eq``,
with ``n_eff = n_o n_e / sqrt(n_e^2 cos^2 t + n_o^2 sin^2 t)`` at the director's tilt
t from the light's axis. The Jones vector of the light leaving the polariser is carried
through the layers (rotated into each layer's frame, phase-shifted, rotated back) and
projected on the analyser; intensity 1 is all the light the polariser lets through.
Colours integrate the intensity over the visible spectrum with the CIE 1931 colour
matching functions under D65 (colour-science's data): the Michel-Levy colours.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._numba import njit, parallel_for
from .._validation import check_positive, require
from ..errors import ParameterError
from ..field.eigen import eigh3

WAVEPLATE_NM = 530.0  # a first-order (full-wave) plate, at 45 degrees
SPECTRUM_NM = np.arange(380.0, 781.0, 10.0)


@dataclass(frozen=True)
class Optics:
    """The sample and the microscope, validated once. Lengths: thickness in micrometres,
    wavelength in nm; angles in degrees from x of the picture."""

    thickness: float
    wavelength: float = 550.0
    n_o: float = 1.5
    n_e: float = 1.7
    polarizer: float = 0.0
    analyzer: float = 90.0
    waveplate: str | None = None

    def __post_init__(self) -> None:
        check_positive(self.thickness, name="thickness (micrometres)")
        check_positive(self.wavelength, name="wavelength (nm)")
        check_positive(self.n_o, name="n_o")
        check_positive(self.n_e, name="n_e")
        if not 200.0 <= float(self.wavelength) <= 2000.0:
            raise ParameterError(
                f"wavelength is in nm (visible light: 380-780); got {self.wavelength!r}."
            )
        if self.thickness > 1e4:
            raise ParameterError(
                f"thickness is in micrometres; got {self.thickness!r} (over a centimetre)."
            )
        if self.waveplate not in (None, "full"):
            raise ParameterError(
                f"waveplate must be None or 'full' (a 530 nm plate at 45 degrees); got "
                f"{self.waveplate!r}."
            )


def directors(Q: np.ndarray, finite: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(major eigenvectors (..., 3), S = 3/2 the largest eigenvalue) of Q (..., 3, 3);
    ``finite``: where Q is finite (the rest is solved as 0), when known."""
    finite = np.isfinite(Q).all(axis=(-1, -2)) if finite is None else finite
    lam, vec = eigh3(Q if finite.all() else np.where(finite[..., None, None], Q, 0.0))
    return vec[..., 0, :], 1.5 * lam[..., 0]


def transmitted(
    n: np.ndarray, order: np.ndarray, inside: np.ndarray, axes: tuple[int, int, int],
    optics: Optics, wavelengths: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """Intensity (W, A, B) through layers of directors ``n`` (L, A, B, 3) with relative
    order ``order`` (L, A, B) (S / S_eq, 0 outside), at each wavelength (nm).

    ``axes`` = (light, picture x, picture y) component indices of the director.
    """
    L, A, B = n.shape[:3]
    rows = A * B
    nn = np.ascontiguousarray(n.reshape(L, rows, 3), dtype=float)
    path = np.ascontiguousarray(np.where(inside, order, 0.0).reshape(L, rows), dtype=float)
    cfg = np.array([
        1000.0 * optics.thickness / L, optics.n_o, optics.n_e, np.deg2rad(optics.polarizer),
        np.deg2rad(optics.analyzer), WAVEPLATE_NM if optics.waveplate == "full" else 0.0,
    ])  # fmt: skip
    waves = np.asarray(wavelengths, dtype=float)
    out = np.empty((len(waves), rows))
    light, ax, ay = (int(v) for v in axes)
    parallel_for(_jones_rows, rows, nn, path, light, ax, ay, cfg, waves, out, grain=256)
    return out.reshape(len(waves), A, B)


@njit(cache=True)
def _jones_rows(n, path, light, ax, ay, cfg, waves, out, r0, r1):  # pragma: no cover
    """Pixels r0..r1: the polariser's Jones vector carried through every layer (rotated
    into the layer's slow-axis frame, phase-shifted by -+Gamma/2, rotated back), then the
    optional 45-degree plate, projected on the analyser."""
    d_nm, n_o, n_e, p, a, plate = cfg[0], cfg[1], cfg[2], cfg[3], cfg[4], cfg[5]
    L = n.shape[0]
    r = math.sqrt(0.5)
    for i in range(r0, r1):
        for w in range(waves.shape[0]):
            lam = waves[w]
            ex = complex(math.cos(p), 0.0)
            ey = complex(math.sin(p), 0.0)
            for k in range(L):
                if path[k, i] == 0.0:
                    continue
                nx, ny, nz = n[k, i, ax], n[k, i, ay], n[k, i, light]
                norm = math.sqrt(nx * nx + ny * ny)
                if norm == 0.0:
                    continue  # along the light: no birefringence seen
                c, s = nx / norm, ny / norm
                cos2 = min(1.0, nz * nz)
                n_eff = n_o * n_e / math.sqrt(n_e * n_e * cos2 + n_o * n_o * (1.0 - cos2))
                half = math.pi * (n_eff - n_o) * d_nm * path[k, i] / lam
                ph = complex(math.cos(half), -math.sin(half))
                e1 = (c * ex + s * ey) * ph
                e2 = (-s * ex + c * ey) * ph.conjugate()
                ex, ey = c * e1 - s * e2, s * e1 + c * e2
            if plate > 0.0:
                half = math.pi * plate / lam
                ph = complex(math.cos(half), -math.sin(half))
                e1 = r * (ex + ey) * ph
                e2 = r * (ey - ex) * ph.conjugate()
                ex, ey = r * (e1 - e2), r * (e1 + e2)
            v = math.cos(a) * ex + math.sin(a) * ey
            out[w, i] = v.real * v.real + v.imag * v.imag


def to_rgb(intensity: np.ndarray, wavelengths: np.ndarray) -> np.ndarray:
    """sRGB (..., 3) in [0, 1] of spectra (W, ...) over ``wavelengths`` (nm), seen under
    D65 with the CIE 1931 2-degree observer; a spectrum of ones is white."""
    colour = require("colour", extra="optics", purpose="Colour images")
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    d65 = colour.SDS_ILLUMINANTS["D65"]
    xyz_bar = np.stack([np.interp(wavelengths, cmfs.wavelengths, cmfs.values[:, i])
                        for i in range(3)], -1)  # fmt: skip
    light = np.interp(wavelengths, d65.wavelengths, d65.values)
    weights = light[:, None] * xyz_bar  # (W, 3)
    white = weights.sum(axis=0)
    xyz = np.tensordot(np.moveaxis(intensity, 0, -1), weights, axes=1) / white[1]
    with np.errstate(invalid="ignore"):
        rgb = colour.XYZ_to_sRGB(xyz, apply_cctf_encoding=True)
    return np.clip(rgb, 0.0, 1.0)


def pom_image(
    Q: np.ndarray, inside: np.ndarray, axes: tuple[int, int, int], optics: Optics, *,
    color: bool = False, s_eq: float | None = None,
) -> np.ndarray:  # fmt: skip
    """The picture (A, B) of transmitted intensity, or (A, B, 3) sRGB with ``color``, of
    layers Q (L, A, B, 3, 3) along the light (``inside`` (L, A, B) the material); NaN where
    no layer is material. ``s_eq``: the order of full birefringence (default: the median
    S inside)."""
    finite = np.isfinite(Q).all(axis=(-1, -2))
    n, S = directors(Q, finite)
    ok = inside & finite
    if not ok.any():
        raise ParameterError("the field has no material along the light (the mask is empty).")
    s_eq = float(np.median(S[ok])) if s_eq is None else check_positive(s_eq, name="S_eq")
    if not s_eq > 0:
        raise ParameterError("the field is isotropic (median S is 0): no birefringence to see.")
    order = np.where(ok, S / s_eq, 0.0)
    waves = SPECTRUM_NM if color else np.array([float(optics.wavelength)])
    out = transmitted(n, order, ok, axes, optics, waves)
    empty = ~ok.any(axis=0)
    if color:
        rgb = to_rgb(out, waves)
        rgb[empty] = np.nan
        return rgb
    img = out[0]
    img[empty] = np.nan
    return img
