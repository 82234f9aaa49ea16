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

* ``rate_error_causes.{md,csv,json,png}`` -- every candidate cause of the Figs 9-10 picture
  (:mod:`benchmark.studies.rate_error_causes`), and ``open_questions.{md,json}`` -- a physical
  body near case 3, the case 2/3 coincidence, the dt crossing, the laws' own winding
  (:mod:`benchmark.studies.open_questions`); both need all three paper cases;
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
from ..io import (atomic_write_text, json_safe, provenance, provenance_comments,
                  provenance_footer, write_csv, write_json)
from ..report.tables import format_markdown
from .claims import measure_claims
from .paper_report import causes_claim, convergence_markdown, report_markdown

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
              [*provenance_comments(prov),
               "scaled sensitivities of Eqs 60-62; 1 = constant-acceleration trajectory"])
    md = ["| lambda | S_r(k\\|k) | S_p(k\\|N) | S_r(k\\|N) |", "|---:|---:|---:|---:|"]
    md += [f"| {r['lambda']:.2f} | {r['S_r_kk']:.4f} | {r['S_p_kN']:.4f} | {r['S_r_kN']:.4f} |"
           for r in srows]
    atomic_write_text(out_dir / "sensitivity_lambda.md", "\n".join(md) + "\n" + provenance_footer(prov))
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
                  [*provenance_comments(prov),
                   "largest difference over [0, T] from the osculating law; attitude deg, rate "
                   "deg/s, torque N m, J_M N^2 m^2 s"])
        atomic_write_text(out_dir / "dt_convergence.md",
                          convergence_markdown(conv) + "\n" + provenance_footer(prov))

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
            atomic_write_text(out_dir / "optimum_sensitivity.md",
                              opt_md + "\n" + provenance_footer(prov))
        except ImportError:
            pass

    causes = None
    if dt_study and all(n in outcomes for n in PAPER_CASES):
        from .rate_error_causes import write_causes

        say("Figs 9-10: every candidate cause ...")
        causes = write_causes({n: outcomes[n]["case"] for n in PAPER_CASES}, out_dir)
        causes["paths"] = [str(Path(p).relative_to(out_dir)) for p in causes["paths"]]
        summary["rate_error_causes"] = {k: causes[k] for k in ("verdict", "reading", "changes")}
        studies["causes"] = causes

        from .open_questions import open_questions
        from .open_questions_report import write_open_questions

        say("open questions: a physical body near case 3, the case 2/3 coincidence, the dt "
            "crossing, the laws' own winding ...")
        answers = open_questions(say=say)
        write_open_questions(out_dir, answers)
        summary["open_questions"] = answers
        studies["open_questions"] = answers

    fig_paths = []
    if figures:
        from ..report.figures import make_figures

        say("figures ...")
        fig_paths = [str(p.relative_to(out_dir)) for p in
                     make_figures(outcomes, out_dir / "figures", dpi=dpi, pdf=pdf,
                                  studies=studies)]
    rate_claim = (causes_claim(causes) if causes is not None else studies["rate_verdict"])
    claims = measure_claims(outcomes, audits, conv, rate_claim,
                            studies["findings"], studies["torque_breakdown"])
    summary["claims"] = claims
    summary["seconds"] = time.perf_counter() - started

    atomic_write_text(out_dir / "table.md", format_markdown(summary) + provenance_footer(prov))
    atomic_write_text(out_dir / "table.tex", "".join(f"% {c}\n" for c in provenance_comments(prov))
                      + "% requires \\usepackage{booktabs}\n"
                      + format_latex(summary))
    header, rows = table_csv_rows(summary)
    write_csv(out_dir / "table.csv", header, rows,
              [*provenance_comments(prov),
               "J_M N^2 m^2 s; Jr rad/s; peak torque N m; errors deg and deg/s"])
    atomic_write_text(out_dir / "REPORT.md",
                      report_markdown(summary, claims, audits, study, opt_md, fig_paths, studies))
    write_json(out_dir / "summary.json", json_safe(summary))
    return summary


def _cmd_all_or_check(args):
    say = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    parts = [p.strip() for p in (args.parts or "").split(",") if p.strip()] or None
    if args.all:
        from .regenerate import reproduce_all

        record = reproduce_all(parts=parts, allow_dirty=args.allow_dirty, say=say)
        for p in record["parts"]:
            print(f"{p['name']:<20} {p['seconds']:8.0f} s  {p['target']}")
        print(f"{'total':<20} {record['seconds']:8.0f} s  at git {record['git_commit']}")
        return 0
    from .check import reproduce_check

    report = reproduce_check(quick=args.quick, parts=parts, say=say)
    for p in report["parts"]:
        print(f"{p['name']:<20} {p['compared']:7d} quantities  {p['seconds']:6.0f} s")
    within = len(report["moved"]) - report["beyond"]
    print(f"{report['compared']} quantities compared: {report['beyond']} moved beyond "
          f"tolerance, {within} moved within it")
    return 1 if report["beyond"] else 0


def _cmd(args):
    from ..cli.options import run_options

    if args.quick and not args.check:
        raise InputError("only with --check", field="--quick")
    if args.all and args.check:
        raise InputError("give --all or --check, not both", field="--all")
    if (args.parts or args.allow_dirty) and not (args.all or args.check):
        raise InputError("only with --all or --check",
                         field="--parts" if args.parts else "--allow-dirty")
    if args.all or args.check:
        return _cmd_all_or_check(args)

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
    p.add_argument("--all", action="store_true",
                   help="regenerate every committed result under results/ at this commit "
                        "(refuses a dirty tree); prints the time of each part")
    p.add_argument("--check", action="store_true",
                   help="recompute the committed results and compare them with the files: "
                        "one line per quantity that moved, exit 1 if any moved beyond its "
                        "tolerance")
    p.add_argument("--quick", action="store_true",
                   help="with --check: a subset of every part that runs in minutes")
    p.add_argument("--parts", default=None, metavar="NAMES",
                   help="with --all or --check: only these parts (paper, noise, actuator, "
                        "leaderboard, robustness, leaderboard-robust, perf)")
    p.add_argument("--allow-dirty", action="store_true",
                   help="with --all: regenerate from a tree with uncommitted changes (the "
                        "files then record <commit>-dirty)")
    add_common(p)
    p.set_defaults(func=_cmd)
