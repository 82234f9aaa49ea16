"""What an integrator of the closed loop is: the contract, written once, and the segment it
returns.

An integrator is the only thing that differs between the simulators: the loop
(:func:`solvers.simulators.loop.run_loop`) owns the law, the measurements, divergence and the
metrics, and asks the integrator to move the bodies. Each integrator is one module:
:mod:`solvers.simulators.adaptive` (scipy's DOP853 per segment, the reference) and
:mod:`solvers.simulators.rk4` (fixed-step classic Runge-Kutta on the whole batch at once).

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["Integrator", "Segment", "history_grid"]


class Integrator:
    """Base class of the integrators: the contract every integrator of the loop obeys.

    The loop calls two methods and reads two attributes; nothing else about an integrator is
    known to it.

    ``coast(batch, q, w, duration)``
        Torque-free motion of every case of ``batch`` (a :class:`~solvers.core.case.CaseBatch`,
        the truth) over ``duration`` seconds from attitudes ``q`` (n, 4) and body rates ``w``
        (n, 3); a negative duration integrates backwards (the attitudes before t = 0). Returns
        ``(q_end, w_end)``, the attitudes normalised.

    ``segment(batch, law, t0, t1, q, w, alive, grid)``
        The closed loop of every case over ``[t0, t1]``, the time between two of the law's
        update times (the law has been updated at ``t0``), from the state ``(q, w)`` at
        ``t0``. ``alive`` (n,) marks the cases still running: the others get zero torque and
        their results are ignored. ``grid`` (g,) are the history nodes of the segment
        (:func:`history_grid`), at which the integrator reports the state and the torque.
        Returns a :class:`Segment`. The integrator never steps across ``t1`` (the law's
        command may jump there) and integrates J_M = int M^T M dt (Eq 52) and
        Jr = int |w'| dt (Eq 64) as extra states.

    ``options``
        A dict recorded in every result (e.g. the fixed step count); may be empty.

    ``times_law``
        Whether one call of the law serves one case, so that the loop may measure the law's
        CPU time per update (true for the reference, which runs one case at a time).

    **The law an integrator sees** is always an
    :class:`~solvers.simulators.actuated.ActuatedLaw` (the loop wraps every law, with a no-op
    actuator when no case has a limit or an actuator error): ``law.command(t, q, w)`` and
    ``law.feedforward(times)`` return the torque the actuator *delivers*, and the integrator
    uses that torque everywhere (dynamics, J_M, histories). When ``law.state_feedback`` is
    false the command depends on time only, and an integrator may evaluate it once for many
    times with ``feedforward``. ``law.time_scale(t0, t1)`` is the shortest time over which the
    command changes appreciably (``None``: no constraint), for a fixed-step integrator's step.

    **Saturation.** When ``law.limited`` is true (some case has a torque bound) the delivered
    torque is a continuous but non-smooth function of the command: where the command enters
    or leaves the bound the right-hand side has a kink. The integrator then fills
    ``Segment.saturated_time``, the time each case's command spent above its bound, measured
    from the **saturation margin** ``g(t) = max_c load_c(t) / (1 + SATURATION_RTOL) - 1``
    (:meth:`~solvers.simulators.actuated.ActuatedLaw.actuate` returns the loads,
    :meth:`~solvers.simulators.actuated.ActuatedLaw.margins` turns them into ``g``; ``load_c``
    is ``|M_i| / b_i`` for each bounded axis of a box, ``|M| / b`` for a norm bound), which is
    positive exactly when :func:`~solvers.core.actuator.saturate_torque` flags the command as
    saturated. The adaptive integrator stops at each zero of each ``load_c - 1`` (an event),
    so that it never steps across a kink and the onsets are located to round-off; the
    fixed-step one interpolates ``g`` quadratically through each step's stage values. When
    ``law.limited`` is false, ``saturated_time`` is ``None`` and none of this runs.

    A subclass sets ``options`` and ``times_law`` and implements both methods.
    """

    #: Whether the loop measures the law's CPU time per update (one case per call).
    times_law = False

    def __init__(self):
        self.options = {}

    def coast(self, batch, q, w, duration):
        """Torque-free motion of every case over ``duration`` (s; negative: backwards).

        Parameters
        ----------
        batch : CaseBatch
            The cases (the truth).
        q, w : ndarray, shape (n, 4) and (n, 3)
            Initial attitudes (inertial to body) and body rates (rad/s, body axes).
        duration : float
            Coast time (s).

        Returns
        -------
        q_end, w_end : ndarray, shape (n, 4) and (n, 3)
            Unit attitudes and body rates after the coast.
        """
        raise NotImplementedError

    def segment(self, batch, law, t0, t1, q, w, alive, grid):
        """Integrate the closed loop of every case over ``[t0, t1]`` (class docstring).

        Parameters
        ----------
        batch : CaseBatch
            The cases (the truth).
        law : ActuatedLaw
            The law seen through the actuator, updated at ``t0``.
        t0, t1 : float
            The segment (s).
        q, w : ndarray, shape (n, 4) and (n, 3)
            State at ``t0``.
        alive : ndarray of bool, shape (n,)
            Cases still running (the others get no torque).
        grid : ndarray, shape (g,)
            History nodes (:func:`history_grid`).

        Returns
        -------
        Segment
        """
        raise NotImplementedError


@dataclasses.dataclass
class Segment:
    """What an integrator returns for one segment of a batch (n cases, g grid nodes).

    Attributes
    ----------
    q, w : ndarray, shape (n, 4) and (n, 3)
        State at the end of the segment.
    J_M, Jr : ndarray, shape (n,)
        Increments of the two cost integrals over the segment.
    q_grid, w_grid, M_grid : ndarray, shape (n, g, 4), (n, g, 3), (n, g, 3)
        State and commanded torque at the history grid nodes (:func:`history_grid`).
    w_des, w_dot_des : ndarray, shape (n, g, 3), or None
        The law's desired rate and acceleration at the nodes, where it has them.
    ok : ndarray of bool, shape (n,)
        False for a case the integrator could not advance (``failure`` says why).
    failure : str
        Reason for the failed cases (``"integration failed: ..."``).
    evaluations : int
        Right-hand-side evaluations (0 when not counted).
    saturated_time : ndarray, shape (n,), or None
        Time (s) within the segment during which the command exceeded the actuator's bound
        (the measure of ``{t : g(t) > 0}``,
        :meth:`~solvers.simulators.actuated.ActuatedLaw.margins`); ``None`` when no case of the batch has a limit (``law.limited`` false).
    """

    q: np.ndarray
    w: np.ndarray
    J_M: np.ndarray
    Jr: np.ndarray
    q_grid: np.ndarray
    w_grid: np.ndarray
    M_grid: np.ndarray
    w_des: np.ndarray | None
    w_dot_des: np.ndarray | None
    ok: np.ndarray
    failure: str = ""
    evaluations: int = 0
    saturated_time: np.ndarray | None = None


def history_grid(t0, t1, dt, samples_per_interval):
    """History nodes of a segment: ``samples_per_interval`` per sample period, ``t1`` excluded.

    Parameters
    ----------
    t0, t1 : float
        The segment (s).
    dt : float
        Sample period (s).
    samples_per_interval : int
        Nodes per sample period.

    Returns
    -------
    ndarray, shape (g,)
        Node times (s), ``g >= 1``, the first ``t0``.
    """
    n_pts = max(2, int(np.ceil(samples_per_interval * (t1 - t0) / dt)) + 1)
    return np.linspace(t0, t1, n_pts)[:-1]

