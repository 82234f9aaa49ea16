"""The batched simulator against the per-case reference, and the Opti baseline of the optimum.

Reference values come from :func:`solvers.simulate.simulate` (adaptive DOP853, rtol 1e-11) and,
for the optimum, from the analytic anchor J* = 12 I^2 Phi^2 / T^3 (NOTES section 5). Correctness
only: timing lives in ``benchmark/perf.py``.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from benchmark.random_cases import random_cases
from solvers.attitude import eigen_angle, quat_from_rotvec, rotation_matrix
from solvers.batch import simulate_batch
from solvers.case import Case
from solvers.simulate import SimulationOptions, simulate

LAWS = ("lagrange", "osculating")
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


@pytest.mark.parametrize("law", LAWS)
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
    with pytest.raises(ValueError, match=r"\(valid: lagrange, osculating\)"):
        simulate_batch(random_cases(1, seed=0, duration=5.0), "lagrang")


def test_two_workers_give_the_same_results():
    cases = random_cases(4, seed=2, duration=8.0)
    one = simulate_batch(cases, "lagrange")
    two = simulate_batch(cases, "lagrange", workers=2)
    assert [r.J_M for r in one] == [r.J_M for r in two]


def test_opti_baseline_gives_the_same_optimum_on_the_analytic_sphere():
    """Spherical rest-to-rest slew: J* = 12 I^2 Phi^2 / T^3 (analytic, NOTES section 5), and the
    Opti baseline returns the same J* as the built-once NLP."""
    from solvers.optimum import OptimumOptions, solve_optimum
    from solvers.optimum_baseline import solve_optimum_baseline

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
