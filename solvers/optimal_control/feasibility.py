"""Bounded feasibility: can the torque within an actuator limit reach the target in time?

:func:`minimum_time_lower_bound` is a transcription-free lower bound on the minimum slew time
under the limit; :func:`infeasible_or_failed` turns a bounded search where no start converged
into ``"infeasible"`` (the duration is below the minimum time of
:func:`solvers.optimal_control.min_time.solve_min_time`, or below the lower bound) or into a
failure with the reason. Body axes; quaternions ``[x, y, z, w]`` scalar last, inertial to body.
"""

from __future__ import annotations

import numpy as np

from ..core.attitude import eigen_angle
from .result import OptimumResult

__all__ = ["minimum_time_lower_bound", "infeasible_or_failed", "INFEASIBLE_EXITS"]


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
INFEASIBLE_EXITS = ("Infeasible_Problem_Detected", "Restoration_Failed",
                     "Error_In_Step_Computation")


def infeasible_or_failed(case, qT, wT, failed: OptimumResult) -> OptimumResult:
    """A bounded search where no start converged: ``"infeasible"`` when the duration is below
    the minimum time under the bound, else the failure with the reason.

    The minimum time comes from :func:`solvers.optimal_control.min_time.solve_min_time` (for
    the target the search was given); when it cannot be computed, the transcription-free lower
    bound :func:`minimum_time_lower_bound` decides when it proves infeasibility.

    Parameters
    ----------
    case : Case
        The slew and its actuator limit.
    qT, wT : ndarray
        The target of the search: quaternion ``[x, y, z, w]`` (inertial to body), rate (rad/s).
    failed : OptimumResult
        The failed result (changed in place).

    Returns
    -------
    OptimumResult
        ``failed`` with ``status``, ``message`` and ``certification`` (``lower_bound_T``,
        ``min_time``) set.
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
        every = all(r.get("status") in INFEASIBLE_EXITS for r in failed.starts)
        failed.message = (f"{failed.message}; "
                          + ("every start ended in an IPOPT infeasibility exit, but " if every
                             else "")
                          + f"the minimum time under the bound {limit} could not be computed "
                          f"and the duration {T:g} s is above its lower bound {lower:.6g} s: "
                          f"feasibility is undecided")
    return failed
