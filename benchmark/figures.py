"""The paper's figures (Figs 3-13) from slewbench runs, with matplotlib's object API.

Every figure is a :class:`matplotlib.figure.Figure` drawn on an Agg canvas: no pyplot, no
``matplotlib.use``, no global state. :func:`make_figures` writes each one as PNG (and PDF when
asked) and returns the paths.

Inputs are the outcomes of :func:`benchmark.run.run_case` keyed by case name (``paper-1``,
``paper-2``, ``paper-3``): each holds the simulation results of the laws (histories on the
sample grid), the optimum (dense collocation trajectory) and the case.

Conventions: attitudes compared by eigen-angle (deg), rates in deg/s, accelerations in deg/s^2,
time in s from the start of the slew (the paper's plots start at 10 s; ours at 0). After T
every trajectory coasts torque-free (NOTES section 4); the near-T figures show that coast up to
T + dt. Body axes are drawn in inertial components, ``R(q) e_z`` (q inertial to body).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from solvers.core.attitude import eigen_angle, rotation_matrix
from solvers.core.dynamics import angular_acceleration, propagate_torque_free
from solvers.core.sensitivity import scaled_sensitivities

__all__ = ["make_figures", "FIGURES"]

_STYLE = {
    "lagrange": dict(color="C0", lw=1.4, label="lagrange (Eq 56-59)"),
    "osculating": dict(color="C1", lw=1.2, ls="--", label="osculating (Eq 1)"),
    "optimum": dict(color="k", lw=1.0, ls=":", label="optimum (IPOPT)"),
}
_CASE_LS = {"paper-1": "-", "paper-2": "-", "paper-3": "--"}


class _Styles(dict):
    """A law without a style of its own (a plug-in, osculating-fd) gets a default one."""

    def __missing__(self, name):
        style = dict(color=f"C{2 + len(self)}", lw=1.2, ls="-.", label=str(name))
        self[name] = style
        return style


_STYLE = _Styles(_STYLE)


def _figure(nrows=1, ncols=1, size=(6.4, 4.0), **kw):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _trajectories(outcome):
    """``{name: (t, q, w, M)}`` of the laws that ran and of the optimum."""
    out = {}
    for name, sim in outcome["laws"].items():
        if sim.status == "ok":
            h = sim.history
            out[name] = (h["t"], h["q"], h["w"], h["M"])
    opt = outcome.get("optimum")
    if opt is not None and getattr(opt, "trajectory", None):
        tr = opt.trajectory
        out["optimum"] = tuple(np.asarray(tr[k], float) for k in ("t", "q", "w", "M"))
    return out


def _coast(case, q, w, n=41):
    """Torque-free coast from (q, w) at T over one sample period: times and attitudes."""
    dt = case.sample_period
    taus = np.linspace(0.0, dt, n)
    qs = [np.asarray(q, float)]
    qc, wc = np.asarray(q, float), np.asarray(w, float)
    for a, b in zip(taus[:-1], taus[1:]):
        qc, wc = propagate_torque_free(qc, wc, case.inertia, case.momentum_bias, b - a)
        qs.append(qc)
    return case.duration + taus, np.array(qs)


def _error_with_coast(outcome):
    """``{name: (t, err_deg)}`` eigen-angle to the target over [0, T + dt].

    Up to T the target is qT; after T it is the target's own torque-free coast from (qT, wT),
    which reaches qT_next at T + dt (NOTES section 4), so the value at T + dt is the error the
    paper quotes for Fig 5."""
    case = outcome["case"]
    t_target, q_target = _coast(case, case.qT, case.wT)
    out = {}
    for name, (t, q, w, _) in _trajectories(outcome).items():
        tc, qc = _coast(case, q[-1], w[-1])
        err_slew = eigen_angle(q, case.qT)
        err_coast = eigen_angle(qc[1:], q_target[1:])
        out[name] = (np.concatenate([t, tc[1:]]), np.degrees(np.concatenate([err_slew, err_coast])))
    return out


def fig03(outcomes):
    lam = np.linspace(0.0, 1.0, 401)
    s = scaled_sensitivities(lam)
    fig, ax = _figure()
    ax = ax[0, 0]
    ax.plot(lam, s["S_r_kk"], label=r"$S_{r,k|k}$ (initial slope, Eq 60)")
    ax.plot(lam, s["S_p_kN"], label=r"$S_{p,k|N}$ (displacement, Eq 61)")
    ax.plot(lam, s["S_r_kN"], label=r"$S_{r,k|N}$ (final slope, Eq 62)")
    ax.axhline(1.0, color="0.5", lw=0.8, ls=":", label="constant-acceleration trajectory")
    ax.axhline(4.0, color="r", lw=0.8, ls="--", label="4x constant acceleration (paper)")
    ax.set_xlabel(r"$\lambda = \Delta t / T_k$ (sample period / remaining time) [-]")
    ax.set_ylabel("scaled sensitivity of $\\ddot{\\varphi}$ [-]")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 4.4)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Fig 3: scaled sensitivity of the rotation-vector acceleration")
    return fig


def _error_figure(outcomes, names, near_end, title):
    fig, axes = _figure(1, len(names), size=(6.4 if len(names) == 1 else 10.0, 4.0))
    for ax, cname in zip(axes[0], names):
        outcome = outcomes[cname]
        case = outcome["case"]
        T, dt = case.duration, case.sample_period
        for name, (t, err) in _error_with_coast(outcome).items():
            if near_end:
                m = t >= T - 5 * dt
                ax.semilogy(t[m], np.maximum(err[m], 1e-12), **_STYLE[name])
            else:
                ax.plot(t, err, **_STYLE[name])
        if near_end:
            limit = 1e-4 * np.degrees(case.slew_angle)
            ax.axhline(limit, color="r", lw=0.8, ls="--", label="0.01% of slew angle")
            ax.axvline(T, color="0.5", lw=0.6)
            ax.axvline(T + dt, color="0.5", lw=0.6, ls=":")
            ax.set_xlim(T - 5 * dt, T + dt)
            ax.set_ylabel("error eigen-angle to target [deg] (log)")
        else:
            ax.set_xlim(0, T + dt)
            ax.set_ylabel("error eigen-angle to target [deg]")
        ax.set_xlabel("time since slew start [s]")
        ax.set_title(cname, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=11)
    return fig


def fig04(outcomes):
    return _error_figure(outcomes, ["paper-1"], False,
                         "Fig 4: error eigen-angle relative to target attitude")


def fig05(outcomes):
    return _error_figure(outcomes, ["paper-1"], True,
                         "Fig 5: error near the end of the slew (coast after T)")


def fig07(outcomes):
    return _error_figure(outcomes, ["paper-2", "paper-3"], False,
                         "Fig 7: error eigen-angle relative to target attitude (agile)")


def fig08(outcomes):
    return _error_figure(outcomes, ["paper-2", "paper-3"], True,
                         "Fig 8: error near the end of the agile slews (coast after T)")


def _jr(case, t, w, M):
    wd = angular_acceleration(case.inertia, case.inertia_inv, case.momentum_bias, w, M)
    n = np.linalg.norm(wd, axis=1)
    return np.concatenate([[0.0], np.cumsum(0.5 * (n[1:] + n[:-1]) * np.diff(t))])


def fig06(outcomes):
    names = [n for n in ("paper-1", "paper-2", "paper-3") if n in outcomes]
    fig, axes = _figure(1, len(names), size=(4.0 * len(names), 3.8))
    for ax, cname in zip(axes[0], names):
        case = outcomes[cname]["case"]
        for name, (t, q, w, M) in _trajectories(outcomes[cname]).items():
            ax.plot(t, np.degrees(_jr(case, t, w, M)), **_STYLE[name])
        ax.set_xlabel("time since slew start [s]")
        ax.set_ylabel(r"$J_r(t)=\int_0^t|\dot\omega|d\tau$ [deg/s]")
        ax.set_title(cname, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Fig 6: kinematic performance measure Jr(t) (Eq 64)", fontsize=11)
    return fig


def _desired_error(outcomes, cname, key, small, title, unit):
    outcome = outcomes[cname]
    sim = outcome["laws"].get("lagrange")
    fig, axes = _figure(size=(7.0, 4.0))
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
    if small:
        # zoom past the start-up transient (the first 3 sample periods)
        late = err[t >= 3 * outcome["case"].sample_period]
        finite = np.abs(late[np.isfinite(late)])
        lim = 1.15 * float(np.max(finite)) if finite.size and np.max(finite) > 0 else 1.0
        ax.set_ylim(-lim, lim)
    ax.set_xlim(0, outcome["case"].duration)
    ax.set_xlabel("time since slew start [s]")
    ax.set_ylabel(unit)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=3)
    ax.set_title(f"{title} ({cname}, lagrange law{', small scale' if small else ''})",
                 fontsize=10)
    return fig


_AGILE = "paper-3"


def fig09(outcomes):
    return _desired_error(outcomes, _AGILE, "w", False, "Fig 9: desired - actual rate",
                          r"$\hat\omega-\omega$ [deg/s]")


def fig10(outcomes):
    return _desired_error(outcomes, _AGILE, "w", True, "Fig 10: desired - actual rate",
                          r"$\hat\omega-\omega$ [deg/s]")


def fig11(outcomes):
    return _desired_error(outcomes, _AGILE, "w_dot", False, "Fig 11: desired - actual accel.",
                          r"$\dot{\hat\omega}-\dot\omega$ [deg/s$^2$]")


def fig12(outcomes):
    return _desired_error(outcomes, _AGILE, "w_dot", True, "Fig 12: desired - actual accel.",
                          r"$\dot{\hat\omega}-\dot\omega$ [deg/s$^2$]")


def fig13(outcomes):
    outcome = outcomes[_AGILE]
    fig, axes = _figure(1, 2, size=(10.0, 4.8), subplot_kw={"projection": "3d"})
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
    for ax, view in zip(axes[0], ((25, -60), (25, 120))):
        ax.plot_wireframe(np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v),
                          color="0.85", lw=0.4)
        for name, (t, q, w, M) in _trajectories(outcome).items():
            z = rotation_matrix(q)[:, :, 2]
            ax.plot(z[:, 0], z[:, 1], z[:, 2], **_STYLE[name])
            ax.scatter(*z[0], color=_STYLE[name]["color"], marker="o", s=12)
            ax.scatter(*z[-1], color=_STYLE[name]["color"], marker="s", s=12)
        ax.set_xlabel("X inertial [-]")
        ax.set_ylabel("Y inertial [-]")
        ax.set_zlabel("Z inertial [-]")
        ax.set_box_aspect((1, 1, 1))
        for setter in (ax.set_xticks, ax.set_yticks, ax.set_zticks):
            setter([-1.0, -0.5, 0.0, 0.5, 1.0])
        ax.view_init(*view)
    axes[0, 0].legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Fig 13: body Z axis on the unit sphere ({_AGILE}; o start, s end)",
                 fontsize=11)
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


def make_figures(outcomes, out_dir, dpi=110, pdf=True):
    """Draw every figure into ``out_dir``; returns the list of written paths.

    Each file is rendered in memory and written with :func:`benchmark.io.atomic_write_bytes`
    (temporary file + rename, permissions from the umask). PNG and PDF metadata carry no
    timestamps or versions, so unchanged figures are byte-identical between runs.
    """
    import io

    from .io import atomic_write_bytes

    out_dir = Path(out_dir)
    paths = []
    for name, func in FIGURES.items():
        fig = func(outcomes)
        for ext in (("png", "pdf") if pdf else ("png",)):
            meta = {"Software": None} if ext == "png" else {"Creator": None, "Producer": None,
                                                             "CreationDate": None}
            buf = io.BytesIO()
            fig.savefig(buf, format=ext, dpi=dpi, metadata=meta)
            paths.append(atomic_write_bytes(out_dir / f"{name}.{ext}", buf.getvalue()))
    return paths
