"""The figures of single runs and of studies: a case's time histories, the actuator-limit study
(``slewbench sensitivity --param max_torque``) and the leaderboard's gap against compute cost."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from solvers.core.attitude import eigen_angle

from .common import STYLE, new_figure, trajectories

__all__ = ["history_figure", "torque_limit_figure", "write_torque_limit_figure",
           "pareto_figure"]


def history_figure(outcome, laws=None):
    """Time histories of one case: torque norm, angle to the target and rate error, per law.

    Parameters
    ----------
    outcome : dict
        One outcome of :func:`benchmark.run.run_case` (``"case"``, ``"laws"``, ``"optimum"``).
    laws : sequence of str, optional
        The laws to draw (default every law that ran ``"ok"``, and the optimum when solved).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels against t (s): ``|M|`` (N m), the eigen-angle between q(t) and qT (deg,
        log scale) and ``|w(t) - wT|`` (deg/s, body axes).
    """
    case = outcome["case"]
    curves = trajectories(outcome)
    if laws is not None:
        missing = [name for name in laws if name not in curves]
        if missing:
            raise KeyError(f"no history of {missing} on {case.name} (have {sorted(curves)})")
        curves = {name: curves[name] for name in laws}
    fig, axes = new_figure(3, 1, size=(7.0, 7.5), sharex=True)
    ax_m, ax_e, ax_w = axes[:, 0]
    for name, (t, q, w, M) in curves.items():
        style = dict(STYLE[name])
        style["label"] = name
        ax_m.plot(t, np.linalg.norm(M, axis=1), **style)
        ax_e.semilogy(t, np.maximum(np.degrees(eigen_angle(q, case.qT)), 1e-12), **style)
        ax_w.plot(t, np.degrees(np.linalg.norm(w - case.wT, axis=1)), **style)
    ax_m.set_ylabel("torque |M| [N m]")
    ax_e.set_ylabel("angle to qT [deg]")
    ax_w.set_ylabel("rate error |w - wT| [deg/s]")
    ax_w.set_xlabel("t [s]")
    ax_m.set_title(f"{case.name}: time histories")
    ax_m.legend(loc="best", fontsize="small")
    for ax in axes[:, 0]:
        ax.grid(True, alpha=0.3)
    return fig


def torque_limit_figure(study):
    """Each law's cost, gap, time at the bound and terminal errors against the torque bound.

    Parameters
    ----------
    study : dict
        A :func:`benchmark.studies.sensitivity.run_study` result with ``param`` ``max_torque`` (norm
        bound) or ``max_torque_box`` (per-axis bound).

    Returns
    -------
    matplotlib.figure.Figure
        Six panels against the bound (N m), the x axis running from loose to tight: J_M of the
        delivered torque with the bounded optimum J* where solved, the gap to it, the
        saturated fraction, the peak applied torque, and the terminal attitude and rate
        errors at T (log scales). Points of a law that diverged are left out; bounds under
        which the optimum is infeasible (the duration shorter than the minimum time) are
        shaded.
    """
    fig, axes = new_figure(3, 2, size=(10.0, 10.5), sharex=True)
    form = "|M|" if study["param"] == "max_torque" else "|M_i|"
    laws = list(dict.fromkeys(r["law"] for r in study["rows"]))
    values = sorted(set(study["values"]))
    span = (max(values) - min(values)) or 1.0
    infeasible = [r["value"] for r in study["rows"] if r.get("optimum_status") == "infeasible"]

    def series(law, key, scale=1.0):
        # NaN where the value is missing, so that a line does not bridge the gap
        rows = sorted((r for r in study["rows"] if r["law"] == law), key=lambda r: r["value"])
        y = np.array([np.nan if r.get(key) is None else r[key] * scale for r in rows])
        if not np.any(np.isfinite(y)):
            return np.array([]), np.array([])
        return np.array([r["value"] for r in rows]), y

    panels = [("J_M", "J_M of the delivered torque [N$^2$ m$^2$ s]", 1.0, "linear"),
              ("gap", "gap to the bounded optimum [%]", 100.0, "linear"),
              ("saturated_fraction", "saturated fraction of [0, T] [%]", 100.0, "linear"),
              ("peak_torque", "peak applied torque [N m]", 1.0, "linear"),
              ("err_T_deg", "attitude error at T [deg]", 1.0, "log"),
              ("rate_err_T_deg_s", "rate error at T [deg/s]", 1.0, "log")]
    for ax, (key, label, scale, yscale) in zip(axes.flat, panels):
        drawn = False
        for law in laws:
            style = STYLE[law]
            x, y = series(law, key, scale)
            if len(x):
                ax.plot(x, y, marker="o", ms=4, color=style["color"], lw=style["lw"],
                        ls=style.get("ls", "-"), label=style["label"])
                drawn = True
            if key == "gap":  # and against the optimum to the state the law reached
                x, y = series(law, "gap_matched", scale)
                if len(x):
                    ax.plot(x, y, marker="x", ms=6, color=style["color"], lw=0.8, ls=":",
                            label=f"{law}: gap_matched (to the state reached)")
                    drawn = True
        if key == "J_M":
            opt = sorted({(r["value"], r["J_opt"], r.get("optimum_status")) for r in
                          study["rows"] if r.get("J_opt") is not None
                          and np.isfinite(r["J_opt"])})
            if opt:
                x, y, status = zip(*opt)
                ax.plot(x, y, color="k", lw=1.0, ls=":")
                certified = [s_ == "certified" for s_ in status]
                for flag, face, text in ((True, "k", "bounded optimum J* (certified)"),
                                         (False, "none", "bounded optimum J* (not certified)")):
                    pts = [(a, b) for a, b, c in zip(x, y, certified) if c == flag]
                    if pts:
                        ax.plot(*zip(*pts), ls="none", marker="s", ms=5, mec="k", mfc=face,
                                label=text)
        if infeasible:
            ax.axvspan(max(infeasible), min(values) - 0.04 * span, color="0.85", zorder=0,
                       label="bound infeasible in T (J* none)" if key == "J_M" else None)
        if key == "peak_torque":
            ax.plot(values, values, color="0.6", lw=0.8, ls="--",
                    label="the bound" if form == "|M|" else "the bound (per axis)")
        if not drawn:
            solved = (study.get("options") or {}).get("optimum") is not None
            text = ("no data" if key != "gap" else
                    "no certified optimum: no gap" if solved else
                    "no optimum solved (--no-optimum)")
            ax.text(0.5, 0.5, text,
                    transform=ax.transAxes, ha="center", va="center", color="0.4")
        elif yscale == "log":
            positive = [y for law in laws for y in series(law, key, scale)[1] if y > 0]
            if positive:
                ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        if drawn:
            ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel(f"torque bound {form} <= value [N m] (tighter to the right)")
    axes[0, 0].set_xlim(max(values) + 0.04 * span, min(values) - 0.04 * span)  # loose to tight
    fig.suptitle(f"{study['base_case']}: laws under an actuator limit "
                 f"({'norm' if form == '|M|' else 'box'} bound)")
    return fig


def pareto_figure(board):
    """Gap against compute cost per law: the leaderboard's trade-off at a glance.

    Parameters
    ----------
    board : dict
        ``leaderboard.json`` (``ranking`` and ``costs``).

    Returns
    -------
    matplotlib.figure.Figure
        One point per law with a cost and a completed case: x the CPU time of one update plus
        one command (s, log scale), y the median gap over the completed cases (%, linear
        within +-1 % and logarithmic beyond), in a legend with each law's completed cases; the laws that completed no case or have no
        cost are named below the axes.
    """
    fig, axes = new_figure(size=(8.5, 4.6))
    ax = axes[0, 0]
    costs = board.get("costs") or {}
    left_out = []
    for k, g in enumerate(board["ranking"]):
        cpu = (costs.get(g["law"]) or {}).get("cpu_per_update_s")
        median = g["gap"]["median"]
        if cpu is None or median is None:
            left_out.append(f"{g['law']} ({g['completed']}/{g['cases']} completed"
                            + (", no cost" if cpu is None else "") + ")")
            continue
        # a legend, not labels beside the points: laws of similar cost would overlap
        ax.scatter([cpu], [100.0 * median], s=70, color=f"C{k % 10}", zorder=3,
                   marker="osD^vP*X<>"[k % 10], alpha=0.85,
                   label=f"{g['law']} ({g['completed']}/{g['cases']} completed)")
    ax.set_xscale("log")
    xs = [c for c in (((costs.get(g["law"]) or {}).get("cpu_per_update_s"))
                      for g in board["ranking"]) if c]
    if xs:  # at least a decade on either side, so that the labels fit and ticks are decades
        ax.set_xlim(min(xs) / 10.0, max(xs) * 10.0)
    from matplotlib.ticker import LogLocator, NullFormatter

    ax.xaxis.set_major_locator(LogLocator(base=10.0))
    ax.xaxis.set_minor_formatter(NullFormatter())
    # gaps span from 0 (the planners) to thousands of percent: linear within +-1 %, then log
    ax.set_yscale("symlog", linthresh=1.0)
    ax.axhline(0.0, color="0.5", lw=0.8, zorder=1)
    ax.margins(y=0.2)
    if ax.collections:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
    ax.set_xlabel("CPU time of one update and one command [s]")
    ax.set_ylabel("median gap over completed cases [%]")
    ax.set_title("Leaderboard: gap against compute cost")
    ax.grid(True, which="both", alpha=0.3)
    if left_out:
        fig.text(0.01, 0.01, "not shown: " + "; ".join(left_out), fontsize=7, ha="left",
                 va="bottom", wrap=True)
    return fig


def write_torque_limit_figure(study, path, dpi=110):
    """Render :func:`torque_limit_figure` to a PNG at ``path`` (atomically); returns the path.

    Parameters
    ----------
    study : dict
        As :func:`torque_limit_figure`.
    path : str or Path
        Output file.
    dpi : int
        Resolution.

    Returns
    -------
    Path
    """
    import io

    from ...io import atomic_write_bytes, png_metadata

    buf = io.BytesIO()
    torque_limit_figure(study).savefig(buf, format="png", dpi=dpi,
                                       metadata=png_metadata(study))
    return atomic_write_bytes(Path(path), buf.getvalue())
