"""Figs 9-10 settled: every candidate cause of the paper's rate-error picture, run as one study.

The paper says of Figs 9-10 (the error between the desired and actual angular velocities):
"generally quite small with two spikes corresponding to the maneuver initial phase and to the
phase during which the angular velocity direction undergoes fast transitions in the body frame
(at about 120 s)". Under slewbench's default reading the later error is several humps of
similar height, none of them at a fast turn of the rate direction. The paper leaves open which
case the figures show, how the target's rotation vector is chosen, the sample period and the
frame of w0, so the study runs the Lagrange law over the grid

* case: ``paper-1``, ``paper-2``, ``paper-3``;
* guidance branch (:data:`solvers.laws.lagrange.BRANCHES`): ``continuous`` (slewbench's
  default), ``principal`` (``phi_{k|N}`` principal at every update) and ``principal-all``
  (``phi_{k|N+1}`` principal too);
* sample period dt = 0.5, 1, 2 s;
* w0 in body axes (the default) or in inertial axes (``R(q0)^T w0`` in body axes),

54 runs on the batched simulator, and measures on each the rate error ``|w_hat - w|`` (deg/s)
and the turn rate of the rate direction ``|d/dt (w/|w|)|`` (deg/s) computed three ways: from
the body rate ``w`` in body axes, from the desired rate ``w_hat`` in body axes and from ``w`` in
inertial axes. The slew starts at 10 s on the paper's clock (the other reading of "maneuver
start time 10 s", a coast before a 170 s slew, is in :func:`benchmark.studies.paper.
rate_error_study`); times below are on the paper's clock.

The paper's picture, as this study reads it (all four must hold; thresholds in the module
constants):

1. **start-up spike**: the largest error in the first three sample periods is at least
   :data:`PROMINENCE` times every later peak except the late spike;
2. **one late spike**: the largest later peak is at least :data:`PROMINENCE` times every other
   later peak (peaks closer than :data:`SEPARATION` s to it are its own);
3. **at about 120 s**: that spike lies within :data:`CLAIM_TOLERANCE` s of
   :data:`CLAIM_TIME` on the paper's clock;
4. **at a fast turn in the body frame**: a local maximum of the body-frame turn rate of ``w``
   lies within :data:`TURN_TOLERANCE` s of the spike, and is at least half the largest later
   turn rate.

Peaks are the local maxima of the per-sample-period maxima (:func:`benchmark.studies.paper.
interval_peaks`), leaving out the first three sample periods. :func:`causes_verdict` states
which readings give the picture, and :func:`figure_changes` what changes in the other figures'
quantities under the reading that gives it.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from solvers.core.attitude import eigen_angle, rotation_matrix
from solvers.core.case import Case
from solvers.core.dynamics import angular_acceleration
from solvers.laws import LawSpec
from solvers.laws.lagrange import BRANCHES, LagrangeLaw
from solvers.simulators.batch import simulate_batch
from solvers.simulators.loop import SimulationOptions

from .paper import PAPER_START, direction_rate, interval_peaks

__all__ = ["CASES", "DT_VALUES", "W0_FRAMES", "DIRECTIONS", "CLAIM_TIME", "CLAIM_TOLERANCE",
           "PROMINENCE", "SEPARATION", "TURN_TOLERANCE", "cause_case", "rate_error_causes",
           "picture_criteria", "causes_verdict", "figure_changes", "causes_markdown",
           "causes_figure", "write_causes"]

#: the paper's three example slews
CASES = ("paper-1", "paper-2", "paper-3")
#: sample periods run (s); T = 180 s is a whole multiple of each
DT_VALUES = (0.5, 1.0, 2.0)
#: the frames w0 is read in
W0_FRAMES = ("body", "inertial")
#: the rate-direction quantities: (label, which rate, frame)
DIRECTIONS = (("w, body axes", "w", "body"), ("w_hat, body axes", "w_des", "body"),
              ("w, inertial axes", "w", "inertial"))
#: "at about 120 s" (paper clock) and how far from it counts as about
CLAIM_TIME, CLAIM_TOLERANCE = 120.0, 10.0
#: a spike stands out when it is this many times every other later peak
PROMINENCE = 3.0
#: peaks closer than this to the late spike (s) are part of it
SEPARATION = 5.0
#: a fast turn "at" the spike: within this many seconds of it
TURN_TOLERANCE = 2.0
#: history points per sample period (the peaks are located to dt / SAMPLES)
SAMPLES = 20


def cause_case(case, dt, w0_frame):
    """``case`` with sample period ``dt`` and ``w0`` read in ``w0_frame``.

    Parameters
    ----------
    case : Case
    dt : float
        Sample period (s).
    w0_frame : {"body", "inertial"}
        ``"inertial"``: the case's ``w0`` numbers are inertial components, so the body-axis
        rate is ``R(q0)^T w0`` (``R`` body to inertial).

    Returns
    -------
    Case
    """
    if w0_frame not in W0_FRAMES:
        raise ValueError(f"w0_frame must be one of {W0_FRAMES}, got {w0_frame!r}")
    w0 = case.w0 if w0_frame == "body" else rotation_matrix(case.q0).T @ case.w0
    return Case.build(case.name, case.inertia, case.duration, dt, case.q0, w0, case.qT,
                      qT_next=case.qT_next, momentum_bias=case.momentum_bias,
                      allow_unphysical_inertia=case.allow_unphysical_inertia)


def _direction_turn_rate(history, rate, frame):
    """Turn rate of the direction of ``history[rate]`` in ``frame`` (rad/s)."""
    w = history[rate]
    if frame == "inertial":
        w = np.einsum("nij,nj->ni", rotation_matrix(history["q"]), w)
    return direction_rate(history["t"], w)


def _measure(case, sim):
    """Peaks of the rate error and of the turn rates of one run (paper clock)."""
    h = sim.history
    inside = h["t"] <= case.duration + 1e-9  # the slew only, not the coast after T
    t = h["t"][inside]
    hist = {k: v[inside] for k, v in h.items()}
    dt = case.sample_period
    err = np.degrees(np.linalg.norm(hist["w_des"] - hist["w"], axis=1))
    early = t < 3 * dt
    i0 = int(np.nanargmax(np.where(early, err, -np.inf)))
    peaks = interval_peaks(t, err, dt)
    row = {"startup_peak_deg_s": float(err[i0]), "startup_time": float(t[i0] + PAPER_START),
           "later_peaks": [(round(p + PAPER_START, 2), v) for p, v in peaks]}
    if peaks:
        late_t, late_v = max(peaks, key=lambda p: p[1])
        others = [v for p, v in peaks if abs(p - late_t) > SEPARATION]
        row.update(late_peak_deg_s=late_v, late_time=late_t + PAPER_START,
                   other_peak_deg_s=max(others) if others else 0.0)
    else:
        row.update(late_peak_deg_s=None, late_time=None, other_peak_deg_s=0.0)
    turns = {}
    for label, rate, frame in DIRECTIONS:
        turn = np.degrees(_direction_turn_rate(hist, rate, frame))
        tp = interval_peaks(t, turn, dt)
        fastest = max((v for _, v in tp), default=0.0)
        nearest = (min(tp, key=lambda p: abs(p[0] + PAPER_START - row["late_time"]))
                   if tp and row["late_time"] is not None else None)
        turns[label] = {
            "fastest_time": (max(tp, key=lambda p: p[1])[0] + PAPER_START) if tp else None,
            "fastest_deg_s": fastest,
            "nearest_time": None if nearest is None else nearest[0] + PAPER_START,
            "nearest_share": None if nearest is None or fastest == 0 else nearest[1] / fastest,
        }
    row["turns"] = turns
    return row


def picture_criteria(row):
    """The four parts of the paper's picture (module docstring) for one run: ``{name: bool}``."""
    late, other = row.get("late_peak_deg_s"), row.get("other_peak_deg_s", 0.0)
    if late is None:
        return {"startup_spike": False, "one_late_spike": False, "about_120_s": False,
                "at_body_turn": False}
    body = row["turns"][DIRECTIONS[0][0]]
    at_turn = (body["nearest_time"] is not None
               and abs(body["nearest_time"] - row["late_time"]) <= TURN_TOLERANCE
               and body["nearest_share"] >= 0.5)
    return {"startup_spike": row["startup_peak_deg_s"] >= PROMINENCE * other,
            "one_late_spike": late >= PROMINENCE * other,
            "about_120_s": abs(row["late_time"] - CLAIM_TIME) <= CLAIM_TOLERANCE,
            "at_body_turn": bool(at_turn)}


