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

__all__ = ["ERRATA", "CLASSES", "INTERPRETATIONS", "VERIFIED", "citations", "render",
           "GENERATED_FILES", "update_file", "check_files"]

#: The errata, in three classes (each rendered as its own table, every row naming its class):
#:
#: * ``derived``: the printed formula or statement is wrong, shown by a derivation (sympy) or a
#:   numerical test that does not use the printed form's own claim;
#: * ``transcription``: the paper's text (a transcription of the typeset paper, whose accents:
#:   dots, hats, tildes, are not always where the typeset equation has them) shows a form that
#:   cannot be meant; the row says what the text shows and what the equation must be;
#: * ``reading``: the text admits more than one reading; the row gives the choice made, the
#:   alternatives and their effect on the numbers where measured.
#:
#: ``tests`` names the checks, each ``tests/<file>.py::<test function>``
#: (``tests/test_errata_citations.py`` fails on a name that does not exist).
ERRATA = [
    # ---- derived errors --------------------------------------------------------------------
    dict(cls="derived", where="Eq 4",
         printed="the coefficient of (u x phi_dot) carries an extra factor 1/phi",
         correct="-phi_dot [sin(phi)/phi - 2(1 - cos phi)/phi^2] (u x phi_dot), phi_dot = "
                 "u.phi_dot the rate of the angle; the other terms of Eq 4 are right",
         evidence="central differences of the body rate of R = exp([phi x]) along a cubic path "
                  "(not Eq 3 or Eq 4): the corrected form agrees to 1e-9, the printed one "
                  "differs by > 1e-4",
         tests=("tests/test_attitude.py::test_paper_eq4_coefficient_is_wrong_and_ours_is_right",)),
    dict(cls="derived", where="Eq 7",
         printed="the small-angle series' term (phi phi_dot / 6)(u x phi_dot)",
         correct="(phi^2 phi_dot / 12)(u x phi_dot)",
         evidence="against the exact (corrected) Eq 4 the printed series leaves a residual of "
                  "order phi, the corrected one of order phi^3 (fitted log-log slopes 0.99 and "
                  "3.00 for phi from 0.1 to 0.001 rad); slewbench uses power series of c1, c2 "
                  "and their derivatives instead of Eq 7",
         tests=("tests/test_small_angle_series.py::"
                "test_eq7_as_printed_first_order_corrected_third_order",)),
    dict(cls="derived", where="Eq 20",
         printed="p0''(t) = 2(3t - T)/(T dt (T + dt))",
         correct="p0''(t) = 2(3t - 2T)/(T dt (T + dt))",
         evidence="sympy's second derivative of Eq 12 (p0 typed from the paper): Eqs 15-19 and "
                  "21-22 as printed agree with sympy, Eq 20 does not (it differs by "
                  "-2/(dt (T + dt)))",
         tests=("tests/test_basis_as_printed.py::test_eqs_15_to_22_as_printed_against_sympy",
                "tests/test_polynomials.py::test_eq20_as_printed_is_wrong")),
    dict(cls="derived", where="Eq 44",
         printed="r~T'(t) = -lambda(1 + 2lambda - 2tau lambda - 3tau^2 lambda)/((1 + lambda)(1 + "
                 "2lambda))",
         correct="r~T'(t) = -lambda(1 + 2tau - 2tau lambda - 3tau^2 lambda)/((1 + lambda)(1 + "
                 "2lambda))",
         evidence="sympy: r~T = dt p+ (Eq 33) from Eq 14 typed from the paper, differentiated and "
                  "written in tau = t/dt, lambda = dt/T; Eqs 37-43 and 45-48 as printed agree "
                  "with it, Eq 44 does not",
         tests=("tests/test_basis_as_printed.py::test_eqs_37_to_48_as_printed_against_sympy",
                "tests/test_polynomials.py::test_eq44_as_printed_is_wrong")),
    dict(cls="derived", where="Eqs 49-51",
         printed="the single 4-point cubic is the least-curvature trajectory through the four "
                 "points",
         correct="with only the four point constraints the problem over [0, T] is degenerate "
                 "(infimum 0); over [-dt, T + dt] its minimiser is the natural cubic spline "
                 "(J_min/J_cubic = 0.990-0.994 over all axes, 0.989-0.996 per axis, on the "
                 "paper's cases)",
         evidence="a discretised minimiser against scipy's natural spline, and the degenerate "
                  "[0, T] problem",
         tests=("tests/test_convex.py::test_cubic_is_not_the_minimiser",
                "tests/test_convex.py::test_zero_to_T_problem_is_degenerate")),
    dict(cls="derived", where="Eq 63",
         printed="I e' + e x I w + w x I e + e x h = 0 as the rate-error dynamics under Eq 59",
         correct="I e' + e x I w + w x I e + e x I e + e x h = 0 (e = w^ - w): Eq 63 is the "
                 "linearisation and omits the quadratic term e x I e",
         evidence="sympy derives the exact form from Euler's equation (Eq 53) and Eq 59 alone; on "
                  "paper case 3, with e' from central differences of the simulated history (50 "
                  "samples per period, not the simulator's right-hand side), the printed form "
                  "leaves a residual of 4.2e-3 of max |I e'|, the exact form 1.0e-6 (the "
                  "differencing error)",
         tests=("tests/test_errata_evidence.py::test_eq63_exact_error_dynamics_by_sympy",
                "tests/test_errata_evidence.py::"
                "test_eq63_as_printed_leaves_a_residual_on_paper_case_3")),
    dict(cls="derived", where="Example 3",
         printed="the inertia diag(4500, 2500, 1500) kg m^2",
         correct="no rigid body has it: the principal moments violate the triangle inequality "
                 "(4500 > 2500 + 1500); cases/paper-3.toml runs it as published with "
                 "allow_unphysical_inertia = true",
         evidence="the published moments by arithmetic; the committed case file holds exactly "
                  "them and is rejected without the flag",
         tests=("tests/test_errata_evidence.py::"
                "test_example_3_body_violates_the_triangle_inequality",)),
    # ---- transcription points -------------------------------------------------------------
    dict(cls="transcription", where="Eqs 57-58",
         shows="the dots on the constant coefficients: delta phi_{k|k} and delta phi_{k|N} with "
               "one (Eq 57) or two (Eq 58) dots, multiplying the undotted r~_{k|k}, r~_{k|N}; "
               "only p~_{k|N} carries its dots",
         must_be="phi^' = delta phi_{k|k} r~'_{k|k} + phi_{k|N} p~'_{k|N} + delta phi_{k|N} "
                 "r~'_{k|N}, and the same with second derivatives: the time derivatives of Eq 56, "
                 "whose coefficients are constant over the sample period (as Eqs 35-36 have it)",
         tests=("tests/test_eq56_59.py::test_eq57_58_are_time_derivatives_of_eq56",)),
    dict(cls="transcription", where="Eq 59 and the text below it",
         shows="M^ = I w^ + w^ x I w^ + w^ x h (the first term without a dot), and the desired "
               "acceleration written with two dots, w^'' = g(phi^, phi^', phi^'')",
         must_be="M^ = I w^' + w^ x I w^ + w^ x h: Euler's equation (Eq 53) needs the desired "
                 "acceleration w^' (one dot), which is what g of Eq 4 gives",
         tests=("tests/test_eq56_59.py::test_eq59_uses_the_desired_acceleration",)),
    # ---- readings ---------------------------------------------------------------------------
    dict(cls="reading", where="Eq 62",
         text="S_r(k|N) = diag[max |r~''_{k|N}| T], T inside diag[...] where Eqs 60-61 put the "
              "scale outside",
         choice="the same scaling as Eq 60 (T times the maximum), T the remaining span T_k",
         alternatives="T inside or outside diag[...] of a scalar maximum gives identical numbers; "
                      "the scale T (not T^2/2 or 1) is the one under which the constant-"
                      "acceleration reference has sensitivity 1, and the scaled values depend "
                      "only on lambda = dt/T_k",
         tests=("tests/test_sensitivity.py::"
                "test_closed_form_matches_finite_differences_of_fitted_cubic",
                "tests/test_sensitivity.py::"
                "test_scaling_is_by_the_constant_acceleration_reference")),
    dict(cls="reading", where="Fig 3 text",
         text="'the rotation vector acceleration ... becomes less sensitive to the interpolation "
              "control points as the maneuver progresses'",
         choice="each of the three sensitivities separately: holds for S_r(k|k) and S_p(k|N) "
                "(monotone decrease from 4 and 3 to 1 and 0.5), fails for S_r(k|N) (from 2 down "
                "to 10/21 at lambda = 2/5, back up to 1 at lambda = 1)",
         alternatives="the largest of the three (or their sum) decreases monotonically, from 4 "
                      "to 1: the statement then holds. No effect on J_M (an analysis of the "
                      "basis only)",
         tests=("tests/test_sensitivity.py::"
                "test_paper_claim_at_most_four_times_constant_acceleration",
                "tests/test_basis_as_printed.py::"
                "test_the_largest_sensitivity_decreases_as_the_slew_progresses")),
    dict(cls="reading", where="Text after Eq 59",
         text="the hybrid law 'uses periodic attitude only measurements ... in order to pass "
              "through two desired attitudes: one at the specified end of the maneuver and the "
              "other at the time of the next measurement after the maneuver'",
         choice="of the body, whose attitude the law controls: after T it coasts torque-free "
                "with the rate it actually has and misses qT_next by 0.0095 deg (case 1), 0.10 "
                "deg (case 2) and 0.39 deg (case 3), the rate error at T carried over one "
                "period; the statement fails, and the results' err_T_next is this miss",
         alternatives="of the interpolated (desired) trajectory: it passes through q(T) and "
                      "q(T + dt) by construction (Eqs 23-27), the statement holds and there is "
                      "nothing to measure",
         tests=("tests/test_polynomials.py::test_basis_interpolation_properties_eqs_23_to_27",
                "tests/test_errata_evidence.py::"
                "test_the_lagrange_law_does_not_pass_through_qT_next")),
    dict(cls="reading", where="Examples text (Fig 5)",
         text="case 1: 'while the error angle grows after that, it is still less than 0.01% of "
              "the total maneuver angle at the next measurement time'",
         choice="the error after T is against qT_next, the target's own torque-free coast from "
                "(qT, wT): 0.0095 deg = 0.007% of 131.1 deg, the statement holds",
         alternatives="against the fixed qT: 0.954 deg = 0.73%, the statement fails (both are in "
                      "REPORT.md)",
         tests=("tests/test_laws.py::test_paper_case_1_cost_and_error_at_next_measurement",
                "tests/test_errata_evidence.py::"
                "test_the_lagrange_law_does_not_pass_through_qT_next")),
]

