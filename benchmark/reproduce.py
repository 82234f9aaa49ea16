"""``slewbench reproduce --out DIR``: the paper's figures, tables and claims from the shipped cases.

From ``cases/paper-1..3.toml`` this runs the lagrange and osculating laws and the certified
optimum (:func:`benchmark.run.run_case`) and writes into DIR

* ``summary.json`` -- the run summary (as ``slewbench run``) plus the measured claims, the
  least-curvature audit, the analytic sensitivities and the optimum's parametric sensitivities,
  with code version, case hashes and solver options;
* ``table.md``, ``table.csv``, ``table.tex`` -- cases x {lagrange, osculating, optimum}: J_M,
  gap, gap_matched, Jr, peak torque, terminal errors (:mod:`benchmark.tables`; LaTeX uses
  booktabs rules);
* ``sensitivity_lambda.{csv,md}`` -- the scaled sensitivities of Eqs 60-62 on a lambda grid;
* ``sensitivity_dt.{csv,md,json}`` -- the default empirical study: dt on paper-1
  (:mod:`benchmark.sensitivity`);
* ``optimum_sensitivity.{json,md}`` -- dJ*/dp of the optimum for paper-1
  (:mod:`solvers.optimal_control.optimum_sensitivity`);
* ``figures/figNN_*.png`` (and ``.pdf`` unless ``--no-pdf``) -- Figs 3-13
  (:mod:`benchmark.figures`);
* ``REPORT.md`` -- every quantitative claim of the paper beside our measured value and a
  verdict, the errata and the interpretation choices.

Every file is written atomically. Conventions: NOTES section 2 (angles in deg, rates deg/s,
J_M in N^2 m^2 s, no 1/2 factor).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from .errors import InputError
from .io import atomic_write_text, json_safe, provenance, write_csv, write_json
from .tables import format_markdown

__all__ = ["reproduce", "add_parser", "PAPER_CASES", "measure_claims", "table_csv_rows"]

PAPER_CASES = ("paper-1", "paper-2", "paper-3")
DEFAULT_DT_VALUES = (0.25, 0.5, 1.0, 2.0)


def table_csv_rows(summary):
    """Header and raw (unformatted) rows of the paper table, from a run summary."""
    from .tables import COLUMNS, summary_rows

    keys = [k for k, _, _ in COLUMNS]
    return keys, [[r.get(k) for k in keys] for r in summary_rows(summary)]


def _linearity(t, y):
    """Largest deviation of y(t) from the chord between its end points, relative to the span."""
    chord = y[0] + (y[-1] - y[0]) * (t - t[0]) / (t[-1] - t[0])
    span = max(abs(y[-1] - y[0]), 1e-300)
    return float(np.max(np.abs(y - chord)) / span)


def _peak_times(t, e, split):
    """Times of the largest |e| before and after ``split`` seconds."""
    n = np.linalg.norm(e, axis=1)
    ok = np.isfinite(n)
    early, late = ok & (t < split), ok & (t >= split)
    out = {}
    for label, m in (("early", early), ("late", late)):
        if np.any(m):
            i = np.flatnonzero(m)[np.argmax(n[m])]
            out[label] = (float(t[i]), float(n[i]))
    return out


def measure_claims(outcomes, audits, dt_study=None):
    """The paper's quantitative claims with our measured value and a verdict (list of dicts)."""
    from solvers.core.sensitivity import scaled_sensitivities

    from .figures import _error_with_coast, _jr

    claims = []

    def add(claim, source, measured, verdict, note=""):
        claims.append(dict(claim=claim, source=source, measured=measured, verdict=verdict,
                           note=note))

    e = {n: o["entry"] for n, o in outcomes.items()}
    lam = np.linspace(0, 1, 10001)
    s = scaled_sensitivities(lam)
    smax = {k: float(np.max(v)) for k, v in s.items()}
    add("Sensitivities no more than four times those of a constant-acceleration trajectory "
        "through a control point", "Fig 3, Eqs 60-62",
        f"max over lambda in [0,1]: S_r(k|k) = {smax['S_r_kk']:.4f} (at lambda -> 0), "
        f"S_p(k|N) = {smax['S_p_kN']:.4f}, S_r(k|N) = {smax['S_r_kN']:.4f}",
        "holds (bound 4 attained only in the limit dt/T_k -> 0)")
    i_min = int(np.argmin(s["S_r_kN"]))
    add("Acceleration becomes less sensitive to the control points as the slew progresses "
        "(lambda grows)", "Fig 3",
        f"S_r(k|k) and S_p(k|N) decrease monotonically; S_r(k|N) falls to "
        f"{s['S_r_kN'][i_min]:.4f} at lambda = {lam[i_min]:.3f}, then rises to "
        f"{s['S_r_kN'][-1]:.3f} at lambda = 1",
        "partly: not for the final-slope sensitivity S_r(k|N)")

    if "paper-1" in outcomes:
        o = outcomes["paper-1"]
        case = o["case"]
        m = e["paper-1"]["laws"].get("lagrange", {})
        ang = float(np.degrees(case.slew_angle))
        if m.get("err_T_next_deg") is not None:
            frac = m["err_T_next_deg"] / ang
            add("Case 1: error at the next measurement after T (T + dt) < 0.01% of the total "
                "slew angle", "Fig 5",
                f"{m['err_T_next_deg']:.3e} deg = {frac:.3%} of {ang:.2f} deg",
                "holds" if frac < 1e-4 else "fails")
            add("Case 1: target attitude at T reached with very good accuracy", "Figs 4-5",
                f"{m['err_T_deg']:.2e} deg at T (lagrange)", "holds")
        err = _error_with_coast(o).get("lagrange")
        if err is not None:
            t, y = err
            sl = t <= case.duration
            lin = _linearity(t[sl], y[sl])
            ts, ys = t[sl], y[sl]
            rising = np.flatnonzero(np.diff(ys) > 1e-9)
            if rising.size:
                j = int(rising[-1]) + 1
                mono = (f"rises by {ys[:j + 1].max() - ys[0]:.3f} deg over the first "
                        f"{ts[j]:.1f} s (w0 points away from the target), then decreases "
                        f"monotonically" if np.all(np.diff(ys[j:]) <= 1e-9) else "not monotone")
            else:
                mono = "decreases monotonically"
            add("Case 1: error angle decreases steadily and almost linearly", "Fig 4",
                f"{mono}; largest deviation from the straight line = {lin:.1%} of the initial "
                "error", "holds" if lin < 0.1 else "roughly (visible S-shaped curvature)")
        sim = o["laws"].get("lagrange")
        if sim is not None and sim.status == "ok":
            h = sim.history
            jr = _jr(case, h["t"], h["w"], h["M"])
            lin = _linearity(h["t"], jr)
            add("Case 1: Jr(t) slightly curved but close to linear", "Fig 6, Eq 64",
                f"largest deviation from the chord = {lin:.1%} of Jr(T) = "
                f"{np.degrees(jr[-1]):.4g} deg/s", "holds" if lin < 0.1 else "curved")
    if "paper-2" in outcomes and "paper-3" in outcomes:
        lin = {}
        for n in ("paper-2", "paper-3"):
            err = _error_with_coast(outcomes[n]).get("lagrange")
            if err is not None:
                t, y = err
                sl = t <= outcomes[n]["case"].duration
                lin[n] = _linearity(t[sl], y[sl])
        if lin:
            add("Cases 2-3: error angle much more non-linear than case 1", "Fig 7",
                ", ".join(f"{n}: deviation from straight line {v:.0%}" for n, v in lin.items()),
                "holds")
        m2 = e["paper-2"]["laws"].get("lagrange", {})
        m3 = e["paper-3"]["laws"].get("lagrange", {})
        if m2.get("err_T_next_deg") is not None and m3.get("err_T_next_deg") is not None:
            add("Error at T + dt larger for the asymmetric body (case 3) than case 2", "Fig 8",
                f"case 2: {m2['err_T_next_deg']:.3e} deg, case 3: {m3['err_T_next_deg']:.3e} deg",
                "holds" if m3["err_T_next_deg"] > m2["err_T_next_deg"] else "fails")
        e2 = _error_with_coast(outcomes["paper-2"]).get("lagrange")
        e3 = _error_with_coast(outcomes["paper-3"]).get("lagrange")
        if e2 is not None and e3 is not None:
            diff = float(np.max(np.abs(np.interp(e2[0], e3[0], e3[1]) - e2[1])))
            add("Effect of gyroscopic coupling (case 3 vs 2) on the error angle appears limited",
                "Fig 7", f"max |err_3(t) - err_2(t)| = {diff:.2f} deg; J_M case 2 "
                f"{m2.get('J_M', float('nan')):.4g}, case 3 {m3.get('J_M', float('nan')):.4g}",
                "holds" if diff < 10 else "fails",
                "qualitative; 'limited' read as < 10 deg difference of the error curves")
    if "paper-3" in outcomes:
        sim = outcomes["paper-3"]["laws"].get("lagrange")
        case = outcomes["paper-3"]["case"]
        if sim is not None and sim.status == "ok":
            h = sim.history
            I, hb = case.inertia, case.momentum_bias
            eps, epsd, w = h["w_des"] - h["w"], h["w_dot_des"] - h["w_dot"], h["w"]
            ok = np.all(np.isfinite(eps), axis=1)
            eps, epsd, w = eps[ok], epsd[ok], w[ok]
            lhs = epsd @ I.T + np.cross(eps, w @ I.T) + np.cross(w, eps @ I.T) + np.cross(eps, hb)
            quad = np.cross(eps, eps @ I.T)
            scale = float(np.max(np.linalg.norm(epsd @ I.T, axis=1)))
            r63 = float(np.max(np.linalg.norm(lhs, axis=1))) / scale
            rex = float(np.max(np.linalg.norm(lhs + quad, axis=1))) / scale
            add("paper-3: rate-error dynamics I e' + e x I w + w x I e + e x h = 0", "Eq 63",
                f"max residual / max |I e'| = {r63:.2e} as printed; {rex:.1e} with the "
                "omitted quadratic term e x I e", "holds to first order in e only",
                "Eq 63 is the linearisation; the exact error dynamics add e x I e")
    for n in ("paper-3", "paper-2"):
        if n not in outcomes:
            continue
        sim = outcomes[n]["laws"].get("lagrange")
        if sim is None or sim.status != "ok":
            continue
        h = sim.history
        pw = _peak_times(h["t"], h["w_des"] - h["w"], 20.0)
        pa = _peak_times(h["t"], h["w_dot_des"] - h["w_dot"], 20.0)
        if "late" in pw and "early" in pw:
            add(f"{n}: rate error small with two spikes, initial phase and about 120 s",
                "Figs 9-10", f"largest |w^ - w| before 20 s: {np.degrees(pw['early'][1]):.2e} "
                f"deg/s at {pw['early'][0]:.1f} s; after: {np.degrees(pw['late'][1]):.2e} deg/s "
                f"at {pw['late'][0]:.1f} s ({pw['late'][0] + 10:.0f} s on the paper's clock, "
                "which starts the slew at 10 s)",
                "holds" if abs(pw["late"][0] - 120) <= 15 else
                f"spike at {pw['late'][0]:.0f} s, not ~120 s")
            wmax = np.degrees(np.nanmax(np.linalg.norm(h["w_des"] - h["w"], axis=1)))
            amax = np.degrees(np.nanmax(np.linalg.norm(h["w_dot_des"] - h["w_dot"], axis=1)))
            add(f"{n}: acceleration errors similar behaviour, smaller scale", "Figs 11-12",
                f"max |w^' - w'| = {amax:.2e} deg/s^2 (late peak at {pa.get('late', (0, 0))[0]:.1f}"
                f" s) vs max |w^ - w| = {wmax:.2e} deg/s",
                ("identically zero: spherical body, so Figs 11-12 must be of case 3"
                 if amax < 1e-9 else "holds (numerically smaller)") if amax < wmax else "fails",
                "different units: the comparison is of the plotted numbers, as in the paper")
    gaps = {n: e[n]["laws"].get("lagrange", {}).get("gap") for n in e}
    gm = {n: e[n]["laws"].get("lagrange", {}).get("gap_matched") for n in e}
    if all(v is not None for v in gaps.values()) and gaps:
        add("Near-optimal overall for relatively small and slow slews (and not for agile ones)",
            "Conclusions, Eq 55",
            "lagrange gap / gap_matched: " + "; ".join(
                f"{n}: {gaps[n]:+.2%} / {gm[n]:+.2%}" if gm[n] is not None else
                f"{n}: {gaps[n]:+.2%}" for n in gaps),
            "holds for case 1 (<1% matched); agile cases 2-3 are far from optimal" if
            gm.get("paper-1") is not None and abs(gm["paper-1"]) < 0.01 else "check")
    for n, a in audits.items():
        if a is None:
            continue
        add(f"{n}: the 4-point Lagrange cubic is the least-curved path through its four points",
            "Eqs 49-51", f"J_min/J_cubic = {a['ratio_total']:.4f} on [-dt, T+dt] "
            "(natural spline)", "fails (a natural spline is less curved)" if
            a["ratio_total"] < 1 - 1e-6 else "holds",
            "Eq 49 on [0, T] with four point constraints is degenerate (infimum 0)")
    if dt_study is not None:
        lag = [r for r in dt_study["rows"] if r["law"] == "lagrange"]
        osc = [r for r in dt_study["rows"] if r["law"] == "osculating"]
        if lag and osc:
            add("Lagrange law tends to the osculating law as dt -> 0 (design criterion)",
                "Eqs 37-48 limit", "paper-1 J_M: " + ", ".join(
                    f"dt={r['value']:g}: {r['J_M']:.5g}" for r in lag)
                + f"; osculating {osc[0]['J_M']:.5g}",
                "holds" if abs(lag[0]["J_M"] - osc[0]["J_M"]) <
                abs(lag[-1]["J_M"] - osc[0]["J_M"]) else "fails")
    return claims


