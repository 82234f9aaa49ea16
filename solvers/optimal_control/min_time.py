"""Minimum-time slews under an actuator limit, certified.

The problem
-----------
The least time ``T`` that takes the rigid body from ``(q0, w0)`` to ``(qT, wT)`` under the case's
torque bound (:class:`solvers.core.actuator.ActuatorLimit`: ``|M_i| <= b_i`` per body axis, a
*box*, or ``|M| <= m``, a *norm* bound), with the dynamics of every other solver of slewbench
(Euler's equations with momentum bias, ``q_dot = 1/2 q (x) [w, 0]``). Conventions: quaternions
``[x, y, z, w]`` scalar last, inertial to body; body rates and torques in body axes; SI units.
``qT`` and ``-qT`` are the same attitude but distinct targets for a path of quaternions (the
second one turns the body the other way round): both are solved and the shorter time is kept.

Two estimates, and how the result is certified
----------------------------------------------
1. **Free-final-time collocation** (Legendre-Gauss-Radau, ``degree`` points per interval, the
   duration a decision variable, the control bounded at every collocation point). A bang-bang
   control is discontinuous, so a uniform mesh converges slowly (an error of order ``h`` at each
   switch); the mesh is therefore **refined at the switches**: the intervals where the control
   jumps between two neighbouring collocation points are split, ``refinements`` times (a
   control without jumps is refined everywhere, by halving every interval). The first mesh is
   solved from the eigen-axis bang-bang slew and from ``starts`` seeded perturbations of it,
   and the best is refined: the eigen-axis slew is itself a stationary point of the
   box-bounded problem (with singular off-axis torques) that IPOPT started on it keeps.
2. **Switch times as variables.** From the refined collocation the switching structure is read
   off (per body axis, the times where the control changes sign; for a norm bound, where its
   direction jumps), and a second problem is solved whose unknowns are the *durations of the
   phases* between consecutive switches and the constant torque of each phase: each phase is
   integrated by the classical fourth-order Runge-Kutta method with ``steps_per_phase`` steps,
   the terminal state is an equality constraint and ``T = sum(durations)`` is minimised.
   Phases that shrink to nothing are removed and the problem is solved again.

The second estimate is preferred when it applies, because it has no discretisation error at the
switches: its only errors are the integrator's (measured by solving again with twice the steps)
and IPOPT's. Its control is then **re-integrated** by an adaptive high-order integrator
(scipy DOP853 on :mod:`solvers.core.dynamics`, an independent code path) and the terminal errors
are checked, so ``T`` is a time the actuator can really achieve. Its optimality is checked
against the minimum principle: the gradient of the terminal-constraint Lagrangian with respect
to a perturbation of the torque at each integration step (the switching function, obtained
without integrating costates explicitly) must point out of the admissible set wherever the
torque is at its bound (box: ``u_i = -b_i sign(sigma_i)``; norm: ``u = -m sigma/|sigma|``).

``certification`` says which route certified the result:

* ``"switch-times"``: the phase problem converged, every phase torque is at the bound (a
  bang-bang extremal), the step-doubling change of ``T`` is below ``integration_rtol``, the
  re-integrated terminal errors are below the tolerances, the switching-function check passes
  and the collocation estimate agrees to ``agreement_rtol`` (``relative_difference``);
* ``"collocation-refined"``: used when the control is not piecewise constant on the bound (a
  singular or interior arc, or a norm-bounded torque whose direction turns continuously) or the
  phase problem fails one of its checks (the ``message`` says which); the change of ``T`` over
  the last refinement must be below ``mesh_rtol`` and the re-integrated collocation torque
  (the interpolating polynomial of each interval) must reach the target within the tolerances.

Both routes certify a local minimum (with the global search limited to the starts above and the
two target signs); ``checks["collocation_local_optima"]`` lists the distinct times the starts
converged to.

A case without a limit has no minimum time (any time can be bought with torque): its status is
``"no_limit"``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from ..core.attitude import eigen_angle, quat_conjugate, quat_multiply
from ..core.dynamics import angular_acceleration, quat_derivative
from ..core.jsonsafe import json_safe
from .problem import (N_PARAMETERS, ControlBound, SlewParameters, Scale, dynamics_function,
                      control_bound_rows, initial_conditions, terminal_conditions)
from .transcription_lgr import radau_data

__all__ = ["MinTimeOptions", "MinTimeResult", "solve_min_time", "MIN_TIME_STATUSES",
           "eigen_axis_time"]

MIN_TIME_STATUSES = ("certified", "unconverged", "failed", "no_limit")


@dataclasses.dataclass(frozen=True)
class MinTimeOptions:
    """Options of :func:`solve_min_time`.

    Attributes
    ----------
    intervals, degree : int
        Initial uniform LGR mesh of the collocation (intervals, Radau points per interval).
    refinements : int
        Rounds of mesh refinement at the switches (each splits the intervals where the control
        jumps into ``split`` equal parts).
    split : int
        Parts an interval at a switch is split into.
    jump_tol : float
        A change of the normalised control (torque over bound) larger than this between two
        neighbouring collocation points marks a switch.
    steps_per_phase : int
        Runge-Kutta steps per phase of the switch-time problem to begin with; multiplied by
        four (up to ``max_steps_per_phase``) while doubling them changes ``T`` by more than
        ``integration_rtol``.
    max_steps_per_phase : int
        Upper limit of the steps per phase.
    switch_times : bool
        Run the switch-time stage (else only the refined collocation).
    ipopt_tol : float
        IPOPT ``tol`` (both stages, scaled problems).
    max_iter : int
        IPOPT iteration limit per solve.
    agreement_rtol : float
        Relative agreement required between the collocation and switch-time estimates.
    integration_rtol : float
        Relative change of the switch-time ``T`` allowed when the steps are doubled.
    mesh_rtol : float
        Relative change of the collocation ``T`` over the last refinement that certifies the
        collocation route.
    terminal_tol_deg, rate_tol_deg_s : float
        Re-integrated terminal attitude (eigen-angle, deg) and rate (deg/s) errors allowed of
        the switch-time route (the bang-bang torque).
    collocation_terminal_tol_deg, collocation_rate_tol_deg_s : float
        The same of the collocation route (its torque polynomials re-integrated: they are the
        collocation's approximation of the control, and miss the target by its discretisation
        error).
    signs : tuple of int
        Target signs solved (``+1``: reach ``qT``; ``-1``: reach ``-qT``).
    starts : int
        Perturbed starts of the collocation besides the eigen-axis guess (per sign).
    seed : int
        Seed of the perturbations (results are reproducible).
    """

    intervals: int = 40
    degree: int = 3
    refinements: int = 3
    split: int = 4
    jump_tol: float = 0.25
    steps_per_phase: int = 60
    max_steps_per_phase: int = 960
    switch_times: bool = True
    ipopt_tol: float = 1e-12
    max_iter: int = 3000
    agreement_rtol: float = 1e-4
    integration_rtol: float = 1e-10
    mesh_rtol: float = 1e-6
    terminal_tol_deg: float = 1e-6
    rate_tol_deg_s: float = 1e-6
    collocation_terminal_tol_deg: float = 1e-4
    collocation_rate_tol_deg_s: float = 1e-4
    signs: tuple = (1, -1)
    starts: int = 5
    seed: int = 0

    def as_dict(self) -> dict:
        """The options as a plain dict (recorded in :attr:`MinTimeResult.options`).

        Returns
        -------
        dict
            Every option by name, JSON-safe.
        """
        return json_safe(dataclasses.asdict(self))


@dataclasses.dataclass
class MinTimeResult:
    """Outcome of :func:`solve_min_time`.

    Attributes
    ----------
    status : str
        ``"certified"``, ``"unconverged"`` (a time was found but a certification check failed:
        see ``message``), ``"failed"`` (no time found) or ``"no_limit"`` (the case has no
        actuator limit).
    T : float
        The minimum time (s); ``nan`` unless certified or unconverged.
    message : str
        What happened, in words (the failed checks when not certified).
    certification : str
        ``"switch-times"``, ``"collocation-refined"``, ``"analytic"`` (the initial state is the
        target, ``T = 0``) or ``""`` (none).
    limit : str
        The bound, as text (``"|M_i| <= [50, 50, 50] N m"``).
    target_sign : int
        ``+1`` if the best path reaches ``qT``, ``-1`` if ``-qT``.
    T_collocation : float
        The refined collocation estimate (s) of the best sign.
    T_switch_times : float
        The switch-time estimate (s), ``nan`` if that stage did not run or failed.
    relative_difference : float
        ``|T_collocation - T_switch_times| / T_switch_times``.
    eigen_axis_T : float
        Time (s) of the rest-to-rest eigen-axis bang-bang slew with the largest torque the
        bound allows along the eigen-axis (:func:`eigen_axis_time`); ``nan`` unless the case is
        rest to rest. An upper bound for a spherical body, a reference otherwise.
    switching : dict
        The switching structure of the result: ``phases`` (list of ``{"start", "duration",
        "torque"}``, s and N m body axes: the phases of the switch-time problem, or for the
        collocation route the mean collocation torque between the jumps it shows), per axis
        ``switch_times`` (s), ``switches`` and the initial torque sign, and ``singular`` (the
        collocation torque is not piecewise constant on the bound: an arc strictly inside it,
        or a direction that turns).
    checks : dict
        The certification figures (step-doubling change, re-integrated terminal errors,
        switching-function violation, mesh history of the collocation).
    candidates : list of dict
        Per target sign: ``sign``, ``status``, ``T_collocation``, ``T_switch_times``.
    options : dict
        :meth:`MinTimeOptions.as_dict`.
    seconds : float
        Wall time.
    """

    status: str
    T: float = math.nan
    message: str = ""
    certification: str = ""
    limit: str = ""
    target_sign: int = 0
    T_collocation: float = math.nan
    T_switch_times: float = math.nan
    relative_difference: float = math.nan
    eigen_axis_T: float = math.nan
    switching: dict = dataclasses.field(default_factory=dict)
    checks: dict = dataclasses.field(default_factory=dict)
    candidates: list = dataclasses.field(default_factory=list)
    options: dict = dataclasses.field(default_factory=dict)
    seconds: float = 0.0

    def to_dict(self) -> dict:
        """The result as the ``min_time`` entry of ``summary.json``.

        Returns
        -------
        dict
            Every field by name, JSON-safe (``nan`` becomes ``None``).
        """
        return json_safe(dataclasses.asdict(self))


# ---------------------------------------------------------------------------------------------
# The scaled problem (solvers.optimal_control.problem): the reference time T_ref of the scaled
# variables is a guess t_c of the minimum time, T = s t_c with s the time-scale multiplier. The
# control is normalised by the bound, u = M / b (box, per axis) or u = M / m (norm), so that
# the scaled torque of the problem is U = u_scale * u.
# ---------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class _Scaling:
    scale: Scale
    kind: str
    bound: np.ndarray    # (3,) N m: the box bounds, or the norm bound three times
    u_scale: np.ndarray  # (3,) scaled torque U per unit of normalised control u

    @property
    def t_c(self) -> float:
        return self.scale.time


def _setup(case, t_c, q_target):
    """Scaling and the problem's parameter vector (:class:`problem.SlewParameters`)."""
    params, scale = SlewParameters.scaled(case.inertia, case.momentum_bias, t_c, case.q0,
                                          case.w0, q_target, case.wT)
    limit = case.actuator
    scaled = ControlBound.from_actuator(limit, scale)
    if limit.kind == "box":
        bound, u_scale = np.asarray(limit.box_bound, float), np.asarray(scaled.box, float)
    else:
        bound, u_scale = np.full(3, limit.norm_bound), np.full(3, scaled.norm)
    return _Scaling(scale, limit.kind, bound, u_scale), params.vector()


