"""The certified minimum-torque optimum of a fixed-time slew (CasADi / IPOPT).

Problem (paper Eqs 52, 53; docs/interpretation.md, docs/analytic-optima.md)::

    min J = integral_0^T M.M dt          (no 1/2; N m, s)
    I omega_dot + omega x (I omega + h) = M,    q_dot = 1/2 q (x) [omega, 0]
    q(0) = q0, omega(0) = w0, q(T) = +-qT (same attitude), omega(T) = wT,  T fixed.

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rate in body axes
(rad/s internally; deg and deg/s in the reported errors); attitudes compared by eigen-angle.

The problem has several local minima (the two quaternion signs of the target and the number
of turns about the way), so :func:`solve_optimum` is a *global search*: it solves the
Legendre-Gauss-Radau NLP of :mod:`solvers.optimal_control.transcription_lgr` (built once per mesh and reused)
from several initial guesses for both target signs, plus optional warm starts from the laws'
closed-loop trajectories, keeps every distinct local optimum, and certifies the best one by

0. a second-order check on the search mesh (:func:`second_order_check`): the reduced Hessian of
   the Lagrangian must be positive definite (or positive across a continuous family of equal
   optima, when the problem has a rotational symmetry, :func:`symmetry_axes`). At a saddle the
   search restarts along the directions of negative curvature. This matters for rest-to-rest
   slews about the major axis of flat and near-flat bodies (``I3`` near ``I1 + I2``): every
   symmetric start stays on the eigen-axis extremal, which is a saddle there, and IPOPT, whose
   inertia correction keeps regularising the indefinite reduced Hessian, crawls along it and
   stops with ``Solved_To_Acceptable_Level``. The optimum leaves the eigen-axis: for
   [10, 20, 30] kg m^2, 150 deg about z in 60 s, J* = 0.30559 against 0.34269 for the
   eigen-axis cubic (11% less), re-integrated independently;
1. mesh refinement (N doubled until the estimated relative error of J*, a Richardson
   estimate in the asymptotic regime, is below ``mesh_tol``: :func:`mesh_error_estimate`);
2. re-integration of the optimal torque polynomial with scipy DOP853 (rtol 1e-12) through
   :mod:`solvers.core.dynamics`, i.e. independently of the CasADi expressions: terminal attitude and
   rate errors, and the re-integrated J;
3. a second, independent transcription (Hermite-Simpson, :mod:`solvers.optimal_control.transcription_hs`,
   two meshes with Richardson extrapolation) that must agree with J*.

The problem (model, boundary conditions, objective, bounds) is defined once in
:mod:`solvers.optimal_control.problem`; both transcriptions and the benchmark baseline build
their NLPs from it.

**Actuator limits.** With ``case.actuator`` set (a norm bound ``|M| <= m`` or a box
``|M_i| <= b_i``), the same search and certification solve Eq 52 under the bound. The LGR NLP
holds the bound at every time of the reported dense trajectory (``10 d`` uniform points per
interval and its end, :func:`solvers.optimal_control.transcription_lgr.bound_points`), not only
at the collocation points: the torque of an interval is a polynomial through its collocation
points, which near the points where the optimum meets the bound overshoots between them (by
0.57% of the bound for paper case 1 at 0.3 N m, 20 intervals of degree 5, when held at only
``d + 1`` uniform points per interval). Hermite-Simpson holds it at its control columns. A bounded optimum is certified as an unbounded one, with these differences
where the bound is active (``certification["bound_active"]``):

* the optimal torque has kinks where it meets and leaves the bound, so the uniform mesh
  converges at a low algebraic order (about 1.3 in J for paper case 1): the mesh error is
  estimated at the order the refinements show (:func:`observed_order_error`), the
  Hermite-Simpson J is not extrapolated, and both are held to ``bounded_tol`` (1e-6) instead of
  ``mesh_tol`` / ``second_tol``;
* the second-order check includes the active bound rows in the constraint Jacobian (an active
  bound removes the directions that leave it, so the reduced Hessian is taken on the null space
  of the equalities and the active bounds);
* the reported ``bound_utilisation`` (dense trajectory) and the torque polynomials on a 4x finer
  grid must not exceed the bound by more than :data:`PEAK_RTOL` (1e-6 relative).

A bound whose duration is too short is a result, ``status == "infeasible"``: below the
transcription-free lower bound :func:`minimum_time_lower_bound` the search is not run; when no
start converges the minimum time of :func:`solvers.optimal_control.min_time.solve_min_time`
decides, and the message gives it.

IPOPT failures are results (``status`` / ``message``), never exceptions, and a start that did
not converge is never reported as the optimum. Which IPOPT exits are taken to certification is
:data:`ACCEPTED_EXITS`: the certification checks, not the exit string, decide whether J* is
trusted, and a failure message gives for every start why its point was rejected.

Relative figures of the certification use :func:`solvers.core.gap.relative_change` with the cost
floor of :func:`solvers.core.gap.cost_floor`, so an optimum of zero cost (a zero-angle slew) is
certified without a division by zero.

:func:`solve_optimum_family` solves whole families (sweeps) with the same certification and
fewer solves: coarse-mesh screening of the starts, nearest-neighbour warm starts, and matched
re-solves started from the case's own optimum.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from scipy.integrate import solve_ivp

from ..core.attitude import (eigen_angle, quat_conjugate, quat_from_rotvec, quat_multiply,
                       rotation_matrix, rotvec_from_quat)
from ..core.case import Case
from ..core.dynamics import rigid_body_rhs_1d, torque_for
from ..core.gap import cost_floor, relative_change
from ..core.jsonsafe import json_safe
from .problem import ControlBound, Scale, scaled_parameters
from .transcription_hs import get_hs
from .transcription_lgr import DENSE_SAMPLES_PER_NODE, get_lgr, get_lgr_derivatives

__all__ = ["OptimumOptions", "OptimumResult", "solve_optimum", "search_and_certify",
           "initial_guesses", "mesh_error_estimate", "second_order_check", "ACCEPTED_EXITS",
           "SearchPlan", "solve_optimum_family", "symmetry_axes", "peak_torque_figures",
           "PEAK_RTOL", "minimum_time_lower_bound", "observed_order_error"]

#: IPOPT exits whose point is taken to the certification checks. ``Solved_To_Acceptable_Level``
#: is IPOPT stopping on its looser ``acceptable_tol`` after several iterations without reaching
#: ``tol``: the point is primal feasible and nearly stationary, and the certification (second
#: order check, mesh refinement, re-integration, second transcription) decides whether its J is
#: trusted. On the saddle of a flat body slewing about its major axis (inertia
#: [10, 20, 30] kg m^2, 150 degrees about z) it is exactly this exit that IPOPT reports.
ACCEPTED_EXITS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

#: A start's point is feasible when its largest constraint violation (scaled NLP) is below this.
_FEASIBILITY_TOL = 1e-8

#: A certified bounded optimum's torque exceeds the bound by at most this relative margin
#: (:attr:`OptimumResult.bound_utilisation`); the NLP holds it at the dense trajectory's times
#: (:func:`solvers.optimal_control.transcription_lgr.bound_points`), IPOPT to its tolerance.
PEAK_RTOL = 1e-6


def _fine_utilisation(tr, x, limit, ic, T) -> float:
    """Bound utilisation of the torque polynomials of ``x`` between the samples of the dense
    trajectory: on a grid 4 times finer (``40 d`` points per interval)."""
    n = 4 * DENSE_SAMPLES_PER_NODE * tr.N * tr.degree
    _, U = tr.evaluate(x, np.linspace(0.0, 1.0, n + 1))
    return peak_torque_figures(U.T * ic / T**2, limit)["bound_utilisation"]


def peak_torque_figures(M, limit=None) -> dict:
    """Peak torque of a torque history and the share of an actuator limit it uses.

    Parameters
    ----------
    M : array_like, shape (n, 3)
        Body torque (N m, body axes) at n times.
    limit : solvers.core.actuator.ActuatorLimit or None, optional
        The bound.

    Returns
    -------
    dict
        ``peak_torque`` (``max |M|``, N m), ``peak_torque_axes`` (``max |M_i|`` per axis, N m)
        and ``bound_utilisation`` (``max |M| / M_max`` for a norm bound, ``max_i |M_i| / M_i``
        for a box, None without a limit).
    """
    M = np.asarray(M, dtype=float)
    out = {"peak_torque": float(np.max(np.linalg.norm(M, axis=1))),
           "peak_torque_axes": [float(v) for v in np.max(np.abs(M), axis=0)],
           "bound_utilisation": None}
    if limit is not None:
        if limit.kind == "norm":
            out["bound_utilisation"] = out["peak_torque"] / limit.norm_bound
        else:
            out["bound_utilisation"] = float(np.max(np.abs(M) / np.asarray(limit.box_bound)))
    return out


@dataclasses.dataclass(frozen=True)
class OptimumOptions:
    """Options of :func:`solve_optimum` (hashable; :meth:`as_dict` is used as a cache key).

    Attributes
    ----------
    mesh_intervals, degree : int
        LGR mesh of the search (uniform, ``mesh_intervals`` intervals of ``degree`` Radau points).
    ipopt_tol : float
        IPOPT ``tol`` on the scaled NLP.
    max_iter : int
        IPOPT iteration limit per solve.
    max_solve_seconds : float
        IPOPT ``max_wall_time`` per solve (s).
    search : bool
        Global search (all guesses, both signs). If False only the slerp guess towards the
        target quaternion *as given* is solved.
    windings : tuple of int
        Eigen-axis guesses turn ``theta + 2 pi m`` about the eigen-axis for each ``m``
        (``theta`` principal in [0, pi]; odd ``m`` reach ``-qT``).
    refine : bool
        Mesh refinement of the best optimum (required for ``status == "certified"``).
    mesh_tol : float
        Estimated relative error of J* (:func:`mesh_error_estimate`) that ends the refinement.
    max_refinements : int
        At most this many doublings of the mesh.
    resim_tol : float
        Relative agreement required between re-integrated J and J*.
    terminal_tol_deg, rate_tol_deg_s : float
        Re-integrated terminal attitude (eigen-angle, deg) and rate (deg/s) errors allowed.
    second_transcription : bool
        Run the Hermite-Simpson cross-check (required for ``"certified"``).
    hs_intervals : int
        Finer Hermite-Simpson mesh (the coarser one is half of it).
    second_tol : float
        Relative agreement required between the Hermite-Simpson J and J*.
    distinct_tol : float
        Two optima of the same sign are the same if their J agree to this relative tolerance.
    qp_guess : bool
        Add the linearised minimum-torque QP (:func:`solvers.optimal_control.convex.linearised_min_torque`,
        cvxpy) as one more start, named ``"qp"`` (only towards the case's own target).
    second_order : bool
        Second-order check of the best search optimum (:func:`second_order_check`, required for
        ``"certified"``): the reduced Hessian of the Lagrangian must be positive definite; at a
        saddle the search restarts along the directions of negative curvature.
    saddle_escapes : int
        At most this many rounds of restarts from saddles.
    mumps_permuting_scaling : int
        IPOPT's ``mumps_permuting_scaling`` of every NLP (0: none; IPOPT's default is 7, an
        automatic choice). The NLPs are solved in scaled variables, so the permuting scaling
        buys no accuracy here, while it costs most of the factorisation time of the
        Hermite-Simpson NLP (README, "Performance").
    mu_init_unbounded : float or None
        IPOPT's initial barrier parameter ``mu_init`` of the NLPs without a control bound (see
        :func:`solvers.optimal_control.transcription_lgr.nlp_ipopt_options`: their one
        inequality is inactive at every feasible point); None keeps IPOPT's default 0.1.
        Bounded NLPs always start at the default, since their bounds are active at the
        optimum.
    bounded_tol : float
        With an actuator limit that is active at the optimum, the mesh tolerance (instead of
        ``mesh_tol``) and the Hermite-Simpson agreement (instead of ``second_tol``). The
        torque of such an optimum has kinks where it meets and leaves the bound, so a uniform
        mesh converges at a low algebraic order (the error is estimated at the measured order,
        :func:`observed_order_error`) and the Hermite-Simpson cost is not extrapolated.

    Notes
    -----
    The IPOPT options (tol, max_iter, max_solve_seconds) are baked into the built NLP, so they
    are part of the NLP cache key: changing them builds (once) a new NLP for the mesh.
    """

    mesh_intervals: int = 20
    degree: int = 5
    ipopt_tol: float = 1e-12
    max_iter: int = 1000
    max_solve_seconds: float = 120.0
    search: bool = True
    windings: tuple = (-2, -1, 0, 1, 2)
    refine: bool = True
    mesh_tol: float = 1e-9
    max_refinements: int = 4
    resim_tol: float = 1e-7
    terminal_tol_deg: float = 1e-6
    rate_tol_deg_s: float = 1e-6
    second_transcription: bool = True
    hs_intervals: int = 200
    second_tol: float = 1e-7
    distinct_tol: float = 1e-6
    qp_guess: bool = False
    second_order: bool = True
    saddle_escapes: int = 3
    bounded_tol: float = 1e-6
    mumps_permuting_scaling: int = 0
    mu_init_unbounded: float | None = 1e-9

    def as_dict(self) -> dict:
        """The options as a plain dict (recorded in :attr:`OptimumResult.options`).

        Returns
        -------
        dict
            ``{field: value}`` for every field, ``windings`` as a list (JSON-safe).
        """
        d = dataclasses.asdict(self)
        d["windings"] = list(self.windings)
        return d

    def ipopt_options(self) -> dict:
        """The IPOPT options of every NLP these options build (part of the NLP cache key).

        Returns
        -------
        dict
            ``print_level`` 0, ``sb`` "yes", ``tol`` = ``ipopt_tol``, ``max_iter``,
            ``max_wall_time`` = ``max_solve_seconds`` (s), ``linear_solver`` "mumps",
            ``mumps_permuting_scaling`` and, unless None, ``mu_init_unbounded`` (applied by
            :func:`solvers.optimal_control.transcription_lgr.nlp_ipopt_options` to the NLPs
            without a control bound).
        """
        return {
            "print_level": 0,
            "sb": "yes",
            "tol": float(self.ipopt_tol),
            "max_iter": int(self.max_iter),
            "max_wall_time": float(self.max_solve_seconds),
            "linear_solver": "mumps",
            "mumps_permuting_scaling": int(self.mumps_permuting_scaling),
            **({} if self.mu_init_unbounded is None
               else {"mu_init_unbounded": float(self.mu_init_unbounded)}),
        }


@dataclasses.dataclass
class OptimumResult:
    """Outcome of :func:`solve_optimum`.

    ``status`` is ``"certified"`` (every check passed), ``"unconverged"`` (an optimum was found
    but a certification check failed or was switched off; see ``message``), ``"failed"`` (no
    start converged; ``J`` is nan) or, for a case with an actuator limit, ``"infeasible"`` (the
    duration is shorter than the minimum time under the bound; ``message`` gives it, and
    ``certification`` holds ``min_time`` and ``lower_bound_T``, :func:`minimum_time_lower_bound`). ``J`` in N^2 m^2 s, ``sign`` is +1 if the optimum ends on
    ``+qT`` (the target as given) and -1 for ``-qT``. ``trajectory`` holds the collocation
    polynomials on a dense grid: ``t`` (s), ``q`` (n, 4) normalised, ``w`` (n, 3) rad/s body,
    ``M`` (n, 3) N m body.

    Attributes
    ----------
    status : str
        ``"certified"``, ``"unconverged"``, ``"failed"`` or ``"infeasible"``.
    message : str
        ``"all certification checks passed"``, else every failed or skipped check (joined by
        ``"; "``); for ``"failed"``, why each start's point was rejected.
    J : float
        The collocation cost J* (N^2 m^2 s) of the best optimum on the finest mesh whose
        solve was accepted; nan when ``"failed"``.
    rel_error : float or None
        Estimated relative mesh error of ``J`` (:func:`mesh_error_estimate`); None when no
        refinement was accepted (or refinement is switched off).
    sign : int
        +1 if the optimum ends on ``+qT``, -1 for ``-qT``; 0 when ``"failed"``.
    iterations : int
        IPOPT iterations of the search (every start, the screening and the saddle escapes) and
        of the mesh refinement (the Hermite-Simpson solves are counted in ``certification``).
    solve_seconds : float
        Wall time of the whole search and certification (s).
    local_optima : list of dict
        The distinct local optima found (:func:`distinct_local_optima`), cheapest first.
    resim : dict
        The re-integration check (:func:`certify_resimulation`): ``J``, ``err_T_deg``,
        ``rate_err_T_deg_s``, ``quat_norm_T``, ``rel_diff_J``; empty if it failed or no
        start converged.
    second_transcription_J : float or None
        The Richardson-extrapolated Hermite-Simpson J (N^2 m^2 s); None when switched off,
        when a Hermite-Simpson solve was rejected or when no start converged.
    options : dict
        :meth:`OptimumOptions.as_dict` of the options used.
    trajectory : dict
        ``t`` (n,) s, ``q`` (n, 4) ``[x, y, z, w]`` inertial to body, normalised, ``w`` (n, 3)
        rad/s body axes, ``M`` (n, 3) N m body axes: the collocation polynomials of the
        optimum on the final mesh, ``n = 10 N d + 1`` uniform times; empty when ``"failed"``.
    starts : list of dict
        One record per start on the search mesh (``guess``, ``sign``, ``J`` in N^2 m^2 s,
        ``status``, ``iterations``, ``converged``, ``seconds``, ``constraint_violation``,
        ``rejected`` when its point was not taken, ``second_order`` on the checked best
        one; a guess that could not be put on the mesh has status ``"not solved"``), plus
        one ``"screening"`` record when the starts were screened on a coarse mesh.
    certification : dict
        Details of the checks that were run: ``guess`` (the start of the best optimum),
        ``meshes`` (N and J of the search mesh and of each refinement), ``search_exit``,
        ``second_order``, ``collocation_quat_norm_T``, ``hermite_simpson`` (per mesh),
        ``second_rel_diff`` and, for a family of equal optima, ``degenerate_by_symmetry``;
        for a bounded case also ``bound_utilisation`` (dense trajectory) and
        ``bound_utilisation_fine`` (the torque polynomials on a 4x finer grid) and
        ``bound_active`` (whether the bound holds with equality anywhere at the search
        optimum, which selects the bounded tolerances); empty when
        ``"failed"``.
    peak_torque : float or None
        ``max_t |M(t)|`` (N m, Euclidean norm) on the dense trajectory, for every case with an
        optimum (bounded or not); None when ``"failed"`` or ``"infeasible"``.
    peak_torque_axes : list of float or None
        ``max_t |M_i(t)|`` per body axis (N m) on the dense trajectory.
    bound_utilisation : float or None
        For a case with an actuator limit, the largest share of the bound the optimum uses on
        the dense trajectory: ``max_t |M| / M_max`` (norm) or ``max_t max_i |M_i| / M_i``
        (box); 1 on the bound, and never above ``1 + 1e-6`` for a certified optimum
        (:data:`PEAK_RTOL`). None without a limit.

    Notes
    -----
    A result of :func:`search_and_certify` that found an optimum also carries
    ``search_solution`` (not a field, not in :meth:`to_dict`): the search mesh ``N``, the
    decision vector ``x`` of the best optimum on it (scaled variables), its ``sign`` and the
    case's ``q0``, used as a warm start by :func:`solve_optimum_family`.
    """

    status: str
    message: str
    J: float
    rel_error: float | None
    sign: int
    iterations: int
    solve_seconds: float
    local_optima: list
    resim: dict
    second_transcription_J: float | None
    options: dict
    trajectory: dict = dataclasses.field(default_factory=dict, repr=False)
    starts: list = dataclasses.field(default_factory=list, repr=False)
    certification: dict = dataclasses.field(default_factory=dict)
    peak_torque: float | None = None
    peak_torque_axes: list | None = None
    bound_utilisation: float | None = None

    def to_dict(self) -> dict:
        """JSON-safe content, without the trajectory.

        Returns
        -------
        dict
            ``{field: value}`` for every field except ``trajectory``, each value passed
            through :func:`solvers.core.jsonsafe.json_safe`.
        """
        out = {}
        for f in dataclasses.fields(self):
            if f.name == "trajectory":
                continue
            out[f.name] = json_safe(getattr(self, f.name))
        return out


# ---------------------------------------------------------------------------------------------
# Initial guesses: trajectories {t, q, w, M} in SI, like the warm starts from the laws
# ---------------------------------------------------------------------------------------------
def _smoothstep(tau):
    return 3 * tau**2 - 2 * tau**3, 6 * tau - 6 * tau**2


def _with_torque(case, t, q, w):
    dw = np.gradient(w, t, axis=0)
    M = torque_for(case.inertia, case.momentum_bias, w, dw)
    return {"t": t, "q": q, "w": w, "M": M}


def initial_guesses(case: Case, qT, wT, windings=(-2, -1, 0, 1, 2), n=1001):
    """Initial-guess trajectories ``{name: (sign, {t, q, w, M})}`` for the search.

    * ``eigen[m]``: eigen-axis cubic (smoothstep) from q0 through the angle ``theta + 2 pi m``
      about the eigen-axis of ``q0^-1 qT`` (theta principal, in [0, pi]); ends on
      ``(-1)^m`` times the principal-sign target, so odd ``m`` go to the other quaternion sign.
    * ``coast+`` / ``coast-``: the rate blended linearly from w0 to wT, integrated from q0, then
      corrected by a smoothstep rotation onto ``+qT`` / ``-qT``.

    ``sign`` is relative to ``qT`` as given.

    The torque of every guess is that of Euler's equation
    (:func:`solvers.core.dynamics.torque_for`, momentum bias included) for its rate and the
    rate's numerical derivative. The eigen-axis guesses are exact kinematically; the coast
    guesses' rates are approximate (blended rate plus the correction's rate, exact when the two
    are aligned). They are starts, not solutions.

    Parameters
    ----------
    case : Case
        Body, ``q0``, ``w0`` and ``duration`` T of the slew.
    qT : array_like, shape (4,)
        Target attitude ``[x, y, z, w]`` (unit, inertial to body); the reference of ``sign``.
    wT : array_like, shape (3,)
        Target body rate (rad/s, body axes).
    windings : sequence of int, optional
        The windings ``m`` of the eigen-axis guesses.
    n : int, optional
        Samples of each guess, uniform on [0, T].

    Returns
    -------
    dict
        ``{name: (sign, trajectory)}`` with names ``"eigen[+0]"``, ``"eigen[-1]"``, ... (one
        per winding) and ``"coast+"``, ``"coast-"``; ``sign`` is +1 or -1; ``trajectory`` is
        ``{"t": (n,) s, "q": (n, 4) [x, y, z, w] inertial to body, "w": (n, 3) rad/s body,
        "M": (n, 3) N m body}``.
    """
    T = case.duration
    t = np.linspace(0.0, T, n)
    tau = t / T
    s, ds = _smoothstep(tau)
    q0 = np.asarray(case.q0, float)
    qT = np.asarray(qT, float)
    wT = np.asarray(wT, float)
    rel = quat_multiply(quat_conjugate(q0), qT)
    base_sign = 1 if rel[3] >= 0 else -1  # principal rotation reaches base_sign * qT
    phi = rotvec_from_quat(rel)
    theta = float(np.linalg.norm(phi))
    if theta > 1e-12:
        u = phi / theta
    else:
        u = case.w0 / np.linalg.norm(case.w0) if np.linalg.norm(case.w0) > 0 else np.array([1.0, 0, 0])
    out = {}
    for m in windings:
        ang = theta + 2 * np.pi * m
        q = quat_multiply(q0, quat_from_rotvec(np.outer(s * ang, u)))
        w = np.outer(ds * ang / T, u)
        sign = base_sign * (-1) ** (m % 2)
        out[f"eigen[{m:+d}]"] = (sign, _with_torque(case, t, q, w))
    # coast guesses
    wc = (1 - tau)[:, None] * case.w0 + tau[:, None] * wT
    qc = [q0]
    for i in range(n - 1):  # midpoint exponential steps of the blended rate
        dt = t[i + 1] - t[i]
        qc.append(quat_multiply(qc[-1], quat_from_rotvec(0.5 * (wc[i] + wc[i + 1]) * dt)))
    qc = np.array(qc)
    for sgn, label in ((1, "coast+"), (-1, "coast-")):
        corr = rotvec_from_quat(quat_multiply(quat_conjugate(qc[-1]), sgn * qT))
        # principal correction reaches +-(sgn qT); pick the one that reaches sgn*qT exactly
        rc = quat_multiply(quat_conjugate(qc[-1]), sgn * qT)
        if rc[3] < 0:
            ang = np.linalg.norm(corr)
            corr = corr / ang * (ang - 2 * np.pi) if ang > 0 else corr
        q = quat_multiply(qc, quat_from_rotvec(np.outer(s, corr)))
        w = wc + np.outer(ds / T, corr)  # approximate (exact for aligned rates)
        out[label] = (sgn, _with_torque(case, t, q, w))
    return out


# Largest component (scaled variables) of a restart step from a saddle along a direction of
# negative curvature: large enough to leave the saddle's basin, small against O(1) states.
_SADDLE_STEP = 0.05

# A change between meshes below this is taken as inside the asymptotic convergence regime, where
# the Richardson estimate of the finer mesh's error is trusted (see mesh_error_estimate).
_ASYMPTOTIC_CHANGE = 1e-6


def mesh_error_estimate(J_coarse, J_fine, degree, ratio=2, floor=0.0):
    """Estimated relative error of ``J_fine`` after refining the mesh by ``ratio``.

    Radau IIA collocation of degree ``d`` converges in the cost like ``h^(2d-1)`` on a smooth
    problem (measured on paper case 3 at d = 5: the change falls by 484 per halving of h, against
    2^9 = 512). Once the change between meshes is small (< 1e-6 relative, the asymptotic
    regime), the Richardson estimate ``|J_fine - J_coarse|/(ratio^(2d-1) - 1)`` is the error of
    ``J_fine``; before that the raw change is used, which is conservative.

    Parameters
    ----------
    J_coarse, J_fine : float
        Costs on the coarse and the refined mesh (any consistent unit).
    degree : int
        Radau points per interval.
    ratio : int, optional
        Refinement ratio of the mesh step.
    floor : float, optional
        Lower bound of the denominator (:func:`solvers.core.gap.relative_change`): for an optimum of
        zero cost (a zero-angle slew) the estimate is the absolute change over ``floor``. With
        ``floor = 0`` and ``J_fine = J_coarse = 0`` the estimate is 0.

    Returns
    -------
    float
        The estimated relative error of ``J_fine``.
    """
    if J_fine == J_coarse:
        return 0.0
    change = relative_change(J_coarse, J_fine, floor if floor > 0 else 1e-300)
    if change >= _ASYMPTOTIC_CHANGE:
        return change
    return change / (ratio ** (2 * degree - 1) - 1)


def observed_order_error(costs, floor=0.0):
    """Estimated relative error of the last of a sequence of costs on meshes halved each time,
    at the convergence order the sequence shows (for optima that are not smooth).

    With three or more costs, the last two changes ``d1 = |J_{n-2} - J_{n-1}|`` and
    ``d2 = |J_{n-1} - J_n|`` give the ratio ``r = d1 / d2 = 2^order``; when ``r > 2`` (at
    least first-order convergence) the geometric tail ``d2 / (r - 1)`` is the error of
    ``J_n``, otherwise (and with two costs) the raw change ``d2``, which is conservative.

    Parameters
    ----------
    costs : sequence of float
        Costs on successively halved meshes (any consistent unit), at least two.
    floor : float, optional
        Lower bound of the denominator (:func:`solvers.core.gap.relative_change`).

    Returns
    -------
    float
    """
    J = [float(c) for c in costs]
    d2 = abs(J[-1] - J[-2])
    denom = max(abs(J[-1]), floor, 1e-300)
    if d2 == 0.0:
        return 0.0
    if len(J) >= 3:
        r = abs(J[-3] - J[-2]) / d2
        if r > 2.0:
            return d2 / (r - 1.0) / denom
    return d2 / denom


def _continuous_sign(q):
    q = np.array(q, dtype=float)
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return q


def _trajectory_to_lgr(tr, traj, case):
    """Initial decision vector on the LGR mesh ``tr`` from a trajectory dict (SI units)."""
    T = case.duration
    ic = float(np.trace(case.inertia) / 3.0)
    t = np.asarray(traj["t"], float)
    q = _continuous_sign(traj["q"])
    w = np.asarray(traj["w"], float)
    M = np.asarray(traj["M"], float)
    ts = tr.node_times() * T
    tu = tr.control_times() * T
    Sq = np.array([np.interp(ts, t, q[:, i]) for i in range(4)])
    Sq /= np.linalg.norm(Sq, axis=0)
    Sw = np.array([np.interp(ts, t, w[:, i]) for i in range(3)]) * T
    U = np.array([np.interp(tu, t, M[:, i]) for i in range(3)]) * T**2 / ic
    return tr.pack(np.vstack([Sq, Sw]), U), q[-1]


# ---------------------------------------------------------------------------------------------
# One IPOPT solve
# ---------------------------------------------------------------------------------------------
def _accepted(r) -> bool:
    """Whether a solve's point goes on to certification (the same rule for every backend)."""
    x = r.get("x")
    return (r.get("status") in ACCEPTED_EXITS and x is not None
            and bool(np.all(np.isfinite(x))) and np.isfinite(r.get("f", np.nan))
            and r.get("g_viol", np.inf) < _FEASIBILITY_TOL)


