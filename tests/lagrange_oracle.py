"""An independent re-implementation of the paper's Lagrange law, for spherical bodies.

It shares no code with ``solvers/``: attitudes are ``scipy.spatial.transform.Rotation``
objects, the 4-point cubic of each update is numpy's exact polynomial fit through the four
rotation vectors (not the paper's basis of Eqs 11-14 or 45-48), the desired body rate and
acceleration come from matrix exponentials (the block-triangular ``expm`` identity below, not
Eqs 3-4; the exponential is a plain Taylor series, checked against ``scipy.linalg.expm``), and
the body is propagated with a fourth-order Magnus integrator of its known rate.

Scope: a spherical body ``I 1`` without momentum bias (tests/lagrange_oracle_general.py is the
oracle for any inertia, momentum bias and model; on this scope the two agree to ~1e-14, see
tests/test_lagrange_oracle_general.py). Then Euler's equations reduce to ``I w' = M`` (the
gyroscopic term ``w x I w`` vanishes), the feedforward torque of Eq 59 is ``M = I w_hat'``
and the body rate during segment k is exactly ``w(t_k + s) = w(t_k) + w_hat(s) - w_hat(0)``,
so the only numerical steps are the Magnus propagation of the attitude and the
Gauss-Legendre quadrature of ``|M|^2``, both converged far below the tolerances the tests use.

Conventions as in the project: quaternions ``[x, y, z, w]``, inertial to body, kinematics
``q' = 1/2 q (x) [w, 0]`` with ``w`` the body rate, i.e. ``R(t + h) = R(t) * exp(w h)`` for a
constant rate; rotation vectors of measurement j in the frame of measurement k are
``log(R_k^-1 R_j)``.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import Polynomial
from scipy.spatial.transform import Rotation

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(6)  # cost quadrature per segment (|M|^2 is smooth within it)
_MAGNUS_C = 0.5 - np.sqrt(3.0) / 6.0  # 2-point Gauss nodes at c and 1 - c of each step


def _hat(v):
    """Cross-product matrices of vectors ``v`` of shape (..., 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


def _vee(m):
    return 0.5 * np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                           m[..., 1, 0] - m[..., 0, 1]], axis=-1)


def expm(M):
    """Matrix exponential of a stack of matrices, shape (..., n, n): Taylor series to 18
    terms after scaling by 2^-s to an infinity norm <= 1/4, then s squarings (truncation error
    below 1e-25 relative). Vectorised over the stack; ``scipy.linalg.expm`` gives the same to
    rounding (tests/test_batch.py checks it) but loops over a stack one matrix at a time."""
    M = np.asarray(M, dtype=float)
    norm = float(np.max(np.sum(np.abs(M), axis=-1))) if M.size else 0.0
    squarings = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0.25 else 0
    X = M / 2.0**squarings
    term = np.broadcast_to(np.eye(M.shape[-1]), M.shape).copy()
    result = term.copy()
    for k in range(1, 19):
        term = term @ X / k
        result += term
    for _ in range(squarings):
        result = result @ result
    return result


def desired_rate_and_acceleration(phi, phi_d, phi_dd):
    """Body rate and acceleration of ``R(s) = exp([phi(s) x])`` from matrix exponentials.

    For ``X(s) = A + A' s + A'' s^2 / 2`` the exponential of the block upper-triangular matrix
    ``[[A, A', A''/2], [0, A, A'], [0, 0, A]]`` has ``E``, ``E'`` and ``E''/2`` in its first
    block row (E = exp(X) and its s-derivatives at s = 0). The body rate is
    ``[w x] = E^T E'`` and its derivative ``[w' x] = E'^T E' + E^T E''``. Arrays of shape
    (..., 3) give results of that shape.
    """
    A, dA, ddA = _hat(phi), _hat(phi_d), _hat(phi_dd)
    z = np.zeros_like(A)
    big = expm(np.block([[A, dA, 0.5 * ddA], [z, A, dA], [z, z, A]]))
    E, dE, ddE = big[..., :3, :3], big[..., :3, 3:6], 2.0 * big[..., :3, 6:9]
    Et, dEt = np.swapaxes(E, -1, -2), np.swapaxes(dE, -1, -2)
    return _vee(Et @ dE), _vee(dEt @ dE + Et @ ddE)


