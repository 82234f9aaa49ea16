"""Starts of the global search: initial-guess trajectories and their decision vectors.

A guess is a trajectory ``{t, q, w, M}`` in SI units (s; quaternion ``[x, y, z, w]`` scalar
last, inertial to body; body rate rad/s and torque N m in body axes), like the closed-loop
histories of the laws that warm-start the search; :func:`trajectory_to_lgr` puts one on an LGR
mesh in the scaled variables of :mod:`solvers.optimal_control.problem`.
"""

from __future__ import annotations

import numpy as np

from ..core.attitude import quat_conjugate, quat_from_rotvec, quat_multiply, rotvec_from_quat
from ..core.case import Case
from ..core.dynamics import torque_for
from .problem import Scale

__all__ = ["initial_guesses", "trajectory_to_lgr", "continuous_sign"]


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


def continuous_sign(q):
    """The quaternions with signs flipped so that neighbours have a non-negative dot product:
    the same attitudes, a continuous path in quaternion space.

    Parameters
    ----------
    q : array_like, shape (n, 4)
        Quaternions ``[x, y, z, w]``.

    Returns
    -------
    ndarray, shape (n, 4)
        A copy; the first is unchanged.
    """
    q = np.array(q, dtype=float)
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return q


def trajectory_to_lgr(tr, traj, case):
    """Initial decision vector on the LGR mesh ``tr`` from a trajectory (SI units).

    Parameters
    ----------
    tr : LGRTranscription
        The mesh.
    traj : dict
        ``t`` (n,) s, ``q`` (n, 4) ``[x, y, z, w]`` inertial to body, ``w`` (n, 3) rad/s body
        axes, ``M`` (n, 3) N m body axes: a guess of :func:`initial_guesses` or a law's
        closed-loop history. Interpolated linearly onto the nodes (the quaternion made
        sign-continuous first, then normalised).
    case : Case
        The slew (its inertia and duration give the scales).

    Returns
    -------
    x0 : ndarray
        The decision vector (scaled variables).
    q_end : ndarray, shape (4,)
        The sign-continuous quaternion at the trajectory's last time.
    """
    T = case.duration
    ic = Scale.of(case.inertia, T).inertia
    t = np.asarray(traj["t"], float)
    q = continuous_sign(traj["q"])
    w = np.asarray(traj["w"], float)
    M = np.asarray(traj["M"], float)
    ts = tr.node_times() * T
    tu = tr.control_times() * T
    Sq = np.array([np.interp(ts, t, q[:, i]) for i in range(4)])
    Sq /= np.linalg.norm(Sq, axis=0)
    Sw = np.array([np.interp(ts, t, w[:, i]) for i in range(3)]) * T
    U = np.array([np.interp(tu, t, M[:, i]) for i in range(3)]) * T**2 / ic
    return tr.pack(np.vstack([Sq, Sw]), U), q[-1]