# ---------------------------------------------------------------------------------------------
# Reference time and initial guess
# ---------------------------------------------------------------------------------------------
def _signed_axis_angle(q0, q_target):
    """Body-frame axis and angle in [0, 2 pi] of q0^-1 (x) q_target, keeping the sign."""
    rel = quat_multiply(quat_conjugate(q0), q_target)
    s = float(np.linalg.norm(rel[:3]))
    angle = 2.0 * math.atan2(s, rel[3])
    axis = rel[:3] / s if s > 1e-15 else np.array([1.0, 0.0, 0.0])
    return axis, angle


def _torque_along(limit, axis):
    """Largest torque (N m) the bound allows along a unit body axis."""
    if limit.kind == "norm":
        return limit.norm_bound
    return 1.0 / float(np.max(np.abs(axis) / np.asarray(limit.box_bound)))


def eigen_axis_time(case, sign=1):
    """Rest-to-rest eigen-axis bang-bang time ``2 sqrt(Phi I_e / M_e)`` (s).

    ``Phi`` is the eigen-angle to ``sign * qT`` (``2 pi - Phi`` for the other sign),
    ``I_e = e^T I e`` the moment about the eigen-axis ``e`` and ``M_e`` the largest torque the
    bound allows along ``e``: accelerate for half the time, decelerate for the other half, rest
    to rest. For a spherical body without momentum bias (no gyroscopic torque) this slew is
    feasible, so it bounds the minimum time from above; under a norm bound it is the minimum
    time, under a box bound it is not (torquing about the other axes too is faster).

    Parameters
    ----------
    case : Case
        With an actuator limit.
    sign : int, optional
        Target sign.

    Returns
    -------
    float
        The time (s).
    """
    axis, angle = _signed_axis_angle(case.q0, sign * np.asarray(case.qT))
    return 2.0 * math.sqrt(angle * float(axis @ case.inertia @ axis)
                           / _torque_along(case.actuator, axis))


