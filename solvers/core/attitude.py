"""Attitude mathematics: quaternions, rotation vectors and rotation-vector kinematics.

Conventions (used everywhere in slewbench)
-----------------------------------------
* Quaternions are ``[x, y, z, w]``, scalar last, as in the paper (Eq 2):
  ``q = [u sin(phi/2), cos(phi/2)]``.
* ``q`` rotates the inertial frame into the body frame (it is the attitude of the body).
* The body rate ``omega`` is expressed in body axes and the kinematics are
  ``q_dot = 1/2 q (x) [omega, 0]`` with the Hamilton product ``(x)``.
* A rotation vector ``phi`` relative to a reference attitude ``q_ref`` means
  ``q = q_ref (x) exp(phi)``. With that convention Eq 3 of the paper is exactly the body rate,
  ``omega = J_r(phi) phi_dot`` with the *right* Jacobian
  ``J_r = I - c1 [phi x] + c2 [phi x]^2``, ``c1 = (1 - cos phi)/phi^2``,
  ``c2 = (phi - sin phi)/phi^3``.
* Attitudes are compared by eigen-angle, never element-wise (``q`` and ``-q`` are equal).

All functions accept arrays with any number of leading axes (a "batch") and operate on the
last axis, so a batch of cases can be processed at once. Everything is exact to round-off at
``phi = 0``: the coefficient functions switch to power series near zero.
"""

from __future__ import annotations

import math

import numpy as np
from fractions import Fraction

__all__ = [
    "quat_multiply",
    "quat_conjugate",
    "quat_normalize",
    "quat_from_rotvec",
    "rotvec_from_quat",
    "relative_rotvec",
    "nearest_branch",
    "eigen_angle",
    "rotation_matrix",
    "skew",
    "jacobian_right",
    "jacobian_right_inverse",
    "rate_from_rotvec",
    "accel_from_rotvec",
    "rotvec_rate_from_rate",
]

# ---------------------------------------------------------------------------------------------
# Coefficient functions of the right Jacobian and of its time derivative.
#
# c1 = (1 - cos p)/p^2,          c2 = (p - sin p)/p^3
# d1 = c1'(p)/p,                 d2 = c2'(p)/p            (both regular at p = 0)
# c3 = 1/p^2 - (1 + cos p)/(2 p sin p)                    (inverse Jacobian, singular at 2 pi)
#
# The closed forms cancel catastrophically near p = 0, so below _SERIES_LIMIT the Taylor series
# (in p^2) are used. At p = 2 the series terms fall by a factor >= 0.1 each, so 18 terms reach
# round-off; above p = 2 the closed forms lose at most a factor ~10 to cancellation.
# ---------------------------------------------------------------------------------------------
_SERIES_LIMIT = 2.0
_N_TERMS = 18
_k = np.arange(_N_TERMS)
_FACT = np.array([float(math.factorial(n)) for n in range(2 * _N_TERMS + 4)])
_C1_SERIES = (-1.0) ** _k / _FACT[2 * _k + 2]
_C2_SERIES = (-1.0) ** _k / _FACT[2 * _k + 3]
_k1 = _k + 1  # d1, d2 series start at k = 1 (constant term of c1, c2 differentiates away)
_D1_SERIES = (-1.0) ** _k1 * 2 * _k1 / _FACT[2 * _k1 + 2]
_D2_SERIES = (-1.0) ** _k1 * 2 * _k1 / _FACT[2 * _k1 + 3]
# 1 - x cot x with x = p/2 is -sum_{n>=1} (-1)^n B_2n p^2n/(2n)!; divide by p^2.
def _bernoulli_exact(n_max: int) -> list[Fraction]:
    # Akiyama-Tanigawa; exact rationals (scipy.special.bernoulli loses ~1e-13 for large n)
    out, row = [], []
    for m in range(n_max + 1):
        row.append(Fraction(1, m + 1))
        for j in range(m, 0, -1):
            row[j - 1] = j * (row[j - 1] - row[j])
        out.append(row[0])
    return out


