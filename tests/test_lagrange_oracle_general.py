"""slewbench's Lagrange law against the general-body oracle (tests/lagrange_oracle_general.py).

The oracle shares no code with ``solvers/`` (its module docstring lists what is independent and
which conventions are shared). Both simulators are checked, on

- paper case 3 (``cases/paper-3.toml``: the asymmetric body of Figs 9-13, w0 = 5.55 deg/s; the
  remaining angle passes 180 deg, so the branch rule is exercised);
- ``biased``, made here: a full inertia matrix (principal axes off the body axes, triangle
  inequality satisfied), a momentum bias of about half the body's initial momentum, a non-zero
  w0 that first carries the body away from a 174 deg target (the remaining angle passes
  180 deg and back);
- ``modelled``: ``biased`` with a model (Case.with_model) 5 % heavier, off-axis and with another
  bias: the law's torque and its target (qT_next derived from wT with the model) come from
  the model, the integrated body and the measurement at -dt from the truth.

Observed differences are given as (paper-3, biased, modelled); the margin is >= 20 everywhere.

- J_M to 1e-9 relative, for both simulators at their default settings. Observed: adaptive
  (DOP853, rtol 1e-11) 2.1e-14, 8.4e-15, 5.3e-15; batched (RK4, 10 steps per sample period)
  8.9e-12, 2.6e-11, 5.2e-11. The batch's difference is its own integration error: on paper-3
  it falls to 1.2e-13 with 40 steps per sample period and 5e-15 with 80, while the oracle
  moves by < 4e-15 between rtol 1e-11 and 1e-13 (``test_oracle_is_converged``). No
  tightening of the slewbench side is needed for 1e-9.
- Terminal attitude (eigen-angle at T): 1e-11 rad adaptive (observed 8e-16, 6e-16, 4e-16);
  1e-9 rad batched (observed 1.9e-13, 1.2e-12, 1.9e-11: RK4).
- Commanded torque on the 10-sample history grid, relative to its peak: 1e-10 adaptive
  (observed 2.4e-13, 4.1e-14, 4.6e-14); 2e-8 batched (observed 3.4e-11, 1.1e-10, 4.9e-10: the
  batch's state error, propagated through the updates).
- Spherical sanity check: the general oracle against the sphere oracle (sharing with it only
  the expm kinematics and the branch helper) to 1e-12 in J_M and attitude and 1e-11 in torque,
  with 64 Magnus steps per sample period (observed 1.3e-14 and 1.1e-14 in J_M). At the
  sphere oracle's default 4 steps the two differ by 1.5e-11 (paper-1) and 7.4e-10 (coning) in
  J_M: the sphere oracle's Magnus error, which shrinks as steps^-4.

Runtime of the default tests: ~10 s of CPU (~30 s wall on a loaded 2-core machine). Paper
case 3 under the adaptive simulator (~10 s of CPU alone) is marked slow; by default the
adaptive simulator is checked on ``biased``, which exercises the same terms (full inertia,
bias, branch rule), and paper case 3 and ``modelled`` on the batched simulator (``modelled``
under the adaptive one is slow too, ~3 s of CPU).
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solvers.core.case import Case
from solvers.simulators.batch import simulate_batch
from solvers.simulators.simulate import simulate

J_RTOL = 1e-9
ATTITUDE_TOL = {"adaptive": 1e-11, "batched": 1e-9}  # rad
TORQUE_TOL = {"adaptive": 1e-10, "batched": 2e-8}  # relative to the peak torque
FRACTIONS = np.arange(1, 10) / 10.0  # interior points of each segment on the 10-sample grid

# full inertia (kg m^2): principal moments 680, 946, 1224 (triangle inequality holds), axes off
# the body axes
BIASED_INERTIA = [[1200.0, -80.0, 40.0], [-80.0, 950.0, 60.0], [40.0, 60.0, 700.0]]


def biased_case():
    axis = np.array([0.6, -0.48, 0.64])
    qT = Rotation.from_rotvec(np.radians(174.0) * axis).as_quat()
    return Case.build("biased", BIASED_INERTIA, 40.0, 1.0, [0.0, 0.0, 0.0, 1.0],
                      np.radians([-3.0, 2.5, -2.0]), qT, wT=np.radians([0.5, 1.0, -0.3]),
                      momentum_bias=[20.0, -15.0, 30.0])


def modelled_case():
    """``biased`` as believed by a law with a 5 % (and off-axis) inertia error and a wrong
    bias: the law's torque and target come from the model, the body is the truth."""
    model_inertia = np.array(BIASED_INERTIA) * 1.05 + np.array(
        [[0.0, 20.0, 0.0], [20.0, 0.0, -10.0], [0.0, -10.0, 0.0]])
    return biased_case().with_model(model_inertia, [25.0, -10.0, 30.0])


@pytest.fixture(scope="module")
def cases(paper_cases):
    return {"paper-3": paper_cases["paper-3"], "biased": biased_case(),
            "modelled": modelled_case()}


@pytest.fixture(scope="module")
def oracle_runs(cases):
    from lagrange_oracle_general import lagrange_run

    return {name: lagrange_run(case, torque_fractions=FRACTIONS) for name, case in cases.items()}


def _run(case, simulator):
    if simulator == "adaptive":
        return simulate(case, "lagrange")
    (result,) = simulate_batch([case], "lagrange", histories=True)
    return result


def _torque_history(result, case):
    """The simulator's torque at k dt + f dt for FRACTIONS, shape (N, 9, 3)."""
    t, M = result.history["t"], result.history["M"]
    n = case.n_samples
    wanted = ((np.arange(n)[:, None] + FRACTIONS[None, :]) * case.sample_period).ravel()
    index = np.searchsorted(t, wanted - 1e-9)
    np.testing.assert_allclose(t[index], wanted, atol=1e-9)
    return M[index].reshape(n, FRACTIONS.size, 3)


