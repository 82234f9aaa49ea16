"""The sensitivity study (benchmark/studies/sensitivity.py): its progress bar, and that it computes
only what its rows report, with the optima of run_case."""

from pathlib import Path

import numpy as np
import pytest

from benchmark.cli import main
from benchmark.run import RunOptions, run_case
from benchmark.studies.sensitivity import run_study
from solvers.core.case import Case
from solvers.simulators.simulate import SimulationOptions

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def short_base(paper_cases):
    return paper_cases["paper-1"].with_changes(duration=20.0)


def _case_file(tmp_path):
    """paper-1 in 20 s (same target state): a quick case for the command line."""
    text = (ROOT / "cases" / "paper-1.toml").read_text()
    path = tmp_path / "short.toml"
    path.write_text(text.replace('name = "paper-1"', 'name = "short"')
                    .replace("duration = 180.0", "duration = 20.0"))
    return path


@pytest.mark.parametrize("param,values", [("w0_scale", "1,0.5"), ("noise_arcsec", "10")])
def test_no_progress_prints_no_bar(param, values, tmp_path, capsys):
    code = main(["sensitivity", str(_case_file(tmp_path)), "--param", param,
                 "--values", values, "--draws", "1", "--laws", "lagrange", "--no-optimum",
                 "--no-progress", "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert code == 0 and captured.err == ""
    assert "wrote " in captured.out


def test_the_bar_counts_values_laws_and_draws_and_leaves_the_rows_alone(short_base, capsys):
    options = RunOptions(laws=("lagrange",), optimum=None, simulation=SimulationOptions(seed=4))
    quiet = run_study(short_base, "noise_arcsec", [0.0, 10.0], options, draws=2,
                      progress=False)  # 2 values x 1 law x 2 draws
    assert capsys.readouterr().err == ""
    shown = run_study(short_base, "noise_arcsec", [0.0, 10.0], options, draws=2,
                      progress=True)
    err = capsys.readouterr().err
    assert "4/4" in err and "paper-1" in err  # all runs done, named by the case
    assert shown["rows"] == quiet["rows"]


@pytest.mark.slow  # the same bar as the test above, through the noise study's batches
def test_the_noise_study_bar_counts_levels_laws_and_draws(short_base, capsys):
    from benchmark.studies.noise import run_noise_study

    options = RunOptions(laws=("lagrange",), optimum=None, simulation=SimulationOptions(seed=2))
    quiet = run_noise_study(short_base, [0.0, 10.0], options, draws=3, laws=("lagrange",),
                            progress=False)
    assert capsys.readouterr().err == ""
    shown = run_noise_study(short_base, [0.0, 10.0], options, draws=3, laws=("lagrange",),
                            progress=True)
    assert "6/6" in capsys.readouterr().err
    assert shown["rows"] == quiet["rows"] and shown["draws_data"] == quiet["draws_data"]


def test_the_study_runs_no_curvature_audit(short_base, monkeypatch):
    """The rows do not report the Eq 51 audit that run_case adds for ``slewbench run``."""
    from benchmark import run

    def forbidden(*args, **kwargs):
        raise AssertionError("the study computes what its rows do not report")

    monkeypatch.setattr(run, "_curvature_audit", forbidden)
    options = RunOptions(laws=("lagrange",), optimum=None)
    study = run_study(short_base, "w0_scale", [1.0], options, progress=False)
    assert study["options"]["curvature_audit"] is False and len(study["rows"]) == 1


@pytest.mark.slow
def test_a_torque_study_has_run_cases_optima_and_no_extras(monkeypatch):
    """Each value's optimum and matched optima (family path, warm-started from the previous
    value) are those run_case solves on its own, to the certification tolerance; the study
    solves no minimum time and no curvature audit (its rows report neither)."""
    from benchmark import run
    from benchmark.studies.sensitivity import vary_case
    from solvers.optimal_control.optimum import OptimumOptions

    inertia, phi, T = 2.0, np.radians(40.0), 8.0
    base = Case.build("sphere", [inertia] * 3, T, 1.0, [0, 0, 0, 1], [0, 0, 0],
                      [0, 0, np.sin(phi / 2), np.cos(phi / 2)], wT=[0, 0, 0])
    optimum = OptimumOptions(search=False, mesh_intervals=8, hs_intervals=40)
    options = RunOptions(laws=("osculating",), optimum=optimum)
    values = [0.2, 0.12]  # inactive at 0.2 (|M*| peaks at 6 I phi / T^2 = 0.131 N m)
    reference = {v: run_case(vary_case(base, "max_torque", v), options)["entry"]
                 for v in values}

    def forbidden(*args, **kwargs):
        raise AssertionError("the study computes what its rows do not report")

    monkeypatch.setattr(run, "_min_time", forbidden)
    monkeypatch.setattr(run, "_curvature_audit", forbidden)
    study = run_study(base, "max_torque", values, options, progress=False)
    for row in study["rows"]:
        ref = reference[row["value"]]
        assert ref["optimum"]["status"] == row["optimum_status"] == "certified"
        assert row["J_opt"] == pytest.approx(ref["optimum"]["J"], rel=1e-7)
        law = ref["laws"][row["law"]]
        assert row["J_M"] == law["J_M"]
        for key in ("gap", "gap_matched"):  # None where that optimum is not certified
            if law[key] is None:
                assert row[key] is None, key
            else:
                assert row[key] == pytest.approx(law[key], rel=1e-6, abs=1e-9), key


@pytest.mark.slow
def test_an_infeasible_bound_is_decided_by_the_minimum_time_as_the_solver_does():
    """Rest-to-rest eigen-axis slew of a sphere under |M| <= 0.05 N m: the minimum time is
    2 sqrt(phi I / m) = 10.57 s (bang-bang), above T = 8 s. The study reports it infeasible
    from the minimum time, as solve_optimum does, without the search."""
    from benchmark.studies.sensitivity import _infeasible_by_min_time, vary_case
    from solvers.optimal_control.optimum import OptimumOptions, solve_optimum

    inertia, phi, T = 2.0, np.radians(40.0), 8.0
    base = Case.build("sphere", [inertia] * 3, T, 1.0, [0, 0, 0, 1], [0, 0, 0],
                      [0, 0, np.sin(phi / 2), np.cos(phi / 2)], wT=[0, 0, 0])
    case = vary_case(base, "max_torque", 0.05)
    options = OptimumOptions(search=False, mesh_intervals=8, hs_intervals=40)
    ours = _infeasible_by_min_time(case, options)
    solver = solve_optimum(case, options)
    assert ours.status == solver.status == "infeasible"
    assert np.isnan(ours.J) and np.isnan(solver.J)
    T_min = ours.certification["min_time"]["T"]
    assert T_min == pytest.approx(2 * np.sqrt(phi * inertia / 0.05), rel=1e-6)
    assert T_min == pytest.approx(solver.certification["min_time"]["T"], rel=1e-12)
    # a feasible bound is left to the search
    assert _infeasible_by_min_time(vary_case(base, "max_torque", 0.12), options) is None