_B = _bernoulli_exact(2 * _N_TERMS + 2)
_C3_SERIES = np.array(
    [float((-1) ** (n + 1) * _B[2 * n] / math.factorial(2 * n)) for n in range(1, _N_TERMS + 1)]
)


def _series(coeffs: np.ndarray, p2: np.ndarray) -> np.ndarray:
    # Horner in p^2
    out = np.zeros_like(p2)
    for c in coeffs[::-1]:
        out = out * p2 + c
    return out


def _cross(a, b):
    # np.cross(a, b) on the last axis, the same arithmetic without its axis bookkeeping (which
    # dominates on the small arrays of one simulation step)
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _coefficients(p: np.ndarray):
    """Return c1, c2, d1, d2 for eigen-angle(s) ``p`` (any shape)."""
    p = np.asarray(p, dtype=float)
    small = p < _SERIES_LIMIT
    p2 = p * p
    if small.all():  # only the series branch is used: skip the direct one (same values)
        return (_series(_C1_SERIES, p2), _series(_C2_SERIES, p2), _series(_D1_SERIES, p2),
                _series(_D2_SERIES, p2))
    ps = np.where(small, 1.0, p)  # safe denominator on the series branch
    with np.errstate(divide="ignore", invalid="ignore"):
        c1_direct = 2.0 * np.sin(ps / 2) ** 2 / ps**2
        c2_direct = (ps - np.sin(ps)) / ps**3
        d1_direct = (np.sin(ps) / ps - 2.0 * c1_direct) / ps**2
        d2_direct = (c1_direct - 3.0 * c2_direct) / ps**2
    if not small.any():
        return c1_direct, c2_direct, d1_direct, d2_direct
    c1 = np.where(small, _series(_C1_SERIES, p2), c1_direct)
    c2 = np.where(small, _series(_C2_SERIES, p2), c2_direct)
    d1 = np.where(small, _series(_D1_SERIES, p2), d1_direct)
    d2 = np.where(small, _series(_D2_SERIES, p2), d2_direct)
    return c1, c2, d1, d2


def _inverse_coefficient(p: np.ndarray) -> np.ndarray:
    p = np.asarray(p, dtype=float)
    small = p < _SERIES_LIMIT
    ps = np.where(small, 1.0, p)
    with np.errstate(divide="ignore", invalid="ignore"):
        # (1 + cos p)/sin p written as cot(p/2): no cancellation near p = pi
        direct = 1.0 / ps**2 - np.cos(ps / 2) / (2.0 * ps * np.sin(ps / 2))
    return np.where(small, _series(_C3_SERIES, p * p), direct)


