"""A small Markdown reader for slewbench's own reports (REPORT.md, the studies' tables).

It knows what those files use and nothing more: ATX headings, paragraphs, pipe tables (with
``\\|`` inside cells and the alignment row), fenced code, bullet and numbered lists, images,
links, inline code, bold and italic, and HTML comments (dropped). Everything else is text,
escaped. ``link`` maps every link and image target (e.g. a figure path to its copy in the
site, a ``.md`` file to its page); a target it returns ``None`` for is shown as text.
"""

from __future__ import annotations

import re

from .layout import esc, table

__all__ = ["to_html", "verdict_class"]

_VERDICTS = {"holds": "verdict-holds", "holds partly": "verdict-partly",
             "fails": "verdict-fails", "not reproduced": "verdict-fails"}


def verdict_class(text):
    """The CSS class of a verdict cell (``holds``, ``holds partly``, ``fails``, ...)."""
    return _VERDICTS.get(re.sub(r"[*_`]", "", text).strip().lower())


_CODE = re.compile(r"`([^`]+)`")
_IMG = re.compile(r"!\[([^\]]*)\]\(([^)\s]+)\)")
_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
_BOLD = re.compile(r"\*\*(.+?)\*\*")
_ITAL = re.compile(r"(?<![\w*])\*(?!\s)(.+?)(?<!\s)\*(?![\w*])")


def _inline(text, link):
    """Inline Markdown of one line or cell: code spans first (their content stays literal)."""
    spans = []

    def keep(html_text):
        spans.append(html_text)
        return f"\x00{len(spans) - 1}\x00"

    text = _CODE.sub(lambda m: keep(f"<code>{esc(m.group(1))}</code>"), text)

    def image(m):
        target = link(m.group(2))
        if target is None:
            return keep(esc(m.group(1)))
        return keep(f'<img src="{esc(target)}" alt="{esc(m.group(1) or m.group(2))}">')

    def anchor(m):
        target = link(m.group(2))
        label = esc(m.group(1))
        return keep(label if target is None else f'<a href="{esc(target)}">{label}</a>')

    text = _IMG.sub(image, text)
    text = _LINK.sub(anchor, text)
    text = esc(text)
    text = _BOLD.sub(r"<strong>\1</strong>", text)
    text = _ITAL.sub(r"<em>\1</em>", text)
    return re.sub("\x00(\\d+)\x00", lambda m: spans[int(m.group(1))], text)


def _cells(line):
    line = line.strip()
    if line.startswith("|"):
        line = line[1:]
    if line.endswith("|") and not line.endswith("\\|"):
        line = line[:-1]
    parts = re.split(r"(?<!\\)\|", line)
    return [p.strip().replace("\\|", "|") for p in parts]


def _is_rule(line):
    return bool(re.fullmatch(r"\s*\|?\s*:?-{2,}:?\s*(\|\s*:?-{2,}:?\s*)*\|?\s*", line))


def _table(lines, link):
    from .layout import cell

    headers = _cells(lines[0])
    aligns = _cells(lines[1])
    numeric = {i for i, a in enumerate(aligns) if a.endswith(":") and not a.startswith(":")}
    rows = []
    for line in lines[2:]:
        values = _cells(line)
        values += [""] * (len(headers) - len(values))
        row = []
        for v in values[:len(headers)]:
            row.append(cell(_inline(v, link), raw=True, cls=verdict_class(v),
                            sort=re.sub(r"[*`]", "", v) if ("`" in v or "*" in v) else None))
        rows.append(row)
    return table([re.sub(r"[*`]", "", h) for h in headers], rows, numeric=numeric,
                 sortable=len(rows) > 2)


def to_html(text, link=lambda target: target, heading_offset=0):
    """HTML of a Markdown document. ``heading_offset`` demotes headings (1: ``#`` is ``<h2>``)."""
    text = re.sub(r"<!--.*?-->", "", text, flags=re.S)
    lines = text.splitlines()
    out = []
    i = 0
    para = []

    def flush():
        if para:
            out.append("<p>" + " ".join(_inline(p, link) for p in para) + "</p>")
            para.clear()

    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        if stripped.startswith("```"):
            flush()
            j = i + 1
            while j < len(lines) and not lines[j].strip().startswith("```"):
                j += 1
            out.append("<pre><code>" + esc("\n".join(lines[i + 1:j])) + "</code></pre>")
            i = j + 1
            continue
        m = re.match(r"(#{1,6})\s+(.*)", stripped)
        if m:
            flush()
            level = min(6, len(m.group(1)) + heading_offset)
            title = m.group(2).strip()
            ident = re.sub(r"[^a-z0-9]+", "-", re.sub(r"[*`]", "", title).lower()).strip("-")
            out.append(f'<h{level} id="{esc(ident)}">{_inline(title, link)}</h{level}>')
            i += 1
            continue
        if stripped.startswith("|") and i + 1 < len(lines) and _is_rule(lines[i + 1]):
            flush()
            j = i + 2
            while j < len(lines) and lines[j].strip().startswith("|"):
                j += 1
            out.append(_table(lines[i:j], link))
            i = j
            continue
        m = re.match(r"\s*([-*]|\d+[.)])\s+(.*)", line)
        if m and not stripped.startswith("**"):
            flush()
            ordered = m.group(1)[0].isdigit()
            items = []
            j = i
            while j < len(lines):
                mm = re.match(r"\s*([-*]|\d+[.)])\s+(.*)", lines[j])
                if mm:
                    items.append(mm.group(2))
                elif lines[j].strip() and lines[j].startswith((" ", "\t")) and items:
                    items[-1] += " " + lines[j].strip()
                else:
                    break
                j += 1
            tag = "ol" if ordered else "ul"
            out.append(f"<{tag}>" + "".join(f"<li>{_inline(x, link)}</li>" for x in items)
                       + f"</{tag}>")
            i = j
            continue
        if not stripped:
            flush()
        elif re.fullmatch(r"-{3,}|\*{3,}", stripped):
            flush()
            out.append("<hr>")
        else:
            para.append(stripped)
        i += 1
    flush()
    return _figures("\n".join(out))


_FIG = re.compile(r'<p>(<img src="([^"]*)" alt="([^"]*)">)</p>\n<p>(.*?)</p>', re.S)
_LONE = re.compile(r'<p>(<img src="([^"]*)" alt="([^"]*)">)</p>')


def _figures(html_text):
    """An image alone in its paragraph becomes a ``<figure>``; the paragraph after it, when it
    starts with the figure's name in italics (REPORT.md's captions), is its caption and alt."""
    def merge(m):
        src, alt, caption = m.group(2), m.group(3), m.group(4)
        if not caption.startswith("<em>"):
            return m.group(0).replace(m.group(1), _fig(src, alt, None), 1)
        plain = re.sub(r"<[^>]+>", "", caption)
        return _fig(src, plain if len(plain) < 400 else plain[:397] + "...", caption)

    html_text = _FIG.sub(merge, html_text)
    return _LONE.sub(lambda m: _fig(m.group(2), m.group(3), None), html_text)


def _fig(src, alt, caption):
    from html import unescape

    from .layout import figure

    return figure(unescape(src), unescape(alt), caption)
