"""Many snapshots on dask.distributed: the per-snapshot pipeline mapped over ``t``.

Each snapshot is one task (its data read by the worker that runs it, so a lazy,
file-backed field is never loaded whole). A task writes its results under ``out``
as it finishes and a small record last (``done/<k>.json``): a restart skips the
snapshots whose record exists. Tasks are retried when their worker dies, so a lost
worker costs only its snapshot. Numba's threads per worker are the machine's cores
divided by the workers (no oversubscription).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import xarray as xr

from ._validation import require
from .errors import ParameterError

STEPS = ("defects", "lines", "metrics", "render")


def run_snapshot(snap: xr.Dataset, k: int, steps: Sequence[str], out: str | None, spacing):
    """The pipeline of one snapshot (the task): its defect rows, after writing the steps'
    files under ``out`` (``lines_<k>.zarr`` and ``.vtp``, ``frame_<k>.png``,
    ``metrics_<k>.json``) and its record ``done/<k>.json``."""
    from .pipeline import stages_of
    from .seeding.placement import Placement

    snap = snap.load()
    st = stages_of(snap, what="hs.process")
    t = st.times[0]
    t = float(k) if t is None else float(t)
    d = st.defects(0)
    table = d.table()
    rows = [[t, *r] for r in table["rows"]]
    folder = Path(out) if out else None
    if folder is not None:
        lines = None
        if "lines" in steps or "metrics" in steps:
            lines = st.lines(0, Placement(spacing=spacing))
        if "lines" in steps and lines is not None:
            lines.to_xarray().to_zarr(folder / f"lines_{k:04d}.zarr", mode="w", consolidated=False)
            try:
                from .io.writers import write_vtp

                write_vtp(lines, folder / f"lines_{k:04d}.vtp")
            except ImportError:  # pragma: no cover - without pyvista: zarr only
                pass
        if "metrics" in steps and lines is not None:
            m = st.metrics(0, lines)
            (folder / f"metrics_{k:04d}.json").write_text(json.dumps({"t": t, **m}))
        if "render" in steps:
            from .render.plots import field_figure
            from .render.view import View

            fig = field_figure(st, 0, View(spacing=spacing), window_size=(640, 640))
            fig.save(folder / f"frame_{k:04d}.png")
            fig.close()
        done = folder / "done"
        done.mkdir(exist_ok=True)
        tmp = done / f"{k:04d}.json.tmp"
        tmp.write_text(json.dumps({"t": t, "rows": rows, "columns": ["t", *table["columns"]]}))
        tmp.replace(done / f"{k:04d}.json")  # last: a record means the snapshot is complete
    return {"t": t, "rows": rows, "columns": ["t", *table["columns"]]}


def _client(client: Any, workers: int | None):
    """The caller's client, or a LocalCluster of ``workers`` processes (one thread each,
    numba threads = cores / workers); returns (client, cluster to close or None)."""
    if client is not None:
        return client, None
    distributed = require("distributed", extra="batch", purpose="hs.process")
    n = int(workers or max(1, min(4, os.cpu_count() or 1)))
    if n < 1:
        raise ParameterError(f"workers must be >= 1; got {workers!r}.")
    threads = max(1, (os.cpu_count() or 1) // n)
    saved = os.environ.get("NUMBA_NUM_THREADS")
    os.environ["NUMBA_NUM_THREADS"] = str(threads)  # the worker processes inherit it
    try:
        cluster = distributed.LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
        )
    finally:
        if saved is None:
            os.environ.pop("NUMBA_NUM_THREADS", None)
        else:
            os.environ["NUMBA_NUM_THREADS"] = saved
    return distributed.Client(cluster), cluster


def process(
    ds: xr.Dataset,
    steps: Sequence[str] = ("defects",),
    *,
    client: Any = None,
    workers: int | None = None,
    out: str | os.PathLike | None = None,
    spacing: float | None = None,
    progress: bool = True,
    retries: int = 2,
):
    """Run the per-snapshot pipeline over every snapshot of ``ds`` on dask.distributed.

    Parameters
    ----------
    ds : xarray.Dataset
        A field with a ``t`` dim (numpy or dask-backed, 2-D or 3-D).
    steps : sequence of {"defects", "lines", "metrics", "render"}
        What each task does; "lines", "metrics" and "render" write files under ``out``.
    client : distributed.Client, optional
        Use the caller's client (a real cluster, or a LocalCluster of their own).
    workers : int, optional
        Without a client: start a LocalCluster of this many worker processes (default:
        the cores, at most 4), closed at the end.
    out : path, optional
        The results folder; with it, snapshots already done (``done/<k>.json``) are
        skipped on a restart.
    spacing : float, optional
        l_s of the lines (default 2 l_n).
    progress : bool
        Show dask's progress bar.
    retries : int
        Times a task is resubmitted when its worker dies.

    Returns
    -------
    pandas.DataFrame
        One row per defect and snapshot: ``t, x, y, charge`` (2-D) or ``t, x, y, z,
        length, kind, beta`` per line (3-D, its centroid).
    """
    from .field.validation import validate_field

    pd = require("pandas", extra="batch", purpose="hs.process")
    bad = [s for s in steps if s not in STEPS]
    if bad or not steps:
        raise ParameterError(f"steps must be a non-empty subset of {STEPS}; got {tuple(steps)}.")
    ds = validate_field(ds)
    if "t" not in ds["Q"].dims:
        ds = ds.expand_dims("t")
    if any(s in steps for s in ("lines", "metrics", "render")) and out is None:
        raise ParameterError(f"steps {tuple(steps)} write files: give out=FOLDER.")
    folder = Path(out) if out is not None else None
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
    nt = ds.sizes["t"]
    results: dict[int, dict] = {}
    todo = []
    for k in range(nt):
        rec = folder / "done" / f"{k:04d}.json" if folder is not None else None
        if rec is not None and rec.exists():
            results[k] = json.loads(rec.read_text())
        else:
            todo.append(k)
    if todo:
        cl, cluster = _client(client, workers)
        try:
            futures = [
                cl.submit(
                    run_snapshot,
                    ds.isel(t=k),
                    k,
                    tuple(steps),
                    None if folder is None else str(folder),
                    spacing,
                    retries=retries,
                    pure=False,
                )  # fmt: skip
                for k in todo
            ]
            if progress:
                from distributed import progress as show

                show(futures)
            for k, r in zip(todo, cl.gather(futures)):
                results[k] = r
        finally:
            if cluster is not None:
                cl.close()
                cluster.close()
    rows = [row for k in sorted(results) for row in results[k]["rows"]]
    columns = next(iter(results.values()))["columns"] if results else ["t"]
    frame = pd.DataFrame(rows, columns=columns)
    frame.attrs["snapshots"] = nt
    frame.attrs["computed"] = len(todo)
    return frame


def frames_to_movie(pngs: Sequence[Path], path: str | os.PathLike, fps: float = 4.0) -> Path:
    """An MP4 (imageio-ffmpeg) of PNG frames, or a GIF where ffmpeg is absent or the
    name ends in .gif."""
    imageio = require("imageio.v2", extra="batch", purpose="Movies")
    path = Path(path)
    if not pngs:
        raise ParameterError("no frames to put in a movie.")
    images = [imageio.imread(p) for p in pngs]
    if path.suffix.lower() != ".gif":
        try:
            import imageio_ffmpeg  # noqa: F401

            with imageio.get_writer(path, fps=fps, macro_block_size=1) as w:
                for im in images:
                    w.append_data(im)
            return path
        except ImportError:
            path = path.with_suffix(".gif")
    imageio.mimsave(path, images, duration=1.0 / fps)
    return path


__all__ = ["STEPS", "frames_to_movie", "process", "run_snapshot"]
