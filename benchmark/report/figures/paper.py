"""The paper's figures (Figs 3-14) from slewbench runs, and :func:`make_figures`, which writes
them (their captions: :mod:`~benchmark.report.figures.captions`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from solvers.core.attitude import rotation_matrix
from solvers.core.sensitivity import scaled_sensitivities

from ...studies.paper import PAPER_START, QUANTITIES, direction_rate
from .captions import CAPTIONS
from .common import STYLE, error_with_coast, jr_curve, new_figure, trajectories

__all__ = ["make_figures", "FIGURES", "STUDY_FIGURES"]


def fig03(outcomes):
    """Eqs 60-62 against lambda on a log axis (the slew spends most of its time at small
    lambda), with the slew time of measurement k (T = 180 s, dt = 1 s) on the top axis."""
    T, dt = 180.0, 1.0
    lam = np.geomspace(dt / T, 1.0, 600)
    s = scaled_sensitivities(lam)
    fig, ax = new_figure(size=(6.8, 4.9))
    ax = ax[0, 0]
    ax.semilogx(lam, s["S_r_kk"], label=r"$S_{r,k|k}$ (initial slope, Eq 60)")
    ax.semilogx(lam, s["S_p_kN"], label=r"$S_{p,k|N}$ (displacement, Eq 61)")
    ax.semilogx(lam, s["S_r_kN"], label=r"$S_{r,k|N}$ (final slope, Eq 62)")
    ax.axhline(1.0, color="0.5", lw=0.8, ls=":", label="constant-acceleration trajectory")
    ax.axhline(4.0, color="r", lw=0.8, ls="--", label="4x constant acceleration (paper)")
    ax.set_xlabel(r"$\lambda = \Delta t / T_k$ (sample period / remaining time) [-], log scale")
    ax.set_ylabel("scaled sensitivity of $\\ddot{\\varphi}$ [-]")
    ax.set_xlim(dt / T, 1)
    ax.set_ylim(0, 4.4)
    ax.grid(alpha=0.3, which="both")
    # below the axes: inside, every corner hides a curve (the small-lambda end most of all)
    fig.legend(*ax.get_legend_handles_labels(), fontsize=8, ncol=2, loc="outside lower center")
    top = ax.twiny()
    top.set_xscale("log")
    top.set_xlim(ax.get_xlim())
    times = [0, 90, 150, 170, 175, 178, 179]
    top.set_xticks([dt / (T - tk) for tk in times])
    top.set_xticklabels([f"{tk:g}" for tk in times], fontsize=8)
    top.minorticks_off()
    top.set_xlabel(f"slew time of measurement k [s] (T = {T:g} s, dt = {dt:g} s)", fontsize=9)
    ax.set_title("Fig 3: scaled sensitivity of the rotation-vector acceleration", fontsize=10)
    return fig


def _error_figure(outcomes, names, title):
    names = [n for n in names if n in outcomes]  # a reproduction of some of the cases
    if not names:
        return None
    fig, axes = new_figure(1, len(names), size=(6.4 if len(names) == 1 else 10.0, 4.0))
    for ax, cname in zip(axes[0], names):
        outcome = outcomes[cname]
        case = outcome["case"]
        T = case.duration
        for name, (t, err) in error_with_coast(outcome).items():
            ax.plot(t, err, **STYLE[name])
        folds = _mark_folds(ax, error_with_coast(outcome).get("lagrange"))
        ax.set_xlim(0, T + case.sample_period)
        # headroom above 180 deg for the fold labels, clear of every curve
        ax.set_ylim(0, 200 if folds else None)
        ax.set_ylabel("error eigen-angle to target [deg]")
        ax.set_xlabel("slew time [s]")
        ax.set_title(cname, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=11)
    return fig


def _mark_folds(ax, err):
    """Mark where the eigen-angle folds at 180 deg (the remaining rotation passes half a turn:
    the angle to the target is at most 180 deg, so the curve turns back there)."""
    if err is None:
        return []
    t, y = err
    i = [j for j in range(1, len(y) - 1) if y[j] > 175 and y[j] >= y[j - 1] and y[j] >= y[j + 1]]
    for n, j in enumerate(i):
        ax.axvline(t[j], color="m", lw=0.7, ls="-.",
                   label="180 deg fold (lagrange)" if n == 0 else None)
        # in the band above 180 deg (the axes reach 200 deg): no curve can be there
        ax.text(t[j], 190, f" fold {t[j]:.0f} s ", fontsize=7, color="m", va="center",
                ha="right" if t[j] > 0.5 * t[-1] else "left")
    return i


def _near_end_figure(outcomes, names, title):
    """Error near T. Top: a linear zoom on the threshold claim, [T - 0.3 dt, T + dt] and 0 to
    3x the 0.01% threshold, every law and case. Bottom: the torque-free coast after T alone, on
    log-log axes of time since T, drawn from its own dense samples (no cliff from the output
    grid at T, no empty decades below the data)."""
    names = [n for n in names if n in outcomes]
    if not names:
        return None
    fig, axes = new_figure(2, 1, size=(7.0, 6.6))
    lin, log = axes[0, 0], axes[1, 0]
    alt = {"lagrange": "C3", "osculating": "C2", "optimum": "0.45"}
    T = dt = None
    for cname in names:
        outcome = outcomes[cname]
        case = outcome["case"]
        T, dt = case.duration, case.sample_period
        for name, (t, err) in error_with_coast(outcome).items():
            style = dict(STYLE[name])
            if len(names) > 1:
                style["label"] = f"{cname}: {style['label']}"
                if cname == names[1]:
                    style["color"] = alt[name]
            m = t >= T - 0.3 * dt
            lin.plot(t[m], err[m], **style)
            after = (t > T) & (err > 0)
            if name == "lagrange" and np.any(after):
                # the value at T + dt in the legend and as a dot on the curve's end, not as
                # text beside the curve (it would cross the curves)
                style["label"] = f"{style['label']}: {err[after][-1]:.3g} deg at T + dt"
                log.loglog(t[after] - T, err[after], **style)
                log.plot([t[after][-1] - T], [err[after][-1]], "o", ms=4,
                         color=style["color"])
    limit = 1e-4 * np.degrees(outcomes[names[0]]["case"].slew_angle)
    for ax in (lin, log):
        ax.axhline(limit, color="r", lw=0.8, ls="--", label="0.01% of slew angle")
        ax.grid(alpha=0.3, which="both")
    # T + dt inside the frame (a margin of 0.06 dt), so that its line can be seen
    lin.axvline(T, color="0.3", lw=0.8)
    lin.axvline(T + dt, color="0.3", lw=1.0, ls=":")
    lin.set_xlim(T - 0.3 * dt, T + 1.06 * dt)
    lin.set_ylim(0, 3 * limit if len(names) == 1 else 40 * limit)
    lin.set_xlabel("slew time [s] (T solid, T + dt dotted)")
    lin.set_ylabel("error to target [deg] (linear zoom)")
    # between the T and T + dt lines, above the coast: off the curves and the lines
    lin.legend(fontsize=7, ncol=2 if len(names) > 1 else 1, loc="upper left",
               bbox_to_anchor=(0.25, 1.0))
    log.axvline(dt, color="0.3", lw=1.0, ls=":")
    log.set_xlim(dt / 40, 1.25 * dt)
    log.set_xlabel("time since T [s] (torque-free coast; dt dotted), log")
    log.set_ylabel("lagrange error to the coasting target [deg], log", fontsize=8)
    log.legend(fontsize=7, loc="lower right")
    fig.suptitle(title, fontsize=11)
    return fig


def fig04(outcomes):
    return _error_figure(outcomes, ["paper-1"],
                         "Fig 4: error eigen-angle relative to target attitude (paper-1)")


def fig05(outcomes):
    return _near_end_figure(outcomes, ["paper-1"],
                            "Fig 5: error near the end of the slew, paper-1 (coast after T)")


def fig07(outcomes):
    return _error_figure(outcomes, ["paper-2", "paper-3"],
                         "Fig 7: error eigen-angle relative to target attitude (agile)")


def fig08(outcomes):
    return _near_end_figure(outcomes, ["paper-2", "paper-3"],
                            "Fig 8: error near the end of the agile slews, cases 2 and 3")


def fig06(outcomes):
    """Jr(t) of Eq 64 per case in deg/s (the unit of the claim on Fig 6; the table gives Jr in
    rad/s), with the chord of the lagrange curve of case 1, the straight line the claim
    ("slightly curved but close to linear") measures against."""
    names = [n for n in ("paper-1", "paper-2", "paper-3") if n in outcomes]
    if not names:
        return None
    fig, axes = new_figure(1, len(names), size=(4.0 * len(names), 3.8))
    for ax, cname in zip(axes[0], names):
        case = outcomes[cname]["case"]
        for name, (t, q, w, M) in trajectories(outcomes[cname]).items():
            jr = np.degrees(jr_curve(case, t, w, M))
            ax.plot(t, jr, **STYLE[name])
            if cname == "paper-1" and name == "lagrange":
                ax.plot([t[0], t[-1]], [jr[0], jr[-1]], color="0.55", lw=0.8, ls="--",
                        label="chord of lagrange (claim: close to linear)")
        ax.set_xlabel("slew time [s]")
        ax.set_ylabel(r"$J_r(t)=\int_0^t|\dot\omega|d\tau$ [deg/s]")
        ax.set_title(cname, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Fig 6: kinematic performance measure Jr(t) (Eq 64), deg/s", fontsize=11)
    return fig


def _paper_clock_axis(ax):
    top = ax.secondary_xaxis("top", functions=(lambda t: t + PAPER_START,
                                               lambda t: t - PAPER_START))
    top.set_xlabel("paper clock [s] (slew starts at 10 s)", fontsize=8)
    top.tick_params(labelsize=8)


def _desired_error(outcomes, cname, key, small, title, unit):
    if cname not in outcomes:
        return None
    outcome = outcomes[cname]
    sim = outcome["laws"].get("lagrange")
    fig, axes = new_figure(size=(7.0, 4.2))
    ax = axes[0, 0]
    if sim is None or sim.status != "ok":
        ax.text(0.5, 0.5, "lagrange did not run", ha="center", transform=ax.transAxes)
        return fig
    h = sim.history
    t = h["t"]
    actual = h["w"] if key == "w" else h["w_dot"]
    err = np.degrees(h["w_des" if key == "w" else "w_dot_des"] - actual)
    for i, axis in enumerate("xyz"):
        ax.plot(t, err[:, i], lw=0.8, label=f"{axis} (body)")
    dt = outcome["case"].sample_period
    if small:
        # zoom past the start-up transient (the first 3 sample periods)
        late = err[t >= 3 * dt]
        finite = np.abs(late[np.isfinite(late)])
        lim = 1.15 * float(np.max(finite)) if finite.size and np.max(finite) > 0 else 1.0
        ax.set_ylim(-lim, lim)
    else:
        # the start-up transient is over in a few sample periods: show it in an inset
        inset = ax.inset_axes([0.56, 0.1, 0.41, 0.36])
        m = t <= 5 * dt
        for i in range(3):
            inset.plot(t[m], err[m, i], lw=0.8)
        inset.set_xlim(0, 5 * dt)
        inset.set_title("first 5 s", fontsize=7)
        inset.tick_params(labelsize=6)
        inset.grid(alpha=0.3)
    ax.set_xlim(0, outcome["case"].duration)
    ax.set_xlabel("slew time [s]")
    _paper_clock_axis(ax)
    ax.set_ylabel(unit)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=3, loc="lower left" if not small else "lower right")
    ax.set_title(f"{title} ({cname}, lagrange law{', small scale' if small else ''})",
                 fontsize=10)
    return fig


_AGILE = "paper-3"


def fig09(outcomes):
    return _desired_error(outcomes, _AGILE, "w", False, "Fig 9: desired - actual rate",
                          r"$\hat\omega-\omega$ [deg/s]")


def fig10(outcomes):
    """Small-scale rate error of cases 3 and 2 with the paper's explanation overlaid: how fast
    the body-frame direction of the rate turns, |d/dt (w/|w|)|; 120 s on the paper's clock
    marked."""
    names = [n for n in (_AGILE, "paper-2") if n in outcomes]
    if not names:
        return None
    fig, axes = new_figure(len(names), 1, size=(7.4, 3.4 * len(names)))
    first = None  # (t, error) of the first panel, to say how far the second differs from it
    for ax, cname in zip(axes[:, 0], names):
        outcome = outcomes[cname]
        sim = outcome["laws"].get("lagrange")
        if sim is None or sim.status != "ok":
            continue
        h = sim.history
        t = h["t"]
        dt = outcome["case"].sample_period
        err = np.degrees(h["w_des"] - h["w"])
        for i, axis in enumerate("xyz"):
            ax.plot(t, err[:, i], lw=0.8, label=fr"$\hat\omega-\omega$ {axis} (body)")
        late = np.abs(err[t >= 3 * dt])
        lim = 1.15 * float(np.nanmax(late))
        ax.set_ylim(-lim, lim)
        ax.set_xlim(0, outcome["case"].duration)
        ax.axvline(120 - PAPER_START, color="r", lw=0.8, ls="--",
                   label="120 s on the paper clock")
        ax.set_ylabel(r"rate error $\hat\omega-\omega$ [deg/s]" "\n(start-up spike clipped)",
                      fontsize=8)
        ax.grid(alpha=0.3)
        turn = ax.twinx()
        turn.plot(t, np.degrees(direction_rate(t, h["w"])), color="0.35", lw=1.0, ls=":",
                  label=r"$|d/dt\,(\omega/|\omega|)|$ body frame")
        turn.set_ylabel("rate-direction turn [deg/s]", fontsize=8)
        turn.set_ylim(0, None)
        if first is None:  # one legend for both panels, below them: off every curve
            hs, ls_ = ax.get_legend_handles_labels()
            h2, l2 = turn.get_legend_handles_labels()
            fig.legend(hs + h2, ls_ + l2, fontsize=7, ncol=3, loc="outside lower center")
        title = cname
        if first is None:
            first = (t, err)
        else:
            # The two agile cases share their boundary data and differ only in the body; the
            # curves look alike, so the panel says by how much they differ.
            other = np.column_stack([np.interp(t, first[0], first[1][:, i]) for i in range(3)])
            after_start = t >= 3 * dt  # the clipped start-up spike would dominate the maximum
            diff = np.nanmax(np.abs(err - other)[after_start])
            title += f" (differs from {names[0]} by at most {diff:.2g} deg/s after 3 dt)"
        ax.set_title(title, fontsize=9)
        _paper_clock_axis(ax)
    axes[-1, 0].set_xlabel("slew time [s]")
    fig.suptitle("Fig 10: desired - actual rate, small scale, with the rate-direction turn rate",
                 fontsize=10)
    return fig


def fig11(outcomes):
    return _desired_error(outcomes, _AGILE, "w_dot", False, "Fig 11: desired - actual accel.",
                          r"$\dot{\hat\omega}-\dot\omega$ [deg/s$^2$]")


def fig12(outcomes):
    return _desired_error(outcomes, _AGILE, "w_dot", True, "Fig 12: desired - actual accel.",
                          r"$\dot{\hat\omega}-\dot\omega$ [deg/s$^2$]")


def fig13(outcomes):
    """Body Z axis on the unit sphere from two opposite viewpoints; the part of each path on
    the hemisphere facing away from the viewer is drawn faint and dashed."""
    if _AGILE not in outcomes:
        return None
    outcome = outcomes[_AGILE]
    fig, axes = new_figure(1, 2, size=(10.5, 5.2), subplot_kw={"projection": "3d"})
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
    views = (((25, -60), "view from azimuth -60 deg, elevation 25 deg"),
             ((25, 120), "opposite side: azimuth 120 deg, elevation 25 deg"))
    for ax, ((elev, azim), label) in zip(axes[0], views):
        ax.plot_wireframe(np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v),
                          color="0.88", lw=0.4)
        e, a = np.radians(elev), np.radians(azim)
        toward = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        for name, (t, q, w, M) in trajectories(outcome).items():
            z = rotation_matrix(q)[:, :, 2]
            front = z @ toward >= 0
            st = dict(STYLE[name])
            label_ = st.pop("label")
            zf, zb = z.copy(), z.copy()
            zf[~front] = np.nan
            zb[front] = np.nan
            ax.plot(zf[:, 0], zf[:, 1], zf[:, 2], **st, label=f"{label_} (front)")
            st.update(alpha=0.35, ls=(0, (2, 2)))
            ax.plot(zb[:, 0], zb[:, 1], zb[:, 2], **st)
        z0 = rotation_matrix(outcome["case"].q0)[:, 2]
        zT = rotation_matrix(outcome["case"].qT)[:, 2]
        ax.scatter(*z0, color="g", marker="o", s=60, depthshade=False, label="start (q0)")
        ax.scatter(*zT, color="r", marker="X", s=70, depthshade=False, label="end (qT)")
        ax.set_xlabel("X inertial [-]")
        ax.set_ylabel("Y inertial [-]")
        ax.set_zlabel("Z inertial [-]")
        ax.set_box_aspect((1, 1, 1))
        for setter in (ax.set_xticks, ax.set_yticks, ax.set_zticks):
            setter([-1.0, 0.0, 1.0])
        ax.view_init(elev, azim)
        ax.set_title(label, fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Fig 13: body Z axis on the unit sphere ({_AGILE}); faint dashed = far "
                 "hemisphere", fontsize=11)
    return fig


def fig10b(outcomes, studies):
    """|w^ - w| of case 3 under the readings of the paper's examples, paper clock, with the
    rate-direction turn rate and 120 s marked."""
    study = (studies or {}).get("rate")
    if study is None:
        return None
    labels = [k for k in study["histories"] if not k.startswith(("rounding", "inertia"))]
    fig, axes = new_figure(len(labels), 1, size=(7.4, 2.3 * len(labels)), sharex=True)
    for ax, label in zip(axes[:, 0], labels):
        t, err, turn = study["histories"][label]
        ax.semilogy(t, np.maximum(err, 1e-7), color="C0", lw=0.9, label=r"$|\hat\omega-\omega|$")
        ax.axvline(120, color="r", lw=0.8, ls="--", label="120 s")
        ax.set_ylim(1e-5, 0.3)
        ax.set_ylabel(r"$|\hat\omega-\omega|$ [deg/s]", fontsize=8)
        ax.grid(alpha=0.3, which="both")
        tw = ax.twinx()
        tw.plot(t, turn, color="0.35", lw=0.9, ls=":", label="rate-direction turn")
        tw.set_ylim(0, 1.08 * float(np.nanmax(turn)) if np.any(np.isfinite(turn)) else None)
        tw.set_ylabel("rate-direction\nturn [deg/s]", fontsize=8)
        ax.set_title(label, fontsize=9)
        if ax is axes[0, 0]:  # one legend, below the panels: a legend inside hides a peak
            hs, ls_ = ax.get_legend_handles_labels()
            h2, l2 = tw.get_legend_handles_labels()
            fig.legend(hs + h2, ls_ + l2, fontsize=8, ncol=3, loc="outside lower center")
    axes[-1, 0].set_xlim(0, 190)
    axes[-1, 0].set_xlabel("paper clock [s]")
    fig.suptitle(f"Fig 10b (slewbench; Figs 9-10 check): {study['case']} rate error under each "
                 "reading of the examples", fontsize=10)
    return fig


def fig14(outcomes, studies):
    """Log-log convergence of the Lagrange law to the osculating law (largest differences
    over the slew) with the fitted order per case in the legend."""
    conv = (studies or {}).get("convergence")
    if conv is None:
        return None
    fig, axes = new_figure(2, 2, size=(9.0, 7.0))
    colors = {"paper-1": "C0", "paper-2": "C1", "paper-3": "C2"}
    for ax, (key, label) in zip(axes.ravel(), QUANTITIES.items()):
        for cname, order in conv["orders"].items():
            rows = [r for r in conv["rows"] if r["case"] == cname and key in r]
            dts = np.array([r["dt"] for r in rows])
            vals = np.array([r[key] for r in rows])
            ax.loglog(dts, vals, "o-", color=colors.get(cname), ms=4, lw=1.0,
                      label=f"{cname}: order {order[key]:.2f}" if order[key] else cname)
            if cname == "paper-1":
                ax.loglog(dts, 0.3 * vals[0] * dts / dts[0], color="0.4", lw=1.0, ls="--",
                          label="slope 1 (reference)")
        ax.set_xlabel("sample period dt [s]")
        ax.set_ylabel(f"max difference, {label}")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("Fig 14 (slewbench): Lagrange law vs osculating law as dt -> 0 (largest "
                 "difference over [0, T])",
                 fontsize=10)
    return fig


FIGURES = {
    "fig03_sensitivity": fig03,
    "fig04_error_paper1": fig04,
    "fig05_error_near_T_paper1": fig05,
    "fig06_Jr": fig06,
    "fig07_error_agile": fig07,
    "fig08_error_near_T_agile": fig08,
    "fig09_rate_error": fig09,
    "fig10_rate_error_small": fig10,
    "fig11_accel_error": fig11,
    "fig12_accel_error_small": fig12,
    "fig13_body_z_sphere": fig13,
}


#: figures drawn from the studies of :mod:`benchmark.studies.paper` (``(outcomes, studies)``)
STUDY_FIGURES = {
    "fig10b_rate_error_readings": fig10b,
    "fig14_dt_convergence": fig14,
}


def make_figures(outcomes, out_dir, dpi=110, pdf=True, studies=None):
    """Draw every figure into ``out_dir``; returns the list of written paths.

    Each file is rendered in memory and written with :func:`benchmark.io.atomic_write_bytes`
    (temporary file + rename, permissions from the umask). PNG and PDF metadata carry no
    timestamps, so unchanged figures are byte-identical between runs at one commit; a PNG
    records the commit and library versions (:func:`benchmark.io.png_metadata`).
    """
    import io

    from ...io import atomic_write_bytes, png_metadata

    out_dir = Path(out_dir)
    paths = []
    drawn = [(name, func(outcomes)) for name, func in FIGURES.items()]
    drawn += [(name, func(outcomes, studies)) for name, func in STUDY_FIGURES.items()]
    order = {n: i for i, n in enumerate(CAPTIONS)}
    for name, fig in sorted(drawn, key=lambda item: order.get(item[0], len(order))):
        if fig is None:
            continue
        for ext in (("png", "pdf") if pdf else ("png",)):
            meta = png_metadata() if ext == "png" else {"Creator": None, "Producer": None,
                                                             "CreationDate": None}
            buf = io.BytesIO()
            fig.savefig(buf, format=ext, dpi=dpi, metadata=meta)
            paths.append(atomic_write_bytes(out_dir / f"{name}.{ext}", buf.getvalue()))
    return paths
