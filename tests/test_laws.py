"""Closed-loop laws against analytic solutions and the paper's claims."""

import numpy as np
import pytest

from solvers.core.attitude import quat_from_rotvec, relative_rotvec
from solvers.core.case import Case
from solvers.laws import get_law
from solvers.laws.lagrange import LagrangeLaw
from solvers.simulators.loop import SimulationOptions
from solvers.simulators.simulate import simulate

I_SPH = 1000.0
AXIS = np.array([1.0, 2.0, 2.0]) / 3.0
PHI = np.radians(100.0)


def _rest_to_rest(duration=60.0, dt=1.0, inertia=(I_SPH,) * 3, axis=AXIS, angle=PHI):
    return Case.build("rest", list(inertia), duration, dt, [0, 0, 0, 1], np.zeros(3),
                      quat_from_rotvec(axis * angle), wT=np.zeros(3))


def _analytic_cost(inertia, angle, duration):
    """Eigen-axis cubic, rest to rest: J = 12 I^2 Phi^2 / T^3 (analytic)."""
    return 12.0 * inertia**2 * angle**2 / duration**3


def test_unknown_law_lists_valid_names():
    with pytest.raises(ValueError, match="lagrange, osculating"):
        get_law("lagrang")


def test_osculating_reproduces_eigen_axis_cubic():
    case = _rest_to_rest()
    result = simulate(case, "osculating")
    assert result.status == "ok"
    ref = _analytic_cost(I_SPH, PHI, case.duration)
    assert abs(result.J_M - ref) / ref < 1e-6
    # the path stays on the eigen-axis: the rotation vector from q0 is parallel to AXIS
    phis = relative_rotvec(case.q0, result.history["q"])
    perp = phis - np.outer(phis @ AXIS, AXIS)
    assert np.max(np.linalg.norm(perp, axis=1)) < 1e-8
    assert result.err_T_deg < 1e-8 and result.rate_err_T_deg_s < 1e-8


def test_osculating_principal_axis_asymmetric_body():
    """Rotation about a principal axis has no gyroscopic torque: J = 12 Ix^2 Phi^2/T^3."""
    inertia = (5621.0, 4547.0, 2364.0)  # Betts, ex. 10.15
    case = _rest_to_rest(duration=40.0, inertia=inertia, axis=np.array([1.0, 0, 0]),
                         angle=np.radians(150))
    result = simulate(case, "osculating")
    ref = _analytic_cost(inertia[0], np.radians(150), 40.0)
    assert abs(result.J_M - ref) / ref < 1e-6


def test_lagrange_near_cubic_and_converging_as_dt_shrinks():
    base = _rest_to_rest()
    ref = _analytic_cost(I_SPH, PHI, base.duration)
    gaps = []
    for dt in [2.0, 1.0, 0.5]:
        result = simulate(base.with_sample_period(dt), "lagrange")
        assert result.status == "ok"
        gaps.append(abs(result.J_M - ref) / ref)
    # "within a few per cent" at dt = 1 s (lambda = dt/T = 1/60). The law spends *less* than the
    # cubic because it arrives with a residual rate (~0.08 deg/s, first order in dt): the
    # backward difference over [T, T + dt] is zero but the cubic's slope at T is not.
    assert gaps[1] < 0.05
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < gaps[0] / 3  # first order in dt: 9.3%, 4.8%, 2.5%


def test_paper_case_1_cost_and_error_at_next_measurement(paper_cases):
    """Paper, Fig 5: error at T + dt is below 0.01% of the total maneuver angle.

    J_M (dt = 1 s) against tests/lagrange_oracle.py, a re-implementation sharing no code with
    solvers/ (numpy's fit of the 4-point cubic, expm kinematics, Magnus propagation); they
    agree to ~1e-13. The tolerance 1e-9 is the reference simulator's (DOP853, rtol 1e-11) with
    margin. The value is 9.563820."""
    from lagrange_oracle import lagrange_cost

    case = paper_cases["paper-1"]
    result = simulate(case, "lagrange")
    assert result.status == "ok"
    assert result.err_T_next_deg < 1e-4 * np.degrees(case.slew_angle)
    oracle, _, _ = lagrange_cost(case)
    assert result.J_M == pytest.approx(oracle, rel=1e-9)
    assert oracle == pytest.approx(9.5638, abs=5e-5)  # the 4-digit value quoted in the docs


