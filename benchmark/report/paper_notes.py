"""The one source of the paper's errata, the interpretation choices and the verified equations.

``docs/errata.md``, ``docs/interpretation.md``, ``docs/verified-equations.md`` and the
``REPORT.md`` written by ``slewbench reproduce`` render these lists; nothing is copied by hand. In the Markdown files the rendered text sits between the markers
``<!-- BEGIN generated:NAME -->`` and ``<!-- END generated:NAME -->``;
``python -m benchmark.report.paper_notes`` rewrites those blocks and
``python -m benchmark.report.paper_notes --check`` (and ``tests/test_docs.py``) fails when a block differs
from what these lists render. README's results table is rendered the same way from the
committed ``results/paper/summary.json``: after ``slewbench reproduce --out results/paper`` run
``python -m benchmark.report.paper_notes`` to refresh it.

Equation numbers are the paper's (Tanygin, "Closed-loop near-optimal slew control using
interpolation polynomials without angular velocity"). Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from ..io import REPO_ROOT

__all__ = ["ERRATA", "INTERPRETATIONS", "VERIFIED", "render", "GENERATED_FILES",
           "update_file", "check_files"]

#: (where, what is wrong and what is right, test that checks it)
ERRATA = [
    ("Eq 4", "the coefficient of (u x phi_dot) is wrong by a factor 1/phi; correct: "
             "-phi_dot [sin(phi)/phi - 2(1 - cos phi)/phi^2] (u x phi_dot), phi_dot = u.phi_dot "
             "the rate of the angle. The other terms of Eq 4 are right.",
     "tests/test_attitude.py::test_paper_eq4_coefficient_is_wrong_and_ours_is_right"),
    ("Eq 7", "the small-angle series' term (phi phi_dot / 6)(u x phi_dot) should read "
             "(phi^2 phi_dot / 12)(u x phi_dot). As printed the series leaves a residual of "
             "order phi against the exact Eq 4 (corrected); with the corrected term the residual "
             "is of order phi^3 (fitted log-log slopes 0.99 and 3.00 for phi from 0.1 to 0.001 rad). slewbench uses power series of "
             "c1, c2 and their derivatives instead of Eq 7.",
     "tests/test_small_angle_series.py::test_eq7_as_printed_first_order_corrected_third_order"),
    ("Eq 20", "p0''(t) = 2(3t - 2T)/(T dt (T + dt)), not 2(3t - T)/(T dt (T + dt)) "
              "(differentiate Eq 16).",
     "tests/test_polynomials.py::test_eq20_as_printed_is_wrong"),
    ("Eq 44", "r~T'(t) = -lambda(1 + 2tau - 2tau lambda - 3tau^2 lambda)/((1 + lambda)(1 + "
              "2lambda)), not -lambda(1 + 2lambda - ...).",
     "tests/test_polynomials.py::test_eq44_as_printed_is_wrong"),
    ("Eqs 57-58", "the time derivatives are printed on the constant coefficients (delta "
                  "phi_{k|k}, delta phi_{k|N} with dots) instead of on the basis functions; "
                  "correct: phi^' = delta phi_{k|k} r~'_{k|k} + phi_{k|N} p~'_{k|N} + delta "
                  "phi_{k|N} r~'_{k|N}, and the same with second derivatives (as Eqs 35-36 "
                  "have it).",
     "tests/test_eq56_59.py::test_eq57_58_are_time_derivatives_of_eq56"),
    ("Eq 59", "the first term is printed I w^ (the desired rate); Euler's equation (Eq 53) "
              "needs I w^' (the desired acceleration).",
     "tests/test_eq56_59.py::test_eq59_uses_the_desired_acceleration"),
    ("Eqs 49-51", "with only the four point constraints the least-curvature problem over [0, T] "
                  "is degenerate (infimum 0); over [-dt, T + dt] its minimiser is the natural "
                  "cubic spline, not the single 4-point cubic (J_min/J_cubic = 0.990-0.994 on "
                  "the paper's cases).",
     "tests/test_convex.py::test_cubic_is_not_the_minimiser, "
     "tests/test_convex.py::test_zero_to_T_problem_is_degenerate"),
    ("Eq 62", "T is placed inside diag[...] unlike Eqs 60-61 (harmless: the same scaling).",
     "tests/test_sensitivity.py::test_closed_form_matches_finite_differences_of_fitted_cubic"),
    ("Eq 63", "a linearisation: the exact rate-error dynamics under Eq 59 are "
              "I e' + e x I w + w x I e + e x I e + e x h = 0 (the quadratic term e x I e is "
              "omitted; on paper case 3 the printed form leaves a residual of 4e-3 of |I e'|, "
              "the exact form 1e-13).",
     # rendered into docs/errata.md and results/paper/REPORT.md, so it changes with them:
     # measure_claims is now in benchmark/studies/claims.py
     "REPORT.md claim 'rate-error dynamics' (benchmark/reproduce.py, measure_claims)"),
    ("Fig 3 text", "'less sensitive as the maneuver progresses' does not hold for S_r(k|N): "
                   "its minimum is 10/21 at lambda = 2/5 and it returns to 1 at lambda = 1.",
     "tests/test_sensitivity.py::test_numeric_maximum_over_tau_agrees_with_closed_form"),
    ("Example 3", "the inertia diag(4500, 2500, 1500) kg m^2 violates the triangle inequality of "
                  "principal moments (4500 > 2500 + 1500): no rigid body has it. "
                  "cases/paper-3.toml runs it as published with allow_unphysical_inertia = true.",
     "tests/test_casefile.py::test_inertia_triangle_inequality"),
    ("Examples text", "the Lagrange law does not pass through the attitude at T + dt, although "
                      "the guidance law is described as passing through it: it misses qT_next by "
                      "0.0095 deg (case 1), 0.10 deg (case 2) and 0.39 deg (case 3), because the "
                      "body coasts torque-free after T with the rate it actually has.",
     "tests/test_laws.py::test_paper_case_1_cost_and_error_at_next_measurement"),
]

#: (short name, the choice slewbench makes where the paper is silent)
INTERPRETATIONS = [
    ("Inertia of cases 1-2", "the paper gives no moment for the spherical body of cases 1 and 2; "
     "slewbench uses 1000 kg m^2. J_M scales with I^2 (the torque is I times the acceleration), "
     "so only the gaps and the shapes are comparable with other choices; the rate and "
     "acceleration errors of Figs 9-12 do not depend on it for a spherical body."),
    ("Maneuver start time 10 s", "read as the paper's plotting clock: the slew of T = 180 s "
     "starts at 10 s on the paper's time axis, so q(0 s), q(180 s) and q(181 s) of the Examples "
     "are at slew times 0, T and T + dt. slewbench's time axis is the slew time (paper time "
     "minus 10 s). The other reading (a 10 s coast, then a 170 s slew) is run beside it for "
     "Figs 9-10 in REPORT.md."),
    ("Frame of w0", "w0 is a body rate (body axes), as in Eq 3; REPORT.md also shows what "
     "changes if it were given in inertial axes."),
    ("Printed quaternions", "the paper prints 4 digits; quaternions within 1e-3 of unit norm are "
     "normalised (q / |q|), others are an input error. REPORT.md shows how much the Figs 9-10 "
     "peaks move under a +-0.5e-4 rounding of each component."),
    ("q(-dt)", "the measurement before the start is the attitude dt before t = 0 coasting "
     "torque-free backwards from (q0, w0); the Lagrange law never sees w0."),
    ("Target rate", "a case gives qT_next (attitude at T + dt, as in the paper) or wT; the other "
     "is derived (root-find of the torque-free coast; closed form for a spherical body without "
     "bias). The Lagrange law uses (qT, qT_next); the osculating law and the optimum use "
     "(qT, wT)."),
    ("Changing dt", "keeps (qT, wT) and recomputes qT_next (Case.with_sample_period); reusing "
     "the case's qT_next with a smaller dt would double the target rate."),
    ("After T", "every law coasts torque-free; the error at T + dt is against qT_next, the "
     "target's own torque-free coast from (qT, wT) (what Figs 5 and 8 plot after T). REPORT.md "
     "also gives the error against the fixed qT."),
    ("Rotation-vector branch", "phi_{k|N} is the branch phi + 2 pi n u nearest the previous "
     "update's value (principal at k = 0), continuous through 180 deg; with principal branches "
     "only, paper case 2 reverses its slew."),
    ("Osculating law near T", "Eq 1 is singular at T: feedback to T - eps, then its last cubic "
     "open loop to T; eps (terminal_margin) defaults to min(dt, T/100) = 1 s on the paper's "
     "cases, and the terminal errors it gives are in the results table."),
    ("Cost", "J_M = integral of M.M over [0, T] only, no 1/2 factor, N m and s."),
    ("Sensitivities (Eqs 60-62)", "T is the remaining span T_k = T - k dt, lambda = dt / T_k, "
     "tau in [0, 1] over the first sample period; the 'constant acceleration trajectory through a "
     "control point' meets that one control point over T_k (displacement Phi from rest: "
     "a = 2 Phi / T_k^2; slope change delta: a = delta / T_k) and has scaled sensitivity 1, so "
     "'four times' means S <= 4."),
    ("Case of Figs 9-13", "the paper does not say which case Figs 9-13 show; slewbench uses the "
     "asymmetric agile case 3 (Fig 13 is called 'agile', and for the spherical case 2 the "
     "acceleration error of Figs 11-12 is identically zero). Figs 9-10 are also shown for "
     "case 2."),
    ("Measurement noise", "(--noise-arcsec) each attitude measurement is q (x) exp(n), "
     "n ~ N(0, sigma^2) per body axis, seeded; the osculating law's rate feedback is noise-free."),
]

#: (equations, what is checked, test) for the equations found correct as printed
VERIFIED = [
    ("Eq 1", "osculating law: reproduces the eigen-axis cubic (rest to rest) and a principal-axis "
     "slew of an asymmetric body", "tests/test_laws.py::test_osculating_reproduces_eigen_axis_cubic"),
    ("Eq 2", "quaternion of a rotation vector = matrix exponential",
     "tests/test_attitude.py::test_quaternion_matches_matrix_exponential"),
    ("Eq 3", "body rate from the rotation vector: finite differences of R = exp([phi x])",
     "tests/test_attitude.py::test_rate_and_acceleration_match_rotation_matrix_derivatives"),
    ("Eq 4 (corrected)", "time derivative of Eq 3, by finite differences along random paths",
     "tests/test_properties.py::test_accel_is_time_derivative_of_rate"),
    ("Eqs 5-6", "small-angle series of q and w: residual of order phi^2 and phi^3",
     "tests/test_small_angle_series.py::test_eq6_residual_is_third_order"),
    ("Eqs 11-14", "4-point Lagrange basis and its derivatives, typed from the paper, sympy",
     "tests/test_polynomials.py::test_lagrange_hat_basis_and_derivatives_match_sympy"),
    ("Eqs 15-22 (except 20)", "derivative forms are the derivatives of the value forms",
     "tests/test_polynomials.py::test_derivative_forms_are_derivatives_of_value_forms"),
    ("Eqs 23-27", "interpolation properties of the basis",
     "tests/test_polynomials.py::test_basis_interpolation_properties_eqs_23_to_27"),
    ("Eqs 30-33", "tilde form equals the hat combinations",
     "tests/test_polynomials.py::test_tilde_form_equals_hat_combinations_eqs_30_to_33"),
    ("Eqs 37-48 limit", "the tilde basis tends to the 2-point osculating basis as dt -> 0",
     "tests/test_polynomials.py::test_small_sample_period_limit_is_the_osculating_basis"),
    ("Eq 50", "the rest-to-rest minimiser of the curvature is the cubic",
     "tests/test_convex.py::test_rest_to_rest_trajectory_is_the_cubic"),
    ("Eqs 52-53", "minimum-torque problem: the analytic optimum J* = 12 I^2 Phi^2 / T^3",
     "tests/test_optimum.py::test_spherical_rest_to_rest_is_the_eigen_axis_cubic"),
    ("Eqs 56-59", "the hybrid law: a near-cubic slew converging as dt shrinks",
     "tests/test_laws.py::test_lagrange_near_cubic_and_converging_as_dt_shrinks"),
    ("Eqs 60-62", "closed-form scaled sensitivities against finite differences of the fitted "
     "cubic", "tests/test_sensitivity.py::test_closed_form_matches_finite_differences_of_fitted_cubic"),
    ("Eq 64", "Jr of the eigen-axis cubic equals its analytic value 3 Phi / T",
     "tests/test_jr.py::test_jr_of_the_eigen_axis_cubic"),
]


def _render_errata():
    lines = ["| where | erratum | checked by |", "|---|---|---|"]
    lines += [f"| {w} | {what.replace('|', chr(92) + '|')} | `{test}` |" for w, what, test in ERRATA]
    return "\n".join(lines)


def _render_interpretations():
    return "\n".join(f"- **{name}**: {text}" for name, text in INTERPRETATIONS)


def _render_verified():
    lines = ["| equations | what is checked | test |", "|---|---|---|"]
    lines += [f"| {eq} | {what} | `{test}` |" for eq, what, test in VERIFIED]
    return "\n".join(lines)


def _render_results():
    """README's results table from the committed reproduction (results/paper/summary.json)."""
    import json

    from .tables import summary_rows

    summary = json.loads((ROOT / "results" / "paper" / "summary.json").read_text())
    pct = lambda v: "" if v is None else ("0" if v == 0 else f"{v:+.2%}")  # noqa: E731
    lines = ["| case | law | J_M [N^2 m^2 s] | gap | gap_matched |", "|---|---|---:|---:|---:|"]
    for r in summary_rows(summary):
        lines.append(f"| {r['case']} | {r['law']} | {r['J_M']:.6g} | {pct(r.get('gap'))} | "
                     f"{pct(r.get('gap_matched'))} |")
    return "\n".join(lines)


