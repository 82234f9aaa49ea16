"""Eigen-axis PD that tracks the target's motion, with gyroscopic compensation: a baseline.

This is the worked example of docs/authors-guide.md, packaged as an installable plug-in (the
same equations and the same operations, under the registry name ``eigenaxis-pd``). The target
of a case is a state at T, ``(qT, wT)``; with ``wT != 0`` it is a motion, and the law tracks
that motion, the torque-free coast of the same body through ``(qT, wT)`` at T
(:class:`solvers.core.dynamics.TargetMotion`): ``q_ref(t), w_ref(t), w_dot_ref(t)``, rates in
the target's body axes. With

    q_ref = q (x) exp(phi)          phi: rotation vector from the body to the target, body axes
    R = rotation_matrix(exp(phi))   target axes -> body axes
    e_w = R w_ref - w               rate error, body axes (= d phi/dt to first order in phi)

the commanded body acceleration and torque are

    w_dot_cmd = R w_dot_ref - w x (R w_ref) + omega_n^2 phi + 2 omega_n e_w
    M = I w_dot_cmd + w x (I w + h)

The first two terms are the acceleration, in body axes, of the target's rate as seen from the
body (``d/dt (R w_ref)``); with them ``d e_w/dt = -omega_n^2 phi - 2 omega_n e_w``, a
critically damped second-order loop of natural frequency ``omega_n = bandwidth / T`` whose
equilibrium ``phi = 0, e_w = 0`` *is* the target's motion, so the body arrives at
``(qT, wT)``. At each measurement ``phi`` is the principal branch (the short way round);
within the following sample period it is continued as the branch nearest that value, so the
command is smooth within a segment (as the simulators need) and switches to the short way
round only at a measurement.

It is a plain baseline, not a near-optimal law: a critically damped loop reaches the target
only asymptotically and spends far more torque than a planned slew. Measured with the default
``bandwidth = 12`` (the adaptive reference simulator; the batched one agrees to 4e-11 in J_M):

    case                   J_M [N^2 m^2 s]   err T [deg]   rate err T [deg/s]
    paper-1                        313.302     9.415e-03            5.974e-04
    lib-moving-target-03           531.469     9.373e-03            5.817e-04

(the paper's Lagrange law spends J_M = 9.56 on paper-1). A lower bandwidth spends less and
arrives less exactly (``bandwidth = 8``: J_M = 96.886 and 0.350 deg on paper-1). The version
of this law that regulated to the fixed attitude ``qT`` with rate error ``w - wT`` missed
paper-1 by 42.6 deg (bandwidth 8) and 28.7 deg (bandwidth 12), and the agile paper case 2 by
157.2 deg (bandwidth 8), where this one arrives within 0.011 deg: see the guide.

Conventions (slewbench's): quaternions ``[x, y, z, w]`` scalar last, inertial to body; rates,
accelerations and torques in body axes; SI units. Arrays have a leading case axis of length n.
"""

from __future__ import annotations

import numpy as np

from solvers.core.attitude import quat_from_rotvec, relative_rotvec, rotation_matrix
from solvers.core.dynamics import TargetMotion, torque_for
from solvers.laws import SlewLaw, divergence_reasons

__all__ = ["EigenAxisPD"]


class EigenAxisPD(SlewLaw):
    """Critically damped PD tracking the target's motion, rate feedback, continuous.

    Parameters
    ----------
    cases : CaseBatch
        The slews (the simulator passes a batch; a single case is a batch of one).
    bandwidth : float, optional
        ``omega_n T``, dimensionless (default 12): the terminal error falls as about
        ``(1 + b) exp(-b)`` of the initial one and the torque spent grows with it.
    """

    name = "eigenaxis-pd"
    uses_rate = True  # this law reads the body rate (a rate gyro)
    prior_samples = 0  # it needs no attitude before t = 0

    def __init__(self, cases, bandwidth=12.0):
        super().__init__(cases)
        if not bandwidth > 0:
            raise ValueError(f"bandwidth must be positive, got {bandwidth}")
        self.bandwidth = float(bandwidth)
        self.omega_n = self.bandwidth / self.cases.duration  # rad/s
        self.target = TargetMotion(self.cases)  # the target's torque-free motion through T

    def options(self):
        return {"bandwidth": self.bandwidth}

    def update_times(self):
        # continuous feedback: one measurement per sample period is only where the simulator
        # re-starts its integration and the branch of phi is chosen again
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def update(self, t, q_measured, w_measured=None):
        bad = ~(np.isfinite(q_measured).all(axis=-1) & np.isfinite(w_measured).all(axis=-1))
        q_ref, _, _ = self.target(t)
        # the short way round, chosen at the measurement and continued until the next one
        self._branch = np.where(bad[:, None], 0.0, relative_rotvec(q_measured, q_ref))
        return divergence_reasons(bad, "non-finite measurement")

    def time_scale(self, t_start, t_end):
        # the closed loop's time constant: a fixed-step integrator resolves it
        return 1.0 / self.omega_n

    def command(self, t, q, w):
        c, k = self.cases, self.omega_n
        q_ref, w_ref, w_dot_ref = self.target(t)               # target body axes
        phi = relative_rotvec(q, q_ref, self._branch)          # q_ref = q (x) exp(phi)
        R = rotation_matrix(quat_from_rotvec(phi))             # target axes -> body axes
        w_ref_b = np.einsum("nij,nj->ni", R, w_ref)            # target rate, body axes
        w_dot_ref_b = np.einsum("nij,nj->ni", R, w_dot_ref) - np.cross(w, w_ref_b)
        w_dot = w_dot_ref_b + k**2 * phi + 2.0 * k * (w_ref_b - w)
        torque = torque_for(c.inertia, c.momentum_bias, w, w_dot)  # I w_dot + w x (I w + h)
        return torque, None, None