def test_paper_case_1_osculating_cost(paper_cases):
    """Regression value, not an independent oracle: J_M = 9.6826 (9.682757) is what this
    implementation of the osculating law (Eq 1, adaptive reference simulator) has given since
    commit bfac61c (no independent implementation of Eq 1 in the tests)."""
    result = simulate(paper_cases["paper-1"], "osculating")
    assert result.J_M == pytest.approx(9.6826, rel=5e-5)
    assert result.err_T_deg < 1e-9


@pytest.mark.slow
def test_paper_case_1_lagrange_converges_to_osculating(paper_cases):
    """At dt = 0.5, 0.25, 0.1 s (qT, wT kept, qT_next recomputed) the Lagrange law's J_M is
    9.6230, 9.6528, 9.6708: checked against the independent oracle (tests/lagrange_oracle.py)
    and approaching the osculating 9.6826 monotonically."""
    from lagrange_oracle import lagrange_cost

    case = paper_cases["paper-1"]
    expected = {0.5: 9.6230, 0.25: 9.6528, 0.1: 9.6708}
    costs = []
    for dt, value in expected.items():
        varied = case.with_sample_period(dt)
        result = simulate(varied, "lagrange")
        oracle, _, _ = lagrange_cost(varied)
        assert result.J_M == pytest.approx(oracle, rel=1e-9)
        assert oracle == pytest.approx(value, abs=5e-5)
        costs.append(result.J_M)
    assert costs[0] < costs[1] < costs[2] < simulate(case, "osculating").J_M


def test_branch_continuity_on_agile_case(paper_cases):
    """Paper case 2: the remaining angle passes 180 deg; the slew must not reverse."""
    case = paper_cases["paper-2"]
    law = LagrangeLaw(case)
    angles = []
    original_update = law.update

    def recording_update(t, q, w=None):
        original_update(t, q, w)
        angles.append(np.linalg.norm(law.target_rotvec))

    law.update = recording_update
    result = simulate(case, law)
    assert result.status == "ok"
    angles = np.degrees(angles)
    assert angles.max() > 180.0  # the case really crosses 180 deg remaining
    assert np.max(np.abs(np.diff(angles))) < 10.0  # no branch flip (a flip jumps ~360 - 2a)
    osc = simulate(case, "osculating")
    assert result.J_M < 1.2 * osc.J_M


def test_principal_branch_only_would_reverse_the_slew(paper_cases, monkeypatch):
    """Shows the continuity test above can fail: with principal branches only (for phi_{k|N}
    and phi_{k|N+1} alike) the guidance flips when the remaining angle passes 180 deg."""
    import solvers.laws.lagrange as lagrange_module
    from solvers.core.attitude import relative_rotvec as principal_capable

    case = paper_cases["paper-2"]
    good = simulate(case, "lagrange")
    monkeypatch.setattr(lagrange_module, "relative_rotvec",
                        lambda q_from, q_to, reference=None: principal_capable(q_from, q_to))
    naive = simulate(case, "lagrange")
    assert naive.status != "ok" or naive.J_M > 5 * good.J_M


