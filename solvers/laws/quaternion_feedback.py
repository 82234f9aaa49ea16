"""Quaternion feedback: the eigen-axis regulator of Wie, Weiss and Arapostathis, tracking the target.

Source
------
B. Wie, H. Weiss and A. Arapostathis, "Quaternion feedback regulator for spacecraft eigenaxis
rotations", Journal of Guidance, Control, and Dynamics 12(3), 375-380, 1989. Their regulator is

    M = -K q_e - C w + w x (I w)              (K = k I, C = c I)

with ``q_e`` the vector part of the error quaternion. slewbench's version adds the momentum
bias to the gyroscopic term and, for a moving target, tracks the target's motion instead of
regulating to a fixed attitude (below); for a rest-to-rest slew without bias it is the
regulator of the paper, term for term.

Frames and units (slewbench's): quaternions ``[x, y, z, w]``, scalar last, inertial to body;
body rates, accelerations and torques in body axes; SI units (s, rad, N m, kg m^2, N m s).
Arrays have a leading case axis of length n.

The law
-------
The reference is the target's own torque-free motion through ``(qT, wT)`` at T
(:class:`solvers.core.dynamics.TargetMotion`): ``q_r(t)``, ``w_r(t)``, ``w_r'(t)``, the rates in
the reference's body axes; a target at rest (``wT = 0``) is the fixed attitude ``qT``. With

    q_e = q_r^-1 (x) q = [e sin(theta/2), cos(theta/2)]   error quaternion, reference -> body
    R = rotation_matrix(q_e)                              body -> reference components
    w_rb = R^T w_r                                        reference rate in body axes
    dw = w - w_rb                                         rate error, body axes

the commanded torque is

    M = -k I q_e,vec - c I dw + I (R^T w_r' - w x w_rb) + w x (I w + h)

For ``wT = 0`` (so ``w_r = w_r' = 0``) this is ``M = -K q_e,vec - C w + w x (I w + h)`` with
``K = k I``, ``C = c I``: the regulator of the paper.

Derivation of the tracking terms. From ``q = q_r (x) q_e``, ``q' = 1/2 q (x) [w, 0]`` and
``q_r' = 1/2 q_r (x) [w_r, 0]``::

    q_e' = -1/2 [w_r, 0] (x) q_e + 1/2 q_e (x) [w, 0] = 1/2 q_e (x) [dw, 0]

(using ``[w_r, 0] (x) q_e = q_e (x) [R^T w_r, 0]``), so ``dw`` is the body rate of the error
rotation, and ``R' = R [dw x]``. The time derivative of the reference rate seen in body axes is
then ``d/dt (R^T w_r) = R^T w_r' - [dw x] R^T w_r = R^T w_r' - w x w_rb`` (since
``dw x w_rb = w x w_rb``). Euler's equation ``I w' = M - w x (I w + h)`` with the torque above
gives ``w' = R^T w_r' - w x w_rb - k q_e,vec - c dw``, hence the error dynamics

    dw' = -k q_e,vec - c dw,        q_e,vec' = 1/2 (q_e,w dw + q_e,vec x dw)

exactly (no linearisation): the same for a moving target as for a fixed one, independent of
the inertia and of the bias. The feed-forward ``I (R^T w_r' - w x w_rb)`` is the inertia times
the acceleration of the reference rate as seen from the body; the target's own gyroscopic
acceleration is inside ``w_r'`` (a torque-free motion has ``I w_r' = -w_r x (I w_r + h)``).

Eigen-axis rotation. When ``dw`` is parallel to ``e`` (at rest, ``dw = 0``, in particular)
``q_e,vec x dw = 0`` and ``dw'`` is along ``e`` too: the error rotates about the fixed axis
``e`` with ``theta'' = -k sin(theta/2) - c theta'``. For a rest-to-rest slew the body therefore
turns about the eigen-axis of ``q0^-1 qT``, whatever its inertia (this is why the gains are
proportional to the inertia; tests/test_contenders.py checks it on an asymmetric body).

Gain rule
---------
Small angles: ``q_e,vec = phi/2`` to first order in the error rotation vector ``phi`` and
``dw = phi'``, so the error dynamics are ``phi'' + c phi' + (k/2) phi = 0``. Matching
``phi'' + 2 zeta omega_n phi' + omega_n^2 phi = 0``:

    k = 2 omega_n^2,        c = 2 zeta omega_n,        omega_n = bandwidth / T.

Critically damped (``damping`` = zeta = 1, the default), the error from rest is
``phi(t) = phi(0) (1 + omega_n t) exp(-omega_n t)``, so at T a fraction ``(1 + b) e^-b`` of
the initial error remains (``b`` = bandwidth); with an initial rate error ``dw(0)`` also,
``phi(T) = [(1 + b) phi(0) + T dw(0)] e^-b``. The default ``bandwidth = 10`` is the smallest
whole number for which ``(1 + b) e^-b`` is below 1e-3 of the initial error (b = 9: 1.2e-3,
b = 10: 5.0e-4, b = 12: 8.0e-5). The price grows as ``b^3``: on a small rest-to-rest slew
through ``Phi`` the linear loop spends ``J = I^2 Phi^2 b^3 / (4 T^3)`` (from
``phi'' = Phi omega_n^2 (omega_n t - 1) exp(-omega_n t)``), ``b^3 / 48`` times the minimum
``12 I^2 Phi^2 / T^3`` of the rest-to-rest cubic: about 21 times at b = 10. For large errors
``sin(theta/2) < theta/2`` softens the loop and the residual is larger than the linear one.

What it measures
----------------
The law does not plan: it starts correcting at full gain at t = 0 and reaches the target only
asymptotically, so its gap to the optimum and its terminal error show what not planning costs.
On paper-1 (moving target, default options, adaptive reference simulator; the batched one
agrees to 3e-10 in J_M) it arrives with err_T = 0.0831 deg and a rate error of 4.36e-3 deg/s,
spending J_M = 132.894 N^2 m^2 s. Its initial errors to the target's motion are 122.7 deg and
0.949 deg/s, from which the linear loop predicts at most
``[(1 + b) |phi(0)| + T |dw(0)|] e^-b = 0.069 deg``; the 20 % more is the nonlinear loop at
large angles, softened by ``sin(theta/2) < theta/2`` (from rest at 122.7 deg the scalar loop
``theta'' = -k sin(theta/2) - c theta'`` leaves 1.44 times the linear residual).

Measurements and continuity
---------------------------
Continuous state feedback with a rate gyro (``uses_rate = True``): the command reads the true
state ``(q, w)``. ``q_e`` and ``-q_e`` are the same attitude but give opposite torques; the
short way round is the sign with a non-negative scalar part. That sign is chosen at each update
(every sample period, from the measured attitude) and held until the next, so the command is
smooth within a segment (as the simulators require) and the loop turns the short way round as
seen at the last measurement. (A sign chosen continuously, ``sign(q_e,w)``, would switch the
torque inside a segment when the error passes 180 deg.) The update does nothing else.

:meth:`QuaternionFeedbackLaw.time_scale` is the loop's time constant ``1/omega_n``, so the
batched fixed-step integrator resolves it.
"""

