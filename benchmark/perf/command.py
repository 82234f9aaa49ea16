"""``slewbench bench`` and ``python -m benchmark.perf``: the sizes, the targets, the report file."""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np

from .optimum import bench_mesh_scaling, bench_nmpc_update, bench_optimum, bench_sweep_optimum
from .simulation import bench_case_scaling, bench_contract_checks, bench_memory, bench_simulator
from .studies import bench_noise_study, bench_robustness

__all__ = ["run_benchmark", "add_parser", "main", "DEFAULT_OUT", "FULL", "QUICK"]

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


def run_benchmark(quick=False, out=DEFAULT_OUT, only=None) -> dict:
    """Run every target (or those named in ``only``), print one line each, write ``out``."""
    from ..io import provenance, write_json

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

        from ..cases.casefile import load_case, resolve_case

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
            from ..errors import InputError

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
    parser = argparse.ArgumentParser(prog="python -m benchmark.perf",
                                     description="Performance benchmark: baseline and "
                                                 "candidate in one process, their ratio "
                                                 "printed.")
    _configure(parser)
    args = parser.parse_args(argv)
    try:
        return _cmd(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
