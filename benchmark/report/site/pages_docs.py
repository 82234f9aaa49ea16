"""The paper reproduction, the study pages (noise, actuator, robustness, sweeps...), About."""

from __future__ import annotations

import re
from pathlib import Path

from .layout import esc, figure, slug, table
from .mdown import to_html

__all__ = ["paper_pages", "study_pages", "about_page", "COPY_LIMIT"]

COPY_LIMIT = 1_000_000  # data files larger than this are named, not copied into the site


def _linker(ctx, src_dir, dest_dir, pages):
    """Map a Markdown link target of a file in ``src_dir`` to its place in the site.

    Images and small data files are copied to ``dest_dir`` (site-relative); ``.md`` files
    that have a page link to it (``pages``: resolved path -> site path, relative to the page's
    directory); ``http(s)`` links stay; anything else becomes plain text.
    """
    src_dir = Path(src_dir)

    def link(target):
        if re.match(r"https?://", target):
            return target
        if target.startswith("#"):
            return target
        path_part, _, anchor = target.partition("#")
        path = (src_dir / path_part).resolve()
        if str(path) in pages:
            return pages[str(path)] + (f"#{anchor}" if anchor else "")
        if path.is_file() and path.suffix.lower() in (".png", ".svg", ".jpg", ".csv", ".json",
                                                       ".tex", ".md", ".toml"):
            if path.stat().st_size > COPY_LIMIT:
                return None
            rel = path.relative_to(src_dir) if path.is_relative_to(src_dir) else Path(path.name)
            ctx.copy(path, f"{dest_dir}/{rel.as_posix()}")
            return f"{Path(dest_dir).name}/{rel.as_posix()}"
        return None

    return link


def _downloads(ctx, study, dest_dir):
    items = []
    for p in study.data + study.markdown:
        size = p.stat().st_size
        if size > COPY_LIMIT:
            items.append(f"<li><code>{esc(p.name)}</code> ({size / 1e6:.1f} MB, in "
                         f"<code>{esc(ctx.display(p))}</code>, not copied)</li>")
            continue
        ctx.copy(p, f"{dest_dir}/{p.name}")
        items.append(f'<li><a href="{esc(Path(dest_dir).name)}/{esc(p.name)}">{esc(p.name)}</a> '
                     f"({size / 1e3:.0f} kB)</li>")
    return f"<h2>Data</h2><ul>{''.join(items)}</ul>" if items else ""


