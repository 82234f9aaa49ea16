"""The studies behind REPORT.md's verdicts (benchmark/studies/paper.py) and its verdict vocabulary.

References: analytic values (uniformly turning rate direction; gyroscopic torque of a
principal-axis spin; the body rate of an inertial w0 under q0 = 180 deg about z), the adaptive
reference simulator for the miss at T + dt (a different integrator from the coast used here),
and synthetic study rows for the verdict logic.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from benchmark.studies import paper as ps
from benchmark.studies.claims import VERDICTS
from solvers.simulators.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent


def test_direction_rate_of_a_uniformly_turning_rate():
    # analytic: w = |w| [cos(Om t), sin(Om t), 0] turns at Om rad/s
    t = np.linspace(0, 10, 2001)
    om = 0.3
    w = 2.0 * np.stack([np.cos(om * t), np.sin(om * t), 0 * t], axis=1)
    np.testing.assert_allclose(ps.direction_rate(t, w)[5:-5], om, rtol=1e-5)


def test_interval_peaks_finds_the_humps():
    t = np.arange(0, 100, 0.1)
    y = np.exp(-((t - 30) / 5) ** 2) + 0.5 * np.exp(-((t - 70) / 5) ** 2)
    peaks = ps.interval_peaks(t, y, 1.0)
    assert [round(p) for p, _ in peaks] == [30, 70]
    assert peaks[0][1] == pytest.approx(1.0, abs=1e-3)


def test_torque_breakdown_analytic():
    from benchmark.cases.casefile import load_case, resolve_case

    case = load_case(resolve_case("paper-3"))
    t = np.linspace(0, case.duration, 11)
    w = np.tile([0.01, 0.02, 0.0], (t.size, 1))
    history = {"t": t, "w": w, "w_dot_des": np.zeros_like(w)}
    b = ps.torque_breakdown(case, history)
    gyro = np.cross(w[0], case.inertia @ w[0])  # analytic: w x I w, no bias
    assert b["gyro_max"] == pytest.approx(np.linalg.norm(gyro), rel=1e-12)
    assert b["accel_L2"] == 0 and b["gyro_over_accel"] is None


def test_terminal_findings_agree_with_the_reference_simulator(paper_cases):
    case = paper_cases["paper-1"]
    sim = simulate(case, "lagrange")
    f = ps.terminal_findings(case, sim)
    assert f["miss_T_next_deg"] == pytest.approx(sim.err_T_next_deg, abs=1e-8)
    assert f["miss_fixed_qT_at_T_next_deg"] > 50 * f["miss_T_next_deg"]
    assert 0 < f["max_rate_error_time"] < case.duration


def test_reading_cases(paper_cases):
    from solvers.core.dynamics import propagate_torque_free

    case = paper_cases["paper-3"]
    readings = ps.reading_cases(case, draws=2)
    inertial, _ = readings["slew at 10 s (inertial w0)"]
    # analytic: q0 = [0, 0, 1, 0] is 180 deg about z, so body = diag(-1, -1, 1) inertial
    np.testing.assert_allclose(inertial.w0, case.w0 * [-1, -1, 1], atol=1e-15)
    coast, start = readings["coast 10 s, 170 s slew (body w0)"]
    q, w = propagate_torque_free(case.q0, case.w0, case.inertia, case.momentum_bias, 10.0)
    assert coast.duration == case.duration - 10.0 and start == ps.PAPER_START
    np.testing.assert_allclose(coast.w0, w, atol=1e-15)
    draw, _ = readings["rounding draw 0"]
    assert 0 < np.max(np.abs(draw.qT - case.qT)) <= 2 * ps.ROUNDING


def _row(label, late_time, peaks, lag, initial=0.05, late=0.01):
    return {"reading": label, "status": "ok", "J_M": 1.0, "initial_peak": initial,
            "initial_peak_paper_time": 10.5, "late_peak": late, "late_peak_paper_time": late_time,
            "peaks_paper_time": peaks, "peaks": [late] * len(peaks),
            "turns_paper_time": [late_time + lag], "turn_lag": lag}


def test_rate_error_verdict_logic():
    base = ps.READING_BASE
    holds = {"rows": [_row(base, 118.0, [118.0], 2.0)], "claim_time": 120.0, "case": "x"}
    assert ps.rate_error_verdict(holds)["verdict"] == "holds"
    partly = {"rows": [_row(base, 83.0, [53.0, 83.0, 112.0], 15.0)], "claim_time": 120.0,
              "case": "x"}
    v = ps.rate_error_verdict(partly)
    assert v["verdict"] == "holds partly" and "not supported" in v["why"]
    fails = {"rows": [_row(base, 83.0, [53.0, 83.0], 15.0, initial=0.001)],
             "claim_time": 120.0, "case": "x"}
    assert ps.rate_error_verdict(fails)["verdict"] == "fails"
    assert ps.rate_error_verdict({"rows": [], "claim_time": 120.0, "case": "x"})["verdict"] \
        == "not reproduced"


def test_dt_convergence_is_first_order_on_a_short_slew(paper_cases):
    case = paper_cases["paper-1"].with_changes(duration=20.0)
    conv = ps.dt_convergence([case], dt_values=(1.0, 0.5, 0.25))
    orders = conv["orders"][case.name]
    for key in ("attitude_deg", "rate_deg_s", "torque"):
        assert 0.7 < orders[key] < 1.5, (key, orders)
    assert all(r["samples"] > 0 for r in conv["rows"])


def test_committed_report_uses_the_verdict_vocabulary():
    summary = json.loads((ROOT / "results" / "paper" / "summary.json").read_text())
    verdicts = {c["verdict"] for c in summary["claims"]}
    assert verdicts <= set(VERDICTS), verdicts
    assert summary["rate_error_study"]["verdict"]["verdict"] in VERDICTS


def test_every_figure_has_a_caption_naming_case_clock_and_verdict():
    from benchmark.report.figures import CAPTIONS, FIGURES, STUDY_FIGURES, caption

    assert set(FIGURES) | set(STUDY_FIGURES) == set(CAPTIONS)
    claims = [{"claim": "c", "source": "Figs 9-10", "verdict": "holds partly"}]
    text = caption("fig10_rate_error_small", claims)
    assert "case: paper-3" in text and "clock:" in text and "**holds partly**" in text
    assert "Illustration" in caption("fig13_body_z_sphere", claims)


def test_captions_name_the_paper_figure_and_attach_claims_by_any_part_of_their_source():
    from benchmark.report.figures import caption

    claims = [{"claim": "Jr close to linear", "source": "Fig 6, Eq 64", "verdict": "holds partly"},
              {"claim": "reached at T", "source": "Figs 4-5", "verdict": "holds"}]
    assert caption("fig09_rate_error", []).startswith("*Figure 9 (paper Fig. 9)*: ")
    six = caption("fig06_Jr", claims)
    assert six.startswith("*Figure 6 (paper Fig. 6)*") and "**holds partly**" in six
    assert "Illustration" not in six and "deg/s" in six
    assert "\"reached at T\"" in caption("fig04_error_paper1", claims)
    assert "\"reached at T\"" in caption("fig05_error_near_T_paper1", claims)
    assert "Jr close" not in caption("fig07_error_agile", claims)
    for name, number in (("fig10b_rate_error_readings", "10b"), ("fig14_dt_convergence", "14")):
        assert caption(name, []).startswith(f"*Figure {number} (slewbench; no paper counterpart)*")


def test_the_report_says_whether_fast_turns_fall_on_error_minima():
    from benchmark.studies.paper_report import turn_trough_sentence

    row = {"reading": "r", "fast_turns_paper_time": [65.0, 98.0, 140.0],
           "fast_turn_to_trough": [0.5, 1.0, 12.0], "troughs_paper_time": [65.5, 97.0, 128.0]}
    text = turn_trough_sentence(row)
    assert "2 of the 3 fast turns" in text and "65 s, 98 s" in text and "dips" in text
    row["fast_turn_to_trough"] = [5.0, 6.0, 12.0]
    assert "No fast turn" in turn_trough_sentence(row)


def test_rate_error_study_finds_the_minima_of_the_error():
    # the trough finder is interval_peaks of -y: a dip between two humps is found
    t = np.arange(0, 100, 0.1)
    y = np.exp(-((t - 30) / 8) ** 2) + np.exp(-((t - 70) / 8) ** 2)
    troughs = [(p, -v) for p, v in ps.interval_peaks(t, -y, 1.0)]
    assert [round(p) for p, _ in troughs] == [50]
