"""Seed points that ignore the topology: a lattice and uniform random points."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..topology.domain import Domain


def lattice_points(domain: Domain, spacing: float) -> np.ndarray:
    """A square lattice of pitch ``spacing``, centred in the rectangle, inside the domain."""
    x0, x1, y0, y1 = domain.bounds
    nx = int(np.floor((x1 - x0) / spacing + 1e-9))
    ny = int(np.floor((y1 - y0) / spacing + 1e-9))
    xs = x0 + 0.5 * (x1 - x0 - (nx - 1) * spacing) + spacing * np.arange(max(nx, 1))
    ys = y0 + 0.5 * (y1 - y0 - (ny - 1) * spacing) + spacing * np.arange(max(ny, 1))
    X, Y = np.meshgrid(xs, ys)
    p = np.column_stack([X.ravel(), Y.ravel()])
    return p[domain.inside(p)]


def random_points(domain: Domain, count: int, rng: Any) -> np.ndarray:
    """``count`` uniform random points inside the domain (``rng``: seed or Generator)."""
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    x0, x1, y0, y1 = domain.bounds
    out = np.zeros((0, 2))
    while len(out) < count:
        p = np.column_stack(
            [gen.uniform(x0, x1, 2 * count + 16), gen.uniform(y0, y1, 2 * count + 16)]
        )
        out = np.vstack([out, p[domain.inside(p)]])
    return out[:count]
