"""The free-final-time NLPs of the minimum-time slew (:mod:`solvers.optimal_control.min_time`).

The same problem as the fixed-time transcriptions (:mod:`solvers.optimal_control.problem`:
model, boundary conditions, control bounds, scaled variables with the reference time
``T_ref = t_c``, a guess of the minimum time) with the final time free, ``T = s t_c``, and the
objective ``s``; the controls are normalised by the bound (``u = M / b`` per axis for a box,
``u = M / m`` for a norm bound), the scaled torque is ``U = u_scale * u``.

* :func:`free_time_lgr_nlp`: LGR collocation on a non-uniform mesh, decision vector
  ``[s, vec(X), vec(u)]`` (:func:`unpack_free_time`); constraints assembled by
  :func:`.base.assemble_constraints`;
* :func:`phase_nlp`: the switch-time problem, phase durations (and torque directions)
  integrated by Runge-Kutta steps (:func:`rk4_step`).

IPOPT options from :func:`.base.ipopt_options`; quaternions ``[x, y, z, w]`` scalar last,
inertial to body; body axes.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..problem import (N_PARAMETERS, SlewParameters, control_bound_rows, dynamics_function,
                       terminal_conditions)
from .base import assemble_constraints, ipopt_options
from .lgr import radau_data

__all__ = ["free_time_lgr_nlp", "unpack_free_time", "rk4_step", "phase_nlp"]


@functools.lru_cache(maxsize=16)
def free_time_lgr_nlp(N, d, kind, tol, max_iter):
    """The free-final-time LGR NLP of ``N`` intervals (built once per mesh size).

    Decision vector ``[s, vec(X), vec(u)]``: the time-scale multiplier ``s = T / t_c``, the
    scaled states (7, N d + 1) and the normalised controls (3, N d), ``|u_i| <= 1``. NLP
    parameters: the slew parameters of :mod:`~solvers.optimal_control.problem`, ``u_scale``
    (3) and the interval lengths ``h`` (N, summing to 1)."""
    _, C, _ = radau_data(d)
    n_nodes, n_ctrl = N * d + 1, N * d
    residual = dynamics_function("implicit", free_time=True)
    s = ca.SX.sym("s")
    X = ca.SX.sym("X", 7, n_nodes)
    u = ca.SX.sym("u", 3, n_ctrl)
    params, p_slew = SlewParameters.symbolic(ca.SX)
    u_scale, h = ca.SX.sym("u_scale", 3), ca.SX.sym("h", N)
    defects = []
    for k in range(N):
        Xk = X[:, k * d: k * d + d + 1]
        deriv = ca.mtimes(Xk, ca.DM(C)) / h[k]
        for r in range(d):
            defects.append(residual(Xk[:, r + 1], deriv[:, r], u_scale * u[:, k * d + r],
                                    p_slew, s))
    g, lbg, ubg, n_base = assemble_constraints(
        X[:, 0], ca.vertcat(*defects), X[:, -1], params,
        control_bound_rows(u, "norm") if kind == "norm" else None)
    ubg[n_base:] = 1.0  # |u| <= 1 (a box bound is a bound on the variables, lbx / ubx)
    x = ca.vertcat(s, ca.vec(X), ca.vec(u))
    nlp = {"x": x, "p": ca.vertcat(p_slew, u_scale, h), "f": s, "g": g}
    opts = {"print_time": False, "ipopt": ipopt_options(tol, max_iter, mu_strategy="adaptive")}
    solver = ca.nlpsol(f"min_time_lgr_{N}_{d}_{kind}", "ipopt", nlp, opts)
    lbx = np.concatenate([[1e-3], np.full(7 * n_nodes, -np.inf), np.full(3 * n_ctrl, -1.0)])
    ubx = np.concatenate([[np.inf], np.full(7 * n_nodes, np.inf), np.full(3 * n_ctrl, 1.0)])
    return solver, lbx, ubx, lbg, ubg


def unpack_free_time(z, N, d):
    """The parts of a decision vector of :func:`free_time_lgr_nlp`.

    Parameters
    ----------
    z : array_like
        Decision vector ``[s, vec(X), vec(u)]``.
    N, d : int
        Mesh intervals and Radau points per interval.

    Returns
    -------
    s : float
        Time-scale multiplier, ``T = s t_c``.
    X : ndarray, shape (7, N d + 1)
        Scaled states (quaternion ``[x, y, z, w]`` inertial to body, ``W = t_c omega``).
    u : ndarray, shape (3, N d)
        Normalised controls (body axes).
    """
    n_nodes, n_ctrl = N * d + 1, N * d
    S = float(z[0])
    X = np.reshape(z[1: 1 + 7 * n_nodes], (7, n_nodes), order="F")
    u = np.reshape(z[1 + 7 * n_nodes:], (3, n_ctrl), order="F")
    return S, X, u


@functools.lru_cache(maxsize=1)
def rk4_step():
    """CasADi function ``(x, U, h, p) -> x`` after one classical Runge-Kutta step of length
    ``h`` (scaled time) with the scaled torque ``U`` held (the problem's explicit dynamics)."""
    f = dynamics_function("explicit")
    x, U, hs = ca.SX.sym("x", 7), ca.SX.sym("U", 3), ca.SX.sym("h")
    p = ca.SX.sym("p", N_PARAMETERS)
    k1 = f(x, U, p)
    k2 = f(x + hs / 2 * k1, U, p)
    k3 = f(x + hs / 2 * k2, U, p)
    k4 = f(x + hs * k3, U, p)
    return ca.Function("rk4_step", [x, U, hs, p], [x + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


@functools.lru_cache(maxsize=16)
def phase_nlp(n_phases, n_steps, kind, tol, max_iter):
    """The switch-time NLP: phase durations (and, for a norm bound, torque directions).

    Box: the phase torques are fixed at the vertices ``+-b_i`` found by the collocation, the
    unknowns are the durations alone. Norm: each phase torque is ``m v_j / |v_j|`` with
    ``v_j`` free, so it lies on the bound exactly (an inequality ``|u| <= 1`` would be met by
    IPOPT only to its constraint tolerance, which shortens T by as much). The dynamics are
    integrated by ``n_steps`` classical Runge-Kutta steps per phase (:func:`rk4_step`).
    Returns ``(solver, lbx, ubx, lbg, ubg)``."""
    phase = rk4_step().mapaccum("rk4_phase", n_steps, [0], [0])
    D = ca.MX.sym("D", n_phases)
    v = ca.MX.sym("v", 3, n_phases)
    params, p_slew = SlewParameters.symbolic(ca.MX)
    u_scale = ca.MX.sym("u_scale", 3)
    x = ca.vertcat(params.q0, params.w0)
    for j in range(n_phases):
        u = v[:, j] / ca.norm_2(v[:, j]) if kind == "norm" else v[:, j]
        traj = phase(x, ca.repmat(u_scale * u, 1, n_steps), D[j] / n_steps, p_slew)
        x = traj[:, -1]
    term, sign = terminal_conditions(x, params)
    p = ca.vertcat(p_slew, u_scale)
    if kind == "norm":
        z = ca.vertcat(D, ca.vec(v))
    else:
        z = D
        p = ca.vertcat(p, ca.vec(v))
    nlp = {"x": z, "p": p, "f": ca.sum1(D), "g": ca.vertcat(term, sign)}
    opts = {"print_time": False, "ipopt": ipopt_options(tol, max_iter)}
    solver = ca.nlpsol("min_time_phases", "ipopt", nlp, opts)
    n_z = n_phases * (4 if kind == "norm" else 1)
    lbx = np.concatenate([np.zeros(n_phases), np.full(n_z - n_phases, -np.inf)])
    ubx = np.full(n_z, np.inf)
    return solver, lbx, ubx, np.zeros(7), np.concatenate([np.zeros(6), [np.inf]])
