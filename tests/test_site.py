"""slewbench site: the static site of results (default suite, no browser).

A site built from a small run and one from the committed results: every local link and
resource resolves, nothing is loaded from the network, every image has alt text and every
table header cells; the pages a reader expects exist and carry the provenance; a re-build
replaces the site and a directory that is not a site is refused. The browser behaviour
(sorting, images loading, no console error) is tests/test_site_browser.py (``-m browser``).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from benchmark.report.site import build_site
from benchmark.report.site.check import check_site

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """``slewbench run spherical-rest --laws lagrange,osculating`` (with the optimum)."""
    from benchmark.cli import main

    out = tmp_path_factory.mktemp("run") / "run"
    assert main(["run", "spherical-rest", "--laws", "lagrange,osculating", "--out",
                 str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def run_site(small_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("site") / "site"
    stats = build_site([small_run], out, cache_dir=tmp_path_factory.mktemp("histories"))
    return out, stats


def test_site_of_a_run_has_every_page_and_no_broken_link(run_site):
    out, stats = run_site
    assert check_site(out) == []
    for rel in ("index.html", "laws/index.html", "laws/lagrange.html", "laws/osculating.html",
                "cases/index.html", "cases/spherical-rest.html", "about.html",
                "assets/style.css", "assets/site.js", "img/case-spherical-rest.png",
                "img/law-lagrange.png"):
        assert (out / rel).is_file(), rel
    assert stats["pages"] == 7
    case = (out / "cases/spherical-rest.html").read_text()
    assert "as the run stored them" in case           # the run's CSVs, not a re-simulation
    assert 'src="../img/case-spherical-rest.png"' in case
    # every page: its footer names the builder's version and commit and the case hash
    for page in out.rglob("*.html"):
        text = page.read_text()
        assert 'class="prov"' in text and "git <code>" in text, page
    assert "case hash" in case and re.search(r"<code>[0-9a-f]{64}</code>", case)
    # nothing in the site names a network resource
    for path in out.rglob("*"):
        if path.suffix in (".html", ".css", ".js"):
            assert not re.search(r"(src|href)=\"(https?:)?//", path.read_text()), path


def test_sortable_tables_have_keyboard_buttons(run_site):
    out, _ = run_site
    index = (out / "index.html").read_text()
    table = index[index.index('<table class="sortable"'):]
    table = table[:table.index("</table>")]
    heads = re.findall(r"<th scope=\"col\"[^>]*>(.*?)</th>", table)
    assert heads and all("<button type=\"button\">" in h for h in heads)
    assert 'data-type="num"' in table  # numeric columns sort as numbers


def test_rebuild_replaces_the_site_and_foreign_directories_are_refused(run_site, small_run,
                                                                       tmp_path):
    from benchmark.cli import main

    out, _ = run_site
    (out / "stale.html").write_text("<p>left over</p>")
    assert main(["site", str(small_run), "--out", str(out), "--histories", "stored"]) == 0
    assert not (out / "stale.html").exists() and (out / "index.html").is_file()
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    assert main(["site", str(small_run), "--out", str(foreign)]) == 2
    assert (foreign / "notes.txt").read_text() == "keep me"
    assert main(["site", str(tmp_path / "nowhere"), "--out", str(tmp_path / "s")]) == 2


def test_site_of_the_committed_results(tmp_path):
    """The default sources (results/): leaderboard, laws, library cases, paper, studies.

    ``histories="stored"`` with an empty history cache: nothing is simulated here (the case
    pages then say how to get their plots); the pages, tables and links are all checked.
    """
    out = tmp_path / "site"
    stats = build_site([], out, histories="stored", cache_dir=tmp_path / "histories")
    assert check_site(out) == []
    board = json.loads((ROOT / "results/leaderboard/leaderboard.json").read_text())
    laws = [s["law"] for s in board["laws"]]
    cases = [c["case"] for c in board["cases"]]
    for law in laws:
        assert (out / "laws" / f"{law}.html").is_file()
    for case in cases:
        assert (out / "cases" / f"{case}.html").is_file()
    assert (out / "paper/index.html").is_file()
    paper = (out / "paper/index.html").read_text()
    figures = sorted(p.name for p in (ROOT / "results/paper/figures").glob("*.png"))
    assert all(f'src="figures/{name}"' in paper for name in figures)
    assert "verdict-holds" in paper  # the claims table's verdicts are marked
    index = (out / "index.html").read_text()
    assert 'id="cases-matrix"' in index and "img/pareto-" in index
    for study in ("noise", "actuator", "robustness", "leaderboard-robust"):
        assert (out / "studies" / f"{study}.html").is_file(), study
    assert stats["pages"] >= len(laws) + len(cases) + 5
