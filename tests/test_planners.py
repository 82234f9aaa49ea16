"""The planning contenders: ``tvlqr`` (plan, then track) and ``nmpc`` (receding-horizon re-plans).

References and where they come from:

* J* is the certified minimum-torque optimum of the case
  (:func:`solvers.optimal_control.optimum.solve_optimum`, default options), solved once per
  case in this module (:func:`optimum_once`, which the laws are made to call as well);
* the linearisation of the tracking error (:func:`solvers.planners.tvlqr.error_dynamics`) is checked
  against finite differences of the nonlinear error dynamics, written here from first
  principles: quaternions propagated exactly for a constant rate over a short time, Euler's
  equation with bias (:func:`solvers.core.dynamics.angular_acceleration`);
* the requirements of the planners: noise-free with the exact model, ``|gap| <= 0.1 %`` and a
  terminal error ``<= 1e-3 deg``; under a box limit, within 0.01 deg with
  ``saturated_fraction < 2 %``.

The default tests use paper case 3 (tvlqr, both simulators), a 40 s slew of an asymmetric
body (nmpc; both laws under noise) and a 30 s box-limited small satellite (nmpc). Every paper
case for both laws on both simulators is ``slow``.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("casadi")

from solvers.core.attitude import quat_from_rotvec, quat_multiply, rotvec_from_quat  # noqa: E402
from solvers.core.case import Case  # noqa: E402
from solvers.core.dynamics import angular_acceleration  # noqa: E402
from solvers.laws import resolve_law  # noqa: E402
from solvers.planners.tvlqr import error_dynamics, tracking_error  # noqa: E402
from solvers.simulators.batch import simulate_batch  # noqa: E402
from solvers.simulators.loop import SimulationOptions  # noqa: E402
from solvers.simulators.simulate import simulate  # noqa: E402

GAP_TOL = 1e-3  # |J_M - J*| / J*, the requirement
ERR_TOL_DEG = 1e-3  # terminal attitude error, the requirement
SIM_RTOL = 1e-8  # adaptive against fixed-step J_M

_OPTIMA: dict = {}


@pytest.fixture
def optimum_once(monkeypatch):
    """Solve each case's optimum once in this module; the laws' constructors get the same one.

    The planners call :func:`solvers.optimal_control.optimum.solve_optimum` when they are
    constructed (each simulator constructs its own law); the certified optimum of a case does
    not change, so the module solves it once. Returns ``optimum(case)``.
    """
    import solvers.optimal_control.optimum as optimum

    solve = optimum.solve_optimum

    def once(case, options=None, warm_starts=None, terminal=None):
        if options is not None or warm_starts or terminal is not None:
            return solve(case, options, warm_starts=warm_starts, terminal=terminal)
        if case.sha256 not in _OPTIMA:
            _OPTIMA[case.sha256] = solve(case)
        return _OPTIMA[case.sha256]

    monkeypatch.setattr(optimum, "solve_optimum", once)
    return once


def short_case():
    """A 40 s slew of an asymmetric body, moving at both ends (100 deg, dt = 1 s)."""
    return Case.build("short", [40.0, 55.0, 70.0], 40.0, 1.0, [0, 0, 0, 1.0],
                      np.radians([1.0, -0.5, 0.8]),
                      quat_from_rotvec(np.array([2.0, 1.0, -2.0]) / 3 * np.radians(100)),
                      wT=np.radians([0.0, 0.3, 0.0]))


def box_limited_case():
    """A small satellite (0.05, 0.06, 0.04 kg m^2), rest to rest 90 deg in 30 s (dt = 1 s)
    under ``|M_i| <= 3e-4 N m``: the unbounded optimum peaks at 4.1e-4 N m about y and
    3.2e-4 N m about z, so the bound is active on two axes."""
    axis = np.array([1.0, -2.0, 2.0]) / 3
    return Case.build("smallsat-box", [0.05, 0.06, 0.04], 30.0, 1.0, [0, 0, 0, 1.0],
                      np.zeros(3), quat_from_rotvec(axis * np.radians(90)), wT=np.zeros(3),
                      max_torque=[3e-4, 3e-4, 3e-4])


def gap(result, J_star):
    return (result.J_M - J_star) / J_star


# ---------------------------------------------------------------------------------------------
# The linearisation
# ---------------------------------------------------------------------------------------------
def _error_rate(inertia, inertia_inv, bias, q_ref, w_ref, M_ref, delta, dM, s=1e-3):
    """d/dt of the error state at ``q = q_ref (x) exp(dtheta)``, ``w = w_ref + dw`` under
    ``M_ref + dM``, the reference obeying the same model: the attitude part by a fourth-order
    central difference in time of ``rotvec(q_ref(t)^-1 (x) q(t))`` with both quaternions
    propagated exactly for their constant rates (``q(t + s) = q (x) exp(w s)``, whose first
    derivative is the kinematics' ``1/2 q (x) [w, 0]``), the rate part from Euler's
    equation."""
    q = quat_multiply(q_ref, quat_from_rotvec(delta[:3]))
    w = w_ref + delta[3:]

    def err(h):
        qa = quat_multiply(q, quat_from_rotvec(w * h))
        qr = quat_multiply(q_ref, quat_from_rotvec(w_ref * h))
        return tracking_error(qr, w_ref, qa, w)[:3]

    dtheta = (-err(2 * s) + 8 * err(s) - 8 * err(-s) + err(-2 * s)) / (12 * s)
    dw = (angular_acceleration(inertia, inertia_inv, bias, w, M_ref + dM)
          - angular_acceleration(inertia, inertia_inv, bias, w_ref, M_ref))
    return np.concatenate([dtheta, dw])


def test_error_dynamics_match_finite_differences_of_the_nonlinear_error():
    rng = np.random.default_rng(5)
    inertia = np.array([[40.0, 2.0, -1.5], [2.0, 55.0, 3.0], [-1.5, 3.0, 70.0]])
    inertia_inv = np.linalg.inv(inertia)
    bias = np.array([1.5, -2.0, 4.0])
    for _ in range(4):
        q_ref = quat_from_rotvec(rng.normal(size=3))
        w_ref = rng.normal(scale=0.3, size=3)
        M_ref = rng.normal(scale=2.0, size=3)
        A, B = error_dynamics(inertia, inertia_inv, bias, w_ref)
        h = 1e-5
        A_fd, B_fd = np.zeros((6, 6)), np.zeros((6, 3))
        for j in range(6):
            e = np.zeros(6)
            e[j] = h
            A_fd[:, j] = (_error_rate(inertia, inertia_inv, bias, q_ref, w_ref, M_ref, e,
                                      np.zeros(3))
                          - _error_rate(inertia, inertia_inv, bias, q_ref, w_ref, M_ref, -e,
                                        np.zeros(3))) / (2 * h)
        for j in range(3):
            e = np.zeros(3)
            e[j] = h
            B_fd[:, j] = (_error_rate(inertia, inertia_inv, bias, q_ref, w_ref, M_ref,
                                      np.zeros(6), e)
                          - _error_rate(inertia, inertia_inv, bias, q_ref, w_ref, M_ref,
                                        np.zeros(6), -e)) / (2 * h)
        assert np.max(np.abs(A - A_fd)) < 1e-7, np.max(np.abs(A - A_fd))
        assert np.max(np.abs(B - B_fd)) < 1e-9
        # and the error dynamics vanish on the reference
        zero = _error_rate(inertia, inertia_inv, bias, q_ref, w_ref, M_ref, np.zeros(6),
                           np.zeros(3))
        assert np.max(np.abs(zero)) < 1e-12


def test_error_dynamics_are_vectorised_over_reference_rates():
    inertia = np.diag([4500.0, 2500.0, 1500.0])
    w = np.random.default_rng(1).normal(size=(5, 3))
    A, B = error_dynamics(inertia, np.linalg.inv(inertia), np.zeros(3), w)
    assert A.shape == (5, 6, 6) and B.shape == (6, 3)
    for i in range(5):
        assert np.array_equal(A[i], error_dynamics(inertia, np.linalg.inv(inertia),
                                                   np.zeros(3), w[i])[0])


# ---------------------------------------------------------------------------------------------
# The plan: the optimum's collocation polynomials
# ---------------------------------------------------------------------------------------------
def test_collocation_plan_is_the_optimums_polynomials(optimum_once):
    from solvers.optimal_control.collocation_plan import CollocationPlan

    case = short_case()
    opt = optimum_once(case)
    assert opt.status == "certified", opt.message
    plan = CollocationPlan.from_optimum(opt)
    traj = opt.trajectory
    t = np.asarray(traj["t"])
    inside = np.ones(t.size, dtype=bool)
    inside[::10 * plan.degree] = False  # mesh points: the torque jumps there (right-continuous)
    M_scale = np.max(np.abs(traj["M"]))
    assert np.max(np.abs(plan.torque(t)[inside] - traj["M"][inside])) < 1e-12 * M_scale
    assert np.max(np.abs(plan.rate(t) - traj["w"])) < 1e-13
    assert np.max(np.abs(plan.attitude(t) - traj["q"])) < 1e-8  # samples normalised
    # between the samples: the polynomials satisfy Euler's equation to the collocation error
    tt = np.linspace(0.0, case.duration, 4001)
    euler = angular_acceleration(case.inertia, case.inertia_inv, case.momentum_bias,
                                 plan.rate(tt), plan.torque(tt))
    assert np.max(np.abs(plan.rate_derivative(tt) - euler)) < 1e-5 * np.max(np.abs(euler))
    # one time and many give the same numbers
    assert np.array_equal(plan.torque(12.3)[0], plan.torque(np.array([12.3, 1.0]))[0])


# ---------------------------------------------------------------------------------------------
# tvlqr
# ---------------------------------------------------------------------------------------------
def _check_tracking(case, J_star, law, **options):
    ref = simulate(case, law, **options)
    batch, = simulate_batch([case], law, **options)
    for r in (ref, batch):
        assert r.status == "ok", r.message
        assert abs(gap(r, J_star)) <= GAP_TOL, gap(r, J_star)
        assert r.err_T_deg <= ERR_TOL_DEG, r.err_T_deg
    assert abs(batch.J_M - ref.J_M) <= SIM_RTOL * ref.J_M
    return ref, batch


def test_tvlqr_tracks_the_optimum_of_paper_3_on_both_simulators(paper_cases, optimum_once):
    case = paper_cases["paper-3"]
    opt = optimum_once(case)
    ref, batch = _check_tracking(case, opt.J, "tvlqr")
    # far inside the requirement: the feedback only corrects the collocation error
    assert abs(gap(ref, opt.J)) < 1e-6 and ref.err_T_deg < 1e-5
    assert ref.cpu_per_update_s is not None and ref.cpu_setup_s is not None
    assert ref.options["tolerance"] == 0.01 and "w_des" in ref.history


def test_tvlqr_gain_is_the_riccati_solution(optimum_once):
    from scipy.linalg import solve_continuous_are

    from solvers.planners.tvlqr import TVLQRLaw, bryson_weights

    case = short_case()
    law = TVLQRLaw(case)
    opt, plan = law.optima[0], law.plans[0]
    theta_max, w_max, M_max = bryson_weights(case, opt.J, law.tolerance)
    Q = np.diag(np.concatenate([np.full(3, theta_max**-2), np.full(3, w_max**-2)]))
    R = np.eye(3) / M_max**2
    T = case.duration
    A, B = error_dynamics(case.inertia, case.inertia_inv, case.momentum_bias, plan.rate(T)[0])
    P = solve_continuous_are(A, B, Q, R)
    K = np.linalg.solve(R, B.T @ P)
    assert np.allclose(law.gain(0, T), K, rtol=1e-6, atol=1e-9 * np.max(np.abs(K)))
    # the backward solution differs from the end value where the reference rate differs
    assert not np.allclose(law.gain(0, 0.0), K, rtol=1e-3)
    # the closed loop about the reference is stable at every update time
    for t in np.arange(0.0, T, 5.0):
        A_t, _ = error_dynamics(case.inertia, case.inertia_inv, case.momentum_bias,
                                plan.rate(t)[0])
        assert np.max(np.linalg.eigvals(A_t - B @ law.gain(0, t)).real) < 0


def test_tvlqr_without_a_certified_optimum_is_not_applicable(monkeypatch):
    import solvers.optimal_control.optimum as optimum

    failed = optimum.OptimumResult("infeasible", "the duration is shorter than the minimum "
                                   "time", float("nan"), None, 0, 0, 0.0, [], {}, None, {})
    monkeypatch.setattr(optimum, "solve_optimum", lambda case, options=None, **kw: failed)
    result = simulate(short_case(), "tvlqr")
    assert result.status == "not_applicable"
    assert result.message == ("no certified plan to track: the optimum is infeasible (the "
                              "duration is shorter than the minimum time)")
    assert result.J_M is None


# ---------------------------------------------------------------------------------------------
# nmpc
# ---------------------------------------------------------------------------------------------
def test_nmpc_on_a_short_slew_is_the_optimum(optimum_once):
    from solvers.planners.nmpc import NMPCLaw

    case = short_case()
    opt = optimum_once(case)
    law = NMPCLaw(case)
    result = simulate(case, law)
    assert result.status == "ok", result.message
    assert abs(gap(result, opt.J)) <= GAP_TOL and result.err_T_deg <= ERR_TOL_DEG
    assert abs(gap(result, opt.J)) < 1e-8  # the plans are executed exactly
    # re-planned at every sample until min_horizon (5 s) before T, every re-solve warm
    assert len(law.solves[0]) == int(case.duration - law.min_horizon) + 1
    assert law.failed_solves[0] == 0
    iterations = [s.iterations for s in law.solves[0]]
    assert np.median(iterations) <= 4, iterations
    batch, = simulate_batch([case], "nmpc")
    assert batch.status == "ok" and abs(batch.J_M - result.J_M) <= 1e-8 * result.J_M


def test_nmpc_with_a_box_limit_plans_under_the_bound():
    from solvers.planners.nmpc import NMPCLaw

    case = box_limited_case()
    law = NMPCLaw(case)
    result = simulate(case, law)
    assert result.status == "ok", result.message
    assert result.err_T_deg <= 0.01
    assert result.saturated_fraction < 0.02
    assert result.peak_torque <= np.linalg.norm(case.actuator.box_bound) * (1 + 1e-12)
    assert law.failed_solves[0] == 0, law.last_failure
    # the plans themselves keep the bound (the law's projection onto it changes ~nothing):
    # the last plan, on a fine grid
    plan = law.plan(0)
    t = np.linspace(plan.t0, case.duration, 20001)
    assert np.max(np.abs(plan.torque(t))) <= 3e-4 * (1 + 1e-6)
    # and the bound is active: without it the optimum peaks above it
    assert np.max(np.abs(result.history["M"])) >= 3e-4 * (1 - 1e-9)


def test_nmpc_without_a_first_plan_is_not_applicable():
    # 180 deg in 2 s under |M_i| <= 1 N m: below the minimum time (3.243 s, Bilimoria and Wie)
    case = Case.build("too-short", [1.0, 1.0, 1.0], 2.0, 0.1, [0, 0, 0, 1.0], np.zeros(3),
                      [1.0, 0, 0, 0], wT=np.zeros(3), max_torque=[1.0, 1.0, 1.0])
    result = simulate(case, "nmpc", intervals=3)  # a coarse mesh: infeasible is found fast
    assert result.status == "not_applicable"
    assert result.message.startswith("no first plan: no start of the minimum-torque NLP over "
                                     "[0, T] converged (eigen[-2]: IPOPT exit ")
    assert "Infeasible_Problem_Detected" in result.message


def test_nmpc_options_are_validated_and_recorded():
    spec = resolve_law("nmpc", {"intervals": 8, "hold": "zoh"})
    assert spec.options == {"intervals": 8, "hold": "zoh"}
    with pytest.raises(ValueError, match="unknown option 'horizon'"):
        resolve_law("nmpc", {"horizon": 3})
    with pytest.raises(ValueError, match="unknown option 'weights'"):
        resolve_law("tvlqr", {"weights": 3})


# ---------------------------------------------------------------------------------------------
# Robustness: measurement noise
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("law", ["tvlqr", "nmpc"])
def test_planners_complete_under_measurement_noise(law, optimum_once):
    case = short_case()
    opt = optimum_once(case)
    result = simulate(case, law, SimulationOptions(noise_arcsec=20.0, seed=3))
    assert result.status == "ok", result.message
    assert result.err_T_deg < 0.05  # 20 arcsec = 0.0056 deg per measurement
    assert abs(gap(result, opt.J)) < 0.01


# ---------------------------------------------------------------------------------------------
# slow: every paper case, both laws, both simulators
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-1", "paper-2", "paper-3"])
@pytest.mark.parametrize("law", ["tvlqr", "nmpc"])
def test_planners_on_every_paper_case(name, law, paper_cases, optimum_once):
    case = paper_cases[name]
    opt = optimum_once(case)
    assert opt.status == "certified", opt.message
    _check_tracking(case, opt.J, law)
