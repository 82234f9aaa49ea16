"""Certification of an optimum: ONE module for the minimum-torque and minimum-time routes.

The checks a solved optimum must pass before it is reported as certified (the module
docstring of :mod:`solvers.optimal_control.optimum` gives the reasons):

* the mesh-error estimates (:func:`mesh_error_estimate` for a smooth optimum,
  :func:`observed_order_error` at the measured order when a control bound is active);
* the re-integration of the optimal torque with scipy through :mod:`solvers.core.dynamics`,
  independent of the CasADi model (:func:`~.resimulation.resimulate`,
  :func:`certify_resimulation`; the piecewise torques of the minimum-time route,
  :func:`~.resimulation.reintegrate_segments`; both are :mod:`.resimulation`'s one
  integration, :func:`~.resimulation.integrate_segments`);
* the second transcription (:func:`hermite_simpson_check`);
* all of it together on the best optimum of a search (:func:`certify_optimum`), after the
  second-order check of :mod:`solvers.optimal_control.second_order`.

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates and
torques in body axes; SI units (s, rad/s, N m), deg and deg/s in the reported errors.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..core.gap import cost_floor, relative_change
from .problem import Scale
from .resimulation import resimulate
from .result import PEAK_RTOL, peak_torque_figures
from .second_order import active_bound_rows
from .transcriptions.base import Transcription, accepted, rejection
from .transcriptions.lgr import DENSE_SAMPLES_PER_NODE

__all__ = ["mesh_error_estimate", "observed_order_error", "fine_utilisation",
           "certify_resimulation", "hermite_simpson_check",
           "certify_optimum", "Certification"]

#: A change between meshes below this is taken as inside the asymptotic convergence regime,
#: where the Richardson estimate of the finer mesh's error is trusted (:func:`mesh_error_estimate`).
ASYMPTOTIC_CHANGE = 1e-6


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
    if change >= ASYMPTOTIC_CHANGE:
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


def fine_utilisation(tr, x, limit, ic, T) -> float:
    """Bound utilisation (share of the actuator ``limit``) of the torque polynomials of ``x``
    between the samples of the dense trajectory: on a grid 4 times finer (``40 d`` points per
    interval).

    Parameters
    ----------
    tr : LGRTranscription
        The mesh of ``x``.
    x : ndarray
        Decision vector (scaled variables).
    limit : solvers.core.actuator.ActuatorLimit
        The bound.
    ic : float
        ``I_c = trace(I) / 3`` (kg m^2).
    T : float
        Duration (s).

    Returns
    -------
    float
        As ``bound_utilisation`` of :func:`~.result.peak_torque_figures`.
    """
    n = 4 * DENSE_SAMPLES_PER_NODE * tr.N * tr.degree
    _, U = tr.evaluate(x, np.linspace(0.0, 1.0, n + 1))
    return peak_torque_figures(U.T * ic / T**2, limit)["bound_utilisation"]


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
        resim = resimulate(case, tr, x, qT, wT)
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


def hermite_simpson_check(case, tr, x, p, options, backend, bound=None, extrapolate=True):
    """Hermite-Simpson J on two meshes (N/2, N) warm-started from the LGR solution, and the
    Richardson extrapolation ``(16 J_N - J_{N/2}) / 15`` (the HS cost error is ``O(h^4)``).

    Parameters
    ----------
    case : Case
        The slew.
    tr : LGRTranscription
        The mesh of ``x``.
    x : ndarray
        The LGR optimum (scaled variables).
    p : ndarray
        The scaled parameters towards its target sign.
    options : OptimumOptions
        ``hs_intervals`` is the finer mesh.
    backend : BuiltOnce
        Solves the Hermite-Simpson NLPs.
    bound : ControlBound or None, optional
        The scaled control bound.
    extrapolate : bool, optional
        Extrapolate (a smooth optimum); else the finer J (an active bound).

    Returns
    -------
    J : float or None
        The Hermite-Simpson J (N^2 m^2 s); None when a solve was rejected.
    info : list of dict
        Per mesh: ``N``, ``status``, ``iterations``, ``seconds``, ``J`` or ``rejected``.
    """
    T = case.duration
    ic = Scale.of(case.inertia, T).inertia
    Js, info = [], []
    for Nh in (options.hs_intervals // 2, options.hs_intervals):
        S, U = tr.evaluate(x, np.linspace(0.0, 1.0, 2 * Nh + 1))
        x0 = Transcription.pack(S, U)  # on the Hermite-Simpson columns
        r = backend.solve_hs(Nh, p, x0, bound)
        info.append({"N": Nh, "status": r["status"], "iterations": r["iterations"],
                     "seconds": r["seconds"]})
        if not accepted(r):
            info[-1]["rejected"] = rejection(r)
            return None, info
        Js.append(r["f"] * ic**2 / T**3)
        info[-1]["J"] = Js[-1]
    # the h^4 extrapolation assumes a smooth optimum; with an active bound the finer J is used
    return ((16 * Js[1] - Js[0]) / 15.0 if extrapolate else Js[1]), info


@dataclasses.dataclass
class Certification:
    """Outcome of :func:`certify_optimum`: the certified figures of one search optimum.

    Attributes
    ----------
    status : str
        ``"certified"`` (every check passed) or ``"unconverged"``.
    message : str
        ``"all certification checks passed"`` or every failed or skipped check.
    J : float
        J* (N^2 m^2 s) on the finest accepted mesh.
    rel_error : float or None
        Estimated relative mesh error of ``J``.
    iterations : int
        IPOPT iterations of the mesh refinement.
    resim : dict
        :func:`certify_resimulation`.
    second_transcription_J : float or None
        The Hermite-Simpson J (N^2 m^2 s).
    trajectory : dict
        The dense trajectory of the final mesh (as :attr:`OptimumResult.trajectory`).
    certification : dict
        As :attr:`OptimumResult.certification`.
    peak : dict
        :func:`~.result.peak_torque_figures` of the trajectory.
    final_solution : dict
        ``N``, ``degree``, ``x`` and ``scale`` of the final mesh
        (:attr:`OptimumResult.final_solution`).
    """

    status: str
    message: str
    J: float
    rel_error: float | None
    iterations: int
    resim: dict
    second_transcription_J: float | None
    trajectory: dict
    certification: dict
    peak: dict
    final_solution: dict


def certify_optimum(problem, options, backend, tr, best_rec, best_x) -> Certification:
    """Certify the best optimum of a search (checks 0 to 3 of :mod:`solvers.optimal_control.optimum`).

    The verdict of the second-order check already run on it, mesh refinement from it, the
    re-integration of its torque, the Hermite-Simpson cross-check and, with a control bound,
    the bound between the samples of the dense trajectory.

    Parameters
    ----------
    problem : SlewProblem
        The slew (:class:`~.slew_problem.SlewProblem`: case, target, scale, control bound).
    options : OptimumOptions
        The tolerances.
    backend : BuiltOnce
        Builds and solves the NLPs (:class:`~.backend.BuiltOnce`).
    tr : LGRTranscription
        The search mesh.
    best_rec : dict
        The start record of the optimum (``guess``, ``sign``, ``J``, ``status``, and
        ``second_order`` when the check ran).
    best_x : ndarray
        Its decision vector on ``tr`` (scaled variables).

    Returns
    -------
    Certification
    """
    case, bound, qT, wT = problem.case, problem.bound, problem.qT, problem.wT
    T, ic, Jfac, J_floor = problem.duration, problem.scale.inertia, problem.scale.cost, \
        problem.cost_floor
    bound_kind = problem.bound_kind
    p = problem.parameters(best_rec["sign"])
    iterations = 0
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
    bound_active = bound is not None and active_bound_rows(tr.N, options.degree, best_x,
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
            iterations += max(r["iterations"], 0)  # of the refinement only
            cert["meshes"].append({"N": tr2.N, "J": r["f"] * Jfac, "status": r["status"],
                                   "iterations": r["iterations"]})
            if not accepted(r):
                problems.append(f"refinement to N={tr2.N}: {rejection(r)}")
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
                         fine_utilisation(tr, best_x, case.actuator, ic, T) - 1.0)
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
        J2, info = hermite_simpson_check(case, tr, best_x, p, options, backend, bound,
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
        fine = fine_utilisation(tr, best_x, case.actuator, ic, T)
        cert["bound_utilisation"] = peak["bound_utilisation"]
        cert["bound_utilisation_fine"] = fine
        worst = max(peak["bound_utilisation"], fine)
        if worst > 1.0 + PEAK_RTOL:
            problems.append(f"the optimal torque exceeds the bound by {worst - 1.0:.2e} "
                            f"(relative) between collocation points")

    return Certification(
        "certified" if not problems else "unconverged",
        "all certification checks passed" if not problems else "; ".join(problems),
        float(J_best), rel_error, iterations, resim, J2, traj, cert, peak,
        {"N": tr.N, "degree": tr.degree, "x": best_x, "scale": problem.scale})
