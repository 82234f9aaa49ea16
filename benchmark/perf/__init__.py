"""Performance benchmark: ``slewbench bench`` / ``python -m benchmark.perf``.

Baseline and candidate run in the same process, one after the other, on the same inputs, and
a target counts only if both gave the same answer (the ``max rel diff`` of every line):

``batched_simulator``
    The per-case reference :func:`solvers.simulators.simulate.simulate` (DOP853, rtol 1e-10, atol 1e-12)
    against :func:`solvers.simulators.batch.simulate_batch` on seeded random cases
    (:func:`benchmark.cases.random_cases.random_cases`, T = 180 s, dt = 1 s), both laws. The
    reference is timed on the first ``ref_cases`` cases and scaled per case; the batch runs all
    of them. Target: >= 100x per case, max relative J_M difference < 1e-8.
``optimum_built_once``
    :func:`solvers.optimal_control.optimum.solve_optimum` (LGR NLP built once per mesh with parameters; caches
    cleared first so its build time is included) against
    :func:`benchmark.perf.optimum_baseline.solve_optimum_baseline` (``casadi.Opti`` rebuilt per solve,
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
    The noise study (:mod:`benchmark.studies.noise`, no optimum) on paper case 1 at 10 arcsec:
    ``noise_draws`` seeded draws per law (lagrange, osculating-fd, osculating) as one batch,
    against the per-case reference path (:func:`solvers.simulators.simulate.simulate`, rtol
    1e-10, one draw at a time, the path of :func:`benchmark.studies.sensitivity.run_study`) on the
    first ``noise_ref_draws`` draws (same seeds), scaled per draw. Target: >= 100x per draw,
    max relative J_M difference < 1e-8.
``contract_checks``
    The batched simulator with the law contract's checks (:class:`solvers.simulators.loop.
    GuardedLaw`) against the same loop without them, on 64 seeded random cases per law,
    best of three alternating runs, J_M bit-identical; and the cost of each check per call.
    Target: at most 5 % slower.
``robustness``
    The robustness study (:mod:`benchmark.studies.robustness`) of ``robustness_case`` (paper-1) with
    lagrange, osculating and osculating-fd, ``robustness_draws`` seeded draws at 5 % inertia
    error and 10 arcsec noise, with the certified optimum and the matched gap per draw: the
    batched study on ``robustness_workers`` local processes (draws in batches of
    :data:`benchmark.studies.robustness.DRAWS_PER_PART`, wall time from start to written tables, the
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

The package's modules, one job each: :mod:`~benchmark.perf.common` (the result line),
:mod:`~benchmark.perf.simulation`, :mod:`~benchmark.perf.optimum` and
:mod:`~benchmark.perf.studies` (the targets), :mod:`~benchmark.perf.optimum_baseline` (the
``casadi.Opti`` baseline of ``optimum_built_once``) and :mod:`~benchmark.perf.command` (the
command line and :func:`run_benchmark`).
"""

from .command import add_parser, main, run_benchmark

__all__ = ["run_benchmark", "add_parser", "main"]
