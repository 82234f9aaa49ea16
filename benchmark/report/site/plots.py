"""The site's figures, drawn with matplotlib's object API (Agg canvas, no pyplot) as PNG.

* :func:`history_png`: a case's time histories, the quantities and axes of
  :func:`benchmark.report.figures.history_figure` (torque norm, angle to qT on a log axis, rate
  error), every law in the committed figures' style and the optimum overlaid on top.
* :func:`distribution_png`: a law's gap and terminal errors over the cases, one dot per case
  and one row per category, with the completion tolerances marked.
* :func:`pareto_png`: the leaderboard's committed figure (:func:`benchmark.report.figures.pareto_figure`),
  redrawn from the same ``leaderboard.json``.

Each returns ``(png bytes, width, height)`` in pixels, rendered without a timestamp.
"""

from __future__ import annotations

import io
import math

import numpy as np

__all__ = ["history_png", "distribution_png", "pareto_png"]

DPI = 96


def _figure(nrows, ncols, size, **kw):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, squeeze=False, **kw)


def _png(fig, dpi=DPI):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    w, h = fig.get_size_inches() * dpi
    return buf.getvalue(), int(round(w)), int(round(h))


def history_png(title, curves):
    """``curves``: ``{law: {"t", "M", "err_deg", "rate_err_deg_s"}}``, ``optimum`` drawn last."""
    from .deps import law_styles

    styles = law_styles()
    fig, axes = _figure(3, 1, (7.2, 7.6), sharex=True)
    ax_m, ax_e, ax_w = axes[:, 0]
    names = [n for n in curves if n != "optimum"] + (["optimum"] if "optimum" in curves else [])
    for name in names:
        c = curves[name]
        if len(c["t"]) == 0:
            continue
        style = dict(styles[name])
        style["label"] = name
        if name == "optimum":
            style.update(color="k", lw=1.6, ls=":", zorder=5)
        ax_m.plot(c["t"], c["M"], **style)
        ax_e.semilogy(c["t"], np.maximum(c["err_deg"], 1e-12), **style)
        ax_w.plot(c["t"], c["rate_err_deg_s"], **style)
    ax_m.set_ylabel("torque |M| [N m]")
    ax_e.set_ylabel("angle to qT [deg]")
    ax_w.set_ylabel("rate error |w - wT| [deg/s]")
    ax_w.set_xlabel("t [s]")
    ax_m.set_title(f"{title}: time histories")
    ax_m.legend(loc="best", fontsize="small", ncol=2)
    for ax in axes[:, 0]:
        ax.grid(True, alpha=0.3)
    return _png(fig)


def _finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def distribution_png(law, rows, tolerances=(0.1, 0.1)):
    """One dot per case: gap (completed cases filled, others hollow), err_T and rate error.

    ``rows``: dicts with ``category``, ``gap``, ``err_T_deg``, ``rate_err_T_deg_s``,
    ``completed``.
    """
    cats = []
    for r in rows:
        if r["category"] not in cats:
            cats.append(r["category"])
    fig, axes = _figure(1, 3, (10.5, 0.45 * len(cats) + 1.9), sharey=True)
    rng = np.random.default_rng(0)  # a little vertical jitter, seeded: the same image each build
    panels = (("gap", "gap (J_M - J*)/J* [%]", 100.0, "symlog", None),
              ("err_T_deg", "attitude error at T [deg]", 1.0, "log", tolerances[0]),
              ("rate_err_T_deg_s", "rate error at T [deg/s]", 1.0, "log", tolerances[1]))
    for ax, (key, label, scale, kind, tol) in zip(axes[0], panels):
        for done, marker in ((True, "o"), (False, "o")):
            xs, ys = [], []
            for r in rows:
                v = r.get(key)
                if not _finite(v) or bool(r.get("completed")) != done:
                    continue
                x = v * scale
                if kind == "log":
                    x = max(x, 1e-16)
                xs.append(x)
                ys.append(cats.index(r["category"]) + rng.uniform(-0.18, 0.18))
            if xs:
                ax.scatter(xs, ys, s=22, marker=marker, alpha=0.8,
                           facecolors="C0" if done else "none", edgecolors="C0" if done else "C3",
                           label="completed" if done else "not completed")
        if kind == "symlog":
            ax.set_xscale("symlog", linthresh=1.0)
            ax.axvline(0.0, color="0.5", lw=0.8)
        else:
            ax.set_xscale("log")
        if tol is not None:
            ax.axvline(tol, color="C3", lw=0.8, ls="--")
        ax.set_xlabel(label)
        ax.grid(True, which="major", alpha=0.3)
    axes[0, 0].set_yticks(range(len(cats)), cats)
    axes[0, 0].set_ylim(len(cats) - 0.5, -0.5)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if handles:
        axes[0, 2].legend(handles, labels, loc="lower right", fontsize="small")
    fig.suptitle(f"{law}: gap and terminal errors per case (dashed: completion tolerance)")
    return _png(fig)


def pareto_png(board):
    from .deps import pareto_figure

    return _png(pareto_figure(board))
