"""REPORT.md of ``slewbench reproduce``: the text around the measured claims and studies.

One function per section; :func:`report_markdown` assembles them. Everything here formats
numbers computed elsewhere (:mod:`benchmark.studies.reproduce` and the studies it runs).
"""

from __future__ import annotations

from pathlib import Path

from ..io import provenance_comments, provenance_footer
from ..report.tables import format_markdown
from .claims import VERDICTS

__all__ = ["report_markdown", "convergence_markdown", "causes_claim", "turn_trough_sentence"]


def convergence_markdown(conv):
    from .paper import QUANTITIES

    lines = ["Largest difference over [0, T] between the Lagrange and the osculating law "
             "(osculating reference at the smallest dt; batched simulator).", "",
             "| case | dt [s] | " + " | ".join(QUANTITIES.values()) + " | J_M lagrange |",
             "|---|---:|" + "---:|" * (len(QUANTITIES) + 1)]
    for r in conv["rows"]:
        if "J_M" not in r:
            lines.append(f"| {r['case']} | {r['dt']:g} | " + " | ".join("-" for _ in QUANTITIES)
                         + f" | {r['lagrange_status']} |")
            continue
        lines.append(f"| {r['case']} | {r['dt']:g} | "
                     + " | ".join(f"{r[k]:.3e}" for k in QUANTITIES)
                     + f" | {r['J_M_lagrange']:.6g} |")
    lines += ["", "Fitted order (least-squares slope of log difference against log dt):", "",
              "| case | " + " | ".join(QUANTITIES.values()) + " |",
              "|---|" + "---:|" * len(QUANTITIES)]
    for n, o in conv["orders"].items():
        lines.append(f"| {n} | " + " | ".join("-" if o[k] is None else f"{o[k]:.2f}"
                                              for k in QUANTITIES) + " |")
    return "\n".join(lines)


def _fmt(v, f="{:.6g}"):
    return "-" if v is None else f.format(v)


def turn_trough_sentence(row, within=2.0):
    """Where the fast turns of the rate direction fall on the rate-error curve of one reading.

    Parameters
    ----------
    row : dict
        A row of :func:`benchmark.studies.paper.rate_error_study` (``reading``,
        ``fast_turns_paper_time``, ``fast_turn_to_trough``, ``troughs_paper_time``).
    within : float
        A fast turn "falls on a minimum" when one lies within this many seconds.

    Returns
    -------
    str
    """
    near = [(p, d) for p, d in zip(row["fast_turns_paper_time"], row["fast_turn_to_trough"])
            if d is not None]
    dips = [p for p, d in near if d <= within]
    text = (f"In {row['reading']}, the fast turns of the rate direction (at least half the "
            "fastest) are at " + ", ".join(f"{p:g}" for p, _ in near) + " s (paper clock); "
            "the error's minima are at " + ", ".join(f"{p:g}" for p in row["troughs_paper_time"])
            + " s. ")
    if dips:
        return text + (f"{len(dips)} of the {len(near)} fast turns lie within {within:g} s of a "
                       f"minimum ({', '.join(f'{p:g} s' for p in dips)}): there the error "
                       "dips; it does not spike.")
    return text + f"No fast turn lies within {within:g} s of a minimum."


def _rate_study_markdown(study, verdict):
    lines = [f"Case `{study['case']}`, Lagrange law; times on the paper's clock, on which the "
             "slew starts at 10 s in every reading (in the coast readings the body first coasts "
             "torque-free from 0 to 10 s and the slew lasts 170 s). Peaks: local maxima of the per-sample-period maximum of "
             "|w^ - w| after the first 3 s; turns: local maxima of |d/dt (w/|w|)| (body frame).",
             "", "| reading | J_M | start-up spike [deg/s] at [s] | later peaks [s] | largest "
             "later peak [deg/s] at [s] | fastest rate-direction turns [s] | turn - peak [s] |",
             "|---|---:|---:|---|---:|---|---:|"]
    for r in study["rows"]:
        if r["status"] != "ok":
            lines.append(f"| {r['reading']} | {r['status']} | | | | | |")
            continue
        lines.append(
            f"| {r['reading']} | {r['J_M']:.6g} | {r['initial_peak']:.4f} at "
            f"{r['initial_peak_paper_time']:.1f} | {', '.join(f'{p:g}' for p in r['peaks_paper_time'])}"
            f" | {r['late_peak']:.3e} at {r['late_peak_paper_time']:.1f} | "
            f"{', '.join(f'{p:g}' for p in r['turns_paper_time'])} | {r['turn_lag']:+.1f} |")
    base = next((r for r in study["rows"] if r["status"] == "ok"
                 and r.get("fast_turns_paper_time")), None)
    if base is not None:
        lines += ["", turn_trough_sentence(base)]
    if verdict is not None:
        lines += ["", f"**Verdict: {verdict['verdict']}.** {verdict['why']}."]
    return "\n".join(lines)