def _rejection(r) -> str:
    """Why a solve's point was not taken (never a success-looking exit on its own)."""
    status = r.get("status", "unknown")
    if status in ACCEPTED_EXITS:
        viol = r.get("g_viol")
        if r.get("x") is None or not np.all(np.isfinite(r.get("x"))):
            return f"IPOPT exit {status} but the point is not finite"
        return (f"IPOPT exit {status} but the constraint violation {viol:.2e} exceeds "
                f"{_FEASIBILITY_TOL:g}")
    return f"IPOPT exit {status}"


def symmetry_axes(case, qT, wT, tol=1e-9):
    """Body axes about which the slew problem is invariant (unit vectors, body frame).

    A rotation ``r`` of the body axes about a body axis ``a`` maps solutions to solutions with
    the same boundary conditions when the inertia is axisymmetric about ``a`` (``I a = lam a``
    and the other two moments equal), the momentum bias and the rates ``w0``, ``wT`` are along
    ``a``, and ``q0^-1 qT`` is a rotation about ``a``. Its optima then come in one-parameter
    families of equal cost (zero curvature along the family).

    Parameters
    ----------
    case : Case
        The slew.
    qT, wT : array_like
        Target quaternion ``[x, y, z, w]`` (inertial to body) and body rate (rad/s).
    tol : float, optional
        Relative tolerance of the equalities.

    Returns
    -------
    list of ndarray
        The symmetry axes (at most one per distinct principal moment; none for a spherical body
        at rest with a zero-angle slew, whose optimum is the trivial one).
    """
    moments, vectors = np.linalg.eigh(case.inertia)
    scale = float(np.max(moments))
    rel = rotvec_from_quat(quat_multiply(quat_conjugate(case.q0), qT))
    axes = []
    for k in range(3):
        others = [moments[j] for j in range(3) if j != k]
        if abs(others[0] - others[1]) > tol * scale:
            continue
        a = vectors[:, k]
        if all(np.linalg.norm(np.cross(a, v)) <= tol * max(1.0, np.linalg.norm(v))
               for v in (rel, case.w0, wT, case.momentum_bias)):
            axes.append(a)
    return axes[:1] if len(axes) == 3 else axes  # spherical: the slew axis only


