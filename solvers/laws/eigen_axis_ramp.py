"""Eigen-axis ramp-coast-ramp slew: the flight-standard profile, feed-forward plus PD tracking.

Source
------
The rest-to-rest eigen-axis slew with a trapezoidal rate profile (accelerate, coast,
decelerate about the Euler axis of the rotation) flown as feed-forward with attitude and rate
feedback on the tracking error, as in flight attitude control systems and textbooks (e.g.
B. Wie, *Space Vehicle Dynamics and Control*, AIAA, on eigen-axis slews and quaternion
feedback). The feedback is the quaternion feedback of :mod:`solvers.laws.quaternion_feedback`
about this planned reference.

Frames and units (slewbench's): quaternions ``[x, y, z, w]``, scalar last, inertial to body;
body rates, accelerations and torques in body axes; SI units (s, rad, N m, kg m^2, N m s).
Arrays have a leading case axis of length n.

The profile
-----------
The rotation ``q0^-1 (x) qT = exp(Phi e)`` (principal: eigen-angle ``Phi`` in [0, pi], the short
way round; eigen-axis ``e``, whose components are the same in the body axes at q0, at qT and at
every attitude of the rotation). With ``tau = accel_fraction * T`` and the acceleration
``a = Phi / (tau (T - tau))`` the eigen-angle of the reference follows

    phi_ref'' = a on [0, tau),   0 on [tau, T - tau),   -a on [T - tau, T]

(``phi_ref(0) = phi_ref'(0) = 0``; the peak rate ``a tau`` held over ``T - tau`` turns ``Phi``), and

    q_ref(t) = q0 (x) exp(phi_ref(t) e),   w_ref = phi_ref' e,   w_ref' = phi_ref'' e.

It arrives at ``qT`` at rest at T exactly.

The torque
----------
Feed-forward plus PD feedback on the tracking error, with ``q_e = q_ref^-1 (x) q`` (reference to
body), ``R = rotation_matrix(q_e)`` and the rate error ``dw = w - R^T w_ref``::

    M = I (R^T w_ref' - w x R^T w_ref) + w x (I w + h) - k I q_e,vec - c I dw

(:func:`solvers.laws.quaternion_feedback.tracking_command`). On the reference (``q_e = 1``,
``w = w_ref``) this is exactly the feed-forward ``M_ff = I w_ref' + w x (I w + h)``
(:func:`solvers.core.dynamics.torque_for` of the reference rate and acceleration, the
gyroscopic term included for an asymmetric body or a momentum bias); off it the tracking error
obeys ``dw' = -k q_e,vec - c dw`` exactly (derivation in
:mod:`solvers.laws.quaternion_feedback`). The body starts on the reference (``q_ref(0) = q0``,
``w_ref(0) = 0 = w0``), so in an exact simulation the feedback stays zero and the body flies
the profile; it corrects only what the simulation or the measurement adds.

Gain rule: the one of :mod:`solvers.laws.quaternion_feedback`, ``k = 2 omega_n^2``,
``c = 2 zeta omega_n``, ``omega_n = bandwidth / T`` (small-angle error dynamics
``phi'' + 2 zeta omega_n phi' + omega_n^2 phi = 0`` with ``q_e,vec = phi/2``); defaults
``bandwidth = 10``, ``damping = 1``: a tracking error is reduced to ``(1 + b) e^-b = 5.0e-4``
within the slew and the loop's time constant ``T/10`` is shorter than the ramps (``T/3``), so
it follows the profile's features.

Choice of ``accel_fraction``
----------------------------
For a spherical body (``I`` scalar) without bias the feed-forward is ``I a e`` during the
ramps and zero while coasting, so

    J = int_0^T |M|^2 dt = 2 tau I^2 a^2 = 2 I^2 Phi^2 / (tau (T - tau)^2).

``tau (T - tau)^2`` is largest where its derivative ``(T - tau)(T - 3 tau)`` vanishes, at
``tau = T/3``: then ``J = 13.5 I^2 Phi^2 / T^3``, 12.5 % above the minimum-torque cubic's
``12 I^2 Phi^2 / T^3`` (``phi = Phi (3 s^2 - 2 s^3)``, ``s = t/T``). Hence the default
``accel_fraction = 1/3``; ``1/2`` is bang-bang (no coast, ``J = 16 I^2 Phi^2 / T^3``), and
small fractions (short, hard ramps) cost ``~ 2 I^2 Phi^2 / (tau T^2)``. tests/test_contenders.py
derives the formula with sympy and checks the simulated J_M against it.

Scope
-----
The profile is defined rest to rest only: a case with ``w0 != 0`` or ``wT != 0`` (a rate
whose angle over the slew, ``|w| T``, exceeds :data:`REST_ANGLE`) is declared not applicable
(:meth:`EigenAxisRampLaw.not_applicable`; its result has ``status = "not_applicable"``).

Measurements and continuity
---------------------------
Continuous state feedback with a rate gyro (``uses_rate = True``, ``state_feedback = True``):
the command reads the true state. The acceleration of the profile jumps at ``tau`` and
``T - tau``; both are update times, and within a segment the command uses the phase of the
segment's start, so no integrator segment contains a torque jump (the adaptive integrator
keeps its order, the fixed-step one does not straddle a discontinuity). At each update the sign
of ``q_e`` is chosen with a non-negative scalar part (the short way round) and held until the
next update, as in :mod:`solvers.laws.quaternion_feedback`.
"""

