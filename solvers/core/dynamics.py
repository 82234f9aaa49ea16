"""Rigid-body dynamics with a momentum bias (Eq 53) and quaternion kinematics.

Frames and units: quaternions ``[x, y, z, w]`` inertial to body, body rate ``omega`` in body
axes (rad/s), torque ``M`` in body axes (N m), inertia ``I`` in body axes (kg m^2), momentum bias
``h`` in body axes (N m s, constant in the body). Euler's equations:

    I omega_dot + omega x (I omega + h) = M,        q_dot = 1/2 q (x) [omega, 0].
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from .attitude import cross, quat_normalize, relative_rotvec

__all__ = [
    "TargetMotion",
    "angular_acceleration",
    "quat_derivative",
    "quat_derivative_batched",
    "rigid_body_rhs_1d",
    "torque_for",
    "propagate_torque_free",
    "implied_target_rate",
]

# Tolerances of the reference integrations used to define boundary data (q(-dt), qT_next, wT).
# They are far below anything a law or the optimum can resolve.
_COAST_RTOL = 1e-13
_COAST_ATOL = 1e-15


def _matvec(matrix, vector):
    # (..., 3, 3) @ (..., 3) with broadcasting: one inertia for all rows, or one per case
    return np.einsum("...ij,...j->...i", np.asarray(matrix, dtype=float), vector)


def angular_acceleration(inertia, inertia_inv, bias, omega, torque):
    """``omega_dot = I^-1 (M - omega x (I omega + h))`` (Eq 53 solved for omega_dot).

    Inertia (3, 3) or per case (..., 3, 3); rates, bias and torque (..., 3); broadcasting.

    Parameters
    ----------
    inertia, inertia_inv : array_like, shape (3, 3) or (..., 3, 3)
        Inertia ``I`` (kg m^2, body axes) and its inverse.
    bias : array_like, shape (3,) or (..., 3)
        Momentum bias ``h`` (N m s, body axes).
    omega : array_like, shape (..., 3)
        Body rate (rad/s, body axes).
    torque : array_like, shape (..., 3)
        Applied torque ``M`` (N m, body axes).

    Returns
    -------
    ndarray, shape (..., 3)
        ``omega_dot`` (rad/s^2, body axes).
    """
    omega = np.asarray(omega, dtype=float)
    momentum = _matvec(inertia, omega) + bias
    return _matvec(inertia_inv, torque - cross(omega, momentum))  # Eq 53


def torque_for(inertia, bias, omega, omega_dot):
    """Torque that produces ``omega_dot`` at rate ``omega`` (Eq 53 / Eq 59), broadcasting as
    :func:`angular_acceleration`.

    Parameters
    ----------
    inertia : array_like, shape (3, 3) or (..., 3, 3)
        Inertia ``I`` (kg m^2, body axes).
    bias : array_like, shape (3,) or (..., 3)
        Momentum bias ``h`` (N m s, body axes).
    omega : array_like, shape (..., 3)
        Body rate (rad/s, body axes).
    omega_dot : array_like, shape (..., 3)
        Wanted body angular acceleration (rad/s^2, body axes).

    Returns
    -------
    ndarray, shape (..., 3)
        ``M = I omega_dot + omega x (I omega + h)`` (N m, body axes).
    """
    omega = np.asarray(omega, dtype=float)
    # Eqs 53, 59
    return _matvec(inertia, omega_dot) + cross(omega, _matvec(inertia, omega) + bias)


def quat_derivative(q, omega):
    """``q_dot = 1/2 q (x) [omega, 0]`` (body rate, scalar-last quaternion).

    The Hamilton product with a pure quaternion written out without its products with zero:
    vector part ``q_w omega + q_v x omega``, scalar part ``-(q_v . omega)`` with the dot
    product summed left to right, as :func:`~solvers.core.attitude.quat_multiply` and
    :func:`rigid_body_rhs_1d` sum it, so the three agree bit for bit (up to the sign of a
    zero). The adaptive simulator integrates this definition (the torque-free coasts use its
    single-state twin :func:`rigid_body_rhs_1d`); the batched fixed-step simulator integrates
    :func:`quat_derivative_batched`, the same formula with the dot product summed by
    ``einsum`` (which can differ from this one in the last bit).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Attitude ``[x, y, z, w]``, inertial to body (not normalised here).
    omega : array_like, shape (..., 3)
        Body rate (rad/s, body axes).

    Returns
    -------
    ndarray, shape (..., 4)
        ``q_dot`` (1/s).
    """
    q = np.asarray(q, dtype=float)
    omega = np.asarray(omega, dtype=float)
    q_vec, q_scalar = q[..., :3], q[..., 3:]
    vector = q_scalar * omega + cross(q_vec, omega)
    scalar = -np.sum(q_vec * omega, axis=-1, keepdims=True)
    return 0.5 * np.concatenate([vector, scalar], axis=-1)


def quat_derivative_batched(q, omega):
    """``q_dot = 1/2 q (x) [omega, 0]`` on a batch of states: :func:`quat_derivative` with
    the scalar part's dot product ``q_v . omega`` summed by ``np.einsum``.

    The formula of :func:`quat_derivative` (vector part ``q_w omega + q_v x omega``, scalar
    part ``-(q_v . omega)``), but ``einsum`` sums the three products in its own order, not
    left to right, so the two can differ in the last bit. This is the summation order the
    batched simulator (:class:`solvers.simulators.rk4.RK4Integrator`) has used since it was
    written; it keeps that order so that its results (``J_M``, terminal errors,
    ``saturated_fraction``) stay bit for bit what they were. The adaptive simulator keeps
    :func:`quat_derivative` (and its twin :func:`rigid_body_rhs_1d`), so each simulator's
    numbers are unchanged.

    Parameters
    ----------
    q : ndarray, shape (..., 4)
        Attitudes ``[x, y, z, w]``, inertial to body (not normalised here).
    omega : ndarray, shape (..., 3)
        Body rates (rad/s, body axes).

    Returns
    -------
    ndarray, shape (..., 4)
        ``q_dot`` (1/s).
    """
    qv, qw = q[..., :3], q[..., 3:]
    vec = qw * omega + cross(qv, omega)
    return 0.5 * np.concatenate([vec, -np.einsum("...i,...i->...", qv, omega)[..., None]],
                                axis=-1)


def rigid_body_rhs_1d(q, omega, torque, inertia, inertia_inv, bias):
    """Right-hand side of the rigid body (Eq 53) and its kinematics for ONE state, in floats.

    The single-state fast path of :func:`quat_derivative` and :func:`angular_acceleration`:
    the same formulas in the same order of operations, written out in plain Python floats,
    because on one state of 7 numbers the array functions spend nearly all their time in
    numpy's per-call overhead (integrators call a right-hand side thousands of times per
    trajectory). The results are those of the array functions: the same products and sums
    in the same order (bit for bit with numpy 2; at most the sign of a zero can differ, and a
    numpy that sums in another order would change the last bit).

    Frames and units: quaternion ``[x, y, z, w]`` (scalar last) rotating the inertial frame
    into the body frame; body rate ``omega`` (rad/s), torque ``M`` (N m), inertia ``I``
    (kg m^2) and momentum bias ``h`` (N m s), all in body axes::

        q_dot = 1/2 q (x) [omega, 0],        omega_dot = I^-1 (M - omega x (I omega + h)).

    Parameters
    ----------
    q : sequence of 4 floats
        Attitude ``[x, y, z, w]``, inertial to body (not normalised here).
    omega : sequence of 3 floats
        Body rate (rad/s, body axes).
    torque : sequence of 3 floats
        Applied torque ``M`` (N m, body axes).
    inertia, inertia_inv : sequence of 3 sequences of 3 floats
        Inertia ``I`` (kg m^2, body axes) and its inverse, row by row.
    bias : sequence of 3 floats
        Momentum bias ``h`` (N m s, body axes).

    Returns
    -------
    tuple of 7 floats
        ``(q_dot_x, q_dot_y, q_dot_z, q_dot_w, omega_dot_x, omega_dot_y, omega_dot_z)`` in
        1/s and rad/s^2.

    Notes
    -----
    Any sequences work (numpy arrays too), but the speed comes from Python floats: convert
    once with ``ndarray.tolist()`` and pass lists or tuples (the state of an integrator step
    with ``y.tolist()``).
    """
    qx, qy, qz, qw = q
    wx, wy, wz = omega
    mx, my, mz = torque
    (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = inertia
    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = inertia_inv
    bx, by, bz = bias
    # angular_acceleration: momentum I omega + h, gyroscopic omega x momentum, then I^-1.
    # The matrix-vector products sum as (x0 + x2) + x1, the order numpy's einsum uses for a
    # row of three, so that both paths give the same bits, not merely the same to round-off.
    hx = (i00 * wx + i02 * wz) + i01 * wy + bx
    hy = (i10 * wx + i12 * wz) + i11 * wy + by
    hz = (i20 * wx + i22 * wz) + i21 * wy + bz
    ex = mx - (wy * hz - wz * hy)
    ey = my - (wz * hx - wx * hz)
    ez = mz - (wx * hy - wy * hx)
    # quat_multiply(q, [omega, 0]): vector part w omega + 0 q_v + q_v x omega (the zero
    # product only changes the sign of a zero), scalar part 0 w - q_v . omega
    return (0.5 * (qw * wx + (qy * wz - qz * wy)),
            0.5 * (qw * wy + (qz * wx - qx * wz)),
            0.5 * (qw * wz + (qx * wy - qy * wx)),
            0.5 * -(qx * wx + qy * wy + qz * wz),
            (j00 * ex + j02 * ez) + j01 * ey,
            (j10 * ex + j12 * ez) + j11 * ey,
            (j20 * ex + j22 * ez) + j21 * ey)


_NO_TORQUE = (0.0, 0.0, 0.0)


def _coast_rhs(inertia, inertia_inv, bias):
    # the single-state fast path (same numbers as the array functions, without their overhead)
    inertia, inertia_inv, bias = (np.asarray(a, dtype=float).tolist()
                                  for a in (inertia, inertia_inv, bias))

    def rhs(_t, y):
        qx, qy, qz, qw, wx, wy, wz = y.tolist()
        return rigid_body_rhs_1d((qx, qy, qz, qw), (wx, wy, wz), _NO_TORQUE, inertia,
                                 inertia_inv, bias)

    return rhs


def propagate_torque_free(q, omega, inertia, bias, duration):
    """Torque-free motion from ``(q, omega)`` over ``duration`` seconds (negative: backwards).

    Returns ``(q_end, omega_end)``. Integrated with DOP853 at rtol 1e-13.

    Parameters
    ----------
    q : array_like, shape (4,)
        Initial attitude ``[x, y, z, w]``, inertial to body (normalised first).
    omega : array_like, shape (3,)
        Initial body rate (rad/s, body axes).
    inertia : array_like, shape (3, 3)
        Inertia (kg m^2, body axes).
    bias : array_like, shape (3,)
        Momentum bias (N m s, body axes).
    duration : float
        Coast time (s); negative integrates backwards.

    Returns
    -------
    q_end : ndarray, shape (4,)
        Unit attitude after the coast.
    omega_end : ndarray, shape (3,)
        Body rate after the coast (rad/s).
    """
    inertia = np.asarray(inertia, dtype=float)
    y0 = np.concatenate([quat_normalize(q), np.asarray(omega, dtype=float)])
    if duration == 0:
        return y0[:4].copy(), y0[4:].copy()
    sol = solve_ivp(
        _coast_rhs(inertia, np.linalg.inv(inertia), np.asarray(bias, dtype=float)),
        (0.0, float(duration)),
        y0,
        method="DOP853",
        rtol=_COAST_RTOL,
        atol=_COAST_ATOL,
    )
    if not sol.success:  # pragma: no cover - a torque-free coast cannot be stiff
        raise RuntimeError(f"torque-free propagation failed: {sol.message}")
    y = sol.y[:, -1]
    return quat_normalize(y[:4]), y[4:]


class TargetMotion:
    """The target's own torque-free motion: where a moving target is at every time.

    A case's target is a state at T, ``(qT, wT)``; with ``wT != 0`` it is a motion, not an
    attitude. The motion used throughout slewbench is the torque-free one of the same body
    through ``(qT, wT)`` at T: it reaches ``qT_next`` at ``T + dt`` (the error after T is
    measured against it), and, run backwards, it says where the target "is" at any time
    before T. A feedback law that tracks this motion (attitude error to ``q_target(t)``, rate
    error to ``w_target(t)``) arrives at ``(qT, wT)`` when its errors vanish; one that
    regulates to the fixed attitude ``qT`` does not reach a moving target.

    Each case's motion is integrated once (DOP853, the tolerances of
    :func:`propagate_torque_free`) over ``[t_start, T + dt]`` with dense output, so a call
    costs an interpolation per case.

    Parameters
    ----------
    cases : CaseBatch
        The cases (``qT``, ``wT``, ``inertia``, ``momentum_bias``, ``duration``,
        ``sample_period``).
    t_start : float, optional
        First time needed (s, default 0).

    Examples
    --------
    In a law's constructor ``self.target = TargetMotion(self.cases)``; in its command
    ``q_ref, w_ref, w_dot_ref = self.target(t)``; at ``t = T`` this is ``(qT, wT, ...)``.
    """

    def __init__(self, cases, t_start=0.0):
        T, dt = float(cases.duration), float(cases.sample_period)
        self.t_start, self.t_end = float(t_start), T + dt
        self._inertia = np.asarray(cases.inertia, dtype=float)
        self._inertia_inv = np.asarray(cases.inertia_inv, dtype=float)
        self._bias = np.asarray(cases.momentum_bias, dtype=float)
        self._pieces = []
        for i in range(cases.n):
            rhs = _coast_rhs(self._inertia[i], self._inertia_inv[i], self._bias[i])
            y0 = np.concatenate([quat_normalize(cases.qT[i]), np.asarray(cases.wT[i], float)])
            spans = [(T, self.t_start), (T, self.t_end)]
            sols = [solve_ivp(rhs, span, y0, method="DOP853", rtol=_COAST_RTOL,
                              atol=_COAST_ATOL, dense_output=True) if span[0] != span[1]
                    else None for span in spans]
            self._pieces.append((y0, sols))
        self._T = T
        self._last_t, self._last = None, None

    def __call__(self, t):
        """The target's attitude, body rate and body acceleration at ``t``.

        Parameters
        ----------
        t : float
            Time (s) in ``[t_start, T + dt]``.

        Returns
        -------
        q : ndarray, shape (n, 4)
            Unit attitude ``[x, y, z, w]``, inertial to the target's body axes.
        w : ndarray, shape (n, 3)
            Body rate (rad/s, target body axes).
        w_dot : ndarray, shape (n, 3)
            Body acceleration of the torque-free motion (rad/s^2, target body axes).
        """
        t = float(t)
        if t == self._last_t:  # a fixed-step integrator asks for each stage time twice
            return tuple(a.copy() for a in self._last)
        if not self.t_start - 1e-9 <= t <= self.t_end + 1e-9:
            raise ValueError(f"t = {t:.6g} s is outside [{self.t_start:.6g}, "
                             f"{self.t_end:.6g}] s")
        states = []
        for y0, (before, after) in self._pieces:
            sol = before if t < self._T else after
            states.append(y0 if sol is None or t == self._T else sol.sol(t))
        y = np.array(states)
        q, w = quat_normalize(y[:, :4]), y[:, 4:7]
        w_dot = angular_acceleration(self._inertia, self._inertia_inv, self._bias, w,
                                     np.zeros_like(w))
        self._last_t, self._last = t, (q, w, w_dot)
        return q.copy(), w.copy(), w_dot.copy()


def implied_target_rate(qT, qT_next, inertia, bias, dt):
    """Body rate at T whose torque-free motion carries ``qT`` to ``qT_next`` in ``dt`` seconds.

    For a spherical body without bias the rate is constant in body axes and the answer is the
    closed form ``log(qT^-1 qT_next)/dt``; that is also the starting guess of a Gauss-Newton
    root-find for the general body (docs/interpretation.md).

    Parameters
    ----------
    qT, qT_next : array_like, shape (4,)
        Attitudes ``[x, y, z, w]`` (inertial to body) at T and at T + dt.
    inertia : array_like, shape (3, 3)
        Inertia (kg m^2, body axes).
    bias : array_like, shape (3,)
        Momentum bias (N m s, body axes).
    dt : float
        Sample period (s).

    Returns
    -------
    omega : ndarray, shape (3,)
        Body rate at T in rad/s.
    """
    inertia = np.asarray(inertia, dtype=float)
    bias = np.asarray(bias, dtype=float)
    guess = relative_rotvec(qT, qT_next) / dt
    spherical = np.allclose(inertia, inertia[0, 0] * np.eye(3), rtol=0, atol=0) and not np.any(bias)
    if spherical:
        return guess

    def residual(w):
        q_end, _ = propagate_torque_free(qT, w, inertia, bias, dt)
        return relative_rotvec(qT_next, q_end)

    sol = least_squares(residual, guess, xtol=1e-15, ftol=1e-15, gtol=1e-15, method="lm")
    if np.max(np.abs(sol.fun)) > 1e-10:
        raise ValueError(
            "no torque-free motion reaches qT_next from qT in one sample period "
            f"(residual {np.max(np.abs(sol.fun)):.2e} rad)"
        )
    return sol.x