def _symmetry_generator(tr, x, axis, q0):
    """Tangent (scaled decision vector) of the family ``q -> L q r``, ``W -> R(r)^T W``,
    ``U -> R(r)^T U`` with ``r`` a rotation about the body axis ``axis`` and
    ``L = q0 r^-1 q0^-1`` (which keeps ``q(0) = q0``), by a central difference in the rotation
    angle."""
    S, U = tr.unpack(x)

    def moved(eps):
        r = quat_from_rotvec(eps * np.asarray(axis, float))
        L = quat_multiply(quat_multiply(q0, quat_conjugate(r)), quat_conjugate(q0))
        q = quat_multiply(quat_multiply(L, S[0:4].T), r).T
        R = rotation_matrix(r).T
        return tr.pack(np.vstack([q, R @ S[4:7]]), R @ U)

    eps = 1e-6
    return (moved(eps) - moved(-eps)) / (2 * eps)


def second_order_check(N, degree, x, p, generators=(), bound=None):
    """First- and second-order optimality figures of a point of the scaled LGR NLP.

    The multipliers are the least-squares solution of ``grad f + A^T lam = 0`` (independent of
    the solver that produced ``x``), ``A`` the Jacobian of the equality constraints and of the
    *active* inequalities (the sign selecting inequality ``scalar part >= 0`` is never active
    at a solution that reaches the target; a control-bound row is active when its slack is
    below ``1e-6`` of the bound, :data:`_ACTIVE_RTOL`). An active bound is part of the
    constraint Jacobian: the directions that would leave the bound are not feasible, so a
    bound-constrained optimum is judged on the null space of the equalities *and* the active
    bounds, not on the unconstrained reduced Hessian. The reduced Hessian ``Z^T H Z`` (``Z`` an orthonormal basis of the null space of
    ``A``, ``H`` the Hessian of ``f + lam.g``) is positive definite at a strict local minimum;
    a negative eigenvalue means a saddle: a feasible direction along which J decreases to
    second order.

    Parameters
    ----------
    N, degree : int
        Mesh of the LGR NLP (:func:`solvers.optimal_control.transcription_lgr.get_lgr_derivatives`).
    x : ndarray
        Decision vector (scaled variables).
    p : ndarray
        NLP parameters (:func:`solvers.optimal_control.problem.scaled_parameters`).
    generators : sequence of ndarray, optional
        Tangents of continuous symmetries of the problem (:func:`symmetry_axes`), decision
        vectors of the same size as ``x``.
    bound : ControlBound or None, optional
        The scaled control bound of the NLP (its bound rows, :func:`transcription_lgr.bound_points`).

    Returns
    -------
    dict
        With a bound also ``active_bounds`` (rows at the bound) and ``bound_multiplier_min``
        (the smallest least-squares multiplier of an active row, signed so that a KKT point
        has it >= 0; with many active rows per interval the multipliers are not unique, so it
        is reported, not tested). ``stationarity`` (max-norm of ``grad f + A^T lam``, scaled units), ``min_eig`` and
        ``max_eig`` of the reduced Hessian, ``negative`` (number of eigenvalues below
        ``-1e-8 max_eig``), ``directions`` ((n, k) feasible directions of negative curvature,
        most negative first, for restarts; not JSON), and with ``generators``: ``symmetric``
        (number of them that are feasible flat directions) and ``min_eig_transverse`` (the
        smallest eigenvalue on the complement of their span, the curvature that decides
        certification of a family of optima).
    """
    from threadpoolctl import threadpool_limits

    # dense products of a few hundred columns: one BLAS thread (on a loaded machine a
    # multithreaded BLAS is many times slower here, and the sweeps run one process per core)
    with threadpool_limits(limits=1, user_api="blas"):
        return _second_order_check(N, degree, x, p, generators, bound)


