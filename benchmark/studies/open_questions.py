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

import numpy as np

__all__ = ["DEFAULTS", "physical_moments", "open_questions", "fit_dt", "claim_verdicts",
           "physical_case"]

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
