"""REPORT.md's "Open questions" section from :func:`benchmark.studies.open_questions.open_questions`.

Each answer's wording and verdict is chosen by code from the numbers, so doctored numbers flip
it (``tests/test_open_questions.py``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .open_questions import LAWS

__all__ = ["open_questions_markdown", "write_open_questions"]


def _g(v, f="{:.6g}"):
    return "-" if v is None else f.format(v)


def _pct(v):
    return "-" if v is None else f"{v:+.2%}"


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]


def _md_q1(r):
    names = list(r["rows"])
    rows = []
    for n in names:
        x = r["rows"][n]
        rows.append([n, "optimum", x["status"], _g(x["J_star"]), "-", "-", "-", "-", "-"])
        for law in LAWS:
            m = x[law]
            rows.append([n, law, "completes" if m["completed"] else "does not complete",
                         _g(m["J_M"]), _pct(m["gap"]), _pct(m["gap_matched"]),
                         _g(m["err_T_deg"], "{:.2e}"), _g(m["err_T_next_deg"], "{:.3g}"),
                         _g(m["rate_err_T_deg_s"], "{:.3g}")])
    held = [c for c in r["claims"] if c["physical"] == c["published"]]
    changed = [c for c in r["claims"] if c["physical"] != c["published"]]
    pub, phys = (r["rows"][n] for n in names)
    dj = phys["J_star"] / pub["J_star"] - 1
    out = ["### 1. A physical body near case 3", "",
           "*Question.* Case 3's inertia diag(4500, 2500, 1500) kg m^2 belongs to no rigid body. "
           "Do its conclusions hold on the nearest physical body?", "",
           f"Rule: {r['rule']}; moments {', '.join(f'{v:.1f}' for v in r['moments_physical'])} "
           f"kg m^2 (relative distance {r['distance_rel']:.2%}, triangle slack "
           f"{r['triangle_slack']:.1f} kg m^2). Target: {r['target']} (qT_next moves by "
           f"{r['qT_next_shift_deg']:.3g} deg; keeping the printed qT_next instead would change "
           f"wT by {r['wT_change_if_qT_next_kept_deg_s']:.3g} deg/s).", ""]
    from solvers.core.completion import ATTITUDE_TOLERANCE_DEG, RATE_TOLERANCE_DEG_S

    out += [f"A law completes when err T <= {ATTITUDE_TOLERANCE_DEG:g} deg and rate err T <= "
            f"{RATE_TOLERANCE_DEG_S:g} deg/s "
            "(`solvers.core.completion`).", ""]
    out += _table(["case", "law", "completion", "J_M or J*", "gap", "gap_matched", "err T [deg]",
                   "err T+dt [deg]", "rate err T [deg/s]"], rows) + [""]
    out += _table(["claim", "where", "published body", "physical body", "measured (physical)"],
                  [[c["claim"], c["source"], c["published"], c["physical"],
                    c["measured_physical"].replace("|", "\\|")] for c in r["claims"]]) + [""]
    laws_gap = min(phys[law]["gap"] for law in LAWS if phys[law]["gap"] is not None)
    verdicts = (f"all {len(held)} case-3 conclusions re-measured keep their verdict, so the "
                "unphysical inertia is not what they rest on" if not changed else
                f"{len(changed)} of {len(r['claims'])} conclusions change verdict: " + "; ".join(
                    f"{c['claim']} ({c['published']} -> {c['physical']})" for c in changed))
    out.append(f"*Answer.* On the physical body J* is {phys['J_star']:.6g} ({dj:+.1%} against "
               f"the published body) and both laws stay at least {laws_gap:.0%} above it; "
               f"{verdicts}.")
    return out


def _md_q2(r):
    rows = [[law, f"{x['max_err_diff_deg']:.3g}", f"{x['max_err_deg']:.4g}",
             f"{x['max_path_diff_deg']:.3g}", f"{x['peak_torque_2']:.3g}",
             f"{x['peak_torque_3']:.3g}", f"{x['max_torque_diff']:.3g}",
             f"{x['J_M_2']:.6g}", f"{x['J_M_3']:.6g}"] for law, x in r["rows"].items()]
    lag, osc = r["rows"]["lagrange"], r["rows"]["osculating"]
    small = max(lag["max_err_diff_deg"], osc["max_err_diff_deg"])
    ratio = min(x["J_M_3"] / x["J_M_2"] for x in r["rows"].values())
    kin = r["osculating_same_wT_max_err_diff_deg"] < 0.1 * osc["max_err_diff_deg"]
    out = ["### 2. Why the case-2 and case-3 error curves nearly coincide", "",
           "*Question.* Cases 2 and 3 differ only in the body, yet their error-angle curves "
           "(Fig 7) nearly coincide while the torques differ a lot. Why?", ""]
    out += _table(["law", "max \\|err_3 - err_2\\| [deg]", "max err [deg]",
                   "max angle q_3 to q_2 [deg]", "peak \\|M\\| case 2 [N m]",
                   "peak \\|M\\| case 3", "max \\|M_3 - M_2\\|", "J_M case 2", "J_M case 3"],
                  rows) + [""]
    torque = max(x["max_torque_diff"] for x in r["rows"].values())
    out.append(
        f"*Answer.* The commanded path is kinematic: it is planned from attitudes, the target "
        f"and time, and the body only prices it (the torque is the inverse dynamics of the "
        f"path), so J_M grows by a factor of at least {ratio:.1f} and the torques differ by up "
        f"to {torque:.3g} N m while the error curves differ by at most {small:.3g} deg "
        f"({small / max(lag['max_err_deg'], 1e-300):.2%} of the largest error). Lagrange sees "
        f"the same measurements on both bodies except q(-dt) (apart by "
        f"{r['w_minus_dt_diff_deg']:.3g} deg), so its curves differ by its tracking error only, "
        f"{lag['max_err_diff_deg']:.3g} deg. Osculating uses wT, which the case derives from the "
        f"same qT_next with the body: it differs by {r['wT_diff_deg_s']:.3g} deg/s and moves "
        f"the osculating curve by {osc['max_err_diff_deg']:.3g} deg; "
        + (f"given case 2's wT on case 3's body, the two agree to "
           f"{r['osculating_same_wT_max_err_diff_deg']:.1e} deg, so the target rate is the whole "
           f"difference and the gyroscopic torque changes nothing of the path." if kin else
           f"given case 2's wT they still differ by "
           f"{r['osculating_same_wT_max_err_diff_deg']:.3g} deg, so the body enters beyond the "
           f"target rate."))
    return out


def _md_q3(r):
    edges = r["window_edges"]
    labels = [f"[{a:g}, {b:g}] s" for a, b in zip(edges[:-1], edges[1:])]
    rows = [[f"{x['dt']:g}", f"{x['J_lagrange']:.7g}", f"{x['diff']:+.4g}",
             "+" if x["diff"] > 0 else "-", f"{x['rate_err_T_deg_s']:.3g}"]
            + [f"{w:+.4g}" for w in x["windows"]] + [f"{x['trapz_minus_J']:+.3g}"]
            for x in r["rows"]]
    f = r["fit"]
    out = ["### 3. Why the case-3 Lagrange J_M crosses the osculating J_M as dt shrinks", "",
           f"*Question.* Lagrange J_M of case 3 falls below the osculating value "
           f"{r['J_osculating']:.7g} as dt shrinks (the osculating law does not sample: run "
           f"at dt = 0.25 s it spends {r['J_osculating_dt_0.25']:.7g}). Why?", "",
           "Lagrange at each dt (qT, wT kept, qT_next recomputed); the windows give "
           "the difference of the trapezoidal integral of \\|M\\|^2 (history grid) from "
           "osculating, whose sum differs from the J_M difference by the last column.", ""]
    out += _table(["dt [s]", "J_M lagrange", "J_lag - J_osc", "sign", "rate err T [deg/s]"]
                  + labels + ["windows - exact"], rows) + [""]
    out.append(f"Fit J_lag - J_osc = a dt + b dt^2: a = {f['a']:+.4g}, b = {f['b']:+.4g} "
               f"(largest residual {f['max_residual']:.2g}; free constant of a quadratic fit "
               f"{_g(f['c0'], '{:+.2g}')}).")
    out.append("")
    windows = np.array([x["windows"] for x in r["rows"]])
    per_dt = np.array([x["rate_err_T_deg_s"] / x["dt"] for x in r["rows"]])
    path = "the start and the path (positive)" if np.all(windows[:, :-1] > 0) else "the path"
    ends = "the terminal window (negative)" if np.all(windows[:, -1] < 0) else "no window"
    if f["a"] < 0 < f["b"]:
        ans = (f"*Answer.* The sampled law is not an approximation from above: its first-order "
               f"term is negative (a = {f['a']:+.3g}) and its second-order term positive "
               f"(b = {f['b']:+.3g}), so J_lag - J_osc changes sign at dt = {f['dt_cross']:.3g} s "
               f"and is most negative near dt = {f['dt_min']:.3g} s before returning to zero. "
               f"The first-order term is a near-cancellation of larger O(dt) parts: the law "
               f"spends more on {path} and less in {ends}, where it arrives with a rate error "
               f"proportional to dt ({per_dt.min():.3g}-{per_dt.max():.3g} deg/s per second of "
               f"dt) instead of matching wT.")
    elif f["a"] > 0 and f["b"] >= 0:
        ans = (f"*Answer.* J_lag approaches J_osc from above (a = {f['a']:+.3g}, b = "
               f"{f['b']:+.3g}); the crossing is not explained by the fit.")
    else:
        ans = (f"*Answer.* The fit a = {f['a']:+.3g}, b = {f['b']:+.3g} does not show a "
               "negative first-order term under a positive second-order one.")
    return out + [ans]


def _md_q4(r):
    rows = []
    for name, x in r.items():
        for law in LAWS:
            m = x["laws"][law]
            rows.append([name, law, f"{m['J_M']:.6g}", f"{m['sign']:+d}", f"{m['turned_deg']:.4g}",
                         _pct(m["gap_global"]), _pct(m["gap_same"])])
        rows.append([name, "optimum, the laws' sign and winding", f"{x['J_same']:.6g}",
                     f"{x['sign_same']:+d}", f"{x['turned_same_deg']:.4g}", "-", x["status_same"]])
        rows.append([name, "optimum, global", f"{x['J_global']:.6g}", f"{x['sign_global']:+d}",
                     f"{x['turned_global_deg']:.4g}", "-", "certified"])
    gaps = {n: min(x["laws"][law]["gap_same"] for law in LAWS) for n, x in r.items()}
    shares = {n: (x["J_same"] - x["J_global"]) / (x["laws"]["lagrange"]["J_M"] - x["J_global"])
              for n, x in r.items()}
    artefact = all(g < 0.5 for g in gaps.values())
    out = ["### 4. The optimum of the laws' own winding", "",
           "*Question.* Is the laws' gap of about 230% to the global optimum a winding artefact "
           "(the optimum turns the other way round, to -qT)?", "",
           "The restricted optimum is the certified optimum started from the Lagrange law's own "
           "trajectory only (no generic guesses: same target sign and winding); `turned` is "
           "the integral of \\|w\\| over [0, T]; `sign` is the end quaternion against qT.", ""]
    out += _table(["case", "law / optimum", "J [N^2 m^2 s]", "sign", "turned [deg]",
                   "gap to global", "gap to restricted / status"], rows) + [""]
    out.append("*Answer.* " + (
        "Largely yes: " if artefact else "No: ")
        + "; ".join(f"on {n} the laws stay {gaps[n]:+.0%} above the optimum of their own "
                    f"winding (the other winding accounts for {shares[n]:.0%} of the Lagrange "
                    f"law's excess over the global optimum)" for n in r)
        + (". The other winding buys most of the gap." if artefact else
           ". The laws are far from optimal even within their own winding; the other winding "
           "adds only part of the gap."))
    return out


def open_questions_markdown(result) -> str:
    """The ``## Open questions`` section of REPORT.md from :func:`open_questions`'s result.

    Parameters
    ----------
    result : dict
        What :func:`open_questions` returned (or the same dict read back from JSON).

    Returns
    -------
    str
        Markdown: four ``###`` subsections, each the question, a table and an answer whose
        wording (verdicts included) is chosen from the numbers.
    """
    s = result.get("seconds", {})
    lines = ["## Open questions", "", "Four questions a reviewer asked about the reproduction, "
             f"answered by `benchmark.studies.open_questions` ({_g(s.get('total'), '{:.0f}')} s).",
             ""]
    for part in (_md_q1(result["physical_body"]), _md_q2(result["coincidence"]),
                 _md_q3(result["dt_crossing"]), _md_q4(result["winding"])):
        lines += part + [""]
    return "\n".join(lines)


def write_open_questions(out_dir, result) -> dict:
    """Write ``open_questions.md`` and ``open_questions.json`` into ``out_dir`` atomically.

    Parameters
    ----------
    out_dir : str or os.PathLike
        Directory (created if missing).
    result : dict
        What :func:`benchmark.studies.open_questions.open_questions` returned.

    Returns
    -------
    dict
        ``{"markdown": Path, "json": Path}``.
    """
    from ..io import atomic_write_text, provenance, provenance_footer, write_json

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    prov = provenance()
    md = atomic_write_text(out / "open_questions.md",
                           open_questions_markdown(result) + "\n" + provenance_footer(prov))
    js = write_json(out / "open_questions.json", {**prov, **result})
    return {"markdown": md, "json": js}
