"""The errata tables cite only tests that exist, and every row states its class.

The tables are parsed as a reader sees them (the generated block of ``docs/errata.md``, and the
verified-equations table of ``docs/verified-equations.md``), not from the generator's lists.
Each cited ``tests/<file>.py::<name>`` must be something pytest collects: a ``test_*.py`` file
of ``tests/`` holding a top-level function (or a ``Test*`` class's method) named ``test*``.
The resolution is static (``ast``); one test also asks pytest itself to collect every cited
node. A planted wrong citation fails the same check.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from benchmark.report import paper_notes

ROOT = Path(__file__).resolve().parent.parent
CITATION = re.compile(r"`(tests/[^`:]+::[^`]+)`")


def _block(rel: str, name: str) -> str:
    text = (ROOT / rel).read_text()
    found = re.findall(rf"<!-- BEGIN generated:{name} -->\n(.*?)<!-- END generated:{name} -->",
                       text, re.S)
    assert len(found) == 1, (rel, name)
    return found[0]


def _rows(markdown: str) -> list[list[str]]:
    """Body rows of the Markdown tables in ``markdown``, split into cells (\\| kept in cells)."""
    rows = []
    for line in markdown.splitlines():
        if not line.startswith("| ") or re.fullmatch(r"\|(---\|)+", line):
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if cells[0] in ("class", "equations"):  # header
            continue
        rows.append(cells)
    return rows


def _collectable(citation: str, root: Path = ROOT) -> str | None:
    """None when pytest would collect ``citation``, else why not."""
    path, _, name = citation.partition("::")
    file = root / path
    if not re.fullmatch(r"tests/test_\w+\.py", path) or not file.is_file():
        return f"{path}: not a test file of tests/"
    parts = name.split("::")
    tree = ast.parse(file.read_text())
    scope = tree.body
    if len(parts) == 2:
        classes = [n for n in scope if isinstance(n, ast.ClassDef) and n.name == parts[0]]
        if not classes or not parts[0].startswith("Test"):
            return f"{citation}: no test class {parts[0]}"
        scope = classes[0].body
    elif len(parts) != 1:
        return f"{citation}: not file::function or file::Class::method"
    func = parts[-1]
    if not func.startswith("test"):
        return f"{citation}: {func} is not a test name"
    if not any(isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.name == func
               for n in scope):
        return f"{citation}: no function {func}"
    return None


def _errata_rows():
    return _rows(_block("docs/errata.md", "errata"))


def _all_citations():
    cited = [c for row in _errata_rows() for c in CITATION.findall(row[-1])]
    cited += [c for row in _rows(_block("docs/verified-equations.md", "verified"))
              for c in CITATION.findall(row[-1])]
    return cited


def test_every_row_states_its_class_and_cites_a_test():
    rows = _errata_rows()
    assert len(rows) == len(paper_notes.ERRATA)
    for row in rows:
        assert row[0] in paper_notes.CLASSES, row[:2]
        assert all(row), row[:2]  # no empty cell: evidence, text/must-be, alternatives
        cited = CITATION.findall(row[-1])
        assert cited, row[:2]
        assert row[-1] == ", ".join(f"`{c}`" for c in cited), row[:2]  # nothing but citations
    assert {row[0] for row in rows} == set(paper_notes.CLASSES)


def test_no_erratum_is_checked_by_the_report_itself():
    """A check must be a test, not the reproduction's own claim."""
    for row in _errata_rows():
        assert "REPORT.md claim" not in row[-1] and "measure_claims" not in row[-1], row[:2]


@pytest.mark.parametrize("citation", sorted(set(_all_citations())))
def test_cited_test_exists(citation):
    assert _collectable(citation) is None, _collectable(citation)


@pytest.mark.parametrize("planted", [
    "tests/test_errata_evidence.py::test_eq63_no_such_test",
    "tests/test_nonexistent.py::test_anything",
    "tests/lagrange_oracle.py::lagrange_cost",  # exists, but pytest does not collect it
    "tests/test_laws.py::_plan",
])
def test_a_planted_wrong_citation_fails(planted, tmp_path):
    block = _block("docs/errata.md", "errata")
    first = CITATION.findall(block)[0]
    planted_block = block.replace(f"`{first}`", f"`{planted}`", 1)
    cited = [c for row in _rows(planted_block) for c in CITATION.findall(row[-1])]
    assert planted in cited
    assert [c for c in cited if _collectable(c) is not None] == [planted]


def test_pytest_collects_every_cited_test():
    """pytest's own collection of the cited node ids (parametrised ones collect every case)."""
    cited = sorted(set(_all_citations()))
    run = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q",
                          "-p", "no:cacheprovider", *cited],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    collected = {line.split("[")[0] for line in run.stdout.splitlines() if "::" in line}
    assert set(cited) <= collected, set(cited) - collected
