"""The robustness study's worker: one part (a batch of draws of one law) in a worker process."""

from __future__ import annotations

import time

from ...errors import exception_text
from .metrics import RECORD_KEYS

__all__ = ["evaluate_part"]

_PERTURBED = {}  # (case sha, uncertainty, seed, draw) -> perturbed Case, per worker process
_PERTURBED_MAX = 4096


def _perturbed(case, level, seed, perturbation):
    from ..uncertainty import perturbed_case

    key = (case.sha256, tuple(sorted(level.items())), seed, perturbation.draw)
    hit = _PERTURBED.get(key)
    if hit is None:
        if len(_PERTURBED) >= _PERTURBED_MAX:
            _PERTURBED.clear()
        hit = _PERTURBED[key] = perturbed_case(case, perturbation)
    return hit


def evaluate_part(items, options=None):
    """Run parts in a worker: each item ``(index, payload)``; returns one outcome per item.

    A payload holds the law (a LawSpec), the simulation options, the truth cases, the units
    ``(case index, Perturbation)``, the study's ``level`` and ``seed``, and per case the
    optimum for the matched gap (or None). The outcome is JSON-safe: ``{"index", "status",
    "message", "records", "seconds"}`` with one record per unit (``status``, ``message``,
    ``J_M``, ``J_matched``, terminal errors, ``peak_torque``, ``saturated_fraction``,
    ``matched_failed``). ``options`` is unused (the executors' signature).
    """
    from solvers.simulators.batch import simulate_batch

    from ...io import json_safe

    outcomes = []
    for index, payload in items:
        started = time.perf_counter()
        try:
            units = payload["units"]
            cases = [_perturbed(payload["cases"][c], payload["level"], payload["seed"], p)
                     for c, p in units]
            results = simulate_batch(cases, payload["law"], payload["simulation"],
                                     seeds=[p.noise_seed for _, p in units])
            records = [_record(r, payload["cases"][c], payload["optima"][c])
                       for (c, _), r in zip(units, results)]
        except Exception as exc:  # noqa: BLE001 - a failed part is a result, not a crash
            outcomes.append({"index": index, "status": "error",
                             "message": exception_text(exc), "records": [],
                             "seconds": time.perf_counter() - started})
            continue
        outcomes.append({"index": index, "status": "done", "message": "", "records": records,
                         "seconds": time.perf_counter() - started})
    return json_safe(outcomes)


def _record(result, truth, optimum):
    ok = result.status == "ok"
    record = {"status": result.status, "message": result.message if not ok else "",
              "matched_failed": False}
    for key in RECORD_KEYS:
        record[key] = getattr(result, key, None) if ok else None
    if ok and optimum is not None:
        from solvers.optimal_control.optimum_sensitivity import resolve_J

        try:
            record["J_matched"] = float(resolve_J(truth, optimum,
                                                  terminal=(result.q_T, result.w_T)))
        except RuntimeError:
            record["matched_failed"] = True
    return record
