"""The ``hyperseed-nb`` command: ``demo``, ``render``, ``info``, ``track``, ``movie``,
``warmup`` and ``serve``.

Run ``hyperseed-nb <command> --help`` for the options of each.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

import hyperseed_nb as hs
from hyperseed_nb import cli_series, cli_serve, warmup
from hyperseed_nb._validation import check_window_size
from hyperseed_nb.errors import HyperseedError, ParameterError
from hyperseed_nb.evaluate import report
from hyperseed_nb.field.times import json_time, shown
from hyperseed_nb.pipeline import stages_of
from hyperseed_nb.render.plots import FILL_PANEL, PAPER_PANELS, field_figure
from hyperseed_nb.render.view import COLOR_BY, View, view_methods
from hyperseed_nb.sources import datasets

T = TypeVar("T")

CASES = ("uniform_disk", "two_defect_disk", "many_defect_square")
DEMO_PANELS = (*PAPER_PANELS, FILL_PANEL)


def progress(items: Iterable[T], *, total: int, desc: str, enabled: bool = True) -> Iterator[T]:
    """A progress bar on stderr (tqdm when installed, a counter otherwise)."""
    if not enabled:
        yield from items
        return
    try:
        from tqdm import tqdm
    except ImportError:
        for i, item in enumerate(items):
            print(f"\r{desc}: {i}/{total}", end="", file=sys.stderr, flush=True)
            yield item
        print(f"\r{desc}: {total}/{total}", file=sys.stderr)
        return
    yield from tqdm(items, total=total, desc=desc, file=sys.stderr, leave=False)


def _viz_available() -> bool:
    try:
        import matplotlib  # noqa: F401
        import pyvista  # noqa: F401
    except ImportError:
        return False
    return True


# ------------------------------------------------------------------ demo


def _demo(args: argparse.Namespace) -> int:
    t_start = time.perf_counter()
    out = Path(args.out)
    render = not args.no_render and _viz_available()
    if not args.no_render and not render:
        print("(pyvista/matplotlib missing: metrics only; pip install 'hyperseed-nb[viz]')")
    out.mkdir(parents=True, exist_ok=True)
    print(f"hyperseed_nb {hs.__version__}: the paper's three cases -> {out}/")
    # a first run compiles the kernels: the second core takes the stages needed last
    late = tuple(p for p in warmup.LATE_2D if render or p != "tubes")
    with warmup.background(late):
        cases, rows = _demo_cases(args, out, render)
    report.write_tables(rows, out)
    page = report.write_html(cases, rows, out / "index.html")
    print()
    print(report.format_table(rows))
    print(f"\nreport: {page}   tables: {out / 'metrics.csv'}, {out / 'metrics.json'}")
    print(f"done in {time.perf_counter() - t_start:.0f} s")
    return 0


def _demo_cases(args: argparse.Namespace, out: Path, render: bool) -> tuple[list, list]:
    """The demo's figures and report rows, case by case."""
    cases, rows = [], []
    for name in progress(CASES, total=len(CASES), desc="cases", enabled=not args.quiet):
        t0 = time.perf_counter()
        ds = getattr(datasets, name)().isel(t=-1)
        d = ds.hyperseed.defects()
        s = ds.hyperseed.summary()
        summary = (
            f"grid {s['shape']['x']}x{s['shape']['y']}, l_n = {s['l_n']:g}, mean S = "
            f"{s['S_mean']:.3f}, {len(d)} defects (charges: {_charges(d.charges)})"
        )
        figures = []
        if render:
            fig = f"{name}.png"
            hs.plot_comparison(ds, DEMO_PANELS, panel_size=args.panel, filename=out / fig)
            figures.append(
                ("glyphs | uniform | boundary | topological (paper) | topological + fill", fig)
            )
            tfig = f"{name}_template.png"
            _template_figure(ds, out / tfig)
            figures.append(("topological template over c_l: circles, edges, boundary", tfig))
        rows += [{"case": name, **r} for r in hs.pipeline.compare_methods(ds)]
        cases.append({"name": name, "summary": summary, "figures": figures})
        print(f"- {name}: {summary} [{time.perf_counter() - t0:.1f} s]")
    return cases, rows