def _time_scale(case, sign):
    axis, angle = _signed_axis_angle(case.q0, sign * np.asarray(case.qT))
    m_e = _torque_along(case.actuator, axis)
    t_angle = 2.0 * math.sqrt(max(angle, 1e-6) * float(axis @ case.inertia @ axis) / m_e)
    t_rate = float(np.linalg.norm(case.inertia @ (case.wT - case.w0))) / case.actuator.largest_torque
    return max(t_angle, t_rate, 1e-6)


# ---------------------------------------------------------------------------------------------
# Stage 1: free-final-time LGR collocation on a non-uniform mesh
# ---------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=16)
def _collocation_solver(N, d, kind, tol, max_iter):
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
    term, sign = terminal_conditions(X[:, -1], params)
    g = [initial_conditions(X[:, 0], params), ca.vertcat(*defects), term, sign]
    n_eq = 7 + 7 * n_ctrl + 6
    lbg = np.concatenate([np.zeros(n_eq), [0.0]])
    ubg = np.concatenate([np.zeros(n_eq), [np.inf]])
    if kind == "norm":
        g.append(control_bound_rows(u, "norm"))
        lbg = np.concatenate([lbg, np.full(n_ctrl, -np.inf)])
        ubg = np.concatenate([ubg, np.ones(n_ctrl)])
    x = ca.vertcat(s, ca.vec(X), ca.vec(u))
    nlp = {"x": x, "p": ca.vertcat(p_slew, u_scale, h), "f": s, "g": ca.vertcat(*g)}
    opts = {"ipopt.tol": tol, "ipopt.max_iter": max_iter, "ipopt.print_level": 0,
            "print_time": False, "ipopt.sb": "yes", "ipopt.mu_strategy": "adaptive"}
    solver = ca.nlpsol(f"min_time_lgr_{N}_{d}_{kind}", "ipopt", nlp, opts)
    lbx = np.concatenate([[1e-3], np.full(7 * n_nodes, -np.inf), np.full(3 * n_ctrl, -1.0)])
    ubx = np.concatenate([[np.inf], np.full(7 * n_nodes, np.inf), np.full(3 * n_ctrl, 1.0)])
    return solver, lbx, ubx, lbg, ubg


def _mesh_times(h, d):
    """Scaled node times (N d + 1) and control times (N d) in [0, 1] of a mesh ``h``."""
    tau, _, _ = radau_data(d)
    starts = np.concatenate([[0.0], np.cumsum(h)[:-1]])
    ctrl = (starts[:, None] + h[:, None] * tau[None, :]).ravel()
    return np.concatenate([[0.0], ctrl]), ctrl


