"""The certified minimum-torque optimum of a fixed-time slew (CasADi / IPOPT).

Problem (paper Eqs 52, 53; docs/interpretation.md, docs/analytic-optima.md)::

    min J = integral_0^T M.M dt          (no 1/2; N m, s)
    I omega_dot + omega x (I omega + h) = M,    q_dot = 1/2 q (x) [omega, 0]
    q(0) = q0, omega(0) = w0, q(T) = +-qT (same attitude), omega(T) = wT,  T fixed.

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rate in body axes
(rad/s internally; deg and deg/s in the reported errors); attitudes compared by eigen-angle.

The problem has several local minima (the two quaternion signs of the target and the number
of turns about the way), so :func:`solve_optimum` is a *global search*: it solves the
Legendre-Gauss-Radau NLP of :mod:`solvers.optimal_control.transcriptions.lgr` (built once per mesh and reused)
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
3. a second, independent transcription (Hermite-Simpson, :mod:`solvers.optimal_control.transcriptions.hermite_simpson`,
   two meshes with Richardson extrapolation) that must agree with J*.

The problem (model, boundary conditions, objective, bounds) is defined once in
:mod:`solvers.optimal_control.problem`; both transcriptions and the benchmark baseline build
their NLPs from it.

**Actuator limits.** With ``case.actuator`` set (a norm bound ``|M| <= m`` or a box
``|M_i| <= b_i``), the same search and certification solve Eq 52 under the bound. The LGR NLP
holds the bound at every time of the reported dense trajectory (``10 d`` uniform points per
interval and its end, :func:`solvers.optimal_control.transcriptions.lgr.bound_points`), not only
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

The pieces, one module each: :mod:`.problem` (the problem, :class:`~.slew_problem.SlewProblem`),
:mod:`.transcriptions` (the NLPs), :mod:`.guesses` (starts), :mod:`.search` (global search and
saddle escapes), :mod:`.second_order`, :mod:`.certify` (mesh error, re-integration, second
transcription), :mod:`.feasibility` (bounded feasibility), :mod:`.family` (families of cases),
:mod:`.options` and :mod:`.result` (the types). This module is the entry point
:func:`solve_optimum` and re-exports their public names.

IPOPT failures are results (``status`` / ``message``), never exceptions, and a start that did
not converge is never reported as the optimum. Which IPOPT exits are taken to certification is
:data:`ACCEPTED_EXITS`: the certification checks, not the exit string, decide whether J* is
trusted, and a failure message gives for every start why its point was rejected.

Relative figures of the certification use :func:`solvers.core.gap.relative_change` with the cost
floor of :func:`solvers.core.gap.cost_floor`, so an optimum of zero cost (a zero-angle slew) is
certified without a division by zero.

:func:`~.family.solve_optimum_family` solves whole families (sweeps) with the same certification and
fewer solves: coarse-mesh screening of the starts, nearest-neighbour warm starts, and matched
re-solves started from the case's own optimum.
"""

from __future__ import annotations

from ..core.case import Case
from .backend import BuiltOnce
from .certify import mesh_error_estimate, observed_order_error
from .family import solve_optimum_family
from .feasibility import minimum_time_lower_bound
from .guesses import initial_guesses
from .options import OptimumOptions
from .result import PEAK_RTOL, OptimumResult, peak_torque_figures
from .search import SearchPlan, failed_search, search_and_certify
from .second_order import second_order_check, symmetry_axes
from .transcriptions.base import ACCEPTED_EXITS, constraint_violation

__all__ = ["OptimumOptions", "OptimumResult", "solve_optimum", "search_and_certify",
           "initial_guesses", "mesh_error_estimate", "second_order_check", "ACCEPTED_EXITS",
           "SearchPlan", "solve_optimum_family", "symmetry_axes", "peak_torque_figures",
           "PEAK_RTOL", "minimum_time_lower_bound", "observed_order_error",
           "constraint_violation", "failed_search"]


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
    return search_and_certify(case, options, warm_starts, terminal, BuiltOnce(options))
