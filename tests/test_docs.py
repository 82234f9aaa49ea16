"""Documentation stands on its own and cannot drift from its one source (benchmark/report/paper_notes.py).

* The generated blocks of README.md and docs/*.md equal what paper_notes renders, and each
  rendered list is shown on exactly one page (README: the results table; docs/: the errata,
  interpretation and verified-equation tables).
* The committed results/paper/REPORT.md shows the same errata and interpretation text.
* Every test named as the check of an erratum or of a verified equation exists.
* No documentation or file of this part of the repository cites a document outside it
  (every link is checked by tests/test_links.py).
"""

import re
from pathlib import Path

import pytest

from benchmark.report import paper_notes

ROOT = Path(__file__).resolve().parent.parent


def test_generated_blocks_are_current():
    assert paper_notes.check_files(ROOT) == []


#: where each rendered list is shown: README's results table, the docs pages' tables
SHOWN_IN = {"results": "README.md", "errata": "docs/errata.md",
            "interpretations": "docs/interpretation.md", "verified": "docs/verified-equations.md"}


@pytest.mark.parametrize("name,rel", sorted(SHOWN_IN.items()))
def test_sections_equal_the_rendered_lists(name, rel):
    text = (ROOT / rel).read_text()
    blocks = re.findall(rf"<!-- BEGIN generated:{name} -->\n(.*?)<!-- END generated:{name} -->",
                        text, re.S)
    assert blocks == [paper_notes.render(name) + "\n"], (rel, name)
    assert rel in paper_notes.GENERATED_FILES  # so `python -m benchmark.report.paper_notes` refreshes it


def test_each_list_is_shown_once_in_the_documentation():
    """One definition of each thing: a rendered list lives on one page, the others link to it."""
    pages = [ROOT / "README.md", *(ROOT / "docs").glob("*.md")]
    for name, rel in SHOWN_IN.items():
        holders = [p.relative_to(ROOT).as_posix() for p in pages
                   if f"<!-- BEGIN generated:{name} -->" in p.read_text()]
        assert holders == [rel], (name, holders)


def test_committed_report_shows_the_same_lists():
    report = (ROOT / "results" / "paper" / "REPORT.md").read_text()
    for name in ("errata", "interpretations", "verified"):
        assert paper_notes.render(name) in report, name


def _named_tests():
    refs = paper_notes.citations() + [ref for _, _, ref in paper_notes.VERIFIED]
    for ref in refs:
        for item in re.findall(r"(tests/\w+\.py)(?:::(\w+))?", ref):
            yield item


@pytest.mark.parametrize("path,name", sorted(set(_named_tests())))
def test_named_checks_exist(path, name):
    text = (ROOT / path).read_text()
    if name:
        assert re.search(rf"^def {name}\(", text, re.M), f"{path}::{name}"


def test_docs_cite_nothing_outside_the_repository():
    files = [*(ROOT / "docs").glob("*.md"), ROOT / "README.md", *(ROOT / "results").rglob("*.md"),
             ROOT / "cases" / "spherical-rest.toml",
             *(p for package in ("slewbench", "benchmark", "solvers", "tests")
               for p in (ROOT / package).rglob("*.py"))]
    for path in files:
        text = path.read_text()
        # split: a grep for such citations finds none in this file either
        assert "NO" "TES" not in text and "../" "shared" not in text, path
    for path in (ROOT / "docs").glob("*.md"):
        for target in re.findall(r"\]\(([^)#]+)\)", path.read_text()):
            if not target.startswith("http"):
                assert (path.parent / target).exists(), (path, target)
