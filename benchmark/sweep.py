"""``slewbench sweep SPEC.toml --out DIR``: run a grid or a random family of cases in parallel.

The spec schema is documented in :mod:`benchmark.sweep_spec` (examples in ``cases/sweeps/``).

Output files (all written atomically: temporary file + ``os.replace``)
----------------------------------------------------------------------
``DIR/parts/<case sha256[:16]>-<options hash[:12]>.json``
    One per completed case: the per-law metrics, gaps and optimum status, with the full case
    hash, the options hash and provenance. A part is the unit of resumption: a rerun skips
    every case whose part exists and is valid (parses, its key matches), so nothing already
    written is recomputed. Parts are written by the sweep process only (never by workers),
    so remote Dask workers need no shared file system.
``DIR/results.csv``
    One row per case and law (columns in :data:`BASE_COLUMNS`, the spec's parameter columns
    after ``case_sha256``), cases in spec order; rebuilt from the parts after each
    completion (at most every :data:`REBUILD_SECONDS`) and at the end.
``DIR/summary.json``
    Provenance, the spec, the run options and their hash, counts, failures and the aggregate
    tables as data; ``"complete": true`` once every case has a part.
``DIR/aggregate.md``
    Median, 90th percentile and worst (largest) gap per law, by parameter bin, for ``gap`` and
    ``gap_matched`` (with the optimum off: the same statistics of J_M).

A kill at any moment (SIGINT, SIGTERM, SIGKILL) therefore leaves only complete files; a
rerun removes stray temporary files, resumes and ends with the same rows as an uninterrupted
run. SIGINT exits with status 130, SIGTERM with 143.

Failures are rows, not errors: a diverged law (``status = "diverged"``), an uncertified
optimum (``optimum_status``), an exception inside the worker (``status = "error"``, message
``Type: text``). A worker process that dies (segfault, ``os._exit``, SIGKILL) fails every
task in flight on its pool; those cases are retried once each, alone in a one-process pool,
so the blame is exact, and a case that kills its process again is reported as
``status = "worker-died"``. Failed parts are kept (a rerun does not retry them) unless
``--retry-failed``.

Executors: local processes (``--workers N``, default the usable core count; fork context,
workers ignore SIGINT and die with the sweep process), or a Dask distributed cluster
(``--dask tcp://host:port`` or ``--dask local`` for a LocalCluster of processes). Work is
deterministic, so the rows do not depend on the executor (timing columns aside: ``seconds``).
With Dask, a worker death is retried by the scheduler up to its ``allowed-failures`` (0 for
``--dask local``) and then once more by the sweep.

Test hook: ``SLEWBENCH_SWEEP_CRASH="<case name>"`` makes the worker process running that case
``os._exit(70)`` on its first attempt; ``"<case name>:always"`` on every attempt;
``"<case name>:raise"`` raises ``RuntimeError`` in the worker; ``"<case name or *>:sleep=S"``
delays each task by S seconds (to interrupt a sweep reliably); several entries separated by
commas. The sweep
process reads the variable and passes it with the task, so it works on any executor that runs
tasks in separate processes.

Law simulations go through :func:`simulate_laws`, the single place that picks the batch
simulator (``solvers.batch.simulate_batch``) when it is installed and ``simulate`` otherwise.
"""

from __future__ import annotations

import csv
import dataclasses
import glob
import hashlib
import json
import math
import os
import signal
import sys
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np

from .errors import InputError
from .io import atomic_write_text, json_safe, provenance, write_csv, write_json

__all__ = ["add_parser", "run_sweep", "simulate_laws", "options_hash", "read_results_csv",
           "BASE_COLUMNS", "TIMING_COLUMNS"]

PART_FORMAT = "slewbench-sweep-part/1"
REBUILD_SECONDS = 1.0
CRASH_ENV = "SLEWBENCH_SWEEP_CRASH"
BASE_COLUMNS = ("case", "case_sha256", "slew_angle_deg", "law", "status", "message", "J_M",
                "J_star", "gap", "gap_matched", "err_T_deg", "err_T_next_deg",
                "rate_err_T_deg_s", "Jr", "peak_torque", "optimum_status", "attempts",
                "seconds")
TIMING_COLUMNS = ("seconds",)
_FAILED = ("error", "worker-died")


