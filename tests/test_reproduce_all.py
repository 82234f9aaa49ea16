"""The definitive reproduction's machinery: provenance with library versions; `reproduce
--all` regenerates parts through a staging folder and refuses a dirty tree; `reproduce --check`
compares to stated tolerances and catches planted changes. The committed results themselves
are tested in tests/test_committed_results.py.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from benchmark.errors import InputError
from benchmark.io import VERSIONED_PACKAGES, provenance
from benchmark.studies import regenerate
from benchmark.studies.check import CHECKS, compare_json, flatten, reproduce_check
from benchmark.studies.regenerate import PARTS, reproduce_all

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
REQUIRED_VERSIONS = {"python", "platform", "ipopt", *VERSIONED_PACKAGES}


def test_every_part_has_a_committed_target_and_a_check():
    assert {c.part for c in CHECKS} == {p.name for p in PARTS}
    for part in PARTS:
        assert (ROOT / part.target).exists(), part.target
        for kept in part.keep:
            assert (ROOT / part.target / kept).is_file(), kept
    # every committed results folder is some part's output: nothing is left unregenerated
    targets = {Path(p.target).parts[1] for p in PARTS}
    committed = {p.name for p in RESULTS.iterdir() if not p.name.startswith(".")}
    assert committed - {"reproduce-all.json"} == targets


def test_provenance_records_versions_in_json_and_text_files():
    prov = provenance()
    assert REQUIRED_VERSIONS <= set(prov["versions"])
    from benchmark.io import provenance_comments

    lines = provenance_comments(prov)
    text = "\n".join(f"# {line}" for line in lines) + "\ncase,J\n"
    commit, versions = regenerate._text_mark(text)
    assert commit == prov["git_commit"] and versions["numpy"] == prov["versions"]["numpy"]
    from benchmark.io import provenance_footer

    # Markdown: the footer is the file's provenance, not other provenance text it quotes
    md = ("# T\n\nJ* solved by slewbench 0.1.0 git " + "e" * 40 + ".\n"
          + provenance_footer(prov))
    commit, versions = regenerate._text_mark(md, markdown=True)
    assert commit == prov["git_commit"] and versions == prov["versions"]
    assert regenerate._text_mark("# T\n", markdown=True) == (None, None)


# ---------------------------------------------------------------------------------------------
# reproduce --all


def _fake_root(tmp_path):
    root = tmp_path / "repo"
    for part in PARTS:
        target = root / part.target
        if target.suffix == ".json":
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text('{"old": true}')
        else:
            target.mkdir(parents=True, exist_ok=True)
            (target / "stale.md").write_text("old\n")
            for kept in part.keep:
                (target / kept).parent.mkdir(parents=True, exist_ok=True)
                (target / kept).write_text("kept\n")
    return root


def test_reproduce_all_replaces_each_part_and_keeps_its_inputs(tmp_path, monkeypatch):
    root = _fake_root(tmp_path)
    monkeypatch.setattr(regenerate, "provenance",
                        lambda: {"version": "0", "git_commit": "a" * 40, "versions": {}})
    seen = []

    def run(argv):
        seen.append(argv)
        out = Path(argv[argv.index("--out") + 1])
        if out.suffix == ".json":
            out.write_text('{"new": true}')
        else:
            out.mkdir(parents=True, exist_ok=True)
            (out / "new.json").write_text("{}")
            (out / "parts").mkdir(exist_ok=True)  # resumable parts are not results
            (out / "parts" / "p0.json").write_text("{}")

    record = reproduce_all(root=root, say=lambda s: None, run=run)
    assert [p["name"] for p in record["parts"]] == [p.name for p in PARTS]
    assert len(seen) == sum(len(p.commands) for p in PARTS)
    assert all(p["seconds"] >= 0 for p in record["parts"])
    for part in PARTS:
        target = root / part.target
        if target.suffix == ".json":
            assert json.loads(target.read_text()) == {"new": True}
            continue
        assert (target / "new.json").exists() and not (target / "stale.md").exists()
        assert not (target / "parts").exists()
        for kept in part.keep:
            assert (target / kept).read_text() == "kept\n"
    record_file = json.loads((root / "results" / "reproduce-all.json").read_text())
    assert record_file["git_commit"] == "a" * 40 and record_file["complete"]
    assert [p["name"] for p in record_file["parts"]] == [p.name for p in PARTS]
    assert not (root / "results" / ".staging").exists()


def test_runs_of_some_parts_at_one_commit_add_up_in_the_record(tmp_path, monkeypatch):
    root = _fake_root(tmp_path)
    commit = {"c": "c" * 40}
    monkeypatch.setattr(regenerate, "provenance",
                        lambda: {"version": "0", "git_commit": commit["c"], "versions": {}})

    def run(argv):
        out = Path(argv[argv.index("--out") + 1])
        out.mkdir(parents=True, exist_ok=True) if out.suffix != ".json" else out.write_text("{}")

    names = [p.name for p in PARTS]
    reproduce_all(root=root, parts=names[:2], say=lambda s: None, run=run)
    record = root / "results" / "reproduce-all.json"
    assert not json.loads(record.read_text())["complete"]
    reproduce_all(root=root, parts=names[2:], say=lambda s: None, run=run)
    data = json.loads(record.read_text())
    assert data["complete"] and [p["name"] for p in data["parts"]] == names
    commit["c"] = "d" * 40  # another commit starts the record afresh
    reproduce_all(root=root, parts=names[:1], say=lambda s: None, run=run)
    data = json.loads(record.read_text())
    assert data["git_commit"] == "d" * 40 and [p["name"] for p in data["parts"]] == names[:1]


def test_reproduce_all_refuses_a_dirty_tree_and_a_failed_part_leaves_the_committed_one(
        tmp_path, monkeypatch):
    root = _fake_root(tmp_path)
    monkeypatch.setattr(regenerate, "provenance",
                        lambda: {"version": "0", "git_commit": "b" * 40 + "-dirty",
                                 "versions": {}})
    with pytest.raises(InputError, match="uncommitted"):
        reproduce_all(root=root, say=lambda s: None, run=lambda argv: None)

    def failing(argv):
        raise RuntimeError("solver trouble")

    with pytest.raises(RuntimeError):
        reproduce_all(root=root, parts=["noise"], allow_dirty=True, say=lambda s: None,
                      run=failing)
    assert (root / "results" / "noise" / "stale.md").exists()  # untouched
    with pytest.raises(InputError, match="unknown part"):
        reproduce_all(root=root, parts=["nope"], allow_dirty=True, run=failing)


def test_reproduce_command_line_errors_name_the_flag():
    for argv, flag in ((["--quick"], "--quick"), (["--all", "--check"], "--all"),
                       (["--parts", "paper"], "--parts")):
        out = subprocess.run([sys.executable, "-m", "benchmark", "reproduce", *argv],
                             capture_output=True, text=True, cwd=ROOT)
        assert out.returncode == 2 and flag in out.stderr and "Traceback" not in out.stderr


# ---------------------------------------------------------------------------------------------
# reproduce --check: the comparison


COMMITTED = {"git_commit": "x", "seconds": 3.0,
             "rows": [{"case": "a", "law": "l", "J_M": 100.0, "err_T_deg": 1e-13,
                       "status": "ok", "completed": True},
                      {"case": "b", "law": "l", "J_M": 50.0, "err_T_deg": 0.01,
                       "status": "ok", "completed": False}],
             "claims": [{"claim": "c", "measured": "J_M 9.6826 (gap +0.49 %)"}],
             "draws": {"gap": [0.1, 0.2, 0.3]}}


def _recomputed(**changes):
    data = json.loads(json.dumps(COMMITTED))
    data["git_commit"], data["seconds"] = "y", 99.0  # provenance and timing never count
    data["rows"].reverse()  # records meet by identity, not position
    for path, value in changes.items():
        node = data
        *head, last = path.split(".")
        for key in head:
            node = node[int(key)] if key.isdigit() else node[key]
        node[int(last) if last.isdigit() else last] = value
    return data


def test_check_compares_records_by_identity_and_skips_provenance():
    assert compare_json(COMMITTED, _recomputed()) == []
    assert "rows[case=a,law=l]/J_M" in flatten(COMMITTED)


@pytest.mark.parametrize("path,value,beyond", [
    ("rows.1.J_M", 100.0 * (1 + 1e-9), False),   # round-off: reported, within tolerance
    ("rows.1.J_M", 100.0 * (1 + 1e-5), True),    # beyond rel 1e-6
    ("rows.1.err_T_deg", 3e-13, False),          # round-off-level terminal error
    ("rows.0.err_T_deg", 0.0101, True),          # a real change of a terminal error
    ("rows.0.status", "failed", True),
    ("rows.0.completed", True, True),
    ("claims.0.measured", "J_M 9.6827 (gap +0.49 %)", False),  # last printed digit
    ("claims.0.measured", "J_M 9.7826 (gap +0.49 %)", True),
    ("claims.0.measured", "J_M 9.6826 (gap +0.49 %) fails", True),
    ("draws.gap.2", 0.31, True),
    ("draws.gap.2", 0.3 + 1e-7, False),          # a gap errs by J*'s relative error
])
def test_check_flags_a_planted_change_by_its_tolerance(path, value, beyond):
    moved = compare_json(COMMITTED, _recomputed(**{path: value}))
    assert len(moved) == 1 and moved[0].beyond is beyond, moved


def test_check_subset_runs_compare_what_they_hold():
    sub = _recomputed()
    sub["draws"]["gap"] = [0.1, 0.2]  # the first draws of a quick run
    del sub["rows"][0]
    assert compare_json(COMMITTED, sub, subset=True) == []
    full = compare_json(COMMITTED, sub)
    assert full and all(m.beyond for m in full)  # a full run must hold everything


def test_check_reports_and_exits_nonzero_when_a_committed_number_moved(tmp_path):
    root = tmp_path / "repo"
    part = next(p for p in PARTS if p.name == "actuator")
    (root / part.target).mkdir(parents=True)
    committed = {"rows": [{"law": "l", "value": 0.3, "J_M": 10.0}]}
    (root / part.target / "sensitivity_max_torque.json").write_text(json.dumps(committed))

    def run(argv):
        out = Path(argv[argv.index("--out") + 1])
        out.mkdir(parents=True, exist_ok=True)
        (out / "sensitivity_max_torque.json").write_text(
            json.dumps({"rows": [{"law": "l", "value": 0.3, "J_M": 10.5}]}))

    lines = []
    report = reproduce_check(quick=True, parts=["actuator"], root=root, say=lines.append,
                             run=run)
    assert report["beyond"] == 1 and report["compared"] == 3  # law, value, J_M
    assert any(line.startswith("MOVED") and "J_M" in line and "10.5" in line for line in lines)


def test_a_tree_is_dirty_only_when_code_changed_not_results(tmp_path):
    from benchmark.io import git_commit

    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    git("init", "-q")
    git("config", "user.email", "t@example.org")
    git("config", "user.name", "t")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "r.json").write_text("{}")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("add", "-A")
    git("commit", "-q", "-m", "c")
    head = git_commit(tmp_path)
    assert len(head) == 40 and not head.endswith("-dirty")
    # regenerating the committed results rewrites results/: still the commit's code
    (tmp_path / "results" / "r.json").write_text('{"new": 1}')
    assert git_commit(tmp_path) == head
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_commit(tmp_path) == head + "-dirty"
    assert git_commit(tmp_path / "nope") == "unknown"
