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

The work is split by stage: :mod:`.min_time_collocation` (the scaled free-time problem,
:meth:`~.slew_problem.SlewProblem.minimum_time`, and the refined collocation),
:mod:`.min_time_switching` (the switching structure, the switch-time problem and the minimum
principle); the NLPs are :mod:`.transcriptions.free_time` and the re-integration check is
:func:`~.resimulation.reintegrate_segments` (the one integration of :mod:`.resimulation`).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..core.attitude import eigen_angle
from ..core.jsonsafe import json_safe
from .resimulation import reintegrate_segments
from .min_time_collocation import collocate, collocation_segments, eigen_axis_time
from .min_time_switching import (phase_segments, switching_structure, switch_time_stage,
                                 switching_function_violation)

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
    col, msg = collocate(case, sign, opt)
    if col is None:
        return {"sign": sign, "status": "failed", "message": msg}
    sc = col.sc
    out = {"sign": sign, "col": col, "T_collocation": col.T, "T_switch_times": math.nan,
           "local_optima": col.local_optima}
    problems = []
    history = col.history
    mesh_change = (abs(history[-1]["T"] - history[-2]["T"]) / history[-1]["T"]
                   if len(history) > 1 else math.nan)
    checks = {"collocation_mesh": history, "collocation_mesh_change": mesh_change,
              "collocation_local_optima": col.local_optima}
    stage = None
    if opt.switch_times:
        stage, stage_msg = switch_time_stage(col, opt)
        if stage is None:
            problems.append(stage_msg)
    if stage is not None:
        T_sw = stage.S * sc.t_c
        out["T_switch_times"] = T_sw
        starts = np.concatenate([[0.0], np.cumsum(stage.D)[:-1]]) * sc.t_c
        phases = [(float(a), float(dj * sc.t_c), (uj * sc.bound).tolist())
                  for a, dj, uj in zip(starts, stage.D, stage.u)]
        step_change = abs(stage.S_fine - stage.S) / stage.S
        resim = reintegrate_segments(case, phase_segments(stage, sc), q_target)
        violation, n_checked = switching_function_violation(col, stage, opt)
        rel = abs(col.T - T_sw) / T_sw
        checks.update({"phases": len(stage.D), "steps_per_phase": stage.steps,
                       "step_doubling_change": step_change,
                       "switching_function_violation": violation,
                       "switching_function_steps": n_checked, "resim": resim,
                       "ipopt": stage.ipopt})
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
            sw_problems.append(f"collocation ({col.T:.9g} s) and switch-time "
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
    resim = reintegrate_segments(case, collocation_segments(col), q_target)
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
        bounds, controls, _ = switching_structure(col, opt)
        out["phases"] = [(float(a * col.T), float((b - a) * col.T),
                          (c * sc.bound).tolist()) for a, b, c in
                         zip(bounds[:-1], bounds[1:], controls)]
    out["checks"] = checks
    out["interior"] = col.interior if col.interior is not None else switching_structure(col, opt)[2]
    if not col_problems:
        out.update({"status": "certified", "certification": "collocation-refined",
                    "T": col.T, "message": "refined collocation"
                    + (f" ({'; '.join(problems)})" if problems else "")})
    else:
        out.update({"status": "unconverged", "certification": "",
                    "T": out["T_switch_times"] if math.isfinite(out["T_switch_times"])
                    else col.T, "message": "; ".join(problems + col_problems)})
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