# ------------------------------------------------------------------------------------------
# Work done in the worker processes
# ------------------------------------------------------------------------------------------
def _batch_simulator():
    """``solvers.batch.simulate_batch`` if installed, else ``None``."""
    try:
        from solvers.batch import simulate_batch
    except ImportError:
        return None
    return simulate_batch


def simulator_id() -> dict:
    """Which simulator :func:`simulate_laws` uses, with its settings (part of the options hash:
    the batch and the reference simulators agree to ~1e-9, not bit for bit)."""
    if _batch_simulator() is None:
        return {"simulator": "solvers.simulate.simulate"}
    from solvers import batch

    return {"simulator": "solvers.batch.simulate_batch",
            "steps_per_interval": getattr(batch, "DEFAULT_STEPS_PER_INTERVAL", None),
            "terminal_resolution": getattr(batch, "DEFAULT_TERMINAL_RESOLUTION", None)}


def simulate_laws(cases, law, options, histories=False):
    """Simulate ``law`` on every case: the one switch between batch and per-case simulation.

    Uses ``solvers.batch.simulate_batch`` (all cases at once) when it is installed, else
    :func:`solvers.simulate.simulate` per case; never a mix, so a case's numbers do not depend
    on how the sweep was chunked. Returns a list with a
    :class:`~solvers.simulate.SimulationResult` or the exception raised, per case (an
    exception in one case must not cost the others their results). ``histories=True`` keeps
    the time histories (the optimum's warm starts need them).
    """
    cases = list(cases)
    batch = _batch_simulator()
    if batch is not None:
        try:
            return list(batch(cases, law, options, histories=histories))
        except Exception as exc:  # noqa: BLE001 - isolate the failing case: one at a time
            if len(cases) == 1:
                return [exc]
        run_one = (lambda case: batch([case], law, options, histories=histories)[0])
    else:
        from solvers.simulate import simulate

        run_one = (lambda case: simulate(case, law, options))
    out = []
    for case in cases:
        try:
            out.append(run_one(case))
        except Exception as exc:  # noqa: BLE001 - reported as the case's row
            out.append(exc)
    return out


def _error_text(exc) -> str:
    return f"{type(exc).__name__}: {exc}"


def _ignore_sigint():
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


