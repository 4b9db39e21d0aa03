"""The ``hyperseed-nb`` commands for series of snapshots: track, movie, and distributed
rendering (``render --workers N`` / ``--scheduler ADDRESS``)."""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .batch import frames_to_movie, process
from .errors import ParameterError


def add_commands(sub: Any, file_options: Callable[[argparse.ArgumentParser], None]) -> None:
    """The ``track`` and ``movie`` sub-commands."""
    track = sub.add_parser(
        "track",
        help="defect trajectories through time, to CSV",
        description="Link the defects (3-D: the lines) of every snapshot into trajectories; "
        "write them to CSV, the events (creation, annihilation, collapse) beside them.",
    )
    file_options(track)
    track.add_argument("-o", "--output", required=True, help="CSV file of the trajectories")
    track.add_argument("--max-distance", type=float, default=None, help="largest step")
    movie = sub.add_parser(
        "movie",
        help="a movie of every snapshot (MP4 through imageio-ffmpeg, else GIF)",
        description="Render every snapshot and join the frames into a movie.",
    )
    file_options(movie)
    movie.add_argument("-o", "--output", required=True, help="run.mp4 or run.gif")
    movie.add_argument("--fps", type=float, default=4.0, help="frames per second (4)")
    movie.add_argument(
        "--pom", type=float, default=None, metavar="UM",
        help="a movie of the view between crossed polarisers of a sample this many "
        "micrometres thick, instead of the lines",
    )  # fmt: skip
    movie.add_argument(
        "--polarizer",
        type=float,
        default=0.0,
        metavar="DEG",
        help="with --pom: the polariser's angle (the analyser crossed)",
    )
    movie.add_argument("--color", action="store_true", help="with --pom: Michel-Levy colours")
    distributed_options(movie)


def distributed_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, default=None, help="render on a LocalCluster of N")
    p.add_argument("--scheduler", default=None, help="render on this dask scheduler address")


def _client(args: argparse.Namespace):
    if args.scheduler is None:
        return None
    from distributed import Client

    return Client(args.scheduler)


def render_distributed(ds: Any, folder: Path, args: argparse.Namespace) -> list[Path]:
    """Every snapshot to ``folder/frame_<k>.png`` on dask.distributed."""
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers must be >= 1; got {args.workers}.")
    client = _client(args)
    try:
        process(ds, steps=("render",), client=client, workers=args.workers, out=folder,
                progress=not getattr(args, "quiet", False))  # fmt: skip
    finally:
        if client is not None:
            client.close()
    return sorted(folder.glob("frame_*.png"))


def track_command(ds: Any, args: argparse.Namespace) -> int:
    out = Path(args.output)
    if out.suffix.lower() != ".csv":
        raise ParameterError(f"-o {out}: track writes CSV; give a .csv file.")
    tracks = ds.hyperseed.track(max_distance=args.max_distance)
    out.parent.mkdir(parents=True, exist_ok=True)
    tracks.table.to_csv(out, index=False)
    events = out.with_name(out.stem + "_events.csv")
    tracks.events.to_csv(events, index=False)
    nu, _ = tracks.coarsening()
    print(f"wrote {out} ({tracks.n_trajectories} trajectories) and {events}")
    print(f"  {tracks!r}; coarsening exponent {nu:.2f}")
    return 0


def movie_command(ds: Any, args: argparse.Namespace) -> int:
    out = Path(args.output)
    if out.is_dir():
        raise ParameterError(
            f"-o {out} is a folder; give the movie's file name, e.g. {out}/run.mp4."
        )
    if out.suffix.lower() not in (".mp4", ".gif"):
        raise ParameterError(f"-o {out}: a movie is .mp4 or .gif.")
    with tempfile.TemporaryDirectory() as tmp:
        if getattr(args, "pom", None) is not None:
            frames = _pom_frames(ds, Path(tmp), args)
        else:
            frames = render_distributed(ds, Path(tmp), args)
        out.parent.mkdir(parents=True, exist_ok=True)
        try:
            path = frames_to_movie(frames, out, fps=args.fps)
        except (OSError, ValueError, RuntimeError) as e:  # (imageio's, for a bad target)
            raise OSError(f"could not write {out}: {e}") from e
    if not path.is_file() or path.stat().st_size == 0:
        raise OSError(f"{path} was not written (check the folder's permissions and space).")
    print(f"wrote {path} ({len(frames)} frames)")
    return 0


def _pom_frames(ds: Any, folder: Path, args: argparse.Namespace) -> list[Path]:
    """Every snapshot's crossed-polariser picture as a PNG (dark outside the sample)."""
    import numpy as np

    from ._validation import require

    imageio = require("imageio.v2", extra="batch", purpose="Movies")
    pom = ds.hyperseed.pom(args.pom, polarizer=args.polarizer,
                           analyzer=args.polarizer + 90.0, color=args.color)  # fmt: skip
    stack = pom.values if "t" in pom.dims else pom.values[None]
    frames = []
    for k, img in enumerate(stack):
        px = (255 * np.clip(np.nan_to_num(img[::-1], nan=0.0), 0.0, 1.0)).astype(np.uint8)
        path = folder / f"frame_{k:04d}.png"
        imageio.imwrite(path, px)  # (rows flipped: y up, as the figures draw it)
        frames.append(path)
    return frames