#: A control-bound row counts as active in :func:`second_order_check` when its slack is below
#: this share of the bound (IPOPT leaves active bounds within about 1e-8 of them).
_ACTIVE_RTOL = 1e-6


def _active_bound_rows(N, degree, x, bound):
    """Indices (among the bound rows of the LGR NLP) of the active rows, and the side of
    each (+1 upper, -1 lower)."""
    from .transcription_lgr import bound_points, lagrange_basis_matrix, radau_data

    n_nodes = N * degree + 1
    U = np.asarray(x, float)[7 * n_nodes:].reshape((3, N * degree), order="F")
    tau = radau_data(degree)[0]
    L = lagrange_basis_matrix(tau, bound_points(degree))  # (n_pts, d)
    rows, sides = [], []
    n_pts = L.shape[0]
    for k in range(N):
        Up = U[:, k * degree:(k + 1) * degree] @ L.T  # (3, n_pts)
        if bound.kind == "box":
            b = np.asarray(bound.box, float)[:, None]
            slack = (b - np.abs(Up)) / b
            for j, i in zip(*np.nonzero(slack.T <= _ACTIVE_RTOL)):  # row order: vec(Up)
                rows.append(k * 3 * n_pts + 3 * j + i)
                sides.append(1 if Up[i, j] > 0 else -1)
        else:
            slack = 1.0 - np.sum(Up * Up, axis=0) / bound.norm**2
            for j in np.nonzero(slack <= _ACTIVE_RTOL)[0]:
                rows.append(k * n_pts + j)
                sides.append(1)
    return np.array(rows, dtype=int), np.array(sides, dtype=float)


def _second_order_check(N, degree, x, p, generators, bound=None):
    # The reduced Hessian is formed in the control coordinates: the feasible directions are
    # Z = basis Zu, basis = [dS/dU; I] (the linearised dynamics) and Zu an orthonormal basis of
    # the null space of the reduced terminal (and active bound) rows. Its eigenvalues in an
    # orthonormal basis of range(Z) are those of the pencil (Z^T H Z, Z^T Z), and with
    # Hu = basis^T H basis, Gu = basis^T basis = I + dS/dU^T dS/dU both are Zu^T (.) Zu: the
    # products with the long (n, .) matrices are done once on the control columns, and Zu is
    # applied as a few Householder reflectors instead of as a dense matrix.
    from scipy.linalg import eigh, lapack
    from scipy.sparse import csc_matrix, vstack
    from scipy.sparse.linalg import splu

    def complement_basis(V):
        # Householder QR of V (n, r), full column rank: Q = [Q_1 Q_2] orthogonal, Q_2 an
        # orthonormal basis of the complement of range(V); kept as LAPACK's r reflectors,
        # which cost O(r n^2) on an (n, n) matrix (a dense Q_2 would cost O(n^3))
        qr, tau, _, info = lapack.dgeqrf(np.asarray(V, dtype=float))
        if info != 0:  # pragma: no cover - LAPACK argument error
            raise RuntimeError(f"dgeqrf failed (info {info})")
        return qr, tau

    def apply_q(reflectors, C, side="L", trans="N"):
        # Q C, Q^T C (side "L") or C Q, C Q^T (side "R")
        qr, tau = reflectors
        C = np.asfortranarray(C, dtype=float)
        lwork = max(1, 64 * (C.shape[1] if side == "L" else C.shape[0]))
        out, _, info = lapack.dormqr(side, trans, qr, tau, C, lwork)
        if info != 0:  # pragma: no cover - LAPACK argument error
            raise RuntimeError(f"dormqr failed (info {info})")
        return out

    def on_complement(reflectors, M, r):
        # Q_2^T M Q_2
        return apply_q(reflectors, apply_q(reflectors, M, "L", "T"), "R", "N")[r:, r:]

    fun = get_lgr_derivatives(N, degree, None if bound is None else bound.kind)
    m = fun.size1_out(1)
    grad, A_all, _ = fun(x, p, np.zeros(m))
    grad = np.array(grad).ravel()
    A_all = csc_matrix(A_all.sparse())
    n_states = 7 * (N * degree + 1)
    n_base = n_states + 7
    A = A_all[:n_base - 1]  # drop the inactive sign-selecting inequality
    active, sides = (np.zeros(0, int), np.zeros(0)) if bound is None else \
        _active_bound_rows(N, degree, x, bound)
    if active.size:
        A = vstack([A, A_all.tocsr()[n_base + active]]).tocsc()
    # Rows: initial state and collocation defects (square in the states: the initial value
    # problem, invertible), then the 6 terminal conditions. Feasible directions: any control
    # change dU, the states following from the linearised dynamics, projected on the terminal
    # conditions.
    A = A.tocsr()
    dyn, term = A[:n_states], A[n_states:]
    dyn_S, dyn_U = dyn[:, :n_states].tocsc(), dyn[:, n_states:].toarray()
    lu = splu(dyn_S)
    sens = -lu.solve(dyn_U)  # dS/dU, (n_states, n_controls)
    n_controls = sens.shape[1]
    term_red = term[:, :n_states] @ sens + term[:, n_states:]  # term @ basis
    _, sv, vt = np.linalg.svd(term_red, full_matrices=False)
    rank = int(np.sum(sv > 1e-12 * max(sv[0], 1e-300))) if sv.size else 0
    reflectors = complement_basis(vt[:rank].T) if rank else None
    if active.size:
        # many active rows per interval make A A^T singular: dense least squares
        lam = np.linalg.lstsq(A.T.toarray(), -grad, rcond=None)[0]
    else:
        # least-squares multipliers from the normal equations (A A^T is sparse and nonsingular)
        lam = splu(csc_matrix(A @ A.T)).solve(-(A @ grad))
    residual = grad + A.T @ lam
    lam_all = np.zeros(m)
    lam_all[:n_base - 1] = lam[:n_base - 1]
    lam_all[n_base + active] = lam[n_base - 1:]
    H = fun(x, p, lam_all)[2]
    H = csc_matrix(H.sparse())
    H_basis = H @ np.vstack([sens, np.eye(n_controls)])  # H @ basis (H is very sparse)
    Hu = sens.T @ H_basis[:n_states] + H_basis[n_states:]
    Gu = sens.T @ sens
    Gu[np.diag_indices(n_controls)] += 1.0
    if rank:
        Hr = on_complement(reflectors, Hu, rank)
        Gr = on_complement(reflectors, Gu, rank)
    else:
        Hr, Gr = Hu, Gu
    # eigenvalues only: the eigenvectors are needed for the directions of a saddle
    eig = eigh(Hr, Gr, eigvals_only=True, driver="gv")
    scale = max(abs(eig[-1]), 1e-300)
    negative = int(np.sum(eig < -1e-8 * scale))

    def to_x(coords):
        # null-space coordinates (columns) to decision-vector directions Z @ coords
        du = coords
        if rank:
            du = apply_q(reflectors, np.vstack([np.zeros((rank, coords.shape[1])), coords]))
        return np.vstack([sens @ du, du])

    if negative:
        _, vec = eigh(Hr, Gr, subset_by_index=[0, negative - 1])
        directions = to_x(vec)
    else:
        directions = np.zeros((x.size, 0))
    extra = {}
    flat = []
    for gen in generators:
        gen = np.asarray(gen, float)
        norm = np.linalg.norm(gen)
        # a generator that (nearly) vanishes leaves the point fixed: no family through it
        if (norm <= 1e-6 * max(1.0, np.linalg.norm(x))
                or np.linalg.norm(A @ gen) > 1e-6 * norm * max(1.0, abs(A).max())):
            continue
        if abs(gen @ (H @ gen)) <= 1e-8 * scale * norm**2:
            flat.append(gen / norm)
    if generators:
        # eigenvalues of the reduced Hessian on the complement of the symmetry directions:
        # project the generators out of the null-space basis (Gram-weighted); without a flat
        # generator that is the whole null space, whose eigenvalues are known
        eig_c = eig
        if flat:
            G = np.array(flat).T
            # generators in the basis Z: least squares Z c = G by its normal equations,
            # Z^T Z c = Z^T G (Z^T Z = Gr >= I is well conditioned)
            ZtG = sens.T @ G[:n_states] + G[n_states:]
            if rank:
                ZtG = apply_q(reflectors, ZtG, "L", "T")[rank:]
            coef = np.linalg.solve(Gr, ZtG)
            within = complement_basis(coef)
            eig_c = eigh(on_complement(within, Hr, len(flat)),
                         on_complement(within, Gr, len(flat)), eigvals_only=True)
        extra = {"symmetric": len(flat), "min_eig_transverse": float(eig_c[0])}
    if bound is not None:
        extra["active_bounds"] = int(active.size)
        extra["bound_multiplier_min"] = (float(np.min(lam[n_base - 1:] * sides))
                                         if active.size else None)
    return {"stationarity": float(np.max(np.abs(residual))), "min_eig": float(eig[0]),
            "max_eig": float(eig[-1]), "negative": negative, **extra,
            "directions": directions}


