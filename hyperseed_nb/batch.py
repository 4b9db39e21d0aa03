"""Many snapshots on dask.distributed: the per-snapshot pipeline mapped over ``t``.

Each snapshot is one task (its data read by the worker that runs it, so a lazy,
file-backed field is never loaded whole). A task writes its results under ``out``
as it finishes and a small record last (``done/<k>.json``): a restart skips the
snapshots whose record exists. Tasks are retried when their worker dies, so a lost
worker costs only its snapshot. Numba's threads per worker are the machine's cores
divided by the workers (no oversubscription).
"""

from __future__ import annotations

import contextlib
import json
import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ._validation import require
from .errors import HyperseedWarning, ParameterError
from .field.times import json_time

STEPS = ("defects", "lines", "metrics", "render")


def run_snapshot(
    snap: xr.Dataset, k: int, steps: Sequence[str], out: str | None, spacing, key: str = ""
):
    """The pipeline of one snapshot (the task): its defect rows, after writing the steps'
    files under ``out`` (``lines_<k>.zarr`` and ``.vtp``, ``frame_<k>.png``,
    ``metrics_<k>.json``) and its record ``done/<k>.json`` (with ``key``, the snapshot's
    fingerprint, the steps and the spacing: what a restart may reuse)."""
    from .pipeline import stages_of
    from .seeding.placement import Placement

    snap = snap.load()
    st = stages_of(snap, what="hs.process")
    t = float(k) if st.times[0] is None else json_time(st.times[0])  # (dates: ISO text)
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
        record = {"t": t, "rows": rows, "columns": ["t", *table["columns"]], "key": key,
                  "steps": sorted(steps), "spacing": spacing}  # fmt: skip
        tmp.write_text(json.dumps(record))
        tmp.replace(done / f"{k:04d}.json")  # last: a record means the snapshot is complete
    return {"t": t, "rows": rows, "columns": ["t", *table["columns"]]}


def _client(client: Any, workers: int | None):
    """The caller's client, or a LocalCluster of ``workers`` processes (one thread each,
    numba threads = cores / workers); returns (client, cluster to close or None)."""
    if client is not None:
        return client, None
    distributed = require("distributed", extra="batch", purpose="hs.process")
    cores = os.cpu_count() or 1
    n = max(1, min(4, cores)) if workers is None else workers
    if n > cores:
        warnings.warn(
            f"workers={n} is more than this machine's {cores} cores; starting {cores} "
            "(pass a client= of your own to run more).",
            HyperseedWarning,
            stacklevel=3,
        )
        n = cores
    threads = max(1, cores // n)
    saved = os.environ.get("NUMBA_NUM_THREADS")
    os.environ["NUMBA_NUM_THREADS"] = str(threads)  # the worker processes inherit it
    try:
        with _forked_workers():
            cluster = distributed.LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
            )
    finally:
        if saved is None:
            os.environ.pop("NUMBA_NUM_THREADS", None)
        else:
            os.environ["NUMBA_NUM_THREADS"] = saved
    return distributed.Client(cluster), cluster


# what a task imports: a forkserver imports them once, and every worker starts with them
WORKER_PRELOAD = ("numpy", "xarray", "scipy.spatial", "hyperseed_nb.batch",
                  "hyperseed_nb.pipeline", "hyperseed_nb.seeding.placement")  # fmt: skip


@contextlib.contextmanager
def _forked_workers():
    """Start the LocalCluster's worker processes from a forkserver that has imported the
    package (where the platform has one). Spawned workers each imported it anew (3-4 s
    per worker on a loaded 2-core machine, paid again for every worker), and took over
    4 s to exit, so the nanny killed them at every close; forked ones exit at once."""
    import multiprocessing

    import dask

    if "forkserver" not in multiprocessing.get_all_start_methods():
        yield
        return
    multiprocessing.get_context("forkserver").set_forkserver_preload(list(WORKER_PRELOAD))
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        yield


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
        the cores, at most 4; more than the cores is capped there, with a warning),
        closed at the end.
    out : path, optional
        The results folder; with it, a restart reuses a snapshot's saved record
        (``done/<k>.json``) only when its fingerprint (the snapshot's content), steps and
        spacing match this call; the others are computed again, with a warning naming the
        folder and the difference.
    spacing : float, optional
        The spacing l_s of the lines (default 2 l_n).
    progress : bool
        Show dask's progress bar.
    retries : int
        Times a task is resubmitted when its worker dies.

    Returns
    -------
    pandas.DataFrame
        One row per defect and snapshot: ``t, x, y, charge, confidence`` (2-D) or ``t, x,
        y, z, length, kind, beta`` per line (3-D, its centroid).
    """
    from .field.validation import validate_field

    pd = require("pandas", extra="batch", purpose="hs.process")
    steps = (steps,) if isinstance(steps, str) else tuple(steps)  # ("defects", not letters)
    _check_count(workers, "workers", minimum=1, allow_none=True)
    _check_count(retries, "retries", minimum=0)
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
    keys = [_snapshot_key(ds.isel(t=k)) for k in range(nt)] if folder is not None else []
    stale: list[str] = []
    for k in range(nt):
        rec = folder / "done" / f"{k:04d}.json" if folder is not None else None
        old = json.loads(rec.read_text()) if rec is not None and rec.exists() else None
        why = _why_not_reuse(old, keys[k], steps, spacing) if old is not None else "new"
        if why is None:
            results[k] = old
        else:
            todo.append(k)
            if why != "new":
                stale.append(f"snapshot {k}: {why}")
    if stale:
        warnings.warn(
            f"{folder}: {len(stale)} saved result(s) do not match this call and are computed "
            f"again ({'; '.join(stale[:3])}{'; ...' if len(stale) > 3 else ''}).",
            HyperseedWarning,
            stacklevel=2,
        )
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
                    keys[k] if keys else "",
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
    kind = ds["t"].dtype.kind if "t" in ds.coords else ""
    if kind == "M":  # dates stay dates (the records hold their ISO text)
        frame["t"] = pd.to_datetime(frame["t"])
    elif kind == "m":  # durations (the records hold seconds)
        frame["t"] = pd.to_timedelta(frame["t"], unit="s")
    frame.attrs["snapshots"] = nt
    frame.attrs["computed"] = len(todo)
    return frame


def _snapshot_key(snap: xr.Dataset) -> str:
    """A fingerprint of one snapshot's content (dask's tokenize: the data's bytes for numpy,
    the graph for a lazy field, so a file-backed series is not loaded to check it)."""
    from dask.base import tokenize

    return tokenize(snap)


def _why_not_reuse(old: dict, key: str, steps: Sequence[str], spacing) -> str | None:
    """Why a saved record cannot stand for this call's snapshot (None: it can)."""
    if old.get("key") != key:
        return "a different field" if old.get("key") else "saved without a fingerprint"
    missing = sorted(set(steps) - set(old.get("steps", ())) - {"defects"})  # (rows: always)
    if missing:
        return f"steps {missing} were not run"
    if set(steps) & {"lines", "metrics", "render"} and old.get("spacing") != spacing:
        return f"spacing {old.get('spacing')!r} then, {spacing!r} now"
    return None


def _check_count(value: Any, name: str, *, minimum: int, allow_none: bool = False) -> None:
    """A whole number >= minimum (not a bool, float or string), or a ParameterError."""
    if value is None and allow_none:
        return
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
    if not ok or value < minimum:
        raise ParameterError(
            f"{name} must be a whole number >= {minimum}"
            f"{' or None' if allow_none else ''}; got {value!r}."
        )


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
