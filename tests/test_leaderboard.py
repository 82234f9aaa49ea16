"""``slewbench leaderboard``: a plug-in law over library cases gives the J_M of ``slewbench
run``; the gaps are against the committed J*; the run resumes; an edited table is refused.

The example plug-in (examples/plugin-law) is imported from its source tree as in
tests/test_plugins.py, never installed into the environment.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

import solvers.laws as laws_module
from benchmark.cli import main
from benchmark.cases.library import LIBRARY_DIR, load_library
from solvers.core.gap import cost_floor, relative_gap

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE_SRC = ROOT / "examples" / "plugin-law" / "src"
SPEC = "slewbench_example_laws.pd:EigenAxisPD"
NAME = "eigenaxis-pd"  # SPEC's registry name (its class attribute ``name``): the results' key
# two short library cases: 40 and 60 samples
CASES = ("lib-analytic-principal-08", "lib-agile-01")


@pytest.fixture
def example_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE_SRC))
    monkeypatch.setenv("PYTHONPATH", f"{EXAMPLE_SRC}:{ROOT}")
    monkeypatch.setattr(laws_module.registry, "_ENTRY_POINTS_LOADED", {})


def _leaderboard(out, laws, cases=CASES, extra=()):
    return main(["leaderboard", "--laws", laws, "--only", ",".join(cases), "--out", str(out),
                 "--workers", "1", "--no-progress", *extra])


def test_plugin_law_gets_the_J_M_of_run_and_gaps_against_the_table(example_on_path, tmp_path,
                                                                   capsys):
    laws = f"lagrange,{SPEC}"
    assert _leaderboard(tmp_path / "board", laws) == 0
    assert main(["run", *(str(LIBRARY_DIR / f"{c}.toml") for c in CASES), "--no-optimum",
                 "--laws", laws, "--out", str(tmp_path / "run")]) == 0
    capsys.readouterr()
    run = {c["name"]: c for c in json.loads((tmp_path / "run" / "summary.json").read_text())
           ["cases"]}
    board = json.loads((tmp_path / "board" / "leaderboard.json").read_text())
    entries = {e.case.name: e for e in load_library(names=list(CASES))}
    assert board["complete"] and board["failed"] == 0
    assert [c["case"] for c in board["cases"]] == list(CASES)
    for record in board["cases"]:
        entry = entries[record["case"]]
        assert record["case_sha256"] == entry.case.sha256 == run[record["case"]]["case_sha256"]
        assert record["J_star"] == entry.J_star
        for law in (NAME, "lagrange"):
            mine, theirs = record["laws"][law], run[record["case"]]["laws"][law]
            assert mine["status"] == theirs["status"] == "ok"
            # run: the adaptive reference simulator; leaderboard: the batched one (1e-8)
            assert mine["J_M"] == pytest.approx(theirs["J_M"], rel=1e-8)
            gap, _ = relative_gap(theirs["J_M"], entry.J_star,
                                  cost_floor(entry.case.inertia, entry.case.duration))
            assert mine["gap"] == pytest.approx(gap, rel=1e-6, abs=1e-9)
    # the tables: every law over all cases, and per category
    assert {g["law"] for g in board["ranking"]} == {"lagrange", NAME}
    for g in board["ranking"]:
        # gap statistics are over the cases the law completed (solvers/core/completion.py)
        records = [c["laws"][g["law"]] for c in board["cases"]]
        gaps = sorted(r["gap"] for r in records if r["completed"])
        assert g["completed"] == len(gaps) == sum(
            r["err_T_deg"] <= 0.1 and r["rate_err_T_deg_s"] <= 0.1 for r in records)
        assert g["gap"]["n"] == len(gaps)
        if gaps:
            assert g["gap"]["worst"] == pytest.approx(gaps[-1])
            assert g["gap"]["median"] == pytest.approx(gaps[len(gaps) // 2] if len(gaps) % 2
                                                       else sum(gaps[len(gaps) // 2 - 1:
                                                                     len(gaps) // 2 + 1]) / 2)
        assert g["failures"] == 0 and g["gap_matched"]["n"] == 0
    # categories in library order, each with every law
    assert [g["group"] for g in board["by_category"]] == ["analytic-principal"] * 2 + ["agile"] * 2
    # provenance: code version, options, the reference table's hash
    assert board["git_commit"] and board["options"]["laws"] == ["lagrange", NAME]
    assert [entry["source"] for entry in board["laws"]] == ["lagrange", SPEC]
    assert board["computed_by"] == [f"slewbench {board['version']} git {board['git_commit']}"]
    assert len(board["library"]["reference_sha256"]) == 64
    text = (tmp_path / "board" / "leaderboard.md").read_text()
    assert "## All cases, ranked by completion, then median gap" in text and "### agile" in text
    csv_lines = (tmp_path / "board" / "leaderboard.csv").read_text().splitlines()
    assert csv_lines[0].startswith("# slewbench ")
    assert sum(not line.startswith("#") for line in csv_lines) == 1 + 2 + 2 * 2


def test_an_interrupted_leaderboard_resumes_to_the_same_tables(tmp_path, capsys):
    out = tmp_path / "board"
    assert _leaderboard(out, "osculating") == 0
    first = json.loads((out / "leaderboard.json").read_text())
    parts = sorted((out / "sweep" / "parts").glob("*.json"))
    assert len(parts) == 2
    kept, lost = parts
    kept_mtime = os.stat(kept).st_mtime_ns
    lost.unlink()  # as if the run had been killed before this case finished
    assert _leaderboard(out, "osculating") == 0
    capsys.readouterr()
    assert os.stat(kept).st_mtime_ns == kept_mtime  # not recomputed
    assert lost.is_file()
    again = json.loads((out / "leaderboard.json").read_text())
    for key in ("ranking", "by_category", "cases", "options_sha256", "complete"):
        assert again[key] == first[key]


def _copy_library(tmp_path, names=CASES):
    lib = tmp_path / "lib"
    lib.mkdir()
    for name in names:
        shutil.copy(LIBRARY_DIR / f"{name}.toml", lib)
    lines = (LIBRARY_DIR / "reference.csv").read_text().splitlines()
    keep = [lines[0]] + [line for line in lines[1:] if line.split(",")[0] in names]
    (lib / "reference.csv").write_text("\n".join(keep) + "\n")
    data = json.loads((LIBRARY_DIR / "reference.json").read_text())
    data["cases"] = [c for c in data["cases"] if c["name"] in names]
    (lib / "reference.json").write_text(json.dumps(data))
    return lib


def _refused(lib, tmp_path, capsys):
    code = main(["leaderboard", "--cases", str(lib), "--laws", "osculating", "--out",
                 str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # refused before any work
    return err


def test_a_copied_library_runs_and_a_tampered_reference_row_is_refused(tmp_path, capsys):
    lib = _copy_library(tmp_path)
    assert len(load_library(lib)) == 2
    table = lib / "reference.csv"
    original = table.read_text()
    name = CASES[1]
    row = next(line for line in original.splitlines() if line.startswith(name + ","))

    # the J* of a row edited (reference.json still holds the solved value)
    j_star = row.split(",")[11]
    table.write_text(original.replace(row, row.replace(j_star, repr(float(j_star) * 0.9))))
    err = _refused(lib, tmp_path, capsys)
    assert err.startswith(f"error: {table}: {name}.J_star: ") and "disagree" in err

    # a case hash edited in the table
    sha = row.split(",")[8]
    table.write_text(original.replace(sha, "0" * 64))
    err = _refused(lib, tmp_path, capsys)
    assert err.startswith(f"error: {table}: {name}.case_sha256: ")

    # the case file edited (a different slew under the same name)
    table.write_text(original)
    path = lib / f"{name}.toml"
    path.write_text(path.read_text().replace("duration = 20.0", "duration = 25.0"))
    err = _refused(lib, tmp_path, capsys)
    assert err.startswith(f"error: {table}: {name}.case_sha256: ") and "changed" in err


def test_unknown_case_and_law_are_one_line_errors(law_entry_points, tmp_path, capsys):
    """Without --laws the leaderboard takes every registered law, the installed plug-ins
    included (one that does not load is a warning line before the error): the test sees no
    installed plug-in (the law_entry_points fixture of conftest.py), so it holds in any
    environment."""
    assert main(["leaderboard", "--only", "lib-nosuch", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --only: unknown case(s) lib-nosuch") and err.count("\n") == 1
    assert main(["leaderboard", "--laws", "lagrang", "--out", str(tmp_path)]) == 2
    assert "did you mean 'lagrange'" in capsys.readouterr().err


def test_the_law_entry_points_fixture_isolates_the_registry(law_entry_points, tmp_path,
                                                            capsys):
    """What the test above relies on: only the entry points a test installs are listed, one
    is loaded only when asked for, and a broken one is the leaderboard's one warning line."""
    assert laws_module.available_laws() == laws_module.LAW_NAMES
    law_entry_points("zz-broken", "no_such_module_of_slewbench_tests:Law")
    assert laws_module.available_laws() == (*laws_module.LAW_NAMES, "zz-broken")
    with pytest.raises(laws_module.LawSpecError, match="failed to load: ModuleNotFoundError"):
        laws_module.get_law("zz-broken")
    assert main(["leaderboard", "--only", "lib-nosuch", "--out", str(tmp_path)]) == 2
    warning, error = capsys.readouterr().err.splitlines()
    assert warning.startswith("warning: law 'zz-broken': entry point ")
    assert error.startswith("error: --only: unknown case(s) lib-nosuch")


def test_the_committed_leaderboard_is_of_the_committed_library():
    """results/leaderboard was made from this reference table (its sha256) and these cases: a
    changed library must come with a regenerated leaderboard."""
    import hashlib

    board = json.loads((ROOT / "results" / "leaderboard" / "leaderboard.json").read_text())
    table = (LIBRARY_DIR / "reference.csv").read_bytes()
    assert board["library"]["reference_sha256"] == hashlib.sha256(table).hexdigest()
    entries = load_library()
    assert [c["case"] for c in board["cases"]] == [e.case.name for e in entries]
    for record, entry in zip(board["cases"], entries):
        assert record["case_sha256"] == entry.case.sha256
        assert record["J_star"] == entry.J_star
        if board["resolve_optimum"]:
            assert record["J_star_resolved"] == pytest.approx(entry.J_star, rel=1e-8)
        else:
            assert record["J_star_resolved"] is None
    # leaderboard v2: every built-in law, the figure beside the tables
    from solvers.laws import LAW_NAMES

    assert board["complete"] and {law["law"] for law in board["laws"]} == set(LAW_NAMES)
    assert (ROOT / "results" / "leaderboard" / board["figure"]).stat().st_size > 0
