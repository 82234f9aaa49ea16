"""``slewbench robustness``: the laws when they do not know the body exactly (seeded draws).

    slewbench robustness paper-1 paper-3 --laws lagrange,osculating,osculating-fd \\
        --inertia-error 0,0.02,0.05,0.1 --noise-arcsec 10 --draws 256 --seed 1 --out DIR

Every draw keeps the case's body as the **truth** (what both simulators integrate and what the
certified optimum is solved for, once per case, shared by every draw) and gives the laws a
**model** of it (:mod:`solvers.core.case`, *Truth and model*) drawn with the 1-sigma errors
``--inertia-error`` (relative; principal moments and axes), ``--bias-error`` (N m s),
the truth's actuator error ``--actuator-scale`` (relative) and
``--actuator-misalignment-deg``, and the star-tracker noise ``--noise-arcsec`` of the loop.
How each draw is made, exactly: :mod:`benchmark.studies.uncertainty`. ``--inertia-error`` takes a
comma-separated list: one **level** per value, the other errors the same, the same draws
(common random numbers) at every level, for every law and every case.

Per (case, level, law) the study reports, over its ``N`` draws:

* ``completion``: the share of draws that completed the slew (:mod:`solvers.core.completion`:
  within 0.1 deg of qT and 0.1 deg/s of wT at T, against the **true** target);
* ``gap = (J_M - J*)/J*`` against the true body's certified optimum and ``gap_matched``
  against the optimum to the terminal state the draw reached (re-solved per draw,
  :func:`solvers.optimal_control.optimum_sensitivity.resolve_J`, as the noise study does;
  ``--no-matched-gap`` skips it): their median, 90th and 99th percentiles (numpy's linear
  interpolation) and worst (largest) over the **completed** draws, the rule of the
  leaderboard (a law that misses the target spends less than J* and must not win by it);
* ``gap_all``: the gap over every draw that ended (status ok), completed or not (what a law
  that never completes a case spends: paper-3's Lagrange law misses the target rate by
  0.39 deg/s with an exact model);
* ``err_T_deg``, ``rate_err_T_deg_s`` (terminal attitude and rate errors) and
  ``peak_torque`` (N m): the same statistics over every draw that ended.

A level without any error is the nominal case, the same for every draw: it runs once (its
row has ``draws = 1``), the reference the other levels degrade from.

Draws run batched: the draws of one (case, level, law) are split into parts of
:data:`DRAWS_PER_PART`, each one batch of :func:`solvers.simulators.batch.simulate_batch`
(every batch member its own model, actuator error and noise stream), on local worker
processes or a Dask cluster (the executors of :mod:`benchmark.sweep`). Each part is stored as
it completes (``DIR/parts/``, atomically): a rerun of the same command resumes, and the part
boundaries do not depend on the number of workers, so the numbers do not either. The same
seed gives the same numbers.

Output (atomically written, with the code version, the case hashes and every setting):
``DIR/robustness.md``, ``robustness.csv`` (one row per case, level and law),
``robustness.json`` (the rows and every setting), ``robustness_draws.json`` (every draw's
metrics and perturbation, compact) and a figure per case,
``robustness_<case>.png`` (box plots of the gap and the terminal errors per law and level).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from ..errors import InputError, exception_text

__all__ = ["add_parser", "run_robustness", "run_parts", "evaluate_part", "statistics",
           "robustness_markdown", "robustness_figure", "DRAWS_PER_PART", "METRICS", "STATS",
           "OUTPUT_FILES", "DEFAULT_LAWS"]

#: Draws per part (one batch of the batched simulator, the unit of resumption).
DRAWS_PER_PART = 128
#: The laws of the study by default.
DEFAULT_LAWS = "lagrange,osculating,osculating-fd"
#: Per-draw metrics with statistics: the gaps over completed draws, the rest over ok draws.
METRICS = ("gap", "gap_matched", "gap_all", "err_T_deg", "rate_err_T_deg_s", "peak_torque")
GAP_METRICS = ("gap", "gap_matched")
STATS = ("median", "p90", "p99", "worst")
PART_FORMAT = "slewbench-robustness-part/1"
OUTPUT_FILES = ("robustness.md", "robustness.csv", "robustness.json", "robustness_draws.json")
_RECORD_KEYS = ("J_M", "J_matched", "err_T_deg", "err_T_next_deg", "rate_err_T_deg_s",
                "peak_torque", "saturated_fraction")


# ---------------------------------------------------------------------------------------------
# statistics
# ---------------------------------------------------------------------------------------------
def statistics(values) -> dict:
    """``{"n", "median", "p90", "p99", "worst"}`` of the finite values (``None`` entries
    without any): numpy's linear-interpolation percentiles and the largest value."""
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return {"n": 0, **{k: None for k in STATS}}
    return {"n": int(arr.size), "median": float(np.median(arr)),
            "p90": float(np.percentile(arr, 90)), "p99": float(np.percentile(arr, 99)),
            "worst": float(np.max(arr))}


