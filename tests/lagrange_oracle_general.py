"""An independent re-implementation of the paper's Lagrange law for any rigid body.

The sphere oracle (tests/lagrange_oracle.py) is exact for ``I 1`` without momentum bias only;
this one takes any inertia matrix (full 3 x 3, principal axes not along the body axes) and
any momentum bias, so paper case 3 (the asymmetric body of Figs 9-13) and biased bodies have
an independent check as well. On a spherical unbiased body it is the sphere oracle's special
case: they agree to ~1e-14 in J_M once the sphere oracle's Magnus steps are converged
(tests/test_lagrange_oracle_general.py). The sphere oracle stays: it is faster (no ODE
solver) and its body rate is exact, so it is the cheaper check where it applies.

What is independent of ``solvers/`` (nothing of it is imported):

- attitudes are rotation matrices (``R`` with the body axes in inertial components as its
  columns); the rigid body is integrated as ``(R, w)``, 12 states, ``R' = R [w x]`` and
  ``I w' = M - w x (I w + h)``, with scipy's DOP853 at ``rtol`` 1e-13 over each sample period
  (slewbench integrates quaternions, with its own right-hand sides). The integrator reads the
  commanded torque, a function of time only within a segment, from a degree-24 Chebyshev
  interpolant of the exact torque on the segment (for speed: one batched evaluation per
  segment instead of one per stage); its error is checked in every segment at the quadrature
  nodes and must stay below 1e-13 of the peak (observed ~2e-15);
- the measurement at ``t = -dt`` is this module's own backward torque-free integration of the
  same equations from ``(q0, w0)`` (slewbench: ``propagate_torque_free``, or RK4 in the batch);
- rotation vectors are ``scipy.spatial.transform.Rotation.as_rotvec`` of ``R_k^T R_j``
  (slewbench: its own quaternion logarithm ``relative_rotvec``);
- the cubic of each update is numpy's exact polynomial fit through the four rotation vectors
  at ``-dt, 0, T_k, T_k + dt`` (slewbench: the Lagrange basis of Eqs 45-48 on the backward and
  forward differences, Eqs 28-29 and 56-58);
- the desired rate and acceleration come from the exponential of a block-triangular matrix
  (``lagrange_oracle.desired_rate_and_acceleration``; slewbench: the right Jacobian of Eqs 3-4
  with power series near zero);
- ``J_M`` is a 12-node Gauss-Legendre quadrature of ``|M|^2`` of the exact commanded torque
  over each segment (slewbench: an extra ODE state, or the RK4 stages in the batch).

Helpers reused from tests/lagrange_oracle.py (themselves independent of ``solvers/``): ``expm``
via ``desired_rate_and_acceleration``, ``_hat`` and the nearest-branch rule ``_nearest_branch``.

What is shared with slewbench, because the repository fixes it (docs/conventions.md,
docs/interpretation.md), not because code is shared:

- quaternions ``[x, y, z, w]``, inertial to body, ``q' = 1/2 q (x) [w, 0]`` with ``w`` the body
  rate (``R(t + h) = R(t) exp([w h] x)`` for a constant rate); rotation vectors on the right,
  ``q_j = q_k (x) exp(phi)``;
- the measurement times ``t_k = k dt``, ``k = 0 .. N - 1``, and the four nodes of the cubic;
- the branch rule: ``phi_{k|N}`` the branch ``phi + 2 pi n u`` nearest the previous update's
  value (principal at k = 0), ``phi_{k|N+1}`` the branch nearest ``phi_{k|N}``; the backward
  rotation vector (to ``t_k - dt``) principal;
- ``q(-dt)``: the torque-free coast of the true body from ``(q0, w0)`` backwards over dt;
- the torque between measurements: the feedforward of Eq 59 at the *desired* rate,
  ``M = I w_hat' + w_hat x (I w_hat + h)`` (the measured rate is never used);
- ``J_M = int_0^T |M|^2 dt``, no 1/2 factor;
- the case's numbers (``Case`` fields in SI units: ``w0`` in rad/s, inertia as a 3 x 3 matrix).

A model that differs from the truth (``Case.model``) is followed as the repository defines
it: the law's torque and target from the model, the integrated body and the measurement at
-dt from the truth. Not covered: noise, actuator limits and errors (a case with a limit or an
error is refused).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.polynomial import Polynomial, chebyshev
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from lagrange_oracle import _hat, _nearest_branch, desired_rate_and_acceleration

#: DOP853 tolerances of the body's integration (state: R, 9 entries of order 1, and w in rad/s)
RTOL = 1e-13
ATOL = 1e-15
#: Gauss-Legendre nodes per segment for J_M (|M|^2 is analytic within a segment; 12 nodes are
#: converged to rounding on the cases of the tests, see test_oracle_is_converged)
GAUSS_NODES = 12
#: The integrator reads the commanded torque (a function of time only within a segment) from
#: a Chebyshev interpolant of this degree on the segment, built from the exact torque at the
#: Chebyshev points; its error at the quadrature nodes must be below CHEB_CHECK of the peak
CHEB_DEGREE = 24
CHEB_CHECK = 1e-13
_CHEB_X = np.cos(np.pi * (np.arange(CHEB_DEGREE + 1) + 0.5) / (CHEB_DEGREE + 1))


class OracleRun(NamedTuple):
    """Result of :func:`lagrange_run`."""

    cost: float
    """J_M = int_0^T |M|^2 dt (N^2 m^2 s)."""
    attitude: Rotation
    """The attitude at T."""
    rate: np.ndarray
    """The body rate at T (rad/s, body axes)."""
    torque: np.ndarray
    """The commanded torque at ``k dt + f dt`` for the requested fractions f, shape (N, F, 3)."""
    target_rotvecs: np.ndarray
    """``phi_{k|N}`` of every update, shape (N, 3) (rad, frame of measurement k)."""
    interpolation_error: float
    """Largest error of the torque interpolant at the quadrature nodes, relative to the
    segment's peak torque."""


