"""End to end: `slewbench run` on every shipped case, the optimum certified, gaps consistent."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from benchmark.cases.casefile import builtin_case_names
from benchmark.cli import main

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ["paper-1", "paper-2", "paper-3", "spherical-rest", "principal-axis-rest"]


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    cache = tmp_path_factory.mktemp("cache")
    code = main(["run", *SHIPPED, "--out", str(out), "--cache-dir", str(cache)])
    assert code == 0
    return out, json.loads((out / "summary.json").read_text())


def test_shipped_cases_are_the_expected_ones():
    assert set(SHIPPED) <= set(builtin_case_names())


def test_summary_interface_keys(full_run):
    _, summary = full_run
    assert {"version", "git_commit", "cases", "options"} <= set(summary)
    for case in summary["cases"]:
        assert {"name", "case_sha256", "slew_angle_deg", "laws", "optimum"} <= set(case)
        assert len(case["case_sha256"]) == 64
        for law in ("lagrange", "osculating"):
            assert {"status", "J_M", "Jr", "peak_torque", "err_T_deg", "err_T_next_deg",
                    "rate_err_T_deg_s", "gap", "gap_matched"} <= set(case["laws"][law])
        assert {"status", "J", "rel_error", "sign", "iterations", "solve_seconds",
                "local_optima", "resim"} <= set(case["optimum"])


def test_every_shipped_case_certified_and_reintegrated(full_run):
    _, summary = full_run
    for case in summary["cases"]:
        opt = case["optimum"]
        assert opt["status"] == "certified", (case["name"], opt["message"])
        assert opt["rel_error"] < 1e-9
        assert abs(opt["resim"]["J"] - opt["J"]) / opt["J"] < 1e-7
        assert all({"J", "sign", "guess", "status"} <= set(lo) for lo in opt["local_optima"])


def test_gaps(full_run):
    _, summary = full_run
    by_name = {c["name"]: c for c in summary["cases"]}
    for case in summary["cases"]:
        for law, m in case["laws"].items():
            assert m["gap"] == pytest.approx((m["J_M"] - case["optimum"]["J"]) / case["optimum"]["J"])
            assert m["gap_matched"] >= -1e-6, (case["name"], law)
    # analytic anchors: the osculating law is the optimum of a rest-to-rest eigen-axis slew
    for name in ("spherical-rest", "principal-axis-rest"):
        assert abs(by_name[name]["laws"]["osculating"]["gap"]) < 1e-6
    # On paper case 2 the Lagrange law spends 3.34 times J* (the global optimum turns the body
    # about two revolutions). Source: the committed results/paper/summary.json, made by
    # `slewbench reproduce`; a fresh run must reproduce it. J_M comes from the reference
    # simulator (rtol 1e-11) and J* is certified to 1e-9 relative, so 1e-6 is a wide margin.
    published = {c["name"]: c for c in json.loads(
        (ROOT / "results" / "paper" / "summary.json").read_text())["cases"]}["paper-2"]
    ratio = by_name["paper-2"]["laws"]["lagrange"]["J_M"] / by_name["paper-2"]["optimum"]["J"]
    assert ratio == pytest.approx(
        published["laws"]["lagrange"]["J_M"] / published["optimum"]["J"], rel=1e-6)
    assert 3.3 < ratio < 3.4
    # the lagrange law misses the target rate on paper case 1 and spends less than J*
    assert by_name["paper-1"]["laws"]["lagrange"]["gap"] < 0


def test_curvature_audit_in_summary(full_run):
    _, summary = full_run
    for case in summary["cases"]:
        audit = case["curvature_audit"]
        assert audit["status"] == "optimal" and 0.9 < audit["ratio"] <= 1.0 + 1e-9


def test_csv_histories(full_run):
    out, summary = full_run
    for case in summary["cases"]:
        for name in ("lagrange", "osculating", "optimum"):
            path = out / case["name"] / f"{name}.csv"
            lines = path.read_text().splitlines()
            comments = [line for line in lines if line.startswith("#")]
            assert any(case["case_sha256"] in line for line in comments)
            assert any("git" in line for line in comments)
            rows = list(csv.DictReader(line for line in lines if not line.startswith("#")))
            assert float(rows[0]["t_s"]) == 0.0
            assert float(rows[-1]["t_s"]) == pytest.approx(case["duration"])
            if name == "lagrange":
                assert "w_err_x_deg_s" in rows[0] and "wdot_err_z_deg_s2" in rows[0]


def test_python_m_benchmark_is_the_same_command(tmp_path):
    out = tmp_path / "r"
    proc = subprocess.run([sys.executable, "-m", "benchmark", "run", "spherical-rest",
                           "--no-optimum", "--laws", "osculating", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "spherical-rest" in proc.stdout and "osculating" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert "optimum" not in summary["cases"][0]
    assert list(summary["cases"][0]["laws"]) == ["osculating"]


def test_user_case_file_path(tmp_path):
    text = (ROOT / "cases" / "spherical-rest.toml").read_text().replace(
        'name = "spherical-rest"', 'name = "my-case"').replace("duration = 60.0",
                                                               "duration = 20.0")
    path = tmp_path / "mine.toml"
    path.write_text(text)
    out = tmp_path / "r"
    assert main(["run", str(path), "--no-optimum", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cases"][0]["name"] == "my-case"


def test_rerun_into_same_directory_removes_stale_histories(tmp_path):
    out = tmp_path / "r"
    assert main(["run", "spherical-rest", "--no-optimum", "--out", str(out)]) == 0
    assert (out / "spherical-rest" / "osculating.csv").exists()
    assert main(["run", "spherical-rest", "--no-optimum", "--laws", "lagrange",
                 "--out", str(out)]) == 0
    assert (out / "spherical-rest" / "lagrange.csv").exists()
    assert not (out / "spherical-rest" / "osculating.csv").exists()


def test_result_files_honour_the_umask(tmp_path):
    import os

    from benchmark.io import atomic_write_text

    old = os.umask(0o022)
    try:
        path = atomic_write_text(tmp_path / "x.json", "{}")
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o644
