"""Attitude math against derivations that share none of its code.

References: R = expm([phi x]) from scipy.linalg (the definition of the rotation vector), its
time derivative by complex-step differentiation (exact to round-off), body rate from
[w x] = R^T R_dot, angular acceleration by central differences of that rate.
"""

import numpy as np
import pytest
from scipy.linalg import expm

from solvers.core import attitude as att

EPS = np.finfo(float).eps


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]], dtype=v.dtype)


def _body_rate_reference(phi_of_t, t):
    """w = vee(R^T R_dot), R = expm([phi(t) x]), R_dot by complex step (h = 1e-30)."""
    h = 1e-30
    R = expm(_skew(phi_of_t(t)))
    R_dot = expm(_skew(phi_of_t(t + 1j * h))).imag / h
    W = R.T @ R_dot
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def _cubic(coeffs):
    c = np.asarray(coeffs)
    phi = lambda t: c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3  # noqa: E731
    phi_d = lambda t: c[1] + 2 * c[2] * t + 3 * c[3] * t**2  # noqa: E731
    phi_dd = lambda t: 2 * c[2] + 6 * c[3] * t  # noqa: E731
    return phi, phi_d, phi_dd


def _random_vector(rng, norm):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v) * norm


ANGLES = [1e-9, 1e-4, 0.3, 1.0, 1.99, 2.01, 3.0, np.pi - 1e-6]


@pytest.mark.parametrize("angle", ANGLES)
def test_rate_and_acceleration_match_rotation_matrix_derivatives(angle):
    rng = np.random.default_rng(int(angle * 1e6) % 2**32)
    for _ in range(5):
        c0 = _random_vector(rng, angle)
        c1, c2, c3 = (rng.normal(size=3) * s for s in (0.3, 0.1, 0.05))
        phi, phi_d, phi_dd = _cubic([c0, c1, c2, c3])
        t = 0.0
        w_ref = _body_rate_reference(phi, t)
        w = att.rate_from_rotvec(phi(t), phi_d(t))
        np.testing.assert_allclose(w, w_ref, rtol=0, atol=1e-13)
        h = 1e-5
        w_dot_ref = (_body_rate_reference(phi, t + h) - _body_rate_reference(phi, t - h)) / (2 * h)
        w_dot = att.accel_from_rotvec(phi(t), phi_d(t), phi_dd(t))
        np.testing.assert_allclose(w_dot, w_dot_ref, rtol=0, atol=1e-9)


def test_paper_eq4_coefficient_is_wrong_and_ours_is_right():
    """docs/errata.md: Eq 4's (u x phi_dot) coefficient is off by 1/phi."""
    rng = np.random.default_rng(4)
    phi0 = _random_vector(rng, 1.3)
    pd, pdd = rng.normal(size=3) * 0.2, rng.normal(size=3) * 0.1
    p = np.linalg.norm(phi0)
    u = phi0 / p
    rate = u @ pd

    def eq4(coefficient_factor):
        return (pdd
                - coefficient_factor * rate * (np.sin(p) / p - 2 * (1 - np.cos(p)) / p**2)
                * np.cross(u, pd)
                - (1 - np.cos(p)) / p * np.cross(u, pdd)
                + rate / p * ((1 - np.cos(p)) - 3 * (1 - np.sin(p) / p))
                * np.cross(u, np.cross(u, pd))
                + (p - np.sin(p)) / p**2 * (p * np.cross(u, np.cross(u, pdd))
                                           + np.cross(pd, np.cross(u, pd))))

    phi, phi_d, _ = _cubic([phi0, pd, pdd / 2, np.zeros(3)])
    h = 1e-5
    ref = (_body_rate_reference(phi, h) - _body_rate_reference(phi, -h)) / (2 * h)
    ours = att.accel_from_rotvec(phi0, pd, pdd)
    np.testing.assert_allclose(ours, ref, atol=1e-9)
    np.testing.assert_allclose(eq4(1.0), ref, atol=1e-9)  # corrected coefficient
    assert np.max(np.abs(eq4(1.0 / p) - ref)) > 1e-4  # as printed (extra 1/phi)


