"""Run (or resume) a sweep: plan the tasks, hand them to an executor, store what comes back.

One sweep at a time per output directory (a POSIX record lock on ``DIR/.lock``). SIGTERM is
turned into an exception like SIGINT, so that either signal finishes the files in hand and
stops the workers; a kill at any moment (SIGKILL included) leaves only complete files, and a
rerun removes stray temporary files, resumes and ends with the same rows as an uninterrupted
run. ``results.csv``, ``summary.json`` and ``aggregate.md`` are rebuilt from the parts after
each completion (at most every :data:`REBUILD_SECONDS`) and at the end.
"""

from __future__ import annotations

import dataclasses
import signal
import sys
import threading
import time
from pathlib import Path

from ..errors import InputError
from ..io import atomic_write_text, provenance, provenance_comments, write_csv, write_json
from .aggregates import aggregate_markdown, aggregates
from .executors import LocalExecutor, Task, core_count
from .parts import (BASE_COLUMNS, FAILED, make_part, options_hash, part_key, part_path,
                    part_rows, read_part, remove_stray_temporaries, write_part)
from .worker import simulator_id

__all__ = ["run_sweep", "Terminated", "REBUILD_SECONDS"]

REBUILD_SECONDS = 1.0


class Terminated(KeyboardInterrupt):
    """SIGTERM, turned into an exception so that files are finished and workers stopped."""


def _on_sigterm(signum, frame):
    raise Terminated()


def run_sweep(spec, out_dir, *, executor=None, progress=None, retry_failed=False,
              cache_dir=None):
    """Run (or resume) a sweep; returns the summary dict (also written to summary.json).

    Parameters
    ----------
    spec : SweepSpec
        From :func:`benchmark.sweep.spec.load_spec`.
    out_dir : path
        Output directory (created); holds ``parts/``, ``results.csv``, ``summary.json`` and
        ``aggregate.md``.
    executor : LocalExecutor or DaskExecutor, optional
        Default ``LocalExecutor()`` (one process per usable core).
    progress : bool, optional
        Show a tqdm bar; default only when stderr is a terminal.
    retry_failed : bool
        Recompute cases whose part records a failure (exception or worker death).
    cache_dir : path, optional
        Optimum cache directory (``None``: no cache).

    Returns
    -------
    dict
        The content of ``summary.json``.

    Raises
    ------
    InputError
        Another sweep holds the lock on ``out_dir``.
    """
    out = Path(out_dir)
    parts_dir = out / "parts"
    parts_dir.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        remove_stray_temporaries(out)
        options = dataclasses.replace(spec.options, cache_dir=cache_dir)
        return _run(spec, out, parts_dir, options, executor or LocalExecutor(), progress,
                    retry_failed)
    finally:
        lock.close()


