"""The sweep's aggregate tables: median, 90th percentile and worst value per law and bin.

With the optimum on, the statistics are of ``gap`` and ``gap_matched`` (printed in percent,
as ``slewbench run`` prints them); with it off, of J_M. ``DIR/aggregate.md`` renders the
tables; ``summary.json`` holds them as data (gaps as fractions there, like every JSON file).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["aggregates", "aggregate_markdown", "summary_statistics", "GAP_METRICS"]

GAP_METRICS = ("gap", "gap_matched")


def summary_statistics(values):
    """``{"n", "median", "p90", "worst"}`` of the finite values (``None`` if there are none).

    The one definition of the statistics every table of a sweep and of the leaderboard
    reports: the median, the 90th percentile (numpy's linear interpolation) and the worst,
    the largest value.

    Parameters
    ----------
    values : iterable of float or None
        ``None`` and non-finite values are left out.

    Returns
    -------
    dict or None
    """
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return None
    return {"n": int(arr.size), "median": float(np.median(arr)),
            "p90": float(np.percentile(arr, 90)), "worst": float(np.max(arr))}


def _fmt(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)


def _is_number(label):
    try:
        float(label)
    except (TypeError, ValueError):
        return False
    return True


def _bin_label(value, edges):
    if value is None:
        return None
    if edges is None:
        return _fmt(value)
    for lo, hi in zip(edges, edges[1:]):
        if lo <= value < hi or (hi == edges[-1] and value == hi):
            return f"[{lo:g}, {hi:g}{']' if hi == edges[-1] else ')'}"
    return "outside"


def aggregates(rows, spec, laws, with_optimum) -> list[dict]:
    """Tables ``{"by", "metric", "rows"}``: one per metric, over all cases then per bin column.

    Parameters
    ----------
    rows : list of dict
        The results.csv rows (:func:`benchmark.sweep.parts.part_rows`).
    spec : SweepSpec
        Supplies the bin edges (``spec.bins``: column -> edges, or None for exact values).
    laws : sequence of str
    with_optimum : bool
        Statistics of the gaps if True, of J_M if False.

    Returns
    -------
    list of dict
        Each row of a table is ``{"bin", "law", "cases", "n", "median", "p90", "worst"}``;
        ``n`` counts the rows with status ok and a finite value.
    """
    metrics = GAP_METRICS if with_optimum else ("J_M",)
    tables = []
    keys = [("all", None)] + list(spec.bins.items())
    for column, edges in keys:
        for metric in metrics:
            groups = {}
            order = []
            for row in rows:
                label = "all" if column == "all" else _bin_label(
                    row.get(column) if column != "slew_angle_deg" else row["slew_angle_deg"],
                    edges)
                if label not in groups:
                    groups[label] = {law: [] for law in laws}
                    order.append(label)
                groups[label][row["law"]].append(row.get(metric)
                                                 if row["status"] == "ok" else None)
                groups[label].setdefault("_count", {}).setdefault(row["law"], 0)
                groups[label]["_count"][row["law"]] += 1
            if edges is not None and column != "all":
                order.sort(key=lambda s: (s == "outside", float(s[1:].split(",")[0])
                                          if s != "outside" else 0.0))
            elif column != "all" and all(_is_number(label) for label in order):
                order.sort(key=float)  # categorical labels keep the order of the cases
            entries = []
            for label in order:
                for law in laws:
                    st = summary_statistics(groups[label][law])
                    entries.append({"bin": label, "law": law,
                                    "cases": groups[label]["_count"].get(law, 0),
                                    **(st or {"n": 0, "median": None, "p90": None,
                                              "worst": None})})
            tables.append({"by": column, "metric": metric, "rows": entries})
    return tables


def _cell(value, metric):
    if value is None:
        return ""
    return f"{value:+.4%}" if metric in GAP_METRICS else f"{value:.6g}"


def aggregate_markdown(spec, tables, counts, with_optimum) -> str:
    """The text of ``aggregate.md``: a heading per table, gaps in percent, J_M in N^2 m^2 s."""
    lines = [f"# Sweep {spec.name}", ""]
    if spec.description:
        lines += [spec.description, ""]
    lines += [f"{counts['done']} of {counts['total']} cases done"
              f"{'' if counts['done'] == counts['total'] else ' (incomplete)'}; "
              f"{counts['failed']} failed.", ""]
    if not with_optimum:
        lines += ["Optimum off: no gaps; the tables give J_M (N^2 m^2 s).", ""]
    else:
        lines += ["gap = (J_M - J*)/J* in percent; gap_matched against the optimum to the "
                  "terminal state the law reached. Statistics over rows with status ok; `n` "
                  "of `cases`.", ""]
    for table in tables:
        metric, by = table["metric"], table["by"]
        heading = f"{metric}, all cases" if by == "all" else f"{metric} by {by}"
        lines += [f"## {heading}", "",
                  f"| {'bin' if by == 'all' else by} | law | n / cases | "
                  "median | p90 | worst |",
                  "|---|---|---|---|---|---|"]
        for r in table["rows"]:
            lines.append(f"| {r['bin']} | {r['law']} | {r['n']} / {r['cases']} | "
                         f"{_cell(r['median'], metric)} | {_cell(r['p90'], metric)} | "
                         f"{_cell(r['worst'], metric)} |")
        lines.append("")
    return "\n".join(lines)