# ---------------------------------------------------------------------------------------------
# the worker: one part (a batch of draws of one law)
# ---------------------------------------------------------------------------------------------
_PERTURBED = {}  # (case sha, uncertainty, seed, draw) -> perturbed Case, per worker process
_PERTURBED_MAX = 4096


def _perturbed(case, level, seed, perturbation):
    from .uncertainty import perturbed_case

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

    from ..io import json_safe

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
    for key in _RECORD_KEYS:
        record[key] = getattr(result, key, None) if ok else None
    if ok and optimum is not None:
        from solvers.optimal_control.optimum_sensitivity import resolve_J

        try:
            record["J_matched"] = float(resolve_J(truth, optimum,
                                                  terminal=(result.q_T, result.w_T)))
        except RuntimeError:
            record["matched_failed"] = True
    return record


# ---------------------------------------------------------------------------------------------
# the part engine (shared with the robust leaderboard)
# ---------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Part:
    """One unit of work and of resumption: a batch of draws of one law.

    Attributes
    ----------
    key : str
        SHA-256 of everything its numbers depend on (:func:`part_key`).
    label : dict
        What it is, for the part file and the aggregation (law, level, cases, draws).
    payload : dict
        What :func:`evaluate_part` needs.
    """

    key: str
    label: dict
    payload: dict

    @property
    def size(self) -> int:
        """Draws in the part."""
        return len(self.payload["units"])


def part_key(law, level, seed, units, cases, simulation, optima) -> str:
    """The key of a part: law spec, level, seed, the (case hash, draw) units, the simulation
    options, the matched-gap optima (status, J, sign), the code version and the simulator."""
    from solvers import __version__

    from ..io import json_safe
    from ..sweep.worker import simulator_id

    spec = {"format": PART_FORMAT, "law": law.as_dict(), "level": level, "seed": seed,
            "units": [[cases[c].sha256, p.draw] for c, p in units],
            "simulation": simulation.as_dict(),
            "optima": [None if o is None else [o.status, float(f"{o.J:.12g}"), o.sign]
                       for o in optima],
            "version": __version__, "simulator": simulator_id()}
    return hashlib.sha256(json.dumps(json_safe(spec), sort_keys=True).encode()).hexdigest()


def _part_path(parts_dir, key):
    return Path(parts_dir) / f"{key[:24]}.json"


def _read_part(path, key):
    try:
        part = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(part, dict) or part.get("format") != PART_FORMAT or part.get("key") != key:
        return None
    return part