def _body_rhs(inertia, inertia_inv, bias, torque_at):
    """Right-hand side of ``(R, w)``: ``R' = R [w x]``, ``w' = I^-1 (M - w x (I w + h))``."""

    def rhs(t, y):
        R, w = y[:9].reshape(3, 3), y[9:]
        w_dot = inertia_inv @ (torque_at(t) - np.cross(w, inertia @ w + bias))
        return np.concatenate([(R @ _hat(w)).ravel(), w_dot])

    return rhs


def _propagate(R, w, t0, t1, rhs, rtol=RTOL, atol=ATOL):
    sol = solve_ivp(rhs, (t0, t1), np.concatenate([R.ravel(), w]), method="DOP853",
                    rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"oracle integration failed: {sol.message}")
    y = sol.y[:, -1]
    # back onto SO(3) (the drift is at the tolerance); scipy's from_matrix takes the nearest
    # rotation
    return Rotation.from_matrix(y[:9].reshape(3, 3)).as_matrix(), y[9:].copy()


def coast_torque_free(R, w, inertia, bias, duration, rtol=RTOL, atol=ATOL):
    """``(R, w)`` after a torque-free coast of ``duration`` s (negative: backwards)."""
    inertia = np.asarray(inertia, dtype=float)
    rhs = _body_rhs(inertia, np.linalg.inv(inertia), np.asarray(bias, dtype=float),
                    lambda t: np.zeros(3))
    return _propagate(R, w, 0.0, float(duration), rhs, rtol, atol)


def _log(R_from, R_to):
    """Principal rotation vector of ``R_from^T R_to`` (the frame of ``R_from``)."""
    return Rotation.from_matrix(R_from.T @ R_to).as_rotvec()


def _cubic(nodes, values):
    """Power-series coefficients in local time ``s`` of the exact cubic through the points,
    shape (4, 3) (numpy's fit on its scaled domain, then converted to the powers of s)."""
    coef = np.zeros((4, 3))
    for i in range(3):
        c = Polynomial.fit(nodes, values[:, i], 3).convert().coef
        coef[:c.size, i] = c
    return coef


def _torque(s, coef, inertia, bias):
    """Commanded torque (Eq 59 at the desired rate) at local times ``s``, shape (..., 3)."""
    s = np.asarray(s, dtype=float)[..., None]
    c0, c1, c2, c3 = coef
    phi = c0 + s * (c1 + s * (c2 + s * c3))
    phi_d = c1 + s * (2.0 * c2 + s * 3.0 * c3)
    phi_dd = 2.0 * c2 + 6.0 * s * c3
    w_hat, w_hat_dot = desired_rate_and_acceleration(phi, phi_d, phi_dd)
    return (np.einsum("ij,...j->...i", inertia, w_hat_dot)
            + np.cross(w_hat, np.einsum("ij,...j->...i", inertia, w_hat) + bias))


