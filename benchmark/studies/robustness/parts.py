"""The part engine of the robustness study, shared with the robust leaderboard.

A :class:`Part` is one unit of work and of resumption (a batch of draws of one law);
:func:`plan_parts` cuts a study into parts, :func:`run_parts` runs (or resumes) them on an
executor, storing each as it completes, and :func:`collect` turns the stored parts into
per-draw records.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import signal
import sys
import threading
from pathlib import Path

from ...errors import InputError
from ...sweep.orchestrate import Terminated
from .metrics import RECORD_KEYS
from .worker import evaluate_part

__all__ = ["DRAWS_PER_PART", "PART_FORMAT", "Part", "part_key", "plan_parts", "run_parts",
           "collect"]

#: Draws per part (one batch of the batched simulator, the unit of resumption).
DRAWS_PER_PART = 128
#: The format tag of a stored part file.
PART_FORMAT = "slewbench-robustness-part/1"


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

    from ...io import json_safe
    from ...sweep.worker import simulator_id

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


def _on_sigterm(signum, frame):
    raise Terminated()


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

    from ...io import json_safe, provenance, write_json
    from ...sweep.executors import LocalExecutor, Task
    from ...sweep.parts import remove_stray_temporaries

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
    from ..uncertainty import draw_perturbation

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
                    "matched_failed": False, **{k: None for k in RECORD_KEYS}})
            out.setdefault((case, part.label["level"], part.label["law"]), {})[draw] = rec
    return out