CLASSES = {"derived": "Derived errors", "transcription": "Transcription points",
           "reading": "Readings"}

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
     "Figs 9-10 in REPORT.md: case 3's Lagrange J_M is then 21257 instead of 19774.9 N^2 m^2 s "
     "and the later rate-error peaks come 9-13 s earlier."),
    ("Frame of w0", "w0 is a body rate (body axes), as in Eq 3. Read in inertial axes instead, "
     "case 3's Lagrange J_M is 18393.3 instead of 19774.9 N^2 m^2 s, and of the rate-error "
     "spikes of Figs 9-10 the late one near 120 s appears only under that reading (REPORT.md, "
     "Figs 9-10 section, gives every reading's numbers)."),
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
    ("Eqs 15-19, 21-22", "derivatives of the 4-point basis, typed as printed, equal sympy's "
     "derivatives of Eqs 11-14 (Eq 20 does not: see errata.md)",
     "tests/test_basis_as_printed.py::test_eqs_15_to_22_as_printed_against_sympy"),
    ("Eqs 23-27", "interpolation properties of the basis",
     "tests/test_polynomials.py::test_basis_interpolation_properties_eqs_23_to_27"),
    ("Eqs 30-33", "tilde form equals the hat combinations",
     "tests/test_polynomials.py::test_tilde_form_equals_hat_combinations_eqs_30_to_33"),
    ("Eqs 37-43, 45-48", "the tilde basis in tau and lambda, typed as printed, equals sympy's "
     "derivation from Eqs 11-14 and 30-33 (Eq 44 does not: see errata.md)",
     "tests/test_basis_as_printed.py::test_eqs_37_to_48_as_printed_against_sympy"),
    ("Eqs 37-48 (44 corrected), limit dt -> 0", "the tilde basis tends to the 2-point "
     "osculating basis as dt -> 0",
     "tests/test_polynomials.py::test_small_sample_period_limit_is_the_osculating_basis"),
    ("Eq 50", "the rest-to-rest minimiser of the curvature is the cubic",
     "tests/test_convex.py::test_rest_to_rest_trajectory_is_the_cubic"),
    ("Eqs 52-53", "minimum-torque problem: the analytic optimum J* = 12 I^2 Phi^2 / T^3",
     "tests/test_optimum.py::test_spherical_rest_to_rest_is_the_eigen_axis_cubic"),
    ("Eqs 56-59 (57-59 in the form errata.md gives)", "the hybrid law: a near-cubic slew "
     "converging as dt shrinks",
     "tests/test_laws.py::test_lagrange_near_cubic_and_converging_as_dt_shrinks"),
    ("Eqs 60-62 (62 read as errata.md says)", "closed-form scaled sensitivities against "
     "finite differences of the fitted cubic",
     "tests/test_sensitivity.py::test_closed_form_matches_finite_differences_of_fitted_cubic"),
    ("Eq 64", "Jr of the eigen-axis cubic equals its analytic value 3 Phi / T",
     "tests/test_jr.py::test_jr_of_the_eigen_axis_cubic"),
]