def _body(case):
    inertia = np.asarray(case.inertia, dtype=float)
    if inertia.shape != (3, 3):
        inertia = np.diag(inertia)
    return inertia, np.asarray(case.momentum_bias, dtype=float)


def lagrange_run(case, torque_fractions=(), gauss_nodes=GAUSS_NODES, rtol=RTOL, atol=ATOL):
    """The Lagrange law on ``case``, noise-free, computed without ``solvers/``.

    Parameters
    ----------
    case : solvers.core.case.Case
        Only its numbers are read: inertia (3 x 3), momentum bias, duration, sample period,
        q0, w0 (rad/s), qT and qT_next. With a model (``case.model``: what the law believes)
        the law's torque uses the model's inertia and bias and its target the model's
        (qT, qT_next), while the body integrated (and the coast to -dt) is the case's own, as
        in solvers/core/case.py, *Truth and model*. A case with an actuator limit or error is
        refused.
    torque_fractions : sequence of float
        Points ``s / dt`` in [0, 1] of every segment at which to report the commanded torque.
    gauss_nodes : int
        Gauss-Legendre nodes per segment for J_M.
    rtol, atol : float
        DOP853 tolerances of the body's integration (the backward coast included).

    Returns
    -------
    OracleRun
    """
    for field in ("actuator", "actuator_error"):
        if getattr(case, field, None) is not None:
            raise ValueError(f"the oracle does not model a case's {field}")
    # the truth (integrated) and what the law believes (its torque and its target datum)
    belief = case.model if getattr(case, "model", None) is not None else case
    inertia, bias = _body(case)
    law_inertia, law_bias = _body(belief)
    inertia_inv = np.linalg.inv(inertia)
    T, dt = float(case.duration), float(case.sample_period)
    n = int(round(T / dt))
    R_T = Rotation.from_quat(belief.qT).as_matrix()
    R_T_next = Rotation.from_quat(belief.qT_next).as_matrix()
    R = Rotation.from_quat(case.q0).as_matrix()
    w = np.asarray(case.w0, dtype=float).copy()
    R_prev, _ = coast_torque_free(R, w, inertia, bias, -dt, rtol, atol)
    gauss_x, gauss_w = np.polynomial.legendre.leggauss(gauss_nodes)
    fractions = np.asarray(torque_fractions, dtype=float)
    torque = np.zeros((n, fractions.size, 3))
    targets = np.zeros((n, 3))
    reference = None
    cost = 0.0
    worst_misfit = 0.0
    for k in range(n):
        remaining = T - k * dt
        phi_N = _nearest_branch(_log(R, R_T), reference)
        phi_plus = _nearest_branch(_log(R, R_T_next), phi_N)
        reference = targets[k] = phi_N
        nodes = np.array([-dt, 0.0, remaining, remaining + dt])
        coef = _cubic(nodes, np.stack([_log(R, R_prev), np.zeros(3), phi_N, phi_plus]))

        # the torque depends on time only: one batched evaluation gives it at the quadrature
        # nodes, the requested fractions and the Chebyshev nodes of the interpolant the
        # integrator reads (degree CHEB_DEGREE; its error is checked at the quadrature nodes)
        s_all = np.concatenate([0.5 * dt * (gauss_x + 1.0), fractions * dt,
                                0.5 * dt * (_CHEB_X + 1.0)])
        M_all = _torque(s_all, coef, law_inertia, law_bias)
        M_gauss = M_all[:gauss_nodes]
        torque[k] = M_all[gauss_nodes:gauss_nodes + fractions.size]
        cost += 0.5 * dt * float(gauss_w @ np.sum(M_gauss**2, axis=1))
        series = chebyshev.chebfit(_CHEB_X, M_all[gauss_nodes + fractions.size:], CHEB_DEGREE)
        scale = max(float(np.max(np.abs(M_gauss))), 1e-300)
        misfit = np.max(np.abs(chebyshev.chebval(gauss_x, series).T - M_gauss)) / scale
        if misfit > CHEB_CHECK:
            raise RuntimeError(f"torque interpolant off by {misfit:.1e} in segment {k}")
        worst_misfit = max(worst_misfit, misfit)

        def torque_at(t, series=series):
            return chebyshev.chebval(2.0 * t / dt - 1.0, series)

        rhs = _body_rhs(inertia, inertia_inv, bias, torque_at)
        R_prev, (R, w) = R, _propagate(R, w, 0.0, dt, rhs, rtol, atol)
    return OracleRun(cost, Rotation.from_matrix(R), w, torque, targets, worst_misfit)
