"""Check a built site: no broken local link, nothing loaded from the network, basic a11y.

:func:`check_site` parses every HTML page and returns a list of problems (empty when the
site is sound): a local ``href``/``src`` whose file is missing (anchors included: ``#id`` must
exist in the target page), a resource (``<img>``, ``<script>``, ``<link>``, ``srcset``,
``url()`` in CSS) that is not a file of the site, an ``<img>`` without alt text, a
``<table>`` without header cells. Links to other web sites (``<a href="https://...">``) are
navigation, not resources, and are allowed.
"""

from __future__ import annotations

import re
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

__all__ = ["check_site"]


class _Page(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.links, self.resources, self.ids = [], [], set()
        self.img_without_alt = 0
        self.tables = 0
        self.tables_with_th = 0
        self._in_table = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "a" and a.get("href"):
            self.links.append(a["href"])
        if tag in ("img", "script", "iframe", "source", "audio", "video", "embed") and a.get("src"):
            self.resources.append(a["src"])
        if tag == "link" and a.get("href"):
            self.resources.append(a["href"])
        if a.get("srcset"):
            self.resources += [p.strip().split()[0] for p in a["srcset"].split(",") if p.strip()]
        if tag == "img" and not (a.get("alt") or "").strip():
            self.img_without_alt += 1
        if tag == "table":
            self.tables += 1
            self._in_table.append(False)
        if tag == "th" and self._in_table and not self._in_table[-1]:
            self._in_table[-1] = True
            self.tables_with_th += 1
        if a.get("style") and "url(" in a["style"]:
            self.resources += re.findall(r"url\(['\"]?([^'\")]+)", a["style"])

    def handle_endtag(self, tag):
        if tag == "table" and self._in_table:
            self._in_table.pop()


def _external(url):
    parts = urlsplit(url)
    return bool(parts.scheme and parts.scheme not in ("file",)) or url.startswith("//")


def check_site(root) -> list:
    """Problems of the site in ``root`` (strings naming the page and the link); empty if none."""
    root = Path(root).resolve()
    pages = {p: _parse(p) for p in root.rglob("*.html")}
    problems = []
    for path, page in pages.items():
        rel = path.relative_to(root)
        for url in page.resources:
            if _external(url) or url.startswith("data:"):
                problems.append(f"{rel}: resource from outside the site: {url}")
                continue
            if not _target(path, url).is_file():
                problems.append(f"{rel}: missing resource {url}")
        for url in page.links:
            if url.startswith("mailto:") or (_external(url) and urlsplit(url).scheme in
                                             ("http", "https")):
                continue
            if _external(url):
                problems.append(f"{rel}: link with scheme: {url}")
                continue
            target = _target(path, url) if urlsplit(url).path else path
            if not target.exists():
                problems.append(f"{rel}: broken link {url}")
                continue
            frag = urlsplit(url).fragment
            if frag and target.suffix == ".html":
                ids = pages[target.resolve()].ids if target.resolve() in pages else set()
                if frag not in ids:
                    problems.append(f"{rel}: broken anchor {url}")
        if page.img_without_alt:
            problems.append(f"{rel}: {page.img_without_alt} image(s) without alt text")
        if page.tables != page.tables_with_th:
            problems.append(f"{rel}: {page.tables - page.tables_with_th} table(s) without headers")
    for css in root.rglob("*.css"):
        for url in re.findall(r"url\(['\"]?([^'\")]+)", css.read_text()):
            if _external(url) or not _target(css, url).is_file():
                problems.append(f"{css.relative_to(root)}: resource {url}")
        if "@import" in css.read_text():
            problems.append(f"{css.relative_to(root)}: @import")
    for js in root.rglob("*.js"):
        text = js.read_text()
        if re.search(r"https?://|fetch\(|XMLHttpRequest|import\(", text):
            problems.append(f"{js.relative_to(root)}: may load from the network")
    return problems


def _parse(path):
    page = _Page()
    page.feed(Path(path).read_text(encoding="utf-8"))
    return page


def _target(page_path, url):
    return (page_path.parent / unquote(urlsplit(url).path)).resolve()