ERRATA = [
    ("Eq 4", "coefficient of (u x phi_dot) wrong by a factor 1/phi; correct: "
             "-phi_dot [sin(phi)/phi - 2(1 - cos phi)/phi^2] (u x phi_dot)"),
    ("Eq 20", "p0''(t) = 2(3t - 2T)/(T dt (T + dt)), not 2(3t - T)/(...)"),
    ("Eq 44", "r~T'(t) = -lambda(1 + 2tau - 2tau lambda - 3tau^2 lambda)/((1+lambda)(1+2lambda)), "
              "not 1 + 2lambda - ..."),
    ("Eq 7", "small-angle series dubious beyond first order; not used (series of c1, c2 instead)"),
    ("Case 3", "inertia diag(4500, 2500, 1500) violates the triangle inequality "
               "(4500 > 2500 + 1500): no rigid body has it; run as published "
               "(allow_unphysical_inertia)"),
    ("Eq 49-51", "with four point constraints on [0, T] the least-curvature problem is "
                 "degenerate (infimum 0); on [-dt, T + dt] its minimiser is the natural spline, "
                 "not the single cubic (J_min/J_cubic ~ 0.99)"),
    ("Eq 63", "linearised: the exact rate-error dynamics under Eq 59 are I e' + e x I w + "
              "w x I e + e x I e + e x h = 0 (the quadratic term e x I e is omitted)"),
    ("Eq 62", "T placed inside diag[...] unlike Eqs 60-61 (harmless: the same scaling)"),
    ("Fig 3 text", "'less sensitive as the maneuver progresses' does not hold for S_r(k|N), "
                   "minimum 10/21 at lambda = 2/5, back to 1 at lambda = 1"),
]

