"""The paper's quantitative claims measured on slewbench runs: each claim beside the measured
value and a verdict from one vocabulary (:data:`VERDICTS`), for REPORT.md
(:mod:`benchmark.studies.reproduce`)."""

from __future__ import annotations

import numpy as np

__all__ = ["VERDICTS", "measure_claims"]

#: the fixed vocabulary of every verdict in REPORT.md
VERDICTS = ("holds", "holds partly", "fails", "not reproduced")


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


def measure_claims(outcomes, audits, convergence=None, rate_study=None, findings=None,
                   breakdown=None):
    """The paper's quantitative claims with our measured value and a verdict (list of dicts).

    Every verdict is one of :data:`VERDICTS`; ``note`` says why when it is not plain."""
    from solvers.core.sensitivity import scaled_sensitivities

    from ..report.figures.common import error_with_coast, jr_curve

    claims = []

    def add(claim, source, measured, verdict, note=""):
        if verdict not in VERDICTS:
            raise ValueError(f"verdict {verdict!r} not one of {VERDICTS}")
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
        "holds", "the bound 4 is attained only in the limit dt/T_k -> 0")
    i_min = int(np.argmin(s["S_r_kN"]))
    add("Acceleration becomes less sensitive to the control points as the slew progresses "
        "(lambda grows)", "Fig 3",
        f"S_r(k|k) and S_p(k|N) decrease monotonically; S_r(k|N) falls to "
        f"{s['S_r_kN'][i_min]:.4f} at lambda = {lam[i_min]:.3f}, then rises to "
        f"{s['S_r_kN'][-1]:.3f} at lambda = 1",
        "holds partly", "not for the final-slope sensitivity S_r(k|N)")

    if "paper-1" in outcomes:
        o = outcomes["paper-1"]
        case = o["case"]
        m = e["paper-1"]["laws"].get("lagrange", {})
        ang = float(np.degrees(case.slew_angle))
        if m.get("err_T_next_deg") is not None:
            frac = m["err_T_next_deg"] / ang
            fixed = (findings or {}).get("paper-1")
            against_fixed = "" if fixed is None else (
                f"; against the fixed qT instead: {fixed['miss_fixed_qT_at_T_next_deg']:.3f} deg "
                f"= {fixed['miss_fixed_qT_at_T_next_deg'] / ang:.2%}")
            add("Case 1: error at the next measurement after T (T + dt) < 0.01% of the total "
                "slew angle", "Fig 5",
                f"{m['err_T_next_deg']:.3e} deg = {frac:.3%} of {ang:.2f} deg against qT_next, "
                f"the target's own torque-free coast from (qT, wT){against_fixed}",
                "holds" if frac < 1e-4 else "fails",
                "the paper's error after T is read as the error to the coasting target")
            add("Case 1: target attitude at T reached with very good accuracy", "Figs 4-5",
                f"{m['err_T_deg']:.2e} deg at T (lagrange)", "holds")
        err = error_with_coast(o).get("lagrange")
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
                "error", "holds" if lin < 0.1 else "holds partly",
                "" if lin < 0.1 else "visible S-shaped curvature")
        sim = o["laws"].get("lagrange")
        if sim is not None and sim.status == "ok":
            h = sim.history
            jr = jr_curve(case, h["t"], h["w"], h["M"])
            lin = _linearity(h["t"], jr)
            add("Case 1: Jr(t) slightly curved but close to linear", "Fig 6, Eq 64",
                f"largest deviation from the chord = {lin:.1%} of Jr(T) = "
                f"{np.degrees(jr[-1]):.4g} deg/s", "holds" if lin < 0.1 else "holds partly",
                "" if lin < 0.1 else "more than slightly curved")
    if "paper-2" in outcomes and "paper-3" in outcomes:
        lin = {}
        for n in ("paper-2", "paper-3"):
            err = error_with_coast(outcomes[n]).get("lagrange")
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
        e2 = error_with_coast(outcomes["paper-2"]).get("lagrange")
        e3 = error_with_coast(outcomes["paper-3"]).get("lagrange")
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
                "omitted quadratic term e x I e", "holds partly",
                "first order in e only: Eq 63 is the linearisation; the exact error dynamics "
                "add e x I e")
    if rate_study is not None:
        add("Rate error small with two spikes, the initial phase and about 120 s, where the "
            "body-frame rate direction changes fast", "Figs 9-10", rate_study["measured"],
            rate_study["verdict"], rate_study["why"])
    if "paper-3" in outcomes:
        sim = outcomes["paper-3"]["laws"].get("lagrange")
        if sim is not None and sim.status == "ok":
            h = sim.history
            pa = _peak_times(h["t"], h["w_dot_des"] - h["w_dot"], 20.0)
            wmax = np.degrees(np.nanmax(np.linalg.norm(h["w_des"] - h["w"], axis=1)))
            amax = np.degrees(np.nanmax(np.linalg.norm(h["w_dot_des"] - h["w_dot"], axis=1)))
            zero2 = ""
            sim2 = outcomes.get("paper-2", {}).get("laws", {}).get("lagrange")
            if sim2 is not None and sim2.status == "ok":
                a2 = np.degrees(np.nanmax(np.linalg.norm(sim2.history["w_dot_des"]
                                                         - sim2.history["w_dot"], axis=1)))
                zero2 = (f"; on the spherical case 2 the acceleration error is {a2:.1e} deg/s^2 "
                         "(identically zero up to round-off), so Figs 11-12 are of case 3")
            # where the maximum is (the start-up transient) and the late peak's own value
            where = ""
            if "early" in pa and ("late" not in pa or pa["early"][1] >= pa["late"][1]):
                where = f" at start-up ({pa['early'][0]:.1f} s slew time)"
            elif "late" in pa:
                where = f" at {pa['late'][0]:.1f} s slew time"
            late = ""
            if "late" in pa and "early" in pa and pa["early"][1] >= pa["late"][1]:
                late = (f"; late peak {np.degrees(pa['late'][1]):.2e} deg/s^2 at "
                        f"{pa['late'][0]:.1f} s slew time")
            add("paper-3: acceleration errors entirely similar behaviour, smaller scale",
                "Figs 11-12",
                f"max |w^' - w'| = {amax:.2e} deg/s^2{where}{late} vs max |w^ - w| = "
                f"{wmax:.2e} deg/s{zero2}",
                "holds" if amax < wmax else "fails",
                "different units: the comparison is of the plotted numbers, as in the paper")
    if findings:
        miss = {n: f["miss_T_next_deg"] for n, f in findings.items() if f}
        add("The guidance law passes through the attitude at the first measurement after T "
            "(T + dt)", "text after Eq 59",
            ", ".join(f"{n}: misses qT_next by {v:.2g} deg" for n, v in miss.items()),
            "fails" if max(miss.values()) > 1e-6 else "holds",
            "after T the body coasts torque-free with the rate it has, which is not wT")
    if breakdown:
        slow = breakdown.get("paper-1 with case-3 inertia")
        parts = "; ".join(f"{n}: |w x (I w + h)| / |I w^'| = {b['gyro_over_accel']:.2g} (L2 over "
                          f"the slew), peaks {b['gyro_max']:.3g} vs {b['accel_max']:.3g} N m"
                          for n, b in breakdown.items())
        ok = slow is not None and slow["gyro_over_accel"] < 0.1
        add("The rotation-vector acceleration dominates the commanded torque for slow, "
            "well-sampled slews", "before Eq 60", parts, "holds" if ok else "holds partly",
            "true only trivially on the spherical cases 1-2 (no gyroscopic torque); the slow "
            "test is case 1's boundary conditions on case 3's body, where the gyroscopic term "
            "is still "
            + (f"{slow['gyro_over_accel']:.0%} of the acceleration term" if slow else "unknown")
            + "; on the agile case 3 the two are comparable")
    gaps = {n: e[n]["laws"].get("lagrange", {}).get("gap") for n in e}
    gm = {n: e[n]["laws"].get("lagrange", {}).get("gap_matched") for n in e}
    if all(v is not None for v in gaps.values()) and gaps:
        add("Near-optimal overall for relatively small and slow slews (and not for agile ones)",
            "Conclusions, Eq 55",
            "lagrange gap / gap_matched: " + "; ".join(
                f"{n}: {gaps[n]:+.2%} / {gm[n]:+.2%}" if gm[n] is not None else
                f"{n}: {gaps[n]:+.2%}" for n in gaps),
            "holds" if gm.get("paper-1") is not None and abs(gm["paper-1"]) < 0.01 else "fails",
            "case 1 within 1% (matched gap); the agile cases 2-3 are far from optimal")
    for n, a in audits.items():
        if a is None:
            continue
        add(f"{n}: the 4-point Lagrange cubic is the least-curved path through its four points",
            "Eqs 49-51", f"J_min/J_cubic = {a['ratio_total']:.4f} on [-dt, T+dt] "
            "(natural spline)", "fails" if a["ratio_total"] < 1 - 1e-6 else "holds",
            "a natural spline is less curved; Eq 49 on [0, T] with four point constraints is "
            "degenerate (infimum 0)")
    if convergence is not None:
        orders = convergence["orders"]
        small = min(convergence["dt_values"])
        at_small = {r["case"]: r for r in convergence["rows"] if r["dt"] == small}
        fitted = [v for o in orders.values() for k, v in o.items() if k != "J_M" and v]
        add("Lagrange law tends to the osculating law as dt -> 0 (design criterion)",
            "Eqs 37-48 limit (Eq 44 corrected)",
            f"dt = {max(convergence['dt_values']):g} ... {small:g} s, largest difference over "
            "the slew from osculating: " + "; ".join(
                f"{n}: attitude {at_small[n]['attitude_deg']:.2g} deg, J_M "
                f"{at_small[n]['J_M']:.2g} at dt = {small:g} s, orders (attitude, rate, torque, "
                f"J_M) " + ", ".join(f"{o[k]:.2f}" if o[k] is not None else "-" for k in o)
                for n, o in orders.items() if n in at_small),
            "holds" if fitted and min(fitted) > 0.8 else "fails",
            "first order in dt for attitude, rate and torque; the J_M difference of case 3 is "
            "not a clean power law (steep from 2 s to 0.25 s, nearly flat below; see "
            "dt_convergence.md); the basis tends to the osculating basis "
            "(tests/test_polynomials.py::test_small_sample_period_limit_is_the_osculating_basis)")
    return claims
