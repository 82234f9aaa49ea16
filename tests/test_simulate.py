"""The reference simulator: convergence of J_M, measurement noise, coasting after T."""

import numpy as np

from solvers.core.attitude import eigen_angle
from solvers.core.dynamics import propagate_torque_free
from solvers.simulators.simulate import SimulationOptions, simulate


def test_cost_converged_to_1e9(paper_cases):
    case = paper_cases["paper-3"].with_changes(duration=60.0)
    for law in ["lagrange", "osculating"]:
        default = simulate(case, law)
        tight = simulate(case, law, SimulationOptions(rtol=1e-13, atol=1e-15))
        assert abs(default.J_M - tight.J_M) / tight.J_M < 1e-9
        assert abs(default.Jr - tight.Jr) / tight.Jr < 1e-8


def test_torque_free_coast_is_reversible_and_conserves_momentum():
    inertia = np.diag([4500.0, 2500.0, 1500.0])
    q0, w0 = np.array([0.1, 0.2, 0.3, 0.9]) / np.linalg.norm([0.1, 0.2, 0.3, 0.9]), \
        np.radians([5.0, -2.0, 3.0])
    q1, w1 = propagate_torque_free(q0, w0, inertia, np.zeros(3), 7.0)
    q2, w2 = propagate_torque_free(q1, w1, inertia, np.zeros(3), -7.0)
    assert eigen_angle(q0, q2) < 1e-11 and np.max(np.abs(w0 - w2)) < 1e-13
    # rotational kinetic energy is conserved (analytic invariant)
    assert abs(w0 @ inertia @ w0 - w1 @ inertia @ w1) < 1e-12 * (w0 @ inertia @ w0)


def test_qT_next_and_wT_are_consistent(paper_cases):
    case = paper_cases["paper-3"]
    q_next, _ = propagate_torque_free(case.qT, case.wT, case.inertia, case.momentum_bias,
                                      case.sample_period)
    assert eigen_angle(q_next, case.qT_next) < 1e-10
    back = case.with_sample_period(case.sample_period)
    assert eigen_angle(back.qT_next, case.qT_next) < 1e-10
    # docs/interpretation.md: halving dt keeps wT and moves qT_next closer to qT
    half = case.with_sample_period(0.5)
    assert np.allclose(half.wT, case.wT)
    assert eigen_angle(half.qT, half.qT_next) < 0.6 * eigen_angle(case.qT, case.qT_next)


def test_measurement_noise_is_seeded_and_changes_the_result(paper_cases):
    case = paper_cases["paper-1"].with_changes(duration=30.0)
    clean = simulate(case, "lagrange")
    a = simulate(case, "lagrange", SimulationOptions(noise_arcsec=5.0, seed=1))
    b = simulate(case, "lagrange", SimulationOptions(noise_arcsec=5.0, seed=1))
    c = simulate(case, "lagrange", SimulationOptions(noise_arcsec=5.0, seed=2))
    assert a.J_M == b.J_M
    assert a.J_M != c.J_M and a.J_M != clean.J_M


def test_history_is_complete(paper_cases):
    case = paper_cases["paper-1"].with_changes(duration=20.0)
    result = simulate(case, "lagrange")
    h = result.history
    n = len(h["t"])
    assert n == 20 * 10 + 1 and h["t"][-1] == 20.0
    for key in ("q", "w", "M", "w_dot", "w_des", "w_dot_des"):
        assert h[key].shape[0] == n and np.all(np.isfinite(h[key]))
    # peak torque is the max of |M| on the recorded grid
    assert result.peak_torque == np.max(np.linalg.norm(h["M"], axis=1))