_RENDER = {"errata": _render_errata, "interpretations": _render_interpretations,
           "verified": _render_verified, "results": _render_results}


def render(name: str) -> str:
    """Markdown of one list: ``"errata"``, ``"interpretations"``, ``"verified"`` or
    ``"results"`` (README's table, read from the committed ``results/paper/summary.json``)."""
    return _RENDER[name]()


ROOT = REPO_ROOT
#: files holding generated blocks, relative to the repository root
GENERATED_FILES = ("README.md", "docs/errata.md", "docs/interpretation.md",
                   "docs/verified-equations.md")
_BLOCK = re.compile(r"(<!-- BEGIN generated:(\w+) -->\n)(.*?)(<!-- END generated:\2 -->)",
                    re.S)


def _rewrite(text: str) -> str:
    return _BLOCK.sub(lambda m: m.group(1) + render(m.group(2)) + "\n" + m.group(4), text)


def update_file(path: Path) -> bool:
    """Rewrite the generated blocks of ``path``; True when it changed."""
    text = path.read_text()
    new = _rewrite(text)
    if new != text:
        path.write_text(new)
    return new != text


def check_files(root: Path = ROOT) -> list[str]:
    """Files (relative paths) whose generated blocks differ from :func:`render`, or lack one."""
    stale = []
    for rel in GENERATED_FILES:
        text = (root / rel).read_text()
        if not _BLOCK.search(text) or _rewrite(text) != text:
            stale.append(rel)
    return stale


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if "--check" in argv:
        stale = check_files()
        for rel in stale:
            print(f"error: {rel}: generated block out of date "
                  "(run python -m benchmark.report.paper_notes)", file=sys.stderr)
        return 1 if stale else 0
    for rel in GENERATED_FILES:
        if update_file(ROOT / rel):
            print(f"updated {rel}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
