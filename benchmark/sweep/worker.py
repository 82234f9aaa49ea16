"""Work done in the sweep's worker processes: simulate the laws and evaluate one task.

Everything here runs in a worker (a local process or a Dask worker) and returns plain,
JSON-safe data; the sweep process alone writes files (:mod:`benchmark.sweep.parts`).

Law simulations go through :func:`simulate_laws`, the single place that picks the batch
simulator (``solvers.simulators.batch.simulate_batch``) when it is installed and ``simulate`` otherwise.
"""

from __future__ import annotations

import os
import signal
import threading
import time

from ..errors import exception_text
from ..io import json_safe

__all__ = ["simulate_laws", "simulator_id", "evaluate_task", "ignore_sigint"]


def _batch_simulator():
    """``solvers.simulators.batch.simulate_batch`` if installed, else ``None``."""
    try:
        from solvers.simulators.batch import simulate_batch
    except ImportError:
        return None
    return simulate_batch


def simulator_id() -> dict:
    """Which simulator :func:`simulate_laws` uses, with its settings (part of the options hash:
    the batch and the reference simulators agree to ~1e-9, not bit for bit)."""
    if _batch_simulator() is None:
        return {"simulator": "solvers.simulators.simulate.simulate"}
    from solvers.simulators import batch

    return {"simulator": "solvers.simulators.batch.simulate_batch",
            "steps_per_interval": getattr(batch, "DEFAULT_STEPS_PER_INTERVAL", None),
            "terminal_resolution": getattr(batch, "DEFAULT_TERMINAL_RESOLUTION", None)}


def simulate_laws(cases, law, options, histories=False):
    """Simulate ``law`` on every case: the one switch between batch and per-case simulation.

    Uses ``solvers.simulators.batch.simulate_batch`` (all cases at once) when it is installed, else
    :func:`solvers.simulators.simulate.simulate` per case; never a mix, so a case's numbers do not depend
    on how the sweep was chunked. Returns a list with a
    :class:`~solvers.simulators.simulate.SimulationResult` or the exception raised, per case.
    A law that raises or breaks the contract on one case of a batch errors the whole batch
    (``status = "error"``, the law is shared): the batch is then run again one case at a time,
    so that the other cases keep their results. ``histories=True`` keeps the time histories
    (the optimum's warm starts need them).
    """
    cases = list(cases)
    batch = _batch_simulator()
    if batch is not None:
        try:
            results = list(batch(cases, law, options, histories=histories))
            if len(cases) == 1 or all(r.status != "error" for r in results):
                return results
        except Exception as exc:  # noqa: BLE001 - isolate the failing case: one at a time
            if len(cases) == 1:
                return [exc]
        run_one = (lambda case: batch([case], law, options, histories=histories)[0])
    else:
        from solvers.simulators.simulate import simulate

        run_one = (lambda case: simulate(case, law, options))
    out = []
    for case in cases:
        try:
            out.append(run_one(case))
        except Exception as exc:  # noqa: BLE001 - reported as the case's row
            out.append(exc)
    return out


def ignore_sigint():
    """Worker initializer: the sweep process handles interrupts; die with it (Linux)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        parent = os.getppid()

        def watch():
            while os.getppid() == parent:
                time.sleep(1.0)
            os._exit(1)

        threading.Thread(target=watch, daemon=True).start()


def evaluate_task(items, options):
    """Run one task (a list of ``(index, Case)``) in a worker; returns one outcome per case.

    An outcome is ``{"index", "status", "message", "laws", "optimum", "seconds"}``; ``laws``
    maps each law to its metrics (plus ``gap``/``gap_matched`` with the optimum on).
    """
    outcomes = []
    if options.optimum is None:
        started = time.perf_counter()
        cases = [case for _, case in items]
        sims = {spec.name: simulate_laws(cases, spec, options.simulation)
                for spec in options.laws}
        per_case = (time.perf_counter() - started) / max(1, len(cases))
        for j, (index, _) in enumerate(items):
            errors = [sims[law][j] for law in options.law_names
                      if isinstance(sims[law][j], BaseException)]
            laws = {law: sims[law][j].metrics() for law in options.law_names
                    if not isinstance(sims[law][j], BaseException)}
            outcomes.append({"index": index, "status": "error" if errors else "done",
                             "message": "; ".join(exception_text(e) for e in errors),
                             "laws": laws, "optimum": None, "seconds": per_case,
                             "law_errors": {law: exception_text(sims[law][j])
                                            for law in options.law_names
                                            if isinstance(sims[law][j], BaseException)},
                             "simulator": simulator_id()["simulator"]})
        return json_safe(outcomes)
    from ..run import family_optima, run_case

    cases = [case for _, case in items]
    sims = {spec.name: simulate_laws(cases, spec, options.simulation, histories=True)
            for spec in options.laws}
    optima = family_optima(cases, sims, options)
    for j, (index, case) in enumerate(items):
        started = time.perf_counter()
        try:
            for law in options.law_names:
                if isinstance(sims[law][j], BaseException):
                    raise sims[law][j]
            entry = run_case(case, options,
                             simulations={law: sims[law][j] for law in options.law_names},
                             optima=optima[j])["entry"]
        except Exception as exc:  # noqa: BLE001 - a row, the sweep goes on
            outcomes.append({"index": index, "status": "error", "message": exception_text(exc),
                             "laws": {}, "optimum": None,
                             "seconds": time.perf_counter() - started})
            continue
        optimum = entry.get("optimum") or {}
        outcomes.append({"index": index, "status": "done", "message": "",
                         "laws": entry["laws"],
                         "optimum": {k: optimum.get(k) for k in ("status", "message", "J",
                                                                  "rel_error")},
                         "seconds": time.perf_counter() - started})
    return json_safe(outcomes)
