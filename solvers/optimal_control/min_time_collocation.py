"""Stage 1 of the minimum time (:mod:`solvers.optimal_control.min_time`): the scaled
free-time problem, its reference time and eigen-axis guess, and the refined free-time LGR
collocation (:func:`~.transcriptions.free_time.get_free_time_lgr`) on a non-uniform mesh.

Quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates and torques in body
axes; SI units (s, rad/s, N m).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..core.attitude import quat_conjugate, quat_multiply
from .problem import Scale
from .slew_problem import SlewProblem
from .transcriptions.base import ACCEPTED_EXITS
from .transcriptions.free_time import get_free_time_lgr, unpack_free_time
from .transcriptions.lgr import radau_data

__all__ = ["eigen_axis_time", "Collocation", "collocate", "collocation_segments",
           "collocation_mesh_times"]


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
    """Scaling and the problem's parameter vector (:class:`problem.SlewParameters`) of the
    free-time problem towards ``q_target`` (:meth:`~.slew_problem.SlewProblem.minimum_time`)."""
    problem = SlewProblem.minimum_time(case, t_c, q_target)
    scale, scaled, limit = problem.scale, problem.bound, case.actuator
    if limit.kind == "box":
        bound, u_scale = np.asarray(limit.box_bound, float), np.asarray(scaled.box, float)
    else:
        bound, u_scale = np.full(3, limit.norm_bound), np.full(3, scaled.norm)
    return _Scaling(scale, limit.kind, bound, u_scale), problem.parameters(1)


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
def collocation_mesh_times(h, d):
    """Scaled node and control times of a Radau mesh.

    Parameters
    ----------
    h : ndarray, shape (N,)
        Interval lengths, summing to 1.
    d : int
        Radau points per interval.

    Returns
    -------
    nodes : ndarray, shape (N d + 1,)
        State-node times in [0, 1].
    controls : ndarray, shape (N d,)
        Control-point times in (0, 1].
    """
    tau, _, _ = radau_data(d)
    starts = np.concatenate([[0.0], np.cumsum(h)[:-1]])
    ctrl = (starts[:, None] + h[:, None] * tau[None, :]).ravel()
    return np.concatenate([[0.0], ctrl]), ctrl


def _eigen_axis_guess(case, sc, sign, h, d):
    """States and controls of a bang-bang eigen-axis slew, duration t_c (S = 1)."""
    axis, angle = _signed_axis_angle(case.q0, sign * np.asarray(case.qT))
    nodes, ctrl = collocation_mesh_times(h, d)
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
    nodes_old, ctrl_old = collocation_mesh_times(h_old, d)
    nodes_new, ctrl_new = collocation_mesh_times(h_new, d)
    Xn = np.column_stack([np.interp(nodes_new, nodes_old, X[i]) for i in range(7)])
    un = np.column_stack([_nearest(ctrl_new, ctrl_old, u[i]) for i in range(3)])
    return np.concatenate([[S], Xn.ravel(), un.ravel()])


def _nearest(x_new, x_old, values):
    idx = np.clip(np.searchsorted(x_old, x_new), 0, len(x_old) - 1)
    left = np.clip(idx - 1, 0, len(x_old) - 1)
    choose_left = np.abs(x_new - x_old[left]) < np.abs(x_new - x_old[idx])
    return values[np.where(choose_left, left, idx)]


def _solve_collocation(h, d, P, z0, sc, opt):
    tr = get_free_time_lgr(len(h), d, sc.kind, opt.ipopt_tol, opt.max_iter)
    r = tr.solve(z0, np.concatenate([P, sc.u_scale, h]))  # an evaluation error is a result
    status = r["status"]
    return (r["x"] if status in ACCEPTED_EXITS else None), status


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


@dataclasses.dataclass
class Collocation:
    """A refined free-time collocation towards one target sign (:func:`collocate`).

    Attributes
    ----------
    sign : int
        Target sign (towards ``sign * qT``).
    sc : _Scaling
        The scaling: ``t_c`` (s), bound kind, bound (N m) and ``u_scale``.
    P : ndarray
        The slew parameters of the NLP (scaled, :class:`~.problem.SlewParameters` layout).
    h : ndarray, shape (N,)
        Interval lengths of the final mesh (scaled time, summing to 1).
    d : int
        Radau points per interval.
    S : float
        Time-scale multiplier, ``T = S t_c``.
    X : ndarray, shape (7, N d + 1)
        Scaled states (quaternion ``[x, y, z, w]`` inertial to body, ``W = t_c omega``).
    u : ndarray, shape (3, N d)
        Normalised controls (``|u_i| <= 1`` or ``|u| <= 1``, body axes).
    T : float
        The collocation's minimum time (s).
    history : list of dict
        Per refinement: ``intervals``, ``T`` (s), ``ipopt`` (exit).
    local_optima : list of float
        The distinct times (s) the starts converged to.
    interior : bool or None
        Set by the switch-time stage: whether the torque leaves the bound (a singular or
        interior arc); None before it ran.
    """

    sign: int
    sc: _Scaling
    P: np.ndarray
    h: np.ndarray
    d: int
    S: float
    X: np.ndarray
    u: np.ndarray
    T: float
    history: list
    local_optima: list
    interior: bool | None = None


def collocate(case, sign, opt):
    """Refined collocation towards ``sign * qT``.

    Parameters
    ----------
    case : Case
        The slew (its actuator bound is the control bound).
    sign : {1, -1}
        Which of the target quaternion's two signs to steer to.
    opt : MinTimeOptions
        Mesh, degree, refinement rounds and tolerances of the minimum-time search.

    Returns
    -------
    col : Collocation or None
        The refined collocation solution; None when no start converged.
    message : str
        ``"ok"``, or why there is no collocation.
    """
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
        S, X, u = unpack_free_time(z, len(h), d)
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
    return Collocation(sign, sc, P, h, d, S, X, u, S * t_c, history,
                       sorted({round(v * t_c, 9) for v in starts.values()
                               if math.isfinite(v)})), "ok"


def collocation_segments(col):
    """The collocation torque: per interval the polynomial through its collocation points.

    Parameters
    ----------
    col : Collocation

    Returns
    -------
    list of (float, callable)
        Per mesh interval its length (s) and the torque ``M(t)`` (N m, body axes) as a function
        of the time since the interval's start, for :func:`~.resimulation.reintegrate_segments`.
    """
    sc, h, d, u = col.sc, col.h, col.d, col.u
    tau, _, _ = radau_data(d)
    T = col.T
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
