"""Property tests (Hypothesis) of the attitude math in :mod:`solvers.core.attitude`.

Conventions as in the module: quaternions ``[x, y, z, w]`` scalar last, ``q = q_ref (x) exp(phi)``,
body rate ``omega = f(phi, phi_dot) = J_r(phi) phi_dot`` (Eq 3), ``omega_dot = g(phi, phi_dot,
phi_ddot)`` (Eq 4, corrected). Attitudes are compared by eigen-angle, never element-wise.

Reference values are not captured from our own output: every property is an identity of the
mathematics (round trips, inverses, metric axioms, the time derivative of Eq 3 by finite
differences). Tolerances are multiples of machine epsilon, scaled by the conditioning of the
quantity where it has one (the inverse Jacobian near 2 pi, the branch near the identity).
Named edge cases (zero angle, 1e-9, pi, non-unit input) are pinned with ``@example``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from solvers.core.attitude import (
    accel_from_rotvec,
    eigen_angle,
    quat_from_rotvec,
    quat_multiply,
    quat_normalize,
    rate_from_rotvec,
    relative_rotvec,
    rotvec_from_quat,
    rotvec_rate_from_rate,
)

EPS = np.finfo(float).eps
PI = math.pi

# ---------------------------------------------------------------------------------------------
# Strategies
# ---------------------------------------------------------------------------------------------
finite = dict(allow_nan=False, allow_infinity=False)


def unit_vectors():
    return (arrays(np.float64, 3, elements=st.floats(-1.0, 1.0, **finite))
            .filter(lambda v: np.linalg.norm(v) > 1e-3)
            .map(lambda v: v / np.linalg.norm(v)))


def rotvecs(max_angle, exclude_max=True):
    """Rotation vectors with eigen-angle in [0, max_angle) (or ``]`` without exclusion)."""
    return st.builds(lambda u, a: u * a, unit_vectors(),
                     st.floats(0.0, max_angle, exclude_max=exclude_max, **finite))


def quaternions():
    """Unit quaternions, uniform-ish over the sphere (the filter drops near-zero draws)."""
    return (arrays(np.float64, 4, elements=st.floats(-1.0, 1.0, **finite))
            .filter(lambda q: np.linalg.norm(q) > 1e-2)
            .map(quat_normalize))


def vectors(bound):
    return arrays(np.float64, 3, elements=st.floats(-bound, bound, **finite))


scales = st.floats(1e-3, 1e3, **finite)

X = np.array([1.0, 0.0, 0.0])
AXIS = np.array([1.0, 2.0, 2.0]) / 3.0


def _ident_angle(q1, q2):
    return float(eigen_angle(q1, q2))


# ---------------------------------------------------------------------------------------------
# Quaternion <-> rotation vector
# ---------------------------------------------------------------------------------------------
@settings(max_examples=300, deadline=None)
@given(phi=rotvecs(PI))
@example(phi=np.zeros(3))                      # zero angle: series branch, exact
@example(phi=1e-9 * AXIS)                      # tiny angle
@example(phi=1e-4 * X)                         # the series/closed-form switch of rotvec_from_quat
@example(phi=np.nextafter(PI, 0.0) * AXIS)     # just below pi
def test_rotvec_quat_round_trip_principal(phi):
    """``rotvec_from_quat(exp(phi)) == phi`` for ``|phi| < pi``, to a few ulps of ``|phi|``."""
    back = rotvec_from_quat(quat_from_rotvec(phi))
    assert np.linalg.norm(back - phi) <= 8 * EPS * max(np.linalg.norm(phi), 1e-300) + 1e-300
    # and the quaternion is unit to round-off
    assert abs(np.linalg.norm(quat_from_rotvec(phi)) - 1.0) <= 4 * EPS


@settings(max_examples=300, deadline=None)
@given(q=quaternions(), scale=scales)
@example(q=np.array([0.0, 0.0, 0.0, 1.0]), scale=1.0)                  # identity
@example(q=np.array([0.0, 0.0, 0.0, 1.0]), scale=7.5)                  # identity, non-unit
@example(q=np.array([1.0, 0.0, 0.0, 0.0]), scale=1.0)                  # exactly pi
@example(q=np.array([0.6, 0.0, 0.8, 0.0]), scale=0.25)                 # pi, non-unit
@example(q=np.array([*(np.sin(5e-10) * AXIS), np.cos(5e-10)]), scale=3.0)  # 1e-9 rad, non-unit
def test_quat_rotvec_round_trip_sign_and_scale(q, scale):
    """``exp(rotvec_from_quat(q))`` is the attitude ``q`` for ``q``, ``-q`` and a non-unit
    ``s q`` normalised with ``quat_normalize``; the principal angle is in [0, pi]."""
    for candidate in (q, -q, quat_normalize(scale * q), quat_normalize(-scale * q)):
        phi = rotvec_from_quat(candidate)
        assert np.linalg.norm(phi) <= PI * (1 + 2 * EPS)
        assert _ident_angle(quat_from_rotvec(phi), q) <= 16 * EPS
    # q and -q give the same principal vector unless the angle is pi (then +-phi, same attitude)
    if abs(q[3]) > 1e-6:
        np.testing.assert_allclose(rotvec_from_quat(-q), rotvec_from_quat(q), rtol=0,
                                   atol=8 * EPS * max(1.0, np.linalg.norm(rotvec_from_quat(q))))
        np.testing.assert_allclose(rotvec_from_quat(quat_normalize(scale * q)),
                                   rotvec_from_quat(q), rtol=0,
                                   atol=8 * EPS * max(1.0, np.linalg.norm(rotvec_from_quat(q))))


def test_rotvec_from_unnormalised_quat_small_scale():
    """rotvec_from_quat picks its small-angle series on |v|/w, so scale does not matter."""
    q = quat_from_rotvec(0.054 * AXIS)
    phi = rotvec_from_quat(1e-3 * q)
    assert np.linalg.norm(phi - 0.054 * AXIS) <= 8 * EPS


# ---------------------------------------------------------------------------------------------
# Branch selection along a smooth path (docs/interpretation.md)
# ---------------------------------------------------------------------------------------------
@settings(max_examples=150, deadline=None)
@given(q_ref=quaternions(), start=rotvecs(0.9 * PI), velocity=vectors(1.0),
       total=st.floats(1.0, 4.0 * PI, **finite))
@example(q_ref=np.array([0.0, 0.0, 0.0, 1.0]), start=np.zeros(3), velocity=X,
         total=3.0 * PI)                                  # through pi and 2 pi (identity)
@example(q_ref=np.array([0.0, 0.0, 0.0, 1.0]), start=0.5 * AXIS, velocity=-AXIS,
         total=2.0 * PI)                                  # through the origin itself
def test_nearest_branch_is_continuous_past_pi(q_ref, start, velocity, total):
    """Choosing at each step the rotation vector nearest the previous one recovers a smooth
    path ``phi(t)`` of any length, although the principal branch flips at pi."""
    speed = np.linalg.norm(velocity)
    if speed < 1e-3:
        velocity, speed = X, 1.0
    direction = velocity / speed
    # a smooth curved path: straight line plus a bend, total length ~ ``total`` rad
    bend = np.cross(direction, AXIS if abs(direction @ AXIS) < 0.9 else X)
    s = np.linspace(0.0, total, 121)  # steps of < 0.11 rad, far below the branch spacing pi
    path = start + np.outer(s, direction) + 0.3 * np.outer(np.sin(s / 2.0), bend)
    q_path = quat_multiply(q_ref, quat_from_rotvec(path))

    chosen = [relative_rotvec(q_ref, q_path[0])]  # principal at k = 0
    np.testing.assert_allclose(chosen[0], path[0], rtol=0, atol=1e-12)
    for q in q_path[1:]:
        chosen.append(relative_rotvec(q_ref, q, reference=chosen[-1]))
    chosen = np.array(chosen)

    true_steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    steps = np.linalg.norm(np.diff(chosen, axis=0), axis=1)
    # continuous: no step jumps by a branch spacing (2 pi n along the axis) anywhere
    assert np.all(steps <= true_steps + 0.5)
    # every chosen vector is the measured attitude (the branch never changes the attitude)
    recon = quat_multiply(q_ref, quat_from_rotvec(chosen))
    assert np.max(eigen_angle(recon, q_path)) <= 1e-9
    # and the sequence is the smooth path itself, except where the path meets the identity
    # (|phi| a whole number of turns to 1e-6): there the attitude carries no axis at all and the
    # branch is taken along the previous vector's axis, which is the nearest, not the "true" one.
    # Elsewhere the branch is ill-conditioned like 1/sin(|phi|/2).
    half = np.abs(np.sin(np.linalg.norm(path, axis=1) / 2.0))
    regular = half > 1e-6
    cond = 1.0 / np.maximum(half, 1e-6)
    err = np.linalg.norm(chosen - path, axis=1)
    assert np.all((err <= 64 * EPS * (1.0 + np.linalg.norm(path, axis=1)) * cond + 1e-12)[regular])
    clean = regular[1:] & regular[:-1]
    assert np.all((steps <= true_steps + 1e-6)[clean])


def test_principal_branch_alone_flips_past_pi():
    """Sanity check of the property above: without the branch choice the sequence jumps."""
    s = np.linspace(0.0, 1.5 * PI, 61)
    principal = rotvec_from_quat(quat_from_rotvec(np.outer(s, X)))
    assert np.max(np.linalg.norm(np.diff(principal, axis=0), axis=1)) > PI


# ---------------------------------------------------------------------------------------------
# f o J_r^-1 = identity
# ---------------------------------------------------------------------------------------------
MARGIN = 1e-3


def _cond_jr(angle):
    """Condition number of J_r(phi): its singular values are 1 (along the axis) and
    2 |sin(phi/2)|/phi (twice, perpendicular)."""
    if angle < 1e-8:
        return 1.0
    return angle / (2.0 * abs(math.sin(angle / 2.0)))


@settings(max_examples=300, deadline=None)
@given(phi=rotvecs(2 * PI - MARGIN), omega=vectors(10.0))
@example(phi=np.zeros(3), omega=np.array([0.1, -0.2, 0.3]))
@example(phi=1e-9 * AXIS, omega=np.array([0.1, -0.2, 0.3]))
@example(phi=2.0 * AXIS, omega=np.array([0.1, -0.2, 0.3]))           # series switch
@example(phi=PI * AXIS, omega=np.array([0.1, -0.2, 0.3]))
@example(phi=(2 * PI - MARGIN) * AXIS, omega=np.array([0.1, -0.2, 0.3]))  # near the singularity
def test_rate_of_inverse_rate_is_identity(phi, omega):
    """``f(phi, J_r^-1 omega) == omega`` and ``J_r^-1 f(phi, phi_dot) == phi_dot`` for
    ``|phi| < 2 pi - margin``, to ``k eps cond(J_r) |omega|``."""
    cond = _cond_jr(float(np.linalg.norm(phi)))
    scale = max(np.linalg.norm(omega), 1e-300)
    phi_dot = rotvec_rate_from_rate(phi, omega)
    back = rate_from_rotvec(phi, phi_dot)
    assert np.linalg.norm(back - omega) <= 64 * EPS * cond * scale
    again = rotvec_rate_from_rate(phi, rate_from_rotvec(phi, omega))
    assert np.linalg.norm(again - omega) <= 64 * EPS * cond * scale


# ---------------------------------------------------------------------------------------------
# Eigen-angle: a metric on attitudes
# ---------------------------------------------------------------------------------------------
@settings(max_examples=300, deadline=None)
@given(a=quaternions(), b=quaternions(), c=quaternions(), scale=scales)
@example(a=np.array([0.0, 0.0, 0.0, 1.0]), b=np.array([0.0, 0.0, 0.0, 1.0]),
         c=np.array([1.0, 0.0, 0.0, 0.0]), scale=1.0)                    # zero and pi
@example(a=np.array([0.0, 0.0, 0.0, 1.0]), b=np.array([*(np.sin(5e-10) * X), np.cos(5e-10)]),
         c=np.array([0.0, 1.0, 0.0, 0.0]), scale=1e3)                    # 1e-9 rad, non-unit
def test_eigen_angle_is_a_metric(a, b, c, scale):
    d_ab = float(eigen_angle(a, b))
    # in [0, pi]
    assert 0.0 <= d_ab <= PI
    # symmetric
    assert abs(d_ab - float(eigen_angle(b, a))) <= 8 * EPS
    # sign-invariant (q and -q are the same attitude) and scale-invariant (non-unit input)
    for bb in (-b, scale * b, -scale * b):
        assert abs(float(eigen_angle(a, bb)) - d_ab) <= 8 * EPS * max(1.0, d_ab)
    # identity of indiscernibles, up to round-off
    assert float(eigen_angle(a, -a)) <= 8 * EPS
    # triangle inequality
    d_bc, d_ac = float(eigen_angle(b, c)), float(eigen_angle(a, c))
    assert d_ac <= d_ab + d_bc + 16 * EPS


@settings(max_examples=200, deadline=None)
@given(q=quaternions(), phi=rotvecs(PI, exclude_max=False))
@example(q=np.array([0.0, 0.0, 0.0, 1.0]), phi=np.zeros(3))
@example(q=np.array([0.0, 0.0, 0.0, 1.0]), phi=1e-9 * AXIS)
@example(q=np.array([0.0, 0.0, 0.0, 1.0]), phi=PI * AXIS)
def test_eigen_angle_is_the_rotation_angle(q, phi):
    """``eigen_angle(q, q (x) exp(phi)) == |phi|`` for ``|phi| <= pi`` (relative to round-off)."""
    angle = float(np.linalg.norm(phi))
    got = float(eigen_angle(q, quat_multiply(q, quat_from_rotvec(phi))))
    assert abs(got - angle) <= 16 * EPS * max(angle, 1e-300) + 8 * EPS


# ---------------------------------------------------------------------------------------------
# g is the time derivative of f along a path
# ---------------------------------------------------------------------------------------------
def _cubic(coeffs, t):
    a0, a1, a2, a3 = coeffs
    phi = a0 + a1 * t + a2 * t**2 + a3 * t**3
    phi_dot = a1 + 2 * a2 * t + 3 * a3 * t**2
    phi_ddot = 2 * a2 + 6 * a3 * t
    return phi, phi_dot, phi_ddot


@settings(max_examples=200, deadline=None)
@given(a0=vectors(6.0), a1=vectors(2.0), a2=vectors(2.0), a3=vectors(2.0),
       t0=st.floats(-1.0, 1.0, **finite))
@example(a0=np.zeros(3), a1=np.array([0.3, -0.1, 0.2]), a2=np.array([0.0, 0.5, 0.0]),
         a3=np.array([0.1, 0.0, -0.2]), t0=0.0)                          # through zero angle
@example(a0=2.0 * AXIS, a1=np.array([0.3, -0.1, 0.2]), a2=np.zeros(3), a3=np.zeros(3),
         t0=0.0)                                                         # on the series switch
@example(a0=PI * X, a1=np.array([0.0, 1.0, 0.5]), a2=np.array([0.2, 0.0, 0.0]),
         a3=np.zeros(3), t0=0.0)                                         # at pi
@example(a0=1e-9 * AXIS, a1=AXIS, a2=np.zeros(3), a3=np.zeros(3), t0=0.0)  # 1e-9 rad
def test_accel_is_time_derivative_of_rate(a0, a1, a2, a3, t0):
    """``g(phi, phi_dot, phi_ddot) == d/dt f(phi(t), phi_dot(t))`` along a cubic ``phi(t)``.

    Five-point central difference, ``h = 1e-3``: truncation ``h^4 |f^(5)|/30`` and round-off
    ``~ eps |f| / h`` are both far below the tolerance, which is relative to the size of the
    terms (f, g are bounded by polynomials in |phi|, |phi_dot|, |phi_ddot|).
    """
    coeffs = (a0, a1, a2, a3)
    h = 1e-3

    def f_at(t):
        phi, phi_dot, _ = _cubic(coeffs, t)
        return rate_from_rotvec(phi, phi_dot)

    fd = (-f_at(t0 + 2 * h) + 8 * f_at(t0 + h) - 8 * f_at(t0 - h) + f_at(t0 - 2 * h)) / (12 * h)
    phi, phi_dot, phi_ddot = _cubic(coeffs, t0)
    g = accel_from_rotvec(phi, phi_dot, phi_ddot)
    size = 1.0 + np.linalg.norm(phi_ddot) + np.linalg.norm(phi_dot) * (
        1.0 + np.linalg.norm(phi_dot)) * (1.0 + np.linalg.norm(phi))
    size *= 1.0 + np.linalg.norm(a3) + np.linalg.norm(a2) + np.linalg.norm(a1) ** 2
    assert np.linalg.norm(g - fd) <= 1e-8 * size


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1.999999, 2.0, 2.000001, PI, 2 * PI])
def test_accel_consistent_at_named_angles(angle):
    """Named edge cases of the above, with a non-trivial phi_dot off the axis."""
    a0 = angle * AXIS
    a1 = np.array([0.2, -0.4, 0.1])
    a2 = np.array([0.05, 0.0, -0.03])
    test_accel_is_time_derivative_of_rate.hypothesis.inner_test(a0, a1, a2, np.zeros(3), 0.0)
