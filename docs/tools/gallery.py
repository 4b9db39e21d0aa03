"""The notebook gallery's cards and the notebooks' thumbnails.

A notebook's thumbnail, ``docs/_static/thumbnails/<notebook>.png``, is its first picture
(or the one :data:`PICTURE` names) from the run of a docs build (the myst-nb cache in
``docs/_build/.jupyter_cache``). The build makes the thumbnails that are missing (a new
notebook's) when it reads the gallery's index, after the notebooks; commit them.
``python docs/tools/gallery.py`` writes them all again, after a build, when a first picture
changes. ``conf.py`` calls :func:`check`, so a notebook without a card or a thumbnail
fails the build.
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


def check(index: Path = DOCS / "gallery" / "index.md", *, thumbnails: bool = True) -> None:
    """Raise when a notebook has no card on the gallery page (or, with ``thumbnails``, no
    thumbnail)."""
    text = index.read_text()
    missing = [n for n in notebooks() if not (THUMBS / f"{n}.png").exists()]
    if thumbnails and missing:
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


def write_thumbnails(*, missing_only: bool = False) -> None:
    """Write every notebook's thumbnail (its first picture, WIDTH pixels wide), or only
    those that do not exist yet."""
    from PIL import Image, ImageOps

    THUMBS.mkdir(parents=True, exist_ok=True)
    for name in notebooks():
        if missing_only and (THUMBS / f"{name}.png").exists():
            continue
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
