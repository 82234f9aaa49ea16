"""Attitude-only laws under star-tracker noise: seeded Monte Carlo, one batch per noise level.

    slewbench sensitivity CASE --param noise_arcsec --values 0,1,3,10,30,100 --draws N

compares the laws :data:`NOISE_LAWS` (``lagrange`` and ``osculating-fd`` see only the noisy
attitudes; ``osculating`` gets the noisy attitude and the *true* body rate). For each noise level
(1 sigma per body axis, arcsec) the ``N`` draws (seeds ``seed .. seed + N - 1``) of one law run as
ONE batch through :func:`solvers.simulators.batch.simulate_batch`, each batch member with its
own noise stream. Per (level, law) the table gives the median and the 90th percentile
(``numpy.percentile``, linear interpolation) of

* ``gap``: ``(J_M - J*) / J*`` against the case's own certified optimum (one solve, exact);
* ``gap_matched``: against ``J*_m``, the optimum to the terminal state the law reached, re-solved
  per draw (:func:`exact_matched_J`: the optimum's LGR NLP on its certification mesh, same
  sign, warm-started from the optimum; a few IPOPT iterations, about 0.03 s on paper-1). The
  first-order expansion of the optimum's cost in its terminal state,

      J*_m ~= J* + dJ*/dqT_rot . dphi + dJ*/dwT . dw,

  (``dphi`` the body-frame rotation vector of ``qT^-1 q(T)`` in rad, ``dw = w(T) - wT`` in
  rad/s, the gradient by the envelope theorem,
  :func:`solvers.optimal_control.optimum_sensitivity.optimum_sensitivity`) is computed beside
  it and its worst relative error per row is reported (``J_m_first_order_error_max``): it is
  below 1e-6 for the osculating law but reaches about 1.6e-2 for osculating-fd at 100 arcsec
  on paper-1 (J*_m moves by up to 17%, where the second-order term matters), which is why the
  study re-solves instead of expanding;
* ``err_T_deg`` (terminal attitude error, deg) and ``rate_err_T_deg_s`` (terminal rate error,
  deg/s), as in :class:`solvers.simulators.loop.SimulationResult`.

Diverged draws are not in the percentiles; ``diverged`` counts them. Conventions:
quaternions ``[x, y, z, w]`` inertial to body, rates in body axes.
"""

from __future__ import annotations

import sys

import numpy as np

from solvers.core.attitude import quat_conjugate, quat_multiply, rotvec_from_quat
from solvers.core.gap import cost_floor, relative_gap

from ..errors import InputError
from ..io import (atomic_write_text, provenance, provenance_comments, provenance_footer,
                  write_csv, write_json)

__all__ = ["NOISE_LAWS", "NOISE_METRICS", "summarize", "terminal_deviation", "run_noise_study",
           "exact_matched_J", "write_noise_study", "noise_markdown", "noise_figure",
           "progress_bar"]

NOISE_LAWS = ("lagrange", "osculating-fd", "osculating")
NOISE_METRICS = ("gap", "gap_matched", "err_T_deg", "rate_err_T_deg_s", "J_M")
PERCENTILES = {"median": 50.0, "p90": 90.0}


def summarize(values):
    """``{"median", "p90"}`` of the finite entries of ``values`` (None when there are none)."""
    vals = np.array([v for v in values if v is not None and np.isfinite(v)], float)
    if vals.size == 0:
        return {k: None for k in PERCENTILES}
    return {k: float(np.percentile(vals, p)) for k, p in PERCENTILES.items()}


def terminal_deviation(case, q_T, w_T):
    """``(dphi, dw)``: body-frame rotation vector of ``qT^-1 q(T)`` (rad, shortest way) and
    ``w(T) - wT`` (rad/s, body axes)."""
    dq = quat_multiply(quat_conjugate(np.asarray(case.qT, float)), np.asarray(q_T, float))
    if dq[3] < 0:
        dq = -dq
    return rotvec_from_quat(dq), np.asarray(w_T, float) - np.asarray(case.wT, float)


def _gradient_vectors(sens):
    g = sens["gradient"]
    return (np.array([g[f"qT_rot[{i}]"] for i in range(3)]),
            np.array([g[f"wT[{i}]"] for i in range(3)]))


def exact_matched_J(case, optimum, q_T, w_T):
    """J* re-solved (warm start from ``optimum``, on its certification mesh, same sign) to the
    terminal state ``(q_T, w_T)``: the reference for the first-order ``gap_matched``
    (:func:`solvers.optimal_control.optimum_sensitivity.resolve_J` with ``terminal``)."""
    from solvers.optimal_control.optimum_sensitivity import resolve_J

    return resolve_J(case, optimum, terminal=(q_T, w_T))


def progress_bar(total, desc, progress=None, unit="run"):
    """The progress bar of this study and of :func:`benchmark.studies.sensitivity.run_study`: tqdm on
    stderr, with the rule and settings of the sweep's bar
    (:func:`benchmark.sweep.orchestrate.run_sweep`): ``progress`` True shows it, False hides it,
    None shows it only when stderr is a terminal. tqdm's remaining-time estimate is from the
    smoothed rate of the units done so far."""
    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else bool(progress)
    return tqdm(total=total, unit=unit, desc=desc, disable=not show, dynamic_ncols=True,
                smoothing=0.1, file=sys.stderr)


