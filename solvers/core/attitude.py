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

Quaternions are defined here; the rotation-vector kinematics (Eqs 3 and 4, the right Jacobian,
:func:`skew`, :func:`cross`) in :mod:`solvers.core.rotvec_kinematics`, and importable from
here as well.
"""

from __future__ import annotations

import numpy as np

# the rotation-vector kinematics live in their own module; attitude is the public face of both
from .rotvec_kinematics import (
    accel_from_rotvec,
    cross,
    jacobian_right,
    jacobian_right_inverse,
    rate_from_rotvec,
    rotvec_rate_from_rate,
    skew,
)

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
    "cross",
]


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
    vec = pw * qv + qw * pv + cross(pv, qv)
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