def _findings_markdown(findings, breakdown):
    lines = ["Lagrange law. `miss at T + dt`: eigen-angle between the body's attitude at T + dt "
             "(torque-free coast from its state at T) and qT_next; `vs fixed qT`: the same "
             "attitude against qT (the target not coasting); `target coast`: the angle the "
             "target itself turns in dt. `max rate error`: largest |w^ - w| over [0, T], "
             "with its slew time.", "",
             "| case | miss at T + dt [deg] | vs fixed qT [deg] | target coast [deg] | max rate "
             "error [deg/s] at [s] | rate error at T [deg/s] |", "|---|---:|---:|---:|---:|---:|"]
    for n, f in findings.items():
        if f:
            lines.append(f"| {n} | {f['miss_T_next_deg']:.4g} | "
                         f"{f['miss_fixed_qT_at_T_next_deg']:.4g} | {f['target_coast_deg']:.4g} | "
                         f"{f['max_rate_error_deg_s']:.3e} at {f['max_rate_error_time']:.1f} | "
                         f"{f['rate_err_T_deg_s']:.3e} |")
    lines += ["", "Torque of Eq 59 split into the acceleration term I w^' and the gyroscopic "
              "term w x (I w + h), Lagrange law (L2 = square root of the time integral of the "
              "squared norm over [0, T]). `paper-1 with case-3 inertia` is the slow slew of "
              "case 1 on the asymmetric body of case 3.", "",
              "| case | L2 I w^' [N m s^1/2] | L2 gyroscopic | ratio | peak I w^' [N m] | "
              "peak gyroscopic [N m] |", "|---|---:|---:|---:|---:|---:|"]
    for n, b in breakdown.items():
        lines.append(f"| {n} | {b['accel_L2']:.4g} | {b['gyro_L2']:.3g} | "
                     f"{b['gyro_over_accel']:.3g} | {b['accel_max']:.4g} | {b['gyro_max']:.3g} |")
    return "\n".join(lines)


def causes_claim(causes):
    """The Figs 9-10 claim's verdict from the causes study: plain, under slewbench's reading."""
    v = causes["verdict"]
    default = v.get("default") or {}
    met = sum(bool(x) for x in default.values())
    missing = [k.replace("_", " ") for k, x in default.items() if not x]
    measured = (f"slewbench's reading (continuous branch, dt = 1 s, body w0) shows {met} of "
                f"the picture's 4 parts" + (f" (not: {', '.join(missing)})" if missing else ""))
    why = f"of every candidate cause run: {v['verdict']}"
    if v.get("matching"):
        by_case = {c["case"]: c for c in causes["changes"]}
        jm = by_case.get("paper-3")
        why += (" (" + "; ".join(v["matching"]) + ")"
                + (f", a reading under which case 3's J_M is {jm['reading']['J_M']:.6g} "
                   f"instead of {jm['default']['J_M']:.6g} and the error angle of Fig 7 "
                   f"differs by up to {jm['max_error_angle_difference_deg']:.3g} deg"
                   if jm else ""))
    why += "; see the section 'Figs 9-10: every candidate cause' and rate_error_causes.md"
    return {"verdict": "holds" if met == len(default) and default else "not reproduced",
            "measured": measured, "why": why}


def _causes_markdown(causes):
    v = causes["verdict"]
    lines = [f"**Verdict: {v['verdict']}.** {v['text']}", "",
             "Every candidate cause was run as one study: cases 1, 2 and 3; the guidance "
             "branch (continuous, principal, principal-all); dt = 0.5, 1 and 2 s; w0 in body "
             "and in inertial axes; the rate-direction turn computed from w, from w_hat and in "
             "inertial axes. The grid, one row per run, is in `rate_error_causes.md` "
             "(`.csv`, `.json`).", "",
             f"![rate error under the candidate causes]({causes['paths'][-1]})", ""]
    if causes["changes"]:
        lines += [f"Under the closest reading ({causes['reading']}), the other figures:", "",
                  "| case | J_M default / reading | error-angle difference [deg] (Figs 4, 7) | "
                  "identical |", "|---|---|---:|---|"]
        for e in causes["changes"]:
            lines.append(f"| {e['case']} | {e['default']['J_M']:.6g} / "
                         f"{e['reading']['J_M']:.6g} | "
                         f"{e['max_error_angle_difference_deg']:.3g} | "
                         f"{'yes' if e['identical'] else 'no'} |")
        lines.append("")
    return "\n".join(lines)