def run_noise_study(base, values, options, draws, laws=NOISE_LAWS, progress=None):
    """Run the study (module docstring); returns a JSON-ready dict with one row per
    (noise level, law) and the raw per-draw metrics under ``draws_data``.

    ``options`` is a :class:`benchmark.run.RunOptions`: its simulation options (seed = first
    seed) and, unless None, its optimum options and cache directory. ``progress``: a bar over
    levels x laws x draws on stderr (:func:`progress_bar`: None shows it
    when stderr is a terminal), advanced per draw as its matched optimum is solved.
    """
    import dataclasses

    from solvers.laws import get_law
    from solvers.simulators.batch import simulate_batch

    if draws < 1:
        raise InputError("must be >= 1", field="--draws")
    for v in values:
        if not np.isfinite(v) or v < 0:
            raise InputError(f"noise_arcsec = {v!r}: must be finite and >= 0", field="--values")
    for law in laws:
        get_law(law)
    seeds = list(range(options.simulation.seed, options.simulation.seed + draws))
    optimum = sens = None
    J_opt = floor = None
    if options.optimum is not None:
        from solvers.optimal_control.optimum_sensitivity import optimum_sensitivity

        from ..optimum_cache import cached_optimum

        optimum = cached_optimum(base, options.optimum, options.cache_dir)
        if optimum.status == "certified":
            J_opt, floor = optimum.J, cost_floor(base.inertia, base.duration)
            sens = optimum_sensitivity(base, optimum,
                                       [f"qT_rot[{i}]" for i in range(3)]
                                       + [f"wT[{i}]" for i in range(3)])
    g_phi, g_w = _gradient_vectors(sens) if sens is not None else (None, None)
    rows, raw = [], {}
    bar = progress_bar(len(values) * len(laws) * draws, base.name, progress, unit="draw")
    for value in values:
        sim_opts = dataclasses.replace(options.simulation, noise_arcsec=float(value))
        for law in laws:
            bar.set_postfix_str(f"noise_arcsec = {value:g}: {law}", refresh=False)
            bar.refresh()
            results = simulate_batch([base] * draws, law, sim_opts, seeds=seeds)
            per = {k: [] for k in NOISE_METRICS}
            per["J_m"], per["J_m_first_order_error"] = [], []
            matched_failed = 0
            for r in results:
                ok = r.status == "ok"
                per["J_M"].append(r.J_M if ok else None)
                per["err_T_deg"].append(r.err_T_deg if ok else None)
                per["rate_err_T_deg_s"].append(r.rate_err_T_deg_s if ok else None)
                gap = gm = Jm = fo_err = None
                if ok and J_opt is not None:
                    gap = relative_gap(r.J_M, J_opt, floor)[0]
                    dphi, dw = terminal_deviation(base, r.q_T, r.w_T)
                    J_fo = J_opt + float(g_phi @ dphi + g_w @ dw)
                    try:
                        Jm = (exact_matched_J(base, optimum, r.q_T, r.w_T)
                              if options.matched_gap else None)
                    except RuntimeError:
                        matched_failed += 1
                    if Jm is not None:
                        gm = relative_gap(r.J_M, Jm, floor)[0]
                        fo_err = abs(J_fo - Jm) / abs(Jm)
                per["gap"].append(gap)
                per["gap_matched"].append(gm)
                per["J_m"].append(Jm)
                per["J_m_first_order_error"].append(fo_err)
                bar.update(1)
            raw[f"{value:g}/{law}"] = per
            row = {"noise_arcsec": float(value), "law": law, "draws": draws,
                   "diverged": sum(r.status != "ok" for r in results),
                   "matched_failed": matched_failed, "J_opt": J_opt}
            for key in NOISE_METRICS:
                for stat, v in summarize(per[key]).items():
                    row[f"{key}_{stat}"] = v
            errs = [e for e in per["J_m_first_order_error"] if e is not None]
            row["J_m_first_order_error_max"] = max(errs) if errs else None
            rows.append(row)
    bar.close()
    return {**provenance(), "base_case": base.name, "base_case_sha256": base.sha256,
            "param": "noise_arcsec", "values": [float(v) for v in values], "draws": draws,
            "seeds": [seeds[0], seeds[-1]], "laws": list(laws), "J_opt": J_opt,
            "matched_method": "warm-started re-solve per draw on the optimum's mesh",
            "matched_gradient": None if sens is None else dict(sens["gradient"]),
            "J_m_first_order_error_max": max((r["J_m_first_order_error_max"] for r in rows
                                              if r["J_m_first_order_error_max"] is not None),
                                             default=None),
            "options": options.as_dict(), "rows": rows, "draws_data": raw}


