"""Performance benchmark: ``slewbench bench`` / ``python -m benchmark.perf``.

Baseline and candidate run in the same process, one after the other, on the same inputs, and
a target counts only if both gave the same answer (the ``max rel diff`` of every line):

``batched_simulator``
    The per-case reference :func:`solvers.simulators.simulate.simulate` (DOP853, rtol 1e-10, atol 1e-12)
    against :func:`solvers.simulators.batch.simulate_batch` on seeded random cases
    (:func:`benchmark.random_cases.random_cases`, T = 180 s, dt = 1 s), both laws. The
    reference is timed on the first ``ref_cases`` cases and scaled per case; the batch runs all
    of them. Target: >= 100x per case, max relative J_M difference < 1e-8.
``optimum_built_once``
    :func:`solvers.optimal_control.optimum.solve_optimum` (LGR NLP built once per mesh with parameters; caches
    cleared first so its build time is included) against
    :func:`benchmark.optimum_baseline.solve_optimum_baseline` (``casadi.Opti`` rebuilt per solve,
    MX, constants) on paper case 3, default :class:`~solvers.optimal_control.optimum.OptimumOptions`. Target:
    >= 5x, equal J* to 1e-9. Reports IPOPT iterations and the split of the wall time between
    building, NLP function evaluations (CasADi's ``t_wall_nlp_*`` statistics) and the rest of
    the solve (IPOPT's own work, mostly the MUMPS linear algebra, plus solver setup).
``scaling_mesh``, ``scaling_cases``, ``scaling_workers``
    IPOPT solve time against the LGR mesh size N (fitted exponent), batched-sweep wall time
    against the number of cases (fitted exponent, 1 = linear) and against 1 and 2 worker
    processes (speed-up and parallel efficiency).
``sweep_optimum``, ``sweep_optimum_family_only``
    A seeded family of 100 random cases (own optimum and the matched optimum of each law):
    per-case :func:`solvers.optimal_control.optimum.solve_optimum` with the previous
    release's IPOPT settings (:data:`RELEASE_SOLVER_SETTINGS`) against
    :func:`solvers.optimal_control.optimum.solve_optimum_family` in one run. Target: >= 4x, every J* equal to
    1e-9, every status certified. The second line compares the family path with the per-case
    path at this release's settings, the part of the speed-up the family path alone gives.
``noise_study``
    The noise study (:mod:`benchmark.noise_study`, no optimum) on paper case 1 at 10 arcsec:
    ``noise_draws`` seeded draws per law (lagrange, osculating-fd, osculating) as one batch,
    against the per-case reference path (:func:`solvers.simulators.simulate.simulate`, rtol
    1e-10, one draw at a time, the path of :func:`benchmark.sensitivity.run_study`) on the
    first ``noise_ref_draws`` draws (same seeds), scaled per draw. Target: >= 100x per draw,
    max relative J_M difference < 1e-8.
``contract_checks``
    The batched simulator with the law contract's checks (:class:`solvers.simulators.loop.
    GuardedLaw`) against the same loop without them, on 64 seeded random cases per law,
    best of three alternating runs, J_M bit-identical; and the cost of each check per call.
    Target: at most 5 % slower.
``robustness``
    The robustness study (:mod:`benchmark.robustness`) of ``robustness_case`` (paper-1) with
    lagrange, osculating and osculating-fd, ``robustness_draws`` seeded draws at 5 % inertia
    error and 10 arcsec noise, with the certified optimum and the matched gap per draw: the
    batched study on ``robustness_workers`` local processes (draws in batches of
    :data:`benchmark.robustness.DRAWS_PER_PART`, wall time from start to written tables, the
    optimum read from the cache, solved first if missing) against the same work one draw at
    a time in one process (each draw alone through the batched simulator and its matched
    re-solve) on the first ``robustness_ref_draws`` draws, scaled to all. Target: the batched
    study in under 120 s, J_M of the common draws equal to 1e-8.
``memory``
    Peak RSS of a 1,000-case batched run of both laws in a fresh subprocess (``VmHWM`` from
    ``/proc/self/status``; ``resource.getrusage`` is the fallback, but its ``ru_maxrss``
    survives ``execve`` and would report the parent's peak); target < 1 GiB.

Every figure is printed as one line and written with machine information and provenance to
``results/perf.json`` (atomic write). ``--quick`` uses small sizes (a smoke test; ratios are
not meaningful). Timing is wall-clock (``time.perf_counter``) on whatever else the machine is
doing: the file records the CPU count and load average.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

__all__ = ["run_benchmark", "add_parser", "main"]

DEFAULT_OUT = "results/perf.json"

FULL = dict(sim_cases=256, ref_cases=16, duration=180.0, mesh_sizes=(10, 20, 40, 80),
            sweep_sizes=(64, 128, 256, 512), worker_cases=(256, 1024), memory_cases=1000,
            optimum_case="paper-3", optimum_options={}, family_cases=100, family_seed=11,
            noise_draws=64, noise_ref_draws=2, contract_cases=64, contract_repeats=3,
            contract_calls=2000, robustness_case="paper-1",
            robustness_draws=256, robustness_ref_draws=4, robustness_workers=2,
            robustness_optimum=True, nmpc_case="paper-3", nmpc_intervals=10, nmpc_cold_updates=20)
QUICK = dict(sim_cases=16, ref_cases=2, duration=20.0, mesh_sizes=(5, 10), sweep_sizes=(8, 16),
             worker_cases=(16,), memory_cases=50, optimum_case="paper-3",
             optimum_options=dict(mesh_intervals=10, windings=(0,), max_refinements=1,
                                  hs_intervals=40, mesh_tol=1e-3, second_tol=1e-3),
             family_cases=4, family_seed=11, noise_draws=4, noise_ref_draws=1,
             contract_cases=4, contract_repeats=1, contract_calls=50, robustness_case="paper-1",
             robustness_draws=4, robustness_ref_draws=1, robustness_workers=1,
             robustness_optimum=False, nmpc_case="paper-3",
             nmpc_intervals=6, nmpc_cold_updates=3)


def _machine() -> dict:
    import casadi
    import scipy

    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "casadi": casadi.__version__,
    }


def _line(name, ratio, baseline, candidate, diff, note=""):
    text = (f"{name}: ratio={ratio:.1f} (baseline {baseline:.3g}s, candidate {candidate:.3g}s, "
            f"max rel diff {diff:.2e})")
    return text + (f" [{note}]" if note else "")


def _fit_exponent(x, y) -> float:
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])


# ---------------------------------------------------------------------------------------------
# batched simulator
# ---------------------------------------------------------------------------------------------
def bench_simulator(cfg, emit):
    from solvers.simulators.batch import simulate_batch
    from solvers.simulators.simulate import SimulationOptions, simulate

    from .random_cases import random_cases

    n, n_ref = cfg["sim_cases"], cfg["ref_cases"]
    cases = random_cases(n, seed=0, duration=cfg["duration"], sample_period=1.0)
    ref_options = SimulationOptions(rtol=1e-10, atol=1e-12)
    rows, totals = {}, {"baseline": 0.0, "candidate": 0.0, "diff": 0.0}
    for law in ("lagrange", "osculating"):
        t0 = time.perf_counter()
        refs = [simulate(c, law, ref_options) for c in cases[:n_ref]]
        ref_per_case = (time.perf_counter() - t0) / n_ref
        t0 = time.perf_counter()
        batched = simulate_batch(cases, law)
        batch_per_case = (time.perf_counter() - t0) / n
        ok = [(r, b) for r, b in zip(refs, batched) if r.status == "ok" and b.status == "ok"]
        diff = max(abs(b.J_M - r.J_M) / abs(r.J_M) for r, b in ok)
        status_match = all(r.status == b.status for r, b in zip(refs, batched))
        rows[law] = dict(baseline_seconds_per_case=ref_per_case,
                         candidate_seconds_per_case=batch_per_case,
                         ratio=ref_per_case / batch_per_case, max_rel_diff_J_M=diff,
                         max_abs_diff_err_T_deg=max(abs(b.err_T_deg - r.err_T_deg) for r, b in ok),
                         status_match=status_match,
                         diverged=sum(b.status != "ok" for b in batched))
        totals["baseline"] += ref_per_case
        totals["candidate"] += batch_per_case
        totals["diff"] = max(totals["diff"], diff)
        emit(dict(name=f"batched_simulator[{law}]", **rows[law]),
             _line(f"batched_simulator[{law}]", rows[law]["ratio"], ref_per_case,
                   batch_per_case, diff, "per case"))
    ratio = totals["baseline"] / totals["candidate"]
    note = (f"per case, both laws; reference timed on {n_ref} of {n} cases and scaled, "
            f"batch on all {n}")
    passed = ratio >= 100 and totals["diff"] < 1e-8
    emit(dict(name="batched_simulator", ratio=ratio, baseline_seconds=totals["baseline"],
              candidate_seconds=totals["candidate"], max_rel_diff=totals["diff"],
              target="ratio >= 100, max rel diff J_M < 1e-8", passed=passed, n_cases=n,
              n_reference_cases=n_ref, duration=cfg["duration"], sample_period=1.0,
              reference_options=ref_options.as_dict(), laws=rows, note=note),
         _line("batched_simulator", ratio, totals["baseline"], totals["candidate"],
               totals["diff"], note))


# ---------------------------------------------------------------------------------------------
# the law contract's checks: what they cost the batched simulator
# ---------------------------------------------------------------------------------------------
def _unchecked_class():
    """``GuardedLaw`` with its checks removed: every method hands the law's output straight on.

    The baseline of :func:`bench_contract_checks`: the same wrapper and loop, without the
    shape, dtype, order and finiteness checks (and without the CPU clock)."""
    from solvers.simulators.loop import GuardedLaw

    class Unchecked(GuardedLaw):
        def __init__(self, law, n, duration, timed=False):
            super().__init__(law, n, duration, timed=False)

        def not_applicable(self):
            return self.law.not_applicable()

        def update_times(self):
            return np.asarray(self.law.update_times(), dtype=float)

        def update(self, t, q_measured, w_measured=None):
            return self.law.update(t, q_measured, w_measured)

        def command(self, t, q, w):
            return self.law.command(t, q, w)

        def feedforward(self, times):
            return self.law.feedforward(times)

    return Unchecked


def _timed_batch(cases, law, checked, repeats):
    import solvers.simulators.loop as loop
    from solvers.simulators.batch import simulate_batch

    guarded = loop.GuardedLaw
    best, results = np.inf, None
    for _ in range(repeats):
        if not checked:
            loop.GuardedLaw = _unchecked_class()
        try:
            t0 = time.perf_counter()
            results = simulate_batch(cases, law)
            best = min(best, time.perf_counter() - t0)
        finally:
            loop.GuardedLaw = guarded
    return best, results


def bench_contract_checks(cfg, emit):
    """The batched simulator with the contract checks (GuardedLaw) against the same loop with
    the checks removed (:func:`_unchecked_class`), same process, same cases, best of ``contract_repeats``
    alternating runs; every J_M must be bit-identical (the checks change no number). Also the
    cost of each check per call, from a micro-benchmark of the wrapped against the bare law.
    Target: the checks slow the batched simulator by at most 5 %."""
    from solvers.core.case import CaseBatch
    from solvers.laws import resolve_law
    from solvers.simulators.loop import GuardedLaw

    from .random_cases import random_cases

    n = cfg["contract_cases"]
    cases = random_cases(n, seed=1, duration=cfg["duration"], sample_period=1.0)
    rows, worst = {}, 0.0
    for law in ("lagrange", "osculating", "osculating-fd"):
        base_t, base = _timed_batch(cases, law, False, 1)
        cand_t, cand = _timed_batch(cases, law, True, 1)
        for _ in range(cfg["contract_repeats"] - 1):  # alternate, keep each side's best
            base_t = min(base_t, _timed_batch(cases, law, False, 1)[0])
            cand_t = min(cand_t, _timed_batch(cases, law, True, 1)[0])
        same = all(a.status == b.status and a.J_M == b.J_M for a, b in zip(base, cand))
        overhead = cand_t / base_t - 1.0
        worst = max(worst, overhead)
        rows[law] = dict(baseline_seconds=base_t, candidate_seconds=cand_t,
                         overhead=overhead, bit_identical=same)
        emit(dict(name=f"contract_checks[{law}]", **rows[law]),
             _line(f"contract_checks[{law}]", base_t / cand_t, base_t, cand_t, 0.0 if same
                   else float("nan"), f"overhead {overhead:+.1%}, {n} cases"))
    # per call: the wrapped methods against the bare law's, on a batch of 16
    batch = CaseBatch(cases[:16])
    bare = resolve_law("lagrange").build(batch)
    bare.update_times()
    bare.start(np.repeat(batch.q0[:, None], 1, axis=1))
    bare.update(0.0, batch.q0)
    guarded = GuardedLaw(bare, batch.n, batch.duration)
    per_call = {}
    calls = cfg["contract_calls"]
    for label, bare_call, checked_call in (
            ("command", lambda: bare.command(0.5, batch.q0, batch.w0),
             lambda: guarded.command(0.5, batch.q0, batch.w0)),
            ("update", lambda: bare.update(0.0, batch.q0),
             lambda: guarded.update(0.0, batch.q0)),
            ("update_times", bare.update_times, guarded.update_times)):
        timings = []
        for fn in (bare_call, checked_call):
            t0 = time.perf_counter()
            for _ in range(calls):
                fn()
            timings.append((time.perf_counter() - t0) / calls)
        per_call[label] = dict(bare_seconds=timings[0], checked_seconds=timings[1],
                               check_seconds=timings[1] - timings[0])
    passed = worst <= 0.05 and all(r["bit_identical"] for r in rows.values())
    emit(dict(name="contract_checks", target="overhead <= 5 %, J_M bit-identical",
              passed=passed, worst_overhead=worst, laws=rows, per_call=per_call, n_cases=n),
         f"contract_checks: worst overhead {worst:+.1%} over {', '.join(rows)}; per call "
         + ", ".join(f"{k} +{v['check_seconds'] * 1e6:.1f} us" for k, v in per_call.items()))


# ---------------------------------------------------------------------------------------------
# optimum: built once vs Opti rebuilt per solve
# ---------------------------------------------------------------------------------------------
_FUNCTION_KEYS = ("nlp_f", "nlp_g", "nlp_grad", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")


def _split(solves, build_seconds, wall, builds=None):
    """Wall time of a solve_optimum run split into building, NLP function evaluations, IPOPT's
    own work (mostly the MUMPS linear algebra) and the rest (guesses, re-integration, Python).

    ``seconds`` of a solve is its wall time; where the stats have ``t_wall_total`` (the Opti
    baseline sets ``record_time``) the difference is NLP setup inside ``Opti.solve`` and is
    counted as building.
    """
    fun = {k: sum(s["stats"].get(f"t_wall_{k}", 0.0) for s in solves) for k in _FUNCTION_KEYS}
    solve_wall = sum(s["seconds"] for s in solves)
    ipopt_call = sum(s["stats"].get("t_wall_total", s["seconds"]) for s in solves)
    setup_in_solve = max(solve_wall - ipopt_call, 0.0)
    evaluation = sum(fun.values())
    out = {
        "wall_seconds": wall,
        "build_seconds": build_seconds + setup_in_solve,
        "build_expression_seconds": build_seconds,
        "build_nlp_setup_in_solve_seconds": setup_in_solve,
        "function_evaluation_seconds": evaluation,
        "function_evaluation_by_kind": fun,
        "ipopt_and_linear_algebra_seconds": max(ipopt_call - evaluation, 0.0),
        "other_seconds": max(wall - build_seconds - solve_wall, 0.0),
        "ipopt_iterations": int(sum(max(s["iterations"], 0) for s in solves)),
        "n_solves": len(solves),
    }
    if builds is not None:
        out["builds"] = builds
    return out


def _clear_nlp_caches():
    """Forget every built NLP (and the second-order check's derivatives), so that the next
    timed run pays its builds."""
    from solvers.optimal_control.transcriptions import clear_built_nlps

    clear_built_nlps()


def _run_candidate(case, options, cold=True):
    """solve_optimum (from cold NLP caches if ``cold``), every build and IPOPT solve recorded."""
    from solvers.optimal_control import backend, optimum

    if cold:
        _clear_nlp_caches()
    solves, builds = [], []
    orig_solve, orig_lgr, orig_hs = backend.solve_nlp, backend.get_lgr, backend.get_hs

    def solve_nlp(solver, x0, p, lbg, ubg):
        r = orig_solve(solver, x0, p, lbg, ubg)
        solves.append({"seconds": r["seconds"], "iterations": r["iterations"],
                       "stats": dict(solver.stats())})
        return r

    def timed(fn, kind):
        def inner(N, *args, **kwargs):
            t0 = time.perf_counter()
            out = fn(N, *args, **kwargs)
            builds.append({"kind": kind, "N": int(N), "seconds": time.perf_counter() - t0})
            return out
        return inner

    backend.solve_nlp = solve_nlp
    backend.get_lgr, backend.get_hs = timed(orig_lgr, "lgr"), timed(orig_hs, "hermite_simpson")
    try:
        t0 = time.perf_counter()
        result = optimum.solve_optimum(case, options)
        wall = time.perf_counter() - t0
    finally:
        backend.solve_nlp, backend.get_lgr, backend.get_hs = orig_solve, orig_lgr, orig_hs
    return result, _split(solves, sum(b["seconds"] for b in builds), wall, builds)


def bench_noise_study(cfg, emit):
    """Batched noise study against the per-case reference path on the same seeded draws."""
    import dataclasses

    from solvers.simulators.simulate import SimulationOptions, simulate

    from .casefile import load_case, resolve_case
    from .noise_study import NOISE_LAWS, run_noise_study
    from .run import RunOptions

    case = load_case(resolve_case("paper-1"))
    n, n_ref, noise = cfg["noise_draws"], cfg["noise_ref_draws"], 10.0
    ref_options = SimulationOptions(rtol=1e-10, atol=1e-12, noise_arcsec=noise, seed=0)
    t0 = time.perf_counter()
    refs = {law: [simulate(case, law, dataclasses.replace(ref_options, seed=s))
                  for s in range(n_ref)] for law in NOISE_LAWS}
    ref_per_draw = (time.perf_counter() - t0) / n_ref
    options = RunOptions(laws=NOISE_LAWS, optimum=None,
                         simulation=SimulationOptions(seed=0))
    t0 = time.perf_counter()
    study = run_noise_study(case, [noise], options, n)
    batch_per_draw = (time.perf_counter() - t0) / n
    diff = max(abs(b - r.J_M) / abs(r.J_M) for law in NOISE_LAWS
               for r, b in zip(refs[law], study["draws_data"][f"{noise:g}/{law}"]["J_M"]))
    ratio = ref_per_draw / batch_per_draw
    note = (f"per draw, {len(NOISE_LAWS)} laws, paper-1 at {noise:g} arcsec; reference on "
            f"{n_ref} of {n} draws and scaled, batch on all {n}")
    emit(dict(name="noise_study", ratio=ratio, baseline_seconds=ref_per_draw,
              candidate_seconds=batch_per_draw, max_rel_diff=diff,
              target="ratio >= 100, max rel diff J_M < 1e-8",
              passed=ratio >= 100 and diff < 1e-8, draws=n, reference_draws=n_ref, note=note),
         _line("noise_study", ratio, ref_per_draw, batch_per_draw, diff, note))


def bench_robustness(cfg, emit):
    """Batched robustness study against one draw at a time on the same seeded draws."""
    import tempfile

    from solvers.laws import resolve_laws
    from solvers.optimal_control.optimum import OptimumOptions
    from solvers.simulators.loop import SimulationOptions

    from .casefile import load_case, resolve_case
    from .cli_options import default_cache_dir
    from .robustness import DEFAULT_LAWS, evaluate_part, plan_parts, run_robustness
    from .sweep.executors import LocalExecutor
    from .uncertainty import Uncertainty

    case = load_case(resolve_case(cfg["robustness_case"]))
    laws = resolve_laws(DEFAULT_LAWS.split(","))
    level = Uncertainty(inertia_error=0.05, noise_arcsec=10.0)
    n, n_ref, workers = (cfg["robustness_draws"], cfg["robustness_ref_draws"],
                         cfg["robustness_workers"])
    options = OptimumOptions(**cfg["optimum_options"]) if cfg["robustness_optimum"] else None
    cache = default_cache_dir()
    optimum = None
    if options is not None:  # solved (or read) before the clocks start: both sides share it
        from .optimum_cache import cached_optimum

        optimum = cached_optimum(case, options, cache)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        study = run_robustness([case], laws, tmp, levels=[level], draws=n, seed=0,
                               optimum_options=options, cache_dir=cache,
                               executor=LocalExecutor(workers), progress=False)
        candidate = time.perf_counter() - t0
    parts, _ = plan_parts([case], laws, [level], n_ref, 0, SimulationOptions(), [optimum],
                          per_part=1)
    t0 = time.perf_counter()
    single = [evaluate_part([(0, p.payload)])[0] for p in parts]
    baseline = (time.perf_counter() - t0) / n_ref * n  # every law of one draw, scaled to n
    diff = 0.0
    for part, outcome in zip(parts, single):
        (record,) = outcome["records"]
        draw = part.label["units"][0][1]
        batched = study["draws_data"][f"{case.name}/0/{part.label['law']}"]["J_M"][draw]
        diff = max(diff, abs(batched - record["J_M"]) / abs(record["J_M"]))
    ratio = baseline / candidate
    matched = "with" if optimum is not None else "without"
    note = (f"{case.name}, {len(laws)} laws x {n} draws ({level.label}), {matched} the "
            f"matched gap; batched on {workers} local worker(s), one draw at a time in one "
            f"process on {n_ref} draws and scaled")
    emit(dict(name="robustness", ratio=ratio, baseline_seconds=baseline,
              candidate_seconds=candidate, max_rel_diff=diff, draws=n, reference_draws=n_ref,
              workers=workers, laws=[law.name for law in laws],
              target="batched study < 120 s, max rel diff J_M < 1e-8",
              passed=candidate < 120.0 and diff < 1e-8, note=note),
         _line("robustness", ratio, baseline, candidate, diff, note))


def bench_optimum(cfg, emit):
    from solvers.optimal_control.optimum import OptimumOptions
    from benchmark.optimum_baseline import solve_optimum_baseline

    from .casefile import load_case, resolve_case

    case = load_case(resolve_case(cfg["optimum_case"]))
    options = OptimumOptions(**cfg["optimum_options"])
    cand, cand_split = _run_candidate(case, options, cold=True)
    warm, warm_split = _run_candidate(case, options, cold=False)
    record = []
    _clear_nlp_caches()  # the baseline pays the second-order check's derivative build too
    t0 = time.perf_counter()
    base = solve_optimum_baseline(case, options, record=record)
    wall = time.perf_counter() - t0
    base_split = _split(record, sum(r["build_seconds"] for r in record), wall)
    diff = abs(cand.J - base.J) / abs(cand.J)
    ratio = base_split["wall_seconds"] / cand_split["wall_seconds"]
    passed = ratio >= 5 and diff < 1e-9 and cand.status == base.status
    note = (f"{case.name}; J*={cand.J:.12g} ({cand.status}) vs {base.J:.12g} ({base.status}); "
            f"IPOPT iterations {cand_split['ipopt_iterations']} vs "
            f"{base_split['ipopt_iterations']}")
    emit(dict(name="optimum_built_once", ratio=ratio, baseline_seconds=base_split["wall_seconds"],
              candidate_seconds=cand_split["wall_seconds"], max_rel_diff=diff,
              target="ratio >= 5, J* equal to 1e-9", passed=passed, case=case.name,
              case_sha256=case.sha256, options=options.as_dict(),
              J_candidate=cand.J, J_baseline=base.J, status_candidate=cand.status,
              status_baseline=base.status, candidate=cand_split, baseline=base_split),
         _line("optimum_built_once", ratio, base_split["wall_seconds"],
               cand_split["wall_seconds"], diff, note))
    warm_diff = abs(warm.J - base.J) / abs(base.J)
    warm_ratio = base_split["wall_seconds"] / warm_split["wall_seconds"]
    emit(dict(name="optimum_built_once[warm]", ratio=warm_ratio,
              baseline_seconds=base_split["wall_seconds"],
              candidate_seconds=warm_split["wall_seconds"], max_rel_diff=warm_diff,
              target="ratio >= 5, J* equal to 1e-9",
              passed=warm_ratio >= 5 and warm_diff < 1e-9, case=case.name, candidate=warm_split),
         _line("optimum_built_once[warm]", warm_ratio, base_split["wall_seconds"],
               warm_split["wall_seconds"], warm_diff,
               "NLPs already built, as for every case after the first of a sweep"))
    for label, split in (("candidate", cand_split), ("candidate warm", warm_split),
                         ("baseline", base_split)):
        print(f"  {label}: build {split['build_seconds']:.3g}s, function evaluation "
              f"{split['function_evaluation_seconds']:.3g}s, IPOPT + linear algebra "
              f"{split['ipopt_and_linear_algebra_seconds']:.3g}s, other "
              f"{split['other_seconds']:.3g}s, {split['ipopt_iterations']} iterations in "
              f"{split['n_solves']} solves", flush=True)
    return case, options


# ---------------------------------------------------------------------------------------------
# scaling
# ---------------------------------------------------------------------------------------------
def _family_inputs(cases, laws=("lagrange", "osculating")):
    """Law histories (warm starts) and matched terminal states of a family, simulated once by
    the batched simulator (outside both timings)."""
    from solvers.simulators.simulate import SimulationOptions

    from .run import family_starts
    from .sweep import simulate_laws

    sims = {law: simulate_laws(cases, law, SimulationOptions(), histories=True) for law in laws}
    return family_starts(sims, len(cases), laws)


#: The IPOPT settings of the previous release (its per-case path is the baseline of
#: ``sweep_optimum``): MUMPS' automatic permuting scaling and IPOPT's default initial barrier.
RELEASE_SOLVER_SETTINGS = dict(mumps_permuting_scaling=7, mu_init_unbounded=None)


def _solve_per_case(cases, warm, matched, options):
    """Every case's own optimum and each law's matched optimum by
    :func:`solvers.optimal_control.optimum.solve_optimum`, one case at a time."""
    from solvers.optimal_control.optimum import solve_optimum

    out = []
    for case, w, m in zip(cases, warm, matched):
        own = solve_optimum(case, options, warm_starts=w)
        out.append({"optimum": own, "matched": {
            law: solve_optimum(case, options, warm_starts={law: traj}, terminal=(q_T, w_T))
            for law, (q_T, w_T, traj) in m.items()}})
    return out


def _compare_optima(cases, reference, other):
    """Relative J* differences, statuses (both sides) and the J* mismatches above 1e-9."""
    diffs, statuses, mismatches = [], [], []
    for case, a, b in zip(cases, reference, other):
        pairs = [("optimum", a["optimum"], b["optimum"])] + [
            (law, a["matched"][law], b["matched"].get(law)) for law in a["matched"]]
        for what, ra, rb in pairs:
            statuses += [ra.status, rb.status if rb is not None else "missing"]
            if rb is None:
                continue
            d = abs(ra.J - rb.J) / max(abs(ra.J), 1e-300)
            diffs.append(d)
            if d > 1e-9:
                mismatches.append(f"{case.name}/{what}: {ra.J:.12g} vs {rb.J:.12g}")
    return diffs, statuses, mismatches


def bench_sweep_optimum(cfg, emit):
    """Certified optima of a seeded family: the per-case path against the family path.

    The same ``cfg["family_cases"]`` random cases (:func:`benchmark.random_cases.random_cases`,
    seed ``cfg["family_seed"]``, 60 s slews), each with its own optimum and the matched optimum
    of each law, solved three ways, NLP caches cleared before each:

    1. the baseline: :func:`solvers.optimal_control.optimum.solve_optimum` per case with the
       previous release's IPOPT settings (:data:`RELEASE_SOLVER_SETTINGS`), what a sweep did
       before;
    2. the same per-case path with this release's default options (its IPOPT settings help
       every solve, so this isolates what the family path adds);
    3. the candidate: :func:`solvers.optimal_control.optimum.solve_optimum_family` with the
       default options.

    Two lines: ``sweep_optimum`` (1 against 3; target ratio >= 4, every J* equal to 1e-9,
    every status certified) and ``sweep_optimum_family_only`` (2 against 3, no target).

    Parameters
    ----------
    cfg : dict
        Benchmark configuration (:data:`FULL` or :data:`QUICK`).
    emit : callable
        ``emit(entry, line)`` records the figures and prints the line.

    Returns
    -------
    None
    """
    import dataclasses

    from solvers.optimal_control.optimum import OptimumOptions, solve_optimum_family

    from .random_cases import random_cases

    cases = random_cases(cfg["family_cases"], cfg["family_seed"], duration=60.0,
                         sample_period=1.0)
    options = OptimumOptions()
    release = dataclasses.replace(options, **RELEASE_SOLVER_SETTINGS)
    warm, matched = _family_inputs(cases)

    walls = {}
    results = {}
    for label, run in (("release per-case", lambda: _solve_per_case(cases, warm, matched,
                                                                    release)),
                       ("per-case", lambda: _solve_per_case(cases, warm, matched, options)),
                       ("family", lambda: solve_optimum_family(
                           cases, options, warm_starts=warm, matched=matched, neighbours=[]))):
        _clear_nlp_caches()
        t0 = time.perf_counter()
        results[label] = run()
        walls[label] = time.perf_counter() - t0

    cand_wall = walls["family"]
    for name, label in (("sweep_optimum", "release per-case"),
                        ("sweep_optimum_family_only", "per-case")):
        diffs, statuses, mismatches = _compare_optima(cases, results[label], results["family"])
        base_wall = walls[label]
        n_solves = len(diffs)
        certified = sum(s == "certified" for s in statuses)
        diff = max(diffs) if diffs else float("nan")
        ratio = base_wall / cand_wall
        target = ("ratio >= 4, J* equal to 1e-9, all certified" if name == "sweep_optimum"
                  else "none (the family path's own share of the speed-up)")
        passed = (ratio >= 4 if name == "sweep_optimum" else True) and diff <= 1e-9 \
            and certified == len(statuses)
        note = (f"{label} path vs family path; {len(cases)} cases, {n_solves} optima each way "
                f"(own + matched per law); certified {certified}/{len(statuses)}; per case "
                f"{base_wall / len(cases):.3g}s vs {cand_wall / len(cases):.3g}s"
                + (f"; J* mismatches: {'; '.join(mismatches[:5])}" if mismatches else ""))
        emit(dict(name=name, ratio=ratio, baseline=label, baseline_seconds=base_wall,
                  candidate_seconds=cand_wall, max_rel_diff=diff, n_cases=len(cases),
                  n_optima=n_solves, certified=certified, n_statuses=len(statuses),
                  mismatches=mismatches, target=target, passed=passed,
                  baseline_settings=(RELEASE_SOLVER_SETTINGS if label == "release per-case"
                                     else {}),
                  load_average=list(os.getloadavg())),
             _line(name, ratio, base_wall, cand_wall, diff, note))


def bench_mesh_scaling(cfg, emit, case, options):
    from solvers.optimal_control.guesses import initial_guesses, trajectory_to_lgr
    from solvers.optimal_control.problem import scaled_parameters
    from solvers.optimal_control.transcriptions.base import solve_nlp
    from solvers.optimal_control.transcriptions.lgr import get_lgr

    ipopt = options.ipopt_options()
    guesses = initial_guesses(case, case.qT, case.wT, (0, -1))
    name = "eigen[+0]" if guesses["eigen[+0]"][0] == 1 else "eigen[-1]"
    sign, traj = guesses[name]
    p = scaled_parameters(case.inertia, case.momentum_bias, case.duration, case.q0, case.w0,
                          sign * case.qT, case.wT)[0]
    rows = []
    for N in cfg["mesh_sizes"]:
        t0 = time.perf_counter()
        tr = get_lgr(N, options.degree, ipopt)
        build = time.perf_counter() - t0
        x0, _ = trajectory_to_lgr(tr, traj, case)
        r = solve_nlp(tr.solver, x0, p, tr.lbg, tr.ubg)
        st = tr.solver.stats()
        rows.append(dict(N=N, build_seconds=build, solve_seconds=r["seconds"],
                         iterations=r["iterations"], status=r["status"],
                         seconds_per_iteration=r["seconds"] / max(r["iterations"], 1),
                         function_evaluation_seconds=sum(st.get(f"t_wall_{k}", 0.0)
                                                         for k in _FUNCTION_KEYS)))
    ok = [r for r in rows if r["status"] == "Solve_Succeeded"]
    exp = _fit_exponent([r["N"] for r in ok], [r["solve_seconds"] for r in ok]) if len(ok) > 1 else None
    exp_it = (_fit_exponent([r["N"] for r in ok], [r["seconds_per_iteration"] for r in ok])
              if len(ok) > 1 else None)
    text = ", ".join(f"N={r['N']}: {r['solve_seconds']:.3g}s/{r['iterations']} it" for r in rows)
    emit(dict(name="scaling_mesh", exponent=exp, exponent_per_iteration=exp_it, case=case.name,
              guess=name, rows=rows),
         f"scaling_mesh: exponent={exp:.2f} (per iteration {exp_it:.2f}; solve time ~ N^e from "
         f"the {name} guess on {case.name}; {text})")


def bench_case_scaling(cfg, emit):
    from solvers.simulators.batch import simulate_batch

    from .random_cases import random_cases

    cases = random_cases(max(max(cfg["sweep_sizes"]), max(cfg["worker_cases"])), seed=1,
                         duration=cfg["duration"])
    simulate_batch(cases[:4], "lagrange")  # warm-up (imports, caches)
    rows = []
    for n in cfg["sweep_sizes"]:
        t0 = time.perf_counter()
        simulate_batch(cases[:n], "lagrange")
        rows.append(dict(n_cases=n, seconds=time.perf_counter() - t0))
    exp = _fit_exponent([r["n_cases"] for r in rows], [r["seconds"] for r in rows])
    text = ", ".join(f"{r['n_cases']}: {r['seconds']:.3g}s" for r in rows)
    emit(dict(name="scaling_cases", exponent=exp, law="lagrange", rows=rows),
         f"scaling_cases: exponent={exp:.2f} (batched lagrange wall time ~ n^e, 1 = linear; {text})")

    for n in cfg["worker_cases"]:
        _workers_row(cases[:n], emit)


def _workers_row(cases, emit):
    from solvers.simulators.batch import simulate_batch

    n = len(cases)
    times, results = {}, {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        results[workers] = simulate_batch(cases, "lagrange", workers=workers)
        times[workers] = time.perf_counter() - t0
    diff = max(abs(a.J_M - b.J_M) / abs(a.J_M) for a, b in zip(results[1], results[2])
               if a.status == "ok")
    speedup = times[1] / times[2]
    efficiency = speedup / 2
    emit(dict(name=f"scaling_workers[{n}]", ratio=speedup, baseline_seconds=times[1],
              candidate_seconds=times[2], max_rel_diff=diff, efficiency=efficiency,
              n_cases=n, law="lagrange", cpu_count=os.cpu_count()),
         _line(f"scaling_workers[{n}]", speedup, times[1], times[2], diff,
               f"{n} cases, 1 vs 2 worker processes over halves, efficiency {efficiency:.2f}, "
               f"{os.cpu_count()} CPUs shared with other users"))


# ---------------------------------------------------------------------------------------------
# memory
# ---------------------------------------------------------------------------------------------
_MEMORY_SCRIPT = r"""
import json, resource, sys, time


