"""The re-integration check of an optimal-control solution: its torque integrated with scipy
through :mod:`solvers.core.dynamics`, independent of the CasADi model.

One integration (:func:`integrate_segments`: DOP853, segment by segment, since the torque is
discontinuous between segments, on the single-state right-hand side
:func:`solvers.core.dynamics.rigid_body_rhs_1d`), used by both routes:

* :func:`resimulate`: the minimum-torque optimum, its torque polynomial on each LGR mesh
  interval, with ``J = integral M.M dt`` integrated as an extra state;
* :func:`reintegrate_segments`: the piecewise torques of the minimum-time route
  (:mod:`solvers.optimal_control.min_time`), the terminal errors only.

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates and
torques in body axes; SI units (s, rad/s, N m), deg and deg/s in the reported errors.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..core.attitude import eigen_angle
from ..core.dynamics import rigid_body_rhs_1d
from .problem import Scale

__all__ = ["integrate_segments", "resimulate", "reintegrate_segments"]


def integrate_segments(case, segments, rtol, atol, cost=False) -> np.ndarray:
    """Integrate the body under piecewise torques from ``(case.q0, case.w0)`` with DOP853.

    Each segment is one ``solve_ivp`` call from the end state of the previous one. The
    right-hand side is :func:`solvers.core.dynamics.rigid_body_rhs_1d` (the same numbers as
    the array functions of :mod:`solvers.core.dynamics`, at a fraction of their overhead).

    Parameters
    ----------
    case : Case
        The slew (inertia, its inverse, momentum bias, ``q0``, ``w0``).
    segments : sequence of (float, float, callable)
        ``(t_start, t_end, torque)``: the time span of the segment (s, the integration
        variable) and the body torque ``torque(t)`` (N m, 3 components) at time ``t`` of that
        span.
    rtol : float
        DOP853 relative tolerance.
    atol : array_like
        DOP853 absolute tolerances, one per state (7, or 8 with ``cost``).
    cost : bool, optional
        Integrate ``M.M`` as an eighth state (starting at 0).

    Returns
    -------
    ndarray, shape (7,) or (8,)
        The end state: quaternion ``[x, y, z, w]`` (not normalised), body rate (rad/s) and,
        with ``cost``, ``integral M.M dt`` (N^2 m^2 s).

    Raises
    ------
    RuntimeError
        If an integration fails.
    """
    inertia, inertia_inv, bias = (np.asarray(a, dtype=float).tolist() for a in
                                  (case.inertia, case.inertia_inv, case.momentum_bias))
    y = np.concatenate([case.q0, case.w0, [0.0]] if cost else [case.q0, case.w0])
    for t_a, t_b, torque in segments:
        if cost:
            def rhs(t, yy, torque=torque):
                mx, my, mz = torque(t)
                qx, qy, qz, qw, wx, wy, wz, _ = yy.tolist()
                return (*rigid_body_rhs_1d((qx, qy, qz, qw), (wx, wy, wz), (mx, my, mz),
                                           inertia, inertia_inv, bias),
                        mx * mx + my * my + mz * mz)
        else:
            def rhs(t, yy, torque=torque):
                qx, qy, qz, qw, wx, wy, wz = yy.tolist()
                return rigid_body_rhs_1d((qx, qy, qz, qw), (wx, wy, wz), torque(t),
                                         inertia, inertia_inv, bias)

        sol = solve_ivp(rhs, (t_a, t_b), y, method="DOP853", rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"re-integration failed: {sol.message}")
        y = sol.y[:, -1]
    return y


def resimulate(case, tr, x, qT_target, wT_target):
    """Integrate the optimal torque polynomial with scipy (:mod:`solvers.core.dynamics`),
    interval by interval (the torque is discontinuous at mesh points):
    :func:`integrate_segments` with the cost, the torque polynomial evaluated by Horner's rule
    in Python floats.

    Parameters
    ----------
    case : Case
        The slew (inertia, bias, q0, w0, T).
    tr : LGRTranscription
        The mesh of ``x``.
    x : ndarray
        Decision vector (scaled variables).
    qT_target, wT_target : ndarray
        The target: quaternion ``[x, y, z, w]`` inertial to body, body rate (rad/s).

    Returns
    -------
    dict
        ``J`` (re-integrated, N^2 m^2 s), ``err_T_deg`` (eigen-angle to the target),
        ``rate_err_T_deg_s`` and ``quat_norm_T``.

    Raises
    ------
    RuntimeError
        If the integration fails.
    """
    T = case.duration
    ic = Scale.of(case.inertia, T).inertia
    N = tr.N
    Jscale = max(abs(tr.scaled_cost(x)) * ic**2 / T**3, 1e-300)
    atol = np.concatenate([np.full(4, 1e-14), np.full(3, 1e-16), [1e-15 * Jscale]])
    segments = []
    for k in range(N):
        nodes, vals = tr.control_polynomial(x, k)
        vals = vals * ic / T**2
        t_a, t_b = k * T / N, (k + 1) * T / N

        # monomial coefficients of the interpolating torque polynomial (Vandermonde solve,
        # exact for d <= 9 nodes in [0, 1]), highest degree first for Horner's rule
        coeffs = np.linalg.solve(np.vander(nodes, increasing=True), vals.T)  # (d, 3)
        (lead_x, lead_y, lead_z), *lower = coeffs[::-1].tolist()

        def torque(t, t_a=t_a, lower=lower, lead=(lead_x, lead_y, lead_z)):
            s = (t - t_a) * N / T
            mx, my, mz = lead
            for cx, cy, cz in lower:
                mx, my, mz = mx * s + cx, my * s + cy, mz * s + cz
            return mx, my, mz

        segments.append((t_a, t_b, torque))
    y = integrate_segments(case, segments, 1e-12, atol, cost=True)
    qf, wf = y[:4], y[4:7]
    return {
        "J": float(y[7]),
        "err_T_deg": float(np.degrees(eigen_angle(qf, qT_target))),
        "rate_err_T_deg_s": float(np.degrees(np.linalg.norm(wf - wT_target))),
        "quat_norm_T": float(np.linalg.norm(qf)),
    }


def reintegrate_segments(case, segments, q_target):
    """Integrate torque segments ``(duration, torque_function(t_local))`` with DOP853 through
    :mod:`solvers.core.dynamics` (:func:`integrate_segments`, each segment from its local time
    0): the re-integration check of the minimum-time route
    (:mod:`solvers.optimal_control.min_time`).

    Parameters
    ----------
    case : Case
        The slew (inertia, bias, q0, w0, wT).
    segments : sequence of (float, callable)
        Durations (s) and body torques (N m) as functions of the time since the segment's
        start.
    q_target : array_like, shape (4,)
        The target attitude ``[x, y, z, w]`` (inertial to body).

    Returns
    -------
    dict
        ``err_T_deg`` (eigen-angle to ``q_target``), ``rate_err_T_deg_s`` (to ``case.wT``) and
        ``quat_norm_T``.
    """
    y = integrate_segments(case, [(0.0, duration, torque) for duration, torque in segments],
                           1e-13, np.concatenate([np.full(4, 1e-15), np.full(3, 1e-16)]))
    return {"err_T_deg": float(np.degrees(eigen_angle(y[:4], q_target))),
            "rate_err_T_deg_s": float(np.degrees(np.linalg.norm(y[4:] - case.wT))),
            "quat_norm_T": float(np.linalg.norm(y[:4]))}
