"""Every link and image of the documentation resolves inside the repository.

Checked files: ``README.md``, ``docs/*.md`` and every ``results/**/*.md`` and
``examples/**/*.md``. For each inline link
``[text](target)`` and image ``![alt](target)`` outside code (fenced blocks and inline code
spans are skipped):

* ``http://`` and ``https://`` targets are public references and are not fetched;
* any other scheme (``file:``, ``mailto:``, ...), an absolute path, or a relative path that
  leaves the repository is an error;
* a relative path must name an existing file or directory;
* a ``#anchor`` (alone, or after a Markdown file) must be the slug of a heading of that file,
  by GitHub's rule: formatting removed, lower case, every character that is not a letter, digit,
  underscore, hyphen or space dropped, spaces turned into hyphens, and ``-1``, ``-2``, ... added
  to repeated slugs.

Every page of ``docs/`` starts, after its title, with one line saying what it covers that
links back to the index ``docs/README.md``; the index links every page. The checker itself is
tested on planted broken links in a temporary tree, so that it can fail.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

_FENCE = re.compile(r"^(```|~~~)")
_CODE_SPAN = re.compile(r"(`+)(?:.+?)\1")
# [text](target) and ![alt](target); text may hold one level of brackets or code
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def _prose_lines(text: str):
    """(line number, line) outside fenced code blocks, inline code spans blanked."""
    fenced = False
    for number, line in enumerate(text.splitlines(), 1):
        if _FENCE.match(line.lstrip()):
            fenced = not fenced
            continue
        if not fenced:
            yield number, line


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a heading's text (before de-duplication)."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)     # links -> their text
    text = re.sub(r"<[^>]+>", "", text)                            # inline HTML
    text = text.replace("`", "")
    text = re.sub(r"(\*\*|__|\*|(?<!\w)_(?!\w))", "", text)         # emphasis markers
    text = text.strip().lower()
    text = "".join(ch for ch in text if ch.isalnum() or ch in "_- ")
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """Every heading anchor of a Markdown file, with GitHub's -1, -2 suffixes for repeats."""
    seen: dict[str, int] = {}
    out = set()
    for _, line in _prose_lines(path.read_text()):
        m = _HEADING.match(line)
        if not m:
            continue
        slug = github_slug(m.group(2))
        if slug in seen:
            seen[slug] += 1
            out.add(f"{slug}-{seen[slug]}")
        else:
            seen[slug] = 0
            out.add(slug)
    return out


def links(path: Path):
    """(line number, target) of every inline link and image outside code."""
    for number, line in _prose_lines(path.read_text()):
        line = _CODE_SPAN.sub(lambda m: " " * len(m.group(0)), line)
        for m in _LINK.finditer(line):
            yield number, m.group(1)


def broken_links(path: Path, root: Path) -> list[str]:
    """One message per link of ``path`` that does not resolve inside ``root``."""
    root = root.resolve()
    problems = []
    for number, target in links(path):
        where = f"{path.relative_to(root)}:{number}: {target}"
        if re.match(r"https?://", target):
            continue  # a public reference, not fetched
        if re.match(r"[A-Za-z][A-Za-z0-9+.-]*:", target) or target.startswith(("/", "\\")):
            problems.append(f"{where}: not a relative link inside the repository")
            continue
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path.resolve()
        if dest != root and root not in dest.parents:
            problems.append(f"{where}: leaves the repository")
            continue
        if not dest.exists():
            problems.append(f"{where}: no such file")
            continue
        if anchor:
            if dest.is_dir() or dest.suffix.lower() != ".md":
                problems.append(f"{where}: an anchor into a file that is not Markdown")
            elif anchor not in anchors(dest):
                problems.append(f"{where}: no heading with this anchor in {dest.name}")
    return problems


def documentation_files(root: Path = ROOT) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").glob("*.md")),
            *sorted((root / "results").rglob("*.md")), *sorted((root / "examples").rglob("*.md"))]


# ---------------------------------------------------------------------------------------------
# the repository's documentation
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("path", documentation_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_resolves(path):
    assert broken_links(path, ROOT) == []


def test_the_checked_files_have_links():
    """The parser finds the links it should (a regex that matched nothing would pass above)."""
    readme = dict(links(ROOT / "README.md")).values()
    assert "results/leaderboard/leaderboard.png" in readme
    assert "docs/README.md" in readme
    assert sum(1 for p in documentation_files() for _ in links(p)) > 100


DOC_PAGES = sorted(p for p in (ROOT / "docs").glob("*.md") if p.name != "README.md")


@pytest.mark.parametrize("path", DOC_PAGES, ids=lambda p: p.name)
def test_every_page_says_what_it_covers_and_links_the_index(path):
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# "), "the page starts with its title"
    assert lines[1] == "" and lines[2] and (len(lines) < 4 or lines[3] == ""), \
        "one line after the title says what the page covers"
    assert "](README.md)" in lines[2], "that line links back to the index"


def test_the_index_links_every_page():
    index = {target.partition("#")[0] for _, target in links(ROOT / "docs" / "README.md")}
    assert {p.name for p in DOC_PAGES} <= index
    assert "../README.md" in index


def test_the_landing_page_is_short():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200


# ---------------------------------------------------------------------------------------------
# the checker fails where it should
# ---------------------------------------------------------------------------------------------
def test_github_slug_rule():
    assert github_slug("The standard uncertainty (`slewbench leaderboard --uncertainty "
                       "standard`)") == \
        "the-standard-uncertainty-slewbench-leaderboard---uncertainty-standard"
    assert github_slug("8. `time_scale`, `state_feedback` and `feedforward`") == \
        "8-time_scale-state_feedback-and-feedforward"
    assert github_slug("What a law's record holds") == "what-a-laws-record-holds"
    assert github_slug("Results: the paper's **three** cases") == "results-the-papers-three-cases"


def test_checker_finds_planted_broken_links(tmp_path):
    repo = tmp_path / "repo"
    (repo / "docs").mkdir(parents=True)
    (repo / "figure.png").write_bytes(b"")
    (repo / "docs" / "page.md").write_text(
        "# Page\n\n## A section\n\n## A section\n\n```bash\n# Not a heading\n```\n")
    (tmp_path / "outside.md").write_text("# Outside\n")
    readme = repo / "README.md"
    readme.write_text(
        "# Title\n\n"
        "[ok](docs/page.md) [ok](docs/page.md#a-section) [ok](docs/page.md#a-section-1)\n"
        "![ok](figure.png) [ok](#title) [ok](https://example.org/x#y) [ok](docs/)\n"
        "`[in code](missing.md)`\n"
        "```\n[in a fence](missing.md)\n```\n"
        "[missing file](docs/missing.md)\n"
        "![missing image](figures/none.png)\n"
        "[missing anchor](docs/page.md#no-such-section)\n"
        "[fenced heading](docs/page.md#not-a-heading)\n"
        "[repeat too far](docs/page.md#a-section-2)\n"
        "[own anchor](#nowhere)\n"
        "[outside](../outside.md)\n"
        "[absolute](/etc/passwd)\n"
        "[file scheme](file:///etc/passwd)\n"
        "[anchor into an image](figure.png#x)\n")
    problems = broken_links(readme, repo)
    assert [p.split(": ")[1] for p in problems] == [
        "docs/missing.md", "figures/none.png", "docs/page.md#no-such-section",
        "docs/page.md#not-a-heading", "docs/page.md#a-section-2", "#nowhere", "../outside.md",
        "/etc/passwd", "file:///etc/passwd", "figure.png#x"], problems
    assert "leaves the repository" in problems[6]
    assert all(p.startswith("README.md:") for p in problems)