def _charges(charges: Any) -> str:
    c = np.asarray(charges, float)
    if c.size == 0:
        return "none"
    vals, counts = np.unique(c, return_counts=True)
    return ", ".join(f"{n} x {v:+g}" for v, n in zip(vals, counts)) + f"; total {c.sum():+g}"


def _template_figure(ds: Any, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 5))
    try:
        hs.plot_template(ds.hyperseed.template(), ds, ax=ax)
        ax.set_title("template")
        fig.savefig(path, dpi=90, bbox_inches="tight")
    finally:
        plt.close(fig)


# ------------------------------------------------------------------ files


def _open(args: argparse.Namespace):
    options: dict[str, Any] = {}
    if args.l_n is not None:
        options["l_n"] = args.l_n
    if getattr(args, "spacing_lattice", None) is not None:
        options["lattice_spacing"] = args.spacing_lattice
    ds = hs.open(args.file, **options)
    if "z" in ds["Q"].dims:
        if args.z is not None:  # one plane through the 2-D pipeline; else the 3-D lines
            ds = hs.io.zslice(ds, index=args.z)
    elif args.z is not None:
        raise ParameterError(f"--z {args.z}: {args.file} holds a 2-D field (no z axis); drop --z.")
    return ds


def _snapshots(ds: Any, which: str) -> list[int]:
    nt = ds.sizes["t"] if "t" in ds["Q"].dims else 1
    if which == "all":
        return list(range(nt))
    try:
        k = int(which)
    except ValueError:
        raise ParameterError(f"--time takes a snapshot index or 'all'; got {which!r}") from None
    if not -nt <= k < nt:
        raise ParameterError(f"--time {k}: the file has {nt} snapshot(s) (indices 0..{nt - 1}).")
    return [k % nt]


def _info(args: argparse.Namespace) -> int:
    ds = _open(args)
    g = ds.hyperseed.context
    nt = g.n_times
    box = g.box
    info: dict[str, Any] = {
        "file": str(args.file),
        "grid": list(g.shape[::-1]),
        "x": [box[0], box[1]],
        "y": [box[2], box[3]],
        "grid_spacing": list(g.spacings),
        "l_n": g.l_n if g.l_n_given else None,
        "domain_fraction": float(np.mean(g.inside)),
        "z_slice": ds.attrs.get("z_slice"),
        "snapshots": [],
    }
    described = []
    for k in progress(range(nt), total=nt, desc="snapshots", enabled=nt > 1 and not args.json):
        snap = ds.isel(t=k) if g.has_time else ds
        d = snap.hyperseed.defects()
        info["snapshots"].append({"t": json_time(g.times[k]), **d.summary()})
        described.append(d.describe())
    if args.json:
        print(json.dumps(info, indent=1))
        return 0
    print(f"{info['file']}")
    axes = list(zip("xyz", box[::2], box[1::2]))[: len(g.shape)]
    ranges = ", ".join(f"{a} in [{lo:g}, {hi:g}]" for a, lo, hi in axes)
    print(f"  grid {' x '.join(str(v) for v in info['grid'])}, {ranges}, grid spacing {g.h:g}")
    ln = info["l_n"]
    print(f"  l_n = {ln:g}" if ln is not None else "  l_n not set (pass --l-n)")
    print(f"  domain: {info['domain_fraction']:.1%} of the grid")
    if info["z_slice"] is not None:
        print(f"  3-D lattice: the plane z = {info['z_slice']:g} (choose with --z)")
    for t, text in zip(g.times, described):
        head = f"  t = {shown(t)}: " if t is not None else "  "
        print(f"{head}{text}")
    return 0


