"""Four open questions a reviewer asked about the reproduction, answered with slewbench's numbers.

1. **A physical body near case 3.** ``cases/paper-3.toml`` has principal moments
   (4500, 2500, 1500) kg m^2, which violate the triangle inequality. :func:`physical_moments`
   projects them (Euclidean distance) onto the physical set with a margin,
   ``I_max <= (1 - margin)(I_mid + I_min)``: the largest moment goes down and the two smaller
   ones go up by the same amount. The slew keeps (q0, w0, qT, wT) of case 3 (the boundary
   *states*; qT_next is recomputed with the new body), and the claims REPORT.md makes on case 3
   are measured again on it.
2. **Why the case-2 and case-3 error curves nearly coincide**: the guidance is kinematic.
3. **Why the case-3 Lagrange J_M crosses the osculating J_M as dt shrinks**: a fit of
   ``J_lag(dt) - J_osc = a dt + b dt^2`` and where along the slew the difference accrues.
4. **The optimum of the laws' own target sign and winding** beside the global optimum.

Every number is computed here; every verdict and every answer sentence is decided by code
from those numbers (:func:`open_questions_markdown`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

__all__ = ["DEFAULTS", "physical_moments", "open_questions", "open_questions_markdown",
           "write_open_questions", "fit_dt", "claim_verdicts", "physical_case"]

#: Options of :func:`open_questions` (``options`` overrides them key by key).
DEFAULTS = {"margin": 0.01, "dt_values": (1.0, 0.5, 0.25, 0.2, 0.15, 0.1),
            "window": 10.0, "winding_cases": ("paper-2", "paper-3")}
LAWS = ("lagrange", "osculating")
#: claims of REPORT.md re-measured on the physical body (source column of measure_claims)
CLAIM_SOURCES = ("Fig 7", "Fig 8", "Figs 11-12", "Eq 63")


def physical_moments(moments, margin=0.01):
    """The nearest principal moments (Euclidean) with ``I_max <= (1 - margin)(sum of others)``.

    Parameters
    ----------
    moments : array_like, shape (3,)
        Principal moments (kg m^2), in any order.
    margin : float
        Relative margin of the triangle inequality (0 <= margin < 1).

    Returns
    -------
    ndarray, shape (3,)
        The moments unchanged when they satisfy it already, else their orthogonal projection
        onto the half-space of the inequality: the largest moment lowered by ``s`` and each of
        the others raised by ``(1 - margin) s``.
    """
    m = np.asarray(moments, float)
    k = int(np.argmax(m))
    n = np.full(3, -(1.0 - margin))
    n[k] = 1.0
    violation = float(n @ m)
    if violation <= 0:
        return m.copy()
    return m - violation * n / float(n @ n)


def _case(name):
    from benchmark.cases.casefile import load_case, resolve_case

    return load_case(resolve_case(name))


def physical_case(case, margin=0.01):
    """``case`` on the body of :func:`physical_moments`, in two readings of the target.

    Parameters
    ----------
    case : Case
        A case with a diagonal inertia (principal axes = body axes).
    margin : float
        As for :func:`physical_moments`.

    Returns
    -------
    (Case, Case)
        The case keeping (qT, wT) of ``case`` (qT_next recomputed for the new body: the one
        run), and the case keeping its qT_next (wT re-derived), for the size of the choice.
        Both are built by :meth:`Case.build` without ``allow_unphysical_inertia``.
    """
    from solvers.core.case import Case

    moments = physical_moments(np.diag(case.inertia), margin)
    common = dict(name=f"{case.name}-physical", inertia=moments, duration=case.duration,
                  sample_period=case.sample_period, q0=case.q0, w0=case.w0, qT=case.qT,
                  momentum_bias=case.momentum_bias,
                  description=f"{case.name} with the nearest physical inertia",
                  source=f"{case.name}, inertia projected (benchmark.studies.open_questions)")
    kept_next = Case.build(**common, qT_next=case.qT_next)  # the other reading of the target
    return Case.build(**common, wT=case.wT), kept_next


def _run(cases, optimum=True, laws=LAWS):
    from benchmark.cli.options import default_cache_dir
    from benchmark.run import RunOptions, run_case
    from solvers.optimal_control.optimum import OptimumOptions

    opts = RunOptions(laws=tuple(laws), optimum=OptimumOptions() if optimum else None,
                      cache_dir=default_cache_dir(), curvature_audit=False)
    return {c.name: run_case(c, opts) for c in cases}


def _err_curve(outcome, law, cut=False):
    """(t, eigen-angle to the target in deg) of ``law``, over [0, T] when ``cut``."""
    from benchmark.report.figures.common import error_with_coast

    t, y = error_with_coast(outcome)[law]
    s = t <= (outcome["case"].duration + 1e-9 if cut else np.inf)
    return t[s], y[s]


def _linearity(t, y):
    chord = y[0] + (y[-1] - y[0]) * (t - t[0]) / (t[-1] - t[0])
    return float(np.max(np.abs(y - chord)) / max(abs(y[-1] - y[0]), 1e-300))


def _law_row(entry, law):
    from solvers.core.completion import completed

    m = entry["laws"][law]

    return {"J_M": m["J_M"], "gap": m.get("gap"), "gap_matched": m.get("gap_matched"),
            "err_T_deg": m["err_T_deg"], "err_T_next_deg": m["err_T_next_deg"],
            "rate_err_T_deg_s": m["rate_err_T_deg_s"],
            "completed": bool(completed(m["status"], m["err_T_deg"], m["rate_err_T_deg_s"]))}


def claim_verdicts(outcomes, key="paper-3"):
    """Verdicts of REPORT.md's case-3 claims on ``outcomes[key]`` (with case 2 beside it).

    Parameters
    ----------
    outcomes : dict
        ``{"paper-1": ..., "paper-2": ..., key: ...}`` outcomes of :func:`benchmark.run.run_case`
        (paper-1 needs only the Lagrange law; the others both laws and the optimum).
    key : str
        The outcome measured as case 3.

    Returns
    -------
    list of dict
        ``claim``, ``source``, ``measured``, ``verdict`` for the claims of
        :func:`benchmark.studies.claims.measure_claims` whose source is one of
        :data:`CLAIM_SOURCES`, the non-linearity of Fig 7 decided here (case 3's largest
        deviation from the chord at least twice case 1's) and the agile gap of the
        Conclusions (lagrange ``gap_matched`` above 10%).
    """
    from .claims import measure_claims

    sub = {"paper-2": outcomes["paper-2"], "paper-3": outcomes[key]}
    out = [{k: c[k] for k in ("claim", "source", "measured", "verdict")}
           for c in measure_claims(sub, {}) if c["source"] in CLAIM_SOURCES]
    lin1, lin3 = (_linearity(*_err_curve(outcomes[n], "lagrange", True)) for n in ("paper-1", key))
    for c in out:
        if c["claim"].startswith("Cases 2-3"):
            c["measured"] = f"deviation from the chord: case 3 {lin3:.0%}, case 1 {lin1:.1%}"
            c["verdict"] = "holds" if lin3 >= 2 * lin1 else "fails"
    gm = outcomes[key]["entry"]["laws"]["lagrange"].get("gap_matched")
    out.append({"claim": "Not near-optimal for agile slews (case 3)",
                "source": "Conclusions, Eq 55",
                "measured": "lagrange gap_matched " + ("-" if gm is None else f"{gm:+.1%}"),
                "verdict": "holds" if gm is not None and gm > 0.10 else "fails"})
    return out


def _q1(margin):
    c3 = _case("paper-3")
    phys, kept_next = physical_case(c3, margin)
    outs = _run([_case("paper-2"), c3, phys])
    outs.update(_run([_case("paper-1")], optimum=False, laws=("lagrange",)))
    m0, m1 = np.diag(c3.inertia), np.diag(phys.inertia)
    rows = {}
    for name in (c3.name, phys.name):
        e = outs[name]["entry"]
        rows[name] = {"J_star": e["optimum"]["J"], "status": e["optimum"]["status"],
                      **{law: _law_row(e, law) for law in LAWS}}
    published = claim_verdicts(outs, "paper-3")
    physical = claim_verdicts(outs, phys.name)
    claims = [{"claim": a["claim"], "source": a["source"], "published": a["verdict"],
               "physical": b["verdict"], "measured_physical": b["measured"]}
              for a, b in zip(published, physical)]
    return {"rule": f"Euclidean projection onto I_max <= (1 - {margin:g})(I_mid + I_min)",
            "margin": margin, "moments_published": m0.tolist(), "moments_physical": m1.tolist(),
            "distance_rel": float(np.linalg.norm(m1 - m0) / np.linalg.norm(m0)),
            "triangle_slack": float(np.sum(m1) - 2 * np.max(m1)),
            "target": "kept (qT, wT) of paper-3; qT_next recomputed for the physical body",
            "wT_deg_s": np.degrees(phys.wT).tolist(),
            "wT_if_qT_next_kept_deg_s": np.degrees(kept_next.wT).tolist(),
            "wT_change_if_qT_next_kept_deg_s": float(np.degrees(np.linalg.norm(
                kept_next.wT - phys.wT))),
            "qT_next_shift_deg": float(np.degrees(_angle(phys.qT_next, c3.qT_next))),
            "rows": rows, "claims": claims}, outs


def _angle(a, b):
    from solvers.core.attitude import eigen_angle

    return float(eigen_angle(np.asarray(a), np.asarray(b)))


def _q2(outs):
    from solvers.core.attitude import eigen_angle
    from solvers.core.case import Case

    o2, o3 = outs["paper-2"], outs["paper-3"]
    c2, c3 = o2["case"], o3["case"]
    rows = {}
    for law in LAWS:
        (t2, y2), (t3, y3) = _err_curve(o2, law), _err_curve(o3, law)
        h2, h3 = o2["laws"][law].history, o3["laws"][law].history
        tm = h2["t"][h2["t"] <= c2.duration + 1e-9]
        q3 = np.array([np.interp(tm, h3["t"], h3["q"][:, i]) for i in range(4)]).T
        q3 /= np.linalg.norm(q3, axis=1)[:, None]
        q2 = h2["q"][:len(tm)]
        M3 = np.array([np.interp(tm, h3["t"], h3["M"][:, i]) for i in range(3)]).T
        rows[law] = {
            "max_err_diff_deg": float(np.max(np.abs(np.interp(t2, t3, y3) - y2))),
            "max_err_deg": float(max(np.max(y2), np.max(y3))),
            "max_path_diff_deg": float(np.degrees(np.max(eigen_angle(q2, q3)))),
            "peak_torque_2": float(np.max(np.linalg.norm(h2["M"], axis=1))),
            "peak_torque_3": float(np.max(np.linalg.norm(h3["M"], axis=1))),
            "max_torque_diff": float(np.max(np.linalg.norm(M3 - h2["M"][:len(tm)], axis=1))),
            "J_M_2": o2["laws"][law].J_M, "J_M_3": o3["laws"][law].J_M}
    # the same experiment with case 3's body but case 2's target rate: only the body differs
    same = Case.build("paper-3-wT2", c3.inertia, c3.duration, c3.sample_period, c3.q0, c3.w0,
                      c3.qT, wT=c2.wT, allow_unphysical_inertia=True)
    o_same = _run([same], optimum=False, laws=("osculating",))[same.name]
    (t2, y2), (ts, ys) = _err_curve(o2, "osculating", True), _err_curve(o_same, "osculating", True)
    return {"rows": rows,
            "wT_diff_deg_s": float(np.degrees(np.linalg.norm(c3.wT - c2.wT))),
            "w_minus_dt_diff_deg": float(np.degrees(_angle(_q_before(c2), _q_before(c3)))),
            "osculating_same_wT_max_err_diff_deg": float(np.max(np.abs(
                np.interp(t2, ts, ys) - y2))),
            "osculating_same_wT_J_M": o_same["laws"]["osculating"].J_M}


def _q_before(case):
    from solvers.core.dynamics import propagate_torque_free

    return propagate_torque_free(case.q0, case.w0, case.inertia, case.momentum_bias,
                                 -case.sample_period)[0]


def fit_dt(dts, diffs):
    """Least-squares ``diff(dt) = a dt + b dt^2`` (no constant: the laws agree as dt -> 0).

    Parameters
    ----------
    dts : array_like
        Sample periods (s).
    diffs : array_like
        ``J_lag(dt) - J_osc`` (N^2 m^2 s).

    Returns
    -------
    dict
        ``a``, ``b``, the zero crossing ``dt_cross = -a/b`` and the minimum ``dt_min =
        -a/(2b)`` (None unless a and b have opposite signs), the largest residual, and the
        constant ``c0`` of a free fit ``c0 + a dt + b dt^2`` (near 0 if the limit is osculating).
    """
    x, y = np.asarray(dts, float), np.asarray(diffs, float)
    (a, b), *_ = np.linalg.lstsq(np.c_[x, x * x], y, rcond=None)
    c0 = float(np.polyfit(x, y, 2)[-1]) if x.size >= 3 else None
    opposite = a * b < 0
    return {"a": float(a), "b": float(b), "c0": c0,
            "dt_cross": float(-a / b) if opposite else None,
            "dt_min": float(-a / (2 * b)) if opposite else None,
            "max_residual": float(np.max(np.abs(a * x + b * x * x - y)))}


def _windowed(h, edges):
    """Trapezoidal integrals of |M|^2 over consecutive windows of the history grid."""
    e2, t = np.sum(h["M"] ** 2, axis=1), h["t"]
    return [float(np.trapezoid(e2[(t >= lo - 1e-9) & (t <= hi + 1e-9)],
                               t[(t >= lo - 1e-9) & (t <= hi + 1e-9)]))
            for lo, hi in zip(edges[:-1], edges[1:])]


def _q3(dt_values, window):
    from solvers.simulators.batch import simulate_batch

    case = _case("paper-3")
    T = case.duration
    edges = [0.0, window, T - window, T]
    osc = simulate_batch([case.with_sample_period(max(dt_values))], "osculating",
                         histories=True)[0]
    osc_small = simulate_batch([case.with_sample_period(0.25)], "osculating")[0]
    w_osc = _windowed(osc.history, edges)
    rows = []
    for dt in sorted(dt_values, reverse=True):
        lag = simulate_batch([case.with_sample_period(dt)], "lagrange", histories=True)[0]
        w_lag = _windowed(lag.history, edges)
        rows.append({"dt": dt, "J_lagrange": lag.J_M, "diff": lag.J_M - osc.J_M,
                     "rate_err_T_deg_s": lag.rate_err_T_deg_s,
                     "windows": [a - b for a, b in zip(w_lag, w_osc)],
                     "trapz_minus_J": sum(w_lag) - sum(w_osc) - (lag.J_M - osc.J_M)})
    return {"J_osculating": osc.J_M, "J_osculating_dt_0.25": osc_small.J_M,
            "window_edges": edges, "rows": rows,
            "fit": fit_dt([r["dt"] for r in rows], [r["diff"] for r in rows])}


def _q4(names, outs):
    from solvers.optimal_control.backend import BuiltOnce
    from solvers.optimal_control.guesses import continuous_sign
    from solvers.optimal_control.optimum import OptimumOptions, SearchPlan, search_and_certify

    out = {}
    for name in names:
        o = outs.get(name) or _run([_case(name)])[name]
        case, opts = o["case"], OptimumOptions()
        hist = o["laws"]["lagrange"].history
        same = search_and_certify(case, opts, {"lagrange": hist}, None, BuiltOnce(opts),
                                  SearchPlan(guesses=False))
        glob = o["optimum"]

        def turned(h):
            t, w = np.asarray(h["t"]), np.asarray(h["w"])
            s = t <= case.duration + 1e-9
            return float(np.degrees(np.trapezoid(np.linalg.norm(w[s], axis=1), t[s])))

        def sign(h):
            return int(np.sign(continuous_sign(np.asarray(h["q"]))[-1] @ case.qT))

        row = {"J_global": glob.J, "sign_global": glob.sign,
               "turned_global_deg": turned(glob.trajectory),
               "J_same": same.J, "status_same": same.status, "sign_same": same.sign,
               "turned_same_deg": turned(same.trajectory), "laws": {}}
        for law in LAWS:
            sim = o["laws"][law]
            row["laws"][law] = {"J_M": sim.J_M, "sign": sign(sim.history),
                                "turned_deg": turned(sim.history),
                                "gap_global": sim.J_M / glob.J - 1, "gap_same": sim.J_M / same.J - 1}
        out[name] = row
    return out


def open_questions(options=None, say=print) -> dict:
    """Compute the four answers (see the module docstring).

    Parameters
    ----------
    options : dict, optional
        Overrides of :data:`DEFAULTS`: ``margin`` (of the physical body), ``dt_values`` (s,
        question 3), ``window`` (s, the start and end windows of question 3) and
        ``winding_cases`` (question 4).
    say : callable
        Progress messages (one string each).

    Returns
    -------
    dict
        JSON-safe: ``physical_body``, ``coincidence``, ``dt_crossing``, ``winding`` (one per
        question), ``options`` and ``seconds`` (per question and in total).
    """
    from benchmark.io import json_safe

    opt = {**DEFAULTS, **(options or {})}
    out, seconds, t0, outs = {"options": opt}, {}, time.perf_counter(), {}
    steps = (("physical_body", "the physical body near case 3", lambda: _q1(opt["margin"])),
             ("coincidence", "the case-2 and case-3 error curves", lambda: _q2(outs)),
             ("dt_crossing", "J_M of case 3 against dt",
              lambda: _q3(opt["dt_values"], opt["window"])),
             ("winding", "the optimum of the laws' winding",
              lambda: _q4(opt["winding_cases"], outs)))
    for i, (key, text, step) in enumerate(steps):
        say(f"open questions {i + 1}/4: {text}")
        t1 = time.perf_counter()
        out[key] = step()
        if key == "physical_body":
            out[key], more = out[key]
            outs.update(more)
        seconds[key] = time.perf_counter() - t1
    seconds["total"] = time.perf_counter() - t0
    return json_safe({**out, "seconds": seconds})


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
           f"{r['J_osculating']:.7g} (at dt = 0.25 s: {r['J_osculating_dt_0.25']:.7g}) as dt "
           "shrinks. Why?", "",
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
        What :func:`open_questions` returned.

    Returns
    -------
    dict
        ``{"markdown": Path, "json": Path}``.
    """
    from benchmark.io import atomic_write_text, provenance, write_json

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = atomic_write_text(out / "open_questions.md", open_questions_markdown(result) + "\n")
    js = write_json(out / "open_questions.json", {**provenance(), **result})
    return {"markdown": md, "json": js}
