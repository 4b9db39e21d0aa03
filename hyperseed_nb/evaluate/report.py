"""The comparison report: the seeding methods measured on the same field.

:func:`compare_methods` traces each method's lines with the same pipeline the
figures use (so the pictures and the numbers come from the same lines) and
measures them with :mod:`hyperseed_nb.metrics`; :func:`write_html` writes a
self-contained page with the figures and the table.
"""

from __future__ import annotations

import csv
import html
import json
import os
from pathlib import Path
from typing import Any

from .metrics import METRICS

# the rows of the report: a label -> (method, fill)
VARIANTS = {
    "uniform": ("uniform", False),
    "boundary": ("boundary", False),
    "topological (paper)": ("topological", False),
    "topological + fill": ("topological", True),
    "evenly": ("evenly", False),
    "random": ("random", False),
}
REPORT_METHODS = ("uniform", "boundary", "topological (paper)", "topological + fill", "evenly")

_HEADERS = {
    "lines": ("lines", "{:d}"),
    "total_length": ("total length", "{:.2f}"),
    "coverage": ("coverage", "{:.3f}"),
    "coverage_half": ("coverage l_s/2", "{:.3f}"),
    "clutter": ("clutter", "{:.3f}"),
    "spacing_cv": ("spacing CV", "{:.3f}"),
    "mean_spacing": ("mean spacing / l_s", "{:.2f}"),
    "lines_in_cores": ("lines in cores", "{:d}"),
    "interior_ends": ("interior ends", "{:d}"),
    "alignment_error": ("alignment error", "{:.1e}"),
    "reversals": ("reversals", "{:d}"),
    "seconds": ("time s", "{:.2f}"),
}


def format_table(rows: list[dict[str, Any]], *, case_key: str | None = "case") -> str:
    """A plain-text table of report rows (for the terminal)."""
    cols = ([case_key] if case_key and rows and case_key in rows[0] else []) + ["method"]
    cols += [c for c in (*METRICS, "seconds") if rows and c in rows[0]]
    head = [c if c in ("case", "method") else _HEADERS[c][0] for c in cols]
    body = [[_fmt(r, c) for c in cols] for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]
    line = lambda cells: "  ".join(c.rjust(w) for c, w in zip(cells, widths))  # noqa: E731
    return "\n".join([line(head), line(["-" * w for w in widths])] + [line(b) for b in body])


def _fmt(row: dict[str, Any], col: str) -> str:
    v = row[col]
    if col in ("case", "method"):
        return str(v)
    if v != v:  # NaN
        return "n/a"
    return _HEADERS[col][1].format(int(v) if _HEADERS[col][1] == "{:d}" else v)


def write_tables(rows: list[dict[str, Any]], folder: str | os.PathLike) -> list[Path]:
    """``metrics.csv`` and ``metrics.json`` of report rows."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    keys = list(rows[0]) if rows else []
    with (out / "metrics.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    (out / "metrics.json").write_text(json.dumps(rows, indent=1, default=float))
    return [out / "metrics.csv", out / "metrics.json"]


def write_html(
    cases: list[dict[str, Any]],
    rows: list[dict[str, Any]],
    path: str | os.PathLike,
    *,
    title: str = "hyperseed_nb: topological seeding against the baselines",
) -> Path:
    """A self-contained report page.

    Parameters
    ----------
    cases : list of dict
        ``{"name", "summary" (str), "figures": [(caption, file name relative to the page)]}``.
    rows : list of dict
        Report rows with a ``"case"`` key (:func:`compare_methods` plus the case).
    """
    p = Path(path)
    esc = html.escape
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>{esc(title)}</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
        "img{max-width:100%;border:1px solid #ddd}table{border-collapse:collapse;"
        "font-size:90%}td,th{padding:3px 8px;border-bottom:1px solid #ddd;text-align:right}"
        "th{background:#f3f3f3}td:first-child,td:nth-child(2){text-align:left}"
        "tr.best td{font-weight:bold}</style></head><body>",
        f"<h1>{esc(title)}</h1>",
        "<p>Each case is rendered with the four methods of Fu &amp; Abukhdeir (tensor "
        "glyphs, uniform seeding, boundary seeding, topological seeding) and with "
        "hyperseed_nb's default, the topological lines first and the gaps filled at "
        "spacing l_s. The table measures the lines each placement draws at the same "
        "spacing l_s, with the evenly-spaced (Jobard-Lefer) placement as the classic "
        "reference.</p>",
        "<h2>Metrics</h2>",
        _html_table(rows),
        "<p><b>coverage</b>: fraction of the domain within l_s of a line (<b>coverage l_s/2</b>: "
        "within l_s/2). "
        "<b>clutter</b>: fraction of line length closer than l_s/4 to another line. "
        "<b>spacing CV</b>: coefficient of variation of the distance to the nearest other "
        "line. <b>interior ends</b>: line ends away from the boundary and the defects. "
        "<b>alignment error</b>: mean 1 - |t.n|. <b>reversals</b>: backward steps.</p>",
    ]
    for c in cases:
        parts.append(f"<h2>{esc(c['name'])}</h2><p>{esc(c.get('summary', ''))}</p>")
        for caption, fname in c.get("figures", []):
            parts.append(
                f"<figure><img src='{esc(str(fname))}' alt='{esc(caption)}'>"
                f"<figcaption>{esc(caption)}</figcaption></figure>"
            )
    parts.append("</body></html>")
    p.write_text("\n".join(parts))
    return p


def _html_table(rows: list[dict[str, Any]]) -> str:
    if not rows:
        return "<p>(no rows)</p>"
    cols = ["case", "method"] + [c for c in (*METRICS, "seconds") if c in rows[0]]
    head = "".join(
        f"<th>{html.escape(c if c in ('case', 'method') else _HEADERS[c][0])}</th>" for c in cols
    )
    body = []
    for r in rows:
        cls = " class='best'" if r["method"] == "topological + fill" else ""
        cells = "".join(f"<td>{html.escape(_fmt(r, c))}</td>" for c in cols)
        body.append(f"<tr{cls}>{cells}</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def __getattr__(name: str):
    if name == "compare_methods":
        raise AttributeError(
            "hs.report.compare_methods moved to hs.pipeline.compare_methods(ds, ...) (it runs "
            "the stages; this module only formats their rows)."
        )
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