def constraint_violation(g, lbg, ubg) -> float:
    """Largest violation of ``lbg <= g <= ubg``, relative to ``max(1, |bound|)``.

    Relative as IPOPT's own relaxation of the bounds is (``bound_relax_factor``): a control
    bound ``U.U <= U_max^2`` of a slew with a large scaled torque is met to ``1e-8 U_max^2``,
    not to ``1e-8``; the equality rows have zero bounds and are measured absolutely.

    Parameters
    ----------
    g, lbg, ubg : array_like, shape (m,)
        Constraint values and their bounds (infinite bounds are no constraint).

    Returns
    -------
    float
        ``max_i`` of the relative violation of row ``i``; 0 when every row holds.
    """
    g, lbg, ubg = (np.asarray(v, dtype=float).ravel() for v in (g, lbg, ubg))
    if not g.size:
        return 0.0
    with np.errstate(invalid="ignore"):
        low = np.where(np.isfinite(lbg), (lbg - g) / np.maximum(1.0, np.abs(lbg)), 0.0)
        high = np.where(np.isfinite(ubg), (g - ubg) / np.maximum(1.0, np.abs(ubg)), 0.0)
    return float(np.max(np.maximum(low, 0) + np.maximum(high, 0)))


def _solve_nlp(solver, x0, p, lbg, ubg):
    """Run an nlpsol; returns dict(x, f, status, success, iterations, seconds, g_viol)."""
    t0 = time.perf_counter()
    try:
        sol = solver(x0=x0, p=p, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        x = np.array(sol["x"]).ravel()
        g = np.array(sol["g"]).ravel()
        viol = constraint_violation(g, lbg, ubg)
        status = str(stats.get("return_status", "unknown"))
        out = dict(x=x, f=float(sol["f"]), status=status,
                   iterations=int(stats.get("iter_count", -1)), g_viol=viol)
        out["success"] = _accepted(out)
    except Exception as exc:  # IPOPT / CasADi evaluation errors are results
        out = dict(x=None, f=float("nan"), status=f"exception: {exc}", success=False,
                   iterations=-1, g_viol=float("nan"))
    out["seconds"] = time.perf_counter() - t0
    return out


# ---------------------------------------------------------------------------------------------
# Certification pieces
# ---------------------------------------------------------------------------------------------
def _resimulate(case, tr, x, qT_target, wT_target):
    """Integrate the optimal torque polynomial with scipy (solvers.core.dynamics), interval by
    interval (the torque is discontinuous at mesh points). Returns dict of errors and J.

    The right-hand side is the single-state fast path of the dynamics
    (:func:`solvers.core.dynamics.rigid_body_rhs_1d`, the same numbers as the array functions)
    with the torque polynomial evaluated by Horner's rule in Python floats."""
    T = case.duration
    ic = float(np.trace(case.inertia) / 3.0)
    inertia, inertia_inv, bias = (np.asarray(a, dtype=float).tolist() for a in
                                  (case.inertia, case.inertia_inv, case.momentum_bias))
    N = tr.N
    y = np.concatenate([case.q0, case.w0, [0.0]])
    Jscale = max(abs(tr.scaled_cost(x)) * ic**2 / T**3, 1e-300)
    atol = np.concatenate([np.full(4, 1e-14), np.full(3, 1e-16), [1e-15 * Jscale]])
    for k in range(N):
        nodes, vals = tr.control_polynomial(x, k)
        vals = vals * ic / T**2
        t_a, t_b = k * T / N, (k + 1) * T / N

        # monomial coefficients of the interpolating torque polynomial (Vandermonde solve,
        # exact for d <= 9 nodes in [0, 1]), highest degree first for Horner's rule
        coeffs = np.linalg.solve(np.vander(nodes, increasing=True), vals.T)  # (d, 3)
        (lead_x, lead_y, lead_z), *lower = coeffs[::-1].tolist()

        def rhs(t, yy, t_a=t_a, lower=lower, lead=(lead_x, lead_y, lead_z)):
            s = (t - t_a) * N / T
            mx, my, mz = lead
            for cx, cy, cz in lower:
                mx, my, mz = mx * s + cx, my * s + cy, mz * s + cz
            qx, qy, qz, qw, wx, wy, wz, _ = yy.tolist()
            return (*rigid_body_rhs_1d((qx, qy, qz, qw), (wx, wy, wz), (mx, my, mz),
                                       inertia, inertia_inv, bias),
                    mx * mx + my * my + mz * mz)

        sol = solve_ivp(rhs, (t_a, t_b), y, method="DOP853", rtol=1e-12, atol=atol)
        if not sol.success:
            raise RuntimeError(f"re-integration failed: {sol.message}")
        y = sol.y[:, -1]
    qf, wf = y[:4], y[4:7]
    return {
        "J": float(y[7]),
        "err_T_deg": float(np.degrees(eigen_angle(qf, qT_target))),
        "rate_err_T_deg_s": float(np.degrees(np.linalg.norm(wf - wT_target))),
        "quat_norm_T": float(np.linalg.norm(qf)),
    }


def certify_resimulation(case, tr, x, qT, wT, J, options, problems):
    """Re-integrate the optimal torque and append to ``problems`` every check that fails.

    Parameters
    ----------
    case : Case
        The slew (inertia, bias, q0, w0, T).
    tr : LGRTranscription
        The mesh of ``x``.
    x : ndarray
        Decision vector (scaled variables).
    qT, wT : ndarray
        Target the optimum must reach: quaternion ``[x, y, z, w]`` inertial to body, body rate
        (rad/s).
    J : float
        The collocation cost J* (N^2 m^2 s).
    options : OptimumOptions
        Tolerances ``resim_tol``, ``terminal_tol_deg``, ``rate_tol_deg_s``.
    problems : list of str
        Failed checks are appended here.

    Returns
    -------
    dict
        ``J`` (re-integrated), ``err_T_deg``, ``rate_err_T_deg_s``, ``quat_norm_T`` and
        ``rel_diff_J`` (:func:`solvers.core.gap.relative_change` with the cost floor, so J* = 0 is
        no division by zero); empty if the integration failed.
    """
    try:
        resim = _resimulate(case, tr, x, qT, wT)
    except Exception as exc:  # a failed check is a result
        problems.append(f"re-integration failed: {exc}")
        return {}
    resim["rel_diff_J"] = relative_change(resim["J"], J, cost_floor(case.inertia, case.duration))
    if resim["rel_diff_J"] > options.resim_tol:
        problems.append(f"re-integrated J differs by {resim['rel_diff_J']:.2e}")
    if resim["err_T_deg"] > options.terminal_tol_deg:
        problems.append(f"re-integrated terminal attitude error {resim['err_T_deg']:.2e} deg")
    if resim["rate_err_T_deg_s"] > options.rate_tol_deg_s:
        problems.append(f"re-integrated terminal rate error {resim['rate_err_T_deg_s']:.2e} deg/s")
    return resim


def _hermite_simpson(case, tr, x, p, options, backend, bound=None, extrapolate=True):
    """Hermite-Simpson J on two meshes (N/2, N) warm-started from the LGR solution, and the
    Richardson extrapolation (16 J_N - J_{N/2}) / 15 (HS cost error ~ h^4)."""
    T = case.duration
    ic = float(np.trace(case.inertia) / 3.0)
    Js, info = [], []
    for Nh in (options.hs_intervals // 2, options.hs_intervals):
        S, U = tr.evaluate(x, np.linspace(0.0, 1.0, 2 * Nh + 1))
        x0 = np.concatenate([S.ravel(order="F"), U.ravel(order="F")])  # HSTranscription.pack
        r = backend.solve_hs(Nh, p, x0, bound)
        info.append({"N": Nh, "status": r["status"], "iterations": r["iterations"],
                     "seconds": r["seconds"]})
        if not _accepted(r):
            info[-1]["rejected"] = _rejection(r)
            return None, info
        Js.append(r["f"] * ic**2 / T**3)
        info[-1]["J"] = Js[-1]
    # the h^4 extrapolation assumes a smooth optimum; with an active bound the finer J is used
    return ((16 * Js[1] - Js[0]) / 15.0 if extrapolate else Js[1]), info


@dataclasses.dataclass
class SearchPlan:
    """How :func:`search_and_certify` chooses its starts (the certification never changes).

    Attributes
    ----------
    guesses : bool
        Include the generic guesses of :func:`initial_guesses` (and the QP start).
    screen_intervals : int or None
        Solve the trajectory starts first on this coarse LGR mesh and take only the cheapest
        ``screen_keep`` distinct coarse optima to the search mesh.
    screen_keep : int
        Coarse optima kept by the screening.
    starts : dict
        Extra starts ``{name: (sign, x0)}``, decision vectors on the search mesh (scaled
        variables), e.g. a solved neighbour's or the case's own optimum.
    """

    guesses: bool = True
    screen_intervals: int | None = None
    screen_keep: int = 2
    starts: dict = dataclasses.field(default_factory=dict)


class _BuiltOnce:
    """How :func:`solve_optimum` builds and solves its NLPs: each mesh built once
    (:mod:`solvers.optimal_control.transcription_lgr`, :mod:`solvers.optimal_control.transcription_hs`), the case data passed as
    parameters per solve. :mod:`benchmark.optimum_baseline` has the same three methods."""

    def __init__(self, options, family=False):
        self.ipopt = options.ipopt_options()
        self.degree = options.degree
        # A family solves every mesh once per case and optimum: the refinement and
        # Hermite-Simpson meshes, built for one solve as mapped MX graphs elsewhere, are then
        # worth building as SX, which evaluates faster (the benchmark's sweep_optimum target).
        self.family = bool(family)

    def layout(self, N, solved_once=False, bound_kind=None):
        """The LGR transcription of N intervals; ``solved_once`` for refinement meshes,
        ``bound_kind`` (None, "box", "norm") its control-bound variant."""
        return get_lgr(N, self.degree, self.ipopt, mapped=solved_once and not self.family,
                       bound_kind=bound_kind)

    def solve_lgr(self, tr, p, x0, kind, bound=None):
        lbg, ubg = tr.constraint_bounds(bound)
        return _solve_nlp(tr.solver, x0, p, lbg, ubg)

    def solve_hs(self, N, p, x0, bound=None):
        hs = get_hs(N, self.ipopt, None if bound is None else bound.kind, expanded=self.family)
        lbg, ubg = hs.constraint_bounds(bound)
        return _solve_nlp(hs.solver, x0, p, lbg, ubg)


# ---------------------------------------------------------------------------------------------
# The global search
# ---------------------------------------------------------------------------------------------
def distinct_local_optima(solutions, distinct_tol):
    """Group converged starts ``[(record, x)]`` into distinct local optima, cheapest first.

    Two starts reached the same optimum when they end on the same target sign and their costs
    agree to ``distinct_tol`` relative; the later ones are listed in its ``also_from``.

    Parameters
    ----------
    solutions : sequence of (dict, ndarray)
        Converged starts: a start record (``guess``, ``sign``, ``J`` in N^2 m^2 s,
        ``status``, ``iterations``) and its decision vector (not used here).
    distinct_tol : float
        Relative tolerance on J (relative to the cheaper optimum's ``|J|``).

    Returns
    -------
    list of dict
        One per distinct optimum, ascending in J: ``J``, ``sign``, ``guess``, ``status`` and
        ``iterations`` of its cheapest start, and ``also_from`` (the names of the other starts
        that reached it).
    """
    local = []
    for rec, _ in sorted(solutions, key=lambda s: s[0]["J"]):
        for opt in local:
            if opt["sign"] == rec["sign"] and abs(opt["J"] - rec["J"]) <= distinct_tol * abs(opt["J"]):
                opt["also_from"].append(rec["guess"])
                break
        else:
            local.append(dict(J=rec["J"], sign=rec["sign"], guess=rec["guess"], status=rec["status"],
                              iterations=rec["iterations"], also_from=[]))
    return local


def failed_search(records, iterations, seconds, options) -> "OptimumResult":
    """The result when no start reached a feasible stationary point (J is nan).

    Parameters
    ----------
    records : list of dict
        One per start, with ``guess`` and ``rejected`` (why its point was not taken; an IPOPT
        exit that looks like success is never given as the reason on its own).
    iterations : int
        IPOPT iterations of all starts.
    seconds : float
        Wall time of the search.
    options : OptimumOptions
        The options of the search.

    Returns
    -------
    OptimumResult
        ``status == "failed"``.
    """
    msg = "no start reached a feasible stationary point: " + "; ".join(
        f"{r['guess']}: {r.get('rejected', r['status'])}" for r in records)
    return OptimumResult("failed", msg, float("nan"), None, 0, iterations, seconds, [], {}, None,
                         options.as_dict(), {}, records, {})


def minimum_time_lower_bound(case, qT=None, wT=None) -> float:
    """A lower bound on the minimum slew time under the case's actuator limit (s).

    Independent of any transcription: the inertial angular momentum ``H = R^T (I w + h)``
    changes at the rate of the torque, so ``|H(t)| <= |H(0)| + m t`` and
    ``|H(t)| <= |H(T)| + m (T - t)`` with ``m`` the largest torque magnitude the limit allows
    (:attr:`solvers.core.actuator.ActuatorLimit.largest_torque`); the body rate obeys
    ``|w| <= (|H| + |h|) / I_min``; and the eigen-angle ``theta`` of ``q0^-1 qT`` (in [0, pi],
    either quaternion sign) is at most the path length ``integral_0^T |w| dt``. The least T
    for which that integral bound reaches ``theta`` is returned. It is the exact minimum time
    of a rest-to-rest eigen-axis slew of a spherical body under a norm bound
    (``2 sqrt(theta I / m)``) and below the minimum time otherwise.

    Parameters
    ----------
    case : Case
        The slew and its ``actuator`` (required).
    qT, wT : array_like, optional
        Target attitude ``[x, y, z, w]`` (inertial to body) and body rate (rad/s); the case's
        by default.

    Returns
    -------
    float
        The bound (s); 0 for a zero-angle slew.
    """
    from scipy.optimize import brentq

    qT = case.qT if qT is None else np.asarray(qT, float)
    wT = case.wT if wT is None else np.asarray(wT, float)
    m = case.actuator.largest_torque
    I, h = np.asarray(case.inertia, float), np.asarray(case.momentum_bias, float)
    I_min = float(np.min(np.linalg.eigvalsh(I)))
    a = float(np.linalg.norm(I @ case.w0 + h))
    b = float(np.linalg.norm(I @ wT + h))
    hb = float(np.linalg.norm(h))
    theta = float(eigen_angle(case.q0, qT))

    def reach(T):  # integral_0^T (min(a + m t, b + m (T - t)) + |h|) dt / I_min
        t_cross = min(max((b - a + m * T) / (2 * m), 0.0), T)
        rise = a * t_cross + 0.5 * m * t_cross**2
        fall = b * (T - t_cross) + 0.5 * m * (T - t_cross) ** 2
        return (rise + fall + hb * T) / I_min

    if theta <= 0.0:
        return 0.0
    hi = 1.0
    while reach(hi) < theta:
        hi *= 2.0
    return float(brentq(lambda T: reach(T) - theta, 0.0, hi, xtol=1e-14, rtol=1e-14))


#: IPOPT exits that say the NLP has no feasible point (from that start).
_INFEASIBLE_EXITS = ("Infeasible_Problem_Detected", "Restoration_Failed",
                     "Error_In_Step_Computation")


def _infeasible_or_failed(case, qT, wT, failed: OptimumResult) -> OptimumResult:
    """A bounded search where no start converged: ``"infeasible"`` when the duration is below
    the minimum time under the bound, else the failure with the reason.

    The minimum time comes from :func:`solvers.optimal_control.min_time.solve_min_time` (for
    the target the search was given); when it cannot be computed, the transcription-free lower
    bound :func:`minimum_time_lower_bound` decides when it proves infeasibility.
    """
    T = case.duration
    limit = str(case.actuator)
    lower = minimum_time_lower_bound(case, qT, wT)
    info = {"lower_bound_T": lower}
    try:
        from .min_time import solve_min_time

        target = case if (np.allclose(qT, case.qT) or np.allclose(-qT, case.qT)) and \
            np.allclose(wT, case.wT) else case.with_changes(qT=qT, wT=wT)
        mt = solve_min_time(target)
        info["min_time"] = mt.to_dict()
        T_min = mt.T if mt.status in ("certified", "unconverged") else float("nan")
    except Exception as exc:  # noqa: BLE001 - the minimum time is a diagnosis, not the result
        info["min_time"] = {"status": "failed", "message": f"{type(exc).__name__}: {exc}"}
        T_min = float("nan")
    failed.certification = info
    if np.isfinite(T_min) and T < T_min:
        failed.status = "infeasible"
        failed.message = (f"the duration {T:g} s is shorter than the minimum time {T_min:.10g} s "
                          f"under the bound {limit} (minimum time {mt.status}); no torque "
                          f"within the bound reaches the target in {T:g} s")
    elif T < lower:
        failed.status = "infeasible"
        failed.message = (f"the duration {T:g} s is shorter than {lower:.10g} s, a lower bound "
                          f"on the minimum time under the bound {limit} (angular momentum "
                          f"and path-length argument); the minimum time itself was not "
                          f"computed ({info['min_time'].get('message', '')})")
    elif np.isfinite(T_min):
        failed.message = (f"{failed.message}; the minimum time under the bound {limit} is "
                          f"{T_min:.10g} s, below the duration {T:g} s, so the bounded problem "
                          f"is feasible and the search failed")
    else:
        every = all(r.get("status") in _INFEASIBLE_EXITS for r in failed.starts)
        failed.message = (f"{failed.message}; "
                          + ("every start ended in an IPOPT infeasibility exit, but " if every
                             else "")
                          + f"the minimum time under the bound {limit} could not be computed "
                          f"and the duration {T:g} s is above its lower bound {lower:.6g} s: "
                          f"feasibility is undecided")
    return failed


def solve_optimum(case: Case, options: OptimumOptions | None = None, warm_starts=None,
                  terminal=None) -> OptimumResult:
    """Certified minimum-torque optimum of ``case`` (see the module docstring).

    Parameters
    ----------
    case : Case
        Body and boundary conditions (the optimum uses (qT, wT), docs/interpretation.md).
    options : OptimumOptions, optional
    warm_starts : dict, optional
        ``{name: {"t": (n,), "q": (n, 4), "w": (n, 3) rad/s, "M": (n, 3) N m}}``, e.g. the
        closed-loop trajectories of the laws; interpolated onto the mesh, solved towards the
        target sign they end on.
    terminal : (qT, wT), optional
        Overrides the case's target (quaternion ``[x, y, z, w]`` inertial to body, rad/s body),
        e.g. the state a law actually reached ("gap_matched").

    Returns
    -------
    OptimumResult
        Never raises for solver trouble: see ``status`` and ``message``.
    """
    options = options or OptimumOptions()
    return search_and_certify(case, options, warm_starts, terminal, _BuiltOnce(options))


def search_and_certify(case, options, warm_starts, terminal, backend,
                       plan: "SearchPlan | None" = None) -> OptimumResult:
    """The global search and certification of :func:`solve_optimum`.

    Parameters
    ----------
    case, options, warm_starts, terminal
        As for :func:`solve_optimum`.
    backend : object
        Builds and solves the NLPs: ``layout(N, solved_once)``, ``solve_lgr(tr, p, x0, kind)``,
        ``solve_hs(N, p, x0)``; the one place both the solver and its benchmark baseline share.
    plan : SearchPlan, optional
        How the starts are chosen (the family path of :func:`solve_optimum_family`); by default
        every start is solved on the search mesh. The certification is the same either way.

    Returns
    -------
    OptimumResult
    """
    plan = plan or SearchPlan()
    t_start = time.perf_counter()
    qT, wT = (case.qT, case.wT) if terminal is None else terminal
    qT = np.asarray(qT, float) / np.linalg.norm(qT)
    wT = np.asarray(wT, float)
    T = case.duration
    ic = float(np.trace(case.inertia) / 3.0)
    Jfac = ic**2 / T**3
    J_floor = cost_floor(case.inertia, T)
    bound = ControlBound.from_actuator(getattr(case, "actuator", None), Scale(ic, T))
    bound_kind = None if bound is None else bound.kind
    tr = backend.layout(options.mesh_intervals, bound_kind=bound_kind)

    def params(sign):
        return scaled_parameters(case.inertia, case.momentum_bias, T, case.q0, case.w0,
                                 sign * qT, wT)[0]

    if bound is not None and T < minimum_time_lower_bound(case, qT, wT):
        # shorter than a transcription-free lower bound on the minimum time: no start can
        # converge, so the search is not run (the minimum time is computed for the message)
        failed = OptimumResult("failed", "not solved: the duration is below a lower bound on "
                               "the minimum time", float("nan"), None, 0, 0, 0.0, [], {}, None,
                               options.as_dict(), {}, [], {})
        failed = _infeasible_or_failed(case, qT, wT, failed)
        failed.solve_seconds = time.perf_counter() - t_start
        return failed
    guesses = initial_guesses(case, qT, wT, options.windings) if plan.guesses else {}
    if not plan.guesses:
        starts = {}
    elif not options.search:
        # the plain slerp guess towards qT as given: the winding that ends on +qT the short way
        name = "eigen[+0]" if guesses["eigen[+0]"][0] == 1 else "eigen[-1]"
        starts = {f"slerp:{name}": guesses[name]}
    else:
        starts = dict(guesses)
    if options.qp_guess and terminal is None:
        from .convex import linearised_min_torque

        qp = linearised_min_torque(case)
        if qp.get("status") in ("optimal", "optimal_inaccurate"):
            M = np.asarray(qp["M"], float)  # piecewise constant: one per interval
            traj = {"t": qp["t"], "q": qp["q"], "w": qp["w"], "M": np.vstack([M, M[-1:]])}
            q_end = _continuous_sign(traj["q"])[-1]
            starts["qp"] = (1 if np.dot(q_end, qT) >= 0 else -1, traj)
    for wname, traj in (warm_starts or {}).items():
        q_end = _continuous_sign(traj["q"])[-1]
        starts[f"warm:{wname}"] = (1 if np.dot(q_end, qT) >= 0 else -1, traj)

    records, solutions = [], []

    def search_solve(name, sign, x0):
        r = backend.solve_lgr(tr, params(sign), x0, "search", bound)
        converged = _accepted(r)
        rec = dict(guess=name, sign=int(sign), J=r["f"] * Jfac, status=r["status"],
                   iterations=r["iterations"], converged=converged, seconds=r["seconds"],
                   constraint_violation=r.get("g_viol"))
        if not converged:
            rec["rejected"] = _rejection(r)
        records.append(rec)
        if converged:
            solutions.append((rec, r["x"]))

    screened = {}
    if plan.screen_intervals and len(starts) > plan.screen_keep:
        # screening: every trajectory start on a coarse mesh; the cheapest few go on to the
        # search mesh from their coarse solutions (the rest are recorded as screened out)
        trc = backend.layout(plan.screen_intervals, bound_kind=bound_kind)
        ranked = []
        for name, (sign, traj) in starts.items():
            try:
                xc, _ = _trajectory_to_lgr(trc, traj, case)
            except Exception:  # noqa: BLE001 - a bad guess is simply not a candidate
                continue
            r = backend.solve_lgr(trc, params(sign), xc, "screen", bound)
            screened[name] = dict(J=r["f"] * Jfac, status=r["status"],
                                  iterations=r["iterations"])
            if _accepted(r):
                ranked.append((r["f"], name, sign, r["x"]))
        ranked.sort(key=lambda item: item[0])
        kept = []
        for f, name, sign, xc in ranked:
            if any(k[2] == sign and abs(k[0] - f) <= 1e-3 * max(abs(f), 1e-300) for k in kept):
                continue  # the same coarse optimum as a kept start
            kept.append((f, name, sign, xc))
            if len(kept) == plan.screen_keep:
                break
        if kept:
            starts = {}
            for _, name, sign, xc in kept:
                S, _ = trc.evaluate(xc, tr.node_times())
                _, U = trc.evaluate(xc, tr.control_times())
                starts[f"{name}@N{trc.N}"] = (sign, tr.pack(S, U))
    for name, (sign, x0) in dict(plan.starts).items():
        starts[name] = (sign, np.asarray(x0, float))
    for name, (sign, traj) in starts.items():
        if isinstance(traj, np.ndarray):
            search_solve(name, sign, traj)
            continue
        try:
            x0, _ = _trajectory_to_lgr(tr, traj, case)
        except Exception as exc:
            records.append(dict(guess=name, sign=sign, J=float("nan"), status="not solved",
                                iterations=0, converged=False, rejected=f"bad guess: {exc}"))
            continue
        search_solve(name, sign, x0)
    if screened:
        records.append(dict(guess="screening", sign=0, J=float("nan"), status="screened",
                            iterations=int(sum(max(v["iterations"], 0)
                                               for v in screened.values())),
                            converged=False, starts=screened,
                            rejected="coarse-mesh screening of the starts"))

    # second-order check of the best optimum; from a saddle, restart along the directions of
    # negative curvature (the symmetric starts of a slew about a principal axis all stay in
    # the invariant eigen-axis subspace, where a saddle looks like a minimum)
    second = None
    rounds = 0
    sym_axes = symmetry_axes(case, qT, wT)
    while solutions and options.second_order:
        best_rec, best_x = min(solutions, key=lambda s: s[0]["J"])
        generators = [_symmetry_generator(tr, best_x, a, case.q0) for a in sym_axes]
        second = second_order_check(tr.N, options.degree, best_x, params(best_rec["sign"]),
                                    generators, bound)
        best_rec["second_order"] = {k: v for k, v in second.items() if k != "directions"}
        if second["negative"] == 0 or rounds >= options.saddle_escapes:
            break
        rounds += 1
        for k in range(min(2, second["negative"])):
            v = second["directions"][:, k]
            v = _SADDLE_STEP * v / np.max(np.abs(v))
            for sgn, label in ((1, "+"), (-1, "-")):
                search_solve(f"{best_rec['guess']}>escape[{rounds}.{k}{label}]",
                             best_rec["sign"], best_x + sgn * v)

    local = distinct_local_optima(solutions, options.distinct_tol)
    iterations = int(sum(max(r["iterations"], 0) for r in records))
    if not solutions:
        failed = failed_search(records, iterations, time.perf_counter() - t_start, options)
        if bound is not None:
            failed = _infeasible_or_failed(case, qT, wT, failed)
            failed.solve_seconds = time.perf_counter() - t_start
        return failed

    best_rec, best_x = min(solutions, key=lambda s: s[0]["J"])
    search_N, search_x = tr.N, best_x
    sign = best_rec["sign"]
    p = params(sign)
    problems = []
    cert = {"guess": best_rec["guess"], "meshes": [{"N": tr.N, "J": best_rec["J"]}],
            "search_exit": best_rec["status"]}
    if options.second_order:
        cert["second_order"] = best_rec.get("second_order")
        if cert["second_order"] is None:
            problems.append("second-order check not run on the best optimum")
        elif cert["second_order"]["negative"] > 0:
            problems.append(
                f"saddle point: the reduced Hessian has {cert['second_order']['negative']} "
                f"negative eigenvalue(s) (smallest {cert['second_order']['min_eig']:.3e}, "
                f"largest {cert['second_order']['max_eig']:.3e}) and {options.saddle_escapes} "
                f"rounds of restarts along them found nothing cheaper")
        elif (cert["second_order"].get("symmetric", 0) > 0
              and cert["second_order"]["min_eig_transverse"]
              > 1e-10 * cert["second_order"]["max_eig"]):
            cert["degenerate_by_symmetry"] = (
                "the optimum is one of a continuous family of equal cost (rotations about the "
                "body's symmetry axis); the curvature across the family is positive")
        elif cert["second_order"]["min_eig"] <= 1e-10 * cert["second_order"]["max_eig"]:
            problems.append(
                f"degenerate optimum: the reduced Hessian is singular (smallest eigenvalue "
                f"{cert['second_order']['min_eig']:.3e}, largest "
                f"{cert['second_order']['max_eig']:.3e}): J* is a minimum only to first order")
    else:
        problems.append("second-order check switched off")

    # an active bound puts kinks into the optimal torque (where it meets and leaves the bound):
    # collocation then converges at a low order that the error estimates must measure
    bound_active = bound is not None and _active_bound_rows(tr.N, options.degree, best_x,
                                                            bound)[0].size > 0
    mesh_tol = options.bounded_tol if bound_active else options.mesh_tol
    if bound is not None:
        cert["bound_active"] = bool(bound_active)

    # 1. mesh refinement
    rel_error = None
    J_best = best_rec["J"]
    history = [J_best]
    if options.refine:
        for _ in range(options.max_refinements):
            tr2 = backend.layout(2 * tr.N, solved_once=True, bound_kind=bound_kind)
            S, U = tr.evaluate(best_x, tr2.node_times())
            _, U = tr.evaluate(best_x, tr2.control_times())
            r = backend.solve_lgr(tr2, p, tr2.pack(S, U), "refine", bound)
            iterations += max(r["iterations"], 0)
            cert["meshes"].append({"N": tr2.N, "J": r["f"] * Jfac, "status": r["status"],
                                   "iterations": r["iterations"]})
            if not _accepted(r):
                problems.append(f"refinement to N={tr2.N}: {_rejection(r)}")
                break
            J_new = r["f"] * Jfac
            history.append(J_new)
            rel_error = (observed_order_error(history, floor=J_floor) if bound_active else
                         mesh_error_estimate(J_best, J_new, options.degree, floor=J_floor))
            cert["meshes"][-1]["change"] = relative_change(J_new, J_best, J_floor)
            tr, best_x, J_best = tr2, r["x"], J_new
            # with a bound, refine also until the torque polynomials keep it between the
            # samples of the dense trajectory (where the NLP holds it)
            overshoot = (0.0 if bound is None else
                         _fine_utilisation(tr, best_x, case.actuator, ic, T) - 1.0)
            if rel_error < mesh_tol and overshoot <= PEAK_RTOL:
                break
        if rel_error is not None and rel_error >= mesh_tol:
            problems.append(f"mesh refinement: estimated relative error {rel_error:.2e} >= "
                            f"{mesh_tol:g} after {len(cert['meshes']) - 1} refinements")
        elif rel_error is None and not any("refinement to" in m for m in problems):
            problems.append("mesh refinement: no refinement was solved")
    else:
        problems.append("mesh refinement switched off")

    # 2. re-integration
    resim = certify_resimulation(case, tr, best_x, qT, wT, J_best, options, problems)
    S, _ = tr.unpack(best_x)
    cert["collocation_quat_norm_T"] = float(np.linalg.norm(S[0:4, -1]))

    # 3. second transcription
    J2 = None
    if options.second_transcription:
        J2, info = _hermite_simpson(case, tr, best_x, p, options, backend, bound,
                                    extrapolate=not bound_active)
        cert["hermite_simpson"] = info
        if J2 is None:
            problems.append("Hermite-Simpson transcription: "
                            + (info[-1].get("rejected", "not solved") if info else "not solved"))
        else:
            cert["second_rel_diff"] = relative_change(J2, J_best, J_floor)
            if cert["second_rel_diff"] > (options.bounded_tol if bound_active
                                          else options.second_tol):
                problems.append(f"Hermite-Simpson J differs by {cert['second_rel_diff']:.2e}")
    else:
        problems.append("second transcription switched off")

    # dense trajectory (collocation polynomials)
    tau = np.linspace(0.0, 1.0, DENSE_SAMPLES_PER_NODE * tr.N * tr.degree + 1)
    Sd, Ud = tr.evaluate(best_x, tau)
    qd = Sd[0:4].T / np.linalg.norm(Sd[0:4].T, axis=1, keepdims=True)
    traj = {"t": tau * T, "q": qd, "w": Sd[4:7].T / T, "M": Ud.T * ic / T**2}
    peak = peak_torque_figures(traj["M"], getattr(case, "actuator", None))
    if bound is not None:
        fine = _fine_utilisation(tr, best_x, case.actuator, ic, T)
        cert["bound_utilisation"] = peak["bound_utilisation"]
        cert["bound_utilisation_fine"] = fine
        worst = max(peak["bound_utilisation"], fine)
        if worst > 1.0 + PEAK_RTOL:
            problems.append(f"the optimal torque exceeds the bound by {worst - 1.0:.2e} "
                            f"(relative) between collocation points")

    status = "certified" if not problems else "unconverged"
    message = "all certification checks passed" if not problems else "; ".join(problems)
    result = OptimumResult(status, message, float(J_best), rel_error, int(sign), iterations,
                           time.perf_counter() - t_start, local, resim, J2, options.as_dict(),
                           traj, records, cert, **peak)
    result.search_solution = {"N": search_N, "x": search_x, "sign": int(sign), "q0": case.q0}
    return result


# ---------------------------------------------------------------------------------------------
# Families of cases
# ---------------------------------------------------------------------------------------------
def _family_features(case):
    """Scaled description of a case for the nearest-neighbour warm start: the problem depends
    on q0 and qT only through q0^-1 qT, and on I, T through In, W0 = T w0, WT = T wT."""
    ic = float(np.trace(case.inertia) / 3.0)
    rel = rotvec_from_quat(quat_multiply(quat_conjugate(case.q0), case.qT))
    return np.concatenate([np.diag(case.inertia) / ic, rel, case.w0 * case.duration,
                           case.wT * case.duration])


def _moved_solution(tr, solution, case, qT):
    """A neighbour's search solution as a start for ``case``: its attitudes rotated (left, in
    the inertial frame) so that they start at ``case.q0``; rates and torques (body frame,
    scaled) unchanged. Returns ``(sign, x0)`` with the sign of ``qT`` it ends nearest."""
    S, U = tr.unpack(solution["x"])
    L = quat_multiply(case.q0, quat_conjugate(solution["q0"]))
    q = quat_multiply(L, S[0:4].T)
    sign = 1 if np.dot(q[-1], qT) >= 0 else -1
    return sign, tr.pack(np.vstack([q.T, S[4:7]]), U)


# Solved search solutions of this process, for neighbour warm starts across calls (a sweep's
# worker solves one task after another): bounded, newest last.
_NEIGHBOURS: list = []
_MAX_NEIGHBOURS = 512


def solve_optimum_family(cases, options: OptimumOptions | None = None, warm_starts=None,
                         matched=None, screen_intervals=8, screen_keep=2, neighbours=None):
    """Certified optima of a family of cases, and of each law's matched terminal state, fast.

    Every result is certified exactly as by :func:`solve_optimum` (second-order check, mesh
    refinement, re-integration, Hermite-Simpson); only the choice of starts differs:

    * the case's own optimum: the generic guesses and the laws' trajectories are screened on a
      coarse LGR mesh (``screen_intervals``) and only the ``screen_keep`` cheapest distinct
      coarse optima, plus the solution of the nearest already solved case of the family (in the
      scaled parameters In, q0^-1 qT, T w0, T wT), are solved on the search mesh;
    * a law's matched optimum (the terminal state the law reached): started from the case's
      own optimum and from the law's trajectory only (no generic guesses).

    The NLPs are built once per process (:func:`solvers.optimal_control.transcription_lgr.get_lgr`) and reused
    for every case; the refinement and Hermite-Simpson meshes are built as SX (the same NLPs,
    slower to build and faster to evaluate, which pays when every case solves them).

    Parameters
    ----------
    cases : sequence of Case
        The family.
    options : OptimumOptions, optional
        As for :func:`solve_optimum`.
    warm_starts : sequence of dict, optional
        Per case, ``{name: {"t", "q", "w", "M"}}`` trajectories (e.g. the laws' histories).
    matched : sequence of dict, optional
        Per case, ``{law: (q_T, w_T, trajectory)}``: the terminal state (quaternion ``[x, y, z,
        w]`` inertial to body, body rate rad/s) a law reached and its trajectory.
    screen_intervals : int, optional
        Coarse mesh of the screening (``None``: no screening).
    screen_keep : int, optional
        Coarse optima taken to the search mesh.
    neighbours : list, optional
        Store of solved cases ``[(features, search solution)]`` searched for the nearest
        neighbour and appended to; by default the process-wide store, so that successive calls
        in one worker (one per task of a sweep) warm-start from each other.

    Returns
    -------
    list of dict
        Per case ``{"optimum": OptimumResult, "matched": {law: OptimumResult}}``.
    """
    options = options or OptimumOptions()
    backend = _BuiltOnce(options, family=True)
    tr = backend.layout(options.mesh_intervals)
    solved = _NEIGHBOURS if neighbours is None else neighbours  # (features, search solution)
    out = []
    for i, case in enumerate(cases):
        warm = (warm_starts[i] if warm_starts is not None else None) or {}
        qT = np.asarray(case.qT, float) / np.linalg.norm(case.qT)
        extra = {}
        usable = [(f, sol) for f, sol in solved
                  if sol["N"] == tr.N and sol["x"].size == tr.n_state_nodes * 7 + tr.n_controls * 3]
        if usable:
            feats = _family_features(case)
            j = int(np.argmin([np.linalg.norm(f - feats) for f, _ in usable]))
            extra["neighbour"] = _moved_solution(tr, usable[j][1], case, qT)
        plan = SearchPlan(guesses=True, screen_intervals=screen_intervals,
                          screen_keep=screen_keep, starts=extra)
        own = search_and_certify(case, options, warm, None, backend, plan)
        own_solution = getattr(own, "search_solution", None)
        if own.status == "certified" and own_solution is not None:
            solved.append((_family_features(case), own_solution))
            if neighbours is None and len(solved) > _MAX_NEIGHBOURS:
                del solved[0]
        results = {"optimum": own, "matched": {}}
        for law, (q_T, w_T, traj) in ((matched[i] if matched is not None else None)
                                      or {}).items():
            starts = {}
            if own_solution is not None:
                qTl = np.asarray(q_T, float) / np.linalg.norm(q_T)
                sign = 1 if np.dot(own_solution["sign"] * qT, qTl) >= 0 else -1
                starts["own optimum"] = (sign, own_solution["x"])
            mplan = SearchPlan(guesses=own_solution is None, starts=starts)
            results["matched"][law] = search_and_certify(case, options, {law: traj},
                                                         (q_T, w_T), backend, mplan)
        out.append(results)
    return out
