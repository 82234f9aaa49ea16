"""The robustness study's outputs: robustness.md, .csv, .json, the per-draw file and figures."""

from __future__ import annotations

import json
from pathlib import Path

from .metrics import METRICS, STATS

__all__ = ["OUTPUT_FILES", "robustness_markdown", "robustness_figure", "write_robustness",
           "summary_text"]

#: The files every study writes (besides a figure per case).
OUTPUT_FILES = ("robustness.md", "robustness.csv", "robustness.json", "robustness_draws.json")


def _pct(value, digits=3):
    return "-" if value is None else f"{100.0 * value:+.{digits}f}%"


def _sci(value):
    return "-" if value is None else f"{value:.2g}"


def robustness_markdown(study) -> str:
    """robustness.md: the settings, then per case a table of rows (level, law)."""
    levels = study["levels"]
    rule = study["completion_rule"]
    lines = [f"# Robustness: {', '.join(c['name'] for c in study['cases'])}", "",
             f"{study['draws']} seeded draws per case and level (seed {study['seed']}; noise "
             f"seeds {study['noise_seeds'][0]}..{study['noise_seeds'][1]}), written by "
             f"slewbench {study['version']} git {study['git_commit']}"
             + ("" if study["complete"] else " (incomplete)") + ".", "",
             "Each draw keeps the case's body as the truth (integrated, and the body of the "
             "certified optimum J*) and gives the laws a model of it; the errors are 1 sigma "
             "(relative inertia error per principal moment and, in rad, per axis of the "
             "principal-axis rotation; momentum bias N m s per axis; actuator scale factor "
             "per axis; misalignment deg per axis; star-tracker noise arcsec per axis): "
             "`docs/robustness.md` says exactly how draws are made.", "",
             f"A draw **completes** when it ends within {rule['attitude_tolerance_deg']:g} deg "
             f"of qT with a rate within {rule['rate_tolerance_deg_s']:g} deg/s of wT (the true "
             "target). gap = (J_M - J*)/J* against the true body's certified optimum and "
             "gap_matched against the optimum to the state the draw reached, over the "
             "completed draws; \"every ended\": the gap over every draw that ended, completed "
             "or not; terminal errors and peak torque over every draw that ended. p90/p99: "
             "90th/99th percentiles; worst: the largest. A level without any error is the "
             "nominal case and runs once.", "",
             "| level | inertia | bias [N m s] | scale | misalignment [deg] | noise [arcsec] |",
             "|---|---:|---:|---:|---:|---:|"]
    for lv in levels:
        lines.append(f"| {lv['level']} | {100 * lv['inertia_error']:g}% | "
                     f"{lv['bias_error']:g} | {100 * lv['actuator_scale']:g}% | "
                     f"{lv['actuator_misalignment_deg']:g} | {lv['noise_arcsec']:g} |")
    lines.append("")
    for case in study["cases"]:
        J = case["J_star"]
        lines += [f"## {case['name']}", "",
                  f"J* = {J:.6g} N^2 m^2 s (certified)" if J is not None else
                  "J*: none (no certified optimum): no gaps", ""]
        if study.get("figures", {}).get(case["name"]):
            lines += [f"![gap and terminal errors per law]({study['figures'][case['name']]})",
                      ""]
        lines += ["| level | law | completed | failed | gap median | gap p90 | gap p99 | "
                  "gap worst | gap p90, every ended | gap_matched median | gap_matched p90 | "
                  "err_T p90 [deg] | err_T worst [deg] | rate err p90 [deg/s] | rate err "
                  "worst [deg/s] | peak torque median [N m] | peak torque worst [N m] |",
                  "|---|---|---:|---:|" + "---:|" * 13]
        for r in (r for r in study["rows"] if r["case"] == case["name"]):
            g, gm = r["gap"], r["gap_matched"]
            lines.append(
                f"| {r['label']} | `{r['law']}` | {r['completed']}/{r['draws']} | "
                f"{r['failures']} | {_pct(g['median'])} | {_pct(g['p90'])} | "
                f"{_pct(g['p99'])} | {_pct(g['worst'])} | {_pct(r['gap_all']['p90'])} | "
                f"{_pct(gm['median'])} | "
                f"{_pct(gm['p90'])} | {_sci(r['err_T_deg']['p90'])} | "
                f"{_sci(r['err_T_deg']['worst'])} | {_sci(r['rate_err_T_deg_s']['p90'])} | "
                f"{_sci(r['rate_err_T_deg_s']['worst'])} | "
                f"{_sci(r['peak_torque']['median'])} | {_sci(r['peak_torque']['worst'])} |")
        lines.append("")
    return "\n".join(lines)