def _render(args: argparse.Namespace) -> int:
    if not _viz_available():
        print("render needs pyvista and matplotlib: pip install 'hyperseed-nb[viz]'")
        return 2
    ds = _open(args)
    ks = _snapshots(ds, args.time)
    out = Path(args.output)
    if out.suffix and out.suffix.lower() != ".png":
        raise ParameterError(
            f"-o {out}: render writes PNG images; give a .png file, or a folder (no suffix)."
        )
    many = len(ks) > 1
    if many:
        folder = out if out.suffix.lower() != ".png" else out.parent
        stem = "frame" if out.suffix.lower() != ".png" else out.stem
        folder.mkdir(parents=True, exist_ok=True)
        targets = [folder / f"{stem}_{k:04d}.png" for k in ks]
    else:
        if out.suffix.lower() != ".png":
            out.mkdir(parents=True, exist_ok=True)
            out = out / "frame.png"
        out.parent.mkdir(parents=True, exist_ok=True)
        targets = [out]
    if many and (args.workers is not None or args.scheduler is not None):
        frames = cli_series.render_distributed(ds, folder, args)
        print(f"wrote {len(frames)} images on dask.distributed into {folder}/")
        return 0
    stages = stages_of(ds, what="render")  # prepared once for all snapshots
    view = View.of(
        method=args.method, fill=args.fill, spacing=args.spacing, color_by=args.color_by,
        show_template=args.template, **_volume_view(args), **_underlay(args),
    )  # fmt: skip
    for k, png in progress(
        zip(ks, targets), total=len(ks), desc="snapshots", enabled=many and not args.quiet
    ):
        fig = field_figure(stages, k, view, window_size=(args.size, args.size))
        fig.save(png)
        if args.vtk:
            _write_vtk(stages, fig, png.with_suffix(""))
        fig.close()
        if not many:
            print(f"wrote {png}")
    if many:
        print(f"wrote {len(targets)} images: {targets[0]} ... {targets[-1]}")
    return 0


def _underlay(args: argparse.Namespace) -> dict:
    """The picture under the lines: crossed polarisers (--pom THICKNESS) or LIC (--lic)."""
    if args.pom is not None and args.lic:
        raise ParameterError("--pom and --lic both draw under the lines; choose one.")
    if args.pom is not None:
        return {"underlay": "pom", "thickness": args.pom, "polarizer": args.polarizer}
    return {"underlay": "lic"} if args.lic else {}


def _volume_view(args: argparse.Namespace) -> dict:
    """The view options only a 3-D scene draws, where the command line set them."""
    given = {
        "isosurface": args.isosurface,
        "slices": None if args.slices else {},
        "region": None if args.region == "near-lines" else args.region,
        "near": args.near,
        "show_lines": None if args.hyperstreamlines else False,
    }
    return {k: v for k, v in given.items() if v is not None}


def _write_vtk(stages: Any, fig: Any, base: Path) -> None:
    """The drawn frame as files: the field snapshot, the defects, template and lines, and
    the meshes shown, exactly as rendered."""
    frame = fig.frames[0]
    snap = stages.ds.isel(t=frame.index) if stages.ctx.has_time else stages.ds
    d = frame.defects
    points = type(d).__name__ == "Defects"  # (disclination lines are written as lines)
    items: dict[str, Any] = {"field": snap, "defects" if points else "disclination_lines": d}
    if getattr(frame.template, "curves", None) is not None:
        items["template"] = frame.template
    if frame.lines is not None and len(frame.lines):
        items["lines"] = frame.lines
    # the meshes drawn from the stages' results (the outline and shading are not data)
    skip = {"defects", "template", "seeds", "outline", "out_of_plane"}
    items.update({k: m for k, m in fig.meshes.items() if k not in skip})
    folder = base.parent / f"{base.name}_vtk"
    paths = hs.io.write_vtk(items, folder)
    print(f"  VTK: {', '.join(p.name for p in paths)} in {folder}/")


# ------------------------------------------------------------------ parser


