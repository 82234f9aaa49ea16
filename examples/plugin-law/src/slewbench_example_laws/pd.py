"""Eigen-axis PD tracking with gyroscopic compensation: a textbook baseline for slewbench.

The commanded body acceleration drives the rotation vector to the target and the rate to the
target rate, with gains of a critically damped second-order loop of natural frequency
``omega_n = bandwidth / T``:

    w_dot_cmd = omega_n^2 phi_T - 2 omega_n (w - wT)
    M = I w_dot_cmd + w x (I w + h)

where ``phi_T`` is the target rotation vector relative to the current attitude
(``qT = q (x) exp(phi_T)``, body axes) and ``w`` the measured body rate. At each measurement
``phi_T`` is the principal branch (the short way round); within the following sample period it
is continued as the branch nearest that value, so the command is smooth between measurements
(the contract asks for it: the simulators integrate each segment as one smooth problem) and
switches to the short way round only at a measurement. It is a continuous state-feedback law with a rate gyro (``uses_rate``),
not a near-optimal one: a critically damped loop reaches the target only asymptotically (the
error left at T is about ``(1 + b) exp(-b)`` of the initial one, ``b = bandwidth``: 0.3 % for
the default ``b = 8``), and it spends more torque than a planned slew. It regulates to a fixed
attitude: with a moving target (``wT != 0``) its equilibrium ``w = wT, phi_T = 0`` is not a
motion, so it trades attitude error against rate error at T (tens of degrees on paper case 1).
It is here to show the contract, and as a baseline to put in a gap table.

Conventions (slewbench's): quaternions ``[x, y, z, w]`` scalar last, inertial to body; rates,
accelerations and torques in body axes; SI units. Arrays have a leading case axis of length n.
"""

from __future__ import annotations

import numpy as np

from solvers.core.attitude import relative_rotvec
from solvers.laws import SlewLaw, divergence_reasons

__all__ = ["EigenAxisPD"]


class EigenAxisPD(SlewLaw):
    """Critically damped PD on the eigen-axis rotation vector, rate feedback, continuous.

    Parameters
    ----------
    cases : CaseBatch
        The slews (the simulator passes a batch; a single case is a batch of one).
    bandwidth : float, optional
        ``omega_n T``, dimensionless (default 8).
    """

    name = "eigenaxis-pd"
    uses_rate = True  # this law reads the body rate (a rate gyro)
    prior_samples = 0  # it needs no attitude before t = 0

    def __init__(self, cases, bandwidth=8.0):
        super().__init__(cases)
        if not bandwidth > 0:
            raise ValueError(f"bandwidth must be positive, got {bandwidth}")
        self.bandwidth = float(bandwidth)
        self.omega_n = self.bandwidth / self.cases.duration

    def options(self):
        return {"bandwidth": self.bandwidth}

    def update_times(self):
        # continuous feedback: one measurement per sample period is only where the simulator
        # re-starts its integration; the command reads the state at every instant
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def update(self, t, q_measured, w_measured=None):
        # the branch of the target rotation vector for this sample period; report cases whose
        # measurement is unusable
        bad = ~(np.all(np.isfinite(q_measured), axis=-1) & np.all(np.isfinite(w_measured),
                                                                  axis=-1))
        self._branch = np.where(bad[:, None], 0.0, relative_rotvec(q_measured, self.cases.qT))
        return divergence_reasons(bad, "non-finite measurement")

    def time_scale(self, t_start, t_end):
        # the loop's time constant: a fixed-step integrator resolves it
        return 1.0 / self.omega_n

    def command(self, t, q, w):
        b = self.cases
        phi_T = relative_rotvec(q, b.qT, self._branch)
        w_dot = self.omega_n**2 * phi_T - 2.0 * self.omega_n * (w - b.wT)
        inertia_w = np.einsum("nij,nj->ni", b.inertia, w)
        torque = np.einsum("nij,nj->ni", b.inertia, w_dot) + np.cross(w, inertia_w
                                                                      + b.momentum_bias)
        return torque, None, None