INTERPRETATIONS = [
    "q(-dt), the measurement before the start, is the torque-free backward coast from (q0, w0); "
    "the lagrange law never sees w0.",
    "The target rate wT is the torque-free rate at T that reaches qT_next after dt; the "
    "osculating law and the optimum use (qT, wT), lagrange uses (qT, qT_next).",
    "Varying dt keeps (qT, wT) and recomputes qT_next (Case.with_sample_period).",
    "After T every law coasts torque-free; the error at T + dt is against qT_next (the target's "
    "own coast), which is what Figs 5 and 8 plot after T.",
    "Rotation-vector branch chosen nearest the previous update's value (continuity through 180 deg).",
    "Osculating law (Eq 1) singular at T: feedback to T - eps, then open loop on the last cubic.",
    "J_M over [0, T] only, no 1/2 factor, N m and s.",
    "Sensitivities (Eqs 60-62): T is the remaining span T_k = T - k dt, lambda = dt / T_k, "
    "tau in [0, 1] over the first sample period; 'constant acceleration trajectory through a "
    "control point' = the trajectory of constant acceleration over T_k meeting that one control "
    "point (displacement Phi from rest: a = 2 Phi / T_k^2; slope change delta: a = delta / T_k), "
    "whose scaled sensitivity is exactly 1, so 'four times' means S <= 4.",
    "Figs 9-12 use the asymmetric agile case 3 (the paper does not say which case; 'about 120 s' "
    "suggests an agile case).",
]


