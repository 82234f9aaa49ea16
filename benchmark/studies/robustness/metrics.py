"""The robustness study's statistics: per-draw records to the row of one (case, level, law)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["METRICS", "GAP_METRICS", "STATS", "RECORD_KEYS", "statistics", "summarize_draws"]

#: Per-draw metrics with statistics: the gaps over completed draws, the rest over ok draws.
METRICS = ("gap", "gap_matched", "gap_all", "err_T_deg", "rate_err_T_deg_s", "peak_torque")
#: The metrics taken over completed draws only.
GAP_METRICS = ("gap", "gap_matched")
#: The statistics of each metric (with ``n``, the count).
STATS = ("median", "p90", "p99", "worst")
#: What a worker records per draw besides ``status``, ``message`` and ``matched_failed``.
RECORD_KEYS = ("J_M", "J_matched", "err_T_deg", "err_T_next_deg", "rate_err_T_deg_s",
               "peak_torque", "saturated_fraction")


def statistics(values) -> dict:
    """``{"n", "median", "p90", "p99", "worst"}`` of the finite values (``None`` entries
    without any): numpy's linear-interpolation percentiles and the largest value."""
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return {"n": 0, **{k: None for k in STATS}}
    return {"n": int(arr.size), "median": float(np.median(arr)),
            "p90": float(np.percentile(arr, 90)), "p99": float(np.percentile(arr, 99)),
            "worst": float(np.max(arr))}


def summarize_draws(records, J_star, floor):
    """The row statistics of one (case, level, law) from its per-draw records.

    Parameters
    ----------
    records : list of dict
        Per draw (:func:`evaluate_part`), in draw order.
    J_star : float or None
        The true body's certified optimum (N^2 m^2 s).
    floor : float
        :func:`solvers.core.gap.cost_floor` of the case.

    Returns
    -------
    row : dict
        ``draws``, ``ok``, ``completed``, ``completion``, ``failures`` (diverged or error),
        ``not_applicable``, ``matched_failed`` and per metric of :data:`METRICS` its
        :func:`statistics` (``gap`` and ``gap_matched`` over completed draws; ``gap_all``,
        the gap over every draw that ended, and the rest over ok draws).
    per_draw : dict
        Metric -> list per draw (``None`` where not defined), and ``completed``, ``status``.
    """
    from solvers.core.completion import completed
    from solvers.core.gap import relative_gap

    per = {k: [] for k in (*METRICS, "J_M", "completed", "status")}
    for r in records:
        ok = r["status"] == "ok"
        done = completed(r["status"], r.get("err_T_deg"), r.get("rate_err_T_deg_s"))
        gap = relative_gap(r.get("J_M"), J_star, floor)[0] if ok else None
        matched = (relative_gap(r.get("J_M"), r.get("J_matched"), floor)[0]
                   if ok and r.get("J_matched") is not None else None)
        for key, value in (("gap", gap), ("gap_matched", matched), ("gap_all", gap),
                           ("err_T_deg", r.get("err_T_deg")),
                           ("rate_err_T_deg_s", r.get("rate_err_T_deg_s")),
                           ("peak_torque", r.get("peak_torque")), ("J_M", r.get("J_M")),
                           ("completed", done), ("status", r["status"])):
            per[key].append(value)
    n = len(records)
    row = {"draws": n, "ok": per["status"].count("ok"), "completed": sum(per["completed"]),
           "completion": sum(per["completed"]) / n if n else None,
           "failures": sum(s in ("diverged", "error") for s in per["status"]),
           "not_applicable": per["status"].count("not_applicable"),
           "matched_failed": sum(bool(r.get("matched_failed")) for r in records)}
    for metric in METRICS:
        pool = [v for v, d in zip(per[metric], per["completed"]) if d] \
            if metric in GAP_METRICS else per[metric]
        row[metric] = statistics(pool)
    return row, per
