"""The committed results: they all name one clean commit of this history, constraints.txt pins
the versions they record, and `reproduce --check --quick` recomputes them within tolerance (the
full check under -m slow).
"""

import json
import re
import subprocess
from pathlib import Path

import pytest

from benchmark.io import VERSIONED_PACKAGES, library_versions
from benchmark.studies.check import CHECKS, reproduce_check
from benchmark.studies.regenerate import PARTS, audit_results

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
REQUIRED_VERSIONS = {"python", "platform", "ipopt", *VERSIONED_PACKAGES}


def test_every_result_records_the_versions_and_constraints_txt_pins_them():
    marks = audit_results(RESULTS)
    assert len(marks) > 50  # every folder is audited, not a handful of files
    missing = [m.path for m in marks if not m.versions or not REQUIRED_VERSIONS <= set(m.versions)]
    assert not missing, missing
    # one environment made them all
    made_with = {tuple(m.versions[k] for k in VERSIONED_PACKAGES) for m in marks}
    assert len(made_with) == 1, made_with
    pins = dict(line.split("==") for line in (ROOT / "constraints.txt").read_text().splitlines()
                if "==" in line and not line.startswith("#"))
    pins = {k.lower(): v.strip() for k, v in pins.items()}
    for name, version in zip(VERSIONED_PACKAGES, made_with.pop()):
        assert pins[name] == version, name
    # and the library version list reads installed metadata, not a typed-in table
    assert library_versions()["numpy"] == __import__("numpy").__version__


def _git(*args):
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)


def test_every_committed_result_names_one_clean_commit_of_this_history():
    marks = audit_results(RESULTS)
    problems = [(m.path, m.problem) for m in marks if m.problem]
    assert not problems, problems
    commits = {m.commit for m in marks}
    assert len(commits) == 1, commits  # one commit made every file, not seven
    commit = commits.pop()
    assert re.fullmatch(r"[0-9a-f]{40}", commit), commit  # the full hash, no -dirty mark
    # the record `reproduce --all` keeps: every part ran at that commit
    record = json.loads((RESULTS / "reproduce-all.json").read_text())
    assert record["git_commit"] == commit and record["complete"], record.get("git_commit")
    assert {p["name"] for p in record["parts"]} == {p.name for p in PARTS}
    assert all(p["seconds"] > 0 for p in record["parts"])
    # a commit anyone with the repository can check out: an ancestor of what is checked out
    if _git("rev-parse", "--is-inside-work-tree").stdout.strip() != "true":
        pytest.skip("not a git checkout")
    if _git("rev-parse", "--is-shallow-repository").stdout.strip() == "true":
        pytest.skip("a shallow clone does not hold the history")
    assert _git("merge-base", "--is-ancestor", commit, "HEAD").returncode == 0, commit


def test_reproduce_check_quick_passes_on_the_committed_results():
    lines = []
    report = reproduce_check(quick=True, say=lines.append)
    beyond = [m.line() for m in report["moved"] if m.beyond]
    assert not beyond, "\n".join(beyond)
    assert report["compared"] > 1000, report["parts"]
    assert {p["name"] for p in report["parts"]} == {c.part for c in CHECKS if c.quick_commands}


@pytest.mark.slow
def test_reproduce_check_full_passes_on_the_committed_results():
    report = reproduce_check(quick=False, say=print)
    beyond = [m.line() for m in report["moved"] if m.beyond]
    assert not beyond, "\n".join(beyond)