def rate_error_causes(cases, dt_values=DT_VALUES, branches=BRANCHES, w0_frames=W0_FRAMES):
    """Run the grid of the module docstring.

    Parameters
    ----------
    cases : dict of str to Case
        The paper's cases by name (``paper-1`` ...).
    dt_values, branches, w0_frames : sequences
        The grid (defaults: the module constants).

    Returns
    -------
    dict
        ``rows``: one per run (``case``, ``branch``, ``dt``, ``w0_frame``, ``status``,
        ``J_M``, ``err_T_deg``, the peaks of :func:`_measure`, ``criteria`` and ``score``, the
        number of criteria met); ``histories``: ``{(case, branch, dt, w0_frame): (t_paper,
        rate error deg/s, body-frame turn rate deg/s)}``; the grid.
    """
    options = SimulationOptions(samples_per_interval=SAMPLES)
    rows, histories = [], {}
    for name, case in cases.items():
        grid = list(itertools.product(dt_values, w0_frames))
        variants = [cause_case(case, dt, frame) for dt, frame in grid]
        for branch in branches:
            spec = LawSpec("lagrange", "lagrange", {"branch": branch}, LagrangeLaw)
            sims = simulate_batch(variants, spec, options, histories=True)
            for (dt, frame), c, sim in zip(grid, variants, sims):
                row = {"case": name, "branch": branch, "dt": dt, "w0_frame": frame,
                       "status": sim.status, "message": sim.message, "J_M": sim.J_M,
                       "err_T_deg": sim.err_T_deg}
                if sim.status == "ok":
                    row.update(_measure(c, sim))
                    row["criteria"] = picture_criteria(row)
                    row["score"] = sum(row["criteria"].values())
                    h = sim.history
                    histories[(name, branch, dt, frame)] = (
                        h["t"] + PAPER_START,
                        np.degrees(np.linalg.norm(h["w_des"] - h["w"], axis=1)),
                        np.degrees(direction_rate(h["t"], h["w"])))
                else:
                    row["criteria"], row["score"] = {}, 0
                rows.append(row)
    return {"rows": rows, "histories": histories,
            "grid": {"cases": list(cases), "dt": list(dt_values), "branches": list(branches),
                     "w0_frames": list(w0_frames)}}