def _eigen_axis_guess(case, sc, sign, h, d):
    """States and controls of a bang-bang eigen-axis slew, duration t_c (S = 1)."""
    axis, angle = _signed_axis_angle(case.q0, sign * np.asarray(case.qT))
    nodes, ctrl = _mesh_times(h, d)
    theta = angle * np.where(nodes < 0.5, 2 * nodes**2, 1 - 2 * (1 - nodes)**2)
    rate = angle * np.where(nodes < 0.5, 4 * nodes, 4 * (1 - nodes))
    half = np.concatenate([axis[None, :] * np.sin(theta / 2)[:, None],
                           np.cos(theta / 2)[:, None]], axis=1)
    q = quat_multiply(np.broadcast_to(case.q0, half.shape), half)
    W = rate[:, None] * axis[None, :] + (1 - nodes)[:, None] * case.w0 * sc.t_c \
        + nodes[:, None] * case.wT * sc.t_c
    along = axis / sc.bound
    along = along / max(float(np.max(np.abs(along))), 1e-12)
    if sc.kind == "norm":
        along = axis
    u = np.where(ctrl[:, None] < 0.5, 1.0, -1.0) * along[None, :]
    return np.concatenate([[1.0], np.hstack([q, W]).ravel(), u.ravel()])


def _resample(prev, h_old, h_new, d):
    """Interpolate a solution (S, nodes, controls) onto a new mesh (linear in time)."""
    S, X, u = prev
    nodes_old, ctrl_old = _mesh_times(h_old, d)
    nodes_new, ctrl_new = _mesh_times(h_new, d)
    Xn = np.column_stack([np.interp(nodes_new, nodes_old, X[i]) for i in range(7)])
    un = np.column_stack([_nearest(ctrl_new, ctrl_old, u[i]) for i in range(3)])
    return np.concatenate([[S], Xn.ravel(), un.ravel()])


def _nearest(x_new, x_old, values):
    idx = np.clip(np.searchsorted(x_old, x_new), 0, len(x_old) - 1)
    left = np.clip(idx - 1, 0, len(x_old) - 1)
    choose_left = np.abs(x_new - x_old[left]) < np.abs(x_new - x_old[idx])
    return values[np.where(choose_left, left, idx)]


def _unpack(z, N, d):
    n_nodes, n_ctrl = N * d + 1, N * d
    S = float(z[0])
    X = np.reshape(z[1: 1 + 7 * n_nodes], (7, n_nodes), order="F")
    u = np.reshape(z[1 + 7 * n_nodes:], (3, n_ctrl), order="F")
    return S, X, u


def _solve_collocation(h, d, P, z0, sc, opt):
    N = len(h)
    solver, lbx, ubx, lbg, ubg = _collocation_solver(N, d, sc.kind, opt.ipopt_tol, opt.max_iter)
    try:
        sol = solver(x0=z0, p=np.concatenate([P, sc.u_scale, h]), lbx=lbx, ubx=ubx, lbg=lbg,
                     ubg=ubg)
    except RuntimeError as exc:  # an evaluation error of the NLP is a result
        return None, f"exception: {exc}"
    status = str(solver.stats().get("return_status"))
    z = np.array(sol["x"]).ravel()
    return (z if status in ("Solve_Succeeded", "Solved_To_Acceptable_Level") else None), status


