"""Minimum-time slews (solvers.optimal_control.min_time) against analytic and published optima.

Sources of the reference values:

* analytic: rest to rest through the angle Phi about a fixed axis with the torque magnitude
  held at u_max (accelerate for half the time, decelerate for the other half) gives
  Phi = 2 * (1/2) (u_max / I) (T/2)^2, so T = 2 sqrt(Phi I / u_max).
* Bilimoria and Wie, "Time-optimal three-axis reorientation of a rigid spacecraft", J. Guidance,
  Control, and Dynamics 16(3), 1993: unit spherical body, |M_i| <= 1, rest to rest 180 deg about
  a body axis; minimum time about 3.243, about 8.5% below the eigen-axis time 2 sqrt(pi).
* J. T. Betts, Practical Methods for Optimal Control and Estimation Using Nonlinear Programming,
  2nd ed., SIAM 2010, example asyq01: moments (5621, 4547, 2364) kg m^2, |M_i| <= 50 N m, rest
  to rest 150 deg about body x; minimum time 28.6304077 s.
"""

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from benchmark.cases.casefile import load_case
from solvers.core.case import Case
from solvers.optimal_control.min_time import (MinTimeOptions, eigen_axis_time,
                                              solve_min_time)

BETTS_T = 28.6304077  # s, Betts 2010, asyq01
BILIMORIA_WIE_T = 3.243  # Bilimoria and Wie 1993 (three significant digits published)


def _rest_to_rest(inertia, axis, angle, max_torque, duration=10.0):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    qT = np.concatenate([axis * math.sin(angle / 2), [math.cos(angle / 2)]])
    return Case.build("rest", inertia, duration, duration / 10, [0, 0, 0, 1], [0, 0, 0], qT,
                      wT=[0, 0, 0], max_torque=max_torque)


def _own_reintegration(case, phases):
    """Terminal attitude error (rad) of the published phases, integrated here with Euler's
    equations for a diagonal inertia written out component by component (not the library's
    dynamics) and q_dot = 1/2 q (x) [w, 0] (scalar last)."""
    I1, I2, I3 = np.diag(case.inertia)

    def rhs(_t, y, M):
        x, yq, z, w, p, q, r = y
        return [0.5 * (w * p + yq * r - z * q), 0.5 * (w * q + z * p - x * r),
                0.5 * (w * r + x * q - yq * p), -0.5 * (x * p + yq * q + z * r),
                (M[0] - (I3 - I2) * q * r) / I1, (M[1] - (I1 - I3) * r * p) / I2,
                (M[2] - (I2 - I1) * p * q) / I3]

    y = np.array([0, 0, 0, 1, 0, 0, 0], float)
    for phase in phases:
        y = solve_ivp(rhs, (0, phase["duration"]), y, args=(phase["torque"],), rtol=1e-12,
                      atol=1e-14, method="DOP853").y[:, -1]
    rel = abs(float(np.dot(y[:4], case.qT)))
    return 2 * math.acos(min(rel, 1.0)), float(np.linalg.norm(y[4:]))


def test_a_case_without_a_limit_has_no_minimum_time():
    case = load_case("cases/principal-axis-rest.toml")
    result = solve_min_time(case)
    assert result.status == "no_limit" and math.isnan(result.T)
    assert json.loads(json.dumps(result.to_dict()))["T"] is None


def test_eigen_axis_time_is_the_analytic_bang_bang_time():
    # Bilimoria and Wie's slew: Phi = pi, I = 1, u_max = 1 -> T = 2 sqrt(pi) = 3.5449
    case = load_case("cases/bilimoria-wie.toml")
    assert eigen_axis_time(case) == pytest.approx(2 * math.sqrt(math.pi), rel=1e-14)
    assert 2 * math.sqrt(math.pi) == pytest.approx(3.5449, abs=5e-5)
    # asymmetric body about a principal axis: the moment about that axis, the axis's bound
    case = _rest_to_rest([5621.0, 4547.0, 2364.0], [1, 0, 0], math.radians(150), [50.0] * 3)
    assert eigen_axis_time(case) == pytest.approx(
        2 * math.sqrt(math.radians(150) * 5621.0 / 50.0), rel=1e-14)


