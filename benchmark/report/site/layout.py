"""HTML building blocks: escaping, number cells, tables, figures and the page frame.

Every page is one self-contained HTML5 document that links only files inside the site
(``assets/style.css``, ``assets/site.js``, its images); nothing is loaded from the network.
Links are relative, so the site opens from ``file://`` as from any static host. Sortable
tables carry ``class="sortable"``; each header is a ``<button>`` (keyboard reachable) and the
cells carry ``data-v`` with the value to sort by when the text is not it (``+3.0%``).
"""

from __future__ import annotations

import html
import json
import math

__all__ = ["esc", "fmt_pct", "fmt_sci", "fmt_num", "cell", "table", "figure", "page", "slug"]


def esc(text) -> str:
    return html.escape("" if text is None else str(text), quote=True)


def slug(name) -> str:
    """A file name for a law or case name (letters, digits, ``-``, ``_``, ``.``)."""
    out = "".join(c if (c.isalnum() or c in "-_.") else "_" for c in str(name))
    return out.strip(".") or "_"


def _finite(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def fmt_pct(value, digits=3) -> str:
    """A relative value as a signed percentage (``+3.00%``, ``+57.8%``, ``+1594%``,
    ``+4.3e-12%``); ``-`` when absent."""
    if not _finite(value):
        return "-"
    v = 100.0 * value
    a = abs(v)
    if v == 0:
        return "0%"
    if a >= 100:
        return f"{v:+.0f}%"
    if a >= 10:
        return f"{v:+.1f}%"
    if a >= 0.01:
        return f"{v:+.2f}%"
    return f"{v:+.1e}%"


def fmt_sci(value, digits=2) -> str:
    if not _finite(value):
        return "-"
    if value == 0:
        return "0"
    if 1e-3 <= abs(value) < 1e4:
        return f"{value:.{digits + 1}g}"
    return f"{value:.{digits}e}"


def fmt_num(value, digits=6) -> str:
    if not _finite(value):
        return "-" if value is None else esc(value)
    return f"{value:.{digits}g}"


def cell(text, sort=None, raw=False, cls=None) -> dict:
    """A table cell: ``text`` (escaped unless ``raw``), optional sort key and CSS class."""
    return {"html": text if raw else esc(text), "sort": sort, "cls": cls}


def _td(value, numeric):
    if not isinstance(value, dict):
        value = cell(value)
    attrs = ""
    if value.get("sort") is not None:
        key = value["sort"]
        if isinstance(key, float) and not math.isfinite(key):
            key = ""
        attrs += f' data-v="{esc(key)}"'
    classes = [c for c in (value.get("cls"), "num" if numeric else None) if c]
    if classes:
        attrs += f' class="{" ".join(classes)}"'
    return f"<td{attrs}>{value['html']}</td>"


def table(headers, rows, numeric=(), sortable=True, caption=None, first_is_header=False,
          table_id=None) -> str:
    """An HTML table: ``headers`` (str), ``rows`` (lists of str or :func:`cell` dicts).

    ``numeric`` holds the indices of right-aligned, numerically sorted columns; with
    ``first_is_header`` the first cell of each row is a row header (``<th scope="row">``).
    """
    numeric = set(numeric)
    cls = ' class="sortable"' if sortable and len(rows) > 1 else ""
    ident = f' id="{esc(table_id)}"' if table_id else ""
    out = [f'<div class="table-wrap"><table{cls}{ident}>']
    if caption:
        out.append(f"<caption>{esc(caption)}</caption>")
    ths = []
    for i, h in enumerate(headers):
        kind = ' data-type="num"' if i in numeric else ""
        inner = (f'<button type="button">{esc(h)}<span class="arrow" aria-hidden="true">'
                 f'</span></button>') if cls else esc(h)
        ths.append(f'<th scope="col"{kind}>{inner}</th>')
    out.append("<thead><tr>" + "".join(ths) + "</tr></thead><tbody>")
    for row in rows:
        tds = []
        for i, v in enumerate(row):
            if i == 0 and first_is_header:
                v = v if isinstance(v, dict) else cell(v)
                sort = f' data-v="{esc(v["sort"])}"' if v.get("sort") is not None else ""
                tds.append(f'<th scope="row"{sort}>{v["html"]}</th>')
            else:
                tds.append(_td(v, i in numeric))
        out.append("<tr>" + "".join(tds) + "</tr>")
    out.append("</tbody></table></div>")
    return "\n".join(out)


def figure(src, alt, caption=None, width=None, height=None) -> str:
    """An image with its alt text (required) and an optional caption."""
    if not alt:
        raise ValueError(f"figure {src}: alt text is required")
    size = (f' width="{int(width)}" height="{int(height)}"'
            if width and height else "")
    cap = f"<figcaption>{caption}</figcaption>" if caption else ""
    return (f'<figure><a href="{esc(src)}"><img src="{esc(src)}" alt="{esc(alt)}"{size} '
            f'loading="lazy"></a>{cap}</figure>')


_NAV = (("index.html", "Leaderboard", "leaderboard"), ("laws/index.html", "Laws", "laws"),
        ("cases/index.html", "Cases", "cases"), ("paper/index.html", "Paper", "paper"),
        ("studies/index.html", "Studies", "studies"), ("about.html", "About", "about"))


def page(title, body, root="", active=None, footer=None, nav=None, description=None) -> str:
    """A whole HTML document.

    Parameters
    ----------
    title : str
        The ``<title>`` and the ``<h1>``.
    body : str
        HTML of the main content.
    root : str
        Relative path from this page to the site root (``""`` or ``"../"``).
    active : str, optional
        The navigation entry to mark as current.
    footer : dict
        Provenance (see :func:`footer_html`).
    nav : set, optional
        The navigation entries that exist (default all).
    """
    links = []
    for href, label, key in _NAV:
        if nav is not None and key not in nav:
            continue
        current = ' aria-current="page"' if key == active else ""
        links.append(f'<a href="{root}{href}"{current}>{label}</a>')
    meta = f'<meta name="description" content="{esc(description)}">' if description else ""
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{esc(title)} · slewbench</title>
{meta}
<link rel="stylesheet" href="{root}assets/style.css">
<script src="{root}assets/site.js" defer></script>
</head>
<body>
<a class="skip" href="#main">Skip to content</a>
<header class="top"><a class="brand" href="{root}index.html">slewbench</a>
<nav aria-label="site">{" ".join(links)}</nav></header>
<main id="main">
<h1>{esc(title)}</h1>
{body}
</main>
{footer_html(footer or {})}
</body>
</html>
"""


def footer_html(prov) -> str:
    """The provenance footer: site builder and result versions, commits, options, case hashes."""
    parts = []
    builder = prov.get("builder") or {}
    if builder:
        parts.append(f"Site built by slewbench {esc(builder.get('version'))} "
                     f"(git <code>{esc(builder.get('git_commit'))}</code>) from the results "
                     "below.")
    for src in prov.get("sources") or []:
        line = (f"{esc(src.get('kind'))} <code>{esc(src.get('path'))}</code>: slewbench "
                f"{esc(src.get('version') or '?')}, git <code>"
                f"{esc(src.get('git_commit') or '?')}</code>")
        if src.get("options_sha256"):
            line += f", options sha256 <code>{esc(src['options_sha256'][:16])}</code>"
        if src.get("reference_sha256"):
            line += f", reference.csv sha256 <code>{esc(src['reference_sha256'][:16])}</code>"
        parts.append(line + ".")
    details = []
    if prov.get("options"):
        details.append("<details><summary>options</summary><pre>"
                       + esc(json.dumps(prov["options"], indent=1, sort_keys=True))
                       + "</pre></details>")
    hashes = prov.get("case_hashes") or {}
    if hashes:
        items = "".join(f"<li><code>{esc(k)}</code> <code>{esc(v)}</code></li>"
                        for k, v in hashes.items())
        label = "case hash" if len(hashes) == 1 else f"case hashes ({len(hashes)})"
        details.append(f"<details><summary>{label}</summary><ul class=\"hashes\">{items}"
                       f"</ul></details>")
    text = "<br>".join(parts)
    return f'<footer class="prov"><p>{text}</p>{"".join(details)}</footer>'