def _refine(h, u, d, jump_tol, split):
    """Split every interval holding a control jump, or bordering one across a mesh point."""
    N = len(h)
    du = np.max(np.abs(np.diff(u, axis=1)), axis=0)
    marked = set()
    for j in np.nonzero(du > jump_tol)[0]:
        marked.add(j // d)
        marked.add((j + 1) // d)
    new = []
    for k in range(N):
        new.extend([h[k] / split] * split if k in marked else [h[k]])
    return np.asarray(new), sorted(marked)


def _best_start(h, d, P, z_eigen, sc, opt):
    """Solve from the eigen-axis guess and from ``opt.starts`` seeded perturbations of it.

    The eigen-axis slew is itself a stationary point of the box-bounded problem (its off-axis
    torques are singular: zero along the whole slew), and IPOPT started on it stays there;
    Bilimoria and Wie's faster slew is found from perturbed controls. Each perturbation adds to
    the guessed normalised torque a random offset in [-0.5, 0.5] per axis, constant over each
    mesh interval, and clips to the bound. Returns the best solution and
    ``{start: scaled duration}`` (``nan`` where IPOPT failed)."""
    rng = np.random.default_rng(opt.seed)
    N = len(h)
    n_u = 3 * N * d
    results, best = {}, None
    for start in range(opt.starts + 1):
        z = z_eigen.copy()
        if start:
            u = np.reshape(z[-n_u:], (3, N * d), order="F")
            offset = np.repeat(rng.uniform(-0.5, 0.5, (3, N)), d, axis=1)
            z[-n_u:] = np.clip(u + offset, -1.0, 1.0).ravel(order="F")
        sol, _ = _solve_collocation(h, d, P, z, sc, opt)
        results[start] = float(sol[0]) if sol is not None else math.nan
        if sol is not None and (best is None or sol[0] < best[0]):
            best = sol
    return best, results


def _collocate(case, sign, opt):
    """Refined collocation towards ``sign * qT``: returns a dict (or None) and a message."""
    t_c = _time_scale(case, sign)
    sc, P = _setup(case, t_c, sign * np.asarray(case.qT))
    d = opt.degree
    h = np.full(opt.intervals, 1.0 / opt.intervals)
    z0, starts = _best_start(h, d, P, _eigen_axis_guess(case, sc, sign, h, d), sc, opt)
    if z0 is None:
        return None, f"collocation ({len(h)} intervals): no start converged ({starts})"
    history = []
    prev = None
    for round_ in range(opt.refinements + 1):
        z, status = (z0, "Solve_Succeeded") if round_ == 0 else \
            _solve_collocation(h, d, P, z0, sc, opt)
        if z is None:
            if prev is None:
                return None, f"collocation ({len(h)} intervals): IPOPT {status}"
            break
        S, X, u = _unpack(z, len(h), d)
        history.append({"intervals": len(h), "T": S * t_c, "ipopt": status})
        prev = (h, S, X, u)
        if round_ == opt.refinements:
            break
        h_new, marked = _refine(h, u, d, opt.jump_tol, opt.split)
        if not marked:  # a continuous control: refine everywhere
            h_new = np.repeat(h / 2, 2)
        z0 = _resample((S, X, u), h, h_new, d)
        h = h_new
    h, S, X, u = prev
    return {"sign": sign, "sc": sc, "P": P, "h": h, "d": d, "S": S, "X": X, "u": u,
            "T": S * t_c, "history": history,
            "local_optima": sorted({round(v * t_c, 9) for v in starts.values()
                                    if math.isfinite(v)})}, "ok"


# ---------------------------------------------------------------------------------------------
# Switching structure
# ---------------------------------------------------------------------------------------------
def _structure(col, opt):
    """Phases of (nearly) constant control read off a collocation solution.

    Returns the phase boundaries (scaled times in [0, 1], first 0, last 1), the mean normalised
    control of each phase, and whether the control is *not* piecewise constant on the bound:
    away from the jumps some control is strictly inside the bound (a singular or interior arc)
    or varies within its phase (a norm-bounded torque whose direction turns)."""
    h, d, u = col["h"], col["d"], col["u"]
    _, t = _mesh_times(h, d)
    jump = np.max(np.abs(np.diff(u, axis=1)), axis=0) > opt.jump_tol
    # a switch between control points j and j + 1 at the zero crossing of the axis that flips
    # (linear interpolation); for a norm bound (no sign change) at the midpoint
    cuts = []
    for j in np.nonzero(jump)[0]:
        flips = [i for i in range(3) if u[i, j] * u[i, j + 1] < 0]
        if flips:
            i = max(flips, key=lambda i: abs(u[i, j + 1] - u[i, j]))
            frac = u[i, j] / (u[i, j] - u[i, j + 1])
        else:
            frac = 0.5
        cuts.append(t[j] + frac * (t[j + 1] - t[j]))
    # merge cuts closer than a collocation spacing (one switch smeared over two points)
    merged = []
    for c in cuts:
        if merged and c - merged[-1] < 0.5 * float(np.min(h)):
            merged[-1] = 0.5 * (merged[-1] + c)
        else:
            merged.append(c)
    bounds = np.concatenate([[0.0], merged, [1.0]])
    controls, interior = [], False
    for a, b in zip(bounds[:-1], bounds[1:]):
        inside = (t > a) & (t < b)
        if not inside.any():
            inside = np.abs(t - 0.5 * (a + b)) == np.min(np.abs(t - 0.5 * (a + b)))
        mean = u[:, inside].mean(axis=1)
        controls.append(mean)
        # points far from the phase ends whose control is strictly inside the bound, or
        # differs from the phase's mean (a norm-bounded direction that turns)
        away = inside & (t - a > 2 * np.max(h)) & (b - t > 2 * np.max(h))
        if away.any():
            level = (np.abs(u[:, away]) if col["sc"].kind == "box"
                     else np.linalg.norm(u[:, away], axis=0, keepdims=True))
            interior |= bool(np.any(level < 1.0 - 1e-3))
            steady = u[:, away]
            interior |= bool(np.max(np.abs(steady - steady.mean(axis=1, keepdims=True))) > 1e-3)
    return bounds, np.asarray(controls), interior


# ---------------------------------------------------------------------------------------------
# Stage 2: switch times (phase durations) and phase torques as variables
# ---------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=1)
def _rk4_step():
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
def _phase_problem(n_phases, n_steps, kind, tol, max_iter):
    """The switch-time NLP: phase durations (and, for a norm bound, torque directions).

    Box: the phase torques are fixed at the vertices ``+-b_i`` found by the collocation, the
    unknowns are the durations alone. Norm: each phase torque is ``m v_j / |v_j|`` with
    ``v_j`` free, so it lies on the bound exactly (an inequality ``|u| <= 1`` would be met by
    IPOPT only to its constraint tolerance, which shortens T by as much)."""
    phase = _rk4_step().mapaccum("rk4_phase", n_steps, [0], [0])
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
    opts = {"ipopt.tol": tol, "ipopt.max_iter": max_iter, "ipopt.print_level": 0,
            "print_time": False, "ipopt.sb": "yes"}
    solver = ca.nlpsol("min_time_phases", "ipopt", nlp, opts)
    n_z = n_phases * (4 if kind == "norm" else 1)
    lbx = np.concatenate([np.zeros(n_phases), np.full(n_z - n_phases, -np.inf)])
    ubx = np.full(n_z, np.inf)
    return solver, lbx, ubx, np.zeros(7), np.concatenate([np.zeros(6), [np.inf]])


def _solve_phases(P, durations, controls, sc, n_steps, opt):
    """Solve the switch-time NLP; ``((D, u), status, lam_g)`` with ``u`` on the bound."""
    kind = sc.kind
    n = len(durations)
    unknowns = n * (4 if kind == "norm" else 1)
    if unknowns < 6:
        return None, (f"{n} phases give {unknowns} unknowns for 6 terminal conditions: this "
                      "structure cannot reach the target"), None
    solver, lbx, ubx, lbg, ubg = _phase_problem(n, n_steps, kind, opt.ipopt_tol, opt.max_iter)
    controls = np.asarray(controls, float)
    p = np.concatenate([P, sc.u_scale])
    if kind == "norm":
        z0 = np.concatenate([durations, controls.ravel()])
    else:
        z0 = np.asarray(durations, float)
        p = np.concatenate([p, controls.ravel()])
    try:
        sol = solver(x0=z0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    except RuntimeError as exc:
        return None, f"exception: {exc}", None
    status = str(solver.stats().get("return_status"))
    z = np.array(sol["x"]).ravel()
    D = z[:n]
    ok = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    status = f"IPOPT {status}"
    u = _snap(np.reshape(z[n:], (n, 3)), kind) if kind == "norm" else controls
    return (D, u) if ok else None, status, np.array(sol["lam_g"]).ravel()


def _snap(u, kind):
    """Phase controls pushed to the bound (box: each axis to +-1; norm: unit length)."""
    if kind == "box":
        return np.where(u >= 0, 1.0, -1.0)
    return u / np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)


def _simplify(D, u, kind, S):
    """Drop phases shorter than 1e-9 of the slew, merge neighbours with the same torque."""
    keep = D > 1e-9 * S
    D, u = D[keep], u[keep]
    outD, outu = [], []
    for dj, uj in zip(D, u):
        if outu and np.allclose(_snap(uj[None], kind), _snap(outu[-1][None], kind)):
            outD[-1] += dj
        else:
            outD.append(dj)
            outu.append(uj)
    return np.asarray(outD), np.asarray(outu)


def _switch_time_stage(col, opt):
    """Solve the phase problem from a collocation's structure; dict of results or a message."""
    sc, P, S = col["sc"], col["P"], col["S"]
    bounds, controls, interior = _structure(col, opt)
    col["interior"] = interior
    if interior:
        return None, ("the collocation torque is not piecewise constant on the bound (a singular "
                      "or interior arc, or a norm-bounded torque whose direction turns): the "
                      "switch-time stage does not apply")
    D = np.diff(bounds) * S
    u = _snap(controls, sc.kind)
    for _ in range(4):
        sol, status, lam = _solve_phases(P, D, u, sc, opt.steps_per_phase, opt)
        if sol is None:
            return None, f"switch-time problem ({len(D)} phases): {status}"
        D_new, u_new = _simplify(*sol, sc.kind, float(np.sum(sol[0])))
        if len(D_new) == len(sol[0]):
            D, u = sol
            break
        D, u = D_new, u_new
    else:
        return None, "switch-time problem: the structure kept changing"
    # step doubling: the same structure integrated with twice the steps; while T moves by more
    # than integration_rtol, four times the steps (the RK4 error falls 256-fold) and again
    steps = opt.steps_per_phase
    for _ in range(3):
        fine, status_fine, _ = _solve_phases(P, D, u, sc, 2 * steps, opt)
        S_fine = float(np.sum(fine[0])) if fine is not None else math.nan
        S = float(np.sum(D))
        if not abs(S_fine - S) > opt.integration_rtol * S or steps >= opt.max_steps_per_phase:
            break
        more, status_more, lam_more = _solve_phases(P, D, u, sc, 4 * steps, opt)
        if more is None:
            break
        (D, u), status, lam, steps = more, status_more, lam_more, 4 * steps
    return {"D": D, "u": u, "S": float(np.sum(D)), "S_fine": S_fine, "lam": lam,
            "steps": steps, "ipopt": status, "ipopt_fine": status_fine}, "ok"


def _switching_function_violation(col, stage, opt):
    """Largest violation of the minimum principle along the phase solution (0 is optimal).

    ``sigma_k = d(lam^T g)/dU_k`` is the gradient of the terminal-constraint Lagrangian of the
    phase problem with respect to the torque held over RK step ``k``. Where the torque is at
    its bound, no admissible perturbation may decrease the Lagrangian: box, ``u_i sigma_i <= 0``
    per axis; norm, ``u`` anti-parallel to ``sigma``. Returns the largest relative violation
    (box: ``max(u_i sigma_i, 0) / max|sigma|``; norm: ``1 + u.sigma/|sigma|``) over the steps
    at least one step away from a switch, and the number of steps checked."""
    P, sc = col["P"], col["sc"]
    D, u, lam = stage["D"], stage["u"], stage["lam"]
    n = stage["steps"]
    n_total = n * len(D)
    chain = _rk4_step().mapaccum("rk4_chain", n_total, [0], [0])
    Useq = ca.MX.sym("U", 3, n_total)
    params = SlewParameters.from_vector(P)
    x0 = ca.DM(np.concatenate([params.q0, params.w0]))
    xT = chain(x0, Useq, ca.DM(np.repeat(D / n, n)).T, ca.DM(P))[:, -1]
    term, sign = terminal_conditions(xT, SlewParameters.from_vector(ca.DM(P)))
    lagr = ca.dot(ca.DM(lam[:6]), term) + lam[6] * sign
    grad = ca.Function("sigma", [Useq], [ca.gradient(lagr, Useq)])
    U_num = np.repeat((u * sc.u_scale[None, :]).T, n, axis=1)
    sigma = np.array(grad(U_num))
    unorm = np.repeat(u.T, n, axis=1)
    interior = np.ones(n_total, bool)
    for j in range(1, len(D)):
        interior[j * n - 1: j * n + 1] = False  # the steps next to a switch
    if sc.kind == "box":
        # sigma per unit of normalised control
        s = sigma * sc.u_scale[:, None]
        scale = max(float(np.max(np.abs(s))), 1e-300)
        viol = np.max(np.maximum(unorm * s, 0.0), axis=0) / scale
    else:
        norms = np.maximum(np.linalg.norm(sigma, axis=0), 1e-300)
        viol = 1.0 + np.sum(unorm * sigma, axis=0) / norms
    return float(np.max(viol[interior])), int(np.sum(interior))


# ---------------------------------------------------------------------------------------------
# Re-integration (scipy, solvers.core.dynamics: independent of the CasADi model)
# ---------------------------------------------------------------------------------------------
def _reintegrate(case, segments, q_target):
    """Integrate torque segments ``(duration, torque_function(t_local))`` with DOP853."""
    I, Iinv, hb = case.inertia, case.inertia_inv, case.momentum_bias
    y = np.concatenate([case.q0, case.w0])
    for duration, torque in segments:
        def rhs(t, yy, torque=torque):
            return np.concatenate([quat_derivative(yy[:4], yy[4:]),
                                   angular_acceleration(I, Iinv, hb, yy[4:], torque(t))])

        sol = solve_ivp(rhs, (0.0, duration), y, method="DOP853", rtol=1e-13,
                        atol=np.concatenate([np.full(4, 1e-15), np.full(3, 1e-16)]))
        if not sol.success:
            raise RuntimeError(f"re-integration failed: {sol.message}")
        y = sol.y[:, -1]
    return {"err_T_deg": float(np.degrees(eigen_angle(y[:4], q_target))),
            "rate_err_T_deg_s": float(np.degrees(np.linalg.norm(y[4:] - case.wT))),
            "quat_norm_T": float(np.linalg.norm(y[:4]))}


def _phase_segments(stage, sc):
    return [(dj * sc.t_c, (lambda t, M=uj * sc.bound: M)) for dj, uj in zip(stage["D"], stage["u"])]


def _collocation_segments(col):
    """The collocation torque: per interval the polynomial through its collocation points."""
    sc, h, d, u = col["sc"], col["h"], col["d"], col["u"]
    tau, _, _ = radau_data(d)
    T = col["T"]
    segs = []
    for k, hk in enumerate(h):
        vals = (u[:, k * d:(k + 1) * d] * sc.bound[:, None]).T  # (d, 3) N m
        coeffs = np.linalg.solve(np.vander(tau, increasing=True), vals)
        length = hk * T

        def torque(t, coeffs=coeffs, length=length):
            s = t / length
            M = coeffs[-1].copy()
            for c in coeffs[-2::-1]:
                M = M * s + c
            return M

        segs.append((length, torque))
    return segs


def _structure_dict(phases):
    """Phases and per-axis switch times of a list of (start, duration, torque)."""
    out = {"phases": [{"start": a, "duration": dur, "torque": list(M)} for a, dur, M in phases]}
    axes = []
    for i in range(3):
        signs = [np.sign(M[i]) for _, _, M in phases]
        times = [phases[j][0] for j in range(1, len(phases)) if signs[j] != signs[j - 1]]
        axes.append({"initial_sign": int(signs[0]) if signs else 0, "switch_times": times,
                     "switches": len(times)})
    out["axes"] = axes
    return out


# ---------------------------------------------------------------------------------------------
# The solver
# ---------------------------------------------------------------------------------------------
def _solve_sign(case, sign, opt):
    """Both stages towards ``sign * qT``; a dict with everything needed for the result."""
    q_target = sign * np.asarray(case.qT)
    col, msg = _collocate(case, sign, opt)
    if col is None:
        return {"sign": sign, "status": "failed", "message": msg}
    sc = col["sc"]
    out = {"sign": sign, "col": col, "T_collocation": col["T"], "T_switch_times": math.nan,
           "local_optima": col["local_optima"]}
    problems = []
    history = col["history"]
    mesh_change = (abs(history[-1]["T"] - history[-2]["T"]) / history[-1]["T"]
                   if len(history) > 1 else math.nan)
    checks = {"collocation_mesh": history, "collocation_mesh_change": mesh_change,
              "collocation_local_optima": col["local_optima"]}
    stage = None
    if opt.switch_times:
        stage, stage_msg = _switch_time_stage(col, opt)
        if stage is None:
            problems.append(stage_msg)
    if stage is not None:
        T_sw = stage["S"] * sc.t_c
        out["T_switch_times"] = T_sw
        starts = np.concatenate([[0.0], np.cumsum(stage["D"])[:-1]]) * sc.t_c
        phases = [(float(a), float(dj * sc.t_c), (uj * sc.bound).tolist())
                  for a, dj, uj in zip(starts, stage["D"], stage["u"])]
        step_change = abs(stage["S_fine"] - stage["S"]) / stage["S"]
        resim = _reintegrate(case, _phase_segments(stage, sc), q_target)
        violation, n_checked = _switching_function_violation(col, stage, opt)
        rel = abs(col["T"] - T_sw) / T_sw
        checks.update({"phases": len(stage["D"]), "steps_per_phase": stage["steps"],
                       "step_doubling_change": step_change,
                       "switching_function_violation": violation,
                       "switching_function_steps": n_checked, "resim": resim,
                       "ipopt": stage["ipopt"]})
        sw_problems = []
        if not step_change <= opt.integration_rtol:
            sw_problems.append(f"T changes by {step_change:.1e} (relative) when the RK steps "
                               f"are doubled (allowed {opt.integration_rtol:.0e})")
        if not resim["err_T_deg"] <= opt.terminal_tol_deg:
            sw_problems.append(f"re-integrated terminal attitude error {resim['err_T_deg']:.1e} "
                               "deg")
        if not resim["rate_err_T_deg_s"] <= opt.rate_tol_deg_s:
            sw_problems.append("re-integrated terminal rate error "
                               f"{resim['rate_err_T_deg_s']:.1e} deg/s")
        if not violation <= 1e-6:
            sw_problems.append(f"the switching function has the wrong sign (violation "
                               f"{violation:.1e}): the structure is not an extremal")
        if not rel <= opt.agreement_rtol:
            sw_problems.append(f"collocation ({col['T']:.9g} s) and switch-time "
                               f"({T_sw:.9g} s) estimates differ by {rel:.1e} (relative)")
        out.update({"relative_difference": rel, "phases": phases})
        if not sw_problems:
            out.update({"status": "certified", "certification": "switch-times", "T": T_sw,
                        "checks": checks,
                        "message": f"switch-time problem with {len(phases)} phases; collocation "
                                   f"agrees to {rel:.1e}"})
            return out
        problems += sw_problems
    # the collocation route
    resim = _reintegrate(case, _collocation_segments(col), q_target)
    checks["collocation_resim"] = resim
    col_problems = []
    if not mesh_change <= opt.mesh_rtol:
        col_problems.append(f"collocation T changed by {mesh_change:.1e} (relative) over the "
                            f"last refinement (allowed {opt.mesh_rtol:.0e})")
    if not resim["err_T_deg"] <= opt.collocation_terminal_tol_deg:
        col_problems.append(f"re-integrated collocation torque misses the attitude by "
                            f"{resim['err_T_deg']:.1e} deg")
    if not resim["rate_err_T_deg_s"] <= opt.collocation_rate_tol_deg_s:
        col_problems.append(f"re-integrated collocation torque misses the rate by "
                            f"{resim['rate_err_T_deg_s']:.1e} deg/s")
    if "phases" not in out:
        bounds, controls, _ = _structure(col, opt)
        out["phases"] = [(float(a * col["T"]), float((b - a) * col["T"]),
                          (c * sc.bound).tolist()) for a, b, c in
                         zip(bounds[:-1], bounds[1:], controls)]
    out["checks"] = checks
    out["interior"] = col.get("interior", _structure(col, opt)[2])
    if not col_problems:
        out.update({"status": "certified", "certification": "collocation-refined",
                    "T": col["T"], "message": "refined collocation"
                    + (f" ({'; '.join(problems)})" if problems else "")})
    else:
        out.update({"status": "unconverged", "certification": "",
                    "T": out["T_switch_times"] if math.isfinite(out["T_switch_times"])
                    else col["T"], "message": "; ".join(problems + col_problems)})
    return out


def solve_min_time(case, options: MinTimeOptions | None = None) -> MinTimeResult:
    """The least slew time of ``case`` under its actuator limit, certified.

    Parameters
    ----------
    case : Case
        The slew: body, ``(q0, w0)`` and ``(qT, wT)`` (quaternions ``[x, y, z, w]`` inertial
        to body, body rates rad/s) and ``case.actuator``. ``case.duration`` is not used.
    options : MinTimeOptions, optional
        Defaults to ``MinTimeOptions()``.

    Returns
    -------
    MinTimeResult
        ``status`` ``"no_limit"`` when the case has no actuator limit; solver failures are
        results (``"failed"``, ``"unconverged"`` with a message), never exceptions.
    """
    opt = options or MinTimeOptions()
    started = time.perf_counter()
    if case.actuator is None:
        return MinTimeResult(status="no_limit", options=opt.as_dict(),
                             message="the case has no actuator limit: any slew time can be "
                                     "bought with torque, there is no minimum time")
    rest_to_rest = not np.any(case.w0) and not np.any(case.wT)
    if eigen_angle(case.q0, case.qT) == 0.0 and np.array_equal(case.w0, case.wT):
        return MinTimeResult(status="certified", T=0.0, certification="analytic",
                             limit=str(case.actuator), target_sign=1, options=opt.as_dict(),
                             message="the initial state is the target: T = 0",
                             seconds=time.perf_counter() - started)
    candidates, solved = [], []
    for sign in opt.signs:
        try:
            res = _solve_sign(case, sign, opt)
        except Exception as exc:  # noqa: BLE001 - a solver failure is a result
            res = {"sign": sign, "status": "failed", "message": f"{type(exc).__name__}: {exc}"}
        candidates.append({k: res.get(k, math.nan) for k in
                           ("sign", "status", "T_collocation", "T_switch_times")}
                          | {"message": res.get("message", "")})
        if res["status"] in ("certified", "unconverged"):
            solved.append(res)
    common = dict(limit=str(case.actuator), options=opt.as_dict(), candidates=candidates,
                  eigen_axis_T=(min(eigen_axis_time(case, s) for s in opt.signs)
                                if rest_to_rest else math.nan))
    if not solved:
        return MinTimeResult(status="failed", message="; ".join(
            f"sign {c['sign']:+d}: {c['message']}" for c in candidates),
            seconds=time.perf_counter() - started, **common)
    best = min(solved, key=lambda r: (r["status"] != "certified", r["T"]))
    # a certified time is only the minimum if no other sign found a shorter one
    message = best["message"]
    status = best["status"]
    others = [r for r in solved if r is not best and r["T"] < best["T"]]
    if others:
        status = "unconverged"
        message += (f"; the uncertified sign {others[0]['sign']:+d} found a shorter time "
                    f"{others[0]['T']:.9g} s")
    switching = _structure_dict(best["phases"])
    switching["singular"] = bool(best.get("interior", False))
    return MinTimeResult(
        status=status, T=float(best["T"]), message=message,
        certification=best.get("certification", ""), target_sign=int(best["sign"]),
        T_collocation=float(best["T_collocation"]), T_switch_times=float(best["T_switch_times"]),
        relative_difference=float(best.get("relative_difference", math.nan)),
        switching=switching, checks=best.get("checks", {}),
        seconds=time.perf_counter() - started, **common)