def test_single_axis_norm_bound_matches_the_analytic_time():
    # spherical body, norm bound: the eigen-axis bang-bang slew is time-optimal
    phi, inertia, u_max = math.radians(100), 10.0, 2.0
    case = _rest_to_rest([inertia] * 3, [0, 0, 1], phi, u_max)
    # the other target sign turns 260 deg and is slower; solving it only costs time here
    result = solve_min_time(case, MinTimeOptions(signs=(1,), starts=0))
    assert result.status == "certified", result.message
    assert result.certification == "switch-times"
    assert result.T == pytest.approx(2 * math.sqrt(phi * inertia / u_max), rel=1e-9)
    phases = result.switching["phases"]
    assert len(phases) == 2
    assert phases[0]["duration"] == pytest.approx(result.T / 2, rel=1e-9)
    np.testing.assert_allclose(phases[0]["torque"], [0, 0, u_max], atol=1e-7)


@pytest.fixture(scope="module")
def bilimoria_wie_run(tmp_path_factory):
    """``slewbench run``'s entry of the Bilimoria-Wie case, the minimum-torque optimum
    replaced by a stub (it is not what is tested here), and its summary written to disk."""
    import benchmark.optimum_cache
    from benchmark.run import RunOptions, run_case, write_run
    from solvers.optimal_control.optimum import OptimumOptions

    class NoOptimum:
        status, J, trajectory, message = "failed", None, None, "not solved in this test"

        def to_dict(self):
            return {"status": self.status, "J": None, "message": self.message}

    case = load_case("cases/bilimoria-wie.toml")
    options = RunOptions(optimum=OptimumOptions(), matched_gap=False, curvature_audit=False)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(benchmark.optimum_cache, "cached_optimum", lambda *a, **k: NoOptimum())
        outcome = run_case(case, options)
    out = tmp_path_factory.mktemp("bw")
    summary = json.loads(write_run([outcome], out, options).read_text())
    return case, summary


def test_bilimoria_wie_published_minimum_time(bilimoria_wie_run):
    case, summary = bilimoria_wie_run
    result = summary["cases"][0]["min_time"]  # as written to summary.json
    assert result["status"] == "certified", result["message"]
    assert result["certification"] == "switch-times"
    assert abs(result["T"] - BILIMORIA_WIE_T) < 5e-4  # the published three decimals
    saving = 1 - result["T"] / (2 * math.sqrt(math.pi))
    assert saving == pytest.approx(0.085, abs=5e-4)  # "about 8.5% faster"
    assert result["relative_difference"] < 1e-6  # collocation against switch times
    # time-reversal symmetry of a rest-to-rest slew of a sphere through pi: the x torque
    # switches once at T/2 and the switches of y mirror those of z about T/2
    T, axes = result["T"], result["switching"]["axes"]
    assert axes[0]["switch_times"] == pytest.approx([T / 2], rel=1e-6)
    y, z = sorted(axes[1]["switch_times"]), sorted(axes[2]["switch_times"])
    assert y == pytest.approx(sorted(T - t for t in z), rel=1e-6)
    # the bang-bang torque reaches the target when integrated independently
    err, rate = _own_reintegration(case, result["switching"]["phases"])
    assert err < 1e-7 and rate < 1e-7


def test_run_records_the_minimum_time_and_tables_show_it(bilimoria_wie_run):
    from benchmark.report.tables import format_text, summary_rows

    case, summary = bilimoria_wie_run
    entry = summary["cases"][0]
    assert {"status", "T", "message", "certification", "switching", "checks"} <= set(
        entry["min_time"])
    ratio = case.duration / entry["min_time"]["T"]
    rows = [r for r in summary_rows(summary) if r["law"] != "min_time"]
    assert rows and all(r["T_over_T_min"] == pytest.approx(ratio, rel=1e-12) for r in rows)
    text = format_text(summary)
    assert "T/T_min" in text and f"{ratio:.4f}" in text


