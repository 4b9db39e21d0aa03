"""Line-integral-convolution textures of the director (rLIC, orientation-aware).

A white-noise texture is convolved along the director's field lines with a box kernel,
by rLIC's ``uv_mode="polarization"``: the direction of the stored eigenvector does not
matter (n = -n), so its sign flips leave no seams. The result is stretched to [0, 1]
(1st to 99th percentile inside the domain), NaN outside the mask.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_positive, require


def lic_texture(
    n_xy: np.ndarray, inside: np.ndarray, length_cells: float, *, periodic: bool = False,
    seed: int = 0,
) -> np.ndarray:  # fmt: skip
    """The LIC image (ny, nx) of in-plane directors ``n_xy`` (ny, nx, 2), convolved over
    ``length_cells`` grid cells along each line (half each way)."""
    rlic = require("rlic", extra="optics", purpose="LIC textures")
    half = max(2, int(round(0.5 * check_positive(length_cells, name="length"))))
    kernel = np.ones(2 * half + 1)
    texture = np.random.default_rng(seed).random(inside.shape)
    u = np.where(inside, n_xy[..., 0], 0.0)
    v = np.where(inside, n_xy[..., 1], 0.0)
    img = rlic.convolve(
        texture, u=u, v=v, kernel=kernel, uv_mode="polarization",
        boundaries="periodic" if periodic else "closed",
    )  # fmt: skip
    lo, hi = np.percentile(img[inside], [1.0, 99.0]) if inside.any() else (0.0, 1.0)
    out = np.clip((img - lo) / max(hi - lo, 1e-12), 0.0, 1.0)
    return np.where(inside, out, np.nan)