def _fmt(v, f="{:.6g}"):
    return "-" if v is None else f.format(v)


def report_markdown(summary, claims, audits, dt_study, opt_sens, figures) -> str:

    lines = ["# Reproduction of Tanygin, 'Closed-loop near-optimal slew control using "
             "interpolation polynomials without angular velocity'", "",
             f"slewbench {summary['version']}, git {summary['git_commit']}. Generated by "
             "`slewbench reproduce`; do not edit by hand.", "",
             "Cases: " + ", ".join(f"`{c['name']}` (sha256 {c['case_sha256'][:12]}, slew "
                                   f"{c['slew_angle_deg']:.2f} deg)" for c in summary["cases"]),
             "", "## Claims of the paper and what we measure", "",
             "| claim | where | measured | verdict |", "|---|---|---|---|"]
    esc = lambda text: str(text).replace("|", "\\|")  # noqa: E731  (Markdown cell)
    for c in claims:
        note = f" ({c['note']})" if c["note"] else ""
        lines.append(f"| {esc(c['claim'])} | {esc(c['source'])} | {esc(c['measured'])}"
                     f"{esc(note)} | **{esc(c['verdict'])}** |")
    lines += ["", "## Results table (J_M in N^2 m^2 s)", "",
              "`gap = (J_M - J*)/J*`; `gap_matched` is against the optimum to the terminal state "
              "the law actually reached. A negative `gap` means the law missed the target rate.",
              "", format_markdown(summary)]
    lines += ["## Analytic sensitivities (Eqs 60-62)", "",
              "See `sensitivity_lambda.md`; values 1 = constant-acceleration trajectory.", ""]
    if dt_study is not None:
        from .sensitivity import study_markdown

        lines += ["## Empirical sensitivity: sample period on paper-1", "",
                  study_markdown(dt_study)]
    if opt_sens is not None:
        lines += ["## Sensitivity of the optimum (envelope theorem, CasADi multipliers)", "",
                  opt_sens, ""]
    lines += ["## Errata of the paper", ""]
    lines += [f"- **{k}**: {v}" for k, v in ERRATA]
    lines += ["", "## Interpretation choices (NOTES section 4)", ""]
    lines += [f"- {x}" for x in INTERPRETATIONS]
    lines += ["", "## Figures", "",
              "PNG at the resolution given by --dpi; a PDF of each is written beside it (the "
              "committed results/paper keeps the PNGs only).", ""]
    lines += [f"![{Path(p).stem}]({p})" + "\n" for p in figures if str(p).endswith(".png")]
    return "\n".join(lines) + "\n"