def test_betts_asyq01_published_minimum_time():
    case = load_case("cases/betts-asyq01.toml")
    result = solve_min_time(case)
    assert result.status == "certified", result.message
    assert result.certification == "switch-times"
    assert abs(result.T / BETTS_T - 1) < 1e-6
    err, rate = _own_reintegration(case, result.switching["phases"])
    assert err < 1e-7 and rate < 1e-7


def test_solver_failure_is_a_result():
    case = load_case("cases/bilimoria-wie.toml")
    result = solve_min_time(case, MinTimeOptions(max_iter=1, starts=0, signs=(1,)))
    assert result.status in ("failed", "unconverged")
    assert result.message
    json.dumps(result.to_dict())


def test_run_table_shows_the_minimum_time_and_duration_over_it():
    from benchmark.report.tables import format_markdown, format_text

    law = {"status": "ok", "J_M": 2.0, "gap": 0.1, "gap_matched": 0.05, "Jr": 1.0,
           "peak_torque": 1.0, "err_T_deg": 0.0, "err_T_next_deg": 0.0, "rate_err_T_deg_s": 0.0}
    limited = {"name": "limited", "duration": 4.0, "laws": {"lagrange": law},
               "min_time": {"status": "certified", "T": 3.2}}
    plain = {"name": "plain", "duration": 10.0, "laws": {"lagrange": law}}
    text = format_text({"cases": [limited, plain]})
    assert "T_min [s]" in text and "T/T_min" in text
    rows = [line for line in text.splitlines() if line.startswith("limited")]
    assert "1.2500" in rows[0]  # 4.0 / 3.2
    assert "min_time" in rows[1] and "3.2" in rows[1]
    assert "1.2500" not in [line for line in text.splitlines() if line.startswith("plain")][0]
    assert "T/T_min" not in format_markdown({"cases": [plain]})


def test_run_without_the_optimum_skips_the_minimum_time():
    from benchmark.run import RunOptions, run_case

    case = load_case("cases/bilimoria-wie.toml")
    entry = run_case(case, RunOptions(optimum=None, curvature_audit=False))["entry"]
    assert "min_time" not in entry


@pytest.mark.slow
def test_a_norm_bound_whose_direction_turns_takes_the_collocation_route():
    # paper case 1 (initial and target rates) under |M| <= 0.3 N m: the time-optimal torque
    # stays on the bound with a direction that turns, so there are no switches to solve for
    case = load_case("cases/paper-1.toml").with_changes(max_torque=0.3)
    result = solve_min_time(case)
    assert result.status == "certified", result.message
    assert result.certification == "collocation-refined"
    assert result.checks["collocation_mesh_change"] < 1e-6
    assert result.T < case.duration  # the paper's 180 s slew is feasible under the bound


def test_the_switching_function_check_can_fail():
    # the minimum-principle check of the switch-time stage on the analytic norm-bound slew: 0
    # with the multipliers IPOPT returns, and clearly violated with the multipliers reversed
    # (the torque would then maximise the Hamiltonian: the time-maximal direction)
    from solvers.optimal_control import min_time_collocation as stage_1
    from solvers.optimal_control import min_time_switching as stage_2

    case = _rest_to_rest([10.0] * 3, [0, 0, 1], math.radians(100), 2.0)
    opt = MinTimeOptions(signs=(1,), starts=0, refinements=1)
    col, _ = stage_1.collocate(case, 1, opt)
    stage, message = stage_2.switch_time_stage(col, opt)
    assert stage is not None, message
    violation, checked = stage_2.switching_function_violation(col, stage, opt)
    assert violation < 1e-9 and checked > 0
    reversed_stage = dataclasses.replace(stage, lam=-stage.lam)
    assert stage_2.switching_function_violation(col, reversed_stage, opt)[0] > 1.0


def test_a_slew_that_starts_at_its_target_takes_no_time():
    case = _rest_to_rest([5.0, 4.0, 3.0], [1, 0, 0], 0.0, [1.0] * 3)
    result = solve_min_time(case)
    assert (result.status, result.T, result.certification) == ("certified", 0.0, "analytic")
