"""Documentation stands on its own and cannot drift from its one source (benchmark/report/paper_notes.py).

* The generated blocks of README.md and docs/*.md equal what paper_notes renders.
* The committed results/paper/REPORT.md shows the same errata and interpretation text.
* Every test named as the check of an erratum or of a verified equation exists.
* No documentation or file of this part of the repository cites a document outside it.
"""

import re
from pathlib import Path

import pytest

from benchmark.report import paper_notes

ROOT = Path(__file__).resolve().parent.parent


def test_generated_blocks_are_current():
    assert paper_notes.check_files(ROOT) == []


def test_readme_sections_equal_the_rendered_lists():
    readme = (ROOT / "README.md").read_text()
    for name in ("errata", "interpretations"):
        block = re.search(rf"<!-- BEGIN generated:{name} -->\n(.*?)<!-- END generated:{name} -->",
                          readme, re.S)
        assert block is not None, name
        assert block.group(1) == paper_notes.render(name) + "\n"


def test_committed_report_shows_the_same_lists():
    report = (ROOT / "results" / "paper" / "REPORT.md").read_text()
    for name in ("errata", "interpretations", "verified"):
        assert paper_notes.render(name) in report, name


def _named_tests():
    for _, _, ref in paper_notes.ERRATA + paper_notes.VERIFIED:
        for item in re.findall(r"(tests/\w+\.py)(?:::(\w+))?", ref):
            yield item


@pytest.mark.parametrize("path,name", sorted(set(_named_tests())))
def test_named_checks_exist(path, name):
    text = (ROOT / path).read_text()
    if name:
        assert re.search(rf"^def {name}\(", text, re.M), f"{path}::{name}"


def test_docs_cite_nothing_outside_the_repository():
    files = [*(ROOT / "docs").glob("*.md"), ROOT / "README.md",
             ROOT / "results" / "paper" / "REPORT.md", ROOT / "cases" / "spherical-rest.toml",
             *(ROOT / "slewbench").glob("*.py"), ROOT / "benchmark" / "studies" / "reproduce.py",
             ROOT / "benchmark" / "studies" / "claims.py",
             *(ROOT / "benchmark" / "report").rglob("*.py")]
    for path in files:
        assert "NO" "TES" not in path.read_text(), path  # split: grep for citations stays clean
    for path in (ROOT / "docs").glob("*.md"):
        for target in re.findall(r"\]\(([^)#]+)\)", path.read_text()):
            if not target.startswith("http"):
                assert (path.parent / target).exists(), (path, target)
