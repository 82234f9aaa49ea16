"""Plan, then track: the certified optimum followed by a time-varying LQR (TVLQR).

Source: trajectory tracking by a finite-horizon linear-quadratic regulator on the dynamics
linearised about a nominal optimal trajectory (B. D. O. Anderson and J. B. Moore, *Optimal
Control: Linear Quadratic Methods*, Prentice Hall 1990, the finite-horizon regulator and the
tracking problem), with the weights by Bryson's rule (A. E. Bryson and Y.-C. Ho, *Applied
Optimal Control*, Hemisphere 1975) and the attitude error as the rotation vector of the error
quaternion, the multiplicative error of attitude estimation and control (F. L. Markley and
J. L. Crassidis, *Fundamentals of Spacecraft Attitude Determination and Control*, Springer
2014).

Plan
    At construction, the certified minimum-torque optimum of each case
    (:func:`solvers.optimal_control.optimum.solve_optimum`, default
    :class:`~solvers.optimal_control.optimum.OptimumOptions`; the NLPs are built once per
    process by the optimal-control layer). The reference ``q_ref(t)``, ``w_ref(t)``,
    ``M_ref(t)`` is the optimum's *continuous* solution, its collocation polynomials on the
    final mesh (:class:`solvers.optimal_control.collocation_plan.CollocationPlan`), not an interpolation
    of samples: noise-free and with the exact model the body follows it to the collocation
    error (the feedback only corrects that), and the closed loop is within 1e-7 of J* on the
    paper's cases.
Error state (6)
    ``delta = [dtheta, dw]``: ``dtheta`` the rotation vector of ``q_ref(t)^-1 (x) q(t)`` (body
    axes; principal branch), ``dw = w - w_ref`` (each in its own body axes, which differ by
    ``dtheta``; the linearisation below accounts for it).
Linearisation (analytic; :func:`error_dynamics`)
    From ``q = q_ref (x) exp(dtheta)`` and Euler's equation with bias, to first order::

        dtheta' = -[w_ref x] dtheta + dw
        dw'     = I^-1 ([(I w_ref + h) x] - [w_ref x] I) dw + I^-1 dM

    so ``A(t) = [[-[w_ref x], I3], [0, I^-1 ([(I w_ref + h) x] - [w_ref x] I)]]`` and
    ``B = [[0], [I^-1]]`` (tests/test_planners.py checks both against finite differences of
    the nonlinear error dynamics).
Weights (Bryson's rule: each weight the inverse square of the largest acceptable value)
    From the slew's own scales: the eigen-angle ``Theta`` of ``q0^-1 qT`` (at least 1 deg),
    the optimum's RMS torque ``M_s = sqrt(J* / T)`` (at least ``I_c Theta / T^2``, ``I_c =
    trace(I) / 3``) and the option ``tolerance`` ``eps`` (default 0.01): acceptable attitude
    error ``theta_max = eps Theta``, torque ``M_max = M_s``, rate error ``w_max = theta_max
    omega_c`` with ``omega_c = sqrt(M_s / (I_c theta_max))``, the natural frequency the
    attitude weight gives the closed loop::

        Q = diag(theta_max^-2 I3, w_max^-2 I3),    R = M_max^-2 I3.

    On a rigid body of inertia ``I_c`` this places the tracking loop at ``omega_c`` with a
    damping ratio of about 0.87 (for a rest-to-rest slew ``omega_c ~ sqrt(3.5 / eps) / T``,
    about 19 / T at ``eps = 0.01``).
Riccati equation
    ``-P' = A^T P + P A - P B R^-1 B^T P + Q``, integrated backwards once from T to 0 (scipy
    ``solve_ivp``, DOP853, ``rtol`` the option ``riccati_rtol``, dense output) in the
    variables normalised by ``theta_max``, ``w_max`` and ``M_max``. Its end value ``P(T)`` is
    the stabilising solution of the algebraic Riccati equation of ``(A(T), B, Q, R)``, so that
    the gain does not fade out towards T (with ``P(T) = 0`` the loop would open at the end,
    where the terminal error is measured).
Feedback (sampled, zero-order hold)
    At each update ``t_k = k dt`` the measured attitude and rate (``uses_rate = True``) give
    ``delta_k``; over ``[t_k, t_k+1)`` the torque is ``M(t) = M_ref(t) - K(t_k) delta_k`` with
    ``K = R^-1 B^T P``: the reference polynomial plus a correction held over the segment. The
    command depends on time only within a segment (``state_feedback = False``), like a flight
    computer's, and the loop's bandwidth ``omega_c`` is well below the sample rate for the
    benchmark's cases (``omega_c dt = 0.1`` to 0.3 on the paper's cases).
A case whose optimum is not certified
    is :meth:`not_applicable`, with the optimum's status and message: a tracking law without a
    certified plan has nothing to track (a failed search, or an infeasible duration under an
    actuator limit, has no plan at all), and tracking an uncertified one would compare the
    law against something other than J*. Such a case is not simulated.
A tracking error that reaches 180 degrees
    (the rotation vector's branch point, where ``dtheta`` jumps) is a divergence of the case.

Options
-------
tolerance
    ``eps`` of Bryson's rule above (default 0.01): the acceptable attitude error as a share of
    the slew angle. Smaller is a stiffer loop.
riccati_rtol
    Relative tolerance of the backward Riccati integration (default 1e-8).

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates and torques
in body axes; SI units.
"""