def _render(ctx, study, page_dir, dest_dir, pages, exclude=()):
    """Markdown files and the figures they do not show, of one study; returns HTML."""
    parts = []
    link = _linker(ctx, study.path, dest_dir, pages)
    shown = set()
    for md in study.markdown:
        if md.name in exclude:
            continue
        text = md.read_text()
        shown.update(re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", text))
        body = to_html(text, link, heading_offset=1)
        parts.append(f'<section class="prose" aria-label="{esc(md.name)}">{body}</section>')
    for fig in study.figures:
        if fig.name in shown:
            continue
        ctx.copy(fig, f"{dest_dir}/{fig.name}")
        w, h = ctx.png_size(fig)
        parts.append(figure(f"{Path(dest_dir).name}/{fig.name}",
                            f"Figure {fig.stem} of {ctx.display(study.path)}: the study's "
                            "results as plotted by slewbench (values in the tables above)",
                            f"<code>{esc(fig.name)}</code>", w, h))
    return "\n".join(parts)


def paper_pages(ctx):
    site = ctx.site
    paper = site.paper
    if paper is None:
        return False
    cases = [n for n, c in site.cases.items() if c.origin == "paper"]
    head = ""
    if cases:
        head = ("<p>The paper's cases, each with the laws' metrics and time histories against "
                "the optimum: " + ", ".join(f'<a href="../cases/{slug(n)}.html">{esc(n)}</a>'
                                            for n in cases) + ".</p>")
    others = [m for m in paper.markdown if m.name != "REPORT.md"]
    pages = {str(m.resolve()): f"{slug(m.stem)}.html" for m in others}
    report = paper.path / "REPORT.md"
    link = _linker(ctx, paper.path, "paper/figures-src", pages)

    def paper_link(target):
        if target.startswith("figures/"):
            src = (paper.path / target).resolve()
            if src.is_file():
                ctx.copy(src, f"paper/{target}")
                return target
            return None
        return link(target)

    body = to_html(report.read_text(), paper_link, heading_offset=1)
    body = re.sub(r"^<h2[^>]*>.*?</h2>\n", "", body, count=1)  # the report's title is the page's
    body = f'<div class="prose">{body}</div>'
    tables = ""
    if others:
        tables = ("<h2>More tables of the reproduction</h2><ul>" + "".join(
            f'<li><a href="{slug(m.stem)}.html">{esc(m.name)}</a></li>' for m in others) + "</ul>")
    ctx.page("paper/index.html", "Paper reproduction: Tanygin's closed-loop near-optimal slew",
             head + body + tables + _downloads(ctx, paper, "paper/data"), root="../",
             active="paper", footer=ctx.footer(kinds=("paper",), hashes=ctx.hashes_of(cases)))
    for m in others:
        one = type(paper)(m.name, paper.path, paper.slug, [m], [], [])
        ctx.page(f"paper/{slug(m.stem)}.html", f"Paper reproduction: {m.name}",
                 '<p><a href="index.html">← the report</a></p>'
                 + _render(ctx, one, "paper", "paper/data", pages), root="../", active="paper",
                 footer=ctx.footer(kinds=("paper",)))
    return True


def study_pages(ctx):
    studies = ctx.site.studies
    if not studies:
        return False
    pages = {}
    for s in studies:
        for m in s.markdown:
            pages[str(m.resolve())] = f"{slug(s.slug)}.html"
    rows = []
    for s in studies:
        dest = f"studies/{slug(s.slug)}"
        body = _render(ctx, s, "studies", dest, {k: v for k, v in pages.items()})
        if not body.strip():
            body = "<p>No tables or figures in this directory.</p>"
        body += _downloads(ctx, s, dest)
        title = _title(s)
        # the first report's own title is the page's <h1>
        body = re.sub(r'^(<section class="prose"[^>]*>)<h2[^>]*>' + re.escape(esc(title)) +
                      r"</h2>\n?", r"\1", body, count=1)
        ctx.page(f"studies/{slug(s.slug)}.html", title, body, root="../", active="studies",
                 footer=ctx.footer(extra=[s.provenance] if s.provenance else []))
        rows.append([f'<a href="{slug(s.slug)}.html">{esc(title)}</a>',
                     f"<code>{esc(ctx.display(s.path))}</code>"])
    from .layout import cell

    ctx.page("studies/index.html", "Studies",
             "<p>Noise, actuator-limit, robustness and sweep studies: their tables and figures "
             "as committed, with the data files.</p>"
             + table(["study", "directory"], [[cell(a, raw=True), cell(b, raw=True)]
                                               for a, b in rows], sortable=False),
             root="../", active="studies", footer=ctx.footer())
    return True


def _title(study):
    for md in study.markdown:
        m = re.search(r"^#\s+(.+)$", md.read_text(), flags=re.M)
        if m:
            return re.sub(r"[*`]", "", m.group(1)).strip()
    return f"Study {study.title}"


def about_page(ctx, histories_mode):
    site = ctx.site
    rows = [[s.get("kind") or "", f"<code>{esc(s.get('path'))}</code>", esc(s.get("version")),
             f"<code>{esc(s.get('git_commit'))}</code>"] for s in site.sources]
    from .layout import cell

    body = f"""
<p>A static site of slewbench results: no server, no network; every page, style, script and
image is in this directory, so it opens from <code>file://</code> or any static host.</p>
<p>Built with <code>slewbench site [RESULT_DIRS...] --out DIR</code> (default: the committed
<code>results/</code>). The leaderboard, laws and cases pages come from
<code>leaderboard.json</code> and from runs' <code>summary.json</code>; the paper page from
<code>REPORT.md</code>; the study pages from each directory's Markdown tables and figures.</p>
<h2>Time histories on the case pages</h2>
<p>A run (<code>slewbench run</code>) keeps every law's time history as CSV; those are plotted
as they are. The leaderboard and the paper reproduction keep only metrics, so their cases are
re-simulated with the options the results record (the leaderboard's batched simulator), the
optimum taken from the certified-optimum cache, and the plot-ready curves cached; each case page
states where its curves come from and how closely their J_M matches the table's
(mode of this build: <code>{esc(histories_mode)}</code>).</p>
<h2>Sources</h2>
""" + table(["kind", "directory", "version", "git commit"],
            [[cell(c, raw=True) for c in r] for r in rows], sortable=False)
    ctx.page("about.html", "About this site", body, active="about", footer=ctx.footer())