from __future__ import annotations

import numbers

import numpy as np

from ..core.attitude import quat_conjugate, quat_multiply, rotvec_from_quat
from .base import SlewLaw, divergence_reasons
from .quaternion_feedback import error_quaternion, pd_gains, tracking_command

__all__ = ["EigenAxisRampLaw", "ramp_profile", "REST_ANGLE"]

#: A rate counts as rest when the angle it turns over the slew, ``|w| T``, is at most this (rad).
REST_ANGLE = 1e-9

_ACCEL, _COAST, _DECEL = 0, 1, 2


def ramp_profile(t, duration, tau, angle, phase):
    """Eigen-angle, rate and acceleration of the ramp-coast-ramp profile, on one phase's piece.

    Parameters
    ----------
    t : float
        Time (s).
    duration : float
        T (s).
    tau : float
        Ramp time (s), ``0 < tau <= T/2``.
    angle : array_like, shape (n,)
        Eigen-angle ``Phi`` of each case (rad).
    phase : int
        0 (accelerate), 1 (coast) or 2 (decelerate): the formula is that phase's, continued
        analytically beyond it (the law picks the phase of the segment, not of ``t``).

    Returns
    -------
    phi, phi_dot, phi_ddot : ndarray, shape (n,)
        Eigen-angle (rad), its rate (rad/s) and acceleration (rad/s^2).
    """
    angle = np.asarray(angle, dtype=float)
    a = angle / (tau * (duration - tau))
    if phase == _ACCEL:
        return 0.5 * a * t * t, a * t, a
    if phase == _COAST:
        return a * tau * (0.5 * tau + (t - tau)), a * tau, np.zeros_like(a)
    s = duration - t
    return angle - 0.5 * a * s * s, a * s, -a


