"""Tests of solvers.optimal_control.convex: the least-curvature audit (Eqs 49-51) and the linearised QP.

Reference values and where they come from:

* natural cubic spline curvature: scipy ``CubicSpline(bc_type='natural')``, its second
  derivative squared integrated exactly (2-point Gauss-Legendre per piece; the integrand is a
  quadratic);
* the single cubic: the paper's Lagrange basis Eqs 11-14 evaluated directly, same exact
  quadrature; independent of the module's ``Polynomial.fit`` path;
* minimum torque of a rest-to-rest eigen-axis slew of a spherical body: analytic,
  ``J* = 12 I^2 Phi^2 / T^3`` (continuous) and ``J*/(1 - 1/N^2)`` for N zero-order-hold
  intervals (analytic: the optimal held torque is linear in the interval midpoints s_k and
  ``h sum (s_k - T/2)^2 = T^3 (1 - 1/N^2) / 12``).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

pytest.importorskip("cvxpy")

from benchmark.cases.casefile import load_case, resolve_case  # noqa: E402
from solvers.core.attitude import (  # noqa: E402
    eigen_angle, quat_from_rotvec, quat_multiply, rotvec_rate_from_rate,
)
from solvers.core.case import Case  # noqa: E402
from solvers.optimal_control.convex import control_points, curvature_audit, linearised_min_torque  # noqa: E402

def paper_case(n):
    """Paper case ``n`` (1-3) from its one definition, ``cases/paper-<n>.toml``."""
    return load_case(resolve_case(f"paper-{n}"))


def spherical_rest_case(n_samples=10, angle_deg=100.0, inertia=100.0, duration=60.0):
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    qT = quat_from_rotvec(np.radians(angle_deg) * axis)
    return Case.build("spherical-rest", [inertia] * 3, duration, duration / n_samples,
                      [0, 0, 0, 1], np.zeros(3), qT, wT=np.zeros(3))


def _exact_square_integral(f2, a, b):
    """int_a^b f2(t)^2 dt for f2 linear on [a, b]: 2-point Gauss-Legendre is exact."""
    x, w = np.polynomial.legendre.leggauss(2)
    t = 0.5 * (b - a) * (x + 1.0) + a
    return 0.5 * (b - a) * np.sum(w[:, None] * np.atleast_2d(f2(t)).reshape(2, -1) ** 2, axis=0)


def natural_spline_curvature(times, values):
    """Reference: scipy CubicSpline natural, int s''(t)^2 over the whole span."""
    s2 = CubicSpline(times, values, bc_type="natural").derivative(2)
    return sum(_exact_square_integral(s2, a, b) for a, b in zip(times[:-1], times[1:]))


def lagrange_cubic_curvature(case, values, a, b):
    """Reference: Eqs 11-14 basis (paper), second derivatives by hand, exact quadrature."""
    T, dt = case.duration, case.sample_period
    d_m = dt * (T + dt) * (T + 2 * dt)
    d_0 = T * dt * (T + dt)
    # second derivatives of the basis cubics of Eqs 11-14 (each is c * (t - r1)(t - r2)(t - r3),
    # whose second derivative is c * (6 t - 2 (r1 + r2 + r3)))
    basis = [(-1.0 / d_m, 0.0 + T + T + dt), (1.0 / d_0, T + T + dt - dt),
             (-1.0 / d_0, 0.0 - dt + T + dt), (1.0 / d_m, 0.0 + T - dt)]

    def phi2(t):
        t = np.asarray(t, dtype=float)[..., None]
        return sum(c * (6 * t - 2 * r) * values[j] for j, (c, r) in enumerate(basis))

    return _exact_square_integral(phi2, a, b)


# ------------------------------------------------------------------------------------ audit
def test_control_points_reproduce_the_attitudes():
    case = paper_case(2)
    times, pts = control_points(case)
    np.testing.assert_array_equal(times, [-1.0, 0.0, 180.0, 181.0])
    np.testing.assert_array_equal(pts[1], np.zeros(3))
    for phi, q in zip(pts[[0, 2, 3]], [case.q_before, case.qT, case.qT_next]):
        assert eigen_angle(quat_multiply(case.q0, quat_from_rotvec(phi)), q) < 1e-12
    # phi_+ continues phi_T, no branch flip: phi_+ - phi_T ~ dt J_r(phi_T)^-1 wT (first order)
    step = case.sample_period * rotvec_rate_from_rate(pts[2], case.wT)
    assert np.linalg.norm(pts[3] - pts[2] - step) < 0.05 * np.linalg.norm(step)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_single_cubic_curvature_matches_paper_basis(n):
    case = paper_case(n)
    r = curvature_audit(case, n_grid=2)
    T, dt = case.duration, case.sample_period
    ref = lagrange_cubic_curvature(case, r["points"], -dt, T + dt)
    np.testing.assert_allclose(r["J_cubic"], ref, rtol=1e-9)
    ref_0T = lagrange_cubic_curvature(case, r["points"], 0.0, T)
    np.testing.assert_allclose(r["J_cubic_0T"], ref_0T, rtol=1e-9)


def test_audit_converges_to_natural_spline():
    case = paper_case(1)
    _, pts = control_points(case)
    ref = natural_spline_curvature(np.array([-1.0, 0.0, 180.0, 181.0]), pts)  # scipy natural
    errors = []
    for n_grid in (5, 10, 20):
        r = curvature_audit(case, n_grid=n_grid)
        np.testing.assert_allclose(r["J_spline"], ref, rtol=1e-10)
        errors.append(np.abs(r["J_min"] / ref - 1.0))
    errors = np.array(errors)
    # second-order convergence: each halving of h divides the error by ~4
    assert np.all(errors[1:] < errors[:-1] / 3.5)
    assert np.all(errors[-1] < 2e-5)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_cubic_is_not_the_minimiser(n):
    """With only point constraints the minimiser is the natural spline: ratio <= 1."""
    r = curvature_audit(paper_case(n), n_grid=10)
    ref = natural_spline_curvature(r["times"], r["points"])  # scipy natural
    assert np.all(r["J_min"] <= r["J_cubic"])
    assert np.all(ref < r["J_cubic"])
    assert np.all(r["ratio"] < 1.0) and r["ratio_total"] < 1.0
    # The ratio itself against the independent reference: the natural spline's curvature
    # (scipy) over the cubic's. The tolerance is the discretisation error of the module's
    # minimiser at n_grid = 10, which test_audit_converges_to_natural_spline bounds: second
    # order, |J_min / J_spline - 1| <= 6e-5 on these cases (observed 2e-5 .. 5.4e-5), so 1e-4.
    # The reference ratios are 0.989 .. 0.996: the single cubic is within 1.2 % of the minimum.
    np.testing.assert_allclose(r["ratio"], ref / r["J_cubic"], rtol=1e-4)


def test_zero_to_T_problem_is_degenerate():
    """Eq 49 over [0, T] with the four point constraints has infimum 0 (a line inside)."""
    r = curvature_audit(paper_case(2), n_grid=4)
    assert np.all(r["J_min_0T"] < 1e-12 * r["J_cubic_0T"])


def test_audit_rejects_bad_grid():
    with pytest.raises(ValueError):
        curvature_audit(paper_case(1), n_grid=0)


# ------------------------------------------------------------------------- linearised QP
def test_rest_to_rest_spherical_matches_analytic():
    case = spherical_rest_case()
    inertia, T, Phi = 100.0, case.duration, case.slew_angle
    J_star = 12 * inertia**2 * Phi**2 / T**3  # analytic, continuous optimum
    errors = []
    for n_nodes in (11, 41, 161):
        N = n_nodes - 1
        sol = linearised_min_torque(case, n_nodes=n_nodes)
        # analytic optimum of the zero-order-hold discretisation
        np.testing.assert_allclose(sol["J"], J_star / (1 - 1 / N**2), rtol=1e-7)
        # eigen-axis motion: gyroscopic and kinematic terms vanish, full cost = linear cost
        np.testing.assert_allclose(sol["J_full"], sol["J"], rtol=1e-7)
        axis = case.qT[:3] / np.linalg.norm(case.qT[:3])
        off_axis = sol["phi"] - np.outer(sol["phi"] @ axis, axis)
        assert np.max(np.abs(off_axis)) < 1e-8
        errors.append(sol["J"] / J_star - 1.0)
    errors = np.array(errors)
    assert np.all(errors[1:] < errors[:-1] / 15.0)  # O(1/N^2): x4 nodes -> /16
    assert errors[-1] < 1e-4


def test_rest_to_rest_trajectory_is_the_cubic():
    """Node values approach the analytic cubic Phi (3 s^2 - 2 s^3), s = t/T."""
    case = spherical_rest_case()
    sol = linearised_min_torque(case, n_nodes=201)
    s = sol["t"] / case.duration
    angle = np.linalg.norm(sol["phi"], axis=1)
    cubic = case.slew_angle * (3 * s**2 - 2 * s**3)  # analytic
    assert np.max(np.abs(angle - cubic)) < 1e-4 * case.slew_angle


@pytest.mark.parametrize("n", [1, 2, 3])
def test_boundary_conditions_are_met_exactly(n):
    case = paper_case(n)
    sol = linearised_min_torque(case, n_nodes=41)
    assert sol["q"].shape == (41, 4) and sol["w"].shape == (41, 3) and sol["M"].shape == (40, 3)
    assert eigen_angle(sol["q"][0], case.q0) < 1e-12
    assert eigen_angle(sol["q"][-1], case.qT) < 1e-9
    np.testing.assert_allclose(sol["w"][0], case.w0, atol=1e-12)
    np.testing.assert_allclose(sol["w"][-1], case.wT, atol=1e-10)
    np.testing.assert_allclose(np.linalg.norm(sol["q"], axis=1), 1.0, atol=1e-14)
    # continuous sign: no jump between neighbouring quaternions
    assert np.min(np.sum(sol["q"][1:] * sol["q"][:-1], axis=1)) > 0.9


def test_small_angle_terminal_rate_misses_wT():
    case = paper_case(2)
    sol = linearised_min_torque(case, n_nodes=21, terminal_rate="small_angle")
    np.testing.assert_allclose(sol["phi_dot"][-1], case.wT, atol=1e-10)
    assert np.linalg.norm(sol["w"][-1] - case.wT) > np.radians(1.0)


def test_linearised_rejects_unknown_terminal_rate():
    with pytest.raises(ValueError, match="jacobian"):
        linearised_min_torque(paper_case(1), terminal_rate="exact")
