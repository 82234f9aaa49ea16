"""Rotation-vector kinematics: Eq 3 (body rate), Eq 4 (body acceleration, corrected) and the
right Jacobian, with the cross product they are written in.

Conventions (those of :mod:`solvers.core.attitude`, which re-exports every name here): a
rotation vector ``phi`` relative to a reference attitude ``q_ref`` means
``q = q_ref (x) exp(phi)``; the body rate ``omega`` is in body axes and
``omega = J_r(phi) phi_dot`` with the *right* Jacobian
``J_r = I - c1 [phi x] + c2 [phi x]^2``, ``c1 = (1 - cos phi)/phi^2``,
``c2 = (phi - sin phi)/phi^3``. Angles in rad, rates in rad/s.

All functions accept arrays with any number of leading axes and operate on the last axis.
Everything is exact to round-off at ``phi = 0``: the coefficient functions switch to power
series near zero.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

__all__ = [
    "cross",
    "skew",
    "jacobian_right",
    "jacobian_right_inverse",
    "rate_from_rotvec",
    "accel_from_rotvec",
    "rotvec_rate_from_rate",
]

def cross(a, b):
    """Cross product ``a x b`` on the last axis (``np.cross``'s arithmetic, less overhead).

    The same three products and differences as ``np.cross(a, b)``, in the same order, without
    its axis bookkeeping, which dominates on the small arrays of one simulation step. Both
    vectors in the same frame (the result is in that frame); leading axes broadcast.

    Parameters
    ----------
    a, b : array_like, shape (..., 3)
        Vectors in one frame.

    Returns
    -------
    ndarray, shape (..., 3)
        ``[a1 b2 - a2 b1, a2 b0 - a0 b2, a0 b1 - a1 b0]``.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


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
    pxd = cross(phi, phi_dot)
    return phi_dot - c1[..., None] * pxd + c2[..., None] * cross(phi, pxd)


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
    pxdd = cross(phi, phi_ddot)
    jr_phi_ddot = phi_ddot - c1 * pxdd + c2 * cross(phi, pxdd)
    pxd = cross(phi, phi_dot)
    pd = np.sum(phi * phi_dot, axis=-1, keepdims=True)
    return jr_phi_ddot - d1 * pd * pxd + d2 * pd * cross(phi, pxd) + c2 * cross(phi_dot, pxd)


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
    pxw = cross(phi, omega)
    return omega + 0.5 * pxw + c3 * cross(phi, pxw)
