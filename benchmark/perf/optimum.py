"""The optimum's benchmarks: the NLP built once against ``casadi.Opti`` rebuilt per solve, the
scaling with the mesh, the family path of certified optima and the NMPC's warm re-solve
(targets ``optimum``, ``mesh``, ``sweep_optimum``, ``nmpc`` of :mod:`benchmark.perf`).
"""

from __future__ import annotations

import os
import time

import numpy as np

from .common import fit_exponent, result_line

__all__ = ["bench_optimum", "bench_mesh_scaling", "bench_sweep_optimum", "bench_nmpc_update",
           "family_inputs", "time_split", "clear_nlp_caches", "RELEASE_SOLVER_SETTINGS"]

_FUNCTION_KEYS = ("nlp_f", "nlp_g", "nlp_grad", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")


def time_split(solves, build_seconds, wall, builds=None):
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


def clear_nlp_caches():
    """Forget every built NLP (and the second-order check's derivatives), so that the next
    timed run pays its builds."""
    from solvers.optimal_control.transcriptions import clear_built_nlps

    clear_built_nlps()


def _run_candidate(case, options, cold=True):
    """solve_optimum (from cold NLP caches if ``cold``), every build and IPOPT solve recorded."""
    from solvers.optimal_control import backend, optimum

    if cold:
        clear_nlp_caches()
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
    return result, time_split(solves, sum(b["seconds"] for b in builds), wall, builds)


def bench_optimum(cfg, emit):
    from solvers.optimal_control.optimum import OptimumOptions
    from benchmark.perf.optimum_baseline import solve_optimum_baseline

    from ..cases.casefile import load_case, resolve_case

    case = load_case(resolve_case(cfg["optimum_case"]))
    options = OptimumOptions(**cfg["optimum_options"])
    cand, cand_split = _run_candidate(case, options, cold=True)
    warm, warm_split = _run_candidate(case, options, cold=False)
    record = []
    clear_nlp_caches()  # the baseline pays the second-order check's derivative build too
    t0 = time.perf_counter()
    base = solve_optimum_baseline(case, options, record=record)
    wall = time.perf_counter() - t0
    base_split = time_split(record, sum(r["build_seconds"] for r in record), wall)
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
         result_line("optimum_built_once", ratio, base_split["wall_seconds"],
               cand_split["wall_seconds"], diff, note))
    warm_diff = abs(warm.J - base.J) / abs(base.J)
    warm_ratio = base_split["wall_seconds"] / warm_split["wall_seconds"]
    emit(dict(name="optimum_built_once[warm]", ratio=warm_ratio,
              baseline_seconds=base_split["wall_seconds"],
              candidate_seconds=warm_split["wall_seconds"], max_rel_diff=warm_diff,
              target="ratio >= 5, J* equal to 1e-9",
              passed=warm_ratio >= 5 and warm_diff < 1e-9, case=case.name, candidate=warm_split),
         result_line("optimum_built_once[warm]", warm_ratio, base_split["wall_seconds"],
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


def family_inputs(cases, laws=("lagrange", "osculating")):
    """Law histories (warm starts) and matched terminal states of a family, simulated once by
    the batched simulator (outside both timings)."""
    from solvers.simulators.simulate import SimulationOptions

    from ..run import family_starts
    from ..sweep import simulate_laws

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

    The same ``cfg["family_cases"]`` random cases (:func:`benchmark.cases.random_cases.random_cases`,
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

    from ..cases.random_cases import random_cases

    cases = random_cases(cfg["family_cases"], cfg["family_seed"], duration=60.0,
                         sample_period=1.0)
    options = OptimumOptions()
    release = dataclasses.replace(options, **RELEASE_SOLVER_SETTINGS)
    warm, matched = family_inputs(cases)

    walls = {}
    results = {}
    for label, run in (("release per-case", lambda: _solve_per_case(cases, warm, matched,
                                                                    release)),
                       ("per-case", lambda: _solve_per_case(cases, warm, matched, options)),
                       ("family", lambda: solve_optimum_family(
                           cases, options, warm_starts=warm, matched=matched, neighbours=[]))):
        clear_nlp_caches()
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
             result_line(name, ratio, base_wall, cand_wall, diff, note))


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
    exp = fit_exponent([r["N"] for r in ok], [r["solve_seconds"] for r in ok]) if len(ok) > 1 else None
    exp_it = (fit_exponent([r["N"] for r in ok], [r["seconds_per_iteration"] for r in ok])
              if len(ok) > 1 else None)
    text = ", ".join(f"N={r['N']}: {r['solve_seconds']:.3g}s/{r['iterations']} it" for r in rows)
    emit(dict(name="scaling_mesh", exponent=exp, exponent_per_iteration=exp_it, case=case.name,
              guess=name, rows=rows),
         f"scaling_mesh: exponent={exp:.2f} (per iteration {exp_it:.2f}; solve time ~ N^e from "
         f"the {name} guess on {case.name}; {text})")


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

    from ..cases.casefile import load_case, resolve_case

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
         result_line("nmpc_update", ratio, base, cand, diff, note))