def _label(row):
    return f"{row['case']}, {row['branch']} branch, dt = {row['dt']:g} s, {row['w0_frame']} w0"


def _reading(row):
    return (row["branch"], row["dt"], row["w0_frame"])


def _reading_label(reading):
    branch, dt, frame = reading
    return f"{branch} branch, dt = {dt:g} s, {frame} w0"


def causes_verdict(study):
    """The plain verdict: which readings give the paper's picture, and the closest ones.

    A reading is a (branch, dt, frame of w0) triple; it gives the picture on a case when the
    run meets all four parts of the module docstring.

    Returns
    -------
    dict
        ``verdict`` (``"reproduced under one reading"``, ``"reproduced under several
        readings"`` or ``"not reproduced"``), ``matching`` (``{reading label: [cases]}``),
        ``closest`` (labels of the best-scoring runs when no reading matches), ``best``
        (``(branch, dt, w0_frame)`` of the matching or closest reading, preferring case 3),
        ``default`` (the parts met by slewbench's default reading of case 3), ``text``.
    """
    ok = [r for r in study["rows"] if r["status"] == "ok"]
    full = [r for r in ok if r["score"] == 4]
    matching = {}
    for r in full:
        matching.setdefault(_reading_label(_reading(r)), []).append(r["case"])
    default = next((r for r in ok if (r["case"], *_reading(r))
                    == ("paper-3", "continuous", 1.0, "body")), None)
    top = max((r["score"] for r in ok), default=0)
    pool = full or [r for r in ok if r["score"] == top]
    pool = sorted(pool, key=lambda r: (r["case"] != "paper-3", r["case"]))
    if full:
        verdict = ("reproduced under one reading" if len(matching) == 1 else
                   "reproduced under several readings")
        text = ("The paper's picture (a start-up spike, one later spike at about 120 s, at a "
                "fast turn of the body-frame rate direction) is reproduced only under "
                + "; ".join(f"{label} (on {', '.join(cases)})" for label, cases
                            in matching.items()) + ": " + "; ".join(_describe(r) for r in full)
                + ".")
    else:
        verdict = "not reproduced"
        text = (f"No run gives the paper's picture; the closest meet {top} of the 4 parts: "
                + "; ".join(_describe(r) for r in pool) + ".")
    if default is not None:
        missing = [k for k, v in default["criteria"].items() if not v]
        text += (" slewbench's default reading (paper-3, continuous branch, dt = 1 s, body w0) "
                 f"meets {default['score']} of 4" + (f" (not: {', '.join(missing)})"
                                                     if missing else "") + ".")
    return {"verdict": verdict, "matching": matching,
            "closest": [_label(r) for r in pool] if not full else [],
            "best": _reading(pool[0]) if pool else None,
            "default": None if default is None else default["criteria"], "text": text}


