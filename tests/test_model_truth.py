"""Truth and model: a [model] table changes what the laws believe and nothing else.

The checks do not share the code path they check: hashes against values committed in results
files, torques against hand-computed products, saturation against an explicit clip, and the
truth's dynamics against a law that applies a known torque.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from benchmark.cases.casefile import case_from_dict, dump_case, load_case, resolve_case
from benchmark.errors import InputError
from solvers.core.actuator import ActuatorError
from solvers.core.attitude import quat_from_rotvec, rotation_matrix
from solvers.core.case import Case, CaseBatch, CaseError
from solvers.laws.base import SlewLaw
from solvers.laws.registry import resolve_law
from solvers.simulators.batch import simulate_batch
from solvers.simulators.simulate import simulate

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent


def short_case(**changes):
    """A 10 s slew of an asymmetric body with a momentum bias (fast on both simulators)."""
    fields = dict(name="short", inertia=[30.0, 20.0, 15.0], duration=10.0, sample_period=1.0,
                  q0=[0.0, 0.0, 0.0, 1.0], w0=np.radians([0.5, 0.0, 0.2]),
                  qT=[0.0, 0.2588190451, 0.0, 0.9659258263], wT=np.radians([0.0, 0.1, 0.0]),
                  momentum_bias=[0.5, 0.0, 0.2])
    fields.update(changes)
    return Case.build(**fields)


class ConstantTorque(SlewLaw):
    """A law that commands one constant torque and remembers the batch it was built on."""

    name = "constant-torque"
    uses_rate = False
    built_on = []

    def __init__(self, cases, torque=(0.01, -0.02, 0.005)):
        super().__init__(cases)
        self.torque = np.asarray(torque, dtype=float)
        ConstantTorque.built_on.append(self.cases)

    def options(self):
        return {"torque": self.torque.tolist()}

    def update_times(self):
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def update(self, t, q_measured, w_measured=None):
        return None

    def command(self, t, q, w):
        return np.broadcast_to(self.torque, (self.cases.n, 3)).copy(), None, None


def test_without_model_the_hash_is_the_committed_one():
    summary = json.loads((ROOT / "results" / "paper" / "summary.json").read_text())
    committed = {c["name"]: c["case_sha256"] for c in summary["cases"]}
    for name in ("paper-1", "paper-2", "paper-3"):
        case = load_case(resolve_case(name))
        assert case.model is None and case.actuator_error is None
        assert case.model_case() is case
        assert case.sha256 == committed[name]
    batch = CaseBatch(case)
    assert batch.model_batch() is batch and not batch.has_actuator_error


def test_model_enters_the_hash_and_round_trips_through_a_file():
    case = load_case(resolve_case("paper-3"))
    model = case.with_model([4600.0, 2400.0, 1550.0], [0.1, 0.0, 0.0])
    assert model.sha256 != case.sha256
    # the truth is untouched, bit for bit
    for field in ("inertia", "momentum_bias", "q0", "w0", "qT", "wT", "qT_next"):
        assert np.array_equal(getattr(model, field), getattr(case, field))
    erred = model.with_actuator_error([0.01, 0.0, -0.02], np.radians([0.1, 0.0, 0.0]))
    back = case_from_dict(tomllib.loads(dump_case(erred)))
    assert back.sha256 == erred.sha256
    assert np.array_equal(back.model.inertia, erred.model.inertia)
    assert back.actuator_error == erred.actuator_error
    assert erred.with_model().model is None and erred.with_model().actuator_error is not None


def test_model_obeys_the_body_rules_and_errors_name_the_table():
    text = (ROOT / "cases" / "paper-1.toml").read_text()
    with pytest.raises(InputError, match=r"model\.inertia: .*triangle inequality"):
        case_from_dict(tomllib.loads(text + "[model]\ninertia = [1000.0, 1000.0, 2100.0]\n"))
    with pytest.raises(InputError, match=r"model\.inertia: .*not positive definite"):
        case_from_dict(tomllib.loads(text + "[model]\ninertia = [1000.0, 1000.0, -1.0]\n"))
    with pytest.raises(InputError, match=r"model\.momentum_bias: .*exceeds 1 rad/s"):
        case_from_dict(tomllib.loads(text + "[model]\ninertia = [1000.0, 1000.0, 1000.0]\n"
                                             "momentum_bias = [2000.0, 0.0, 0.0]\n"))
    with pytest.raises(InputError, match=r"model\.bias: unknown"):
        case_from_dict(tomllib.loads(text + "[model]\ninertia = [1.0, 1.0, 1.0]\nbias = 1\n"))
    with pytest.raises(InputError, match=r"actuator\.scale_error: element 1 .* > -1"):
        case_from_dict(tomllib.loads(text + "[actuator]\nscale_error = [0.0, -1.0, 0.0]\n"))
    # paper-3's permission covers its model, which is as unphysical as its body
    paper3 = (ROOT / "cases" / "paper-3.toml").read_text()
    case = case_from_dict(tomllib.loads(paper3 + "[model]\ninertia = [4600.0, 2500.0, 1500.0]\n"))
    assert case.model.allow_unphysical_inertia
    with pytest.raises(CaseError) as err:
        load_case(resolve_case("paper-1")).with_model([1.0, 1.0, 5.0])
    assert err.value.field == "model_inertia"


def test_zero_actuator_error_is_no_error():
    assert ActuatorError.from_values([0.0, 0.0, 0.0], [0.0, -0.0, 0.0]) is None
    case = short_case()
    assert case.with_actuator_error([0, 0, 0], [0, 0, 0]).sha256 == case.sha256


def test_model_equal_to_body_gives_the_same_results():
    case = short_case()
    same = case.with_model(case.inertia, case.momentum_bias)
    assert same.model is not None and same.sha256 != case.sha256
    for law in ("lagrange", "osculating-fd"):
        a, b = simulate_batch([case, same], law)
        for key in ("J_M", "Jr", "err_T_deg", "rate_err_T_deg_s", "peak_torque"):
            assert getattr(b, key) == pytest.approx(getattr(a, key), rel=1e-14, abs=1e-300)
    a, b = simulate(case, "lagrange"), simulate(same, "lagrange")
    assert b.J_M == pytest.approx(a.J_M, rel=1e-14)
    assert np.allclose(b.history["M"], a.history["M"], rtol=0, atol=1e-14 * np.max(
        np.abs(a.history["M"])))


@pytest.mark.parametrize("simulator", ["reference", "batch"])
def test_spherical_body_with_model_k_I_commands_k_times_the_torque(simulator):
    """Closed form: on a spherical body without bias the Lagrange law's feed-forward torque
    ``I w_dot_des + w_des x (I w_des)`` is linear in the model inertia, and the first segment
    (measurements at 0 and -dt, both of the truth, which the model does not change) is
    planned from the same data: the delivered torque is k times the nominal one there."""
    case = load_case(resolve_case("paper-1")).with_changes(duration=6.0)
    k = 1.07
    model = case.with_model(k * case.inertia)
    if simulator == "reference":
        nominal, believed = simulate(case, "lagrange"), simulate(model, "lagrange")
    else:
        nominal, believed = simulate_batch([case, model], "lagrange", histories=True)
    first = nominal.history["t"] < case.sample_period
    M0, M1 = nominal.history["M"][first], believed.history["M"][first]
    assert first.sum() >= 10 and np.max(np.abs(M0)) > 0
    assert np.max(np.abs(M1 - k * M0)) <= 1e-12 * np.max(np.abs(M0))


def test_the_law_sees_the_model_and_the_body_moves_as_the_truth():
    case = short_case()
    model = case.with_model([33.0, 19.0, 16.0], [0.4, 0.1, 0.2])
    ConstantTorque.built_on.clear()
    spec = resolve_law(ConstantTorque)
    (moved,) = simulate_batch([model], spec, histories=True)
    (plain,) = simulate_batch([case], spec, histories=True)
    built = ConstantTorque.built_on[0]
    assert np.array_equal(built.inertia[0], model.model.inertia)
    assert np.array_equal(built.momentum_bias[0], model.model.momentum_bias)
    assert built.cases[0].model is None
    # the law's command does not depend on what it believes: the truth moves the same
    assert np.array_equal(moved.history["q"], plain.history["q"])
    assert moved.J_M == plain.J_M


@pytest.mark.parametrize("simulator", ["reference", "batch"])
def test_actuator_error_applies_before_saturation(simulator):
    command = np.array([0.01, -0.02, 0.005])
    scale = np.array([0.05, -0.1, 0.02])
    tilt = np.radians([2.0, -1.0, 3.0])
    gain = (1.0 + scale)[:, None] * rotation_matrix(quat_from_rotvec(tilt))
    bound = 0.8 * float(np.linalg.norm(gain @ command))  # saturated throughout
    case = short_case(max_torque=bound).with_actuator_error(scale, tilt)
    spec = resolve_law(ConstantTorque)
    if simulator == "reference":
        result = simulate(case, spec)
    else:
        (result,) = simulate_batch([case], spec, histories=True)
    expected = gain @ command
    expected *= bound / np.linalg.norm(expected)  # the norm bound keeps the direction
    assert np.allclose(result.history["M"], expected, rtol=0, atol=1e-15)
    assert result.J_M == pytest.approx(expected @ expected * case.duration, rel=1e-10)
    assert result.saturated_fraction == pytest.approx(1.0)
    assert result.metrics()["actuator_error"] == {"scale_error": scale.tolist(),
                                                  "misalignment_deg": np.degrees(tilt).tolist()}
    # no bound: the error alone
    free = short_case().with_actuator_error(scale, tilt)
    (alone,) = simulate_batch([free], spec, histories=True)
    assert np.allclose(alone.history["M"], gain @ command, rtol=0, atol=1e-15)


def test_a_law_built_on_the_truth_is_refused_for_a_case_with_a_model():
    from solvers.laws.lagrange import LagrangeLaw

    case = short_case()
    model = case.with_model([33.0, 19.0, 16.0])
    with pytest.raises(ValueError, match="model_case"):
        simulate(model, LagrangeLaw(case))
    ok = simulate(model, LagrangeLaw(model.model_case()))
    assert ok.J_M == simulate(model, "lagrange").J_M
