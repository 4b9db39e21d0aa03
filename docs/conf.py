"""Sphinx configuration of the hyperseed_nb docs (pydata-sphinx-theme, myst-nb, numpydoc).

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html``. The notebooks of
``notebooks/`` are copied into ``docs/gallery/`` and executed by myst-nb with its cache
(``docs/_build/.jupyter_cache``): a notebook runs again only when its code changes.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import sphinx_autosummary_accessors

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))  # autodoc documents this tree, not another installed copy
# the kernels that execute the notebooks and code cells import this tree too
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]
)
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")

import hyperseed_nb  # noqa: E402


def _copy_notebooks() -> list[str]:
    """Copy ``notebooks/*.ipynb`` into ``docs/gallery/`` (only those that changed, so
    Sphinx re-reads only those) and drop copies whose notebook is gone."""
    src, dst = ROOT / "notebooks", DOCS / "gallery"
    names = sorted(p.name for p in src.glob("*.ipynb"))
    for name in names:
        a, b = src / name, dst / name
        if not b.exists() or a.read_bytes() != b.read_bytes():
            shutil.copy2(a, b)
    for old in dst.glob("*.ipynb"):
        if old.name not in names:
            old.unlink()
    return [n[: -len(".ipynb")] for n in names]


NOTEBOOKS = _copy_notebooks()
sys.path.insert(0, str(DOCS / "tools"))
import gallery  # noqa: E402

gallery.check(thumbnails=False)  # every notebook has a card (thumbnails: once executed)


def _read_gallery_last(app, env, docnames: list[str]) -> None:
    """Read the gallery's index after its notebooks: by then they have run, so a new
    notebook's thumbnail can be made from its first picture before the index shows it."""
    if "gallery/index" in docnames:
        docnames.remove("gallery/index")
        docnames.append("gallery/index")


def _gallery_thumbnails(app, docname: str, source: list[str]) -> None:
    if docname == "gallery/index":
        gallery.write_thumbnails(missing_only=True)
        gallery.check()


def setup(app):
    app.connect("env-before-read-docs", _read_gallery_last)
    app.connect("source-read", _gallery_thumbnails)


project = "hyperseed_nb"
author = "the hyperseed_nb authors"
copyright = "the hyperseed_nb authors, BSD-3-Clause"  # noqa: A001
version = release = hyperseed_nb.__version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinx_autosummary_accessors",
    "sphinx_design",
]
templates_path = ["_templates", sphinx_autosummary_accessors.templates_path]
exclude_patterns = ["_build", "tools", "**.ipynb_checkpoints", "jupyter_execute"]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"

# -- myst / myst-nb --------------------------------------------------------------
myst_enable_extensions = ["colon_fence", "dollarmath", "deflist"]
myst_heading_anchors = 3
nb_execution_mode = "cache"
nb_execution_cache_path = str(DOCS / "_build" / ".jupyter_cache")
nb_execution_timeout = 900
nb_execution_raise_on_error = True  # a notebook that fails fails the build
nb_execution_in_temp = True  # notebooks that write files write them in a temp folder
nb_execution_show_tb = True
# an explorer cell's kept copy (its interactive scene, text/html), not its widget (whose
# page would need a kernel or a CDN)
nb_mime_priority_overrides = [
    ("html", "application/vnd.jupyter.widget-view+json", None),
]
nb_ipywidgets_js = {}  # (so no page asks a CDN for the widget manager it does not use)
nb_merge_streams = True

# -- autodoc / autosummary / numpydoc ---------------------------------------------
autosummary_generate = True
autosummary_ignore_module_all = False  # a module page lists its __all__
autodoc_typehints = "none"  # numpydoc's Parameters say the types
autodoc_default_options = {"members": False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
# numpydoc validation of the sections a docstring has: every check, except those that
# demand a section many docstrings do not have (one-paragraph docstrings of small helpers
# are fine): ES01 extended summary, EX01 examples, SA01 see also, PR01 undocumented
# parameters, RT01 no Returns section, YD01 no Yields section; and three about layout, not
# content: GL02 closing quotes on their own line, SS05 a summary starting with an
# infinitive verb, SS06 a summary on one line; PR04 (a parameter without a type): the
# docstrings group parameters shared with another function as "x, y, z: as in
# from_arrays", which numpydoc reads as parameters without a type.
numpydoc_validation_checks = {
    "all",
    "ES01",
    "EX01",
    "SA01",
    "PR01",
    "RT01",
    "YD01",
    "GL02",
    "SS05",
    "SS06",
    "PR04",
}
numpydoc_validation_exclude = {r"\.__init__$", r"\._[a-z]"}

# -- HTML ------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = "hyperseed_nb"
html_static_path = ["_static"]
html_theme_options = {
    "navbar_align": "left",
    "show_toc_level": 2,
    "navigation_with_keys": False,
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
    "secondary_sidebar_items": ["page-toc"],
}
html_sidebars = {"index": [], "getting-started": [], "benchmarks": [], "changelog": []}
html_show_sourcelink = False
html_copy_source = False
nitpicky = False
suppress_warnings = ["mystnb.unknown_mime_type"]