class EigenAxisRampLaw(SlewLaw):
    """Ramp-coast-ramp about the eigen-axis, feed-forward plus PD tracking (rest to rest).

    See the module docstring for the profile, the torque, the gain rule and the choice of the
    ramp time.

    Parameters
    ----------
    cases : CaseBatch, Case or sequence of Case
        Uses ``q0``, ``qT``, ``w0``, ``wT`` (rest to rest), ``duration``, ``sample_period``,
        inertia and momentum bias.
    accel_fraction : float, optional
        ``tau / T``, in ``(0, 1/2]`` (default 1/3, the least J_M of the family; 1/2 is
        bang-bang).
    bandwidth : float, optional
        ``b = omega_n T`` of the tracking feedback (> 0; default 10).
    damping : float, optional
        Damping ratio ``zeta`` of the tracking feedback (> 0; default 1, critical).

    Attributes
    ----------
    tau : float
        Ramp time (s).
    angle : ndarray, shape (n,)
        Eigen-angle ``Phi`` of ``q0^-1 qT`` (rad, in [0, pi]).
    axis : ndarray, shape (n, 3)
        Eigen-axis ``e`` (unit; zero where ``Phi = 0``), body axes.
    omega_n, k, c : float
        Feedback natural frequency (rad/s) and gains (1/s^2, 1/s).
    """

    name = "eigen-axis-ramp"
    uses_rate = True
    prior_samples = 0

    def __init__(self, cases, accel_fraction=1.0 / 3.0, bandwidth=10.0, damping=1.0):
        super().__init__(cases)
        for label, value in (("accel_fraction", accel_fraction), ("bandwidth", bandwidth),
                             ("damping", damping)):
            if not (isinstance(value, numbers.Real) and not isinstance(value, bool)
                    and np.isfinite(value)):
                raise ValueError(f"{label} must be a finite number, got {value!r}")
        if not 0.0 < accel_fraction <= 0.5:
            raise ValueError(f"accel_fraction must be in (0, 1/2], got {accel_fraction!r}")
        if not (bandwidth > 0 and damping > 0):
            raise ValueError(f"bandwidth and damping must be positive, got {bandwidth!r}, "
                             f"{damping!r}")
        self.accel_fraction = float(accel_fraction)
        self.bandwidth, self.damping = float(bandwidth), float(damping)
        b = self.cases
        T = b.duration
        self.tau = self.accel_fraction * T
        self.omega_n, self.k, self.c = pd_gains(self.bandwidth, self.damping, T)
        phi = rotvec_from_quat(quat_multiply(quat_conjugate(b.q0), b.qT))  # principal
        self.angle = np.linalg.norm(phi, axis=-1)
        self.axis = phi / np.where(self.angle > 0, self.angle, 1.0)[:, None]
        self._q0 = np.asarray(b.q0, dtype=float)
        self._sign = np.ones(b.n)
        self._phase = _ACCEL
        tol = 1e-9 * T
        # segment boundaries at the switches (merged with a sample time within tol)
        self._switches = tuple(sorted({self.tau, T - self.tau}))
        self._tol = tol

    def options(self):
        return {"accel_fraction": self.accel_fraction, "bandwidth": self.bandwidth,
                "damping": self.damping}

    def not_applicable(self):
        b = self.cases
        rate0 = np.linalg.norm(b.w0, axis=-1)
        rateT = np.linalg.norm(b.wT, axis=-1)
        moving = (rate0 * b.duration > REST_ANGLE) | (rateT * b.duration > REST_ANGLE)
        if not moving.any():
            return None
        return [f"{self.name} is rest to rest: w0 = {np.degrees(r0):.6g} deg/s, "
                f"wT = {np.degrees(rT):.6g} deg/s" if m else ""
                for m, r0, rT in zip(moving, rate0, rateT)]

    def update_times(self):
        # The profile's acceleration (and so the feed-forward torque) jumps at tau and T - tau:
        # they are update times, so that every integrator segment lies within one phase and
        # contains no torque jump (the adaptive integrator would otherwise lose its order at
        # the jump, the fixed-step one integrate it to first order only). Any sorted times in
        # [0, T) from 0 are allowed; a switch within 1e-9 T of a sample time is that sample
        # time (no sliver segment).
        b = self.cases
        times = np.arange(b.n_samples) * b.sample_period
        extra = [s for s in self._switches
                 if s < b.duration - self._tol and np.min(np.abs(times - s)) > self._tol]
        return np.sort(np.concatenate([times, extra]))

    def _phase_of(self, t):
        # the phase a segment starting at t lies in (switch times within tol count as reached)
        if t < self.tau - self._tol:
            return _ACCEL
        if t < self.cases.duration - self.tau - self._tol:
            return _COAST
        return _DECEL

    def reference(self, t, phase=None):
        """The reference motion at ``t`` on a phase's piece (default: the current segment's).

        Parameters
        ----------
        t : float
            Time (s).
        phase : int, optional
            0, 1 or 2 (accelerate, coast, decelerate); default the phase of the current
            segment.

        Returns
        -------
        q_ref : ndarray, shape (n, 4)
            ``q0 (x) exp(phi_ref e)``, inertial to reference.
        w_ref, w_dot_ref : ndarray, shape (n, 3)
            ``phi_ref' e`` (rad/s) and ``phi_ref'' e`` (rad/s^2), reference body axes.
        """
        phase = self._phase if phase is None else phase
        phi, rate, accel = ramp_profile(float(t), self.cases.duration, self.tau, self.angle,
                                        phase)
        e = self.axis
        half = 0.5 * phi[:, None]
        q_ref = quat_multiply(self._q0, np.concatenate([e * np.sin(half), np.cos(half)], -1))
        return q_ref, rate[:, None] * e, accel[:, None] * e

    def update(self, t, q_measured, w_measured=None):
        self._phase = self._phase_of(float(t))
        bad = ~(np.isfinite(q_measured).all(axis=-1) & np.isfinite(w_measured).all(axis=-1))
        q_ref, _, _ = self.reference(t)
        q_meas = np.where(bad[:, None], q_ref, q_measured)  # finite rows for bad cases
        # the short way round at the measurement (scalar part >= 0), held until the next one
        _, self._sign = error_quaternion(q_meas, q_ref)
        return divergence_reasons(bad, "non-finite measurement")

    @property
    def state_feedback(self):
        """True: the PD feedback reads the state."""
        return True

    def time_scale(self, t_start, t_end):
        # the feedback's time constant (the feed-forward is smooth within a segment)
        return 1.0 / self.omega_n

    def command(self, t, q, w):
        b = self.cases
        q_ref, w_ref, w_dot_ref = self.reference(t)
        return tracking_command(q, w, q_ref, w_ref, w_dot_ref, self._sign, self.k, self.c,
                                b.inertia, b.momentum_bias)