def peak_kib():
    # VmHWM is this process image's high-water mark; ru_maxrss survives execve on Linux, so in a
    # child of a big process it would report the parent's peak
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


from benchmark.random_cases import random_cases
from solvers.simulators.batch import simulate_batch
n, duration = int(sys.argv[1]), float(sys.argv[2])
before = peak_kib()
cases = random_cases(n, seed=2, duration=duration)
after_cases = peak_kib()
t0 = time.perf_counter()
out = {}
for law in ("lagrange", "osculating"):
    res = simulate_batch(cases, law)
    out[law] = sum(r.status == "ok" for r in res)
seconds = time.perf_counter() - t0
print(json.dumps({"n_cases": n, "rss_after_imports_kib": before, "rss_after_cases_kib": after_cases,
                  "peak_rss_kib": peak_kib(),
                  "ru_maxrss_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                  "seconds": seconds, "ok": out}))
"""


def bench_memory(cfg, emit):
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-c", _MEMORY_SCRIPT, str(cfg["memory_cases"]),
                           str(cfg["duration"])], capture_output=True, text=True, env=env,
                          cwd=root, timeout=3600)
    if proc.returncode != 0:
        raise RuntimeError(f"memory subprocess failed: {proc.stderr[-2000:]}")
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    peak_mib = data["peak_rss_kib"] / 1024.0  # ru_maxrss is in KiB on Linux
    passed = peak_mib < 1024.0
    emit(dict(name="memory", peak_rss_mib=peak_mib, limit_mib=1024.0, passed=passed,
              method="VmHWM of /proc/self/status in a fresh subprocess (falls back to "
                     "resource.getrusage ru_maxrss, which Linux carries over execve)",
              **data),
         f"memory: peak_rss={peak_mib:.0f} MiB (limit 1024 MiB; {data['n_cases']} cases, both "
         f"laws, {data['seconds']:.3g}s; {data['rss_after_imports_kib'] / 1024:.0f} MiB after "
         f"imports)")


# ---------------------------------------------------------------------------------------------
# NMPC: one warm re-solve against a cold solve of the same NLP
# ---------------------------------------------------------------------------------------------
def bench_nmpc_update(cfg, emit):
    """``nmpc_update``: the warm re-solve of one NMPC update against a cold solve of the same NLP.

    The ``nmpc`` law (:class:`solvers.planners.nmpc.NMPCLaw`, ``nmpc_intervals`` intervals) runs
    its closed loop on ``nmpc_case`` (paper case 3, noise-free, the reference simulator); each
    update's warm re-solve (the shifted primal-dual start, IPOPT ``warm_start_init_point``) is
    the candidate. At ``nmpc_cold_updates`` evenly spaced updates the same NLP (the same
    parameters: the state the closed loop measured there and the remaining horizon) is solved
    cold in the same process: from the generic start a planner without a previous plan has,
    the eigen-axis slerp guess towards the plan's target sign, with the optimum's IPOPT
    settings. Baseline and candidate are the median wall times of one solve over those
    updates (the CPU times are in the record); the relative difference of the costs is taken
    where the cold solve reached the warm plan's local optimum (the note counts the updates
    where it converged to another one: a cold start does not know which winding the loop is
    following). Target: median warm re-solve <= 20 ms and ratio >= 5."""
    from solvers.planners.nmpc import NMPCLaw
    from solvers.optimal_control.receding import RecedingNLP
    from solvers.simulators.simulate import simulate

    from .casefile import load_case, resolve_case

    case = load_case(resolve_case(cfg["nmpc_case"]))
    law = NMPCLaw(case, intervals=cfg["nmpc_intervals"])
    result = simulate(case, law)
    warm = law.solves[0]
    times = law.update_times()
    t_hist = np.asarray(result.history["t"])
    nlp = RecedingNLP(law.intervals, law.degree, None, law.tol, law.max_iter)  # built: cached
    picks = np.unique(np.linspace(0, len(warm) - 1, cfg["nmpc_cold_updates"]).round()
                      .astype(int))
    rows = []
    for k in picks:
        t = float(times[k])
        j = int(np.argmin(np.abs(t_hist - t)))  # the history grid starts each segment at t_k
        starts = nlp.cold_starts(case, t, result.history["q"][j], result.history["w"][j],
                                 windings=(0, -1))
        _, p, x0 = next(v for name, v in starts.items()
                        if name.startswith("eigen") and v[0] == law.target_signs[0])
        cold = nlp.solve(p, x0, None, warm=False)
        rows.append((t, cold, warm[k]))
    same = [abs(c.f - w.f) / abs(w.f) for _, c, w in rows
            if c.accepted and abs(c.f - w.f) <= 1e-6 * abs(w.f)]
    other = len(rows) - len(same)
    base = float(np.median([c.seconds for _, c, _ in rows]))
    cand = float(np.median([w.seconds for _, _, w in rows]))
    cand_all = float(np.median([w.seconds for w in warm]))
    cpu = {"cold": float(np.median([c.cpu_seconds for _, c, _ in rows])),
           "warm": float(np.median([w.cpu_seconds for _, _, w in rows])),
           "warm_all": float(np.median([w.cpu_seconds for w in warm]))}
    diff = max(same) if same else float("nan")
    ratio = base / cand
    passed = bool(cand <= 0.020 and ratio >= 5 and same and diff < 1e-8)
    iters = (float(np.median([c.iterations for _, c, _ in rows])),
             float(np.median([w.iterations for _, _, w in rows])))
    note = (f"{case.name}, {law.intervals}x{law.degree} LGR mesh; median IPOPT iterations "
            f"{iters[0]:g} cold vs {iters[1]:g} warm; median CPU {1e3 * cpu['cold']:.3g} ms vs "
            f"{1e3 * cpu['warm']:.3g} ms; all {len(warm)} warm re-solves: median "
            f"{1e3 * cand_all:.3g} ms wall, {1e3 * cpu['warm_all']:.3g} ms CPU; the cold solve "
            f"reached the warm plan's optimum at {len(same)} of {len(rows)} updates"
            + (f" (another local optimum at {other})" if other else "")
            + f"; closed loop J_M={result.J_M:.12g}, err_T={result.err_T_deg:.2e} deg")
    emit(dict(name="nmpc_update", ratio=ratio, baseline_seconds=base, candidate_seconds=cand,
              max_rel_diff=diff, target="median warm re-solve <= 20 ms, ratio >= 5",
              passed=passed, case=case.name, case_sha256=case.sha256,
              intervals=law.intervals, degree=law.degree, cpu_seconds=cpu,
              candidate_all_seconds=cand_all, updates=len(warm), cold_updates=len(rows),
              cold_other_optimum=other,
              iterations={"cold": [c.iterations for _, c, _ in rows],
                          "warm": [w.iterations for w in warm]},
              J_M=result.J_M, err_T_deg=result.err_T_deg, note=note),
         _line("nmpc_update", ratio, base, cand, diff, note))


# ---------------------------------------------------------------------------------------------
def run_benchmark(quick=False, out=DEFAULT_OUT, only=None) -> dict:
    """Run every target (or those named in ``only``), print one line each, write ``out``."""
    from .io import provenance, write_json

    cfg = QUICK if quick else FULL
    report = {"benchmark": "slewbench perf", "quick": bool(quick), "config": cfg,
              "machine": _machine(), "provenance": provenance(), "targets": [], "lines": []}
    started = time.perf_counter()

    def emit(entry, line):
        entry["line"] = line
        report["targets"].append(entry)
        report["lines"].append(line)
        print(line, flush=True)

    def want(name):
        return only is None or name in only

    if want("simulator"):
        bench_simulator(cfg, emit)
    if want("optimum") or want("mesh"):
        from solvers.optimal_control.optimum import OptimumOptions

        from .casefile import load_case, resolve_case

        if want("optimum"):
            case, options = bench_optimum(cfg, emit)
        else:
            case = load_case(resolve_case(cfg["optimum_case"]))
            options = OptimumOptions(**cfg["optimum_options"])
        if want("mesh"):
            bench_mesh_scaling(cfg, emit, case, options)
    if want("cases"):
        bench_case_scaling(cfg, emit)
    if want("memory"):
        bench_memory(cfg, emit)
    if want("sweep_optimum"):
        bench_sweep_optimum(cfg, emit)
    if want("noise_study"):
        bench_noise_study(cfg, emit)
    if want("contract"):
        bench_contract_checks(cfg, emit)
    if want("robustness"):
        bench_robustness(cfg, emit)
    if want("nmpc"):
        bench_nmpc_update(cfg, emit)
    report["total_seconds"] = time.perf_counter() - started
    report["machine"]["load_average_end"] = (list(os.getloadavg())
                                             if hasattr(os, "getloadavg") else None)
    write_json(out, report)
    print(f"wrote {out}", flush=True)
    return report


_TARGETS = ("simulator", "optimum", "mesh", "cases", "memory", "sweep_optimum", "noise_study",
            "contract", "robustness", "nmpc")


def _configure(parser):
    parser.add_argument("--quick", action="store_true",
                        help="small sizes (smoke test; the ratios are not meaningful)")
    parser.add_argument("--out", default=DEFAULT_OUT, help=f"output JSON (default {DEFAULT_OUT})")
    parser.add_argument("--only", default=None,
                        help=f"comma-separated subset of {','.join(_TARGETS)}")


def _cmd(args) -> int:
    only = None
    if args.only:
        only = {s.strip() for s in args.only.split(",") if s.strip()}
        unknown = only - set(_TARGETS)
        if unknown:
            from .errors import InputError

            raise InputError(field="--only", message=f"unknown target(s) {sorted(unknown)}; "
                                                     f"valid: {', '.join(_TARGETS)}")
    run_benchmark(quick=args.quick, out=args.out, only=only)
    return 0


def add_parser(subparsers, add_common=None):
    """Register ``slewbench bench`` (the shared run options do not apply here)."""
    p = subparsers.add_parser("bench", help="performance benchmark: batched simulator, "
                                            "built-once optimum, scaling, memory",
                              description="Time the batched simulator, the built-once optimum, "
                                          "the family path of certified optima "
                                          "(sweep_optimum), the scaling with mesh size, cases "
                                          "and workers, and "
                                          "the memory of a 1,000-case run. Baseline and "
                                          "candidate run in the same process on the same "
                                          "inputs; each line prints their ratio and their "
                                          "largest relative difference.")
    _configure(p)
    p.set_defaults(func=_cmd)
    return p


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmark.perf", description=__doc__.split("\n")[0])
    _configure(parser)
    args = parser.parse_args(argv)
    try:
        return _cmd(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
