"""The model of the slew problem as CasADi expressions: kinematics, Euler's equation with
momentum bias, the boundary conditions, the objective and the control-bound rows.

The functions take and return CasADi expressions of any kind (``SX``, ``MX`` or ``DM``) in the
scaled variables of :mod:`solvers.optimal_control.problem` (which holds the case's data for
them: :class:`~.problem.SlewParameters`, :class:`~.problem.Scale`,
:class:`~.problem.ControlBound`, :class:`~.slew_problem.SlewProblem`) so a transcription chooses how
its graph is built. Quaternions ``[x, y, z, w]`` scalar last, inertial to body; Hamilton
product; body rate and torque in body axes.
"""

from __future__ import annotations

import casadi as ca


__all__ = ["STATE_SIZE", "CONTROL_SIZE", "quat_product", "kinematics", "euler_residual",
           "rate_derivative", "state_derivative", "dynamics_residual", "initial_conditions",
           "terminal_conditions", "running_cost", "norm_bound_constraint",
           "control_bound_rows"]

#: Rows of the scaled state ``S``: quaternion ``[x, y, z, w]`` (4), then ``W = T_ref omega`` (3).
STATE_SIZE = 7
#: Rows of the scaled control ``U = M T_ref^2 / I_c`` (body axes).
CONTROL_SIZE = 3


def quat_product(p, q):
    """Hamilton product ``p (x) q`` of scalar-last quaternions, as CasADi expressions.

    The same formula as :func:`solvers.core.attitude.quat_multiply`:
    ``[pw qv + qw pv + pv x qv, pw qw - pv.qv]``.

    Parameters
    ----------
    p, q : casadi expression, shape (4,)
        Quaternions ``[x, y, z, w]``.

    Returns
    -------
    casadi expression, shape (4,)
    """
    pv, pw = p[:3], p[3]
    qv, qw = q[:3], q[3]
    vec = pw * qv + qw * pv + ca.cross(pv, qv)
    return ca.vertcat(vec, pw * qw - ca.dot(pv, qv))


def kinematics(q, W):
    """``dq/dtau = 1/2 q (x) [W, 0]`` (inertial-to-body ``q``, body rate ``W``; scaled time).

    Parameters
    ----------
    q : casadi expression, shape (4,)
        Quaternion ``[x, y, z, w]`` (any norm).
    W : casadi expression, shape (3,)
        Scaled body rate ``T_ref omega`` (body axes).

    Returns
    -------
    casadi expression, shape (4,)
    """
    return 0.5 * quat_product(q, ca.vertcat(W, 0))


def _gyroscopic(W, params):
    # W x (In W + Hn): the gyroscopic torque of the body and the bias (scaled)
    return ca.cross(W, ca.mtimes(params.inertia, W) + params.bias)


def euler_residual(W, dW, U, params):
    """Euler's equation with momentum bias, implicit (paper Eq 53, scaled):
    ``In dW + W x (In W + Hn) - U`` (zero on a solution, ``s = 1``).

    Parameters
    ----------
    W, dW, U : casadi expression, shape (3,)
        Scaled body rate, its derivative in scaled time and scaled torque (body axes).
    params : SlewParameters

    Returns
    -------
    casadi expression, shape (3,)
    """
    return ca.mtimes(params.inertia, dW) + _gyroscopic(W, params) - U  # Eq 53


def rate_derivative(W, U, params):
    """Euler's equation with momentum bias, explicit (paper Eq 53, scaled, ``s = 1``):
    ``dW/dtau = In^-1 (U - W x (In W + Hn))``.

    Parameters
    ----------
    W, U : casadi expression, shape (3,)
        Scaled body rate and torque (body axes).
    params : SlewParameters

    Returns
    -------
    casadi expression, shape (3,)
    """
    return ca.mtimes(params.inertia_inv, U - _gyroscopic(W, params))  # Eq 53


def state_derivative(S, U, params, time_scale=None):
    """``dS/dtau`` of the scaled state (explicit form).

    Parameters
    ----------
    S : casadi expression, shape (7,)
        ``[q; W]``: quaternion ``[x, y, z, w]`` and ``W = T_ref omega`` (body axes).
    U : casadi expression, shape (3,)
        ``U = M T_ref^2 / I_c`` (body axes).
    params : SlewParameters
    time_scale : casadi expression or float, optional
        The multiplier ``s = T / T_ref`` (a decision variable of a free-time problem); None
        for ``s = 1`` (no multiplication in the graph).

    Returns
    -------
    casadi expression, shape (7,)
    """
    q, W = S[0:4], S[4:7]
    f = ca.vertcat(kinematics(q, W), rate_derivative(W, U, params))
    return f if time_scale is None else time_scale * f


