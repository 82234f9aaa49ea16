"""The simulator's benchmarks: the batched simulator against the per-case reference, the cost
of the law contract's checks, the scaling with cases and workers, and the memory of a large
batched run (targets ``simulator``, ``contract``, ``cases``, ``memory`` of :mod:`benchmark.perf`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

from .common import fit_exponent, result_line

__all__ = ["bench_simulator", "bench_contract_checks", "bench_case_scaling", "bench_memory"]


def bench_simulator(cfg, emit):
    from solvers.simulators.batch import simulate_batch
    from solvers.simulators.simulate import SimulationOptions, simulate

    from ..cases.random_cases import random_cases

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
             result_line(f"batched_simulator[{law}]", rows[law]["ratio"], ref_per_case,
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
         result_line("batched_simulator", ratio, totals["baseline"], totals["candidate"],
               totals["diff"], note))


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

    from ..cases.random_cases import random_cases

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
             result_line(f"contract_checks[{law}]", base_t / cand_t, base_t, cand_t, 0.0 if same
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


def bench_case_scaling(cfg, emit):
    from solvers.simulators.batch import simulate_batch

    from ..cases.random_cases import random_cases

    cases = random_cases(max(max(cfg["sweep_sizes"]), max(cfg["worker_cases"])), seed=1,
                         duration=cfg["duration"])
    simulate_batch(cases[:4], "lagrange")  # warm-up (imports, caches)
    rows = []
    for n in cfg["sweep_sizes"]:
        t0 = time.perf_counter()
        simulate_batch(cases[:n], "lagrange")
        rows.append(dict(n_cases=n, seconds=time.perf_counter() - t0))
    exp = fit_exponent([r["n_cases"] for r in rows], [r["seconds"] for r in rows])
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
         result_line(f"scaling_workers[{n}]", speedup, times[1], times[2], diff,
               f"{n} cases, 1 vs 2 worker processes over halves, efficiency {efficiency:.2f}, "
               f"{os.cpu_count()} CPUs shared with other users"))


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


from benchmark.cases.random_cases import random_cases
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
    from ..io import REPO_ROOT

    root = str(REPO_ROOT)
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