def report_markdown(summary, claims, audits, dt_study, opt_sens, figures, studies=None) -> str:
    from ..report.figures import caption
    from ..report.paper_notes import render

    studies = studies or {}
    lines = ["# Reproduction of Tanygin, 'Closed-loop near-optimal slew control using "
             "interpolation polynomials without angular velocity'", "",
             f"slewbench {summary['version']}, git {summary['git_commit']}. Generated by "
             "`slewbench reproduce`; do not edit by hand. Made with "
             + provenance_comments(summary)[1] + ".", "",
             "Cases: " + ", ".join(f"`{c['name']}` (sha256 {c['case_sha256'][:12]}, slew "
                                   f"{c['slew_angle_deg']:.2f} deg)" for c in summary["cases"]),
             "", "**Clock.** Times are slew times (0 at the slew's first measurement, T = 180 s "
             "at its end) unless marked *paper clock*: the paper's plots start the slew at "
             "10 s (\"maneuver start time 10 s\"), so paper clock = slew time + 10 s. "
             "**Verdicts** use one vocabulary: " + ", ".join(f"*{v}*" for v in VERDICTS)
             + "; the last column says why when the verdict is not plain.", "",
             "**What is compared.** The paper's plotted curves are not available (only its "
             "text, equations and figure captions), so every comparison is with what the text "
             "and captions state, never with digitised curves.", "",
             "## Claims of the paper and what we measure", "",
             "| claim | where | measured | verdict | why |", "|---|---|---|---|---|"]
    esc = lambda text: str(text).replace("|", "\\|")  # noqa: E731  (Markdown cell)
    for c in claims:
        lines.append(f"| {esc(c['claim'])} | {esc(c['source'])} | {esc(c['measured'])} | "
                     f"**{esc(c['verdict'])}** | {esc(c['note'])} |")
    lines += ["", "## Results table (J_M in N^2 m^2 s)", "",
              "`gap = (J_M - J*)/J*`; `gap_matched` is against the optimum to the terminal state "
              "the law actually reached. A negative `gap` means the law missed the target rate.",
              "", format_markdown(summary)]
    if studies.get("causes") is not None:
        lines += ["## Figs 9-10: every candidate cause", "", _causes_markdown(studies["causes"]),
                  ""]
    if studies.get("open_questions") is not None:
        from .open_questions_report import open_questions_markdown

        lines += [open_questions_markdown(studies["open_questions"]), ""]
    if studies.get("rate") is not None:
        lines += ["## Figs 9-10: the rate-error spikes under the readings of the examples' start",
                  "",
                  _rate_study_markdown(studies["rate"], None if studies.get("causes")
                                       else studies.get("rate_verdict")), ""]
    if studies.get("findings"):
        lines += ["## Findings the paper does not state", "",
                  _findings_markdown(studies["findings"], studies.get("torque_breakdown", {})),
                  "", "Eq 7 (small-angle series of w') is wrong in one term; see the errata "
                  "below and `tests/test_small_angle_series.py`.", ""]
    if studies.get("convergence") is not None:
        lines += ["## Lagrange to osculating as dt -> 0", "",
                  "Each case re-sampled at dt = " + ", ".join(
                      f"{d:g}" for d in studies["convergence"]["dt_values"])
                  + " s keeping (qT, wT) (qT_next recomputed); `dt_convergence.csv` has the "
                  "rows. The basis of Eqs 37-48 (Eq 44 corrected) tends to the 2-point "
                  "osculating basis as dt -> 0 "
                  "(`tests/test_polynomials.py::test_small_sample_period_limit_is_the_"
                  "osculating_basis`).", "", convergence_markdown(studies["convergence"]), ""]
    lines += ["## Analytic sensitivities (Eqs 60-62)", "",
              "See `sensitivity_lambda.md`; values 1 = constant-acceleration trajectory.", ""]
    if dt_study is not None:
        from .sensitivity import study_markdown

        lines += ["## Empirical sensitivity: sample period on paper-1", "",
                  study_markdown(dt_study)]
    if opt_sens is not None:
        lines += ["## Sensitivity of the optimum (envelope theorem, CasADi multipliers)", "",
                  opt_sens, ""]
    lines += ["## Errata of the paper", "", "Source: `docs/errata.md` (generated from "
              "`benchmark/report/paper_notes.py`).", "", render("errata"), "",
              "## Equations verified as printed", "", render("verified"), "",
              "## Interpretation choices", "", "Reasons: `docs/interpretation.md`.", "",
              render("interpretations"), "",
              "## Figures", "",
              "PNG at the resolution given by --dpi; a PDF of each is written beside it (the "
              "committed results/paper keeps the PNGs only).", ""]
    for p in figures:
        if str(p).endswith(".png"):
            lines += [f"![{Path(p).stem}]({p})", "", caption(Path(p).stem, claims), ""]
    return "\n".join(lines) + "\n" + provenance_footer(summary)