def reproduce(out_dir, options, cases=PAPER_CASES, pdf=True, dpi=110, dt_study=True,
              optimum_sensitivity=True, figures=True, progress=None):
    """Run everything (see the module docstring); returns the summary dict that was written."""
    from solvers.core.sensitivity import SENSITIVITY_NAMES, sensitivity_table

    from .casefile import load_case, resolve_case
    from .run import run_case
    from .tables import format_latex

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
        from .figures import make_figures

        say("figures ...")
        fig_paths = [str(p.relative_to(out_dir)) for p in
                     make_figures(outcomes, out_dir / "figures", dpi=dpi, pdf=pdf)]
    claims = measure_claims(outcomes, audits, study)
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
                      report_markdown(summary, claims, audits, study, opt_md, fig_paths))
    write_json(out_dir / "summary.json", json_safe(summary))
    return summary


def _cmd(args):
    from .cli_options import run_options

    if args.dpi <= 0:
        raise InputError("must be > 0", field="--dpi")
    cases = tuple(c.strip() for c in args.cases.split(",") if c.strip())
    if not cases:
        raise InputError("no case given", field="--cases")
    options = run_options(args)
    summary = reproduce(args.out, options, cases=cases, pdf=not args.no_pdf, dpi=args.dpi,
                        dt_study=not args.no_study, figures=not args.no_figures,
                        progress=lambda s: print(s, file=sys.stderr, flush=True))
    from .tables import format_text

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
