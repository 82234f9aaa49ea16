"""The committed reproduction (results/paper) matches a fresh run of the code.

Tolerances: J_M, J*, Jr and peak torque to 1e-6 relative (the simulator and the certified
optimum are accurate to ~1e-9; the margin covers BLAS / platform differences); gaps to 1e-6
absolute; terminal errors to 1e-8 deg (deg/s) absolute, well below every quoted value except
the osculating law's machine-precision zeros. The fresh run uses an empty optimum cache in a
temporary directory, so the optimum columns are recomputed too.
"""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from benchmark.cli import main

ROOT = Path(__file__).resolve().parent.parent
COMMITTED = ROOT / "results" / "paper"

REL = {"J_M": 1e-6, "Jr": 1e-6, "peak_torque": 1e-6}
ABS = {"gap": 1e-6, "gap_matched": 1e-6, "err_T_deg": 1e-8, "err_T_next_deg": 1e-8,
       "rate_err_T_deg_s": 1e-8}


def _read(path):
    with open(path, newline="") as fh:
        lines = [line for line in fh if not line.startswith("#")]
    return {(r["case"], r["law"]): r for r in csv.DictReader(lines)}


def _compare(fresh, committed, cases):
    keys = [k for k in committed if k[0] in cases]
    assert keys, "no committed rows for these cases"
    assert set(k for k in fresh if k[0] in cases) == set(keys)
    for key in keys:
        a, b = fresh[key], committed[key]
        assert a["status"] == b["status"], key
        for col, rel in REL.items():
            if b[col] == "" or a[col] == "":
                assert a[col] == b[col], (key, col)
                continue
            assert float(a[col]) == pytest.approx(float(b[col]), rel=rel), (key, col)
        for col, tol in ABS.items():
            if b[col] == "" or a[col] == "":
                assert a[col] == b[col], (key, col)
                continue
            assert math.isclose(float(a[col]), float(b[col]), rel_tol=0, abs_tol=tol), (key, col)


def _fresh(tmp_path_factory, cases, extra=()):
    out = tmp_path_factory.mktemp("reproduce")
    cache = tmp_path_factory.mktemp("cache")
    rc = main(["reproduce", "--out", str(out), "--cases", ",".join(cases), "--cache-dir",
               str(cache), *extra])
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def fresh_paper1(tmp_path_factory):
    return _fresh(tmp_path_factory, ["paper-1"], ["--no-pdf", "--no-study"])


def test_committed_files_exist():
    for name in ("REPORT.md", "summary.json", "table.md", "table.csv", "table.tex",
                 "sensitivity_lambda.csv", "sensitivity_dt.csv", "figures/fig03_sensitivity.png",
                 "figures/fig13_body_z_sphere.png"):
        assert (COMMITTED / name).is_file(), name
    tex = (COMMITTED / "table.tex").read_text()
    assert r"\toprule" in tex and r"\bottomrule" in tex


def test_a_reproduction_of_one_case_draws_only_its_figures(fresh_paper1):
    """The figures of the agile cases are left out when they did not run (Fig 7 once raised
    KeyError 'paper-2' on a reproduction of paper-1 alone)."""
    drawn = {p.name for p in (fresh_paper1 / "figures").glob("*.png")}
    assert {"fig04_error_paper1.png", "fig05_error_near_T_paper1.png", "fig06_Jr.png"} <= drawn
    assert not drawn & {"fig07_error_agile.png", "fig09_rate_error.png",
                        "fig13_body_z_sphere.png"}


def test_committed_paper1_rows_match_fresh_run(fresh_paper1):
    """paper-1: lagrange, osculating and the optimum (fresh IPOPT solves) against results/paper."""
    _compare(_read(fresh_paper1 / "table.csv"), _read(COMMITTED / "table.csv"), {"paper-1"})
    report = (fresh_paper1 / "REPORT.md").read_text()
    assert "Errata" in report and "triangle inequality" in report


@pytest.mark.slow
def test_committed_tables_match_full_fresh_run(tmp_path_factory):
    out = _fresh(tmp_path_factory, ["paper-1", "paper-2", "paper-3"], ["--no-pdf"])
    _compare(_read(out / "table.csv"), _read(COMMITTED / "table.csv"),
             {"paper-1", "paper-2", "paper-3"})
    assert (COMMITTED / "table.md").read_text().splitlines()[0] == \
        (out / "table.md").read_text().splitlines()[0]


