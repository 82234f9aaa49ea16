"""The continuous 2-point osculating law (Eq 1), which feeds back the measured body rate.

At every instant the commanded body angular acceleration is the initial second derivative of
the cubic (Hermite) rotation vector that leaves the current attitude with the current rate and
arrives at the target with the target rate at T:

    w_bar' = phi'' = 2 (3 phi_T - (2 w + phi_T') (T - t)) / (T - t)^2            (Eq 1)

with ``phi_T`` the target rotation vector relative to the current attitude
(``qT = q (x) exp(phi_T)``) and ``phi_T' = J_r(phi_T)^-1 wT`` its rate on arrival. The torque is
``M = I w_bar' + w x (I w + h)`` with the measured (true) state, so the body follows the command
exactly.

Eq 1 is singular at t = T. The feedback runs to ``T - eps`` (``terminal_margin``); there the last
osculating cubic is frozen and followed open loop to T, with the feedforward torque of its
desired rate and acceleration (docs/interpretation.md). The resulting terminal error is reported by
the simulator.

Branch continuity: ``phi_T`` is taken at each sample time ``k dt`` as the branch nearest its
previous value (principal at t = 0), and within a sample period as the branch nearest that.
"""

from __future__ import annotations

import numpy as np

from ..core.attitude import (
    accel_from_rotvec,
    rate_from_rotvec,
    relative_rotvec,
    rotvec_rate_from_rate,
)
from ..core.dynamics import torque_for
from ..core.polynomials import hermite_basis
from .base import SlewLaw, divergence_reasons

__all__ = ["OsculatingLaw", "osculating_acceleration", "frozen_cubic_command"]

DIVERGENCE_ANGLE = 2 * np.pi - 0.05


def osculating_acceleration(phi_T, w, wT, remaining):
    """Commanded body acceleration of Eq 1 (rad/s^2, body axes), vectorised.

    Parameters
    ----------
    phi_T : array_like, shape (..., 3)
        Target rotation vector relative to the current attitude (rad).
    w : array_like, shape (..., 3)
        Current body rate (rad/s, body axes).
    wT : array_like, shape (..., 3)
        Target body rate at T (rad/s, body axes).
    remaining : array_like, shape (...)
        ``T - t`` (s), positive.

    Returns
    -------
    ndarray, shape (..., 3)
        Commanded body angular acceleration (rad/s^2, body axes).
    """
    phi_T_dot = rotvec_rate_from_rate(phi_T, wT)
    tau = np.asarray(remaining, dtype=float)[..., None]
    return 2.0 * (3.0 * phi_T - (2.0 * np.asarray(w) + phi_T_dot) * tau) / tau**2  # Eq 1


def frozen_cubic_command(s, span, w_s, phi_T, phi_T_dot, inertia, bias):
    """Open-loop end of the law: feedforward along the last osculating cubic, vectorised.

    The Hermite cubic of the rotation vector relative to the attitude at the switch time
    leaves with ``phi = 0``, ``phi' = w_s`` (``J_r(0) = I``) and arrives ``span`` seconds later
    at ``phi_T`` with rate ``phi_T_dot``.

    Parameters
    ----------
    s : array_like, shape (...)
        Time since the switch (s).
    span : array_like
        ``T - t_switch`` (s).
    w_s, phi_T, phi_T_dot : array_like, shape (..., 3)
        Body rate at the switch (rad/s), target rotation vector (rad) and its rate (rad/s).
    inertia : ndarray, shape (3, 3) or (..., 3, 3)
        Body inertia (kg m^2, body axes).
    bias : ndarray, shape (..., 3)
        Momentum bias (N m s, body axes).

    Returns
    -------
    torque, w_hat, w_hat_dot : ndarray, shape (..., 3)
    """
    value, first, second = hermite_basis(s, span)
    phi = w_s * value[1][..., None] + phi_T * value[2][..., None] + phi_T_dot * value[3][..., None]
    phi_d = w_s * first[1][..., None] + phi_T * first[2][..., None] + phi_T_dot * first[3][..., None]
    phi_dd = (w_s * second[1][..., None] + phi_T * second[2][..., None]
              + phi_T_dot * second[3][..., None])
    w_hat = rate_from_rotvec(phi, phi_d)
    w_hat_dot = accel_from_rotvec(phi, phi_d, phi_dd)
    return torque_for(inertia, bias, w_hat, w_hat_dot), w_hat, w_hat_dot


