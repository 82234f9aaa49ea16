"""The fixed-step integrator of the batched simulator: :class:`RK4Integrator`.

A **fixed-step classic Runge-Kutta 4** scheme on all cases of a batch at once (the reference,
:mod:`solvers.simulators.adaptive`, runs adaptive DOP853 per case); the contract is
:class:`~solvers.simulators.integrator.Integrator`'s and the loop
(:func:`solvers.simulators.loop.run_loop`) is shared. The step rules:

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
(:class:`~solvers.simulators.actuated.ActuatedLaw`) and measures ``saturated_fraction`` by quadratic
interpolation of the saturation margin through each step's stage values (start, middle,
end). A fixed step integrates the kink at a bound crossing to O(h^2) only, so a segment in
which some case's command crosses one of its bounds (seen at the stages) is integrated again
with ``KINK_REFINEMENT`` times more steps, for the whole batch (a neighbour's result then moves
within the accuracy above). Measured against the reference on paper case 1 (180 s; 0.35 and
0.2 N m norm, 0.2 N m box; lagrange and osculating): J_M within 7e-11 relative for norm bounds,
7e-7 for the box, saturated_fraction within 3e-9 (tests/test_saturation.py checks 1e-6 for
both). Without a limit nothing of this runs: the path is the one above, step for step.

Cases may differ in inertia (full matrices), momentum bias and boundary conditions (one
duration and sample period per batch: :func:`~solvers.simulators.batch.simulate_batch` groups
them). The dynamics are :mod:`solvers.core.dynamics`' array functions, the same definitions
the reference integrates: :func:`~solvers.core.dynamics.angular_acceleration` and, for the
kinematics, :func:`~solvers.core.dynamics.quat_derivative_batched` (the formula of
:func:`~solvers.core.dynamics.quat_derivative` with the dot product summed in this
integrator's own order, ``einsum``, so that its results stay bit for bit what they were).

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.attitude import quat_normalize
from ..core.dynamics import angular_acceleration, quat_derivative_batched
from .integrator import Integrator, Segment

__all__ = ["RK4Integrator", "coast_batched", "time_above_zero", "DEFAULT_STEPS_PER_INTERVAL",
           "MAX_STEP_ANGLE", "KINK_REFINEMENT", "DEFAULT_TERMINAL_RESOLUTION"]

#: RK4 steps per sample period (rounded up to a multiple of ``samples_per_interval``).
DEFAULT_STEPS_PER_INTERVAL = 10
#: At most this rotation (rad) per RK4 step: more steps in a segment when a body spins fast.
MAX_STEP_ANGLE = 0.01
#: Step refinement of a segment in which a command crosses its actuator bound.
KINK_REFINEMENT = 32
#: Osculating feedback: at least this many RK4 steps per second of remaining time ``T - t``.
DEFAULT_TERMINAL_RESOLUTION = 160.0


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
        return (quat_derivative_batched(q, w),
                angular_acceleration(inertia, inertia_inv, bias, w, 0.0))

    for _ in range(n_steps):
        k1q, k1w = f(q, w)
        k2q, k2w = f(q + 0.5 * h * k1q, w + 0.5 * h * k1w)
        k3q, k3w = f(q + 0.5 * h * k2q, w + 0.5 * h * k2w)
        k4q, k4w = f(q + h * k3q, w + h * k3w)
        q = q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        w = w + h / 6.0 * (k1w + 2 * k2w + 2 * k3w + k4w)
    return quat_normalize(q), w


class RK4Integrator(Integrator):
    """Fixed-step classic RK4 on a batch, with the step rules of the module docstring.

    The contract (what ``coast`` and ``segment`` do, the law they see, saturation) is
    :class:`~solvers.simulators.integrator.Integrator`'s.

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
        super().__init__()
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
        n_grid, length = len(grid), t1 - t0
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
        actuated = law.limited  # time at the bound and kinks are measured only under a limit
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
                return quat_derivative_batched(q, w), angular_acceleration(
                    b.inertia, b.inertia_inv, b.momentum_bias, w, M), M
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
                return quat_derivative_batched(q, w), angular_acceleration(
                    b.inertia, b.inertia_inv, b.momentum_bias, w, M), M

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
            g = law.margins(loads)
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


def time_above_zero(g_start, g_mid, g_end, h):
    """Time during which a sampled function is positive, interpolated quadratically per step.

    On each step of length ``h`` the function is replaced by the parabola through its values
    at the start, the middle and the end; the measure of the set where the parabola is
    positive is computed exactly (roots in closed form).

    Parameters
    ----------
    g_start, g_mid, g_end : ndarray, shape (..., s)
        Values at the start, middle and end of each of ``s`` steps.
    h : float
        Step length (s).

    Returns
    -------
    ndarray, shape (...)
        Time (s) during which the interpolant is positive, summed over the steps.
    """
    c, gm, g1 = (np.asarray(x, dtype=float) for x in (g_start, g_mid, g_end))
    a = 2.0 * (c + g1 - 2.0 * gm)  # p(s) = a s^2 + b s + c on s in [0, 1]
    b = g1 - c - a
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = b * b - 4.0 * a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        quadratic = np.abs(a) > 1e-12 * (np.abs(b) + np.abs(c))
        r1 = np.where(quadratic, (-b - sq) / (2.0 * a), -c / b)
        r2 = np.where(quadratic, (-b + sq) / (2.0 * a), -c / b)
    ok = np.isfinite(r1) & np.isfinite(r2) & (~quadratic | (disc >= 0))
    r1 = np.clip(np.where(ok, r1, 0.0), 0.0, 1.0)
    r2 = np.clip(np.where(ok, r2, 0.0), 0.0, 1.0)
    points = np.sort(np.stack([np.zeros_like(c), r1, r2, np.ones_like(c)], axis=-1), axis=-1)
    mids = 0.5 * (points[..., 1:] + points[..., :-1])
    positive = (a[..., None] * mids + b[..., None]) * mids + c[..., None] > 0
    return h * np.sum(np.where(positive, np.diff(points, axis=-1), 0.0), axis=(-2, -1))

