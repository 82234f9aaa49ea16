"""The global search for the minimum-torque optimum, and its hand-over to certification.

The problem has several local minima (the two quaternion signs of the target and the number
of turns about the way), so the search solves the LGR NLP (built once per mesh) from several
starts for both target signs (:mod:`solvers.optimal_control.guesses`, the laws' trajectories,
a plan's extra starts), optionally screened on a coarse mesh, keeps every distinct local
optimum (:func:`distinct_local_optima`), runs the second-order check on the best one and
restarts from a saddle along its directions of negative curvature
(:mod:`solvers.optimal_control.second_order`), then certifies the best optimum
(:func:`solvers.optimal_control.certify.certify_optimum`).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from .certify import certify_optimum
from .feasibility import infeasible_or_failed, minimum_time_lower_bound
from .guesses import continuous_sign, initial_guesses, trajectory_to_lgr
from .slew_problem import SlewProblem
from .result import OptimumResult
from .second_order import second_order_check, symmetry_axes, symmetry_generator
from .transcriptions.base import accepted, rejection

__all__ = ["search_and_certify", "SearchPlan", "distinct_local_optima", "failed_search",
           "SADDLE_STEP"]

#: Largest component (scaled variables) of a restart step from a saddle along a direction of
#: negative curvature: large enough to leave the saddle's basin, small against O(1) states.
SADDLE_STEP = 0.05


@dataclasses.dataclass
class SearchPlan:
    """How :func:`search_and_certify` chooses its starts (the certification never changes).

    Attributes
    ----------
    guesses : bool
        Include the generic guesses of :func:`initial_guesses` (and the QP start).
    screen_intervals : int or None
        Solve the trajectory starts first on this coarse LGR mesh and take only the cheapest
        ``screen_keep`` distinct coarse optima to the search mesh.
    screen_keep : int
        Coarse optima kept by the screening.
    starts : dict
        Extra starts ``{name: (sign, x0)}``, decision vectors on the search mesh (scaled
        variables), e.g. a solved neighbour's or the case's own optimum.
    """

    guesses: bool = True
    screen_intervals: int | None = None
    screen_keep: int = 2
    starts: dict = dataclasses.field(default_factory=dict)


def distinct_local_optima(solutions, distinct_tol):
    """Group converged starts ``[(record, x)]`` into distinct local optima, cheapest first.

    Two starts reached the same optimum when they end on the same target sign and their costs
    agree to ``distinct_tol`` relative; the later ones are listed in its ``also_from``.

    Parameters
    ----------
    solutions : sequence of (dict, ndarray)
        Converged starts: a start record (``guess``, ``sign``, ``J`` in N^2 m^2 s,
        ``status``, ``iterations``) and its decision vector (not used here).
    distinct_tol : float
        Relative tolerance on J (relative to the cheaper optimum's ``|J|``).

    Returns
    -------
    list of dict
        One per distinct optimum, ascending in J: ``J``, ``sign``, ``guess``, ``status`` and
        ``iterations`` of its cheapest start, and ``also_from`` (the names of the other starts
        that reached it).
    """
    local = []
    for rec, _ in sorted(solutions, key=lambda s: s[0]["J"]):
        for opt in local:
            if opt["sign"] == rec["sign"] and abs(opt["J"] - rec["J"]) <= distinct_tol * abs(opt["J"]):
                opt["also_from"].append(rec["guess"])
                break
        else:
            local.append(dict(J=rec["J"], sign=rec["sign"], guess=rec["guess"], status=rec["status"],
                              iterations=rec["iterations"], also_from=[]))
    return local


def failed_search(records, iterations, seconds, options) -> "OptimumResult":
    """The result when no start reached a feasible stationary point (J is nan).

    Parameters
    ----------
    records : list of dict
        One per start, with ``guess`` and ``rejected`` (why its point was not taken; an IPOPT
        exit that looks like success is never given as the reason on its own).
    iterations : int
        IPOPT iterations of all starts.
    seconds : float
        Wall time of the search.
    options : OptimumOptions
        The options of the search.

    Returns
    -------
    OptimumResult
        ``status == "failed"``.
    """
    msg = "no start reached a feasible stationary point: " + "; ".join(
        f"{r['guess']}: {r.get('rejected', r['status'])}" for r in records)
    return OptimumResult("failed", msg, float("nan"), None, 0, iterations, seconds, [], {}, None,
                         options.as_dict(), {}, records, {})


def search_and_certify(case, options, warm_starts, terminal, backend,
                       plan: "SearchPlan | None" = None) -> OptimumResult:
    """The global search and certification of :func:`solve_optimum`.

    Parameters
    ----------
    case, options, warm_starts, terminal
        As for :func:`solve_optimum`.
    backend : object
        Builds and solves the NLPs: ``layout(N, solved_once)``, ``solve_lgr(tr, p, x0, kind)``,
        ``solve_hs(N, p, x0)``; the one place both the solver and its benchmark baseline share.
    plan : SearchPlan, optional
        How the starts are chosen (the family path of :func:`solve_optimum_family`); by default
        every start is solved on the search mesh. The certification is the same either way.

    Returns
    -------
    OptimumResult
    """
    plan = plan or SearchPlan()
    t_start = time.perf_counter()
    problem = SlewProblem.from_case(case, terminal)
    qT, wT, T = problem.qT, problem.wT, problem.duration
    Jfac = problem.scale.cost
    bound, bound_kind = problem.bound, problem.bound_kind
    tr = backend.layout(options.mesh_intervals, bound_kind=bound_kind)
    params = problem.parameters

    if bound is not None and T < minimum_time_lower_bound(case, qT, wT):
        # shorter than a transcription-free lower bound on the minimum time: no start can
        # converge, so the search is not run (the minimum time is computed for the message)
        failed = OptimumResult("failed", "not solved: the duration is below a lower bound on "
                               "the minimum time", float("nan"), None, 0, 0, 0.0, [], {}, None,
                               options.as_dict(), {}, [], {})
        failed = infeasible_or_failed(case, qT, wT, failed)
        failed.solve_seconds = time.perf_counter() - t_start
        return failed
    guesses = initial_guesses(case, qT, wT, options.windings) if plan.guesses else {}
    if not plan.guesses:
        starts = {}
    elif not options.search:
        # the plain slerp guess towards qT as given: the winding that ends on +qT the short way
        name = "eigen[+0]" if guesses["eigen[+0]"][0] == 1 else "eigen[-1]"
        starts = {f"slerp:{name}": guesses[name]}
    else:
        starts = dict(guesses)
    if options.qp_guess and terminal is None:
        from .convex import linearised_min_torque

        qp = linearised_min_torque(case)
        if qp.get("status") in ("optimal", "optimal_inaccurate"):
            M = np.asarray(qp["M"], float)  # piecewise constant: one per interval
            traj = {"t": qp["t"], "q": qp["q"], "w": qp["w"], "M": np.vstack([M, M[-1:]])}
            q_end = continuous_sign(traj["q"])[-1]
            starts["qp"] = (1 if np.dot(q_end, qT) >= 0 else -1, traj)
    for wname, traj in (warm_starts or {}).items():
        q_end = continuous_sign(traj["q"])[-1]
        starts[f"warm:{wname}"] = (1 if np.dot(q_end, qT) >= 0 else -1, traj)

    records, solutions = [], []

    def search_solve(name, sign, x0):
        r = backend.solve_lgr(tr, params(sign), x0, "search", bound)
        converged = accepted(r)
        rec = dict(guess=name, sign=int(sign), J=r["f"] * Jfac, status=r["status"],
                   iterations=r["iterations"], converged=converged, seconds=r["seconds"],
                   constraint_violation=r.get("g_viol"))
        if not converged:
            rec["rejected"] = rejection(r)
        records.append(rec)
        if converged:
            solutions.append((rec, r["x"]))

    screened = {}
    if plan.screen_intervals and len(starts) > plan.screen_keep:
        # screening: every trajectory start on a coarse mesh; the cheapest few go on to the
        # search mesh from their coarse solutions (the rest are recorded as screened out)
        trc = backend.layout(plan.screen_intervals, bound_kind=bound_kind)
        ranked = []
        for name, (sign, traj) in starts.items():
            try:
                xc, _ = trajectory_to_lgr(trc, traj, case)
            except Exception:  # noqa: BLE001 - a bad guess is simply not a candidate
                continue
            r = backend.solve_lgr(trc, params(sign), xc, "screen", bound)
            screened[name] = dict(J=r["f"] * Jfac, status=r["status"],
                                  iterations=r["iterations"])
            if accepted(r):
                ranked.append((r["f"], name, sign, r["x"]))
        ranked.sort(key=lambda item: item[0])
        kept = []
        for f, name, sign, xc in ranked:
            if any(k[2] == sign and abs(k[0] - f) <= 1e-3 * max(abs(f), 1e-300) for k in kept):
                continue  # the same coarse optimum as a kept start
            kept.append((f, name, sign, xc))
            if len(kept) == plan.screen_keep:
                break
        if kept:
            starts = {}
            for _, name, sign, xc in kept:
                S, _ = trc.evaluate(xc, tr.node_times())
                _, U = trc.evaluate(xc, tr.control_times())
                starts[f"{name}@N{trc.N}"] = (sign, tr.pack(S, U))
    for name, (sign, x0) in dict(plan.starts).items():
        starts[name] = (sign, np.asarray(x0, float))
    for name, (sign, traj) in starts.items():
        if isinstance(traj, np.ndarray):
            search_solve(name, sign, traj)
            continue
        try:
            x0, _ = trajectory_to_lgr(tr, traj, case)
        except Exception as exc:
            records.append(dict(guess=name, sign=sign, J=float("nan"), status="not solved",
                                iterations=0, converged=False, rejected=f"bad guess: {exc}"))
            continue
        search_solve(name, sign, x0)
    if screened:
        records.append(dict(guess="screening", sign=0, J=float("nan"), status="screened",
                            iterations=int(sum(max(v["iterations"], 0)
                                               for v in screened.values())),
                            converged=False, starts=screened,
                            rejected="coarse-mesh screening of the starts"))

    # second-order check of the best optimum; from a saddle, restart along the directions of
    # negative curvature (the symmetric starts of a slew about a principal axis all stay in
    # the invariant eigen-axis subspace, where a saddle looks like a minimum)
    second = None
    rounds = 0
    sym_axes = symmetry_axes(case, qT, wT)
    while solutions and options.second_order:
        best_rec, best_x = min(solutions, key=lambda s: s[0]["J"])
        generators = [symmetry_generator(tr, best_x, a, case.q0) for a in sym_axes]
        second = second_order_check(tr.N, options.degree, best_x, params(best_rec["sign"]),
                                    generators, bound)
        best_rec["second_order"] = {k: v for k, v in second.items() if k != "directions"}
        if second["negative"] == 0 or rounds >= options.saddle_escapes:
            break
        rounds += 1
        for k in range(min(2, second["negative"])):
            v = second["directions"][:, k]
            v = SADDLE_STEP * v / np.max(np.abs(v))
            for sgn, label in ((1, "+"), (-1, "-")):
                search_solve(f"{best_rec['guess']}>escape[{rounds}.{k}{label}]",
                             best_rec["sign"], best_x + sgn * v)

    local = distinct_local_optima(solutions, options.distinct_tol)
    iterations = int(sum(max(r["iterations"], 0) for r in records))
    if not solutions:
        failed = failed_search(records, iterations, time.perf_counter() - t_start, options)
        if bound is not None:
            failed = infeasible_or_failed(case, qT, wT, failed)
            failed.solve_seconds = time.perf_counter() - t_start
        return failed

    best_rec, best_x = min(solutions, key=lambda s: s[0]["J"])
    sign = int(best_rec["sign"])
    c = certify_optimum(problem, options, backend, tr, best_rec, best_x)
    return OptimumResult(c.status, c.message, c.J, c.rel_error, sign, iterations + c.iterations,
                         time.perf_counter() - t_start, local, c.resim,
                         c.second_transcription_J, options.as_dict(), c.trajectory, records,
                         c.certification, **c.peak,
                         search_solution={"N": tr.N, "x": best_x, "sign": sign, "q0": case.q0},
                         final_solution=c.final_solution)
