"""The ``[actuator]`` schema and the saturation rule (solvers.core.actuator)."""

import math

import numpy as np
import pytest

from benchmark.cases.casefile import dump_case, load_case
from benchmark.errors import InputError
from solvers.core.actuator import ActuatorLimit, saturate_torque
from solvers.core.case import Case, CaseBatch, CaseError

PAPER1 = """name = "limited"
[body]
inertia = [1000.0, 1000.0, 1000.0]
[slew]
duration = 180.0
sample_period = 1.0
q0 = [0.0, 0.0, 1.0, 0.0]
w0 = [0.0, 0.0, 0.055]
qT = [-0.3829, -0.6621, 0.4139, 0.4936]
qT_next = [-0.3840, -0.6675, 0.4101, 0.4886]
"""


def _write(tmp_path, actuator_text):
    path = tmp_path / "limited.toml"
    path.write_text(PAPER1 + actuator_text)
    return path


def test_without_the_table_the_case_and_its_hash_are_unchanged():
    plain = load_case("cases/paper-1.toml")
    assert plain.actuator is None
    # The hash of a case without a limit must not depend on whether limits exist: the value
    # is the one recorded in results/paper/summary.json before limits were added.
    assert plain.sha256 == "8c8dedfa3df4829ae3fc6f7d0b9ee74ba32cd3de3eef487490e817bea0e35af0"


@pytest.mark.parametrize("text, kind, norm, box", [
    ("max_torque = 0.3", "norm", 0.3, (math.inf,) * 3),
    ("max_torque = 2", "norm", 2.0, (math.inf,) * 3),
    ("max_torque = [50.0, 40.0, 30]", "box", math.inf, (50.0, 40.0, 30.0)),
])
def test_valid_limits_round_trip(tmp_path, text, kind, norm, box):
    case = load_case(_write(tmp_path, "[actuator]\n" + text + "\n"))
    assert (case.actuator.kind, case.actuator.norm_bound, case.actuator.box_bound) == (kind, norm, box)
    again = tmp_path / "again.toml"
    again.write_text(dump_case(case))
    back = load_case(again)
    assert back.actuator == case.actuator and back.sha256 == case.sha256
    assert back.sha256 != case.with_changes(max_torque=None).sha256


@pytest.mark.parametrize("text, expect", [
    ("max_torque = 0.0", "must be positive"),
    ("max_torque = -1", "must be positive"),
    ("max_torque = nan", "finite"),
    ("max_torque = inf", "finite"),
    ("max_torque = [1.0, 2.0]", "array of 3"),
    ("max_torque = [1.0, 0.0, 2.0]", "element 1 must be positive"),
    ("max_torque = [1.0, true, 2.0]", "element 1 must be a number"),
    ("max_torque = true", "expected a torque bound"),
    ("max_torque = \"big\"", "expected a torque bound"),
    ("max_torqe = 1.0", "max_torque"),
])
def test_bad_limits_name_the_field_and_the_file(tmp_path, text, expect):
    path = _write(tmp_path, "[actuator]\n" + text + "\n")
    with pytest.raises(InputError) as info:
        load_case(path)
    message = str(info.value)
    assert "actuator." in message and str(path) in message and expect in message


def test_missing_key_in_the_table(tmp_path):
    """An empty [actuator] table says what it may hold: a limit or the actuator's errors."""
    with pytest.raises(InputError, match="actuator: an \\[actuator\\] table needs max_torque, "
                                         "scale_error or misalignment_deg"):
        load_case(_write(tmp_path, "[actuator]\n"))


def test_build_rejects_through_case_error():
    base = load_case("cases/paper-1.toml")
    with pytest.raises(CaseError) as info:
        base.with_changes(max_torque=[1.0, 2.0, -3.0])
    assert info.value.field == "max_torque"
    limited = base.with_changes(max_torque=0.3)
    assert limited.with_sample_period(0.5).actuator == limited.actuator  # kept by copies


def test_saturation_box_clips_each_axis_norm_keeps_direction():
    torque = np.array([[3.0, -4.0, 0.5], [3.0, -4.0, 0.5], [3.0, -4.0, 0.5], [0.1, 0.0, 0.0]])
    norm = np.array([np.inf, 2.5, np.inf, 1.0])
    box = np.array([[1.0, 1.0, 1.0], [np.inf] * 3, [np.inf] * 3, [np.inf] * 3])
    delivered, saturated = saturate_torque(torque, norm, box)
    np.testing.assert_array_equal(delivered[0], [1.0, -1.0, 0.5])  # hand-clipped
    direction = torque[1] / np.linalg.norm(torque[1])
    np.testing.assert_allclose(delivered[1], 2.5 * direction, rtol=1e-15)
    np.testing.assert_array_equal(delivered[2:], torque[2:])
    assert saturated.tolist() == [True, True, False, False]


def test_a_command_exactly_on_the_bound_is_not_saturated():
    limit = ActuatorLimit.from_value([1.0, 1.0, 1.0])
    on_bound = np.array([[1.0, -1.0, 0.25]])
    delivered, saturated = saturate_torque(on_bound, [np.inf], [limit.box_bound])
    np.testing.assert_array_equal(delivered, on_bound)
    assert not saturated[0]


def test_batch_stacks_mixed_limits():
    base = load_case("cases/paper-1.toml")
    batch = CaseBatch([base, base.with_changes(max_torque=0.3),
                       base.with_changes(max_torque=[1.0, 2.0, 3.0])])
    assert batch.has_actuator_limit
    np.testing.assert_array_equal(batch.max_torque_norm, [np.inf, 0.3, np.inf])
    np.testing.assert_array_equal(batch.max_torque_box[2], [1.0, 2.0, 3.0])
    assert np.all(np.isinf(batch.max_torque_box[:2]))
    assert not CaseBatch([base]).has_actuator_limit
