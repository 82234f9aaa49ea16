"""The studies' benchmarks: the batched noise and robustness studies against the same work one
draw at a time (targets ``noise_study`` and ``robustness`` of :mod:`benchmark.perf`).
"""

from __future__ import annotations

import time

from .common import result_line

__all__ = ["bench_noise_study", "bench_robustness"]


def bench_noise_study(cfg, emit):
    """Batched noise study against the per-case reference path on the same seeded draws."""
    import dataclasses

    from solvers.simulators.simulate import SimulationOptions, simulate

    from ..cases.casefile import load_case, resolve_case
    from ..studies.noise import NOISE_LAWS, run_noise_study
    from ..run import RunOptions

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
         result_line("noise_study", ratio, ref_per_draw, batch_per_draw, diff, note))


def bench_robustness(cfg, emit):
    """Batched robustness study against one draw at a time on the same seeded draws."""
    import tempfile

    from solvers.laws import resolve_laws
    from solvers.optimal_control.optimum import OptimumOptions
    from solvers.simulators.loop import SimulationOptions

    from ..cases.casefile import load_case, resolve_case
    from ..cli.options import default_cache_dir
    from ..studies.robustness import DEFAULT_LAWS, evaluate_part, plan_parts, run_robustness
    from ..sweep.executors import LocalExecutor
    from ..studies.uncertainty import Uncertainty

    case = load_case(resolve_case(cfg["robustness_case"]))
    laws = resolve_laws(DEFAULT_LAWS.split(","))
    level = Uncertainty(inertia_error=0.05, noise_arcsec=10.0)
    n, n_ref, workers = (cfg["robustness_draws"], cfg["robustness_ref_draws"],
                         cfg["robustness_workers"])
    options = OptimumOptions(**cfg["optimum_options"]) if cfg["robustness_optimum"] else None
    cache = default_cache_dir()
    optimum = None
    if options is not None:  # solved (or read) before the clocks start: both sides share it
        from ..optimum_cache import cached_optimum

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
         result_line("robustness", ratio, baseline, candidate, diff, note))
