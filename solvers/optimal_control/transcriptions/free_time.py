"""The free-final-time NLPs of the minimum-time slew (:mod:`solvers.optimal_control.min_time`).

The same problem as the fixed-time transcriptions (:mod:`solvers.optimal_control.problem`:
model, boundary conditions, control bounds, scaled variables with the reference time
``T_ref = t_c``, a guess of the minimum time) with the final time free, ``T = s t_c``, and the
objective ``s``; the controls are normalised by the bound (``u = M / b`` per axis for a box,
``u = M / m`` for a norm bound), the scaled torque is ``U = u_scale * u``.

Both are :class:`~.base.Transcription` subclasses with leading time variables
(:class:`FreeTimeTranscription`): the base's layout ``[lead, vec(S), vec(U)]``, pack / split,
constraint assembly (:func:`.base.assemble_constraints`), IPOPT options and one solve
(:meth:`~.base.Transcription.solve`, :func:`.base.solve_nlp`), with bounds on the variables:

* :class:`FreeTimeLGRTranscription` (:func:`get_free_time_lgr`): LGR collocation on a
  non-uniform mesh, decision vector ``[s, vec(X), vec(u)]``;
* :class:`PhaseTranscription` (:func:`get_phase`): the switch-time problem, decision vector
  the phase durations (and, for a norm bound, the torque directions as the controls, no
  states), each phase integrated by Runge-Kutta steps (:func:`rk4_step`) from the initial
  state (so no initial-condition rows and no defects).

Quaternions ``[x, y, z, w]`` scalar last, inertial to body; body axes.
"""

from __future__ import annotations

import dataclasses
import functools

import casadi as ca
import numpy as np

from ..problem import (N_PARAMETERS, SlewParameters, control_bound_rows, dynamics_function)
from .base import Transcription, assemble_constraints, ipopt_options
from .lgr import radau_data

__all__ = ["FreeTimeTranscription", "FreeTimeLGRTranscription", "PhaseTranscription",
           "get_free_time_lgr", "unpack_free_time", "rk4_step", "get_phase"]


class FreeTimeTranscription(Transcription):
    """A transcription with free final time: leading time variables and variable bounds.

    A subclass (a dataclass) gives, besides the fields of :class:`~.base.Transcription`,
    ``lbx`` and ``ubx`` (the bounds of the decision variables) and :attr:`n_leading`. Its
    constraint bounds (``lbg``, ``ubg``) are complete when built: the controls are normalised
    by the case's bound, so no per-case rows are filled in.
    """

    bound_kind = None

    def variable_bounds(self):
        """``(lbx, ubx)``: the bounds of the decision variables, as built.

        Returns
        -------
        lbx, ubx : ndarray
        """
        return self.lbx, self.ubx

    def constraint_bounds(self, bound=None):
        """``(lbg, ubg)``, as built (the normalised control bound is in them already).

        Parameters
        ----------
        bound : None
            Unused: the bound is in the normalisation ``u_scale`` (an NLP parameter).

        Returns
        -------
        lbg, ubg : ndarray
        """
        return self.lbg, self.ubg


@dataclasses.dataclass
class FreeTimeLGRTranscription(FreeTimeTranscription):
    """The free-final-time LGR NLP of ``N`` intervals of ``d`` Radau points.

    Decision vector ``[s, vec(X), vec(u)]``: the time-scale multiplier ``s = T / t_c``
    (``s >= 1e-3``), the scaled states ``X`` (7, N d + 1) and the normalised controls ``u``
    (3, N d), ``|u_i| <= 1`` (box: variable bounds; norm: ``u.u <= 1`` constraint rows). NLP
    parameters: the slew parameters of :mod:`~solvers.optimal_control.problem`, ``u_scale``
    (3) and the interval lengths ``h`` (N, summing to 1). Built by :func:`get_free_time_lgr`.

    Attributes
    ----------
    N, d : int
        Mesh intervals and Radau points per interval.
    kind : str
        The bound kind, ``"box"`` or ``"norm"``.
    solver : casadi.Function or None
        The IPOPT ``nlpsol`` (objective ``s``); None for a layout only.
    lbx, ubx, lbg, ubg : ndarray
        Variable and constraint bounds.
    """

    N: int
    d: int
    kind: str
    solver: ca.Function | None = None
    lbx: np.ndarray | None = None
    ubx: np.ndarray | None = None
    lbg: np.ndarray | None = None
    ubg: np.ndarray | None = None

    @property
    def n_leading(self) -> int:
        """One leading variable, ``s = T / t_c``."""
        return 1

    @property
    def n_state_nodes(self) -> int:
        """``N d + 1`` state columns."""
        return self.N * self.d + 1

    @property
    def n_controls(self) -> int:
        """``N d`` control columns."""
        return self.N * self.d