_MD_COLS = (("gap", "{:+.3%}"), ("gap_matched", "{:+.3%}"), ("err_T_deg", "{:.3e}"),
            ("rate_err_T_deg_s", "{:.3e}"))


def noise_markdown(study) -> str:
    """The study as a markdown table (median / p90 per metric)."""
    head = ["noise [arcsec]", "law", "diverged"] + [
        f"{k} {s}" for k, _ in _MD_COLS for s in PERCENTILES]
    out = [f"Noise study of {study['base_case']}: {study['draws']} seeded draws per level "
           f"(seeds {study['seeds'][0]}..{study['seeds'][1]}); median and 90th percentile. "
           f"gap_matched: {study['matched_method']} (a first-order expansion of J*_m in the "
           f"terminal state would err by up to "
           + ("-" if study["J_m_first_order_error_max"] is None
              else f"{study['J_m_first_order_error_max']:.2e}") + " relative).", "",
           "| " + " | ".join(head) + " |", "|" + "|".join("---:" for _ in head) + "|"]
    for r in study["rows"]:
        cells = [f"{r['noise_arcsec']:g}", r["law"], str(r["diverged"])]
        for k, f in _MD_COLS:
            for s in PERCENTILES:
                v = r.get(f"{k}_{s}")
                cells.append("-" if v is None else f.format(v))
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def noise_figure(study):
    """Median lines and median-to-p90 bands per law against noise (log axis; the noise-free
    level is drawn at a tenth of the smallest non-zero level and labelled 0)."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    levels = sorted(set(study["values"]))
    nz = [v for v in levels if v > 0]
    zero_at = (min(nz) / 10.0) if nz else 1.0
    xs = {v: (v if v > 0 else zero_at) for v in levels}
    panels = [("gap", "gap to J* [%]", 100.0), ("gap_matched", "gap_matched [%]", 100.0),
              ("err_T_deg", "terminal attitude error [deg]", 1.0),
              ("rate_err_T_deg_s", "terminal rate error [deg/s]", 1.0)]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5), constrained_layout=True)
    for ax, (key, label, scale) in zip(axes.flat, panels):
        for law in study["laws"]:
            rows = sorted((r for r in study["rows"] if r["law"] == law),
                          key=lambda r: r["noise_arcsec"])
            pts = [(xs[r["noise_arcsec"]], r[f"{key}_median"], r[f"{key}_p90"]) for r in rows
                   if r.get(f"{key}_median") is not None]
            if not pts:
                continue
            x, med, p90 = (np.array(c, float) for c in zip(*pts))
            line, = ax.plot(x, med * scale, "o-", label=f"{law} (median)")
            ax.fill_between(x, med * scale, p90 * scale, color=line.get_color(), alpha=0.2)
            ax.plot(x, p90 * scale, "--", color=line.get_color(), lw=0.8)
        ax.set_xscale("log")
        shown = [v for r in study["rows"] for v in (r.get(f"{key}_median"), r.get(f"{key}_p90"))
                 if v is not None]
        if shown and min(shown) > 0:
            ax.set_yscale("log")
            if max(shown) / min(shown) < 30:  # a narrow range: label values, not only decades
                ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
                ax.yaxis.set_major_formatter(
                    matplotlib.ticker.FormatStrFormatter("%.3g"))
        else:  # a gap below the optimum (a law that misses wT) needs the negative side
            ax.set_yscale("symlog", linthresh=0.1)
        ticks = [xs[v] for v in levels]
        ax.set_xticks(ticks)
        ax.set_xticklabels([f"{v:g}" for v in levels])
        ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
        ax.set_xlabel("attitude noise 1 sigma per axis [arcsec] (0 drawn at left)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(f"{study['base_case']}: {study['draws']} draws per level; line median, "
                 "band up to 90th percentile (dashed)")
    return fig, plt


def write_noise_study(study, out_dir, figure=True):
    """Write ``noise_<case>.{json,csv,md}`` (and ``.png``) atomically; returns the JSON path."""
    from pathlib import Path

    out_dir = Path(out_dir)
    stem = out_dir / f"noise_{study['base_case']}"
    keys = ["noise_arcsec", "law", "draws", "diverged", "matched_failed", "J_opt"] + [
        f"{k}_{s}" for k in NOISE_METRICS for s in PERCENTILES] + ["J_m_first_order_error_max"]
    write_csv(stem.with_suffix(".csv"), keys, [[r.get(k) for k in keys] for r in study["rows"]],
              [*provenance_comments(study),
               f"base case {study['base_case']} sha256 {study['base_case_sha256']}",
               f"draws {study['draws']} seeds {study['seeds'][0]}..{study['seeds'][1]}",
               f"gap_matched {study['matched_method']}"])
    atomic_write_text(stem.with_suffix(".md"), noise_markdown(study) + provenance_footer(study))
    if figure:
        _save_figure(study, stem.with_suffix(".png"))
    return write_json(stem.with_suffix(".json"), study)


def _save_figure(study, path):
    import io

    from ..io import atomic_write_bytes, png_metadata

    fig, plt = noise_figure(study)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, metadata=png_metadata(study))
    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())