from __future__ import annotations

import numpy as np

from ..core.attitude import quat_conjugate, quat_multiply, rotvec_from_quat, skew
from ..laws.base import SlewLaw, divergence_reasons

__all__ = ["TVLQRLaw", "error_dynamics", "tracking_error", "bryson_weights",
           "DIVERGENCE_ANGLE"]

#: A tracking error this large (rad) is a divergence: the principal rotation vector of the
#: error quaternion jumps at 180 degrees.
DIVERGENCE_ANGLE = np.pi - 0.05


def error_dynamics(inertia, inertia_inv, bias, w_ref):
    """``A``, ``B`` of the linearised error dynamics about ``w_ref`` (module docstring).

    Parameters
    ----------
    inertia, inertia_inv : array_like, shape (3, 3)
        Inertia (kg m^2, body axes) and its inverse.
    bias : array_like, shape (3,)
        Momentum bias (N m s, body axes).
    w_ref : array_like, shape (..., 3)
        Reference body rate(s) (rad/s, body axes).

    Returns
    -------
    A : ndarray, shape (..., 6, 6)
        ``d delta' / d delta`` with ``delta = [dtheta, dw]``.
    B : ndarray, shape (6, 3)
        ``d delta' / d dM``.
    """
    inertia = np.asarray(inertia, dtype=float)
    inertia_inv = np.asarray(inertia_inv, dtype=float)
    w_ref = np.asarray(w_ref, dtype=float)
    H = np.einsum("ij,...j->...i", inertia, w_ref) + np.asarray(bias, dtype=float)
    Wx = skew(w_ref)
    A = np.zeros(w_ref.shape[:-1] + (6, 6))
    A[..., 0:3, 0:3] = -Wx
    A[..., 0:3, 3:6] = np.eye(3)
    A[..., 3:6, 3:6] = inertia_inv @ (skew(H) - Wx @ inertia)
    B = np.zeros((6, 3))
    B[3:6] = inertia_inv
    return A, B


def tracking_error(q_ref, w_ref, q, w):
    """The error state ``[rotvec(q_ref^-1 (x) q), w - w_ref]``.

    Parameters
    ----------
    q_ref, q : array_like, shape (..., 4)
        Reference and actual attitudes ``[x, y, z, w]``, inertial to body.
    w_ref, w : array_like, shape (..., 3)
        Reference and actual body rates (rad/s, body axes).

    Returns
    -------
    ndarray, shape (..., 6)
        ``[dtheta (rad, body axes, principal), dw (rad/s)]``.
    """
    dq = quat_multiply(quat_conjugate(q_ref), q)
    return np.concatenate([rotvec_from_quat(dq), np.asarray(w, float) - np.asarray(w_ref, float)],
                          axis=-1)


