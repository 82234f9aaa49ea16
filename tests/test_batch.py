"""The batched simulator against the per-case reference, and the Opti baseline of the optimum.

Reference values come from :func:`solvers.simulators.simulate.simulate` (adaptive DOP853, rtol 1e-11) and,
for the optimum, from the analytic anchor J* = 12 I^2 Phi^2 / T^3 (analytic). Correctness
only: timing lives in ``benchmark/perf/``.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from benchmark.cases.random_cases import random_cases
from solvers.core.attitude import eigen_angle, quat_from_rotvec, rotation_matrix
from solvers.simulators.batch import simulate_batch
from solvers.core.case import Case
from solvers.simulators.simulate import SimulationOptions, simulate

LAWS = ("lagrange", "osculating", "osculating-fd")
J_RTOL = 1e-8
ANGLE_ATOL_DEG = 1e-8  # terminal errors are differences of small angles: absolute tolerance


def _tilted_biased_case(duration=40.0):
    """Non-diagonal inertia (principal axes rotated) with a momentum bias and non-zero rates."""
    R = rotation_matrix(quat_from_rotvec([0.3, -0.5, 0.7]))
    inertia = R @ np.diag([3000.0, 2200.0, 1400.0]) @ R.T
    q0 = np.array([0.1, -0.2, 0.3, 0.9]) / np.sqrt(0.95)  # Case.build wants a unit quaternion
    return Case.build("tilted-bias", inertia, duration, 1.0, q0,
                      np.radians([0.4, -0.2, 0.3]), quat_from_rotvec([1.2, 0.4, -0.9]),
                      wT=np.radians([0.1, 0.2, -0.1]), momentum_bias=[5.0, -3.0, 8.0])


def _assert_agree(batched, reference):
    assert batched.status == reference.status, (batched.message, reference.message)
    if reference.status != "ok":
        assert batched.diverged_at == pytest.approx(reference.diverged_at)
        assert batched.message == reference.message
        assert batched.J_M is None
        return
    assert batched.J_M == pytest.approx(reference.J_M, rel=J_RTOL)
    assert batched.Jr == pytest.approx(reference.Jr, rel=J_RTOL)
    assert batched.peak_torque == pytest.approx(reference.peak_torque, rel=1e-8)
    for name in ("err_T_deg", "err_T_next_deg", "rate_err_T_deg_s"):
        assert getattr(batched, name) == pytest.approx(getattr(reference, name),
                                                       abs=ANGLE_ATOL_DEG), name
    assert np.degrees(eigen_angle(batched.q_T, reference.q_T)) < ANGLE_ATOL_DEG
    assert np.max(np.abs(batched.w_T - reference.w_T)) < 1e-10  # rad/s; reference rtol 1e-11


@pytest.fixture(scope="module")
def mixed_cases():
    # random bodies with bias and rates, plus the tilted one, all T = 30 s (one group)
    cases = random_cases(3, seed=11, duration=30.0, momentum_bias_max=20.0)
    return cases + [_tilted_biased_case(30.0)]


@pytest.mark.parametrize("law", LAWS)
def test_batch_matches_reference_on_random_and_tilted_biased_cases(mixed_cases, law):
    batched = simulate_batch(mixed_cases, law)
    for case, b in zip(mixed_cases, batched):
        _assert_agree(b, simulate(case, law))


# lagrange in the default suite; the other laws (25 s each against the adaptive reference) and
# the random and tilted cases below cover them there
@pytest.mark.parametrize("law", [LAWS[0]] + [pytest.param(law, marks=pytest.mark.slow)
                                             for law in LAWS[1:]])
def test_batch_matches_reference_on_paper_cases(paper_cases, law):
    cases = [paper_cases[k] for k in ("paper-1", "paper-2", "paper-3")]
    batched = simulate_batch(cases, law, histories=True)
    for case, b in zip(cases, batched):
        ref = simulate(case, law)
        _assert_agree(b, ref)
        # histories on the same grid, with the same keys (osculating has no desired rate)
        assert set(b.history) == set(ref.history)
        np.testing.assert_allclose(b.history["t"], ref.history["t"], rtol=0, atol=1e-12)
        scale = np.max(np.abs(ref.history["M"]))
        assert np.max(np.abs(b.history["M"] - ref.history["M"])) < 1e-6 * scale


def test_diverged_case_does_not_spoil_the_batch():
    """The spin-away case of tests/test_laws.py diverges; its neighbours are unaffected."""
    spin = Case.build("spin", [100.0] * 3, 10.0, 1.0, [0, 0, 0, 1], np.radians([0, 0, -200.0]),
                      quat_from_rotvec([0, 0, 3.0]), wT=np.zeros(3))
    others = random_cases(2, seed=5, duration=10.0)
    cases = [others[0], spin, others[1]]
    for law in LAWS:
        batched = simulate_batch(cases, law)
        refs = [simulate(c, law) for c in cases]
        assert refs[0].status == "ok" and refs[2].status == "ok"
        if law == "osculating":
            assert refs[1].status == "diverged"
        for b, r in zip(batched, refs):
            _assert_agree(b, r)
        # the spinning neighbour only refines the common step (MAX_STEP_ANGLE)
        alone = simulate_batch([others[0], others[1]], law)
        assert batched[0].J_M == pytest.approx(alone[0].J_M, rel=1e-9)
        assert batched[2].J_M == pytest.approx(alone[1].J_M, rel=1e-9)


def test_groups_keep_order_and_noise_matches_reference():
    """Different durations in one call, and measurement noise: same draws as the reference."""
    short = random_cases(1, seed=3, duration=12.0)[0]
    longer = random_cases(1, seed=4, duration=20.0, momentum_bias_max=10.0)[0]
    options = SimulationOptions(noise_arcsec=20.0, seed=7)
    for law in LAWS:
        batched = simulate_batch([longer, short], law, options)
        assert [b.options["noise_arcsec"] for b in batched] == [20.0, 20.0]
        _assert_agree(batched[0], simulate(longer, law, options))
        _assert_agree(batched[1], simulate(short, law, options))
        quiet = simulate_batch([longer], law)[0]
        assert abs(quiet.J_M - batched[0].J_M) > 1e-9 * quiet.J_M  # the noise did something


def test_unknown_law_lists_valid_names():
    with pytest.raises(ValueError, match=r"\(valid: lagrange, osculating, osculating-fd"):
        simulate_batch(random_cases(1, seed=0, duration=5.0), "lagrang")


def test_two_workers_give_the_same_results():
    cases = random_cases(4, seed=2, duration=8.0)
    one = simulate_batch(cases, "lagrange")
    two = simulate_batch(cases, "lagrange", workers=2)
    assert [r.J_M for r in one] == [r.J_M for r in two]


def test_opti_baseline_gives_the_same_optimum_on_the_analytic_sphere():
    """Spherical rest-to-rest slew: J* = 12 I^2 Phi^2 / T^3 (analytic), and the
    Opti baseline returns the same J* as the built-once NLP."""
    from solvers.optimal_control.optimum import OptimumOptions, solve_optimum
    from benchmark.perf.optimum_baseline import solve_optimum_baseline

    I, phi, T = 1000.0, np.radians(100.0), 60.0
    qT = quat_from_rotvec(np.array([1.0, 2.0, 2.0]) / 3.0 * phi)
    case = Case.build("sphere", [I] * 3, T, 1.0, [0, 0, 0, 1.0], np.zeros(3), qT,
                      wT=np.zeros(3))
    options = OptimumOptions(mesh_intervals=10, windings=(0, 1), hs_intervals=40)
    built = solve_optimum(case, options)
    record = []
    baseline = solve_optimum_baseline(case, options, record=record)
    assert built.status == baseline.status == "certified", baseline.message
    assert baseline.J == pytest.approx(12 * I**2 * phi**2 / T**3, rel=1e-8)
    assert baseline.J == pytest.approx(built.J, rel=1e-9)
    assert baseline.sign == built.sign
    assert len(baseline.local_optima) == len(built.local_optima)
    assert {r["kind"] for r in record} == {"search", "refine", "hermite_simpson"}
    assert all("t_wall_nlp_f" in r["stats"] for r in record)


@pytest.mark.slow
def test_perf_quick_writes_valid_json(tmp_path):
    out = tmp_path / "perf.json"
    proc = subprocess.run([sys.executable, "-m", "benchmark.perf", "--quick", "--out", str(out)],
                          capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert {t["name"] for t in data["targets"]} >= {"batched_simulator", "optimum_built_once",
                                                   "scaling_mesh", "memory"}
    assert "ratio=" in proc.stdout
    assert data["machine"]["cpu_count"] >= 1 and "git_commit" in data["provenance"]


# ------------------------------------------------------------- independent oracle, mutation
# The batch and the reference simulator share the law kernels (solvers.laws.lagrange), so
# agreement between them cannot reveal an error in a kernel. tests/lagrange_oracle.py is a
# re-implementation that shares no code with solvers/ (scipy Rotation, numpy's polynomial fit,
# matrix exponentials, Magnus kinematics); it agrees with both simulators to ~1e-13 on paper
# case 1. ORACLE_RTOL is the batch simulator's own error (fixed-step RK4, 1e-8 against the
# reference in _assert_agree) with a margin of 10.
ORACLE_RTOL = 1e-7
# Commanded torque against the oracle's, relative to its peak: the batch's fixed-step RK4
# state error propagated through the updates (observed 3.6e-8 on the coning case), margin 5.
TORQUE_ATOL = 2e-7


def _coning_case():
    """A spherical body spinning at 10 deg/s about z while slewing 88 deg about ~x in 20 s:
    large phi and phi' at right angles, so the transport term (d/dt J_r) phi' of the desired
    acceleration is a sizeable part of the torque (paper case 1's rates are too small for it)."""
    return Case.build("coning", [100.0] * 3, 20.0, 1.0, [0, 0, 0, 1.0], np.radians([0, 0, 10.0]),
                      quat_from_rotvec([1.5, 0.3, 0.0]), wT=np.radians([0, 2.0, 10.0]))


_FRACTIONS = np.arange(1, 10) / 10.0  # interior points of each segment on the 10-sample grid


def _torque_history(result, case):
    """The batch's torque at k dt + f dt for the fractions above, shape (N, 9, 3)."""
    t, M = result.history["t"], result.history["M"]
    n = case.n_samples
    wanted = (np.arange(n)[:, None] + _FRACTIONS[None, :]) * case.sample_period
    index = np.searchsorted(t, wanted.ravel() - 1e-9)
    np.testing.assert_allclose(t[index], wanted.ravel(), atol=1e-9)
    return M[index].reshape(n, _FRACTIONS.size, 3)


def _short_paper_1(paper_cases):
    # 20 s of paper case 1 (spherical, unbiased, off the eigen-axis: w0 and wT are not along
    # the slew axis, so every term of the acceleration kernel is exercised)
    return paper_cases["paper-1"].with_changes(duration=20.0)


def test_oracle_matrix_exponential_is_scipys():
    from scipy.linalg import expm as scipy_expm

    from lagrange_oracle import expm

    # scales of the oracle's block matrices: rotation vectors up to ~2 pi, small rates
    scales = np.array([0.01, 0.1, 0.5, 1.0])[:, None, None]
    stack = np.random.default_rng(5).normal(size=(4, 9, 9)) * scales
    for matrix, ours in zip(stack, expm(stack)):
        reference = scipy_expm(matrix)
        assert np.max(np.abs(ours - reference)) < 1e-13 * np.max(np.abs(reference))


@pytest.mark.parametrize("make", ["paper-1", "coning"])
def test_batched_lagrange_matches_the_independent_oracle(paper_cases, make):
    from lagrange_oracle import lagrange_cost

    case = _short_paper_1(paper_cases) if make == "paper-1" else _coning_case()
    oracle, _, torque = lagrange_cost(case, torque_fractions=_FRACTIONS)
    (batched,) = simulate_batch([case], "lagrange", histories=True)
    assert batched.J_M == pytest.approx(oracle, rel=ORACLE_RTOL)
    scale = np.max(np.abs(torque))
    assert np.max(np.abs(_torque_history(batched, case) - torque)) < TORQUE_ATOL * scale


@pytest.mark.parametrize("term", ["whole", "transport"])
def test_a_1_percent_error_in_the_acceleration_kernel_is_caught(monkeypatch, term):
    """Mutation test: put a 1 % error into the Lagrange law's desired acceleration (the kernel
    both simulators share) and check that the oracle comparison above then fails, while the
    batch-versus-reference comparison alone would still pass.

    ``whole`` scales ``w_hat'`` by 1.01; ``transport`` scales only ``(d/dt J_r) phi'``, the part
    of Eq 4 beyond ``J_r phi''`` (the term the paper's erratum is in). Measured on the coning
    case: the whole-term mutant moves J_M by 3e-3 and the torque by 3e-2 of its peak; the
    transport-term mutant moves J_M by only 6e-7 (the closed loop absorbs it) but the torque by
    8.8e-6 of its peak, 44 times TORQUE_ATOL."""
    import solvers.laws.lagrange as lagrange_module
    from lagrange_oracle import lagrange_cost
    from solvers.core.attitude import accel_from_rotvec as exact

    case = _coning_case()
    oracle, _, torque = lagrange_cost(case, torque_fractions=_FRACTIONS)

    def perturbed(phi, phi_d, phi_dd):
        if term == "whole":
            return 1.01 * exact(phi, phi_d, phi_dd)
        # J_r phi'' is the acceleration with phi' = 0 (the transport term is quadratic in phi')
        jr_phi_dd = exact(phi, np.zeros_like(phi_d), phi_dd)
        return jr_phi_dd + 1.01 * (exact(phi, phi_d, phi_dd) - jr_phi_dd)

    monkeypatch.setattr(lagrange_module, "accel_from_rotvec", perturbed)
    (batched,) = simulate_batch([case], "lagrange", histories=True)
    reference = simulate(case, "lagrange")
    # the shared kernel hides the error from the batch-versus-reference comparison ...
    assert batched.J_M == pytest.approx(reference.J_M, rel=J_RTOL)
    # ... but not from the oracle
    scale = np.max(np.abs(torque))
    deviation = np.max(np.abs(_torque_history(batched, case) - torque)) / scale
    assert deviation > 10 * TORQUE_ATOL, deviation
    if term == "whole":
        assert abs(batched.J_M / oracle - 1.0) > 10 * ORACLE_RTOL
