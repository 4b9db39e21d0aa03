"""Check every local link of the built site, without the network.

``python docs/tools/check_links.py docs/_build/html`` reads every ``.html`` file, takes
each ``href`` and ``src`` that is not an external URL (no scheme such as ``https:``), and
checks that the file it names exists under the site and, for ``page.html#anchor``, that
the page has an element with that ``id``. External links are not fetched (CI has no
network); Sphinx's ``linkcheck`` builder checks those where there is one.
Exits 1 and lists the broken links when there are any.
"""

from __future__ import annotations

import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit


class _Links(HTMLParser):
    """The hrefs, srcs and ids of one page."""

    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if value is None:
                continue
            if name in ("href", "src"):
                self.links.append(value)
            elif name in ("id", "name"):
                self.ids.add(value)


def _parse(path: Path, cache: dict[Path, _Links]) -> _Links:
    if path not in cache:
        parser = _Links()
        parser.feed(path.read_text(encoding="utf-8", errors="replace"))
        cache[path] = parser
    return cache[path]


def broken_links(site: Path) -> list[str]:
    """``"page: link (why)"`` for every local link of ``site`` that leads nowhere."""
    site = site.resolve()
    cache: dict[Path, _Links] = {}
    out = []
    for page in sorted(site.rglob("*.html")):
        if page.relative_to(site).parts[0] == "_static":
            continue  # the theme's templates copied as they are, not pages
        for link in _parse(page, cache).links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith(("mailto:", "javascript:")):
                continue  # external: not fetched here
            target = page if not parts.path else (page.parent / unquote(parts.path)).resolve()
            if target.is_dir():
                target = target / "index.html"
            where = f"{page.relative_to(site)}: {link}"
            if not target.is_relative_to(site):
                out.append(f"{where} (outside the site)")
            elif not target.exists():
                out.append(f"{where} (no such file)")
            elif parts.fragment and target.suffix == ".html":
                if unquote(parts.fragment) not in _parse(target, cache).ids:
                    out.append(f"{where} (no anchor #{parts.fragment})")
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 1 or not Path(argv[0]).is_dir():
        print("usage: python docs/tools/check_links.py BUILT_HTML_FOLDER", file=sys.stderr)
        return 2
    bad = broken_links(Path(argv[0]))
    pages = sum(1 for p in Path(argv[0]).rglob("*.html") if "_static" not in p.parts)
    for line in bad:
        print(line)
    print(f"{len(bad)} broken local links in {pages} pages", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
