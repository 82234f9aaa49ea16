"""What the figures share: the laws' line styles, a figure on an Agg canvas, the trajectories
of an outcome with their torque-free coast after T, Jr(t), and writing a PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from solvers.core.attitude import eigen_angle
from solvers.core.dynamics import angular_acceleration, propagate_torque_free

__all__ = ["STYLE", "new_figure", "trajectories", "coast", "error_with_coast", "jr_curve",
           "save_png"]

#: Line style per law (and the optimum); a law without one gets a default on first use.
STYLE = {
    "lagrange": dict(color="C0", lw=1.4, label="lagrange (Eq 56-59)"),
    "osculating": dict(color="C1", lw=1.2, ls="--", label="osculating (Eq 1)"),
    "optimum": dict(color="k", lw=1.0, ls=":", label="optimum (IPOPT)"),
}


class _Styles(dict):
    """A law without a style of its own (a plug-in, osculating-fd) gets a default one."""

    def __missing__(self, name):
        style = dict(color=f"C{2 + len(self)}", lw=1.2, ls="-.", label=str(name))
        self[name] = style
        return style


STYLE = _Styles(STYLE)


def new_figure(nrows=1, ncols=1, size=(6.4, 4.0), **kw):
    """A figure on its own Agg canvas (no pyplot) and its grid of axes (always 2-d).

    Parameters
    ----------
    nrows, ncols : int
    size : tuple of float
        Width and height, inches.
    **kw
        Passed to :meth:`matplotlib.figure.Figure.subplots` (``sharex``, ...).

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : numpy.ndarray of Axes
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def trajectories(outcome):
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


def coast(case, q, w, n=41):
    """Torque-free coast from (q, w) at T over one sample period: times and attitudes."""
    dt = case.sample_period
    taus = np.linspace(0.0, dt, n)
    qs = [np.asarray(q, float)]
    qc, wc = np.asarray(q, float), np.asarray(w, float)
    for a, b in zip(taus[:-1], taus[1:]):
        qc, wc = propagate_torque_free(qc, wc, case.inertia, case.momentum_bias, b - a)
        qs.append(qc)
    return case.duration + taus, np.array(qs)


def error_with_coast(outcome):
    """``{name: (t, err_deg)}`` eigen-angle to the target over [0, T + dt].

    Up to T the target is qT; after T it is the target's own torque-free coast from (qT, wT),
    which reaches qT_next at T + dt (``docs/interpretation.md``), so the value at T + dt is the error the
    paper quotes for Fig 5."""
    case = outcome["case"]
    t_target, q_target = coast(case, case.qT, case.wT)
    out = {}
    for name, (t, q, w, _) in trajectories(outcome).items():
        tc, qc = coast(case, q[-1], w[-1])
        err_slew = eigen_angle(q, case.qT)
        err_coast = eigen_angle(qc[1:], q_target[1:])
        out[name] = (np.concatenate([t, tc[1:]]), np.degrees(np.concatenate([err_slew, err_coast])))
    return out


def jr_curve(case, t, w, M):
    """Jr(t) = integral of |dw/dt| from 0 to t (Eq 64, rad/s) along a trajectory, trapezoidal.

    Parameters
    ----------
    case : Case
    t : numpy.ndarray
        Times, s.
    w : numpy.ndarray
        Body rates (n, 3), rad/s.
    M : numpy.ndarray
        Torques (n, 3), N m.

    Returns
    -------
    numpy.ndarray
        Jr at each time, rad/s (0 at the first).
    """
    wd = angular_acceleration(case.inertia, case.inertia_inv, case.momentum_bias, w, M)
    n = np.linalg.norm(wd, axis=1)
    return np.concatenate([[0.0], np.cumsum(0.5 * (n[1:] + n[:-1]) * np.diff(t))])


def save_png(fig, path, dpi=110):
    """Write a figure as PNG at ``path`` (rendered in memory, written atomically).

    The PNG records the commit and library versions (:func:`benchmark.io.png_metadata`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or Path
    dpi : int

    Returns
    -------
    Path
    """
    import io

    from ...io import atomic_write_bytes, png_metadata

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata=png_metadata())
    return atomic_write_bytes(Path(path), buf.getvalue())