def evaluate_task(items, options, attempt=0, crash=None):
    """Run one task (a list of ``(index, Case)``) in a worker; returns one outcome per case.

    An outcome is ``{"index", "status", "message", "laws", "optimum", "seconds"}``; ``laws``
    maps each law to its metrics (plus ``gap``/``gap_matched`` with the optimum on).
    """
    names = {case.name for _, case in items}
    for entry in (crash or "").split(","):
        name, _, mode = entry.strip().partition(":")
        if mode.startswith("sleep=") and (name == "*" or name in names):
            time.sleep(float(mode[6:]))
            continue
        if name in names and mode == "raise":
            raise RuntimeError(f"test hook {CRASH_ENV}: raise on {name}")
        if name in names and (attempt == 0 or mode == "always"):
            os._exit(70)
    outcomes = []
    if options.optimum is None:
        started = time.perf_counter()
        cases = [case for _, case in items]
        sims = {law: simulate_laws(cases, law, options.simulation) for law in options.laws}
        per_case = (time.perf_counter() - started) / max(1, len(cases))
        for j, (index, _) in enumerate(items):
            errors = [sims[law][j] for law in options.laws
                      if isinstance(sims[law][j], BaseException)]
            laws = {law: sims[law][j].metrics() for law in options.laws
                    if not isinstance(sims[law][j], BaseException)}
            outcomes.append({"index": index, "status": "error" if errors else "done",
                             "message": "; ".join(_error_text(e) for e in errors),
                             "laws": laws, "optimum": None, "seconds": per_case,
                             "law_errors": {law: _error_text(sims[law][j])
                                            for law in options.laws
                                            if isinstance(sims[law][j], BaseException)},
                             "simulator": simulator_id()["simulator"]})
        return json_safe(outcomes)
    from .run import family_optima, run_case

    cases = [case for _, case in items]
    sims = {law: simulate_laws(cases, law, options.simulation, histories=True)
            for law in options.laws}
    optima = family_optima(cases, sims, options)
    for j, (index, case) in enumerate(items):
        started = time.perf_counter()
        try:
            for law in options.laws:
                if isinstance(sims[law][j], BaseException):
                    raise sims[law][j]
            entry = run_case(case, options,
                             simulations={law: sims[law][j] for law in options.laws},
                             optima=optima[j])["entry"]
        except Exception as exc:  # noqa: BLE001 - a row, the sweep goes on
            outcomes.append({"index": index, "status": "error", "message": _error_text(exc),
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


# ------------------------------------------------------------------------------------------
# Executors: run(tasks) yields (task, outcomes | None, failure message | None)
# ------------------------------------------------------------------------------------------
@dataclasses.dataclass
class _Task:
    items: list  # [(index, Case)]
    attempt: int = 0


class LocalExecutor:
    """A ProcessPoolExecutor of ``workers`` processes, plus a one-process pool for retries."""

    def __init__(self, workers=None):
        self.workers = max(1, int(workers or _core_count()))
        self._pools = []

    def describe(self):
        return {"executor": "local", "workers": self.workers}

    def _pool(self, n):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("fork"),
                                   initializer=_ignore_sigint)
        self._pools.append(pool)
        return pool

    def _drop(self, pool):
        self._kill(pool)
        if pool in self._pools:
            self._pools.remove(pool)

    @staticmethod
    def _kill(pool):
        for proc in list((getattr(pool, "_processes", None) or {}).values()):
            try:
                proc.kill()
            except (OSError, AttributeError):
                pass
        pool.shutdown(wait=False, cancel_futures=True)

    def close(self):
        for pool in self._pools:
            self._kill(pool)
        self._pools = []

    def run(self, tasks, options, crash):
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        pending, retry = deque(tasks), deque()
        main = solo = None
        inflight = {}  # future -> (task, pool)
        window = 2 * self.workers
        try:
            while pending or retry or inflight:
                if main is None and pending:
                    main = self._pool(self.workers)
                while pending and sum(p is main for _, p in inflight.values()) < window:
                    task = pending.popleft()
                    fut = main.submit(evaluate_task, task.items, options, task.attempt, crash)
                    inflight[fut] = (task, main)
                if retry and not any(p is solo for _, p in inflight.values()):
                    if solo is None:
                        solo = self._pool(1)
                    task = retry.popleft()
                    fut = solo.submit(evaluate_task, task.items, options, task.attempt, crash)
                    inflight[fut] = (task, solo)
                done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                for fut in done:
                    task, pool = inflight.pop(fut)
                    try:
                        outcomes = fut.result()
                    except BrokenProcessPool:
                        if task.attempt == 0:
                            retry.extend(_Task([item], 1) for item in task.items)
                        else:
                            yield task, None, "worker process died twice (retried once)"
                        if pool is main:
                            main = None
                        elif pool is solo:
                            solo = None
                        if not any(p is pool for _, p in inflight.values()):
                            self._drop(pool)
                        continue
                    except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result
                        yield task, None, _error_text(exc)
                        continue
                    yield task, outcomes, None
        finally:
            self.close()


class DaskExecutor:
    """Tasks on a Dask distributed cluster (``address`` ``"local"`` starts a LocalCluster)."""

    def __init__(self, address=None, workers=None, client=None):
        self.address, self.workers, self._client = address, workers, client
        self._own = []

    def describe(self):
        return {"executor": "dask", "address": self.address or "client"}

    def _connect(self):
        import dask
        from distributed import Client, LocalCluster

        if self._client is not None:
            return self._client
        if self.address == "local":
            with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                cluster = LocalCluster(n_workers=max(1, int(self.workers or _core_count())),
                                       threads_per_worker=1, processes=True,
                                       dashboard_address=None)
                client = Client(cluster)
            self._own += [client, cluster]
        else:
            try:
                client = Client(self.address, timeout=30)
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError(f"cannot connect to the Dask scheduler: {exc}",
                                 field="--dask") from None
            self._own.append(client)
        return client

    def close(self):
        for obj in reversed(self._own):
            try:
                obj.close()
            except Exception:  # noqa: BLE001 - best effort at shutdown
                pass
        self._own = []

    def run(self, tasks, options, crash):
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        client = self._connect()
        futures = {}  # key -> (future, task)

        def submit(task):
            fut = client.submit(evaluate_task, task.items, options, task.attempt, crash,
                                pure=False)
            futures[fut.key] = (fut, task)
            return fut

        try:
            queue = as_completed([submit(task) for task in tasks])
            for fut in queue:
                _, task = futures.pop(fut.key)
                try:
                    outcomes = fut.result()
                except KilledWorker:
                    if task.attempt == 0:
                        for item in task.items:
                            queue.add(submit(_Task([item], 1)))
                    else:
                        yield task, None, "worker process died twice (retried once)"
                    continue
                except Exception as exc:  # noqa: BLE001
                    yield task, None, _error_text(exc)
                    continue
                yield task, outcomes, None
        finally:
            for fut, _ in futures.values():
                fut.cancel()
            self.close()


def _core_count():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


# ------------------------------------------------------------------------------------------
# Parts, rows and aggregates
# ------------------------------------------------------------------------------------------
def options_hash(options) -> str:
    """SHA-256 of what determines a case's results besides the case: run options, version."""
    from solvers import __version__

    spec = {"run": options.as_dict(), "version": __version__}
    spec["simulator"] = simulator_id()
    return hashlib.sha256(json.dumps(json_safe(spec), sort_keys=True).encode()).hexdigest()


def _part_name(case_sha, opt_hash) -> str:
    return f"{case_sha[:16]}-{opt_hash[:12]}.json"


def _read_part(path: Path, key: str):
    try:
        part = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(part, dict) or part.get("format") != PART_FORMAT or part.get("key") != key:
        return None
    return part


def _part_key(case_sha, opt_hash):
    return f"{case_sha}:{opt_hash}"


def _rows(part, parameters, laws):
    case = part["case"]
    optimum = part.get("optimum") or {}
    rows = []
    for law in laws:
        m = (part.get("laws") or {}).get(law)
        row = {"case": case["name"], "case_sha256": case["sha256"],
               **{p: case["params"].get(p) for p in parameters},
               "slew_angle_deg": case["slew_angle_deg"], "law": law,
               "optimum_status": optimum.get("status") if optimum else "off",
               "J_star": optimum.get("J") if optimum else None,
               "attempts": part.get("attempts", 1), "seconds": part.get("seconds")}
        if m is None:  # the whole case failed, or this law raised
            law_error = (part.get("law_errors") or {}).get(law)
            row.update(status="error" if law_error else part["status"],
                       message=law_error or part.get("message") or "no result")
        else:
            row.update({k: m.get(k) for k in ("J_M", "err_T_deg", "err_T_next_deg",
                                              "rate_err_T_deg_s", "Jr", "peak_torque")})
            row.update(gap=m.get("gap"), gap_matched=m.get("gap_matched"))
            status, message = m.get("status", "ok"), m.get("message", "")
            if status == "ok" and optimum and optimum.get("status") != "certified":
                status = f"optimum-{optimum.get('status')}"
                message = optimum.get("message") or ""
            row.update(status=status, message=message)
        rows.append(row)
    return rows


def _fmt(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)


def read_results_csv(path, drop=TIMING_COLUMNS):
    """Rows of a results.csv as dicts of strings, without ``#`` comments and timing columns."""
    with open(path, newline="") as fh:
        lines = [line for line in fh if not line.startswith("#")]
    return [{k: v for k, v in row.items() if k not in drop}
            for row in csv.DictReader(lines)]


def _stats(values):
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return None
    return {"n": int(arr.size), "median": float(np.median(arr)),
            "p90": float(np.percentile(arr, 90)), "worst": float(np.max(arr))}


def _bin_label(value, edges):
    if value is None:
        return None
    if edges is None:
        return _fmt(value)
    for lo, hi in zip(edges, edges[1:]):
        if lo <= value < hi or (hi == edges[-1] and value == hi):
            return f"[{lo:g}, {hi:g}{']' if hi == edges[-1] else ')'}"
    return "outside"


def _aggregates(rows, spec, laws, with_optimum):
    metrics = ("gap", "gap_matched") if with_optimum else ("J_M",)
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
            elif column != "all":
                order.sort(key=float)
            entries = []
            for label in order:
                for law in laws:
                    st = _stats(groups[label][law])
                    entries.append({"bin": label, "law": law,
                                    "cases": groups[label]["_count"].get(law, 0),
                                    **(st or {"n": 0, "median": None, "p90": None,
                                              "worst": None})})
            tables.append({"by": column, "metric": metric, "rows": entries})
    return tables


def _markdown(spec, tables, counts, with_optimum):
    lines = [f"# Sweep {spec.name}", ""]
    if spec.description:
        lines += [spec.description, ""]
    lines += [f"{counts['done']} of {counts['total']} cases done"
              f"{'' if counts['done'] == counts['total'] else ' (incomplete)'}; "
              f"{counts['failed']} failed.", ""]
    if not with_optimum:
        lines += ["Optimum off: no gaps; the tables give J_M (N^2 m^2 s).", ""]
    else:
        lines += ["gap = (J_M - J*)/J*; gap_matched against the optimum to the terminal state "
                  "the law reached. Statistics over rows with status ok; `n` of `cases`.", ""]
    for table in tables:
        lines += [f"## {table['metric']} by {table['by']}", "",
                  f"| {'bin' if table['by'] == 'all' else table['by']} | law | n / cases | "
                  "median | p90 | worst |",
                  "|---|---|---|---|---|---|"]
        for r in table["rows"]:
            cell = (lambda v: "" if v is None else f"{v:.6g}")
            lines.append(f"| {r['bin']} | {r['law']} | {r['n']} / {r['cases']} | "
                         f"{cell(r['median'])} | {cell(r['p90'])} | {cell(r['worst'])} |")
        lines.append("")
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------
# The sweep
# ------------------------------------------------------------------------------------------
class _Terminated(KeyboardInterrupt):
    """SIGTERM, turned into an exception so that files are finished and workers stopped."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def run_sweep(spec, out_dir, *, executor=None, progress=None, retry_failed=False,
              cache_dir=None):
    """Run (or resume) a sweep; returns the summary dict (also written to summary.json).

    Parameters
    ----------
    spec : SweepSpec
        From :func:`benchmark.sweep_spec.load_spec`.
    out_dir : path
    executor : LocalExecutor or DaskExecutor, optional
        Default ``LocalExecutor()`` (one process per usable core).
    progress : bool, optional
        Show a tqdm bar; default only when stderr is a terminal.
    retry_failed : bool
        Recompute cases whose part records a failure (exception or worker death).
    cache_dir : path, optional
        Optimum cache directory (``None``: no cache).
    """
    out = Path(out_dir)
    parts_dir = out / "parts"
    parts_dir.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        for stray in glob.glob(str(out / ".*.tmp")) + glob.glob(str(parts_dir / ".*.tmp")):
            try:
                os.unlink(stray)  # left by a kill during an atomic write
            except FileNotFoundError:
                pass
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
    keys = {sc.index: _part_key(sc.case.sha256, opt_hash) for sc in spec.cases}
    parts = {}
    for sc in spec.cases:
        part = _read_part(parts_dir / _part_name(sc.case.sha256, opt_hash), keys[sc.index])
        if part is not None and not (retry_failed and part["status"] in _FAILED):
            parts[sc.index] = part
    todo = [sc for sc in spec.cases if sc.index not in parts]
    crash = os.environ.get(CRASH_ENV) or None
    chunk = _chunk_size(len(todo), getattr(executor, "workers", None) or _core_count(),
                        options)
    tasks = [_Task([(sc.index, sc.case) for sc in todo[i:i + chunk]])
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
        part = {"format": PART_FORMAT, "key": keys[index], "options_hash": opt_hash,
                "case": {"index": index, "name": sc.case.name, "sha256": sc.case.sha256,
                         "params": sc.params,
                         "slew_angle_deg": float(np.degrees(sc.case.slew_angle))},
                "attempts": attempts, **prov}
        if outcome is None:
            part.update(status="worker-died" if "died" in (message or "") else "error",
                        message=message, laws={}, optimum=None, seconds=None)
        else:
            part.update({k: outcome.get(k) for k in ("status", "message", "laws", "optimum",
                                                      "seconds", "law_errors")})
            used, expected = outcome.get("simulator"), options_sim.get("simulator")
            if used is not None and used != expected:  # e.g. a Dask worker without batch.py
                part.update(status="error", laws={},
                            message=f"worker simulated with {used}, the sweep expects "
                                    f"{expected}: install the same slewbench on every worker")
        write_json(parts_dir / _part_name(sc.case.sha256, opt_hash), part)
        parts[index] = json.loads(json.dumps(json_safe(part)))

    show = sys.stderr.isatty() if progress is None else progress
    from tqdm import tqdm

    bar = tqdm(total=len(spec.cases), initial=len(parts), unit="case", disable=not show,
               desc=spec.name, dynamic_ncols=True, smoothing=0.1)
    previous = signal.getsignal(signal.SIGTERM)
    in_main = threading.current_thread() is threading.main_thread()
    if in_main:
        signal.signal(signal.SIGTERM, _on_sigterm)
    failed = sum(p["status"] in _FAILED for p in parts.values())
    results = executor.run(tasks, options, crash)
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
                    failed += outcome["status"] in _FAILED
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
        import solvers.batch  # noqa: F401
    except ImportError:
        return 1
    if options.optimum is not None:
        return 1  # the optimum dominates; per-case tasks keep the progress bar honest
    return max(1, min(64, n_todo // (4 * max(1, workers)) or 1))


def _write_outputs(spec, out, parts, options, opt_hash, prov, executor):
    laws = list(options.laws)
    parameters = list(spec.parameters)
    rows = []
    for index in sorted(parts):
        rows.extend(_rows(parts[index], parameters, laws))
    columns = list(BASE_COLUMNS[:2]) + parameters + list(BASE_COLUMNS[2:])
    comments = [f"slewbench {prov['version']} git {prov['git_commit']}",
                f"sweep {spec.name} spec sha256 {spec.sha256}", f"options sha256 {opt_hash}"]
    write_csv(out / "results.csv", columns, ([row.get(c) for c in columns] for row in rows),
              comments)
    counts = {"total": len(spec.cases), "done": len(parts),
              "failed": sum(p["status"] in _FAILED for p in parts.values())}
    with_optimum = options.optimum is not None
    tables = _aggregates(rows, spec, laws, with_optimum)
    atomic_write_text(out / "aggregate.md", _markdown(spec, tables, counts, with_optimum))
    summary = {
        **prov,
        "sweep": {"name": spec.name, "description": spec.description, "kind": spec.kind,
                  "spec_path": spec.path, "spec_sha256": spec.sha256, "spec": spec.source,
                  "parameters": parameters},
        "options": options.as_dict(), "options_sha256": opt_hash,
        "simulator": simulator_id() if options.optimum is None else
        {"simulator": "solvers.simulate.simulate"},
        "executor": executor.describe(),
        "complete": counts["done"] == counts["total"], **counts,
        "failures": [{"case": p["case"]["name"], "case_sha256": p["case"]["sha256"],
                      "status": p["status"], "message": p.get("message")}
                     for _, p in sorted(parts.items()) if p["status"] in _FAILED],
        "aggregates": tables,
    }
    write_json(out / "summary.json", summary)
    return summary


# ------------------------------------------------------------------------------------------
# Command line
# ------------------------------------------------------------------------------------------
def add_parser(subparsers, add_common=None):
    """Register ``slewbench sweep`` (laws and solver options come from the spec file)."""
    p = subparsers.add_parser(
        "sweep", help="run a grid or random family of cases in parallel (resumable)",
        description="Run the cases of a sweep spec (TOML; see cases/sweeps/) and write "
                    "results.csv, summary.json and aggregate.md under --out. Rerun the same "
                    "command to resume an interrupted sweep.")
    p.add_argument("spec", help="sweep spec file (TOML)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the usable core count)")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster: tcp://host:port, or 'local' for a LocalCluster")
    p.add_argument("--retry-failed", action="store_true",
                   help="recompute cases whose stored result is a failure")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--cache-dir", default=None,
                   help="directory of the optimum cache (default ~/.cache/slewbench/optima)")
    p.add_argument("--no-cache", action="store_true", help="always solve the optimum anew")
    p.set_defaults(func=_cmd_sweep)
    return p


def _cmd_sweep(args):
    from .cli import _default_cache_dir
    from .sweep_spec import load_spec

    if args.workers is not None and args.workers < 1:
        raise InputError("must be >= 1", field="--workers")
    spec = load_spec(args.spec)
    if args.dask:
        executor = DaskExecutor(args.dask, workers=args.workers)
    else:
        executor = LocalExecutor(args.workers)
    cache_dir = None if args.no_cache else (args.cache_dir or _default_cache_dir())
    try:
        summary = run_sweep(spec, args.out, executor=executor,
                            progress=False if args.no_progress else None,
                            retry_failed=args.retry_failed, cache_dir=cache_dir)
    except _Terminated:
        print("terminated", file=sys.stderr)
        return 143
    print(f"{summary['done']} of {summary['total']} cases, {summary['failed']} failed; wrote "
          f"{Path(args.out) / 'results.csv'}, summary.json, aggregate.md", file=sys.stderr)
    return 0