from __future__ import annotations

import numbers

import numpy as np

from ..core.attitude import cross, quat_conjugate, quat_multiply, quat_normalize
from ..core.dynamics import TargetMotion, torque_for
from .base import SlewLaw, divergence_reasons

__all__ = ["QuaternionFeedbackLaw", "tracking_command", "error_quaternion", "pd_gains"]


def pd_gains(bandwidth, damping, duration):
    """Gains ``k = 2 omega_n^2``, ``c = 2 zeta omega_n`` with ``omega_n = bandwidth / T``.

    Parameters
    ----------
    bandwidth : float
        ``b = omega_n T`` (dimensionless, positive).
    damping : float
        ``zeta`` (dimensionless, positive).
    duration : float
        T (s).

    Returns
    -------
    omega_n, k, c : float
        Natural frequency (rad/s), attitude gain ``k`` (1/s^2, per unit of the quaternion's
        vector part) and rate gain ``c`` (1/s).
    """
    omega_n = float(bandwidth) / float(duration)
    return omega_n, 2.0 * omega_n**2, 2.0 * float(damping) * omega_n


def error_quaternion(q, q_ref, sign=None):
    """Error quaternion ``q_ref^-1 (x) q`` (reference to body), unit, with a chosen sign.

    Parameters
    ----------
    q : array_like, shape (n, 4)
        Attitudes ``[x, y, z, w]``, inertial to body.
    q_ref : array_like, shape (n, 4)
        Reference attitudes ``[x, y, z, w]``, inertial to reference.
    sign : array_like, shape (n,), optional
        +1 or -1 per case; default: the sign that makes the scalar part non-negative.

    Returns
    -------
    q_err : ndarray, shape (n, 4)
        ``sign * q_ref^-1 (x) q``, normalised.
    sign : ndarray, shape (n,)
        The sign used.
    """
    q_err = quat_normalize(quat_multiply(quat_conjugate(q_ref), q))
    if sign is None:
        sign = np.where(q_err[..., 3] < 0.0, -1.0, 1.0)
    return q_err * np.asarray(sign, dtype=float)[..., None], np.asarray(sign, dtype=float)