class _Terminated(KeyboardInterrupt):
    """SIGTERM as an exception: the parts in hand are stored and the workers stopped."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def _lock(out):
    import fcntl

    handle = open(out / ".lock", "a")
    try:
        fcntl.lockf(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise InputError(f"another run is writing to {out}", field="--out") from None
    return handle


def run_parts(parts, out_dir, *, executor=None, progress=None, retry_failed=False,
              desc="robustness"):
    """Run (or resume) ``parts``; returns ``{key: part record}`` of every stored part.

    Parameters
    ----------
    parts : list of Part
    out_dir : path
        Holds ``parts/`` (one JSON file per completed part) and the lock ``.lock``.
    executor : LocalExecutor or DaskExecutor, optional
        Where parts run (their ``evaluate`` is replaced by :func:`evaluate_part`); default
        one local process per usable core.
    progress : bool, optional
        A tqdm bar over draws on stderr (None: only when stderr is a terminal).
    retry_failed : bool
        Run again the parts stored as failed.
    desc : str
        The bar's label.

    Returns
    -------
    dict
        Part key -> the stored part (``status`` ``"done"`` or ``"error"``, ``records``).
    """
    from tqdm import tqdm

    from ..io import json_safe, provenance, write_json
    from ..sweep.executors import LocalExecutor, Task
    from ..sweep.parts import remove_stray_temporaries

    out = Path(out_dir)
    parts_dir = out / "parts"
    parts_dir.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    executor = executor or LocalExecutor()
    executor.evaluate = evaluate_part
    stored, todo = {}, []
    prov = provenance()
    try:
        remove_stray_temporaries(out)
        for part in parts:
            record = _read_part(_part_path(parts_dir, part.key), part.key)
            if record is not None and not (retry_failed and record["status"] != "done"):
                stored[part.key] = record
            else:
                todo.append(part)
        by_index = dict(enumerate(todo))
        show = sys.stderr.isatty() if progress is None else bool(progress)
        bar = tqdm(total=sum(p.size for p in parts), initial=sum(p.size for p in parts
                                                                  if p.key in stored),
                   unit="draw", desc=desc, disable=not show, dynamic_ncols=True,
                   smoothing=0.1, file=sys.stderr)
        previous = signal.getsignal(signal.SIGTERM)
        in_main = threading.current_thread() is threading.main_thread()
        if in_main:
            signal.signal(signal.SIGTERM, _on_sigterm)
        results = executor.run([Task([(i, p.payload)]) for i, p in by_index.items()], None)
        try:
            for task, outcomes, message in results:
                for (i, _), outcome in zip(task.items, outcomes or [None] * len(task.items)):
                    part = by_index[i]
                    if outcome is None:
                        outcome = {"status": "error", "message": message, "records": [],
                                   "seconds": None}
                    record = {"format": PART_FORMAT, "key": part.key, **part.label,
                              "status": outcome["status"], "message": outcome["message"],
                              "seconds": outcome["seconds"], "attempts": task.attempt + 1,
                              **prov, "records": outcome["records"]}
                    write_json(_part_path(parts_dir, part.key), record)
                    stored[part.key] = json.loads(json.dumps(json_safe(record)))
                    bar.update(part.size)
        finally:
            if hasattr(results, "close"):
                results.close()
            executor.close()
            bar.close()
            if in_main:
                signal.signal(signal.SIGTERM, previous)
    finally:
        lock.close()
    return stored


# ---------------------------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------------------------
def _check_cases(cases):
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise InputError(f"case names must be unique, got {names}", field="cases")
    for c in cases:
        if c.model is not None or c.actuator_error is not None:
            raise InputError(f"{c.name} has a [model] or an actuator error: the study draws "
                             "them itself around [body]; remove them from the case file",
                             field="cases")


def _optima(cases, optimum_options, cache_dir, matched_gap):
    """Per case ``(optimum or None, J* or None)``: the certified optimum of the truth."""
    out = []
    for case in cases:
        if optimum_options is None:
            out.append((None, None))
            continue
        from ..optimum_cache import cached_optimum

        print(f"optimum of {case.name} ...", file=sys.stderr, flush=True)
        optimum = cached_optimum(case, optimum_options, cache_dir)
        certified = optimum.status == "certified"
        out.append((optimum if (certified and matched_gap) else None,
                    optimum.J if certified else None))
    return out


def plan_parts(cases, laws, levels, draws, seed, simulation, optima, group=None,
               per_part=None):
    """The parts of a study: per law and level, the draws of each group of cases in chunks.

    Parameters
    ----------
    cases : list of Case
        The truths.
    laws : sequence of LawSpec
    levels : list of Uncertainty
    draws : int
        Draws per case and level (one for a level without any error: the nominal case,
        deterministic).
    seed : int
        The study's seed.
    simulation : SimulationOptions
        Integrator options (the noise of each level replaces its ``noise_arcsec``).
    optima : list
        Per case the optimum for the matched gap, or None.
    group : callable, optional
        ``group(case) -> key``: cases of one key share parts (the robust leaderboard groups by
        duration and sample period); default each case alone.
    per_part : int, optional
        Draws per part (default :data:`DRAWS_PER_PART`).

    Returns
    -------
    parts : list of Part
        In a fixed order: law, level, group, chunk.
    perturbations : dict
        ``(case index, level index) -> [Perturbation, ...]``.
    """
    from .uncertainty import draw_perturbation

    per_part = per_part or DRAWS_PER_PART
    perturbations = {(c, k): [draw_perturbation(case, level, seed, d)
                              for d in range(draws if level.is_random else 1)]
                     for k, level in enumerate(levels) for c, case in enumerate(cases)}
    groups = {}
    for c, case in enumerate(cases):
        groups.setdefault(group(case) if group is not None else c, []).append(c)
    parts = []
    for law in laws:
        for k, level in enumerate(levels):
            sim = dataclasses.replace(simulation, noise_arcsec=level.noise_arcsec)
            for members in groups.values():
                units = [(c, p) for c in members for p in perturbations[(c, k)]]
                for start in range(0, len(units), per_part):
                    chunk = units[start:start + per_part]
                    used = sorted({c for c, _ in chunk})
                    local = {c: i for i, c in enumerate(used)}
                    payload = {"law": law, "simulation": sim, "level": level.as_dict(),
                               "seed": seed, "cases": [cases[c] for c in used],
                               "optima": [optima[c] for c in used],
                               "units": [(local[c], p) for c, p in chunk]}
                    key = part_key(law, level.as_dict(), seed, payload["units"],
                                   payload["cases"], sim, payload["optima"])
                    label = {"law": law.name, "level": k,
                             "units": [[cases[c].name, p.draw] for c, p in chunk]}
                    parts.append(Part(key, label, payload))
    return parts, perturbations


def collect(parts, stored):
    """Per-draw records by ``(case name, level index, law)``, in draw order.

    Parameters
    ----------
    parts : list of Part
    stored : dict
        :func:`run_parts`' result.

    Returns
    -------
    dict
        ``(case, level, law) -> {draw: record}``; a part that failed as a whole gives its
        draws ``status = "error"`` with its message; a part not run yet gives none.
    """
    out = {}
    for part in parts:
        record = stored.get(part.key)
        if record is None:
            continue
        entries = record.get("records") or []
        for j, (case, draw) in enumerate(part.label["units"]):
            rec = (entries[j] if j < len(entries) else
                   {"status": "error", "message": record.get("message") or "no result",
                    "matched_failed": False, **{k: None for k in _RECORD_KEYS}})
            out.setdefault((case, part.label["level"], part.label["law"]), {})[draw] = rec
    return out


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


def run_robustness(cases, laws, out_dir, *, levels, draws, seed=0, optimum_options=None,
                   matched_gap=True, cache_dir=None, executor=None, progress=None,
                   retry_failed=False, figure=True, simulation=None) -> dict:
    """Run (or resume) the study (module docstring); returns robustness.json's content.

    Parameters
    ----------
    cases : list of Case
        The truths (without a model or an actuator error).
    laws : sequence
        LawSpecs, or anything :func:`solvers.laws.resolve_laws` takes.
    out_dir : path
        Output directory (created).
    levels : list of Uncertainty
        One level per entry (:class:`benchmark.studies.uncertainty.Uncertainty`).
    draws : int
        Seeded draws per case and level (>= 1).
    seed : int
        The study's seed (>= 0).
    optimum_options : OptimumOptions, optional
        The certified optimum's options; ``None``: no optimum, no gaps.
    matched_gap : bool
        Re-solve the matched optimum per draw (``gap_matched``).
    cache_dir : path, optional
        Optimum cache (``None``: no cache).
    executor : LocalExecutor or DaskExecutor, optional
        Where the parts run (default one local process per usable core).
    progress : bool, optional
        The progress bar (None: only when stderr is a terminal).
    retry_failed : bool
        Run again the parts stored as failed.
    figure : bool
        Write the figure per case.
    simulation : SimulationOptions, optional
        Integrator options (default ones; each level's noise replaces ``noise_arcsec``).

    Returns
    -------
    dict
    """
    from solvers.core.completion import completion_rule
    from solvers.core.gap import cost_floor
    from solvers.laws import resolve_laws
    from solvers.simulators.loop import SimulationOptions

    from ..io import provenance
    from ..sweep.executors import LocalExecutor

    if isinstance(draws, bool) or not isinstance(draws, int) or draws < 1:
        raise InputError(f"must be an integer >= 1, got {draws!r}", field="--draws")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"must be an integer >= 0, got {seed!r}", field="--seed")
    if not levels:
        raise InputError("no error level given", field="--inertia-error")
    cases = list(cases)
    _check_cases(cases)
    laws = resolve_laws(laws)
    simulation = simulation or SimulationOptions()
    solved = _optima(cases, optimum_options, cache_dir, matched_gap)
    optima = [o for o, _ in solved]
    parts, perturbations = plan_parts(cases, laws, levels, draws, seed, simulation, optima)
    executor = executor or LocalExecutor()
    described = executor.describe()
    stored = run_parts(parts, out_dir, executor=executor, progress=progress,
                       retry_failed=retry_failed)
    records = collect(parts, stored)
    rows, draws_data = [], {}
    for c, case in enumerate(cases):
        J_star, floor = solved[c][1], cost_floor(case.inertia, case.duration)
        for k, level in enumerate(levels):
            for law in laws:
                got = records.get((case.name, k, law.name), {})
                n = draws if level.is_random else 1  # the nominal level is deterministic
                if len(got) < n:
                    continue  # not finished (an interrupted run): no row yet
                row, per = summarize_draws([got[d] for d in range(n)], J_star, floor)
                rows.append({"case": case.name, "level": k, "label": level.label,
                             **level.as_dict(), "law": law.name, "J_star": J_star, **row})
                draws_data[f"{case.name}/{k}/{law.name}"] = per
    from .uncertainty import describe

    study = {
        **provenance(),
        "cases": [{"name": case.name, "sha256": case.sha256, "J_star": solved[c][1],
                   "J_floor": cost_floor(case.inertia, case.duration),
                   "optimum_status": None if optimum_options is None else (
                       "certified" if solved[c][1] is not None else "not certified")}
                  for c, case in enumerate(cases)],
        "laws": [law.as_dict() for law in laws],
        "levels": [{"level": k, "label": lv.label, **lv.as_dict()}
                   for k, lv in enumerate(levels)],
        "draws": draws, "seed": seed, "noise_seeds": [seed, seed + draws - 1],
        "draws_per_part": DRAWS_PER_PART,
        "matched_gap": bool(matched_gap and optimum_options is not None),
        "matched_method": "re-solve per draw (resolve_J: the optimum's LGR NLP on its "
                          "certification mesh, same sign, warm-started from the optimum)",
        "simulation": simulation.as_dict(),
        "optimum_options": None if optimum_options is None else optimum_options.as_dict(),
        "completion_rule": completion_rule(),
        "statistics": "gap, gap_matched over completed draws; gap_all, err_T_deg, "
                      "rate_err_T_deg_s, peak_torque over ok draws (every draw that ended); "
                      "median, p90, p99 (numpy linear), worst = largest",
        "executor": described,
        "complete": len(rows) == len(cases) * len(levels) * len(laws),
        "rows": rows,
        "draws_data": draws_data,
        "perturbations": {f"{case.name}/{k}": [describe(case, p) for p in
                                               perturbations[(c, k)]]
                          for c, case in enumerate(cases) for k in range(len(levels))},
    }
    write_robustness(study, out_dir, figure=figure)
    return study


# ---------------------------------------------------------------------------------------------
# output
# ---------------------------------------------------------------------------------------------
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
    from ..report.figures import save_png
    from ..io import atomic_write_text, json_safe, write_csv, write_json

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
    comments = [f"slewbench {study['version']} git {study['git_commit']}",
                "cases " + ", ".join(f"{c['name']} sha256 {c['sha256']}"
                                     for c in study["cases"]),
                f"draws {study['draws']} seed {study['seed']}",
                f"statistics: {study['statistics']}; gaps as fractions"]
    write_csv(out / "robustness.csv", columns, table, comments)
    atomic_write_text(out / "robustness.md", robustness_markdown(study))
    # every draw's metrics and perturbation, compact (a few MB indented)
    per_draw = {k: study[k] for k in _PER_DRAW}
    atomic_write_text(out / "robustness_draws.json",
                      json.dumps(json_safe({**{k: study[k] for k in ("version", "git_commit",
                                                                    "draws", "seed")},
                                            **per_draw}), separators=(",", ":")) + "\n")
    summary = {k: v for k, v in study.items() if k not in _PER_DRAW}
    summary["per_draw_file"] = "robustness_draws.json"
    return write_json(out / "robustness.json", summary)


_PER_DRAW = ("draws_data", "perturbations")


# ---------------------------------------------------------------------------------------------
# command line
# ---------------------------------------------------------------------------------------------
def _float_list(text, field):
    try:
        values = [float(v) for v in str(text).split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{text!r}: expected comma-separated numbers", field=field) from None
    if not values:
        raise InputError("no value given", field=field)
    return values


def add_parser(subparsers, add_common=None):
    """Register ``slewbench robustness``."""
    from ..cli.options import add_law_options
    from ..sweep.command import add_execution_arguments

    p = subparsers.add_parser(
        "robustness", help="seeded draws of model errors (inertia, bias, actuator, noise): "
                           "the laws' gap, completion and terminal errors",
        description="Give the laws a model of each case's body drawn with the given 1-sigma "
                    "errors (the body stays the truth the simulators integrate and the "
                    "optimum is solved for) and write robustness.md, .csv, .json and a figure "
                    "per case under --out: per law and error level the completion and the "
                    "median, p90, p99 and worst gap, gap_matched, terminal errors and peak "
                    "torque. Rerun the same command to resume.")
    p.add_argument("cases", nargs="+", help="case names (cases/<name>.toml) or case files")
    add_law_options(p, DEFAULT_LAWS)
    p.add_argument("--draws", type=int, default=64, help="seeded draws per case and level")
    p.add_argument("--seed", type=int, default=0,
                   help="the study's seed (draw d: generator [seed, d], noise seed seed + d)")
    p.add_argument("--out", default="results/robustness-run", help="output directory")
    p.add_argument("--inertia-error", default="0.05", metavar="F[,F...]",
                   help="relative inertia error, 1 sigma: the rms relative error of the "
                        "principal moments (drawn through the mass distribution, so every "
                        "draw is a body) and, in rad, per axis of the principal axes' "
                        "rotation; a comma-separated list gives one level each")
    p.add_argument("--bias-error", type=float, default=0.0,
                   help="momentum-bias error, N m s per body axis (1 sigma)")
    p.add_argument("--actuator-scale", type=float, default=0.0,
                   help="actuator scale-factor error per axis, relative (1 sigma)")
    p.add_argument("--actuator-misalignment-deg", type=float, default=0.0,
                   help="actuator misalignment, deg per axis of its rotation vector (1 sigma)")
    p.add_argument("--noise-arcsec", type=float, default=0.0,
                   help="star-tracker attitude noise per axis, arcsec (1 sigma)")
    p.add_argument("--no-optimum", action="store_true",
                   help="no certified optimum: no gaps (completion and terminal errors only)")
    p.add_argument("--no-matched-gap", action="store_true",
                   help="skip the matched optimum per draw (gap_matched)")
    p.add_argument("--max-solve-seconds", type=float, default=None,
                   help="wall-time limit of each IPOPT solve of the optimum, s")
    add_execution_arguments(p)
    p.set_defaults(func=_cmd_robustness)
    return p


def levels_from_args(args):
    """The error levels of parsed options: one per ``--inertia-error`` value.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    list of Uncertainty
    """
    from .uncertainty import Uncertainty

    return [Uncertainty(inertia_error=f, bias_error=args.bias_error,
                        actuator_scale=args.actuator_scale,
                        actuator_misalignment_deg=args.actuator_misalignment_deg,
                        noise_arcsec=args.noise_arcsec)
            for f in _float_list(args.inertia_error, "--inertia-error")]


def _cmd_robustness(args):
    from ..cases.casefile import load_case, resolve_case
    from ..cli.options import parse_laws
    from ..sweep.command import executor_from_args

    cases = [load_case(resolve_case(arg)) for arg in args.cases]
    laws = parse_laws(args.laws, args.law_option)
    levels = levels_from_args(args)
    optimum = None
    if not args.no_optimum:
        from solvers.optimal_control.optimum import OptimumOptions

        kwargs = {}
        if args.max_solve_seconds is not None:
            if not args.max_solve_seconds > 0:
                raise InputError("must be > 0", field="--max-solve-seconds")
            kwargs["max_solve_seconds"] = args.max_solve_seconds
        optimum = OptimumOptions(**kwargs)
    executor, cache_dir = executor_from_args(args)
    try:
        study = run_robustness(cases, laws, args.out, levels=levels, draws=args.draws,
                               seed=args.seed, optimum_options=optimum,
                               matched_gap=not args.no_matched_gap, cache_dir=cache_dir,
                               executor=executor,
                               progress=False if args.no_progress else None,
                               retry_failed=args.retry_failed)
    except _Terminated:
        print("terminated", file=sys.stderr)
        return 143
    print(_summary_text(study))
    names = list(OUTPUT_FILES) + list(study["figures"].values())
    print("wrote " + ", ".join(str(Path(args.out) / n) for n in names))
    return 0


def _summary_text(study) -> str:
    lines = ["| case | level | law | completed | gap p90 | gap_matched p90 | err_T p90 [deg] |",
             "|---|---|---|---:|---:|---:|---:|"]
    for r in study["rows"]:
        lines.append(f"| {r['case']} | {r['label']} | {r['law']} | "
                     f"{r['completed']}/{r['draws']} | {_pct(r['gap']['p90'])} | "
                     f"{_pct(r['gap_matched']['p90'])} | {_sci(r['err_T_deg']['p90'])} |")
    return "\n".join(lines)