def robustness_figure(study, case):
    """Box plots per law and level for one case: the gap and gap_matched, the terminal attitude
    and rate errors, over every draw that ended, the completed share written above each gap
    box. Boxes quartiles, whiskers 10th to 90th percentile, points beyond."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = [law["name"] for law in study["laws"]]
    levels = study["levels"]
    rule = study["completion_rule"]
    panels = [("gap", "gap to J* [%] (label: completed/draws)", 100.0, None),
              ("gap_matched", "gap_matched [%]", 100.0, None),
              ("err_T_deg", "terminal attitude error [deg]", 1.0,
               rule["attitude_tolerance_deg"]),
              ("rate_err_T_deg_s", "terminal rate error [deg/s]", 1.0,
               rule["rate_tolerance_deg_s"])]
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5), constrained_layout=True)
    width = 0.8 / max(1, len(laws))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (key, label, scale, tolerance) in zip(axes.flat, panels):
        positive = True
        for j, law in enumerate(laws):
            data, pos, counts = [], [], []
            for lv in levels:
                per = study["draws_data"].get(f"{case}/{lv['level']}/{law}")
                if per is None:
                    continue
                vals = [v * scale for v, s in zip(per[key], per["status"])
                        if v is not None and s == "ok"]
                if vals:
                    data.append(vals)
                    pos.append(lv["level"] + (j - (len(laws) - 1) / 2) * width)
                    counts.append(f"{sum(per['completed'])}/{len(per['completed'])}")
                    positive = positive and min(vals) > 0
            if not data:
                continue
            color = colors[j % len(colors)]
            ax.boxplot(data, positions=pos, widths=0.9 * width, whis=(10, 90),
                       patch_artist=True, manage_ticks=False,
                       boxprops=dict(facecolor=color, alpha=0.5),
                       medianprops=dict(color="black"),
                       flierprops=dict(marker=".", markersize=3, alpha=0.5))
            ax.plot([], [], "s", color=color, alpha=0.5, label=law)
            if key == "gap":
                for x, vals, text in zip(pos, data, counts):
                    ax.annotate(text, (x, max(vals)), textcoords="offset points",
                                xytext=(0, 3), ha="center", fontsize=6, color=color)
        if tolerance is not None:
            ax.axhline(tolerance, color="red", lw=0.8, ls="--", label="completion tolerance")
        if positive:
            ax.set_yscale("log")
        elif scale == 100.0:  # a gap below the optimum (a law that misses wT) is negative
            ax.set_yscale("symlog", linthresh=1.0)
        ax.set_xticks([lv["level"] for lv in levels])
        ax.set_xticklabels([lv["label"].replace(", ", "\n") for lv in levels], fontsize=7)
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes.flat[2].legend(fontsize=8)
    fig.suptitle(f"{case}: {study['draws']} draws per level (seed {study['seed']}), every "
                 "draw that ended; box quartiles, whiskers 10th-90th percentile")
    return fig


def _csv_columns():
    return (["case", "level", "label", "inertia_error", "bias_error", "actuator_scale",
             "actuator_misalignment_deg", "noise_arcsec", "law", "J_star", "draws", "ok",
             "completed", "completion", "failures", "not_applicable", "matched_failed"]
            + [f"{m}_{s}" for m in METRICS for s in ("n", *STATS)])


def write_robustness(study, out_dir, figure=True):
    """Write robustness.md, .csv, .json, robustness_draws.json and a figure per case
    (atomically); returns the path of robustness.json."""
    from ...report.figures import save_png
    from ...io import (atomic_write_text, json_safe, provenance_comments, provenance_footer,
                       write_csv, write_json)

    out = Path(out_dir)
    study["figures"] = {}
    if figure and study["rows"]:
        import matplotlib.pyplot as plt

        for case in study["cases"]:
            if not any(r["case"] == case["name"] for r in study["rows"]):
                continue
            name = f"robustness_{case['name']}.png"
            fig = robustness_figure(study, case["name"])
            save_png(fig, out / name)
            plt.close(fig)
            study["figures"][case["name"]] = name
    columns = _csv_columns()
    table = []
    for r in study["rows"]:
        flat = {k: v for k, v in r.items() if k not in METRICS}
        for m in METRICS:
            for s in ("n", *STATS):
                flat[f"{m}_{s}"] = r[m][s]
        table.append([flat.get(c) for c in columns])
    comments = [*provenance_comments(study),
                "cases " + ", ".join(f"{c['name']} sha256 {c['sha256']}"
                                     for c in study["cases"]),
                f"draws {study['draws']} seed {study['seed']}",
                f"statistics: {study['statistics']}; gaps as fractions"]
    write_csv(out / "robustness.csv", columns, table, comments)
    atomic_write_text(out / "robustness.md", robustness_markdown(study) + provenance_footer(study))
    # every draw's metrics and perturbation, compact (a few MB indented)
    per_draw = {k: study[k] for k in _PER_DRAW}
    atomic_write_text(out / "robustness_draws.json",
                      json.dumps(json_safe({**{k: study[k] for k in ("version", "git_commit",
                                                                    "versions", "draws",
                                                                    "seed")},
                                            **per_draw}), separators=(",", ":")) + "\n")
    summary = {k: v for k, v in study.items() if k not in _PER_DRAW}
    summary["per_draw_file"] = "robustness_draws.json"
    return write_json(out / "robustness.json", summary)


_PER_DRAW = ("draws_data", "perturbations")


def summary_text(study) -> str:
    lines = ["| case | level | law | completed | gap p90 | gap_matched p90 | err_T p90 [deg] |",
             "|---|---|---|---:|---:|---:|---:|"]
    for r in study["rows"]:
        lines.append(f"| {r['case']} | {r['label']} | {r['law']} | "
                     f"{r['completed']}/{r['draws']} | {_pct(r['gap']['p90'])} | "
                     f"{_pct(r['gap_matched']['p90'])} | {_sci(r['err_T_deg']['p90'])} |")
    return "\n".join(lines)