def test_reproduce_bad_input_exits_2(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--dpi", "0"]) == 2
    assert "--dpi" in capsys.readouterr().err
    assert main(["reproduce", "--out", str(tmp_path), "--cases", "no-such-case"]) == 2


def test_sensitivity_cli_rejects_bad_values(tmp_path, capsys):
    assert main(["sensitivity", "paper-1", "--param", "dt", "--values", "0.7", "--out",
                 str(tmp_path), "--no-optimum"]) == 2
    assert "whole multiple" in capsys.readouterr().err
    assert main(["sensitivity", "paper-1", "--param", "mass", "--values", "1", "--out",
                 str(tmp_path), "--no-optimum"]) == 2
    assert main(["sensitivity", "paper-1", "--param", "w0_scale", "--values", "x", "--out",
                 str(tmp_path), "--no-optimum"]) == 2
    assert main(["sensitivity", "paper-1", "--param", "asymmetry", "--values", "1.2", "--out",
                 str(tmp_path), "--no-optimum"]) == 2
    assert main(["sensitivity", "paper-1", "--param", "bias", "--values", "5000", "--out",
                 str(tmp_path), "--no-optimum"]) == 2
    assert not list(tmp_path.iterdir())  # nothing written for bad input


def test_vary_case_semantics(paper_cases):
    import numpy as np

    from benchmark.studies.sensitivity import vary_case
    from solvers.core.attitude import eigen_angle

    base = paper_cases["paper-1"]
    c = vary_case(base, "dt", 0.5)
    assert c.sample_period == 0.5 and np.allclose(c.wT, base.wT)  # target state kept
    assert vary_case(base, "slew_angle", 60.0).slew_angle == pytest.approx(np.radians(60.0))
    a = vary_case(base, "asymmetry", 0.3).inertia.diagonal()
    assert np.allclose(a, [1300, 1000, 700])
    assert np.allclose(vary_case(base, "w0_scale", 2.0).w0, 2 * base.w0)
    assert np.linalg.norm(vary_case(base, "bias", 5.0).momentum_bias) == pytest.approx(5.0)
    c = vary_case(base, "duration", 90.0)
    assert c.duration == 90.0 and eigen_angle(c.qT, base.qT) < 1e-15 and np.allclose(c.wT, base.wT)


def test_noise_study_monte_carlo(paper_cases):
    from benchmark.run import RunOptions
    from benchmark.studies.sensitivity import run_study
    from solvers.simulators.simulate import SimulationOptions

    base = paper_cases["paper-1"].with_changes(duration=20.0)
    opts = RunOptions(laws=("lagrange",), simulation=SimulationOptions(seed=3), optimum=None)
    study = run_study(base, "noise_arcsec", [0.0, 10.0], opts, draws=3)
    rows = {r["value"]: r for r in study["rows"]}
    assert rows[0.0]["draws"] == 3 and rows[0.0]["J_M_std"] <= 1e-12 * rows[0.0]["J_M"]
    assert rows[10.0]["J_M_std"] > 0 and rows[10.0]["err_T_next_deg_std"] > 0


def test_dt_study_with_the_optimum_gives_gaps_against_the_analytic_optimum(paper_cases):
    """A dt study shares one optimum across dt values; its gaps are run_case's.

    Reference: spherical body rest to rest, J* = 12 I^2 Phi^2 / T^3 (analytic).
    """
    from benchmark.run import RunOptions
    from benchmark.studies.sensitivity import run_study
    from solvers.core.case import Case
    from solvers.optimal_control.optimum import OptimumOptions

    inertia, phi, T = 2.0, np.radians(40.0), 8.0
    base = Case.build("sphere", [inertia] * 3, T, 1.0, [0, 0, 0, 1], [0, 0, 0],
                      [0, 0, np.sin(phi / 2), np.cos(phi / 2)], wT=[0, 0, 0])
    opts = RunOptions(laws=("osculating",), matched_gap=False, curvature_audit=False,
                      optimum=OptimumOptions(search=False, mesh_intervals=8, hs_intervals=40))
    study = run_study(base, "dt", [1.0, 0.5], opts)
    J_star = 12 * inertia**2 * phi**2 / T**3
    for row in study["rows"]:
        assert row["J_opt"] == pytest.approx(J_star, rel=1e-9)
        assert row["gap"] == pytest.approx((row["J_M"] - J_star) / J_star, rel=1e-9, abs=1e-12)
