"""Batched closed-loop simulation: many cases under one law, one fixed-step integrator.

:func:`simulate_batch` is the fast path behind sweeps. The law and the loop are the reference's
(:func:`solvers.simulators.loop.run_loop`, contract in :mod:`solvers.laws`): the same law object
decides, the same loop measures (same noise draws in the same order), coasts, books
divergence and computes the metrics. What differs is the integrator,
:class:`~solvers.simulators.rk4.RK4Integrator` (fixed-step classic RK4 on all cases of a batch
at once; its step rules and accuracy against the reference are in :mod:`solvers.simulators.rk4`),
instead of the reference's adaptive DOP853 per case. Cases with different (duration, sample
period) are grouped and run as separate batches; with ``workers`` the batch is split across
processes.

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally, metrics in degrees as in
:class:`solvers.simulators.results.SimulationResult`.
"""

from __future__ import annotations

import numpy as np

from ..core.case import CaseBatch
from ..laws.registry import resolve_law
from .loop import run_loop
from .results import SimulationOptions, SimulationResult
from .rk4 import (
    DEFAULT_STEPS_PER_INTERVAL,
    DEFAULT_TERMINAL_RESOLUTION,
    KINK_REFINEMENT,
    MAX_STEP_ANGLE,
    RK4Integrator,
)

__all__ = ["simulate_batch", "RK4Integrator", "DEFAULT_STEPS_PER_INTERVAL",
           "DEFAULT_TERMINAL_RESOLUTION", "MAX_STEP_ANGLE", "KINK_REFINEMENT"]


def simulate_batch(cases, law="lagrange", options: SimulationOptions | None = None,
                   steps_per_interval: int = DEFAULT_STEPS_PER_INTERVAL,
                   terminal_resolution: float = DEFAULT_TERMINAL_RESOLUTION,
                   histories: bool = False, workers: int = 1, seeds=None,
                   **law_options) -> list[SimulationResult]:
    """Run one law on many cases at once (see the module docstring).

    Parameters
    ----------
    cases : sequence of Case
        Any mix of bodies and boundary conditions; cases with different (duration,
        sample_period) are run as separate groups.
    law : str, type or LawSpec
        A law name or spec, a law class or a :class:`~solvers.laws.registry.LawSpec`
        (:func:`solvers.laws.resolve_law`).
    options : SimulationOptions, optional
        ``samples_per_interval`` (history / peak-torque grid), ``noise_arcsec`` and ``seed`` are
        honoured as in the reference; ``rtol``/``atol`` do not apply (fixed step).
    steps_per_interval : int
        RK4 steps per sample period, rounded up to a multiple of ``samples_per_interval``.
    terminal_resolution : float
        At least this many RK4 steps per :meth:`~solvers.laws.SlewLaw.time_scale` of a segment
        (the osculating feedback: per second of time remaining, Eq 1 stiffens as
        ``1/(T - t)``).
    histories : bool
        Also return the time histories (``SimulationResult.history``) on the sample grid.
    workers : int
        With more than one, chunks of the batch run in that many processes.
    seeds : sequence of int, optional
        One measurement-noise seed per case (e.g. many noise draws of one case as one batch);
        default: every case uses ``options.seed``, as the reference does.
    **law_options
        The law's options (e.g. ``terminal_margin`` for osculating).

    Returns
    -------
    list of SimulationResult
        In the order of ``cases``; ``seconds`` is the group's wall time divided by its size and
        ``rhs_evaluations`` is 0 (not counted). A law that raises or breaks the contract gives
        ``status = "error"`` for every case of its group (:func:`~solvers.simulators.loop.
        run_loop`).
    """
    options = options or SimulationOptions()
    spec = resolve_law(law, law_options)  # unknown names and options fail before any work
    cases = list(cases)
    if seeds is not None and len(list(seeds)) != len(cases):
        raise ValueError(f"seeds: expected {len(cases)} seeds (one per case), got "
                         f"{len(list(seeds))}")
    if steps_per_interval < 1:
        raise ValueError(f"steps_per_interval must be >= 1, got {steps_per_interval}")
    if workers > 1 and len(cases) > 1:
        return _parallel(cases, spec, options,
                         (steps_per_interval, terminal_resolution, histories), workers, seeds)
    integrator = RK4Integrator(options.samples_per_interval, steps_per_interval,
                               terminal_resolution)
    groups: dict = {}
    for i, case in enumerate(cases):
        groups.setdefault((case.duration, case.sample_period), []).append(i)
    out = [None] * len(cases)
    for idx in groups.values():
        batch = CaseBatch([cases[i] for i in idx])
        res = run_loop(batch, spec, integrator, options,
                       seeds=None if seeds is None else [list(seeds)[i] for i in idx],
                       histories=histories)
        for i, r in zip(idx, res):
            r.rhs_evaluations = 0
            out[i] = r
    return out


def _chunk_worker(args):
    cases, spec, options, (steps, resolution, histories), seeds = args
    return simulate_batch(cases, spec, options, steps, resolution, histories, 1, seeds)


def _parallel(cases, spec, options, settings, workers, seeds):
    import multiprocessing as mp

    bounds = np.linspace(0, len(cases), workers + 1).round().astype(int)
    chunks = [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
    with ctx.Pool(len(chunks)) as pool:
        parts = pool.map(_chunk_worker, [(cases[a:b], spec, options, settings,
                                          None if seeds is None else list(seeds)[a:b])
                                         for a, b in chunks])
    return [r for part in parts for r in part]
