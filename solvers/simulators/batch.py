"""Batched closed-loop simulation: many cases under one law, one fixed-step integrator.

:func:`simulate_batch` is the fast path behind sweeps. The law and the loop are the reference's
(:func:`solvers.simulators.loop.run_loop`, contract in :mod:`solvers.laws`): the same law object
decides, the same loop measures (same noise draws in the same order), coasts, books
divergence and computes the metrics. What differs is the integrator, :class:`RK4Integrator`, a
**fixed-step classic Runge-Kutta 4** scheme on all cases of a batch at once, instead of the
reference's adaptive DOP853 per case:

* Each segment between two update times is cut into the reference's history grid
  (``SimulationOptions.samples_per_interval`` points per sample period) and every grid interval
  into ``m`` RK4 steps, ``m = ceil(steps_per_interval / samples_per_interval)``, raised so that
  no step turns a body by more than ``MAX_STEP_ANGLE`` and no step exceeds the law's
  :meth:`~solvers.laws.SlewLaw.time_scale` divided by ``terminal_resolution``. The torque is
  therefore evaluated exactly on the reference's sample grid, where ``peak_torque`` is taken.
* When the law says the command of a segment depends on time only (``state_feedback`` false:
  the Lagrange law, osculating-fd, the frozen end of the osculating law), it is evaluated once
  per segment for all RK stage times of all cases (:meth:`~solvers.laws.SlewLaw.feedforward`);
  ``J_M`` is then the composite Simpson rule of ``M.M``. Otherwise the command is evaluated at
  every RK stage on the stage state.
* ``J_M`` and ``Jr`` are integrated as extra RK4 states, as in the reference; the torque-free
  coasts (before t = 0 and to ``T + dt``) use the same RK4 with ``steps_per_interval`` steps per
  sample period (more for fast bodies).

Accuracy: with the defaults (10 steps per sample period; at most ``MAX_STEP_ANGLE`` = 0.01 rad
of rotation per step; for the osculating law at least 160 steps per second of remaining time
in the feedback segments near T, where Eq 1 stiffens as 1/(T - t), and in its frozen open-loop
end) J_M agrees with the reference (rtol 1e-11) to better than 1e-8 relative on random and
paper cases (tests/test_batch.py checks 1e-8 for every built-in law and the example plug-in).
The step count of a segment is common to the batch (the fastest body sets it), so a case's
result depends on its neighbours at round-off level only.

With an actuator limit the integrator gets the delivered torque
(:class:`~solvers.simulators.loop.ActuatedLaw`) and measures ``saturated_fraction`` by quadratic
interpolation of the saturation margin through each step's stage values (start, middle,
end). A fixed step integrates the kink at a bound crossing to O(h^2) only, so a segment in
which some case's command crosses one of its bounds (seen at the stages) is integrated again
with ``KINK_REFINEMENT`` times more steps, for the whole batch (a neighbour's result then moves
within the accuracy above). Measured against the reference on paper case 1 (180 s; 0.35 and
0.2 N m norm, 0.2 N m box; lagrange and osculating): J_M within 7e-11 relative for norm bounds,
7e-7 for the box, saturated_fraction within 3e-9 (tests/test_saturation.py checks 1e-6 for
both). Without a limit nothing of this runs: the path is the one above, step for step.

Cases may differ in inertia (full matrices), momentum bias and boundary conditions; cases with
different (duration, sample period) are grouped internally.

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally, metrics in degrees as in
:class:`solvers.simulators.loop.SimulationResult`.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.attitude import _cross, quat_normalize
from ..core.case import CaseBatch
from ..laws.registry import resolve_law
from .loop import (
    ActuatedLaw,
    Segment,
    SimulationOptions,
    SimulationResult,
    run_loop,
    time_above_zero,
)

__all__ = ["simulate_batch", "RK4Integrator", "DEFAULT_STEPS_PER_INTERVAL"]

#: RK4 steps per sample period (rounded up to a multiple of ``samples_per_interval``).
DEFAULT_STEPS_PER_INTERVAL = 10
#: At most this rotation (rad) per RK4 step: more steps in a segment when a body spins fast.
MAX_STEP_ANGLE = 0.01
#: Step refinement of a segment in which a command crosses its actuator bound.
KINK_REFINEMENT = 32
#: Osculating feedback: at least this many RK4 steps per second of remaining time ``T - t``.
DEFAULT_TERMINAL_RESOLUTION = 160.0


# ---------------------------------------------------------------------------------------------
# Batched rigid-body helpers (inertia (n, 3, 3), bias (n, 3); extra axes broadcast)
# ---------------------------------------------------------------------------------------------
def _matvec(A, v):
    return np.einsum("...ij,...j->...i", A, v)


def _gyro(inertia, bias, w):
    return _cross(w, _matvec(inertia, w) + bias)


def torque_batched(inertia, bias, w, w_dot):
    """``M = I w_dot + w x (I w + h)`` (Eq 53/59) with per-case inertia, broadcasting.

    Parameters
    ----------
    inertia : ndarray, shape (n, 3, 3)
        Inertia of each case (kg m^2, body axes).
    bias : ndarray, shape (n, 3)
        Momentum bias of each case (N m s, body axes).
    w : ndarray, shape (..., n, 3)
        Body rates (rad/s, body axes).
    w_dot : ndarray, shape (..., n, 3)
        Wanted body angular accelerations (rad/s^2).

    Returns
    -------
    ndarray, shape (..., n, 3)
        Torque (N m, body axes).
    """
    return _matvec(inertia, w_dot) + _gyro(inertia, bias, w)


def accel_batched(inertia, inertia_inv, bias, w, torque):
    """``w_dot = I^-1 (M - w x (I w + h))`` with per-case inertia, broadcasting.

    Parameters
    ----------
    inertia, inertia_inv : ndarray, shape (n, 3, 3)
        Inertia of each case and its inverse (kg m^2, body axes).
    bias : ndarray, shape (n, 3)
        Momentum bias of each case (N m s, body axes).
    w : ndarray, shape (..., n, 3)
        Body rates (rad/s, body axes).
    torque : ndarray, shape (..., n, 3)
        Applied torques (N m, body axes).

    Returns
    -------
    ndarray, shape (..., n, 3)
        ``w_dot`` (rad/s^2, body axes).
    """
    return _matvec(inertia_inv, torque - _gyro(inertia, bias, w))


def _quat_rate(q, w):
    # q_dot = 1/2 q (x) [w, 0] (same as solvers.core.dynamics.quat_derivative, fewer numpy calls)
    qv, qw = q[..., :3], q[..., 3:]
    vec = qw * w + _cross(qv, w)
    return 0.5 * np.concatenate([vec, -np.einsum("...i,...i->...", qv, w)[..., None]], axis=-1)


def coast_batched(q, w, inertia, inertia_inv, bias, duration, n_steps):
    """Torque-free motion of every case over ``duration`` (negative: backwards), fixed-step RK4.

    Returns ``(q_end, w_end)``, the quaternion normalised.

    Parameters
    ----------
    q : ndarray, shape (n, 4)
        Attitudes ``[x, y, z, w]``, inertial to body.
    w : ndarray, shape (n, 3)
        Body rates (rad/s, body axes).
    inertia, inertia_inv : ndarray, shape (n, 3, 3)
        Inertia of each case and its inverse (kg m^2).
    bias : ndarray, shape (n, 3)
        Momentum bias of each case (N m s).
    duration : float
        Coast time (s), the same for every case.
    n_steps : int
        RK4 steps.

    Returns
    -------
    q_end : ndarray, shape (n, 4)
    w_end : ndarray, shape (n, 3)
    """
    h = duration / n_steps
    def f(q, w):
        return _quat_rate(q, w), -_matvec(inertia_inv, _gyro(inertia, bias, w))

    for _ in range(n_steps):
        k1q, k1w = f(q, w)
        k2q, k2w = f(q + 0.5 * h * k1q, w + 0.5 * h * k1w)
        k3q, k3w = f(q + 0.5 * h * k2q, w + 0.5 * h * k2w)
        k4q, k4w = f(q + h * k3q, w + h * k3w)
        q = q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        w = w + h / 6.0 * (k1w + 2 * k2w + 2 * k3w + k4w)
    return quat_normalize(q), w



# ---------------------------------------------------------------------------------------------
# The fixed-step integrator (the only part of this path that is not shared with the reference)
# ---------------------------------------------------------------------------------------------
class RK4Integrator:
    """Fixed-step classic RK4 on a batch, with the step rules of the module docstring.

    Parameters
    ----------
    samples_per_interval : int
        History nodes per sample period (the RK4 steps are a multiple of it).
    steps_per_interval : int
        RK4 steps per sample period, rounded up to a multiple of ``samples_per_interval``.
    resolution : float
        Steps per :meth:`SlewLaw.time_scale` of a segment (at least).
    """

    def __init__(self, samples_per_interval, steps_per_interval, resolution):
        self.spi = samples_per_interval
        self.m = max(1, math.ceil(steps_per_interval / samples_per_interval))
        self.coast_steps = max(1, self.m * samples_per_interval)
        self.resolution = resolution
        self.options = {"integrator": "rk4", "steps_per_interval": self.m * samples_per_interval}

    def coast(self, b, q, w, duration):
        """Torque-free motion of every case over ``duration`` (s; negative: backwards).

        Parameters
        ----------
        b : CaseBatch
            The cases.
        q, w : ndarray, shape (n, 4) and (n, 3)
            Initial attitudes and body rates.
        duration : float
            Coast time (s).

        Returns
        -------
        q_end, w_end : ndarray, shape (n, 4) and (n, 3)
        """
        steps = _coast_steps(w, duration, self.coast_steps)
        return coast_batched(q, w, b.inertia, b.inertia_inv, b.momentum_bias, duration, steps)

    def segment(self, b, law, t0, t1, q, w, alive, grid):
        """Integrate the closed loop of every case over ``[t0, t1]`` (see ``Segment``).

        Parameters
        ----------
        b : CaseBatch
            The cases.
        law : SlewLaw
            The law, updated at ``t0``.
        t0, t1 : float
            The segment (s).
        q, w : ndarray, shape (n, 4) and (n, 3)
            State at ``t0``.
        alive : ndarray of bool, shape (n,)
            Cases still running (the others get no torque).
        grid : ndarray, shape (g,)
            History nodes; every node interval gets the same number of RK4 steps.

        Returns
        -------
        Segment
        """
        n, n_grid, length = b.n, len(grid), t1 - t0
        # fast bodies: keep the rotation per step below MAX_STEP_ANGLE (rad)
        w_max = float(np.max(np.linalg.norm(w[alive], axis=-1), initial=0.0))
        m = max(self.m, math.ceil(w_max * length / (n_grid * MAX_STEP_ANGLE)))
        scale = law.time_scale(t0, t1)
        if scale is not None:
            m = max(m, math.ceil(self.resolution * length / (n_grid * scale)))
        seg, kinks = self._segment(b, law, t0, t1, q, w, alive, grid, m)
        if kinks:
            # a command crossed its bound inside the segment: the right-hand side has a kink
            # there, which a fixed step integrates to O(h^2) only; a finer step on the few
            # segments with crossings keeps the batch within the stated agreement
            seg, _ = self._segment(b, law, t0, t1, q, w, alive, grid, m * KINK_REFINEMENT)
        return seg

    def _segment(self, b, law, t0, t1, q, w, alive, grid, m):
        """:meth:`segment` with ``m`` steps per history interval; also whether a kink was seen."""
        n, n_grid, length = b.n, len(grid), t1 - t0
        n_steps = n_grid * m
        h = length / n_steps
        mask = alive[:, None]
        w_des = w_dot_des = None
        actuated = isinstance(law, ActuatedLaw)
        loads = None  # with a limit: the loads of each bound at each RK stage, (n, 3, s, 4)
        if law.state_feedback:
            grid_des = {}
            if actuated:
                loads = np.empty((n, 3, n_steps, 4))
                stage_loads = [None]

                def command(t, q, w):
                    M, wd_des, wdd_des, stage_loads[0] = law.actuate(t, q, w)
                    return M, wd_des, wdd_des
            else:
                command = law.command

            def f(j, q, w):
                M, wd_des, wdd_des = command(t0 + 0.5 * j * h, q, w)
                M = np.where(mask, M, 0.0)
                if j % (2 * m) == 0 and wd_des is not None:
                    grid_des[j // (2 * m)] = (wd_des, wdd_des)
                return _quat_rate(q, w), accel_batched(b.inertia, b.inertia_inv,
                                                       b.momentum_bias, w, M), M
        else:
            # the command depends on time only: all half-step times of all cases in one call
            times = t0 + np.linspace(0.0, length, 2 * n_steps + 1)
            if actuated:
                M_s, wdes_s, wddes_s, half = law.actuate_feedforward(times)
                loads = np.stack([half[:, 0:-1:2], half[:, 1::2], half[:, 2::2]], axis=1)
            else:
                M_s, wdes_s, wddes_s = law.feedforward(times)
            M_s = np.where(mask[:, None], M_s, 0.0)
            idx = 2 * m * np.arange(n_grid)
            if wdes_s is not None:
                w_des, w_dot_des = wdes_s[:, idx], wddes_s[:, idx]

            def f(j, q, w):
                M = M_s[:, j]
                return _quat_rate(q, w), accel_batched(b.inertia, b.inertia_inv,
                                                       b.momentum_bias, w, M), M

        dJ, dJr = np.zeros(n), np.zeros(n)
        M_grid = np.empty((n, n_grid, 3))
        q_grid, w_grid = np.empty((n, n_grid, 4)), np.empty((n, n_grid, 3))
        stage_margins = loads is not None and law.state_feedback
        for i in range(n_steps):
            j = 2 * i
            if i % m == 0:
                q_grid[:, i // m], w_grid[:, i // m] = q, w
            k1q, k1w, M1 = f(j, q, w)
            if i % m == 0:
                M_grid[:, i // m] = M1
            if stage_margins:
                loads[:, 0, i] = stage_loads[0]
            k2q, k2w, M2 = f(j + 1, q + 0.5 * h * k1q, w + 0.5 * h * k1w)
            if stage_margins:
                loads[:, 1, i] = stage_loads[0]
            k3q, k3w, M3 = f(j + 1, q + 0.5 * h * k2q, w + 0.5 * h * k2w)
            k4q, k4w, M4 = f(j + 2, q + h * k3q, w + h * k3w)
            if stage_margins:
                loads[:, 2, i] = stage_loads[0]
            q = q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
            w = w + h / 6.0 * (k1w + 2 * k2w + 2 * k3w + k4w)
            dJ += h / 6.0 * (_sq(M1) + 2 * _sq(M2) + 2 * _sq(M3) + _sq(M4))
            dJr += h / 6.0 * (_nrm(k1w) + 2 * _nrm(k2w) + 2 * _nrm(k3w) + _nrm(k4w))
        if law.state_feedback and grid_des:
            w_des = np.stack([grid_des[g][0] for g in range(n_grid)], axis=1)
            w_dot_des = np.stack([grid_des[g][1] for g in range(n_grid)], axis=1)
        ok = np.all(np.isfinite(q), axis=-1) & np.all(np.isfinite(w), axis=-1)
        saturated_time = None
        kinks = False
        if loads is not None:
            g = ActuatedLaw.margins(loads)
            saturated_time = np.where(alive, time_above_zero(g[:, 0], g[:, 1], g[:, 2], h), 0.0)
            # a kink is any bound's crossing (one axis of a box may enter its bound while
            # another is saturated), seen at the stages
            over = (loads > 1.0).reshape(n, -1, 4)
            kinks = bool(np.any(alive[:, None] & np.any(over, axis=1) & ~np.all(over, axis=1)))
        return Segment(q=q, w=w, J_M=dJ, Jr=dJr, q_grid=q_grid, w_grid=w_grid, M_grid=M_grid,
                       w_des=w_des, w_dot_des=w_dot_des, ok=ok,
                       failure="integration failed: non-finite state",
                       saturated_time=saturated_time), kinks


def _coast_steps(w, duration, minimum):
    w_max = float(np.max(np.linalg.norm(w, axis=-1), initial=0.0))
    return max(minimum, math.ceil(w_max * abs(duration) / MAX_STEP_ANGLE))


def _sq(v):
    return np.einsum("...i,...i->...", v, v)


def _nrm(v):
    return np.sqrt(_sq(v))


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
