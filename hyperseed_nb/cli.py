"""The ``hyperseed-nb`` command."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def _demo(args: argparse.Namespace) -> int:
    import hyperseed_nb as hs
    from hyperseed_nb import datasets

    print(f"hyperseed_nb {hs.__version__}: the paper's three cases")
    cases = {
        "uniform_disk": datasets.uniform_disk,
        "two_defect_disk": datasets.two_defect_disk,
        "many_defect_square": datasets.many_defect_square,
    }
    out = Path(args.out)
    render = not args.no_render
    if render:
        try:
            import pyvista  # noqa: F401
        except ImportError:
            print("  (pyvista is not installed: summaries only; pip install 'hyperseed-nb[viz]')")
            render = False
    if render:
        out.mkdir(parents=True, exist_ok=True)
    for name, make in cases.items():
        t0 = time.perf_counter()
        ds = make().isel(t=-1)
        s = ds.hyperseed.summary()
        d = ds.hyperseed.defects()
        seeds = ds.hyperseed.seeds(2 * ds.attrs["l_n"])
        lines = ds.hyperseed.hyperstreamlines(seeds)
        print(
            f"- {name}: grid {s['shape']['x']}x{s['shape']['y']}, l_n = {s['l_n']:g}, "
            f"mean S = {s['S_mean']:.3f}, {len(d)} defects (total charge {d.total_charge:+g}), "
            f"{len(seeds)} topological seeds, {len(lines)} lines "
            f"[{time.perf_counter() - t0:.1f} s]"
        )
        if render:
            path = out / f"{name}.png"
            hs.plot_comparison(ds, panel_size=args.panel, filename=path)
            print(f"  figure (glyphs | uniform | boundary | topological): {path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hyperseed-nb`` console script."""
    parser = argparse.ArgumentParser(prog="hyperseed-nb", description=__doc__)
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(dest="command")
    demo = sub.add_parser("demo", help="the paper's three cases: analysis and figures")
    demo.add_argument("--out", default="hyperseed_demo", help="folder for the figures")
    demo.add_argument("--panel", type=int, default=400, help="panel size in pixels")
    demo.add_argument("--no-render", action="store_true", help="summaries only, no figures")
    args = parser.parse_args(argv)
    if args.version:
        import hyperseed_nb

        print(hyperseed_nb.__version__)
        return 0
    if args.command == "demo":
        return _demo(args)
    parser.print_help()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