def _describe(row):
    body = row["turns"][DIRECTIONS[0][0]]
    return (f"{_label(row)} (start-up {row['startup_peak_deg_s']:.3g} deg/s, late spike "
            f"{row['late_peak_deg_s']:.3g} deg/s at {row['late_time']:.1f} s, "
            f"{row['late_peak_deg_s'] / max(row['other_peak_deg_s'], 1e-300):.3g} times any "
            f"other later peak and {row['late_peak_deg_s'] / row['startup_peak_deg_s']:.3g} "
            f"times the start-up spike, body-frame turn rate "
            f"{body['fastest_deg_s']:.3g} deg/s at {body['nearest_time']:.1f} s)")


def figure_changes(cases, reading):
    """What the other figures' quantities become under ``reading`` against the default.

    Parameters
    ----------
    cases : dict of str to Case
    reading : dict
        ``branch``, ``dt``, ``w0_frame`` of the reading (a row of :func:`rate_error_causes`).

    Returns
    -------
    list of dict
        Per case: J_M, the error at T + dt against qT_next (Figs 5 and 8), the largest
        difference of the error angle to qT over the slew (Figs 4 and 7), the largest rate
        error (Figs 9-10) and the largest acceleration error ``|w_hat' - w'|`` (Figs 11-12),
        under the default reading and under ``reading``; ``identical`` when every number is
        equal bit for bit.
    """
    out = []
    options = SimulationOptions(samples_per_interval=SAMPLES)
    for name, case in cases.items():
        runs = {}
        for key, (branch, dt, frame) in {"default": ("continuous", case.sample_period, "body"),
                                         "reading": (reading["branch"], reading["dt"],
                                                     reading["w0_frame"])}.items():
            c = cause_case(case, dt, frame)
            spec = LawSpec("lagrange", "lagrange", {"branch": branch}, LagrangeLaw)
            runs[key] = (c, simulate_batch([c], spec, options, histories=True)[0])
        entry = {"case": name}
        angles = {}
        for key, (c, sim) in runs.items():
            h = sim.history
            inside = h["t"] <= c.duration + 1e-9
            w, q, M = h["w"][inside], h["q"][inside], h["M"][inside]
            accel = angular_acceleration(c.inertia, np.linalg.inv(c.inertia), c.momentum_bias,
                                         w, M)
            angles[key] = (h["t"][inside], np.degrees(eigen_angle(q, c.qT)))
            entry[key] = {
                "J_M": sim.J_M, "err_T_next_deg": sim.err_T_next_deg,
                "max_rate_error_deg_s": float(np.degrees(np.max(np.linalg.norm(
                    h["w_des"][inside] - w, axis=1)))),
                "max_accel_error_deg_s2": float(np.degrees(np.nanmax(np.linalg.norm(
                    h["w_dot_des"][inside] - accel, axis=1)))),
            }
        (t0, a0), (t1, a1) = angles["default"], angles["reading"]
        entry["max_error_angle_difference_deg"] = (
            float(np.max(np.abs(np.interp(t0, t1, a1) - a0))))
        entry["identical"] = entry["default"] == entry["reading"]
        out.append(entry)
    return out


def _fmt(value, spec=".3g"):
    return "-" if value is None else format(value, spec)