def test_biased_case_is_what_it_claims(cases, oracle_runs):
    case, run = cases["biased"], oracle_runs["biased"]
    moments = np.linalg.eigvalsh(case.inertia)
    assert np.max(np.abs(case.inertia - np.diag(np.diag(case.inertia)))) > 0
    assert moments[2] < moments[0] + moments[1]
    # the bias is about half the body's own momentum at the start
    assert np.linalg.norm(case.momentum_bias) > 0.4 * np.linalg.norm(case.inertia @ case.w0)
    for name in ("biased", "paper-3"):  # the branch rule is exercised (> 180 deg remaining)
        assert np.max(np.linalg.norm(oracle_runs[name].target_rotvecs, axis=1)) > np.pi
    assert run.interpolation_error < 1e-13


@pytest.mark.parametrize("name, simulator", [
    ("biased", "adaptive"), ("biased", "batched"), ("paper-3", "batched"),
    ("modelled", "batched"),
    # ~10 s of CPU (the adaptive simulator on 180 s of a fast asymmetric slew); 40 s on a
    # loaded machine
    pytest.param("paper-3", "adaptive", marks=pytest.mark.slow),
    pytest.param("modelled", "adaptive", marks=pytest.mark.slow)])
def test_lagrange_law_matches_the_general_oracle(cases, oracle_runs, name, simulator):
    case, oracle = cases[name], oracle_runs[name]
    result = _run(case, simulator)
    assert result.status == "ok"
    assert result.J_M == pytest.approx(oracle.cost, rel=J_RTOL)
    q_T = result.history["q"][-1]
    assert result.history["t"][-1] == pytest.approx(case.duration)
    assert (oracle.attitude.inv() * Rotation.from_quat(q_T)).magnitude() < ATTITUDE_TOL[simulator]
    peak = np.max(np.abs(oracle.torque))
    deviation = np.max(np.abs(_torque_history(result, case) - oracle.torque)) / peak
    assert deviation < TORQUE_TOL[simulator], deviation


def test_backward_coast_matches_case_q_before(cases):
    """The measurement at -dt: the oracle's own torque-free coast against Case.q_before."""
    from lagrange_oracle_general import coast_torque_free

    for case in cases.values():
        R, _ = coast_torque_free(Rotation.from_quat(case.q0).as_matrix(), case.w0, case.inertia,
                                 case.momentum_bias, -case.sample_period)
        angle = (Rotation.from_matrix(R).inv() * Rotation.from_quat(case.q_before)).magnitude()
        assert angle < 1e-12


def test_oracle_is_converged(cases, oracle_runs):
    """The oracle's own numerical error: a 100 times looser integration and 20 quadrature
    nodes move J_M by < 1e-12 (observed < 1e-14)."""
    from lagrange_oracle_general import lagrange_run

    case, run = cases["biased"], oracle_runs["biased"]
    loose = lagrange_run(case, rtol=1e-11, atol=1e-13)
    finer = lagrange_run(case, gauss_nodes=20)
    assert loose.cost == pytest.approx(run.cost, rel=1e-12)
    assert finer.cost == pytest.approx(run.cost, rel=1e-12)
    assert (loose.attitude.inv() * run.attitude).magnitude() < 1e-12


def test_general_oracle_agrees_with_the_sphere_oracle(paper_cases):
    """On 20 s of paper case 1 (spherical, unbiased, off the eigen-axis) and on a fast coning
    slew, the general oracle is the sphere oracle's special case (to the latter's Magnus
    error, 64 steps per sample period here)."""
    from lagrange_oracle import lagrange_cost
    from lagrange_oracle_general import lagrange_run

    coning = Case.build("coning", [100.0] * 3, 20.0, 1.0, [0, 0, 0, 1.0],
                        np.radians([0, 0, 10.0]), Rotation.from_rotvec([1.5, 0.3, 0.0]).as_quat(),
                        wT=np.radians([0, 2.0, 10.0]))
    for case in (paper_cases["paper-1"].with_changes(duration=20.0), coning):
        general = lagrange_run(case, torque_fractions=FRACTIONS)
        cost, attitude, torque = lagrange_cost(case, magnus_steps=64, torque_fractions=FRACTIONS)
        assert general.cost == pytest.approx(cost, rel=1e-12)
        assert (general.attitude.inv() * attitude).magnitude() < 1e-12
        assert np.max(np.abs(general.torque - torque)) < 1e-11 * np.max(np.abs(torque))


@pytest.mark.parametrize("mutation", ["bias", "gyroscopic"])
def test_a_wrong_feedforward_term_is_caught(monkeypatch, cases, oracle_runs, mutation):
    """Mutation test for what only the general oracle can see: the law's torque without the
    momentum bias, or without the whole gyroscopic term w x (I w + h), in the kernel both
    simulators share. The sphere oracle cannot catch either (both vanish for I 1, h = 0);
    against this oracle J_M moves by far more than J_RTOL."""
    import solvers.laws.lagrange as lagrange_module

    exact = lagrange_module.torque_for

    def mutant(inertia, bias, omega, omega_dot):
        if mutation == "bias":
            return exact(inertia, np.zeros_like(bias), omega, omega_dot)
        return np.einsum("...ij,...j->...i", inertia, omega_dot)

    monkeypatch.setattr(lagrange_module, "torque_for", mutant)
    (result,) = simulate_batch([cases["biased"]], "lagrange")
    assert abs(result.J_M / oracle_runs["biased"].cost - 1.0) > 1e3 * J_RTOL