# ---------------------------------------------------------------------------------------------
# Quaternions
# ---------------------------------------------------------------------------------------------
def quat_multiply(p, q):
    """Hamilton product ``p (x) q`` of quaternions ``[x, y, z, w]`` (scalar last).

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Quaternions ``[x, y, z, w]``; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)
        ``p (x) q``: rotating by ``p`` then by ``q`` in the body frame of ``p`` (attitudes
        compose as ``q_inertial_to_c = q_inertial_to_b (x) q_b_to_c``).
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pv, pw = p[..., :3], p[..., 3:]
    qv, qw = q[..., :3], q[..., 3:]
    vec = pw * qv + qw * pv + _cross(pv, qv)
    sca = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    return np.concatenate([vec, sca], axis=-1)


def quat_conjugate(q):
    """Conjugate (inverse of a unit quaternion), ``[x, y, z, w] -> [-x, -y, -z, w]``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternion(s) ``[x, y, z, w]``.

    Returns
    -------
    ndarray, shape (..., 4)
    """
    q = np.asarray(q, dtype=float)
    return np.concatenate([-q[..., :3], q[..., 3:]], axis=-1)


def quat_normalize(q):
    """Scale ``q`` to unit norm. Raises ``ValueError`` for a zero quaternion.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternion(s) ``[x, y, z, w]``, any non-zero norm.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternion(s), same sign as ``q``.
    """
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise ValueError("cannot normalise a zero quaternion")
    return q / n


def quat_from_rotvec(phi):  # Eq 2
    """Unit quaternion ``exp(phi) = [u sin(phi/2), cos(phi/2)]`` of a rotation vector (Eq 2).

    Parameters
    ----------
    phi : array_like, shape (..., 3)
        Rotation vector(s) (rad), any magnitude.

    Returns
    -------
    ndarray, shape (..., 4)
        ``[x, y, z, w]``, exact at ``phi = 0``.
    """
    phi = np.asarray(phi, dtype=float)
    angle = np.linalg.norm(phi, axis=-1, keepdims=True)
    # sin(a/2)/a via numpy's normalised sinc: exact at a = 0
    half_sinc = 0.5 * np.sinc(angle / (2.0 * np.pi))
    return np.concatenate([phi * half_sinc, np.cos(angle / 2.0)], axis=-1)


def rotvec_from_quat(q):
    """Principal rotation vector (eigen-angle in [0, pi]) of a unit quaternion ``[x, y, z, w]``.

    ``q`` and ``-q`` give the same result.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternion(s) ``[x, y, z, w]``; need not be exactly unit (the result is scale-free).

    Returns
    -------
    ndarray, shape (..., 3)
        ``phi`` with ``|phi| <= pi`` (rad), exact to round-off near the identity.
    """
    q = np.asarray(q, dtype=float)
    sign = np.where(q[..., 3:] < 0.0, -1.0, 1.0)
    v = q[..., :3] * sign
    w = q[..., 3:] * sign
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    # series when the half-angle tangent s/w is small (scale-free, so unnormalised input works)
    small = s < 1e-4 * w
    ss = np.where(small, 1.0, s)
    ws = np.where(small, w, 1.0)
    # 2 atan2(s, w)/s; near s = 0 (then w ~ 1) use its series 2/w (1 - s^2/(3 w^2) + s^4/(5 w^4))
    r2 = (s / ws) ** 2
    factor = np.where(small, 2.0 / ws * (1.0 - r2 / 3.0 + r2 * r2 / 5.0), 2.0 * np.arctan2(s, w) / ss)
    return v * factor


def nearest_branch(phi, reference):
    """Rotation vector equivalent to ``phi`` (same attitude) nearest to ``reference``.

    The rotation vectors of one attitude are ``phi + 2 pi n u`` for integer ``n`` with
    ``u = phi/|phi|`` (odd ``n`` corresponds to the negated quaternion). This picks the ``n``
    that minimises the Euclidean distance to ``reference``; it is how slewbench keeps a rotation
    vector continuous from one measurement to the next (docs/interpretation.md).

    Parameters
    ----------
    phi : array_like, shape (..., 3)
        Principal rotation vector(s), ``|phi| <= pi``.
    reference : array_like, shape (..., 3)
        Previous value of the rotation vector, in the same frame.

    Returns
    -------
    ndarray, shape (..., 3)
        ``phi + 2 pi n u`` for the minimising integer ``n``.
    """
    phi = np.asarray(phi, dtype=float)
    reference = np.asarray(reference, dtype=float)
    angle = np.linalg.norm(phi, axis=-1, keepdims=True)
    ref_norm = np.linalg.norm(reference, axis=-1, keepdims=True)
    # At (a whole number of turns from) the identity the principal vector's axis is round-off
    # (|phi| ~ 1e-16), so every axis is as good: the candidates 2 pi n u nearest the reference
    # are those along the reference's own axis. The attitude then differs from the input by at
    # most |phi| < 1e-12 rad.
    degenerate = angle < 1e-12
    axis = np.where(
        degenerate,
        reference / np.where(ref_norm > 0, ref_norm, 1.0),
        phi / np.where(degenerate, 1.0, angle),
    )
    along_ref = np.sum(axis * reference, axis=-1, keepdims=True)
    n = np.round((along_ref - angle) / (2.0 * np.pi))
    return phi + 2.0 * np.pi * n * axis


def relative_rotvec(q_from, q_to, reference=None):
    """Rotation vector ``phi`` with ``q_to = q_from (x) exp(phi)``, in the frame of ``q_from``.

    With ``reference`` the branch nearest to it is returned (see :func:`nearest_branch`),
    otherwise the principal one (``|phi| <= pi``).

    Parameters
    ----------
    q_from, q_to : array_like, shape (..., 4)
        Attitudes ``[x, y, z, w]``, inertial to body.
    reference : array_like, shape (..., 3), optional
        Rotation vector whose branch to follow (rad, frame of ``q_from``).

    Returns
    -------
    ndarray, shape (..., 3)
        ``phi`` (rad), components in the body frame of ``q_from``.
    """
    phi = rotvec_from_quat(quat_multiply(quat_conjugate(q_from), q_to))
    if reference is None:
        return phi
    return nearest_branch(phi, reference)


def eigen_angle(q1, q2):
    """Eigen-angle (rad, in [0, pi]) of the rotation between two attitudes; sign-invariant.

    Parameters
    ----------
    q1, q2 : array_like, shape (..., 4)
        Attitudes ``[x, y, z, w]``; ``q`` and ``-q`` are the same attitude.

    Returns
    -------
    ndarray, shape (...)
        Angle (rad) of the rotation ``q1^-1 (x) q2``, accurate near 0 and near pi.
    """
    q1 = np.asarray(q1, dtype=float)
    q2 = np.asarray(q2, dtype=float)
    rel = quat_multiply(quat_conjugate(q1), q2)
    s = np.linalg.norm(rel[..., :3], axis=-1)
    c = np.abs(rel[..., 3])
    # atan2 is accurate at both ends, unlike arccos(|q1.q2|)
    return 2.0 * np.arctan2(s, c)


def rotation_matrix(q):
    """Matrix ``R(q)`` of the active rotation by unit quaternion ``q`` (R maps body to inertial
    components for an inertial-to-body attitude ``q``); satisfies ``R_dot = R [omega x]``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternion(s) ``[x, y, z, w]``, inertial to body.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``R`` with ``v_inertial = R @ v_body``.
    """
    q = np.asarray(q, dtype=float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


# ---------------------------------------------------------------------------------------------
# Rotation-vector kinematics (Eqs 3 and 4, the latter corrected: see docs/errata.md)
# ---------------------------------------------------------------------------------------------
def skew(v):
    """Cross-product matrix ``[v x]`` so that ``skew(v) @ w == cross(v, w)``.

    Parameters
    ----------
    v : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Antisymmetric matrix ``[v x]``.
    """
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def jacobian_right(phi):
    """Right Jacobian ``J_r(phi) = I - c1 [phi x] + c2 [phi x]^2`` (so ``omega = J_r phi_dot``).

    Parameters
    ----------
    phi : array_like, shape (..., 3)
        Rotation vector(s) (rad) relative to the reference attitude.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``J_r(phi)``; maps ``phi_dot`` to the body rate in body axes.
    """
    phi = np.asarray(phi, dtype=float)
    c1, c2, _, _ = _coefficients(np.linalg.norm(phi, axis=-1))
    S = skew(phi)
    return np.eye(3) - c1[..., None, None] * S + c2[..., None, None] * (S @ S)


def jacobian_right_inverse(phi):
    """Inverse right Jacobian ``I + 1/2 [phi x] + c3 [phi x]^2``; singular at ``|phi| = 2 pi``.

    Parameters
    ----------
    phi : array_like, shape (..., 3)
        Rotation vector(s) (rad), ``|phi| < 2 pi``.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``J_r(phi)^-1``; maps the body rate to ``phi_dot``.
    """
    phi = np.asarray(phi, dtype=float)
    c3 = _inverse_coefficient(np.linalg.norm(phi, axis=-1))
    S = skew(phi)
    return np.eye(3) + 0.5 * S + c3[..., None, None] * (S @ S)


def rate_from_rotvec(phi, phi_dot):  # Eq 3
    """Body rate ``omega = f(phi, phi_dot) = J_r(phi) phi_dot`` (Eq 3), body axes.

    Parameters
    ----------
    phi : array_like, shape (..., 3)
        Rotation vector(s) (rad) relative to the reference attitude.
    phi_dot : array_like, shape (..., 3)
        Its time derivative (rad/s).

    Returns
    -------
    ndarray, shape (..., 3)
        Body rate ``omega`` (rad/s), body axes.
    """
    phi = np.asarray(phi, dtype=float)
    phi_dot = np.asarray(phi_dot, dtype=float)
    c1, c2, _, _ = _coefficients(np.linalg.norm(phi, axis=-1))
    pxd = _cross(phi, phi_dot)
    return phi_dot - c1[..., None] * pxd + c2[..., None] * _cross(phi, pxd)


def accel_from_rotvec(phi, phi_dot, phi_ddot):  # Eq 4 (corrected)
    """Body angular acceleration ``omega_dot = g(phi, phi_dot, phi_ddot)`` (Eq 4, corrected).

    Computed as ``J_r phi_ddot + (d/dt J_r) phi_dot``; expanding ``d/dt J_r`` gives

    ``omega_dot = J_r phi_ddot - d1 (phi.phi_dot)(phi x phi_dot)
                + d2 (phi.phi_dot) phi x (phi x phi_dot) + c2 phi_dot x (phi x phi_dot)``

    with ``d_i = c_i'(|phi|)/|phi|``. The paper's Eq 4 has the coefficient of
    ``(u x phi_dot)`` wrong by a factor ``1/phi`` (docs/errata.md).

    Parameters
    ----------
    phi : array_like, shape (..., 3)
        Rotation vector(s) (rad) relative to a fixed reference attitude.
    phi_dot : array_like, shape (..., 3)
        First time derivative (rad/s).
    phi_ddot : array_like, shape (..., 3)
        Second time derivative (rad/s^2).

    Returns
    -------
    ndarray, shape (..., 3)
        Body angular acceleration ``omega_dot`` (rad/s^2), body axes.
    """
    phi = np.asarray(phi, dtype=float)
    phi_dot = np.asarray(phi_dot, dtype=float)
    phi_ddot = np.asarray(phi_ddot, dtype=float)
    c1, c2, d1, d2 = _coefficients(np.linalg.norm(phi, axis=-1))
    c1, c2, d1, d2 = (c[..., None] for c in (c1, c2, d1, d2))
    pxdd = _cross(phi, phi_ddot)
    jr_phi_ddot = phi_ddot - c1 * pxdd + c2 * _cross(phi, pxdd)
    pxd = _cross(phi, phi_dot)
    pd = np.sum(phi * phi_dot, axis=-1, keepdims=True)
    return jr_phi_ddot - d1 * pd * pxd + d2 * pd * _cross(phi, pxd) + c2 * _cross(phi_dot, pxd)


def rotvec_rate_from_rate(phi, omega):
    """Inverse of Eq 3: ``phi_dot = J_r(phi)^-1 omega``.

    Parameters
    ----------
    phi : array_like, shape (..., 3)
        Rotation vector(s) (rad), ``|phi| < 2 pi``.
    omega : array_like, shape (..., 3)
        Body rate (rad/s), body axes.

    Returns
    -------
    ndarray, shape (..., 3)
        ``phi_dot`` (rad/s).
    """
    phi = np.asarray(phi, dtype=float)
    omega = np.asarray(omega, dtype=float)
    c3 = _inverse_coefficient(np.linalg.norm(phi, axis=-1))[..., None]
    pxw = _cross(phi, omega)
    return omega + 0.5 * pxw + c3 * _cross(phi, pxw)