def _pixels(text: str) -> int:
    """An image side in pixels, 16 to 8192 (argparse reports anything else, status 2)."""
    try:
        return check_window_size((int(text), int(text)), name="size")[0]
    except (ValueError, HyperseedError) as e:
        raise argparse.ArgumentTypeError(f"expected whole pixels 16-8192; got {text!r}") from e


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``hyperseed-nb`` (each sub-command has ``--help``)."""
    parser = argparse.ArgumentParser(
        prog="hyperseed-nb",
        description="Topologically-informed hyperstreamline seeding for nematic Q-tensor fields.",
        epilog="Run 'hyperseed-nb <command> --help' for the options of a command.\n\n"
        + cli_serve.EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(
        dest="command", metavar="{demo,render,info,track,movie,warmup,serve}"
    )

    demo = sub.add_parser(
        "demo",
        help="the paper's three cases: figures, template, metrics and an HTML report",
        description="Render the paper's three cases (uniform disk, two defects in a disk, many "
        "defects in a square) as four panels each (glyphs, uniform, boundary, topological), "
        "draw their templates, measure every seeding method and write DIR/index.html.",
    )
    demo.add_argument("--out", default="hyperseed_demo", metavar="DIR", help="output folder")
    demo.add_argument("--panel", type=_pixels, default=400, help="panel size in pixels (400)")
    demo.add_argument("--no-render", action="store_true", help="metrics only, no figures")
    demo.add_argument("-q", "--quiet", action="store_true", help="no progress bar")

    def file_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("file", help="field file: .nc .zarr .vti .vtr .vtk, open-Qmin .txt/prefix")
        p.add_argument("--l-n", type=float, default=None, help="nematic correlation length")
        p.add_argument(
            "--lattice-spacing",
            dest="spacing_lattice",
            type=float,
            default=None,
            help="open-Qmin: lattice spacing (coordinates = spacing * site; default 1)",
        )
        p.add_argument(
            "--z",
            type=int,
            default=None,
            help="3-D files: take the z plane of this index through the 2-D pipeline "
            "(default: the whole lattice and its disclination lines)",
        )

    render = sub.add_parser(
        "render",
        help="render a file's field to PNG (and VTK files)",
        description="Render hyperstreamlines of a field file offscreen.",
    )
    file_options(render)
    render.add_argument("-o", "--output", required=True, help="PNG file, or a folder")
    render.add_argument("--spacing", type=float, default=None, help="l_s (default 2 l_n)")
    render.add_argument("--method", default="topological", choices=view_methods())
    render.add_argument(
        "--time", default="-1", metavar="T|all", help="snapshot index (default -1: the last) or all"
    )
    render.add_argument(
        "--fill",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="fill the gaps between the method's lines at spacing l_s (default: on for "
        "topological, off for the baselines; --no-fill gives the paper's method)",
    )
    render.add_argument("--color-by", default="lambda1", choices=COLOR_BY)
    render.add_argument("--template", action="store_true", help="draw the template too")
    render.add_argument("--size", type=_pixels, default=800, help="image size in pixels (800)")
    render.add_argument(
        "--vtk", action="store_true", help="also write field.vti, lines/tubes/... .vtp"
    )
    render.add_argument(
        "--isosurface", type=float, default=None, metavar="S", help="3-D: draw the surface S = S"
    )
    render.add_argument(
        "--hyperstreamlines",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="3-D: the hyperstreamlines placed from the disclination lines (default on)",
    )
    render.add_argument(
        "--region",
        default="near-lines",
        choices=("near-lines", "all"),
        help="3-D: where the hyperstreamlines go (default near-lines: within --near)",
    )
    render.add_argument(
        "--near", type=float, default=None, help="3-D: the near-lines distance (default 6 l_n)"
    )
    render.add_argument(
        "--slices",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="3-D: the three wall planes with their 2-D hyperstreamlines (default on)",
    )
    render.add_argument(
        "--pom", type=float, default=None, metavar="UM",
        help="draw the view between crossed polarisers under the lines: a sample this many "
        "micrometres thick (1.375: a half-wave film at 550 nm for n_e - n_o = 0.2)",
    )  # fmt: skip
    render.add_argument(
        "--polarizer", type=float, default=0.0, metavar="DEG",
        help="with --pom: the polariser's angle (the analyser crossed with it)",
    )  # fmt: skip
    render.add_argument("--lic", action="store_true", help="draw a LIC texture under the lines")
    render.add_argument("-q", "--quiet", action="store_true", help="no progress bar")

    info = sub.add_parser(
        "info",
        help="grid, l_n, defect count and charges per snapshot",
        description="Summarise a field file: grid, l_n, and the defects of every snapshot.",
    )
    file_options(info)
    info.add_argument("--json", action="store_true", help="print JSON")
    cli_series.add_commands(sub, file_options)
    warmup.add_command(sub)
    cli_serve.add_command(sub)
    cli_series.distributed_options(render)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hyperseed-nb`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.version:
        print(hs.__version__)
        return 0
    commands = {
        "demo": _demo,
        "render": _render,
        "info": _info,
        "track": lambda a: cli_series.track_command(_open(a), a),
        "movie": lambda a: cli_series.movie_command(_open(a), a),
        "warmup": warmup.run,
        "serve": cli_serve.run,
    }
    if args.command not in commands:
        parser.print_help()
        return 0
    try:
        return commands[args.command](args)
    except (HyperseedError, OSError) as e:  # (OSError: missing, unreadable, read-only)
        print(f"hyperseed-nb {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
