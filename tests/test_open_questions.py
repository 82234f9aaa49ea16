"""benchmark.studies.open_questions: the physical body, the dt fit, and answers decided by code.

The fast tests check the rule of the physical body on the real case 3, the fit of question 3 on
synthetic data, and that the Markdown's verdicts follow the numbers: a doctored result flips
them. The full study (about 3-4 minutes) runs under ``-m slow``.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from benchmark.studies.open_questions import (
    fit_dt,
    open_questions,
    physical_case,
    physical_moments,
)
from benchmark.studies.open_questions_report import open_questions_markdown, write_open_questions
from benchmark.cases.casefile import load_case, resolve_case
from solvers.core.case import satisfies_triangle_inequality


def test_physical_body_is_physical_and_near_case_3():
    c3 = load_case(resolve_case("paper-3"))
    m0 = np.diag(c3.inertia)
    assert not satisfies_triangle_inequality(m0)
    phys, kept_next = physical_case(c3, 0.01)  # built without allow_unphysical_inertia
    m1 = np.diag(phys.inertia)
    assert satisfies_triangle_inequality(m1)
    assert m1[0] <= 0.99 * (m1[1] + m1[2]) * (1 + 1e-12)
    assert np.linalg.norm(m1 - m0) / np.linalg.norm(m0) < 0.07
    # the same slew: boundary states kept, qT_next recomputed for the new body
    for k in ("q0", "w0", "qT", "wT"):
        np.testing.assert_allclose(getattr(phys, k), getattr(c3, k), atol=1e-12)
    assert not np.allclose(phys.qT_next, c3.qT_next, atol=1e-6)
    np.testing.assert_allclose(kept_next.qT_next, c3.qT_next, atol=1e-12)


def test_physical_moments_is_the_nearest_point():
    m0 = np.array([4500.0, 2500.0, 1500.0])
    m1 = physical_moments(m0, 0.01)
    assert abs(m1[0] - 0.99 * (m1[1] + m1[2])) < 1e-9  # on the boundary
    rng = np.random.default_rng(1)
    for _ in range(2000):  # no feasible point is closer
        p = m1 + rng.normal(scale=200.0, size=3)
        if p[0] <= 0.99 * (p[1] + p[2]) and p[0] >= p[1:].max():
            assert np.linalg.norm(p - m0) >= np.linalg.norm(m1 - m0) - 1e-9
    np.testing.assert_array_equal(physical_moments([3.0, 2.0, 2.0]), [3.0, 2.0, 2.0])


def test_fit_dt_recovers_coefficients_and_crossing():
    dts = np.array([1.0, 0.5, 0.25, 0.1])
    f = fit_dt(dts, -17.0 * dts + 88.0 * dts ** 2)
    assert f["a"] == pytest.approx(-17.0) and f["b"] == pytest.approx(88.0)
    assert f["dt_cross"] == pytest.approx(17 / 88) and f["dt_min"] == pytest.approx(17 / 176)
    assert abs(f["c0"]) < 1e-9
    assert fit_dt(dts, 5 * dts + dts ** 2)["dt_cross"] is None


def _law(J, gap=2.3, completed=True):
    return {"J_M": J, "gap": gap, "gap_matched": gap + 0.05, "err_T_deg": 1e-5,
            "err_T_next_deg": 0.3, "rate_err_T_deg_s": 0.3, "completed": completed}


def fake_result():
    """A result of the shape open_questions returns, with made-up numbers."""
    claims = [{"claim": c, "source": "Fig 7", "published": "holds", "physical": "holds",
               "measured_physical": "x"} for c in ("Cases 2-3: non-linear", "limited")]
    rows = {n: {"J_star": J, "status": "certified", "lagrange": _law(3.3 * J),
                "osculating": _law(3.3 * J)} for n, J in (("paper-3", 5943.3),
                                                          ("paper-3-physical", 5500.0))}
    q1 = {"rule": "r", "margin": 0.01, "moments_physical": [4317.6, 2680.6, 1680.6],
          "distance_rel": 0.059, "triangle_slack": 43.6, "target": "kept", "qT_next_shift_deg": 0.1,
          "wT_change_if_qT_next_kept_deg_s": 0.2, "rows": rows, "claims": claims}
    law2 = {"max_err_diff_deg": 0.3, "max_err_deg": 180.0, "max_path_diff_deg": 0.4,
            "peak_torque_2": 4.4, "peak_torque_3": 25.0, "max_torque_diff": 22.0,
            "J_M_2": 1100.0, "J_M_3": 19700.0}
    q2 = {"rows": {"lagrange": law2, "osculating": dict(law2)}, "wT_diff_deg_s": 0.01,
          "w_minus_dt_diff_deg": 0.001, "osculating_same_wT_max_err_diff_deg": 1e-9,
          "osculating_same_wT_J_M": 19000.0}
    dts = [1.0, 0.5, 0.25, 0.1]
    q3 = {"J_osculating": 19704.7, "J_osculating_dt_0.25": 19704.7,
          "window_edges": [0, 10, 170, 180],
          "rows": [{"dt": d, "J_lagrange": 19704.7 - 17 * d + 88 * d * d, "diff": -17 * d + 88 * d * d,
                    "rate_err_T_deg_s": 0.4 * d, "windows": [36 * d, 358 * d, -302 * d],
                    "trapz_minus_J": 1.0} for d in dts], "fit": fit_dt(dts, [-17 * d + 88 * d * d for d in dts])}
    laws4 = {law: {"J_M": 1100.0, "sign": 1, "turned_deg": 500.0, "gap_global": 2.3, "gap_same": 1.8}
             for law in ("lagrange", "osculating")}
    q4 = {"paper-2": {"J_global": 338.8, "sign_global": -1, "turned_global_deg": 600.0,
                      "J_same": 393.9, "status_same": "certified", "sign_same": 1,
                      "turned_same_deg": 400.0, "laws": laws4}}
    return {"physical_body": q1, "coincidence": q2, "dt_crossing": q3, "winding": q4,
            "seconds": {"total": 200.0}}


def test_markdown_has_four_sections_and_is_json_safe(tmp_path):
    r = fake_result()
    md = open_questions_markdown(r)
    assert md.startswith("## Open questions")
    assert [line for line in md.splitlines() if line.startswith("### ")] == [
        line for line in md.splitlines() if line.startswith("### ")][:4]
    assert sum(line.startswith("### ") for line in md.splitlines()) == 4
    assert md.count("*Answer.*") == 4 and md.count("*Question.*") == 4
    paths = write_open_questions(tmp_path, r)
    assert json.loads(paths["json"].read_text())["winding"]["paper-2"]["J_same"] == 393.9
    assert paths["markdown"].read_text().startswith("## Open questions")


def test_verdicts_follow_the_numbers():
    base = open_questions_markdown(fake_result())
    assert "keep their verdict" in base
    assert "not an approximation from above" in base
    assert "No: " in base  # gap of 180% to the restricted optimum: not a winding artefact
    assert "the target rate is the whole difference" in base

    r = fake_result()
    r["physical_body"]["claims"][1]["physical"] = "fails"
    assert "1 of 2 conclusions change verdict: limited (holds -> fails)" in \
        open_questions_markdown(r)

    r = fake_result()
    for row in r["dt_crossing"]["rows"]:
        row["diff"] = 17 * row["dt"] + 88 * row["dt"] ** 2
    r["dt_crossing"]["fit"] = fit_dt([x["dt"] for x in r["dt_crossing"]["rows"]],
                                     [x["diff"] for x in r["dt_crossing"]["rows"]])
    assert "approaches J_osc from above" in open_questions_markdown(r)

    r = fake_result()
    for law in r["winding"]["paper-2"]["laws"].values():
        law["gap_same"] = 0.1
    assert "Largely yes: " in open_questions_markdown(r)

    r = copy.deepcopy(fake_result())
    r["coincidence"]["osculating_same_wT_max_err_diff_deg"] = 0.2
    assert "the body enters beyond the target rate" in open_questions_markdown(r)


@pytest.mark.slow
def test_open_questions_end_to_end(tmp_path):
    r = open_questions(say=lambda s: None)
    json.dumps(r)
    q1 = r["physical_body"]
    assert satisfies_triangle_inequality(q1["moments_physical"])
    assert all(q1["rows"][n]["status"] == "certified" for n in q1["rows"])
    assert r["coincidence"]["rows"]["lagrange"]["max_err_diff_deg"] < 1.0
    assert all(w["J_same"] >= w["J_global"] * (1 - 1e-6) for w in r["winding"].values())
    write_open_questions(tmp_path, r)
