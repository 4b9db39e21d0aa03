"""Disclination lines of a lattice too large for memory: a dask-chunked Q, block by block.

Every block is read with a halo (``dask.array.overlap``: periodic where the field is
periodic), so the plaquettes whose base node lies in the block are tested there, with
their upper neighbours from the halo. A block returns its pierced plaquettes (global
node indices and rotation sense), its valid nodes and c_l: 9 bytes per node instead of
Q's 72. The pierced plaquettes of all blocks are then connected as one lattice (so
lines crossing block boundaries are stitched), and the density tensor at the line
points is evaluated block by block with a halo of two nodes. The result equals the
in-memory :func:`~hyperseed_nb.topology.lines.find_lines`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..field.context import FieldContext
from .classify import _density, nearest_nodes
from .disclinations import DisclinationLines
from .lines import LineSettings, assemble_lines, director_and_order, faces_of, pierced


def _blocks(Qd: Any, depth: int, periodic: bool):
    """The overlapped blocks of Q's three grid axes: (delayed block, interior start (3,),
    interior size (3,), halo below (3,))."""
    import dask.array as da

    bnd = "periodic" if periodic else "none"
    axes = {0: depth, 1: depth, 2: depth, 3: 0, 4: 0}
    over = da.overlap.overlap(Qd, depth=axes, boundary={0: bnd, 1: bnd, 2: bnd, 3: bnd, 4: bnd})
    starts = [np.concatenate([[0], np.cumsum(c)]) for c in Qd.chunks[:3]]
    nblocks = [len(c) for c in Qd.chunks[:3]]
    # the blocks as delayed objects of one graph: a compute of several of them reads
    # each source chunk (and runs its validation) once; separate ``over.blocks[i]``
    # collections each carried their own copy of the graph, so every block computed
    # its neighbours again (8x the reads and checks at depth 1)
    delayed = over.to_delayed()
    out = []
    for idx in np.ndindex(*nblocks):
        start = np.array([starts[a][idx[a]] for a in range(3)])
        size = np.array([Qd.chunks[a][idx[a]] for a in range(3)])
        below = np.array([depth if periodic or idx[a] > 0 else 0 for a in range(3)])
        out.append((delayed[idx + (0, 0)], start, size, below))
    return out


def _detect(Qb: np.ndarray, inside: np.ndarray, below: np.ndarray, size: np.ndarray):
    """One block: its pierced plaquettes (local indices), valid nodes and c_l (interior)."""
    valid = inside & np.isfinite(Qb).all(axis=(-1, -2))
    n, c_l = director_and_order(Qb, valid)
    axis, node, omega = pierced(n, valid, False)
    node = node - below
    own = np.all((node >= 0) & (node < size), axis=1)
    interior = tuple(slice(b, b + s) for b, s in zip(below, size))
    return axis[own], node[own], omega[own], valid[interior], c_l[interior]


def _halo_index(start, size, below, depth, shape, periodic) -> tuple:
    """Global indices (per axis) of a block's nodes with their halo."""
    out = []
    for a in range(3):
        lo = start[a] - below[a]
        above = depth if periodic or start[a] + size[a] < shape[a] else 0
        idx = np.arange(lo, start[a] + size[a] + above)
        out.append(idx % shape[a] if periodic else idx)
    return tuple(out)


def find_lines_chunked(
    Qd: Any, ctx: FieldContext, settings: LineSettings | None = None, *, time: float | None = None
) -> DisclinationLines:
    """Disclination lines of one 3-D snapshot held as a dask array (nz, ny, nx, 3, 3)
    chunked along the grid axes (the tensor axes whole)."""
    import dask

    settings = settings or LineSettings()
    shape = ctx.shape
    inside = ctx.inside
    per = ctx.periodic
    tasks, meta = [], []
    for blk, start, size, below in _blocks(Qd, 1, per):
        ii = _halo_index(start, size, below, 1, shape, per)
        tasks.append(dask.delayed(_detect)(blk, inside[np.ix_(*ii)], below, size))
        meta.append((start, size))
    parts = dask.compute(*tasks)
    valid = np.zeros(shape, bool)
    c_l = np.full(shape, np.nan)
    axes, nodes, omegas = [], [], []
    for (start, size), (axis, node, omega, v, c) in zip(meta, parts):
        where = tuple(slice(s, s + n) for s, n in zip(start, size))
        valid[where] = v
        c_l[where] = c
        axes.append(axis)
        nodes.append(node + start)
        omegas.append(omega)
    faces = faces_of(
        np.concatenate(axes), np.concatenate(nodes).reshape(-1, 3),
        np.concatenate(omegas).reshape(-1, 3), ctx,
    )  # fmt: skip
    return assemble_lines(
        faces, valid, c_l, ctx, settings, time, lambda pts: _density_chunked(Qd, valid, pts, ctx)
    )


def _density_chunked(Qd: Any, valid: np.ndarray, points: np.ndarray, ctx: FieldContext):
    """The density tensor at the points, each evaluated in the block of its nearest node
    with a halo of two (the in-memory kernel's reach: the 27 nodes around the point and
    their neighbours)."""
    import dask

    near, frac = nearest_nodes(points, ctx)
    shape = np.array(ctx.shape)
    node = near % shape if ctx.periodic else np.clip(near, 0, shape - 1)
    out = np.zeros((len(points), 3, 3))
    inv_h = np.array([1.0 / ctx.dx, 1.0 / ctx.dy, 1.0 / ctx.dz])
    tasks, which = [], []
    for blk, start, size, below in _blocks(Qd, 2, ctx.periodic):
        mine = np.flatnonzero(np.all((node >= start) & (node < start + size), axis=1))
        if mine.size == 0:
            continue
        ii = _halo_index(start, size, below, 2, ctx.shape, ctx.periodic)
        local = node[mine] - start + below  # the nearest node's index in its halo block
        tasks.append(
            dask.delayed(_block_density)(blk, valid[np.ix_(*ii)], local, frac[mine], inv_h)
        )
        which.append(mine)
    for mine, D in zip(which, dask.compute(*tasks)):
        out[mine] = D
    return out


def _block_density(Qb, valid, near: np.ndarray, frac: np.ndarray, inv_h: np.ndarray):
    out = np.zeros((len(near), 3, 3))
    Qs = np.where(valid[..., None, None], Qb, 0.0)
    _density(np.ascontiguousarray(Qs), valid, near, np.ascontiguousarray(frac), False, inv_h, out)
    return out
