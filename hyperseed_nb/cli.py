"""The ``hyperseed-nb`` command."""

from __future__ import annotations

import argparse
import sys


def _demo(args: argparse.Namespace) -> int:
    import numpy as np

    import hyperseed_nb as hs
    from hyperseed_nb import datasets

    ds = datasets.analytic_defects([(0.3, 0.5), (0.7, 0.5)], [0.5, -0.5], n=args.n, core="biaxial")
    s = ds.hyperseed.summary()
    w = ds.hyperseed.westin()
    print(f"hyperseed_nb {hs.__version__}: analytic field with a +1/2 and a -1/2 defect")
    print(f"  grid {s['shape']['x']} x {s['shape']['y']}, dx = {s['dx']:.4g}, l_n = {s['l_n']}")
    print(
        f"  mean S = {s['S_mean']:.4f}, mean c_l = {s['c_l_mean']:.4f}, "
        f"max c_p = {s['c_p_max']:.4f}, mean c_s = {s['c_s_mean']:.4f}"
    )
    ij = np.unravel_index(np.argmax(w["c_p"].values), w["c_p"].shape)
    print(f"  most biaxial point at x = {float(ds.x[ij[1]]):.3f}, y = {float(ds.y[ij[0]]):.3f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hyperseed-nb`` console script."""
    parser = argparse.ArgumentParser(prog="hyperseed-nb", description=__doc__)
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(dest="command")
    demo = sub.add_parser("demo", help="run the pipeline on built-in data")
    demo.add_argument("--n", type=int, default=128, help="grid points per side")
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