def tracking_command(q, w, q_ref, w_ref, w_dot_ref, sign, k, c, inertia, bias):
    """Quaternion-feedback torque that tracks a reference motion (module docstring).

    ``M = -k I q_e,vec - c I (w - R^T w_ref) + I (R^T w_ref' - w x R^T w_ref) + w x (I w + h)``
    with ``q_e = sign * q_ref^-1 (x) q`` and ``R = rotation_matrix(q_e)`` (applied as
    ``R^T v = v - 2 s (u x v) + 2 u x (u x v)`` for ``q_e = [u, s]``). On the reference
    (``q = q_ref``, ``w = w_ref``) it is the feed-forward ``I w_ref' + w_ref x (I w_ref + h)``.

    Parameters
    ----------
    q, w : ndarray, shape (n, 4) and (n, 3)
        Attitude (inertial to body) and body rate (rad/s, body axes).
    q_ref, w_ref, w_dot_ref : ndarray, shape (n, 4), (n, 3), (n, 3)
        Reference attitude (inertial to reference), rate and acceleration (rad/s, rad/s^2,
        reference body axes); ``w_ref = w_dot_ref = None`` for a reference at rest (the same
        torque as zeros, computed without the frame change).
    sign : ndarray, shape (n,)
        Sign of the error quaternion (+1 or -1), held within a segment.
    k, c : float or ndarray, shape (n,)
        Attitude and rate gains (1/s^2, 1/s): ``K = k I``, ``C = c I``.
    inertia : ndarray, shape (n, 3, 3)
        Inertia (kg m^2, body axes).
    bias : ndarray, shape (n, 3)
        Momentum bias (N m s, body axes).

    Returns
    -------
    torque : ndarray, shape (n, 3)
        Commanded torque (N m, body axes).
    w_ref_b, w_dot_ref_b : ndarray, shape (n, 3)
        The reference rate in body axes and its time derivative seen from the body (rad/s,
        rad/s^2): the desired rate and acceleration.
    """
    q_err, _ = error_quaternion(q, q_ref, sign)
    u, s = q_err[:, :3], q_err[:, 3:]
    k = np.asarray(k, dtype=float)[..., None] if np.ndim(k) else float(k)
    c = np.asarray(c, dtype=float)[..., None] if np.ndim(c) else float(c)
    if w_ref is None:  # a reference at rest: w_rb = 0, the regulator of the paper
        w_ref_b = w_dot_ref_b = np.zeros_like(w)
    else:  # R^T w_ref and R^T w_ref' in one call
        w_ref_b, w_dot_ref_b = _to_body(u[:, None], s[:, None], np.stack([w_ref, w_dot_ref], 1))
        w_dot_ref_b = w_dot_ref_b - cross(w, w_ref_b)
    w_dot = w_dot_ref_b - k * u - c * (w - w_ref_b)
    return torque_for(inertia, bias, w, w_dot), w_ref_b, w_dot_ref_b  # I w_dot + w x (I w + h)


