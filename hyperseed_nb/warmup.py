"""Compile the package's numba kernels ahead of use, in this process or a helper.

A fresh install compiles some 40 kernels the first time each stage runs (about 40 s
of a cold ``hyperseed-nb demo`` on two cores), and numba keeps them on disk. Each part
of :data:`PARTS` runs one stage on a small analytic field, which compiles (or loads)
the stage's kernels for the argument types the pipeline itself passes:

- ``hyperseed-nb warmup`` compiles every part, e.g. in an image's build step
  (a Binder ``postBuild``), so the first session starts warm;
- :func:`background` starts a helper process that compiles the parts a job needs
  last while the job compiles the ones it needs first; numba finds a kernel on disk
  when the job reaches it, so a cold run uses the second core instead of waiting.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

from ._numba import HAVE_NUMBA, cache_root
from .errors import ParameterError

SPACING = 0.1  # l_s on the small fields: a few lines, every kernel reached


def _field2d():
    from .sources.datasets import analytic_defects

    return analytic_defects([(0.3, 0.5), (0.7, 0.5)], [0.5, -0.5], n=40, l_n=0.05)


def _lines():
    """Four wandering polylines with uniaxial eigen-data (no field, no eigen-solve)."""
    from .tracing import Hyperstreamlines

    rng = np.random.default_rng(0)
    p = 400
    pts = np.zeros((p, 3))
    pts[:, :2] = 0.5 + np.cumsum(rng.normal(size=(p, 2)) * 0.01, axis=0)
    off = np.arange(0, p + 1, p // 4)
    frame = [np.tile(v, (p, 1)) for v in ([1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0])]
    lam = np.tile([0.6, 0.25, 0.15], (p, 1))
    codes = np.zeros(len(off) - 1, np.int8)
    return Hyperstreamlines(pts, off, lam, *frame, np.arange(len(off) - 1), codes, codes, 0.01)


def _metrics() -> None:
    from .evaluate.metrics import resample
    from .evaluate.nearest import covered_fraction_2d, nearest_other_2d

    L = _lines()
    s, line, _ = resample(L.points, L.offsets, 0.01)
    nearest_other_2d(s, line)
    covered_fraction_2d(s, L.points[:, :2], 0.05)


def _tubes() -> None:
    from .render.geometry import elliptic_tubes

    elliptic_tubes(_lines(), spacing=0.05, sides=12)


def _tracing() -> None:
    from .field.checks import _compiled

    ds = _field2d()
    _compiled(ds["Q"].values, None)  # validation's pass (used on larger fields)
    ds.hyperseed.eigen()
    ds.hyperseed.hyperstreamlines(method="uniform", spacing=SPACING)


def _fill() -> None:
    ds = _field2d()
    ds.hyperseed.hyperstreamlines(method="topological", fill=True, spacing=SPACING)
    ds.hyperseed.hyperstreamlines(method="evenly", spacing=SPACING)


def _lines3d() -> None:
    from .sources.lines3d import twist_loop

    ds = twist_loop(n=16, l_n=0.08)
    ds.hyperseed.defects()
    ds.hyperseed.hyperstreamlines(spacing=0.15)
    ds.hyperseed.hyperstreamlines(seeds=[(0.3, 0.3, 0.5), (0.6, 0.4, 0.7)])


PARTS: dict[str, tuple[Callable[[], None], str]] = {
    "tracing": (_tracing, "eigen-analysis, defects, seeds and 2-D tracing"),
    "fill": (_fill, "the gap fill and evenly-spaced lines"),
    "tubes": (_tubes, "elliptic tubes (needs pyvista)"),
    "metrics": (_metrics, "the placement measures"),
    "3d": (_lines3d, "3-D disclination lines, placed hyperstreamlines and seeded ones"),
}
"""Each part: (what compiles its kernels, what it covers), in pipeline order."""

LATE_2D = ("metrics", "tubes", "fill")
"""What a 2-D job (the demo) reaches last, in the order a helper should take it: the
job itself compiles the eigen-analysis and the tracer first."""

# a kernel per part, whose index file on disk says the part was compiled before
_SENTINELS = {
    "eigen": "eigen._eig_blocks",
    "tracing": "lanes._trace_blocks",
    "fill": "fill._side_kernel",
    "tubes": "geometry._tube_kernel",
    "metrics": "nearest._search",
    "3d": "placement3d._place",
}


# a helper waits (up to this long) for the job to compile the eigen-solver the fill's
# field needs, instead of compiling a second copy of it at the same time on the core
# the job would otherwise have to itself
_WAITS = {"fill": "eigen", "tracing": "eigen"}
WAIT_S = 30.0


def check_parts(parts: Sequence[str]) -> tuple[str, ...]:
    """The part names, checked against :data:`PARTS`."""
    bad = [p for p in parts if p not in PARTS]
    if bad:
        raise ParameterError(
            f"unknown warm-up part(s) {bad}; expected some of {list(PARTS)}, e.g. "
            "--parts tracing,fill."
        )
    return tuple(parts)


def compiled(part: str) -> bool:
    """True when numba's cache holds the part's main kernel (a heuristic: its index
    file exists); ``part`` is a name of :data:`PARTS`, or "eigen"."""
    root = cache_root()
    if not HAVE_NUMBA or root is None or not Path(root).is_dir():
        return False
    return any(Path(root).glob(f"*/{_SENTINELS[part]}*.nbi"))


def warm(
    parts: Sequence[str] = tuple(PARTS),
    *,
    log: Callable[[str], None] | None = None,
    helper: bool = False,
):
    """Compile (or load from numba's cache) the kernels of ``parts``.

    Parameters
    ----------
    parts : sequence of str
        Names of :data:`PARTS`, run in the order given.
    log : callable, optional
        Called with a line per part (name, seconds, or why it was skipped).
    helper : bool
        Running beside a job that compiles the eigen-solver first: wait up to
        :data:`WAIT_S` for it before a part that needs it.

    Returns
    -------
    dict
        Seconds per part run.
    """
    import warnings

    from .errors import HyperseedWarning

    out: dict[str, float] = {}
    for name in check_parts(parts):
        fn, what = PARTS[name]
        if helper and name in _WAITS:
            end = time.monotonic() + WAIT_S
            while not compiled(_WAITS[name]) and time.monotonic() < end:
                time.sleep(0.2)
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", HyperseedWarning)
                fn()
        except ImportError as e:  # an optional extra (pyvista for the tubes) is missing
            if log:
                log(f"{name:>8}: skipped ({e})")
            continue
        out[name] = time.perf_counter() - t0
        if log:
            log(f"{name:>8}: {out[name]:5.1f} s  {what}")
    return out


DATASETS: tuple[tuple[str, dict], ...] = (
    ("uniform_disk", {}),
    ("two_defect_disk", {}),
    ("many_defect_square", {}),
    ("many_defect_square", {"times": (80.0,)}),
    ("saturn_ring", {}),
    ("saturn_ring", {"n": 32, "radius_cells": 6}),
    ("quench3d", {}),
)
"""The built-in datasets the notebooks read, with their arguments: simulated once into
the dataset cache by ``hyperseed-nb warmup --datasets`` (an image's build step), since
the 3-D ones take 10-50 s each on a first run."""


def build_datasets(log: Callable[[str], None] | None = None) -> dict[str, float]:
    """Simulate (or find in the cache) every dataset of :data:`DATASETS`.

    Returns
    -------
    dict
        Seconds per dataset call, by a label with its arguments.
    """
    from .sources import datasets

    out: dict[str, float] = {}
    for name, options in DATASETS:
        label = name + (f"({', '.join(f'{k}={v}' for k, v in options.items())})")
        t0 = time.perf_counter()
        getattr(datasets, name)(**options)
        out[label] = time.perf_counter() - t0
        if log:
            log(f"{out[label]:6.1f} s  dataset {label}")
    return out


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _writable(folder: str | None) -> bool:
    """Whether numba can store kernels under ``folder`` (its nearest existing parent
    is writable): else a helper's work would be lost."""
    if folder is None:
        return False
    p = Path(folder)
    while not p.exists() and p != p.parent:
        p = p.parent
    return os.access(p, os.W_OK)


@contextlib.contextmanager
def background(parts: Sequence[str] = LATE_2D) -> Iterator[subprocess.Popen | None]:
    """Compile ``parts`` in a helper process while the body runs; stop it at the end.

    Nothing starts (the context gives None) without numba, on one core, or when every
    part is compiled already. The helper runs at a lower priority, with no output,
    and is terminated when the body ends (numba writes its cache files whole, under a
    temporary name first, so a stopped helper leaves nothing half-written).
    """
    todo = [p for p in check_parts(parts) if not compiled(p)]
    if not HAVE_NUMBA or not todo or _cores() < 2 or not _writable(cache_root()):
        yield None
        return
    env = dict(os.environ)
    # the helper imports this very package, whatever its working folder holds
    root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", __name__, "--nice", "--parts", ",".join(todo)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
        )
    except OSError:  # no process may start here (a sandbox): the job compiles alone
        yield None
        return
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:  # pragma: no cover - a stuck helper
            proc.kill()
            proc.wait()


def add_command(sub: argparse._SubParsersAction) -> None:
    """The ``hyperseed-nb warmup`` sub-command."""
    p = sub.add_parser(
        "warmup",
        help="compile the numba kernels now (e.g. in an image's build step)",
        description="Compile (or load) the package's numba kernels on small fields, so "
        "the first real run starts warm. Parts: "
        + "; ".join(f"{k}: {v[1]}" for k, v in PARTS.items())
        + ".",
    )
    _options(p)


def _options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--parts",
        default=",".join(PARTS),
        help=f"comma-separated parts (default all: {','.join(PARTS)})",
    )
    p.add_argument(
        "--datasets",
        action="store_true",
        help="also simulate the built-in datasets the notebooks read into the cache",
    )
    p.add_argument("--nice", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("-q", "--quiet", action="store_true", help="no output")


def run(args: argparse.Namespace) -> int:
    """``hyperseed-nb warmup``: compile the parts, a line per part."""
    parts = check_parts([p.strip() for p in args.parts.split(",") if p.strip()])
    if args.nice and hasattr(os, "nice"):
        os.nice(5)  # a helper: the job it helps comes first
    log = None if args.quiet else print
    if not HAVE_NUMBA:
        if log:
            log("numba is not installed: nothing to compile (the kernels run as Python).")
        if args.datasets:
            build_datasets(log=log)
        return 0
    t0 = time.perf_counter()
    done = warm(parts, log=log, helper=args.nice)
    if args.datasets:
        build_datasets(log=log)
    if not args.quiet:
        print(
            f"{len(done)} of {len(parts)} parts in {time.perf_counter() - t0:.1f} s; cache: "
            f"{cache_root()}"
        )
    return 0


if __name__ == "__main__":  # the background helper
    _parser = argparse.ArgumentParser(prog="python -m hyperseed_nb.warmup")
    _options(_parser)
    sys.exit(run(_parser.parse_args()))
