"""Plain-text, Markdown, CSV and LaTeX tables of run summaries.

Where a case has an actuator limit and its minimum time was solved, a ``min_time`` row gives it
(``T_min``, s) and every row of that case shows its duration over the minimum time
(``T/T_min``; certified minimum times only).

Gaps are relative, ``(J_M - J*)/J*`` (:func:`solvers.core.gap.relative_gap`, computed once by
:func:`benchmark.run.run_case`). Where the optimum is at or below its floor (J* = 0 of a
zero-angle slew) the gap is shown as ``-`` and the tables gain the columns of the absolute excess
``J_M - J*`` (N^2 m^2 s), which are then the figures to read. When some case has an actuator
limit, the tables gain the column ``saturated`` (each law's ``saturated_fraction``: the share of
[0, T] during which its command exceeded the bound; ``-`` for cases without a limit); J_M and
the peak torque are then those of the delivered (saturated) torque.
"""

from __future__ import annotations

__all__ = ["summary_rows", "format_text", "format_markdown", "format_latex", "COLUMNS"]

# columns added when some optimum is below its floor (relative gap undefined)
EXCESS_COLUMNS = (
    ("excess", "excess [N^2 m^2 s]", "{:+.3e}"),
    ("excess_matched", "excess_matched [N^2 m^2 s]", "{:+.3e}"),
)

# added after the peak torque when some case has an actuator limit (a law's share of [0, T]
# spent with its command beyond the bound; "-" for a case without a limit)
SATURATION_COLUMN = ("saturated_fraction", "saturated [of T]", "{:.2%}")

# (key, header, format)
COLUMNS = (
    ("case", "case", "{}"),
    ("law", "law", "{}"),
    ("status", "status", "{}"),
    ("J_M", "J_M [N^2 m^2 s]", "{:.6g}"),
    ("gap", "gap", "{:+.4%}"),
    ("gap_matched", "gap_matched", "{:+.4%}"),
    ("Jr", "Jr [rad/s]", "{:.6g}"),
    ("peak_torque", "peak torque [N m]", "{:.4g}"),
    ("err_T_deg", "err T [deg]", "{:.3e}"),
    ("err_T_next_deg", "err T+dt [deg]", "{:.3e}"),
    ("rate_err_T_deg_s", "rate err T [deg/s]", "{:.3e}"),
)


def summary_rows(summary: dict) -> list[dict]:
    """One row per case and law, plus one for the optimum where it was solved."""
    rows = []
    for case in summary["cases"]:
        for law, m in case["laws"].items():
            rows.append({"case": case["name"], "law": law, **m})
        opt = case.get("optimum")
        if opt is not None:
            resim = opt.get("resim") or {}
            certified = opt.get("status") == "certified"
            above_floor = (opt.get("J") is not None
                           and opt.get("J") > opt.get("J_floor", 0.0))
            rows.append({
                "case": case["name"], "law": "optimum", "status": opt.get("status"),
                "J_M": opt.get("J"), "gap": 0.0 if certified and above_floor else None,
                "excess": 0.0 if certified else None,
                "gap_matched": None, "Jr": opt.get("Jr"), "peak_torque": opt.get("peak_torque"),
                "err_T_deg": resim.get("err_T_deg"), "err_T_next_deg": None,
                "rate_err_T_deg_s": resim.get("rate_err_T_deg_s"),
                "message": opt.get("message"),
            })
        _add_min_time(rows, case)
    return rows


def _add_min_time(rows, case):
    """The case's minimum time as a row, and duration / min_time on each of its rows."""
    mt = case.get("min_time")
    if mt is None:
        return
    T_min = mt.get("T") if mt.get("status") == "certified" else None
    for row in rows:
        if row["case"] == case["name"]:
            row["T_over_T_min"] = case["duration"] / T_min if T_min else None
    rows.append({"case": case["name"], "law": "min_time", "status": mt.get("status"),
                 "T_min": mt.get("T"), "message": mt.get("message")})