def causes_markdown(study, verdict, changes, reading):
    """``rate_error_causes.md``: the verdict, the grid table and the other figures' changes."""
    ok = "yes", "no"
    lines = ["# Figs 9-10: the candidate causes of the rate-error picture", "",
             "The paper: the rate error is \"generally quite small with two spikes "
             "corresponding to the maneuver initial phase and to the phase during which the "
             "angular velocity direction undergoes fast transitions in the body frame (at about "
             "120 s)\". Every run below is the Lagrange law on the batched simulator; times on "
             "the paper's clock (the slew starts at 10 s). The four parts of the picture: "
             f"(1) a start-up spike at least {PROMINENCE:g} times every later peak but the late "
             f"spike, (2) one late spike at least {PROMINENCE:g} times every other later peak, "
             f"(3) within {CLAIM_TOLERANCE:g} s of {CLAIM_TIME:g} s, (4) within "
             f"{TURN_TOLERANCE:g} s of a fast turn (a local maximum of at least half the "
             "largest later turn rate) of the body-frame rate direction.", "",
             "Branches: *continuous* (slewbench's default) takes the target's rotation vector "
             "phi_{k|N} nearest the previous update's and phi_{k|N+1} nearest phi_{k|N}; "
             "*principal* takes phi_{k|N} principal (at most 180 deg) at every update; "
             "*principal-all* takes both principal, so the cubic breaks when the remaining "
             "angle passes 180 deg. \"x other peaks\" and \"x start-up\" are the late spike "
             "over the largest other later peak and over the start-up spike.", "",
             f"**Verdict: {verdict['verdict']}.** {verdict['text']}", ""]
    lines += ["| case | branch | dt [s] | w0 | J_M | start-up [deg/s] | late spike [deg/s] at "
              "[s] | x other peaks | x start-up | fastest turn (w body / w_hat body / "
              "w inertial) [s] | turn at spike [s] | parts met |",
              "|---|---|---:|---|---:|---:|---:|---:|---:|---|---:|---|"]
    for r in study["rows"]:
        if r["status"] != "ok":
            lines.append(f"| {r['case']} | {r['branch']} | {r['dt']:g} | {r['w0_frame']} | "
                         f"{r['status']} | | | | | | | |")
            continue
        turns = r["turns"]
        fast = " / ".join(_fmt(turns[label]["fastest_time"], ".1f") for label, _, _ in DIRECTIONS)
        ratio = (r["late_peak_deg_s"] / r["other_peak_deg_s"] if r["other_peak_deg_s"] else None)
        met = ", ".join(str(i + 1) for i, v in enumerate(r["criteria"].values()) if v) or "none"
        lines.append(
            f"| {r['case']} | {r['branch']} | {r['dt']:g} | {r['w0_frame']} | {r['J_M']:.6g} | "
            f"{r['startup_peak_deg_s']:.3g} | {_fmt(r['late_peak_deg_s'])} at "
            f"{_fmt(r['late_time'], '.1f')} | {_fmt(ratio)} | "
            f"{_fmt(r['late_peak_deg_s'] / r['startup_peak_deg_s'])} | {fast} | "
            f"{_fmt(turns[DIRECTIONS[0][0]]['nearest_time'], '.1f')} | {met} |")
    lines += ["", f"## The other figures under {reading}", "",
              "Default: continuous branch, the case's dt, body w0.", "",
              "| case | J_M default / reading | miss at T + dt [deg] (Figs 5, 8) | "
              "error-angle difference [deg] (Figs 4, 7) | max rate error [deg/s] (Figs 9-10) | "
              "max acceleration error [deg/s^2] (Figs 11-12) | identical |",
              "|---|---|---|---:|---|---|---|"]
    for e in changes:
        d, g = e["default"], e["reading"]
        lines.append(
            f"| {e['case']} | {d['J_M']:.6g} / {g['J_M']:.6g} | {d['err_T_next_deg']:.3g} / "
            f"{g['err_T_next_deg']:.3g} | {e['max_error_angle_difference_deg']:.3g} | "
            f"{d['max_rate_error_deg_s']:.3g} / {g['max_rate_error_deg_s']:.3g} | "
            f"{d['max_accel_error_deg_s2']:.3g} / {g['max_accel_error_deg_s2']:.3g} | "
            f"{ok[0] if e['identical'] else ok[1]} |")
    return "\n".join(lines) + "\n"