def test_branch_option_principal_readings(paper_cases, monkeypatch):
    """The ``branch`` option (the principal-branch reading of the Figs 9-10 study).

    Checked against the definitions, not against the option's code path: "principal-all"
    equals the monkeypatched run of the test above bit for bit; "principal" keeps every
    ``phi_{k|N}`` within 180 deg and so differs from the default on paper-2, whose remaining
    angle passes 180 deg; on paper-1 (remaining angle below 180 deg throughout) all three agree
    bit for bit."""
    import solvers.laws.lagrange as lagrange_module
    from solvers.core.attitude import relative_rotvec as principal_capable
    from solvers.laws import LawSpec

    def spec(branch):
        return LawSpec("lagrange", "lagrange", {"branch": branch}, LagrangeLaw)

    from solvers.simulators.batch import simulate_batch

    slow = paper_cases["paper-1"]
    runs = [simulate_batch([slow], spec(b))[0] for b in ("continuous", "principal",
                                                        "principal-all")]
    assert runs[0].J_M == runs[1].J_M == runs[2].J_M

    case = paper_cases["paper-2"]
    law = LagrangeLaw(case, branch="principal")
    angles = []
    original_update = law.update

    def recording_update(t, q, w=None):
        original_update(t, q, w)
        angles.append(np.linalg.norm(law.target_rotvec))

    law.update = recording_update
    principal = simulate(case, law, SimulationOptions(rtol=1e-8, atol=1e-10))
    assert principal.status == "ok"
    assert np.degrees(max(angles)) <= 180.0 + 1e-9
    continuous = simulate_batch([case], "lagrange")[0]
    assert principal.J_M > 1.5 * continuous.J_M  # it turns round at the crossing
    everything = simulate_batch([case], spec("principal-all"))[0]
    monkeypatch.setattr(lagrange_module, "relative_rotvec",
                        lambda q_from, q_to, reference=None: principal_capable(q_from, q_to))
    naive = simulate_batch([case], "lagrange")[0]
    assert (everything.status, everything.J_M) == (naive.status, naive.J_M)
    with pytest.raises(ValueError, match="branch must be one of 'continuous', 'principal', "
                                         "'principal-all', got 'sideways'"):
        LagrangeLaw(case, branch="sideways")


def test_full_inertia_and_momentum_bias():
    rng = np.random.default_rng(11)
    A = rng.normal(size=(3, 3))
    R, _ = np.linalg.qr(A)
    inertia = R @ np.diag([900.0, 700.0, 400.0]) @ R.T  # non-diagonal, SPD
    case = Case.build("biased", inertia, 60.0, 0.5, [0, 0, 0, 1], np.radians([0.5, -0.2, 0.1]),
                      quat_from_rotvec([0.6, -0.4, 0.9]), wT=np.radians([0.1, 0.2, -0.1]),
                      momentum_bias=[20.0, -10.0, 5.0])
    osc = simulate(case, "osculating")
    assert osc.status == "ok" and osc.err_T_deg < 1e-8 and osc.rate_err_T_deg_s < 1e-8
    lag = simulate(case, "lagrange")
    assert lag.status == "ok"
    assert lag.err_T_deg < 1e-2 and lag.err_T_next_deg < 0.05
    # the body follows the desired rate closely between measurements (Eq 63 errors are small)
    err = np.linalg.norm(lag.history["w_des"] - lag.history["w"], axis=1)
    # (the largest error is the start-up spike of the paper's Fig 10: the cubic's slope at t = 0
    # differs from the true w0 by O(dt w_dot); it is ~1.4% of the peak rate here)
    assert np.max(err) < 3e-2 * np.max(np.linalg.norm(lag.history["w"], axis=1))
    assert np.median(err) < 1e-3 * np.max(np.linalg.norm(lag.history["w"], axis=1))
    # bias matters: without it the same torques would give a different cost
    unbiased = simulate(case.with_changes(momentum_bias=np.zeros(3)), "lagrange")
    assert abs(unbiased.J_M - lag.J_M) > 1e-3 * lag.J_M


def test_diverged_is_a_result_not_a_crash():
    """Spinning away from the target at 200 deg/s: the osculating law's target rotation vector
    passes 2 pi (J_r singular) and the result says 'diverged' with a time, no NaN."""
    case = Case.build("spin", [100.0] * 3, 10.0, 1.0, [0, 0, 0, 1], np.radians([0, 0, -200.0]),
                      quat_from_rotvec([0, 0, 3.0]), wT=np.zeros(3))
    result = simulate(case, "osculating")
    assert result.status == "diverged"
    assert result.diverged_at == pytest.approx(2.0) and "360" in result.message
    assert result.J_M is None
    assert result.metrics()["status"] == "diverged"


def test_lagrange_update_rejects_singular_target():
    case = _rest_to_rest(axis=np.array([0.0, 0.0, 1.0]), angle=np.radians(170))
    law = LagrangeLaw(case)
    law._reference = np.array([[0, 0, 2 * np.pi - 0.01]])  # continuity picks 170 + 360 deg
    # the contract: update() reports divergence per case (a reason), it does not raise
    reasons = law.update(0.0, np.array([[0.0, 0.0, 0.0, 1.0]]))
    assert reasons is not None and len(reasons) == 1 and "near 360" in reasons[0]