# columns added when some case has an actuator limit and its minimum time was solved
MIN_TIME_COLUMNS = (
    ("T_min", "T_min [s]", "{:.9g}"),
    ("T_over_T_min", "T/T_min", "{:.4f}"),
)


def _with_min_time(columns, rows):
    """``columns`` and, where some row is a minimum time, :data:`MIN_TIME_COLUMNS`."""
    if any(r.get("law") == "min_time" for r in rows):
        return columns + MIN_TIME_COLUMNS
    return columns


def _columns(rows):
    """The table's columns: the excess columns only where a relative gap is undefined, the
    saturation column only where some case has an actuator limit."""
    columns = COLUMNS
    if any(r.get("saturated_fraction") is not None for r in rows):
        at = [k for k, _, _ in columns].index("peak_torque") + 1
        columns = columns[:at] + (SATURATION_COLUMN,) + columns[at:]
    if any(r.get("gap") is None and r.get("excess") is not None for r in rows):
        return columns[:6] + EXCESS_COLUMNS + columns[6:]
    return columns


def _rows_and_columns(summary):
    """The rows of a summary and the columns every format shows for them."""
    rows = summary_rows(summary)
    return rows, _with_min_time(_columns(rows), rows)


def _cell(row, key, fmt):
    value = row.get(key)
    if value is None:
        return "-"
    try:
        return fmt.format(value)
    except (ValueError, TypeError):
        return str(value)


def format_text(summary: dict) -> str:
    """Plain-text table of a run summary (one row per case and law, and the optimum).

    Parameters
    ----------
    summary : dict
        Content of ``summary.json`` (:func:`benchmark.run.write_run`).

    Returns
    -------
    str
        The table; it has the absolute-excess columns when some optimum is below its floor.
    """
    rows, columns = _rows_and_columns(summary)
    table = [[h for _, h, _ in columns]] + [[_cell(r, k, f) for k, _, f in columns] for r in rows]
    widths = [max(len(line[i]) for line in table) for i in range(len(columns))]
    lines = ["  ".join(c.rjust(w) if i > 2 else c.ljust(w) for i, (c, w) in
                       enumerate(zip(line, widths))) for line in table]
    lines.insert(1, "-" * len(lines[0]))
    # why a row has no numbers: a diverged or errored law, an optimum that was not certified
    notes = [f"{r['case']} / {r['law']}: {r['status']}: {r['message']}" for r in rows
             if r.get("status") not in ("ok", "certified") and r.get("message")]
    return "\n".join(lines + ([""] + notes if notes else []))


def format_markdown(summary: dict) -> str:
    """Markdown table of a run summary (one row per case and law, and the optimum).

    Parameters
    ----------
    summary : dict
        Content of ``summary.json`` (:func:`benchmark.run.write_run`).

    Returns
    -------
    str
        The table; it has the absolute-excess columns when some optimum is below its floor.
    """
    rows, columns = _rows_and_columns(summary)
    out = ["| " + " | ".join(h for _, h, _ in columns) + " |",
           "|" + "|".join("---" if i < 3 else "---:" for i in range(len(columns))) + "|"]
    for r in rows:
        out.append("| " + " | ".join(_cell(r, k, f) for k, _, f in columns) + " |")
    return "\n".join(out) + "\n"


def format_latex(summary: dict) -> str:
    """LaTeX tabular of a run summary (one row per case and law, and the optimum).

    Parameters
    ----------
    summary : dict
        Content of ``summary.json`` (:func:`benchmark.run.write_run`).

    Returns
    -------
    str
        The table; it has the absolute-excess columns when some optimum is below its floor.
    """
    rows, columns = _rows_and_columns(summary)
    esc = lambda s: s.replace("%", r"\%").replace("_", r"\_").replace("^2", "$^2$")  # noqa: E731
    out = [r"\begin{tabular}{lll" + "r" * (len(columns) - 3) + "}", r"\toprule",
           " & ".join(esc(h) for _, h, _ in columns) + r" \\", r"\midrule"]
    for r in rows:
        out.append(" & ".join(esc(_cell(r, k, f)) for k, _, f in columns) + r" \\")
    out += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(out) + "\n"