#: per class: the table's columns after "class" and "where", and the fields that fill them
_COLUMNS = {
    "derived": (("as printed", "printed"), ("correct", "correct"), ("evidence", "evidence")),
    "transcription": (("the text shows", "shows"), ("the equation must be", "must_be")),
    "reading": (("the paper's text", "text"), ("the reading taken", "choice"),
                ("alternatives and their effect", "alternatives")),
}


def citations(rows=None) -> list[str]:
    """Every ``tests/<file>.py::<name>`` cited by the errata (default) or by ``rows``."""
    rows = ERRATA if rows is None else rows
    return [test for row in rows for test in row["tests"]]


def _cell(text: str) -> str:
    return text.replace("|", chr(92) + "|")


def _render_errata():
    out = []
    for cls, title in CLASSES.items():
        cols = _COLUMNS[cls]
        out += [f"**{title}**", "",
                "| class | where | " + " | ".join(c for c, _ in cols) + " | checked by |",
                "|---" * (len(cols) + 3) + "|"]
        for row in (r for r in ERRATA if r["cls"] == cls):
            cells = [cls, row["where"], *(row[f] for _, f in cols)]
            tests = ", ".join(f"`{t}`" for t in row["tests"])
            out.append("| " + " | ".join(_cell(c) for c in cells) + f" | {tests} |")
        out.append("")
    return "\n".join(out[:-1])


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