def dynamics_residual(S, dS, U, params, time_scale=None):
    """Collocation residual of the scaled dynamics (implicit form, no inverse inertia).

    ``[dq - s 1/2 q (x) [W, 0];  In dW + s (W x (In W + Hn) - U)]``, zero on a solution.

    Parameters
    ----------
    S, dS : casadi expression, shape (7,)
        Scaled state ``[q; W]`` and its derivative in scaled time ``tau``.
    U : casadi expression, shape (3,)
        Scaled torque (body axes).
    params : SlewParameters
    time_scale : casadi expression or float, optional
        ``s = T / T_ref``; None for ``s = 1``.

    Returns
    -------
    casadi expression, shape (7,)
    """
    q, W = S[0:4], S[4:7]
    dq, dW = dS[0:4], dS[4:7]
    if time_scale is None:
        return ca.vertcat(dq - kinematics(q, W), euler_residual(W, dW, U, params))
    return ca.vertcat(dq - time_scale * kinematics(q, W),
                      ca.mtimes(params.inertia, dW) + time_scale * (_gyroscopic(W, params) - U))


def initial_conditions(S0, params):
    """``S(0) - [q0; W0]`` (7 equalities).

    Parameters
    ----------
    S0 : casadi expression, shape (7,)
        The scaled state at ``tau = 0``.
    params : SlewParameters

    Returns
    -------
    casadi expression, shape (7,)
    """
    return ca.vertcat(S0[0:4] - params.q0, S0[4:7] - params.w0)


def terminal_conditions(Sf, params):
    """Terminal attitude and rate (see "Boundary conditions" in the module docstring).

    Parameters
    ----------
    Sf : casadi expression, shape (7,)
        The scaled state at ``tau = 1``.
    params : SlewParameters

    Returns
    -------
    equalities : casadi expression, shape (6,)
        Vector part of ``qT_s^-1 (x) q(1)`` (3, zero at the target attitude), then
        ``W(1) - WT`` (3).
    sign : casadi expression, shape (1,)
        Scalar part of ``qT_s^-1 (x) q(1)``; ``>= 0`` selects the sign ``qT_s``.
    """
    qTs = params.qT
    rel = quat_product(ca.vertcat(-qTs[0:3], qTs[3]), Sf[0:4])
    return ca.vertcat(rel[0:3], Sf[4:7] - params.wT), rel[3]


def running_cost(U, time_scale=None):
    """Integrand of the objective in scaled time (paper Eq 52): ``s U.U``.

    ``J = Scale.cost * integral_0^1 running_cost dtau`` (N^2 m^2 s).

    Parameters
    ----------
    U : casadi expression, shape (3,)
        Scaled torque.
    time_scale : casadi expression or float, optional
        ``s = T / T_ref`` (``dt = s T_ref dtau``); None for ``s = 1``.

    Returns
    -------
    casadi expression, scalar
    """
    f = ca.dot(U, U)  # Eq 52
    return f if time_scale is None else time_scale * f


def norm_bound_constraint(U):
    """The norm-bound constraint function of one control column: ``U.U``, to be kept
    ``<= ControlBound.norm ** 2``.

    Parameters
    ----------
    U : casadi expression, shape (3,)
        Scaled torque.

    Returns
    -------
    casadi expression, scalar
    """
    return ca.dot(U, U)


def control_bound_rows(U, bound_kind):
    """The control-bound constraint rows at the control columns ``U``, in the row order of
    :meth:`ControlBound.row_limits`: a box bound's rows are the three torque components of each
    column in turn, a norm bound's rows :func:`norm_bound_constraint` of each column.

    Parameters
    ----------
    U : casadi SX or MX, shape (3, n)
        Scaled torques (body axes), one column per point where the bound is held.
    bound_kind : str
        ``"box"`` or ``"norm"``.

    Returns
    -------
    casadi expression, shape (3 n, 1) for a box, (n, 1) for a norm bound

    Raises
    ------
    ValueError
        For any other ``bound_kind``.
    """
    if bound_kind == "box":
        return ca.vec(U)
    if bound_kind == "norm":
        u = ca.SX.sym("u", CONTROL_SIZE)
        column = ca.Function("norm_bound", [u], [norm_bound_constraint(u)])
        return ca.vec(column.map(U.shape[1], "serial")(U))
    raise ValueError(f"bound_kind must be None, 'box' or 'norm', got {bound_kind!r}")
