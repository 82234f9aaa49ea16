"""The robustness study itself: the truths' optima, the parts, the rows (package docstring)."""

from __future__ import annotations

import sys

from ...errors import InputError

__all__ = ["DEFAULT_LAWS", "run_robustness"]

#: The laws of the study by default.
DEFAULT_LAWS = "lagrange,osculating,osculating-fd"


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
        from ...optimum_cache import cached_optimum

        print(f"optimum of {case.name} ...", file=sys.stderr, flush=True)
        optimum = cached_optimum(case, optimum_options, cache_dir)
        certified = optimum.status == "certified"
        out.append((optimum if (certified and matched_gap) else None,
                    optimum.J if certified else None))
    return out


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

    from ...io import provenance
    from ...sweep.executors import LocalExecutor
    from .parts import DRAWS_PER_PART, collect, plan_parts, run_parts
    from .metrics import summarize_draws
    from .report import write_robustness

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
    from ..uncertainty import describe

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