def causes_figure(study, case="paper-3", dt=1.0):
    """Rate error (log scale) and body-frame turn rate of ``case`` at ``dt``: one panel per
    branch and frame of w0, the claim window shaded."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    grid = study["grid"]
    branches, frames = grid["branches"], grid["w0_frames"]
    fig = Figure(figsize=(11, 2.6 * len(branches)), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(branches), len(frames), squeeze=False, sharex=True)
    rows = {(r["branch"], r["w0_frame"]): r for r in study["rows"]
            if r["case"] == case and r["dt"] == dt}
    for (i, branch), (j, frame) in itertools.product(enumerate(branches), enumerate(frames)):
        ax = axes[i, j]
        key = (case, branch, dt, frame)
        r = rows.get((branch, frame))
        if key not in study["histories"]:
            ax.text(0.5, 0.5, f"{branch}, {frame} w0: {r['status'] if r else 'not run'}",
                    transform=ax.transAxes, ha="center")
            continue
        t, err, turn = study["histories"][key]
        ax.axvspan(CLAIM_TIME - CLAIM_TOLERANCE, CLAIM_TIME + CLAIM_TOLERANCE, color="0.9",
                   label="120 +- 10 s")
        ax.semilogy(t, np.maximum(err, 1e-7), color="C0", lw=1.0, label="|w_hat - w| [deg/s]")
        twin = ax.twinx()
        twin.plot(t, turn, color="C3", lw=0.8, alpha=0.7, label="turn rate of w/|w| [deg/s]")
        twin.set_ylabel("turn rate [deg/s]", color="C3", fontsize=8)
        twin.tick_params(axis="y", labelcolor="C3", labelsize=7)
        met = sum(r["criteria"].values())
        ax.set_title(f"{branch} branch, w0 in {frame} axes: {met} of 4 parts", fontsize=9)
        ax.set_ylabel("rate error [deg/s]", fontsize=8)
        ax.tick_params(labelsize=7)
        if i == 0 and j == 0:
            handles = ax.get_legend_handles_labels()
            twins = twin.get_legend_handles_labels()
            ax.legend(handles[0] + twins[0], handles[1] + twins[1], fontsize=7,
                      loc="lower left")
    for ax in axes[-1]:
        ax.set_xlabel("paper clock [s] (slew from 10 s to 190 s)", fontsize=8)
    fig.suptitle(f"Figs 9-10 causes: {case}, dt = {dt:g} s, rate error and body-frame turn "
                 "rate of the rate direction", fontsize=10)
    return fig


def write_causes(cases, out_dir):
    """Run the study and write ``rate_error_causes.md``, ``.csv``, ``.json`` and ``.png``.

    Parameters
    ----------
    cases : dict of str to Case
        The paper's cases by name.
    out_dir : str or Path

    Returns
    -------
    dict
        ``verdict``, ``changes``, ``reading`` and the paths written.
    """
    from ..report.figures.common import save_png
    from ..io import (atomic_write_text, provenance, provenance_comments, provenance_footer,
                      write_csv, write_json)

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    study = rate_error_causes(cases)
    verdict = causes_verdict(study)
    best = verdict["best"]
    reading = _reading_label(best) if best else "no reading"
    changes = (figure_changes(cases, dict(zip(("branch", "dt", "w0_frame"), best)))
               if best else [])
    prov = provenance()
    header = ["case", "branch", "dt_s", "w0_frame", "status", "J_M", "err_T_deg",
              "startup_peak_deg_s", "startup_time_s", "late_peak_deg_s", "late_time_s",
              "other_peak_deg_s"] + [f"fastest_turn_time_s ({label})" for label, _, _ in
                                     DIRECTIONS] + ["turn_at_spike_time_s", "parts_met"]
    rows = []
    for r in study["rows"]:
        turns = r.get("turns", {})
        rows.append([r["case"], r["branch"], r["dt"], r["w0_frame"], r["status"], r["J_M"],
                     r["err_T_deg"], r.get("startup_peak_deg_s"), r.get("startup_time"),
                     r.get("late_peak_deg_s"), r.get("late_time"), r.get("other_peak_deg_s")]
                    + [turns.get(label, {}).get("fastest_time") for label, _, _ in DIRECTIONS]
                    + [turns.get(DIRECTIONS[0][0], {}).get("nearest_time"), r["score"]])
    paths = [
        atomic_write_text(out / "rate_error_causes.md",
                          causes_markdown(study, verdict, changes, reading)
                          + provenance_footer(prov)),
        write_csv(out / "rate_error_causes.csv", header, rows,
                  comments=[*provenance_comments(prov),
                            "Figs 9-10 candidate causes (benchmark.studies.rate_error_causes)"]),
        write_json(out / "rate_error_causes.json",
                   {**prov, "grid": study["grid"], "rows": study["rows"], "verdict": verdict,
                    "reading": reading, "changes": changes,
                    "cases": {n: c.sha256 for n, c in cases.items()}}),
        save_png(causes_figure(study), out / "rate_error_causes.png"),
    ]
    return {"verdict": verdict, "changes": changes, "reading": reading, "paths": paths}