class OsculatingLaw(SlewLaw):
    """Eq 1 in continuous feedback to ``T - terminal_margin``, then its last cubic open loop.

    Parameters
    ----------
    cases : CaseBatch, Case or sequence of Case
        Uses ``qT``, ``wT``, ``duration``, ``sample_period`` (branch bookkeeping only), inertia
        and bias.
    terminal_margin : float, optional
        ``eps`` in seconds. Default ``min(dt, T/100)``.
    """

    name = "osculating"
    uses_rate = True

    def __init__(self, cases, terminal_margin=None):
        super().__init__(cases)
        b = self.cases
        if terminal_margin is None:
            terminal_margin = min(b.sample_period, b.duration / 100.0)
        if not 0 < terminal_margin < b.duration:
            raise ValueError(f"terminal_margin must be in (0, T), got {terminal_margin}")
        self.terminal_margin = float(terminal_margin)
        self._reference = None
        self._frozen = None  # (t_switch, (w_s, phi_T, phi_T_dot)) once open loop

    def options(self):
        return {"terminal_margin": self.terminal_margin}

    @property
    def t_switch(self):
        """Time (s) from which the last osculating cubic is followed open loop."""
        return self.cases.duration - self.terminal_margin

    def update_times(self):
        b = self.cases
        times = np.arange(b.n_samples) * b.sample_period
        times = times[times < self.t_switch - 1e-12]
        return np.append(times, self.t_switch)

    def update(self, t, q_measured, w_measured=None):
        b = self.cases
        phi_T = relative_rotvec(q_measured, b.qT, self._reference)
        bad = ~(np.linalg.norm(phi_T, axis=-1) <= DIVERGENCE_ANGLE)
        phi_T = np.where(bad[:, None], 0.0, phi_T)  # finite rows for diverged cases
        self._reference = phi_T
        if t >= self.t_switch - 1e-12:
            # freeze the osculating cubic from the current state: Eq 1 is singular at T
            phi_T_dot = rotvec_rate_from_rate(phi_T, b.wT)
            w_s = np.where(bad[:, None], 0.0, np.asarray(w_measured, dtype=float))
            self._frozen = (float(t), (w_s, phi_T, phi_T_dot))
        return divergence_reasons(bad, "target rotation vector reached 360 deg")

    @property
    def state_feedback(self):
        """True in the feedback segments, False on the frozen open-loop end."""
        return self._frozen is None

    def time_scale(self, t_start, t_end):
        # Eq 1's gains grow like 1/(T - t)^2: resolve the time remaining after the segment.
        # The frozen cubic's |w_dot| (the integrand of Jr) can pass near zero, a kink that a
        # fixed step resolves only if it is fine on an absolute (1 s) scale
        if self._frozen is None:
            return self.cases.duration - t_end
        return 1.0

    def command(self, t, q, w):
        if self._frozen is not None:
            return self.feedforward(t)
        b = self.cases
        phi_T = relative_rotvec(q, b.qT, self._reference)
        w_dot = osculating_acceleration(phi_T, w, b.wT, b.duration - float(t))
        return torque_for(b.inertia, b.momentum_bias, w, w_dot), None, None

    def feedforward(self, times):
        b = self.cases
        t_switch, (w_s, phi_T, phi_T_dot) = self._frozen
        s = np.asarray(times, dtype=float) - t_switch
        extra = np.ndim(s)

        def expand(x):
            return x.reshape(x.shape[:1] + (1,) * extra + x.shape[1:])

        return frozen_cubic_command(s[None], b.duration - t_switch, expand(w_s), expand(phi_T),
                                    expand(phi_T_dot), expand(b.inertia),
                                    expand(b.momentum_bias))