@functools.lru_cache(maxsize=16)
def get_free_time_lgr(N, d, kind, tol, max_iter) -> FreeTimeLGRTranscription:
    """The free-final-time LGR NLP of ``N`` intervals (built once per mesh size).

    Parameters
    ----------
    N, d : int
        Mesh intervals and Radau points per interval.
    kind : str
        ``"box"`` or ``"norm"``.
    tol : float
        IPOPT ``tol``.
    max_iter : int
        IPOPT iteration limit.

    Returns
    -------
    FreeTimeLGRTranscription
        Cached, shared by every caller with the same arguments (do not modify it).
    """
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
    return FreeTimeLGRTranscription(N, d, kind, solver, lbx, ubx, lbg, ubg)


def unpack_free_time(z, N, d):
    """The parts of a decision vector of :class:`FreeTimeLGRTranscription`.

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
    lead, X, u = FreeTimeLGRTranscription(N, d, "box").split(z)
    return float(lead[0]), X, u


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


@dataclasses.dataclass
class PhaseTranscription(FreeTimeTranscription):
    """The switch-time NLP: phase durations (and, for a norm bound, torque directions).

    Box: the phase torques are fixed at the vertices ``+-b_i`` found by the collocation (NLP
    parameters), the unknowns are the durations alone. Norm: each phase torque is
    ``m v_j / |v_j|`` with ``v_j`` free (the controls, 3 per phase), so it lies on the bound
    exactly (an inequality ``|u| <= 1`` would be met by IPOPT only to its constraint
    tolerance, which shortens T by as much). Decision vector ``[D, vec(v)]`` (the durations
    are the leading variables, ``D >= 0``; no states); objective ``sum(D)``; constraints the
    terminal conditions and the sign row. Built by :func:`get_phase`.

    Attributes
    ----------
    n_phases, n_steps : int
        Phases, and Runge-Kutta steps per phase.
    kind : str
        ``"box"`` or ``"norm"``.
    solver : casadi.Function
        The IPOPT ``nlpsol``; ``p`` is the slew parameters, ``u_scale`` (3) and, for a box,
        the phase torques ``vec(v)`` (3 per phase).
    lbx, ubx, lbg, ubg : ndarray
        Variable and constraint bounds.
    """

    n_phases: int
    n_steps: int
    kind: str
    solver: ca.Function
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray

    @property
    def n_leading(self) -> int:
        """The phase durations."""
        return self.n_phases

    @property
    def n_state_nodes(self) -> int:
        """No states: the phases are integrated inside the NLP."""
        return 0

    @property
    def n_controls(self) -> int:
        """The torque directions of a norm bound (one per phase); none for a box."""
        return self.n_phases if self.kind == "norm" else 0


@functools.lru_cache(maxsize=16)
def get_phase(n_phases, n_steps, kind, tol, max_iter) -> PhaseTranscription:
    """The switch-time NLP (:class:`PhaseTranscription`), built once per size.

    The dynamics are integrated by ``n_steps`` classical Runge-Kutta steps per phase
    (:func:`rk4_step`).

    Parameters
    ----------
    n_phases, n_steps : int
        Phases, and Runge-Kutta steps per phase.
    kind : str
        ``"box"`` or ``"norm"``.
    tol : float
        IPOPT ``tol``.
    max_iter : int
        IPOPT iteration limit.

    Returns
    -------
    PhaseTranscription
        Cached, shared by every caller with the same arguments (do not modify it).
    """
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
    g, lbg, ubg, _ = assemble_constraints(None, None, x, params)
    p = ca.vertcat(p_slew, u_scale)
    if kind == "norm":
        z = ca.vertcat(D, ca.vec(v))
    else:
        z = D
        p = ca.vertcat(p, ca.vec(v))
    nlp = {"x": z, "p": p, "f": ca.sum1(D), "g": g}
    opts = {"print_time": False, "ipopt": ipopt_options(tol, max_iter)}
    solver = ca.nlpsol("min_time_phases", "ipopt", nlp, opts)
    n_z = n_phases * (4 if kind == "norm" else 1)
    lbx = np.concatenate([np.zeros(n_phases), np.full(n_z - n_phases, -np.inf)])
    ubx = np.full(n_z, np.inf)
    return PhaseTranscription(n_phases, n_steps, kind, solver, lbx, ubx, lbg, ubg)