def bryson_weights(case, J_star, tolerance):
    """Bryson's-rule scales of a slew (module docstring).

    Parameters
    ----------
    case : Case
        The slew (inertia, q0, qT, duration).
    J_star : float
        Its optimal cost (N^2 m^2 s).
    tolerance : float
        ``eps``: acceptable attitude error as a share of the slew angle.

    Returns
    -------
    theta_max, w_max, M_max : float
        Acceptable attitude error (rad), rate error (rad/s) and torque (N m); ``Q =
        diag(theta_max^-2 I3, w_max^-2 I3)``, ``R = M_max^-2 I3``.
    """
    T = case.duration
    ic = float(np.trace(case.inertia) / 3.0)
    theta = max(case.slew_angle, np.radians(1.0))
    theta_max = tolerance * theta
    M_max = max(np.sqrt(max(J_star, 0.0) / T), ic * theta / T**2)
    omega_c = np.sqrt(M_max / (ic * theta_max))
    return theta_max, theta_max * omega_c, M_max


class TVLQRLaw(SlewLaw):
    """The certified optimum tracked by a time-varying LQR (see the module docstring).

    Parameters
    ----------
    cases : CaseBatch, Case or sequence of Case
        Uses the whole case (the optimum is solved for each).
    tolerance : float, optional
        ``eps`` of Bryson's rule (acceptable attitude error per radian of slew).
    riccati_rtol : float, optional
        Relative tolerance of the backward Riccati integration.

    Attributes
    ----------
    optima : list of OptimumResult
        The optimum of each case.
    plans : list of CollocationPlan or None
        Each case's reference (None where not applicable).
    """

    name = "tvlqr"
    uses_rate = True

    def __init__(self, cases, tolerance=0.01, riccati_rtol=1e-8):
        super().__init__(cases)
        from ..optimal_control.collocation_plan import CollocationPlan
        from ..optimal_control.optimum import solve_optimum

        if not 0.0 < float(tolerance) < 1.0:
            raise ValueError(f"tolerance must be in (0, 1), got {tolerance}")
        if not 0.0 < float(riccati_rtol) < 1e-2:
            raise ValueError(f"riccati_rtol must be in (0, 1e-2), got {riccati_rtol}")
        self.tolerance, self.riccati_rtol = float(tolerance), float(riccati_rtol)
        b = self.cases
        self._inapplicable = [""] * b.n
        self.optima, self.plans, self._riccati = [], [], []
        self._scales = []
        for i, case in enumerate(b.cases):
            opt = solve_optimum(case)
            self.optima.append(opt)
            if opt.status != "certified":
                self._inapplicable[i] = (f"no certified plan to track: the optimum is "
                                         f"{opt.status} ({opt.message})")
                self.plans.append(None)
                self._riccati.append(None)
                self._scales.append(None)
                continue
            plan = CollocationPlan.from_optimum(opt)
            scales = bryson_weights(case, opt.J, self.tolerance)
            self.plans.append(plan)
            self._scales.append(scales)
            self._riccati.append(self._solve_riccati(case, plan, scales))
        self._hold = np.zeros((b.n, 3))  # the correction -K(t_k) delta_k of the segment

    def _solve_riccati(self, case, plan, scales):
        """Dense solution of the normalised Riccati equation, backwards from T."""
        from scipy.integrate import solve_ivp
        from scipy.linalg import solve_continuous_are

        T = case.duration
        theta_max, w_max, M_max = scales
        D = np.concatenate([np.full(3, theta_max), np.full(3, w_max)])
        _, B = error_dynamics(case.inertia, case.inertia_inv, case.momentum_bias, np.zeros(3))
        Bn = B * M_max / D[:, None]  # normalised: x = D^-1 delta, u = dM / M_max
        BBt = Bn @ Bn.T

        def A_n(t):
            A, _ = error_dynamics(case.inertia, case.inertia_inv, case.momentum_bias,
                                  plan.rate(t)[0])
            return A * D[None, :] / D[:, None]

        P_T = solve_continuous_are(A_n(T), Bn, np.eye(6), np.eye(3))
        P_T = 0.5 * (P_T + P_T.T)

        def rhs(t, p):
            P = p.reshape(6, 6)
            A = A_n(t)
            PA = P @ A
            dP = -(PA + PA.T - P @ BBt @ P + np.eye(6))
            return dP.ravel()

        atol = self.riccati_rtol * float(np.max(np.abs(P_T)))
        sol = solve_ivp(rhs, (T, 0.0), P_T.ravel(), method="DOP853", rtol=self.riccati_rtol,
                        atol=atol, dense_output=True)
        if not sol.success:
            raise RuntimeError(f"the Riccati integration failed: {sol.message}")
        # gain in physical units: dM = -M_max Bn^T P(t) D^-1 delta
        left = M_max * Bn.T

        def gain(t):
            P = sol.sol(float(t)).reshape(6, 6)
            return left @ (0.5 * (P + P.T)) / D[None, :]

        return gain

    def gain(self, i, t):
        """The feedback gain ``K(t) = R^-1 B^T P(t)`` of a case.

        Parameters
        ----------
        i : int
            Case index in the batch (a case with a plan).
        t : float
            Time (s) in [0, T].

        Returns
        -------
        ndarray, shape (3, 6)
            N m per unit of ``delta = [dtheta (rad), dw (rad/s)]``: ``dM = -K delta``.
        """
        return self._riccati[i](t)

    def options(self):
        return {"tolerance": self.tolerance, "riccati_rtol": self.riccati_rtol}

    def not_applicable(self):
        return None if not any(self._inapplicable) else list(self._inapplicable)

    def update_times(self):
        b = self.cases
        return np.arange(b.n_samples) * b.sample_period

    def update(self, t, q_measured, w_measured=None):
        b = self.cases
        bad = np.zeros(b.n, dtype=bool)
        hold = np.zeros((b.n, 3))
        for i, plan in enumerate(self.plans):
            if plan is None:
                continue
            delta = tracking_error(plan.attitude(t)[0], plan.rate(t)[0], q_measured[i],
                                   w_measured[i])
            if not (np.all(np.isfinite(delta))
                    and np.linalg.norm(delta[:3]) < DIVERGENCE_ANGLE):
                bad[i] = True
                continue
            hold[i] = -self.gain(i, t) @ delta
        self._hold = hold
        return divergence_reasons(bad, "tracking error reached 180 deg (or is not finite)")

    @property
    def state_feedback(self):
        """False: within a segment the command is the reference plus a held correction."""
        return False

    def time_scale(self, t_start, t_end):
        # the reference torque is a polynomial on each mesh interval of the optimum
        spans = [p.interval for p in self.plans if p is not None]
        return min(spans) if spans else None

    def _reference(self, times):
        b = self.cases
        times = np.asarray(times, dtype=float)  # a 0-d time: the plans' scalar fast path
        M = np.zeros((b.n, times.size, 3))
        w_des = np.zeros((b.n, times.size, 3))
        w_dot = np.zeros((b.n, times.size, 3))
        for i, plan in enumerate(self.plans):
            if plan is None:
                continue
            _, w_des[i], w_dot[i], M[i] = plan.evaluate(times)
            M[i] += self._hold[i]
        return M, w_des, w_dot

    def command(self, t, q, w):
        M, w_des, w_dot = self._reference(float(t))
        return M[:, 0], w_des[:, 0], w_dot[:, 0]

    def feedforward(self, times):
        return self._reference(times)
