"""The notebook gallery's cards and the notebooks' thumbnails.

``python docs/tools/gallery.py`` writes ``docs/_static/thumbnails/<notebook>.png`` from the
first picture (or the one :data:`PICTURE` names) of each notebook executed by a docs build
(the myst-nb cache in ``docs/_build/.jupyter_cache``): run it after a build when a notebook
is added or its first picture changes, and commit the PNGs. ``conf.py`` calls
:func:`check`, so a notebook without a thumbnail or a card fails the build.
"""

from __future__ import annotations

import base64
import io
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
THUMBS = DOCS / "_static" / "thumbnails"
WIDTH = 360  # pixels: a card's picture
# which picture of a notebook is its thumbnail, where the first is not the best one
PICTURE = {"02_paper_figures": 4, "04_dynamics": 1}


def notebooks() -> list[str]:
    """The notebooks' names (without ``.ipynb``), in order."""
    return sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))


def check(index: Path = DOCS / "gallery" / "index.md") -> None:
    """Raise when a notebook has no thumbnail or no card on the gallery page."""
    text = index.read_text()
    missing = [n for n in notebooks() if not (THUMBS / f"{n}.png").exists()]
    if missing:
        raise RuntimeError(
            f"notebooks without a gallery thumbnail: {missing}. Build the docs once, then run "
            "python docs/tools/gallery.py and commit docs/_static/thumbnails/."
        )
    uncarded = [n for n in notebooks() if f":link: {n}\n" not in text]
    if uncarded:
        raise RuntimeError(
            f"notebooks without a card on docs/gallery/index.md: {uncarded}; add a "
            "grid-item-card for each (see the others)."
        )


def first_image(nb_path: Path, index: int = 0) -> bytes | None:
    """The first (or the ``index``-th) image/png output of an executed notebook, from the
    myst-nb cache."""
    import nbformat
    from jupyter_cache import get_cache

    cache = get_cache(DOCS / "_build" / ".jupyter_cache")
    # the cached run of the notebook's current code (KeyError: not executed since it changed)
    record = cache.match_cache_notebook(nbformat.read(nb_path, as_version=4))
    nb = cache.get_cache_bundle(record.pk).nb
    pngs = [
        out["data"]["image/png"]
        for cell in nb.cells
        for out in cell.get("outputs", [])
        if "image/png" in out.get("data", {})
    ]
    return base64.b64decode(pngs[index]) if len(pngs) > index else None


def write_thumbnails() -> None:
    """Write every notebook's thumbnail (its first picture, WIDTH pixels wide)."""
    from PIL import Image, ImageOps

    THUMBS.mkdir(parents=True, exist_ok=True)
    for name in notebooks():
        try:
            data = first_image(DOCS / "gallery" / f"{name}.ipynb", PICTURE.get(name, 0))
        except KeyError:
            print(f"{name}: not executed yet (build the docs first)", file=sys.stderr)
            continue
        if data is None:
            print(f"{name}: no picture in its outputs", file=sys.stderr)
            continue
        im = Image.open(io.BytesIO(data)).convert("RGB")
        im = ImageOps.pad(im, (WIDTH, WIDTH * 3 // 4), color="white")  # every card alike
        im.save(THUMBS / f"{name}.png", optimize=True)
        print(f"{name}: {im.size[0]}x{im.size[1]}")


if __name__ == "__main__":
    write_thumbnails()
