"""Batched closed-loop simulation: many cases under one law as arrays with a leading case axis.

:func:`simulate_batch` is the fast path behind sweeps. It gives the same results as the per-case
reference :func:`solvers.simulators.simulate.simulate` (same segments between the law's update times, same
metrics, same ``"diverged"`` semantics, same measurement-noise draws) but integrates every case
of a batch at once with a **fixed-step classic Runge-Kutta 4** scheme instead of adaptive
DOP853:

* Each segment between two update times is cut into the reference's history grid
  (``SimulationOptions.samples_per_interval`` points per sample period) and every grid interval
  into ``m`` RK4 steps, ``m = ceil(steps_per_interval / samples_per_interval)``. The torque is
  therefore evaluated exactly on the reference's sample grid, which is where ``peak_torque`` is
  taken.
* For the lagrange law (and the frozen open-loop end of the osculating law) the torque within a
  segment depends on time only, so it is evaluated once per segment for all RK stage times of all
  cases in one vectorised call of :func:`solvers.laws.lagrange.lagrange_command`. ``J_M`` is then
  the composite Simpson rule of ``M.M`` (what RK4 does to an integrand of t only).
* For the osculating feedback the command is evaluated at every RK stage with
  :func:`solvers.laws.osculating.osculating_acceleration` on the stage state.
* ``J_M`` and ``Jr`` are integrated as extra RK4 states, as in the reference; the coast to
  ``T + dt`` (and the backward coast to ``q(-dt)`` of the lagrange law) use the same RK4 on the
  torque-free body with ``steps_per_interval`` steps per sample period.

Accuracy: with the defaults (10 steps per sample period; at most ``MAX_STEP_ANGLE`` = 0.01 rad
of rotation per step; for the osculating law at least 160 steps per second of remaining time
in the feedback segments near T, where Eq 1 stiffens as 1/(T - t), and in its frozen open-loop
end) J_M agrees with the reference (rtol 1e-12) to ~1e-13 relative for the lagrange law and
~3e-10 for the osculating law on random and paper cases; tests/test_batch.py checks 1e-8. The
step count of a segment is common to the batch (the fastest body sets it), so a case's result
depends on its neighbours at round-off level only. Cases may differ in inertia (full
matrices), momentum bias and boundary conditions; cases with different (duration, sample
period) are grouped internally.

Measurement noise: the reference seeds one generator per run with ``options.seed``, so every
case sees the same noise sequence; here that sequence is drawn once per group, in the same
order (``q(-dt)`` first for the lagrange law, then one 3-vector per update), so the draws and
therefore the results are the same as the reference's.

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally, metrics in degrees as in
:class:`solvers.simulators.simulate.SimulationResult`.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..core.attitude import (
    eigen_angle,
    quat_from_rotvec,
    quat_multiply,
    quat_normalize,
    relative_rotvec,
    rotvec_rate_from_rate,
)
from ..laws import get_law
from ..laws import lagrange as _lagrange
from ..laws import osculating as _osculating
from .simulate import ARCSEC, SimulationOptions, SimulationResult

__all__ = ["simulate_batch", "DEFAULT_STEPS_PER_INTERVAL"]

#: RK4 steps per sample period (rounded up to a multiple of ``samples_per_interval``).
DEFAULT_STEPS_PER_INTERVAL = 10
#: At most this rotation (rad) per RK4 step: more steps in a segment when a body spins fast.
MAX_STEP_ANGLE = 0.01
#: Osculating feedback: at least this many RK4 steps per second of remaining time ``T - t``.
DEFAULT_TERMINAL_RESOLUTION = 160.0


# ---------------------------------------------------------------------------------------------
# Batched rigid-body helpers (inertia (n, 3, 3), bias (n, 3); extra axes broadcast)
# ---------------------------------------------------------------------------------------------
def _matvec(A, v):
    return np.einsum("...ij,...j->...i", A, v)


def _cross(a, b):
    # same as np.cross(a, b) on the last axis, without its axis bookkeeping (which dominates
    # on the small (n, 3) arrays of a batch)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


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
# The group integrator
# ---------------------------------------------------------------------------------------------
class _Batch:
    """Arrays of one group of cases (same duration, sample period)."""

    def __init__(self, cases):
        self.cases = cases
        self.n = len(cases)
        self.I = np.array([c.inertia for c in cases])
        self.Iinv = np.linalg.inv(self.I)
        self.h = np.array([c.momentum_bias for c in cases])
        self.q0 = np.array([c.q0 for c in cases])
        self.w0 = np.array([c.w0 for c in cases])
        self.qT = np.array([c.qT for c in cases])
        self.wT = np.array([c.wT for c in cases])
        self.qT_next = np.array([c.qT_next for c in cases])
        self.T = cases[0].duration
        self.dt = cases[0].sample_period


def _rk4_segment(b, q, w, t0, length, n_grid, m, torque_at, record):
    """Integrate one segment with ``n_grid * m`` RK4 steps.

    ``torque_at(j, t, q, w)`` gives the torque (n, 3) at half-step index ``j`` (time
    ``t0 + j h / 2``) for stage state (q, w), and the body acceleration it produces if the law
    already knows it (the osculating feedback), else None. Returns the end state, the increments of J_M and
    Jr, and the grid-node torques (n, n_grid, 3) (and states if ``record``).
    """
    n_steps = n_grid * m
    h = length / n_steps
    dJ = np.zeros(b.n)
    dJr = np.zeros(b.n)
    M_grid = np.empty((b.n, n_grid, 3))
    rec = {"q": np.empty((b.n, n_grid, 4)), "w": np.empty((b.n, n_grid, 3))} if record else None

    def f(j, q, w):
        M, wd = torque_at(j, t0 + 0.5 * j * h, q, w)
        if wd is None:
            wd = accel_batched(b.I, b.Iinv, b.h, w, M)
        return _quat_rate(q, w), wd, M

    for i in range(n_steps):
        j = 2 * i
        k1q, k1w, M1 = f(j, q, w)
        if i % m == 0:
            M_grid[:, i // m] = M1
            if record:
                rec["q"][:, i // m] = q
                rec["w"][:, i // m] = w
        k2q, k2w, M2 = f(j + 1, q + 0.5 * h * k1q, w + 0.5 * h * k1w)
        k3q, k3w, M3 = f(j + 1, q + 0.5 * h * k2q, w + 0.5 * h * k2w)
        k4q, k4w, M4 = f(j + 2, q + h * k3q, w + h * k3w)
        q = q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        w = w + h / 6.0 * (k1w + 2 * k2w + 2 * k3w + k4w)
        dJ += h / 6.0 * (_sq(M1) + 2 * _sq(M2) + 2 * _sq(M3) + _sq(M4))
        dJr += h / 6.0 * (_nrm(k1w) + 2 * _nrm(k2w) + 2 * _nrm(k3w) + _nrm(k4w))
    return q, w, dJ, dJr, M_grid, rec


def _coast_steps(w, duration, minimum):
    w_max = float(np.max(np.linalg.norm(w, axis=-1), initial=0.0))
    return max(minimum, math.ceil(w_max * abs(duration) / MAX_STEP_ANGLE))


def _sq(v):
    return np.einsum("...i,...i->...", v, v)


def _nrm(v):
    return np.sqrt(_sq(v))


def _noise_quat(noise_row, n):
    """``exp(n)`` of one pre-drawn noise 3-vector, broadcast to n cases (or None)."""
    if noise_row is None:
        return None
    return np.broadcast_to(quat_from_rotvec(noise_row), (n, 4))


def _measure(q, noise_q):
    if noise_q is None:
        return q
    return quat_normalize(quat_multiply(q, noise_q))


def _run_group(cases, law_name, options, steps_per_interval, terminal_resolution, histories,
               law_options):
    started = time.perf_counter()
    b = _Batch(cases)
    n, T, dt = b.n, b.T, b.dt
    spi = options.samples_per_interval
    m = max(1, math.ceil(steps_per_interval / spi))
    coast_steps = max(1, m * spi)
    sigma = options.noise_arcsec * ARCSEC
    cls = get_law(law_name)
    law0 = cls(cases[0], **law_options)  # update times and options only (same for the group)
    updates = np.asarray(law0.update_times(), dtype=float)
    ends = np.append(updates[1:], T)
    n_draws = len(updates) + (0 if cls.uses_rate else 1)
    noise = (np.random.default_rng(options.seed).normal(0.0, sigma, size=(n_draws, 3))
             if sigma > 0 else None)
    draw = iter(noise) if noise is not None else None

    def next_noise():
        return _noise_quat(next(draw), n) if draw is not None else None

    q = b.q0.copy()
    w = b.w0.copy()
    J = np.zeros(n)
    Jr = np.zeros(n)
    alive = np.ones(n, dtype=bool)
    diverged_at = np.full(n, np.nan)
    reasons = [""] * n
    grid_torques = []
    hist = {k: [] for k in ("t", "q", "w", "M", "w_dot", "w_des", "w_dot_des")}

    def kill(mask, t, reason):
        for i in np.flatnonzero(mask & alive):
            diverged_at[i] = t
            reasons[i] = reason
        alive[mask] = False

    is_lagrange = law_name == "lagrange"
    if is_lagrange:
        q_prev, _ = coast_batched(b.q0, b.w0, b.I, b.Iinv, b.h, -dt,
                                  _coast_steps(b.w0, dt, coast_steps))
        q_prev = _measure(q_prev, next_noise())
        reference = None
    else:
        reference = None
        frozen = None
        margin = law0.terminal_margin
    plan = None

    for t_k, t_end in zip(updates, ends):
        length = t_end - t_k
        n_grid = max(2, int(np.ceil(spi * length / dt)) + 1) - 1
        # fast bodies: keep the rotation per step below MAX_STEP_ANGLE (rad)
        w_max = float(np.max(np.linalg.norm(w[alive], axis=-1), initial=0.0))
        m_seg = max(m, math.ceil(w_max * length / (n_grid * MAX_STEP_ANGLE)))
        if not is_lagrange and t_k < T - margin - 1e-12:
            # Eq 1's gains grow like 1/(T - t)^2: keep h below (T - t_end)/terminal_resolution
            m_seg = max(m_seg, math.ceil(terminal_resolution * length / (n_grid * (T - t_end))))
        elif not is_lagrange:
            # frozen cubic: |w_dot| (Jr) of a linear acceleration can pass near zero, a kink
            m_seg = max(m_seg, math.ceil(terminal_resolution * length / n_grid))
        q_meas = _measure(q, next_noise())
        s = np.linspace(0.0, length, 2 * n_grid * m_seg + 1)  # half-step times of the segment
        if is_lagrange:
            new = _lagrange.lagrange_plan(q_meas, q_prev, b.qT, b.qT_next, dt, reference)
            angle = np.linalg.norm(new[1], axis=-1)
            finite = np.all(np.isfinite(np.concatenate(new, axis=-1)), axis=-1)
            kill(~finite, t_k, "non-finite rotation vector")
            bad = finite & (angle > _lagrange.DIVERGENCE_ANGLE)
            for i in np.flatnonzero(bad & alive):
                reasons[i] = (f"target rotation vector reached {np.degrees(angle[i]):.1f} deg "
                              "(near 360 deg)")
                diverged_at[i] = t_k
            alive[bad] = False
            new = tuple(np.where(alive[:, None], x, 0.0) for x in new)
            plan, reference, q_prev = new, new[1], q_meas
            torque_s, wdes_s, wddes_s, _ = _lagrange.lagrange_command(
                s[None, :], T - t_k, dt, tuple(x[:, None, :] for x in plan),
                b.I[:, None], b.h[:, None])
            torque_s = np.where(alive[:, None, None], torque_s, 0.0)

            def torque_at(j, t, q, w, torque_s=torque_s):
                return torque_s[:, j], None
        else:
            phi_T = relative_rotvec(q_meas, b.qT, reference)
            bad = ~(np.linalg.norm(phi_T, axis=-1) <= _osculating.DIVERGENCE_ANGLE)
            kill(bad, t_k, "target rotation vector reached 360 deg")
            phi_T = np.where(alive[:, None], phi_T, 0.0)
            reference = phi_T
            if t_k >= T - margin - 1e-12:
                phi_T_dot = rotvec_rate_from_rate(phi_T, b.wT)
                frozen = (t_k, (w[:, None, :], phi_T[:, None, :], phi_T_dot[:, None, :]))
                torque_s, wdes_s, wddes_s = _osculating.frozen_cubic_command(
                    s[None, :], T - t_k, *frozen[1], b.I[:, None], b.h[:, None])
                torque_s = np.where(alive[:, None, None], torque_s, 0.0)

                def torque_at(j, t, q, w, torque_s=torque_s):
                    return torque_s[:, j], None
            else:
                wdes_s = wddes_s = None

                def torque_at(j, t, q, w, reference=reference, alive=alive.copy()):
                    phi = relative_rotvec(q, b.qT, reference)
                    wd = _osculating.osculating_acceleration(phi, w, b.wT, T - t)
                    wd = np.where(alive[:, None], wd, 0.0)
                    # the body follows the commanded acceleration exactly (to round-off)
                    return torque_batched(b.I, b.h, w, wd), wd

        q, w, dJ, dJr, M_grid, rec = _rk4_segment(b, q, w, t_k, length, n_grid, m_seg,
                                                 torque_at, histories)
        finite = np.all(np.isfinite(q), axis=-1) & np.all(np.isfinite(w), axis=-1)
        kill(~finite, t_k, "integration failed: non-finite state")
        q = np.where(alive[:, None], q, b.q0)
        w = np.where(alive[:, None], w, 0.0)
        q = quat_normalize(q)
        J += dJ
        Jr += dJr
        grid_torques.append(M_grid)
        if histories:
            idx = 2 * m_seg * np.arange(n_grid)
            hist["t"].append(t_k + s[idx])
            hist["q"].append(rec["q"])
            hist["w"].append(rec["w"])
            hist["M"].append(M_grid)
            hist["w_dot"].append(accel_batched(b.I[:, None], b.Iinv[:, None], b.h[:, None],
                                               rec["w"], M_grid))
            nan3 = np.full_like(M_grid, np.nan)
            hist["w_des"].append(nan3 if wdes_s is None else wdes_s[:, idx])
            hist["w_dot_des"].append(nan3 if wddes_s is None else wddes_s[:, idx])

    # the command at T itself (end of the last segment)
    if is_lagrange:
        M_T, wdes_T, wddes_T = torque_s[:, -1], wdes_s[:, -1], wddes_s[:, -1]
    else:
        M_T = torque_s[:, -1] if frozen is not None else torque_at(None, T, q, w)[0]
        wdes_T = wdes_s[:, -1] if frozen is not None else None
        wddes_T = wddes_s[:, -1] if frozen is not None else None
    grid_torques.append(M_T[:, None])
    peak = np.max(np.linalg.norm(np.concatenate(grid_torques, axis=1), axis=-1), axis=1)
    q_next, _ = coast_batched(q, w, b.I, b.Iinv, b.h, dt, _coast_steps(w, dt, coast_steps))
    err_T = np.degrees(eigen_angle(q, b.qT))
    err_next = np.degrees(eigen_angle(q_next, b.qT_next))
    rate_err = np.degrees(np.linalg.norm(w - b.wT, axis=-1))

    if histories:
        hist["t"].append(np.array([T]))
        hist["q"].append(q[:, None])
        hist["w"].append(w[:, None])
        hist["M"].append(M_T[:, None])
        hist["w_dot"].append(accel_batched(b.I, b.Iinv, b.h, w, M_T)[:, None])
        nan3 = np.full((n, 1, 3), np.nan)
        hist["w_des"].append(nan3 if wdes_T is None else wdes_T[:, None])
        hist["w_dot_des"].append(nan3 if wddes_T is None else wddes_T[:, None])
        has_desired = is_lagrange
        t_hist = np.concatenate(hist["t"])
        arrays = {k: np.concatenate(v, axis=1) for k, v in hist.items() if k != "t"}

    seconds = (time.perf_counter() - started) / n
    opts = {**options.as_dict(), **law0.options(), "integrator": "rk4",
            "steps_per_interval": m * spi}
    results = []
    for i, case in enumerate(cases):
        r = SimulationResult(law=law0.name, status="ok", options=dict(opts), seconds=seconds)
        if not alive[i]:
            r.status = "diverged"
            r.diverged_at = float(diverged_at[i])
            r.message = f"diverged at t = {diverged_at[i]:.6g} s: {reasons[i]}"
        else:
            r.J_M, r.Jr, r.peak_torque = float(J[i]), float(Jr[i]), float(peak[i])
            r.err_T_deg, r.err_T_next_deg = float(err_T[i]), float(err_next[i])
            r.rate_err_T_deg_s = float(rate_err[i])
            r.q_T, r.w_T = q[i].copy(), w[i].copy()
            if histories:
                r.history = {"t": t_hist.copy(), **{k: v[i] for k, v in arrays.items()
                                                     if has_desired or "des" not in k}}
        results.append(r)
    return results


def simulate_batch(cases, law_name="lagrange", options: SimulationOptions | None = None,
                   steps_per_interval: int = DEFAULT_STEPS_PER_INTERVAL,
                   terminal_resolution: float = DEFAULT_TERMINAL_RESOLUTION,
                   histories: bool = False, workers: int = 1,
                   **law_options) -> list[SimulationResult]:
    """Run one law on many cases at once (see the module docstring).

    Parameters
    ----------
    cases : sequence of Case
        Any mix of bodies and boundary conditions; cases with different (duration,
        sample_period) are run as separate groups.
    law_name : str
        ``"lagrange"`` or ``"osculating"``.
    options : SimulationOptions, optional
        ``samples_per_interval`` (history / peak-torque grid), ``noise_arcsec`` and ``seed`` are
        honoured as in the reference; ``rtol``/``atol`` do not apply (fixed step).
    steps_per_interval : int
        RK4 steps per sample period, rounded up to a multiple of ``samples_per_interval``.
    terminal_resolution : float
        Osculating feedback only: the step is also kept below ``(T - t_end) /
        terminal_resolution`` on a segment ending at ``t_end`` (Eq 1 stiffens as ``1/(T - t)``).
    histories : bool
        Also return the time histories (``SimulationResult.history``) on the sample grid.
    workers : int
        With more than one, chunks of the batch run in that many processes.
    **law_options
        Passed to the law's constructor (e.g. ``terminal_margin`` for osculating); the
        lagrange law's per-case ``q_before`` is not supported.

    Returns
    -------
    list of SimulationResult
        In the order of ``cases``; ``seconds`` is the group's wall time divided by its size and
        ``rhs_evaluations`` is 0 (not counted).
    """
    options = options or SimulationOptions()
    get_law(law_name)  # reject unknown names early, listing the valid ones
    if "q_before" in law_options:
        raise ValueError("simulate_batch derives q(-dt) per case (torque-free backward coast); "
                         "a single q_before option cannot apply to a batch")
    cases = list(cases)
    if steps_per_interval < 1:
        raise ValueError(f"steps_per_interval must be >= 1, got {steps_per_interval}")
    if workers > 1 and len(cases) > 1:
        return _parallel(cases, law_name, options,
                         (steps_per_interval, terminal_resolution, histories), workers,
                         law_options)
    groups: dict = {}
    for i, case in enumerate(cases):
        groups.setdefault((case.duration, case.sample_period), []).append(i)
    out = [None] * len(cases)
    for idx in groups.values():
        res = _run_group([cases[i] for i in idx], law_name, options, steps_per_interval,
                         terminal_resolution, histories, law_options)
        for i, r in zip(idx, res):
            out[i] = r
    return out


def _chunk_worker(args):
    cases, law_name, options, (steps, resolution, histories), law_options = args
    return simulate_batch(cases, law_name, options, steps, resolution, histories, 1,
                          **law_options)


def _parallel(cases, law_name, options, settings, workers, law_options):
    import multiprocessing as mp

    bounds = np.linspace(0, len(cases), workers + 1).round().astype(int)
    chunks = [cases[a:b] for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
    with ctx.Pool(len(chunks)) as pool:
        parts = pool.map(_chunk_worker, [(c, law_name, options, settings, law_options)
                                         for c in chunks])
    return [r for part in parts for r in part]
