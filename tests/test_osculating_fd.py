"""``osculating-fd``: the rate estimator against torque-free coasts, and the law end to end.

References: a spherical body coasts at a constant body rate, ``q(t) = q0 (x) exp(w t)``
(analytic); an asymmetric body's coast comes from this file's own DOP853 integration of Euler's
equations and the quaternion kinematics at rtol 1e-13 (shares no code with solvers/).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from solvers.core.case import Case
from solvers.laws.osculating_fd import rate_from_attitudes
from solvers.simulators.batch import simulate_batch
from solvers.simulators.simulate import SimulationOptions, simulate


def _spherical_coast(w, times):
    q0 = Rotation.from_rotvec([0.3, -0.2, 0.5])
    # body rate w constant: R(t) = R0 exp([w t]x), i.e. q(t) = q0 (x) exp(w t), [x, y, z, w]
    return np.array([(q0 * Rotation.from_rotvec(w * t)).as_quat() for t in times])


INERTIA = np.array([1200.0, 900.0, 500.0])
W0 = np.radians([2.0, 6.0, -3.0])  # not about a principal axis: the rate changes along the coast


def _asymmetric_coast(times):
    """(q (len, 4), w (len, 3)) of the torque-free asymmetric body, own integration."""

    def rhs(_t, y):
        q, w = y[:4], y[4:]
        x, yv, z, s = q
        wx, wy, wz = w
        q_dot = 0.5 * np.array([s * wx + yv * wz - z * wy, s * wy + z * wx - x * wz,
                                s * wz + x * wy - yv * wx, -(x * wx + yv * wy + z * wz)])
        Iw = INERTIA * w
        return np.concatenate([q_dot, -np.cross(w, Iw) / INERTIA])

    y0 = np.concatenate([Rotation.from_rotvec([0.1, 0.4, -0.3]).as_quat(), W0])
    sol = solve_ivp(rhs, (times[0], times[-1]), y0, method="DOP853", rtol=1e-13, atol=1e-15,
                    dense_output=True)
    y = sol.sol(times)
    return (y[:4] / np.linalg.norm(y[:4], axis=0)).T, y[4:].T


@pytest.mark.parametrize("order", [1, 2])
def test_spherical_coast_rate_is_exact(order):
    w = np.radians([3.0, -20.0, 7.0])
    for dt in (0.1, 1.0, 3.0):  # 3 s at 21 deg/s: 63 deg per sample, still exact
        q = _spherical_coast(w, np.arange(order + 1) * dt)
        assert np.max(np.abs(rate_from_attitudes(q, dt, order) - w)) < 1e-14 / dt + 1e-15


def _errors(order, against_half_step=False):
    t_k = 10.0
    out = []
    for dt in (0.4, 0.2, 0.1, 0.05):
        times = t_k - dt * np.arange(order, -1, -1)
        q, w = _asymmetric_coast(np.concatenate([[0.0], times, [t_k - dt / 2]]))
        estimate = rate_from_attitudes(q[1:-1], dt, order)
        target = w[-1] if against_half_step else w[-2]
        out.append(np.linalg.norm(estimate - target))
    return np.array(out)


@pytest.mark.parametrize("order, expected", [(1, 1.0), (2, 2.0)])
def test_asymmetric_coast_error_falls_with_the_stated_order(order, expected):
    errors = _errors(order)
    measured = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(measured - expected) < 0.15), measured
    assert errors[0] < 0.05 * np.linalg.norm(W0)  # and the estimate is a rate estimate at all


def test_first_order_estimates_the_rate_half_a_sample_earlier():
    """The lag: the first-order difference is the rate at t_k - dt/2 to O(dt^2)."""
    errors = _errors(1, against_half_step=True)
    measured = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(measured - 2.0) < 0.15), measured


def test_law_converges_to_the_osculating_law_as_dt_shrinks(paper_cases):
    """Fed exact rates the law would be Eq 1 sampled every dt; with estimated rates it still
    approaches the continuous osculating law (true rate) as dt shrinks."""
    case = paper_cases["paper-1"].with_changes(duration=60.0)
    osc = simulate(case, "osculating").J_M
    gaps = []
    for dt in (2.0, 1.0, 0.5):
        r = simulate_batch([case.with_sample_period(dt)], "osculating-fd")[0]
        assert r.status == "ok"
        gaps.append(abs(r.J_M - osc) / osc)
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[-1] < 1e-3


def test_the_law_is_attitude_only_and_near_optimal_on_the_analytic_sphere():
    """The simulator hands the law no rate (``w_measured is None`` at every update) and the
    options are recorded; on the analytic rest-to-rest sphere it stays within 3 % of J*."""
    case = Case.build("rest", [100.0] * 3, 20.0, 1.0, [0, 0, 0, 1.0], np.zeros(3),
                      Rotation.from_rotvec([0.0, 0.0, 1.0]).as_quat(), wT=np.zeros(3))
    from solvers.laws import get_law

    law_cls = get_law("osculating-fd")
    assert law_cls.uses_rate is False and law_cls.prior_samples == 2
    seen = []

    class Spy(law_cls):
        def update(self, t, q_measured, w_measured=None):
            seen.append(w_measured)
            return super().update(t, q_measured, w_measured)

    result = simulate(case, Spy(case))
    assert result.status == "ok" and result.options["order"] == 2
    assert seen and all(w is None for w in seen)
    # J* = 12 I^2 phi^2 / T^3 (analytic; the eigen-axis cubic, which the osculating law with
    # the true rate follows exactly). The estimator's O(dt^2) error, -(dt^2 / 3) phi''' (here
    # 5e-4 rad/s), costs a little: measured J_M 1.6 % above J* and 0.037 deg left at T (the
    # body keeps the rate error of the last update through the last sample period)
    optimum = 12 * 100.0**2 * 1.0**2 / 20.0**3
    assert optimum < result.J_M < 1.03 * optimum
    assert result.err_T_deg < 0.1


def test_per_case_noise_seeds_give_the_reference_draws():
    """Many noise draws of one case as one batch: case i with seed s_i is the reference run
    with seed s_i."""
    case = Case.build("rest", [100.0] * 3, 10.0, 1.0, [0, 0, 0, 1.0], np.zeros(3),
                      Rotation.from_rotvec([0.0, 0.5, 1.0]).as_quat(), wT=np.zeros(3))
    options = SimulationOptions(noise_arcsec=30.0)
    seeds = [3, 4, 5]
    batched = simulate_batch([case] * 3, "osculating-fd", options, seeds=seeds)
    for seed, b in zip(seeds, batched):
        ref = simulate(case, "osculating-fd",
                       SimulationOptions(noise_arcsec=30.0, seed=seed))
        assert b.J_M == pytest.approx(ref.J_M, rel=1e-8)
    assert len({round(b.J_M, 12) for b in batched}) == 3


@pytest.mark.parametrize("order, factor", [(1, np.sqrt(2.0)), (2, np.sqrt(26.0) / 2.0)])
def test_noise_gain_of_the_estimator_is_as_stated(order, factor):
    """A body at rest seen through independent attitude noise sigma per axis: the estimate's
    standard deviation per axis is factor * sigma / dt (derivation in the module docstring),
    checked by Monte Carlo (20,000 draws: 1 % sampling error on a standard deviation)."""
    rng = np.random.default_rng(1)
    sigma, dt, draws = 1e-4, 0.5, 20000
    noise = Rotation.from_rotvec(rng.normal(0.0, sigma, size=(draws * (order + 1), 3)))
    q = (Rotation.from_rotvec([0.2, 0.1, -0.4]) * noise).as_quat().reshape(draws, order + 1, 4)
    estimate = rate_from_attitudes(q, dt, order)
    assert np.std(estimate, axis=0) == pytest.approx(np.full(3, factor * sigma / dt), rel=0.03)