@pytest.mark.parametrize("angle", ANGLES + [4.0, 6.0])
def test_jacobian_inverse(angle):
    rng = np.random.default_rng(7)
    phi = _random_vector(rng, angle)
    J = att.jacobian_right(phi)
    Ji = att.jacobian_right_inverse(phi)
    np.testing.assert_allclose(J @ Ji, np.eye(3), atol=200 * EPS * max(1.0, np.linalg.cond(J)))
    w = rng.normal(size=3)
    np.testing.assert_allclose(att.rate_from_rotvec(phi, att.rotvec_rate_from_rate(phi, w)), w,
                               atol=1e-12 * np.linalg.cond(J))
    np.testing.assert_allclose(J @ rng.normal(size=3) * 0 + att.rate_from_rotvec(phi, w), J @ w,
                               atol=1e-14)


def test_quaternion_matches_matrix_exponential():
    rng = np.random.default_rng(1)
    for angle in [0.0, 1e-9, 0.5, 3.0, np.pi]:
        phi = _random_vector(rng, angle) if angle else np.zeros(3)
        np.testing.assert_allclose(att.rotation_matrix(att.quat_from_rotvec(phi)),
                                   expm(_skew(phi)), atol=4 * EPS)


def test_rotvec_round_trip_and_sign_invariance():
    rng = np.random.default_rng(2)
    phis = np.array([_random_vector(rng, a) for a in rng.uniform(0, np.pi, 200)])
    q = att.quat_from_rotvec(phis)
    np.testing.assert_allclose(att.rotvec_from_quat(q), phis, atol=1e-14)
    np.testing.assert_allclose(att.rotvec_from_quat(-q), phis, atol=1e-14)
    tiny = np.array([1e-9, -2e-9, 5e-10])
    np.testing.assert_allclose(att.rotvec_from_quat(att.quat_from_rotvec(tiny)), tiny,
                               rtol=1e-14, atol=0)


def test_eigen_angle_symmetric_sign_invariant_and_accurate_near_zero():
    rng = np.random.default_rng(3)
    q1 = att.quat_normalize(rng.normal(size=(50, 4)))
    q2 = att.quat_normalize(rng.normal(size=(50, 4)))
    a = att.eigen_angle(q1, q2)
    np.testing.assert_allclose(a, att.eigen_angle(q2, q1), atol=1e-15)
    np.testing.assert_allclose(a, att.eigen_angle(-q1, q2), atol=1e-15)
    assert np.all((a >= 0) & (a <= np.pi))
    small = att.quat_multiply(q1[0], att.quat_from_rotvec([1e-10, 0, 0]))
    assert abs(att.eigen_angle(q1[0], small) - 1e-10) < 1e-16


def test_nearest_branch():
    u = np.array([0.0, 0.6, 0.8])
    phi = 3.0 * u  # principal
    # the same attitude 2 pi further along u
    np.testing.assert_allclose(att.nearest_branch(phi, 9.0 * u), phi + 2 * np.pi * u)
    # past 180 deg the principal branch flips to the other side; continuity keeps 3.3 rad
    flipped = att.rotvec_from_quat(att.quat_from_rotvec(3.3 * u))
    assert np.dot(flipped, u) < 0
    np.testing.assert_allclose(att.nearest_branch(flipped, 3.2 * u), 3.3 * u, atol=1e-14)
    # relative_rotvec with a reference picks the continuous branch
    q_ref = att.quat_normalize(np.array([0.1, 0.2, 0.3, 0.9]))
    q_to = att.quat_multiply(q_ref, att.quat_from_rotvec(3.3 * u))
    np.testing.assert_allclose(att.relative_rotvec(q_ref, q_to, 3.25 * u), 3.3 * u, atol=1e-13)
