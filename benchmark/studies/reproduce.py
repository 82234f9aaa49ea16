"""``slewbench reproduce --out DIR``: the paper's figures, tables and claims from the shipped cases.

From ``cases/paper-1..3.toml`` this runs the lagrange and osculating laws and the certified
optimum (:func:`benchmark.run.run_case`) and writes into DIR

* ``summary.json`` -- the run summary (as ``slewbench run``) plus the measured claims, the
  least-curvature audit, the analytic sensitivities and the optimum's parametric sensitivities,
  with code version, case hashes and solver options;
* ``table.md``, ``table.csv``, ``table.tex`` -- cases x {lagrange, osculating, optimum}: J_M,
  gap, gap_matched, Jr, peak torque, terminal errors (:mod:`benchmark.report.tables`; LaTeX uses
  booktabs rules);
* ``sensitivity_lambda.{csv,md}`` -- the scaled sensitivities of Eqs 60-62 on a lambda grid;
* ``sensitivity_dt.{csv,md,json}`` -- the default empirical study: dt on paper-1
  (:mod:`benchmark.studies.sensitivity`);
* ``optimum_sensitivity.{json,md}`` -- dJ*/dp of the optimum for paper-1
  (:mod:`solvers.optimal_control.optimum_sensitivity`);
* ``figures/figNN_*.png`` (and ``.pdf`` unless ``--no-pdf``) -- Figs 3-13
  (:mod:`benchmark.report.figures`);
* ``REPORT.md`` -- every quantitative claim of the paper beside our measured value and a
  verdict, the errata and the interpretation choices.

* ``dt_convergence.{csv,md}`` -- Lagrange against osculating for dt = 2 ... 0.05 s on every case
  (:func:`benchmark.studies.paper.dt_convergence`); the Figs 9-10 readings study and the further
  findings go into ``summary.json`` and REPORT.md (:mod:`benchmark.studies.paper`).

Every file is written atomically. Conventions: ``docs/conventions.md`` (angles in deg, rates
deg/s, J_M in N^2 m^2 s, no 1/2 factor); errata and interpretation choices come from
:mod:`benchmark.report.paper_notes`.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import atomic_write_text, json_safe, provenance, write_csv, write_json
from ..report.tables import format_markdown
from .claims import VERDICTS, measure_claims

__all__ = ["reproduce", "add_parser", "PAPER_CASES", "table_csv_rows"]

PAPER_CASES = ("paper-1", "paper-2", "paper-3")
DEFAULT_DT_VALUES = (0.25, 0.5, 1.0, 2.0)


def table_csv_rows(summary):
    """Header and raw (unformatted) rows of the paper table, from a run summary."""
    from ..report.tables import COLUMNS, summary_rows

    keys = [k for k, _, _ in COLUMNS]
    return keys, [[r.get(k) for k in keys] for r in summary_rows(summary)]


def _paper_studies(outcomes, convergence, say):
    """The studies of :mod:`benchmark.studies.paper` on the cases that ran (None when absent)."""
    from solvers.simulators.batch import simulate_batch

    from .paper import (dt_convergence, rate_error_study, rate_error_verdict,
                                terminal_findings, torque_breakdown)

    out = {"rate": None, "rate_case2": None, "rate_verdict": None, "convergence": None}
    findings, breakdown = {}, {}
    for n, o in outcomes.items():
        sim = o["laws"].get("lagrange")
        if sim is not None and sim.status == "ok":
            findings[n] = terminal_findings(o["case"], sim)
            breakdown[n] = torque_breakdown(o["case"], sim.history)
    if "paper-1" in outcomes and "paper-3" in outcomes:
        case3 = outcomes["paper-3"]["case"]
        # case 3's body as published (it breaks the triangle inequality; see the errata)
        slow = outcomes["paper-1"]["case"].with_changes(
            name="paper-1-asymmetric", inertia=case3.inertia,
            allow_unphysical_inertia=case3.allow_unphysical_inertia)
        sim = simulate_batch([slow], "lagrange", histories=True)[0]
        if sim.status == "ok":
            breakdown["paper-1 with case-3 inertia"] = torque_breakdown(slow, sim.history)
    out["findings"], out["torque_breakdown"] = findings, breakdown
    if "paper-3" in outcomes:
        say("Figs 9-10: readings of the paper's examples ...")
        out["rate"] = rate_error_study(outcomes["paper-3"]["case"])
        out["rate_verdict"] = rate_error_verdict(out["rate"])
    if "paper-2" in outcomes:
        out["rate_case2"] = rate_error_study(outcomes["paper-2"]["case"], draws=0)
    if convergence:
        say("dt convergence study (lagrange -> osculating) ...")
        out["convergence"] = dt_convergence([o["case"] for o in outcomes.values()])
    return out


def _convergence_markdown(conv):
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


def report_markdown(summary, claims, audits, dt_study, opt_sens, figures, studies=None) -> str:
    from ..report.figures import caption
    from ..report.paper_notes import render

    studies = studies or {}
    lines = ["# Reproduction of Tanygin, 'Closed-loop near-optimal slew control using "
             "interpolation polynomials without angular velocity'", "",
             f"slewbench {summary['version']}, git {summary['git_commit']}. Generated by "
             "`slewbench reproduce`; do not edit by hand.", "",
             "Cases: " + ", ".join(f"`{c['name']}` (sha256 {c['case_sha256'][:12]}, slew "
                                   f"{c['slew_angle_deg']:.2f} deg)" for c in summary["cases"]),
             "", "**Clock.** Times are slew times (0 at the slew's first measurement, T = 180 s "
             "at its end) unless marked *paper clock*: the paper's plots start the slew at "
             "10 s (\"maneuver start time 10 s\"), so paper clock = slew time + 10 s. "
             "**Verdicts** use one vocabulary: " + ", ".join(f"*{v}*" for v in VERDICTS)
             + "; the last column says why when the verdict is not plain.", "",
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
    if studies.get("rate") is not None:
        lines += ["## Figs 9-10: the rate-error spikes under every reading of the examples", "",
                  _rate_study_markdown(studies["rate"], studies.get("rate_verdict")), ""]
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
                  "rows. The basis Eqs 37-48 tends to the 2-point osculating basis as dt -> 0 "
                  "(`tests/test_polynomials.py::test_small_sample_period_limit_is_the_"
                  "osculating_basis`).", "", _convergence_markdown(studies["convergence"]), ""]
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
              # REPORT.md's text, committed under results/paper/: the notes are now
              # benchmark/report/paper_notes.py (changes with the committed report)
              "`benchmark/paper_notes.py`).", "", render("errata"), "",
              "## Equations verified as printed", "", render("verified"), "",
              "## Interpretation choices", "", "Reasons: `docs/interpretation.md`.", "",
              render("interpretations"), "",
              "## Figures", "",
              "PNG at the resolution given by --dpi; a PDF of each is written beside it (the "
              "committed results/paper keeps the PNGs only).", ""]
    for p in figures:
        if str(p).endswith(".png"):
            lines += [f"![{Path(p).stem}]({p})", "", caption(Path(p).stem, claims), ""]
    return "\n".join(lines) + "\n"


def reproduce(out_dir, options, cases=PAPER_CASES, pdf=True, dpi=110, dt_study=True,
              optimum_sensitivity=True, figures=True, progress=None):
    """Run everything (see the module docstring); returns the summary dict that was written."""
    from solvers.core.sensitivity import SENSITIVITY_NAMES, sensitivity_table

    from ..cases.casefile import load_case, resolve_case
    from ..run import run_case
    from ..report.tables import format_latex

    say = progress or (lambda s: None)
    out_dir = Path(out_dir)
    started = time.perf_counter()
    loaded = [load_case(resolve_case(n)) for n in cases]
    outcomes = {}
    for case in loaded:
        say(f"running {case.name} ...")
        outcomes[case.name] = run_case(case, options)
    audits = {}
    for case in loaded:
        try:
            from solvers.optimal_control.convex import curvature_audit

            a = curvature_audit(case)
            audits[case.name] = {k: v for k, v in a.items() if np.isscalar(v)}
        except Exception as exc:  # cvxpy missing or solver trouble: a result, not a crash
            audits[case.name] = None
            say(f"curvature audit of {case.name} failed: {exc}")
    prov = provenance()
    summary = {**prov, "options": options.as_dict(),
               "cases": [o["entry"] for o in outcomes.values()], "curvature_audit": audits}

    # analytic sensitivities
    srows = sensitivity_table()
    keys = ["lambda", *SENSITIVITY_NAMES]
    write_csv(out_dir / "sensitivity_lambda.csv", keys, [[r[k] for k in keys] for r in srows],
              [f"slewbench {prov['version']} git {prov['git_commit']}",
               "scaled sensitivities of Eqs 60-62; 1 = constant-acceleration trajectory"])
    md = ["| lambda | S_r(k\\|k) | S_p(k\\|N) | S_r(k\\|N) |", "|---:|---:|---:|---:|"]
    md += [f"| {r['lambda']:.2f} | {r['S_r_kk']:.4f} | {r['S_p_kN']:.4f} | {r['S_r_kN']:.4f} |"
           for r in srows]
    atomic_write_text(out_dir / "sensitivity_lambda.md", "\n".join(md) + "\n")
    summary["sensitivity_lambda"] = srows

    study = None
    if dt_study and "paper-1" in outcomes:
        from .sensitivity import run_study, write_study

        say("sensitivity study: dt on paper-1 ...")
        study = run_study(outcomes["paper-1"]["case"], "dt", DEFAULT_DT_VALUES, options)
        write_study(study, out_dir)
        summary["sensitivity_dt"] = study["rows"]

    studies = _paper_studies(outcomes, dt_study, say)
    summary.update({k: studies[k] for k in ("findings", "torque_breakdown")})
    if studies["rate"] is not None:
        summary["rate_error_study"] = {"case": studies["rate"]["case"],
                                       "rows": studies["rate"]["rows"],
                                       "verdict": studies["rate_verdict"]}
    conv = studies["convergence"]
    if conv is not None:
        from .paper import QUANTITIES

        summary["dt_convergence"] = {"rows": conv["rows"], "orders": conv["orders"]}
        keys = ["case", "dt", "lagrange_status", "osculating_status", *QUANTITIES,
                "J_M_lagrange", "J_M_osculating"]
        write_csv(out_dir / "dt_convergence.csv", keys, [[r.get(k) for k in keys]
                                                         for r in conv["rows"]],
                  [f"slewbench {prov['version']} git {prov['git_commit']}",
                   "largest difference over [0, T] from the osculating law; attitude deg, rate "
                   "deg/s, torque N m, J_M N^2 m^2 s"])
        atomic_write_text(out_dir / "dt_convergence.md", _convergence_markdown(conv) + "\n")

    opt_md = None
    if optimum_sensitivity and options.optimum is not None and "paper-1" in outcomes:
        try:
            from solvers.optimal_control.optimum_sensitivity import optimum_sensitivity as _osens

            say("optimum sensitivity of paper-1 ...")
            o = outcomes["paper-1"]
            sens = _osens(o["case"], o["optimum"])
            summary["optimum_sensitivity"] = {"paper-1": sens}
            from solvers.optimal_control.optimum_sensitivity import format_markdown as _osmd

            opt_md = _osmd(sens)
            write_json(out_dir / "optimum_sensitivity.json", {**prov, "paper-1": sens})
            atomic_write_text(out_dir / "optimum_sensitivity.md", opt_md + "\n")
        except ImportError:
            pass

    fig_paths = []
    if figures:
        from ..report.figures import make_figures

        say("figures ...")
        fig_paths = [str(p.relative_to(out_dir)) for p in
                     make_figures(outcomes, out_dir / "figures", dpi=dpi, pdf=pdf,
                                  studies=studies)]
    claims = measure_claims(outcomes, audits, conv, studies["rate_verdict"],
                            studies["findings"], studies["torque_breakdown"])
    summary["claims"] = claims
    summary["seconds"] = time.perf_counter() - started

    atomic_write_text(out_dir / "table.md", format_markdown(summary))
    atomic_write_text(out_dir / "table.tex", "% requires \\usepackage{booktabs}\n"
                      + format_latex(summary))
    header, rows = table_csv_rows(summary)
    write_csv(out_dir / "table.csv", header, rows,
              [f"slewbench {prov['version']} git {prov['git_commit']}",
               "J_M N^2 m^2 s; Jr rad/s; peak torque N m; errors deg and deg/s"])
    atomic_write_text(out_dir / "REPORT.md",
                      report_markdown(summary, claims, audits, study, opt_md, fig_paths, studies))
    write_json(out_dir / "summary.json", json_safe(summary))
    return summary


def _cmd(args):
    from ..cli.options import run_options

    if args.dpi <= 0:
        raise InputError("must be > 0", field="--dpi")
    cases = tuple(c.strip() for c in args.cases.split(",") if c.strip())
    if not cases:
        raise InputError("no case given", field="--cases")
    options = run_options(args)
    summary = reproduce(args.out, options, cases=cases, pdf=not args.no_pdf, dpi=args.dpi,
                        dt_study=not args.no_study, figures=not args.no_figures,
                        progress=lambda s: print(s, file=sys.stderr, flush=True))
    from ..report.tables import format_text

    print(format_text(summary))
    for c in summary["claims"]:
        print(f"- [{c['verdict']}] {c['claim']}: {c['measured']}")
    print(f"\nwrote {Path(args.out) / 'REPORT.md'} ({summary['seconds']:.0f} s)")
    return 0


def add_parser(subparsers, add_common):
    p = subparsers.add_parser(
        "reproduce", help="reproduce the paper's figures, tables and claims (REPORT.md)",
        description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="results/reproduce",
                   help="output directory (default results/reproduce, not tracked by git; "
                        "--out results/paper regenerates the committed reproduction)")
    p.add_argument("--cases", default=",".join(PAPER_CASES),
                   help="comma-separated cases (default paper-1,paper-2,paper-3)")
    p.add_argument("--dpi", type=float, default=110.0, help="PNG resolution (default 110)")
    p.add_argument("--no-pdf", action="store_true", help="PNG figures only")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--no-study", action="store_true",
                   help="skip the default dt sensitivity study")
    add_common(p)
    p.set_defaults(func=_cmd)
