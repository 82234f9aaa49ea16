"""The committed results: constraints.txt pins the versions they record, and
`reproduce --check --quick` recomputes them within tolerance (the full check under -m slow).
"""

from pathlib import Path

import pytest

from benchmark.io import VERSIONED_PACKAGES, library_versions
from benchmark.studies.check import CHECKS, reproduce_check
from benchmark.studies.regenerate import audit_results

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