def lagrange_cost(case, magnus_steps=4, torque_fractions=()):
    """J_M = int_0^T |M|^2 dt of the Lagrange law on a spherical, unbiased ``case``.

    Parameters
    ----------
    case : solvers.core.case.Case
        Only its numbers are read: inertia (must be ``I 1``), momentum bias (must be zero),
        duration, sample period, q0, w0, qT and qT_next.
    magnus_steps : int
        Fourth-order Magnus steps per sample period for the attitude.
    torque_fractions : sequence of float
        Points ``s / dt`` in [0, 1] of every segment at which to report the commanded torque.

    Returns
    -------
    cost : float
        J_M (N^2 m^2 s).
    attitude : scipy.spatial.transform.Rotation
        The attitude at T.
    torque : ndarray, shape (N, len(torque_fractions), 3)
        The commanded torque (N m, body axes) at ``k dt + f dt`` for each segment k.
    """
    inertia = np.asarray(case.inertia, dtype=float)
    moment = inertia[0, 0]
    if not np.allclose(inertia, moment * np.eye(3), rtol=0, atol=0):
        raise ValueError("the oracle is for spherical bodies")
    if np.any(np.asarray(case.momentum_bias) != 0.0):
        raise ValueError("the oracle is for bodies without momentum bias")
    T, dt = float(case.duration), float(case.sample_period)
    n = int(round(T / dt))
    target, target_next = Rotation.from_quat(case.qT), Rotation.from_quat(case.qT_next)
    attitude = Rotation.from_quat(case.q0)
    rate = np.asarray(case.w0, dtype=float)
    # torque-free coast of a spherical unbiased body: constant body rate, so dt before t = 0
    previous = attitude * Rotation.from_rotvec(-rate * dt)
    reference = None
    cost = 0.0
    fractions = np.asarray(torque_fractions, dtype=float)
    torque = np.zeros((n, fractions.size, 3))
    for k in range(n):
        remaining = T - k * dt
        to_local = attitude.inv()
        phi_prev = (to_local * previous).as_rotvec()
        phi_N = _nearest_branch((to_local * target).as_rotvec(), reference)
        phi_plus = _nearest_branch((to_local * target_next).as_rotvec(), phi_N)
        reference = phi_N
        nodes = np.array([-dt, 0.0, remaining, remaining + dt])
        values = np.stack([phi_prev, np.zeros(3), phi_N, phi_plus])
        cubic = [Polynomial.fit(nodes, values[:, i], 3) for i in range(3)]
        d1 = [p.deriv(1) for p in cubic]
        d2 = [p.deriv(2) for p in cubic]
        h = dt / magnus_steps
        steps = np.arange(magnus_steps)
        # every time the segment needs, in one batched expm: 0, the Magnus nodes of each step,
        # the quadrature nodes of the cost and dt
        s_all = np.concatenate([[0.0], (steps + _MAGNUS_C) * h, (steps + 1.0 - _MAGNUS_C) * h,
                                0.5 * dt * (_GAUSS_X + 1.0), fractions * dt, [dt]])
        w_hat, w_hat_dot = desired_rate_and_acceleration(
            np.stack([p(s_all) for p in cubic], axis=-1),
            np.stack([p(s_all) for p in d1], axis=-1),
            np.stack([p(s_all) for p in d2], axis=-1))
        body_rate = rate + w_hat - w_hat[0]
        m = magnus_steps
        w1, w2 = body_rate[1:1 + m], body_rate[1 + m:1 + 2 * m]
        accel = w_hat_dot[1 + 2 * m:1 + 2 * m + _GAUSS_X.size]
        torque[k] = moment * w_hat_dot[1 + 2 * m + _GAUSS_X.size:-1]
        cost += moment**2 * 0.5 * dt * float(np.sum(_GAUSS_W * np.sum(accel**2, axis=1)))

        new_attitude = attitude
        for j in range(magnus_steps):
            # 4th-order Magnus for R' = R [w x] (rate multiplying from the right):
            # Omega = h/2 (A1 + A2) + sqrt(3) h^2/12 [A1, A2], and [a x][b x] - [b x][a x]
            # = [(a x b) x]
            omega = 0.5 * h * (w1[j] + w2[j]) + np.sqrt(3.0) / 12.0 * h**2 * np.cross(w1[j], w2[j])
            new_attitude = new_attitude * Rotation.from_rotvec(omega)
        previous, attitude = attitude, new_attitude
        rate = body_rate[-1]
    return cost, attitude, torque


def _nearest_branch(phi, reference):
    """The branch ``phi + 2 pi n u`` nearest ``reference`` (principal without one)."""
    if reference is None:
        return phi
    angle = np.linalg.norm(phi)
    if angle < 1e-12:
        return phi
    axis = phi / angle
    candidates = [phi + 2.0 * np.pi * m * axis for m in range(-2, 3)]
    return min(candidates, key=lambda c: np.linalg.norm(c - reference))