def _lock(out):
    import fcntl

    handle = open(out / ".lock", "a")
    try:
        # a POSIX record lock belongs to this process only: forked workers (which may outlive
        # a broken pool for a moment) do not inherit it, unlike an flock, so it is released
        # when this sweep ends
        fcntl.lockf(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise InputError(f"another sweep is writing to {out}", field="--out") from None
    return handle


def _run(spec, out, parts_dir, options, executor, progress, retry_failed):
    opt_hash = options_hash(options)
    prov = provenance()
    by_index = {sc.index: sc for sc in spec.cases}
    keys = {sc.index: part_key(sc.case.sha256, opt_hash) for sc in spec.cases}
    parts = {}
    for sc in spec.cases:
        part = read_part(part_path(parts_dir, sc.case.sha256, opt_hash), keys[sc.index])
        if part is not None and not (retry_failed and part["status"] in FAILED):
            parts[sc.index] = part
    todo = [sc for sc in spec.cases if sc.index not in parts]
    chunk = _chunk_size(len(todo), getattr(executor, "workers", None) or core_count(),
                        options)
    tasks = [Task([(sc.index, sc.case) for sc in todo[i:i + chunk]])
             for i in range(0, len(todo), chunk)]

    state = {"last": 0.0}
    options_sim = simulator_id() if options.optimum is None else {}

    def rebuild(final=False):
        now = time.monotonic()
        if not final and now - state["last"] < REBUILD_SECONDS:
            return None
        state["last"] = now
        return _write_outputs(spec, out, parts, options, opt_hash, prov, executor)

    def store(index, outcome, message=None, attempts=1):
        sc = by_index[index]
        part = make_part(sc, keys[index], opt_hash, prov, outcome, message, attempts,
                         expected_simulator=options_sim.get("simulator"))
        parts[index] = write_part(part_path(parts_dir, sc.case.sha256, opt_hash), part)

    show = sys.stderr.isatty() if progress is None else progress
    from tqdm import tqdm

    bar = tqdm(total=len(spec.cases), initial=len(parts), unit="case", disable=not show,
               desc=spec.name, dynamic_ncols=True, smoothing=0.1)
    previous = signal.getsignal(signal.SIGTERM)
    in_main = threading.current_thread() is threading.main_thread()
    if in_main:
        signal.signal(signal.SIGTERM, _on_sigterm)
    failed = sum(p["status"] in FAILED for p in parts.values())
    results = executor.run(tasks, options)
    try:
        rebuild(final=True)
        for task, outcomes, message in results:
            attempts = task.attempt + 1
            if outcomes is None:
                for index, _ in task.items:
                    store(index, None, message, attempts)
                    failed += 1
            else:
                for outcome in outcomes:
                    store(outcome["index"], outcome, attempts=attempts)
                    failed += outcome["status"] in FAILED
            bar.update(len(task.items))
            if failed:
                bar.set_postfix(failed=failed, refresh=False)
            rebuild()
    finally:
        if hasattr(results, "close"):  # stop the workers now, even when unwinding an interrupt
            results.close()
        executor.close()
        bar.close()
        if in_main:
            signal.signal(signal.SIGTERM, previous)
        summary = rebuild(final=True)
    return summary


def _chunk_size(n_todo, workers, options):
    try:
        import solvers.simulators.batch  # noqa: F401
    except ImportError:
        return 1
    if options.optimum is not None:
        # The batched simulator's cost per case falls about as 1/batch up to a few dozen
        # cases (one case alone simulates slower than its certified optimum solves), and
        # the family path warm-starts each case from the chunk's solved ones; chunks of at
        # most 16 still update the progress bar every few seconds.
        return max(1, min(16, n_todo // (2 * max(1, workers)) or 1))
    return max(1, min(64, n_todo // (4 * max(1, workers)) or 1))


def _write_outputs(spec, out, parts, options, opt_hash, prov, executor):
    laws = list(options.law_names)
    parameters = list(spec.parameters)
    rows = []
    for index in sorted(parts):
        rows.extend(part_rows(parts[index], parameters, laws))
    columns = list(BASE_COLUMNS[:2]) + parameters + list(BASE_COLUMNS[2:])
    comments = [*provenance_comments(prov),
                f"sweep {spec.name} spec sha256 {spec.sha256}", f"options sha256 {opt_hash}"]
    write_csv(out / "results.csv", columns, ([row.get(c) for c in columns] for row in rows),
              comments)
    counts = {"total": len(spec.cases), "done": len(parts),
              "failed": sum(p["status"] in FAILED for p in parts.values())}
    with_optimum = options.optimum is not None
    tables = aggregates(rows, spec, laws, with_optimum)
    atomic_write_text(out / "aggregate.md", aggregate_markdown(spec, tables, counts,
                                                               with_optimum))
    summary = {
        **prov,
        "sweep": {"name": spec.name, "description": spec.description, "kind": spec.kind,
                  "spec_path": spec.path, "spec_sha256": spec.sha256, "spec": spec.source,
                  "parameters": parameters},
        "options": options.as_dict(), "options_sha256": opt_hash,
        # the laws go through simulate_laws with the optimum on too (the batch, if installed)
        "simulator": simulator_id(),
        "executor": executor.describe(),
        "complete": counts["done"] == counts["total"], **counts,
        "failures": [{"case": p["case"]["name"], "case_sha256": p["case"]["sha256"],
                      "status": p["status"], "message": p.get("message")}
                     for _, p in sorted(parts.items()) if p["status"] in FAILED],
        "aggregates": tables,
    }
    write_json(out / "summary.json", summary)
    return summary
