"""``hyperseed-nb serve SOURCE``: the explorer as a web app, for people without Jupyter.

The app itself is :mod:`hyperseed_nb.widget.serve`; here are the command's options and
how a SOURCE becomes a field (a file, a built-in dataset's name, or a folder or glob of
snapshots).
"""

from __future__ import annotations

import argparse
import glob
import inspect
import secrets
from pathlib import Path
from typing import Any

from .errors import ParameterError
from .io.formats import FORMATS

EPILOG = """\
Share a field with someone without Jupyter:
  hyperseed-nb serve two_defect_disk            (a built-in dataset; or a file, a folder)
  hyperseed-nb serve 'run/snap_*.vti' --port 8081
It prints http://127.0.0.1:PORT/?token=...: open that URL (the token is required).
Over SSH: ssh -L 8080:127.0.0.1:8080 HOST, then open the URL here. On JupyterHub with
jupyter-server-proxy: open https://HUB/user/NAME/proxy/8080/?token=... .
--host 0.0.0.0 opens it to the network (the token is then the only protection).
"""

HELP = """\
Serve the explorer of a field as a web app (trame): the view and its controls, and a
time slider for a series. SOURCE is a field file (.nc .zarr .vti .vtr .vtk, open-Qmin
.txt), a built-in dataset (two_defect_disk, saturn_ring, ...: see hs.datasets), or a
folder or glob of snapshots (open-Qmin saves, VTK files).

It prints a URL with a random token: open it in a browser. A request without the
token gets 403 (the first visit sets a cookie, so reloads keep working). It listens on
127.0.0.1 only, unless --host says otherwise. Behind a proxy that strips a path prefix
(JupyterHub: open https://HUB/user/NAME/proxy/8080/?token=...) nothing more is needed;
for one that keeps the prefix, pass it as --prefix. Ctrl-C stops it (exit status 0).
"""


def add_command(sub: Any) -> None:
    """The ``serve`` sub-command."""
    p = sub.add_parser(
        "serve",
        help="the explorer as a web app (trame), with a token in its URL",
        description=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("source", help="a field file, a built-in dataset name, a folder or a glob")
    p.add_argument("--port", default="8080", help="TCP port (8080; 0 picks a free one)")
    p.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (127.0.0.1: this machine only)"
    )
    p.add_argument(
        "--prefix", default="/", help="URL path kept by a reverse proxy in front (default /)"
    )
    p.add_argument("--l-n", type=float, default=None, help="nematic correlation length")
    p.add_argument("--method", default=None, help="the initial seeding method (or glyphs)")


def builtin_datasets() -> tuple[str, ...]:
    """The names of the built-in datasets that need no arguments."""
    from .sources import datasets

    names = []
    for name, fn in vars(datasets).items():
        home = getattr(fn, "__module__", "")  # (the 3-D analytic lines come from lines3d)
        if name.startswith("_") or not inspect.isfunction(fn) or name == "simulate":
            continue
        if not home.startswith("hyperseed_nb.sources"):
            continue
        params = inspect.signature(fn).parameters.values()
        if all(p.default is not p.empty or p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL)
               for p in params):  # fmt: skip
            names.append(name)
    return tuple(sorted(names))


def open_source(source: str, *, l_n: float | None = None) -> Any:
    """The field a SOURCE names: a file, a folder or glob of snapshots, or a built-in
    dataset."""
    import hyperseed_nb as hs

    options = {} if l_n is None else {"l_n": l_n}
    p = Path(source)
    if p.exists() or any(c in source for c in "*?["):
        return hs.open(_series(p), **options)
    names = builtin_datasets()
    if source in names:
        if l_n is not None:
            raise ParameterError(f"--l-n: the built-in dataset {source} has its own l_n; drop it.")
        from .sources import datasets

        return getattr(datasets, source)()
    raise FileNotFoundError(
        f"{source} is neither a file or folder nor a built-in dataset ({', '.join(names)})."
    )


def _series(p: Path) -> Path:
    """A folder of VTK snapshots as the glob of its files; any other path as it is (an
    open-Qmin folder is read by hs.open)."""
    if not p.is_dir():
        return p
    for ext in FORMATS["vtk"]:
        if glob.glob(str(p / f"*{ext}")):
            return p / f"*{ext}"
    return p


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise ParameterError(f"--port takes a TCP port 0-65535 (0: any free one); got {text!r}.")
    return port


def run(args: argparse.Namespace) -> int:
    """``hyperseed-nb serve``: open SOURCE, print the URL, serve until Ctrl-C."""
    from .widget.serve import App

    port = _port(args.port)
    options = {} if args.method is None else {"method": args.method}
    try:
        ds = open_source(args.source, l_n=args.l_n)
        app = App(ds, token=secrets.token_urlsafe(24), prefix=args.prefix, title=args.source,
                  **options)  # fmt: skip
        return app.run(host=args.host, port=port)
    except KeyboardInterrupt:  # (Ctrl-C before the server took over the signal)
        print("hyperseed-nb serve: stopped.", flush=True)
        return 0