def _to_body(u, s, v):
    # R(q_e)^T v for q_e = [u, s] (reference -> body): v - 2 s (u x v) + 2 u x (u x v), for
    # the two vectors v[:, 0], v[:, 1]
    uxv = cross(u, v)
    out = v - 2.0 * s * uxv + 2.0 * cross(u, uxv)
    return out[:, 0], out[:, 1]


class QuaternionFeedbackLaw(SlewLaw):
    """Wie-Weiss-Arapostathis quaternion feedback (K = k I, C = c I), tracking the target.

    Continuous state feedback with a rate gyro; see the module docstring for the law, its
    derivation, the gain rule and what it measures.

    Parameters
    ----------
    cases : CaseBatch, Case or sequence of Case
        Uses ``qT``, ``wT`` (the target's motion), ``duration``, ``sample_period``, inertia and
        momentum bias.
    bandwidth : float, optional
        ``b = omega_n T`` (dimensionless, > 0; default 10): a critically damped loop leaves
        ``(1 + b) e^-b`` (5.0e-4) of an initial error at rest at T.
    damping : float, optional
        Damping ratio ``zeta`` of the small-angle error dynamics (> 0; default 1, critical).

    Attributes
    ----------
    omega_n, k, c : float
        Natural frequency (rad/s) and the gains ``k = 2 omega_n^2`` (1/s^2),
        ``c = 2 zeta omega_n`` (1/s).
    """

    name = "quaternion-feedback"
    uses_rate = True
    prior_samples = 0

    def __init__(self, cases, bandwidth=10.0, damping=1.0):
        super().__init__(cases)
        for label, value in (("bandwidth", bandwidth), ("damping", damping)):
            if not (isinstance(value, numbers.Real) and not isinstance(value, bool)
                    and np.isfinite(value) and value > 0):
                raise ValueError(f"{label} must be a positive number, got {value!r}")
        self.bandwidth, self.damping = float(bandwidth), float(damping)
        b = self.cases
        self.omega_n, self.k, self.c = pd_gains(self.bandwidth, self.damping, b.duration)
        # a target at rest is the fixed attitude qT; a moving one its torque-free motion
        self._static = not np.any(b.wT)
        self._target = None if self._static else TargetMotion(b)
        self._qT = np.asarray(b.qT, dtype=float)
        self._sign = np.ones(b.n)

    def options(self):
        return {"bandwidth": self.bandwidth, "damping": self.damping}

    def reference(self, t):
        """The target's motion at ``t``: attitude, rate and acceleration (reference axes).

        Parameters
        ----------
        t : float
            Time (s) in ``[0, T + dt]``.

        Returns
        -------
        q_ref : ndarray, shape (n, 4)
            Attitude ``[x, y, z, w]``, inertial to reference.
        w_ref, w_dot_ref : ndarray, shape (n, 3)
            Rate (rad/s) and acceleration (rad/s^2) in reference body axes.
        """
        if self._static:
            zero = np.zeros((self.cases.n, 3))
            return self._qT, zero, zero
        return self._target(t)

    def update_times(self):
        # continuous feedback: the sample times are only where the sign of q_e is chosen again
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def update(self, t, q_measured, w_measured=None):
        bad = ~(np.isfinite(q_measured).all(axis=-1) & np.isfinite(w_measured).all(axis=-1))
        q_ref, _, _ = self.reference(t)
        q_meas = np.where(bad[:, None], q_ref, q_measured)  # finite rows for bad cases
        # the short way round at the measurement (scalar part >= 0), held until the next one
        _, self._sign = error_quaternion(q_meas, q_ref)
        return divergence_reasons(bad, "non-finite measurement")

    def time_scale(self, t_start, t_end):
        # the closed loop's time constant: a fixed-step integrator resolves it
        return 1.0 / self.omega_n

    def command(self, t, q, w):
        b = self.cases
        if self._static:  # the regulator: M = -K q_e,vec - C w + w x (I w + h)
            return tracking_command(q, w, self._qT, None, None, self._sign, self.k, self.c,
                                    b.inertia, b.momentum_bias)
        q_ref, w_ref, w_dot_ref = self._target(t)
        return tracking_command(q, w, q_ref, w_ref, w_dot_ref, self._sign, self.k, self.c,
                                b.inertia, b.momentum_bias)
