"""The REPORT.md caption of every paper figure: its number, the paper figure it reproduces,
what it plots, for which case and on which clock, and the claims it tests with their verdicts.
"""

from __future__ import annotations

__all__ = ["CAPTIONS", "caption"]


def _entry(number, paper, what, case, clock, sources=()):
    return dict(number=number, paper=paper, what=what, case=case, clock=clock,
                sources=tuple(sources))


#: per figure file: its number, the paper figure it reproduces (None: slewbench's own), what it
#: plots, the case, the clock, and the claim sources it tests (a claim whose source names one
#: of them, e.g. "Fig 6, Eq 64" for "Fig 6", is tested by it)
CAPTIONS = {
    "fig03_sensitivity": _entry(
        "3", "3", "the scaled sensitivities of the rotation-vector acceleration to the control "
        "points, S_r(k|k) (initial slope, Eq 60), S_p(k|N) (displacement, Eq 61) and S_r(k|N) "
        "(final slope, Eq 62), against lambda = dt/T_k; 1 is a constant-acceleration "
        "trajectory, 4 the paper's bound", "analytic, Eqs 60-62 (no run)",
        "lambda = dt/T_k on a log axis; top axis: slew time of measurement k for T = 180 s, "
        "dt = 1 s", ("Fig 3",)),
    "fig04_error_paper1": _entry(
        "4", "4", "the eigen-angle between the attitude and the target attitude over the slew "
        "for the lagrange and osculating laws and the optimum (after T: to the target's own "
        "torque-free coast)", "paper-1", "slew time, 0 to T + dt", ("Fig 4", "Figs 4-5")),
    "fig05_error_near_T_paper1": _entry(
        "5", "5", "the error near T: top, a linear zoom on [T - 0.3 dt, T + dt] against the "
        "0.01%-of-slew-angle threshold (red dashed); bottom, the lagrange law's error during "
        "the torque-free coast after T on log-log axes, its value at T + dt in the legend",
        "paper-1", "slew time; T solid, T + dt dotted; torque-free coast after T",
        ("Fig 5", "Figs 4-5")),
    "fig06_Jr": _entry(
        "6", "6", "the kinematic performance measure Jr(t), the integral of |dw/dt| (Eq 64), "
        "in deg/s (the table gives Jr(T) in rad/s) for each law and the optimum, with the "
        "chord of case 1's lagrange curve, the straight line the claim is measured against",
        "paper-1, paper-2, paper-3 (one panel each)", "slew time", ("Fig 6",)),
    "fig07_error_agile": _entry(
        "7", "7", "the eigen-angle to the target over the slew of the agile cases for each law "
        "and the optimum; magenta lines mark where the lagrange curve folds at 180 deg (the "
        "remaining rotation passes half a turn)", "paper-2, paper-3 (one panel each)",
        "slew time, 0 to T + dt", ("Fig 7",)),
    "fig08_error_near_T_agile": _entry(
        "8", "8", "the error near T of both agile cases: top, a linear zoom against the "
        "0.01%-of-slew-angle threshold; bottom, the lagrange coasts after T on log-log axes, "
        "their values at T + dt in the legend", "paper-2 and paper-3 overlaid",
        "slew time; T solid, T + dt dotted; torque-free coast after T", ("Fig 8",)),
    "fig09_rate_error": _entry(
        "9", "9", "the desired minus actual body rate w^ - w of the lagrange law (body x, y, z "
        "components, deg/s) over the whole slew; inset: the start-up transient",
        "paper-3 (the paper does not name the case)", "slew time (paper clock on top)",
        ("Figs 9-10",)),
    "fig10_rate_error_small": _entry(
        "10", "10", "w^ - w of the lagrange law at small scale (start-up spike clipped) with "
        "the turn rate of the body-frame rate direction |d/dt (w/|w|)| (dotted, right axis), "
        "the paper's explanation of the spikes; red line at 120 s on the paper clock",
        "paper-3 (top) and paper-2 (bottom)", "slew time (paper clock on top)",
        ("Figs 9-10",)),
    "fig10b_rate_error_readings": _entry(
        "10b", None, "|w^ - w| of the lagrange law (log scale) with the rate-direction turn "
        "rate under each reading of the paper's examples (slew start at 10 s or a 10 s coast "
        "first; w0 in body or inertial axes), to see which reading gives the paper's spike "
        "near 120 s", "paper-3 under each reading of the examples", "paper clock",
        ("Figs 9-10",)),
    "fig11_accel_error": _entry(
        "11", "11", "the desired minus actual body acceleration w^' - w' of the lagrange law "
        "(body x, y, z components, deg/s^2) over the whole slew; inset: the start-up "
        "transient", "paper-3 (on the spherical case 2 it is zero)",
        "slew time (paper clock on top)", ("Figs 11-12",)),
    "fig12_accel_error_small": _entry(
        "12", "12", "w^' - w' of the lagrange law at small scale (the y axis fitted to the "
        "values after the first 3 sample periods)", "paper-3", "slew time (paper clock on top)",
        ("Figs 11-12",)),
    "fig13_body_z_sphere": _entry(
        "13", "13", "the path of the body Z axis on the unit sphere (inertial components) for "
        "each law and the optimum from two opposite viewpoints, the far hemisphere faint and "
        "dashed; start (q0) and end (qT) marked", "paper-3", "whole slew"),
    "fig14_dt_convergence": _entry(
        "14", None, "the largest difference over [0, T] between the lagrange and osculating "
        "laws (attitude, rate, torque, J_M) against the sample period dt, log-log, with the "
        "fitted order per case and a slope-1 reference", "paper-1, paper-2, paper-3",
        "dt = 2 ... 0.05 s", ("Eqs 37-48 limit (Eq 44 corrected)",)),
}


def _tests(source, sources):
    """Whether a claim of ``source`` ("Fig 6, Eq 64") is tested by a figure of ``sources``."""
    return bool({part.strip() for part in source.split(",")} & set(sources))


def caption(name, claims):
    """REPORT.md caption of figure ``name``: its number and the paper figure it reproduces,
    what it plots, case, clock, the claims it tests and their verdicts.

    Parameters
    ----------
    name : str
        File name of the figure without extension (a key of :data:`CAPTIONS`).
    claims : list of dict
        The claims of :func:`benchmark.studies.claims.measure_claims` (``claim``, ``source``,
        ``verdict``).

    Returns
    -------
    str
        ``"*Figure 9 (paper Fig. 9)*: <what> -- case: ...; clock: .... Tests: ..."``; a
        figure of slewbench's own is ``"Figure 10b (slewbench; no paper counterpart)"``.
    """
    entry = CAPTIONS.get(name)
    if entry is None:
        return f"*{name}* -- case: -; clock: -. Illustration."
    label = (f"Figure {entry['number']} (paper Fig. {entry['paper']})" if entry["paper"]
             else f"Figure {entry['number']} (slewbench; no paper counterpart)")
    tested = [c for c in claims if _tests(c["source"], entry["sources"])]
    text = f"*{label}*: {entry['what']} -- case: {entry['case']}; clock: {entry['clock']}."
    if tested:
        text += " Tests: " + "; ".join(f"\"{c['claim']}\" -- **{c['verdict']}**"
                                       for c in tested) + "."
    elif entry["paper"]:
        text += " Illustration (the paper states no quantitative claim for it)."
    else:
        text += " Illustration."
    return text
