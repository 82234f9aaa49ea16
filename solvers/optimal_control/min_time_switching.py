"""Stage 2 of the minimum time (:mod:`solvers.optimal_control.min_time`): the switching
structure read off the collocation, the switch-time problem
(:func:`~.transcriptions.free_time.get_phase`) and the minimum-principle check of its
solution.

Quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates and torques in body
axes; SI units (s, N m).
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np

from .min_time_collocation import collocation_mesh_times
from .problem import SlewParameters, terminal_conditions
from .transcriptions.base import ACCEPTED_EXITS
from .transcriptions.free_time import get_phase, rk4_step

__all__ = ["SwitchTimes", "switching_structure", "switch_time_stage", "phase_segments",
           "switching_function_violation"]


# ---------------------------------------------------------------------------------------------
# Switching structure
# ---------------------------------------------------------------------------------------------
def switching_structure(col, opt):
    """Phases of (nearly) constant control read off a collocation solution.

    Parameters
    ----------
    col : Collocation
    opt : MinTimeOptions
        ``jump_tol``: the control change between neighbouring points that counts as a switch.

    Returns
    -------
    bounds : ndarray
        Phase boundaries (scaled times in [0, 1], first 0, last 1).
    controls : ndarray, shape (3, n_phases)
        The mean normalised control of each phase.
    interior : bool
        True when the control is *not* piecewise constant on the bound: away from the jumps
        some control is strictly inside the bound (a singular or interior arc) or varies within
        its phase (a norm-bounded torque whose direction turns).
    """
    h, d, u = col.h, col.d, col.u
    _, t = collocation_mesh_times(h, d)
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
            level = (np.abs(u[:, away]) if col.sc.kind == "box"
                     else np.linalg.norm(u[:, away], axis=0, keepdims=True))
            interior |= bool(np.any(level < 1.0 - 1e-3))
            steady = u[:, away]
            interior |= bool(np.max(np.abs(steady - steady.mean(axis=1, keepdims=True))) > 1e-3)
    return bounds, np.asarray(controls), interior


# ---------------------------------------------------------------------------------------------
# Stage 2: switch times (phase durations) and phase torques as variables
# ---------------------------------------------------------------------------------------------
def _solve_phases(P, durations, controls, sc, n_steps, opt):
    """Solve the switch-time NLP; ``((D, u), status, lam_g)`` with ``u`` on the bound."""
    kind = sc.kind
    n = len(durations)
    unknowns = n * (4 if kind == "norm" else 1)
    if unknowns < 6:
        return None, (f"{n} phases give {unknowns} unknowns for 6 terminal conditions: this "
                      "structure cannot reach the target"), None
    tr = get_phase(n, n_steps, kind, opt.ipopt_tol, opt.max_iter)
    controls = np.asarray(controls, float)
    p = np.concatenate([P, sc.u_scale])
    if kind == "norm":
        z0 = tr.pack(np.empty((7, 0)), controls.T, durations)
    else:
        z0 = tr.pack(np.empty((7, 0)), np.empty((3, 0)), durations)
        p = np.concatenate([p, controls.ravel()])
    r = tr.solve(z0, p, multipliers=True)
    if r["x"] is None:
        return None, r["status"], None
    D, _, v = tr.split(r["x"])
    ok = r["status"] in ACCEPTED_EXITS
    status = f"IPOPT {r['status']}"
    u = _snap(np.ascontiguousarray(v.T), kind) if kind == "norm" else controls
    return (D, u) if ok else None, status, r["lam_g"]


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


@dataclasses.dataclass
class SwitchTimes:
    """The solution of the switch-time problem (:func:`switch_time_stage`).

    Attributes
    ----------
    D : ndarray, shape (n,)
        Phase durations (scaled time, in units of ``t_c``).
    u : ndarray, shape (n, 3)
        Phase controls, normalised and on the bound (body axes).
    S : float
        Time-scale multiplier ``sum(D)``, ``T = S t_c``.
    S_fine : float
        The same with twice the Runge-Kutta steps (step doubling; nan if that solve failed).
    lam : ndarray, shape (7,)
        Multipliers of the terminal conditions and the sign row.
    steps : int
        Runge-Kutta steps per phase.
    ipopt, ipopt_fine : str
        The IPOPT exits of the solve and of the step-doubled solve.
    """

    D: np.ndarray
    u: np.ndarray
    S: float
    S_fine: float
    lam: np.ndarray
    steps: int
    ipopt: str
    ipopt_fine: str


def switch_time_stage(col, opt):
    """Solve the phase problem from a collocation's structure.

    Parameters
    ----------
    col : Collocation
    opt : MinTimeOptions

    Returns
    -------
    stage : SwitchTimes or None
        The phase durations and torques; None when the structure does not apply or the phase
        problem did not converge.
    message : str
        Why not, or what the stage did.
    """
    sc, P, S = col.sc, col.P, col.S
    bounds, controls, interior = switching_structure(col, opt)
    col.interior = interior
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
    return SwitchTimes(D, u, float(np.sum(D)), S_fine, lam, steps, status, status_fine), "ok"


def switching_function_violation(col, stage, opt):
    """Largest violation of the minimum principle along the phase solution (0 is optimal).

    ``sigma_k = d(lam^T g)/dU_k`` is the gradient of the terminal-constraint Lagrangian of the
    phase problem with respect to the torque held over RK step ``k``. Where the torque is at
    its bound, no admissible perturbation may decrease the Lagrangian: box, ``u_i sigma_i <= 0``
    per axis; norm, ``u`` anti-parallel to ``sigma``. Returns the largest relative violation
    (box: ``max(u_i sigma_i, 0) / max|sigma|``; norm: ``1 + u.sigma/|sigma|``) over the steps
    at least one step away from a switch, and the number of steps checked.

    Parameters
    ----------
    col : Collocation
    stage : SwitchTimes
    opt : MinTimeOptions

    Returns
    -------
    violation : float
        The largest relative violation (0 is optimal).
    checked : int
        Steps checked.
    """
    P, sc = col.P, col.sc
    D, u, lam = stage.D, stage.u, stage.lam
    n = stage.steps
    n_total = n * len(D)
    chain = rk4_step().mapaccum("rk4_chain", n_total, [0], [0])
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


def phase_segments(stage, sc):
    """The phase solution's torque as segments for :func:`~.resimulation.reintegrate_segments`.

    Parameters
    ----------
    stage : SwitchTimes
    sc : object
        The minimum-time scaling of the case (its ``t_c`` in s and ``bound`` in N m).

    Returns
    -------
    list of (float, callable)
        Per phase its duration (s) and its constant torque ``M`` (N m, body axes).
    """
    return [(dj * sc.t_c, (lambda t, M=uj * sc.bound: M)) for dj, uj in zip(stage.D, stage.u)]
