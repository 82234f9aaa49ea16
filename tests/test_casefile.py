"""Case files (benchmark.cases.casefile), InputError, and the random-case generator.

Every validation test writes a small TOML file to ``tmp_path`` and checks the ``InputError``'s
path, dotted field and a message fragment. No file under ``cases/`` is read or written here.
"""

import os
import pickle
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from benchmark.cases import casefile
from benchmark.cases.casefile import (
    builtin_case_names,
    canonical_unit_quaternion,
    case_from_dict,
    dump_case,
    load_case,
    resolve_case,
)
from benchmark.errors import InputError
from benchmark.cases.random_cases import random_case, random_cases
from solvers.core.attitude import eigen_angle, quat_normalize
from solvers.core.case import Case

REPO = Path(__file__).resolve().parent.parent

# The paper's agile case 3 (Tanygin, Examples), as the schema example gives it. Its inertia
# violates the triangle inequality (4500 > 2500 + 1500), hence the opt-in flag.
GOOD = """\
name = "paper-3"
description = "Agile slew, asymmetric body"
source = "Tanygin, Examples, case 3"
[body]
inertia = [4500.0, 2500.0, 1500.0]
momentum_bias = [0.0, 0.0, 0.0]
allow_unphysical_inertia = true
[slew]
duration = 180.0
sample_period = 1.0
q0 = [0.0, 0.0, 1.0, 0.0]
w0 = [5.55, 0.0, 0.055]
qT = [-0.3829, -0.6621, 0.4139, 0.4936]
qT_next = [-0.3923, -0.7095, 0.3784, 0.4468]
"""

# Same slew on a spherical body with the target rate given directly (fast to build).
GOOD_WT = """\
name = "sphere"
[body]
inertia = [1000.0, 1000.0, 1000.0]
[slew]
duration = 180.0
sample_period = 1.0
q0 = [0.0, 0.0, 1.0, 0.0]
w0 = [5.55, 0.0, 0.055]
qT = [-0.3829, -0.6621, 0.4139, 0.4936]
wT = [0.0, 0.0, 0.0]
"""


def write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def edit(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


def load_error(tmp_path, text) -> InputError:
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_case(path)
    assert info.value.path == path
    return info.value


def check(err, field, fragment):
    assert err.field == field, str(err)
    assert fragment in err.message, str(err)


# ------------------------------------------------------------------------------ InputError
def test_input_error_str_joins_path_field_message():
    err = InputError("quaternion norm 0.52 is not within 1e-3 of 1", path="cases/x.toml",
                     field="slew.q0")
    assert str(err) == "cases/x.toml: slew.q0: quaternion norm 0.52 is not within 1e-3 of 1"
    assert str(InputError("no law given", field="--laws")) == "--laws: no law given"
    assert str(InputError("bad", path=Path("a.toml"))) == "a.toml: bad"
    assert str(InputError("bad")) == "bad"


def test_input_error_pickles():
    err = InputError("m", path="p.toml", field="slew.q0")
    back = pickle.loads(pickle.dumps(err))
    assert (back.message, back.path, back.field) == ("m", "p.toml", "slew.q0")
    assert str(back) == str(err)


# ------------------------------------------------------------------------------ good files
def test_good_file_loads_with_units_converted(tmp_path):
    case = load_case(write(tmp_path, GOOD))
    assert isinstance(case, Case)
    assert case.name == "paper-3"
    assert case.source == "Tanygin, Examples, case 3"
    np.testing.assert_array_equal(case.inertia, np.diag([4500.0, 2500.0, 1500.0]))
    np.testing.assert_allclose(case.w0, np.radians([5.55, 0.0, 0.055]), rtol=1e-15)
    assert case.target_given == "qT_next"
    assert case.n_samples == 180


def test_optional_keys_default(tmp_path):
    case = load_case(write(tmp_path, GOOD_WT))
    assert case.description == "" and case.source == ""
    np.testing.assert_array_equal(case.momentum_bias, np.zeros(3))
    assert case.target_given == "wT"


def test_integers_accepted_where_floats_expected(tmp_path):
    text = edit(GOOD_WT, "duration = 180.0", "duration = 180")
    text = edit(text, "inertia = [1000.0, 1000.0, 1000.0]", "inertia = [1000, 1000, 1000]")
    text = edit(text, "wT = [0.0, 0.0, 0.0]", "wT = [0, 0, 1]")
    case = load_case(write(tmp_path, text))
    assert case.duration == 180.0 and isinstance(case.duration, float)
    np.testing.assert_allclose(case.wT, np.radians([0.0, 0.0, 1.0]), rtol=1e-15)


def test_inertia_matrix_accepted(tmp_path):
    text = edit(GOOD_WT, "inertia = [1000.0, 1000.0, 1000.0]",
                "inertia = [[1000.0, 10.0, 0.0], [10.0, 900.0, 0.0], [0.0, 0.0, 800.0]]")
    case = load_case(write(tmp_path, text))
    assert case.inertia[0, 1] == case.inertia[1, 0] == 10.0


# ------------------------------------------------------------------------------ validation
def test_malformed_toml_reports_line_and_column(tmp_path):
    text = edit(GOOD_WT, "duration = 180.0", "duration = 180.0.0")
    err = load_error(tmp_path, text)
    assert err.field is None
    assert "invalid TOML at line 5, column" in err.message, str(err)


def test_missing_key(tmp_path):
    err = load_error(tmp_path, edit(GOOD_WT, "q0 = [0.0, 0.0, 1.0, 0.0]\n", ""))
    check(err, "slew.q0", "missing required key")


def test_missing_table(tmp_path):
    text = GOOD_WT.split("[body]")[0] + "[slew]" + GOOD_WT.split("[slew]")[1]
    check(load_error(tmp_path, text), "body", "missing required table")


def test_missing_name(tmp_path):
    check(load_error(tmp_path, edit(GOOD_WT, 'name = "sphere"\n', "")), "name", "missing")


def test_unknown_key_suggests_nearest(tmp_path):
    err = load_error(tmp_path, edit(GOOD_WT, "qT = ", "qt = "))
    check(err, "slew.qt", "unknown key 'qt'; did you mean 'qT'?")
    assert str(err).endswith("slew.qt: unknown key 'qt'; did you mean 'qT'? (valid: duration, "
                             "sample_period, q0, w0, qT, qT_next, wT)")


def test_unknown_key_top_level_and_body(tmp_path):
    check(load_error(tmp_path, edit(GOOD_WT, "name =", "nmae =")), "nmae",
          "did you mean 'name'?")
    text = edit(GOOD_WT, "[slew]", "momentum = [0.0, 0.0, 0.0]\n[slew]")
    check(load_error(tmp_path, text), "body.momentum", "did you mean 'momentum_bias'?")
    text = edit(GOOD_WT, "[slew]", "colour = 'red'\n[slew]")
    check(load_error(tmp_path, text), "body.colour", "(valid: inertia, momentum_bias")
    text = edit(GOOD, "allow_unphysical_inertia", "allow_unphysical")
    check(load_error(tmp_path, text), "body.allow_unphysical",
          "did you mean 'allow_unphysical_inertia'?")


def test_wrong_type(tmp_path):
    check(load_error(tmp_path, edit(GOOD_WT, "q0 = [0.0, 0.0, 1.0, 0.0]", 'q0 = "identity"')),
          "slew.q0", "got a string")
    check(load_error(tmp_path, edit(GOOD_WT, "duration = 180.0", 'duration = "180"')),
          "slew.duration", "expected a number")
    check(load_error(tmp_path, edit(GOOD_WT, 'name = "sphere"', "name = 3")),
          "name", "expected a string")
    check(load_error(tmp_path, edit(GOOD_WT, "[body]", 'description = 1\n[body]')),
          "description", "expected a string")
    check(load_error(tmp_path, edit(GOOD_WT, "w0 = [5.55, 0.0, 0.055]", "w0 = [5.55, 'a', 0]")),
          "slew.w0", "element 1 must be a number")


def test_table_where_value_expected_and_value_where_table_expected(tmp_path):
    text = edit(GOOD_WT, "q0 = [0.0, 0.0, 1.0, 0.0]", "q0 = {x = 0.0}")
    check(load_error(tmp_path, text), "slew.q0", "got a table")
    text = 'body = 3\n' + GOOD_WT.split("[body]")[0].split("\n", 1)[1]
    text = 'name = "x"\nbody = 3\n[slew]' + GOOD_WT.split("[slew]")[1]
    check(load_error(tmp_path, text), "body", "must be a table")


def test_booleans_are_not_numbers(tmp_path):
    check(load_error(tmp_path, edit(GOOD_WT, "duration = 180.0", "duration = true")),
          "slew.duration", "got a boolean")
    check(load_error(tmp_path, edit(GOOD_WT, "wT = [0.0, 0.0, 0.0]", "wT = [0.0, false, 0.0]")),
          "slew.wT", "got a boolean")


def test_wrong_shape(tmp_path):
    check(load_error(tmp_path, edit(GOOD_WT, "w0 = [5.55, 0.0, 0.055]", "w0 = [5.55, 0.0]")),
          "slew.w0", "got an array of 2")
    check(load_error(tmp_path, edit(GOOD_WT, "q0 = [0.0, 0.0, 1.0, 0.0]", "q0 = [0.0, 0.0, 1.0]")),
          "slew.q0", "an array of 4 numbers")
    text = edit(GOOD_WT, "inertia = [1000.0, 1000.0, 1000.0]", "inertia = [1000.0, 1000.0]")
    check(load_error(tmp_path, text), "body.inertia", "got an array of 2")
    text = edit(GOOD_WT, "inertia = [1000.0, 1000.0, 1000.0]",
                "inertia = [[1000.0, 0.0], [0.0, 1000.0], [0.0, 0.0]]")
    check(load_error(tmp_path, text), "body.inertia", "row 0 has 2 elements")


@pytest.mark.parametrize("literal", ["nan", "inf", "-inf"])
def test_nan_and_infinity_rejected(tmp_path, literal):
    text = edit(GOOD_WT, "w0 = [5.55, 0.0, 0.055]", f"w0 = [5.55, {literal}, 0.055]")
    check(load_error(tmp_path, text), "slew.w0", "element 1 is")
    text = edit(GOOD_WT, "sample_period = 1.0", f"sample_period = {literal}")
    check(load_error(tmp_path, text), "slew.sample_period", "must be finite")
    text = edit(GOOD_WT, "inertia = [1000.0, 1000.0, 1000.0]",
                f"inertia = [1000.0, 1000.0, {literal}]")
    check(load_error(tmp_path, text), "body.inertia", "must be finite")


def test_quaternion_all_zeros(tmp_path):
    text = edit(GOOD_WT, "qT = [-0.3829, -0.6621, 0.4139, 0.4936]", "qT = [0, 0, 0, 0]")
    check(load_error(tmp_path, text), "slew.qT", "all zeros")


def test_quaternion_norm_not_unit(tmp_path):
    text = edit(GOOD_WT, "q0 = [0.0, 0.0, 1.0, 0.0]", "q0 = [0.0, 0.0, 0.52, 0.0]")
    err = load_error(tmp_path, text)
    check(err, "slew.q0", "quaternion norm 0.52 is not within 0.001 of 1")
    assert str(err).startswith(f"{err.path}: slew.q0: quaternion norm 0.52")
    text = edit(GOOD, "qT_next = [-0.3923,", "qT_next = [-0.5,")
    check(load_error(tmp_path, text), "slew.qT_next", "quaternion norm")


def test_quaternion_near_unit_is_normalised(tmp_path):
    text = edit(GOOD_WT, "q0 = [0.0, 0.0, 1.0, 0.0]", "q0 = [0.0, 0.0, 1.0009, 0.0]")
    case = load_case(write(tmp_path, text))
    np.testing.assert_array_equal(case.q0, [0.0, 0.0, 1.0, 0.0])


def test_inertia_not_symmetric(tmp_path):
    text = edit(GOOD_WT, "inertia = [1000.0, 1000.0, 1000.0]",
                "inertia = [[1000.0, 10.0, 0.0], [20.0, 900.0, 0.0], [0.0, 0.0, 800.0]]")
    check(load_error(tmp_path, text), "body.inertia", "not symmetric")


def test_inertia_not_positive_definite(tmp_path):
    text = edit(GOOD_WT, "inertia = [1000.0, 1000.0, 1000.0]",
                "inertia = [[1000.0, 2000.0, 0.0], [2000.0, 1000.0, 0.0], [0.0, 0.0, 800.0]]")
    check(load_error(tmp_path, text), "body.inertia", "not positive definite")
    text = edit(GOOD_WT, "inertia = [1000.0, 1000.0, 1000.0]", "inertia = [1000.0, 0.0, 1000.0]")
    check(load_error(tmp_path, text), "body.inertia", "not positive definite")


def test_inertia_triangle_inequality(tmp_path):
    text = edit(GOOD_WT, "inertia = [1000.0, 1000.0, 1000.0]", "inertia = [1.0, 1.0, 2.5]")
    check(load_error(tmp_path, text), "body.inertia", "triangle inequality (2.5 > 1 + 1)")
    # a matrix whose eigenvalues (1, 1, 2.5) violate it although its diagonal does not
    c, s = np.cos(0.3), np.sin(0.3)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    matrix = rot @ np.diag([1.0, 2.5, 1.0]) @ rot.T
    matrix = 0.5 * (matrix + matrix.T)
    rows = ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in matrix)
    text = edit(GOOD_WT, "inertia = [1000.0, 1000.0, 1000.0]", f"inertia = [{rows}]")
    check(load_error(tmp_path, text), "body.inertia", "triangle inequality")


def test_paper_3_inertia_needs_the_opt_in(tmp_path):
    text = edit(GOOD, "allow_unphysical_inertia = true\n", "")
    check(load_error(tmp_path, text), "body.inertia", "allow_unphysical_inertia = true")
    text = edit(GOOD, "allow_unphysical_inertia = true", "allow_unphysical_inertia = 1")
    check(load_error(tmp_path, text), "body.allow_unphysical_inertia", "expected true or false")
    assert "allow_unphysical_inertia" not in dump_case(load_case(write(tmp_path, GOOD_WT)))


def test_inertia_triangle_boundary_accepted(tmp_path):
    """A thin rod or flat plate (I3 = I1 + I2) is allowed, with 1e-9 relative slack."""
    for moments in ("[1.0, 1.0, 2.0]", "[1.0, 1.0, 2.000000000001]"):
        text = edit(GOOD_WT, "inertia = [1000.0, 1000.0, 1000.0]", f"inertia = {moments}")
        load_case(write(tmp_path, text))


@pytest.mark.parametrize("key", ["duration", "sample_period"])
@pytest.mark.parametrize("value", ["0.0", "-1.0"])
def test_times_must_be_positive(tmp_path, key, value):
    old = {"duration": "duration = 180.0", "sample_period": "sample_period = 1.0"}[key]
    text = edit(GOOD_WT, old, f"{key} = {value}")
    check(load_error(tmp_path, text), f"slew.{key}", "must be positive")


def test_duration_whole_multiple_of_sample_period(tmp_path):
    text = edit(GOOD_WT, "duration = 180.0", "duration = 180.5")
    check(load_error(tmp_path, text), "slew.duration", "not a whole multiple of sample_period")
    text = edit(GOOD_WT, "duration = 180.0", "duration = 0.5")
    check(load_error(tmp_path, text), "slew.duration", "not a whole multiple")


def test_duration_multiple_within_rounding_accepted(tmp_path):
    """0.3 / 0.1 = 2.9999999999999996 in floating point: a whole multiple all the same."""
    text = edit(GOOD_WT, "duration = 180.0", "duration = 0.3")
    text = edit(text, "sample_period = 1.0", "sample_period = 0.1")
    assert load_case(write(tmp_path, text)).n_samples == 3


def test_target_both_given(tmp_path):
    text = edit(GOOD, "qT_next =", "wT = [0.0, 0.0, 0.0]\nqT_next =")
    check(load_error(tmp_path, text), "slew", "exactly one of 'qT_next' and 'wT', not both")


def test_target_neither_given(tmp_path):
    text = edit(GOOD_WT, "wT = [0.0, 0.0, 0.0]\n", "")
    check(load_error(tmp_path, text), "slew", "give 'qT_next'")


@pytest.mark.parametrize("name", ["../x", "a b", "", "caf\u00e9", "x.toml"])
def test_bad_name(tmp_path, name):
    text = edit(GOOD_WT, 'name = "sphere"', f'name = "{name}"')
    check(load_error(tmp_path, text), "name", "invalid case name")


def test_unreachable_qT_next_reported_on_field(tmp_path, monkeypatch):
    """Case.build's ValueError (no torque-free motion reaches qT_next) becomes an InputError.

    The least-squares root-find converges for every reachable-looking target we tried (even
    180 deg in one period), so the failure is injected where Case.build looks it up.
    """
    import solvers.core.case_data  # where Case.build looks it up

    def unreachable(*args, **kwargs):
        raise ValueError("no torque-free motion reaches qT_next from qT in one sample period "
                         "(residual 1.00e-02 rad)")

    monkeypatch.setattr(solvers.core.case_data, "implied_target_rate", unreachable)
    text = edit(GOOD_WT, "wT = [0.0, 0.0, 0.0]", "qT_next = [-0.3923, -0.7095, 0.3784, 0.4468]")
    check(load_error(tmp_path, text), "slew.qT_next", "no torque-free motion reaches qT_next")


def test_unreadable_and_non_utf8_files(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(InputError) as info:
        load_case(missing)
    assert info.value.path == missing and "cannot read case file" in info.value.message
    path = tmp_path / "latin1.toml"
    path.write_bytes(GOOD_WT.replace('"sphere"', '"sph\xe8re"').encode("latin-1"))
    with pytest.raises(InputError, match="not UTF-8"):
        load_case(path)


def test_case_from_dict_without_path():
    data = tomllib.loads(edit(GOOD_WT, "q0 = [0.0, 0.0, 1.0, 0.0]", "q0 = [0.0, 0.0, 2.0, 0.0]"))
    with pytest.raises(InputError) as info:
        case_from_dict(data)
    assert info.value.path is None
    assert str(info.value).startswith("slew.q0: quaternion norm 2")
    with pytest.raises(InputError, match="must be a table"):
        case_from_dict([1, 2])


# ------------------------------------------------------------------------------ dump / round trip
def test_round_trip_preserves_sha256(tmp_path):
    for text in (GOOD, GOOD_WT):
        case = load_case(write(tmp_path, text))
        again = load_case(write(tmp_path, dump_case(case), "again.toml"))
        assert again.sha256 == case.sha256
        assert dump_case(again) == dump_case(case)
        assert (again.description, again.source) == (case.description, case.source)
        np.testing.assert_array_equal(again.qT_next, case.qT_next)
        np.testing.assert_array_equal(again.wT, case.wT)


def test_round_trip_matrix_inertia_bias_and_awkward_strings(tmp_path):
    text = edit(GOOD_WT, "inertia = [1000.0, 1000.0, 1000.0]",
                "inertia = [[1000.0, 10.0, -5.0], [10.0, 900.0, 1e-3], [-5.0, 1e-3, 800.0]]\n"
                "momentum_bias = [1.5, -2, 0.25]")
    text = edit(text, 'name = "sphere"',
                'name = "odd_1"\ndescription = "quote \\" backslash \\\\ tab \\t nl \\n \\u0001 '
                '\u00e9\u2014"')
    case = load_case(write(tmp_path, text))
    again = load_case(write(tmp_path, dump_case(case), "again.toml"))
    assert again.sha256 == case.sha256
    assert again.description == case.description == ('quote " backslash \\ tab \t nl \n \x01 '
                                                     "\u00e9\u2014")
    np.testing.assert_array_equal(again.inertia, case.inertia)
    np.testing.assert_array_equal(again.momentum_bias, [1.5, -2.0, 0.25])


def test_dump_uses_the_schema(tmp_path):
    case = load_case(write(tmp_path, GOOD))
    data = tomllib.loads(dump_case(case))
    assert set(data) == {"name", "description", "source", "body", "slew"}
    assert set(data["body"]) == {"inertia", "momentum_bias", "allow_unphysical_inertia"}
    assert data["body"]["allow_unphysical_inertia"] is True
    assert set(data["slew"]) == {"duration", "sample_period", "q0", "w0", "qT", "qT_next"}
    assert data["body"]["inertia"] == [4500.0, 2500.0, 1500.0]
    np.testing.assert_allclose(data["slew"]["w0"], [5.55, 0.0, 0.055], rtol=1e-15)


def test_round_trip_of_random_cases():
    cases = random_cases(40, seed=2024, momentum_bias_max=2.0, slew_angle_range_deg=None)
    for case in cases:
        again = case_from_dict(tomllib.loads(dump_case(case)))
        assert again.sha256 == case.sha256, case.name


def test_round_trip_of_paper_like_quaternions():
    """Four-digit quaternions (as the paper prints them) are normalised to a fixed point of
    normalisation, so reading the dumped file gives bit-identical quaternions."""
    rng = np.random.default_rng(12)
    for _ in range(200):
        qs = [np.round(quat_normalize(rng.standard_normal(4)), 4).tolist() for _ in range(2)]
        data = {"name": "p", "body": {"inertia": [1.0, 1.0, 1.0]},
                "slew": {"duration": 2.0, "sample_period": 1.0, "q0": qs[0], "w0": [0, 0, 1],
                         "qT": qs[1], "wT": np.round(rng.standard_normal(3), 3).tolist()}}
        case = case_from_dict(data)
        assert case_from_dict(tomllib.loads(dump_case(case))).sha256 == case.sha256


def test_canonical_unit_quaternion_is_a_fixed_point():
    rng = np.random.default_rng(3)
    for _ in range(500):
        q = rng.standard_normal(4) * rng.uniform(0.5, 2.0)
        u = canonical_unit_quaternion(q)
        np.testing.assert_array_equal(quat_normalize(u), u)
        np.testing.assert_array_equal(canonical_unit_quaternion(u), u)
        assert np.max(np.abs(u - q / np.linalg.norm(q))) <= 4 * np.finfo(float).eps


def test_dump_rejects_unwritable_name():
    case = Case.build("bad name", [1.0, 1.0, 1.0], 2.0, 1.0, [0, 0, 0, 1], [0, 0, 0],
                      [0, 0, 0, 1], wT=[0, 0, 0])
    with pytest.raises(ValueError, match="cannot be written"):
        dump_case(case)


@pytest.mark.parametrize("name", builtin_case_names())
def test_shipped_cases_load_and_round_trip(name, tmp_path):
    case = load_case(resolve_case(name))
    assert case.name == name
    again = load_case(write(tmp_path, dump_case(case)))
    assert again.sha256 == case.sha256


# ------------------------------------------------------------------------------ names
def test_resolve_paths_are_returned_as_given():
    assert resolve_case("x.toml") == Path("x.toml")
    assert resolve_case("some/dir/paper-1") == Path("some/dir/paper-1")
    assert resolve_case(Path("paper-1")) == Path("paper-1")


def test_builtin_dir_is_repo_cases():
    assert casefile._BUILTIN_DIR == REPO / "cases"


def test_resolve_bare_name_in_builtin_dir(tmp_path, monkeypatch):
    builtin = tmp_path / "repo_cases"
    builtin.mkdir()
    write(builtin, GOOD, "paper-3.toml")
    write(builtin, GOOD_WT, "sphere.toml")
    monkeypatch.setattr(casefile, "_BUILTIN_DIR", builtin)
    monkeypatch.chdir(tmp_path)
    assert builtin_case_names() == ["paper-3", "sphere"]
    assert resolve_case("paper-3") == builtin / "paper-3.toml"
    assert load_case(resolve_case("sphere")).name == "sphere"


def test_resolve_bare_name_falls_back_to_cwd_cases(tmp_path, monkeypatch):
    monkeypatch.setattr(casefile, "_BUILTIN_DIR", tmp_path / "absent")
    (tmp_path / "cases").mkdir()
    write(tmp_path / "cases", GOOD_WT, "local-1.toml")
    monkeypatch.chdir(tmp_path)
    assert builtin_case_names() == []
    assert resolve_case("local-1") == Path("cases") / "local-1.toml"


def test_resolve_unknown_name_lists_builtin_names(tmp_path, monkeypatch):
    builtin = tmp_path / "repo_cases"
    builtin.mkdir()
    for name in ("paper-1", "paper-2", "paper-3"):
        write(builtin, GOOD_WT, f"{name}.toml")
    monkeypatch.setattr(casefile, "_BUILTIN_DIR", builtin)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError) as info:
        resolve_case("paper-4")
    msg = str(info.value)
    assert "unknown case 'paper-4'" in msg
    assert "built-in cases: paper-1, paper-2, paper-3" in msg
    assert "did you mean 'paper-" in msg
    monkeypatch.setattr(casefile, "_BUILTIN_DIR", tmp_path / "absent")
    with pytest.raises(InputError, match="no built-in cases installed"):
        resolve_case("paper-4")


# ------------------------------------------------------------------------------ generator
def test_generator_is_deterministic_and_independent_of_n():
    a = random_cases(6, seed=17)
    b = random_cases(6, seed=17)
    c = random_cases(3, seed=17)
    assert [x.sha256 for x in a] == [x.sha256 for x in b]
    assert [x.sha256 for x in c] == [x.sha256 for x in a[:3]]
    assert random_case(17, 4).sha256 == a[4].sha256
    assert [x.name for x in a] == [f"random-17-{i}" for i in range(6)]
    other = random_cases(6, seed=18)
    assert not {x.sha256 for x in a} & {x.sha256 for x in other}
    assert len({x.sha256 for x in a}) == 6


def test_generator_respects_its_ranges():
    lo, hi, max_rate, bias_max = 200.0, 900.0, 3.0, 4.0
    cases = random_cases(60, seed=5, duration=60.0, sample_period=0.5, max_rate_deg_s=max_rate,
                         inertia_range=(lo, hi), slew_angle_range_deg=(30.0, 100.0),
                         momentum_bias_max=bias_max)
    for case in cases:
        moments = np.diag(case.inertia)
        np.testing.assert_array_equal(case.inertia, np.diag(moments))
        assert np.all((moments >= lo) & (moments <= hi))
        assert np.all(2 * moments <= moments.sum())
        assert case.duration == 60.0 and case.sample_period == 0.5
        assert case.target_given == "wT"
        for w in (case.w0, case.wT):
            assert np.degrees(np.linalg.norm(w)) <= max_rate * (1 + 1e-12)
        assert np.linalg.norm(case.momentum_bias) <= bias_max * (1 + 1e-12)
        angle = np.degrees(float(eigen_angle(case.q0, case.qT)))
        assert 30.0 - 1e-9 <= angle <= 100.0 + 1e-9
        np.testing.assert_array_equal(quat_normalize(case.q0), case.q0)
    # the draws spread over the ranges (not stuck at one value)
    assert np.ptp([np.degrees(c.slew_angle) for c in cases]) > 40.0
    assert np.ptp([c.inertia[0, 0] for c in cases]) > 0.5 * (hi - lo)


def test_generator_defaults_and_options():
    for case in random_cases(5, seed=1, spherical=True):
        assert case.is_spherical()
        np.testing.assert_array_equal(case.momentum_bias, np.zeros(3))
    rest = random_cases(3, seed=1, max_rate_deg_s=0.0)
    assert all(not np.any(c.w0) and not np.any(c.wT) for c in rest)
    assert random_cases(0, seed=1) == []


@pytest.mark.parametrize("kwargs", [
    dict(n=-1), dict(seed=-3), dict(inertia_range=(0.0, 10.0)), dict(inertia_range=(5.0, 1.0)),
    dict(slew_angle_range_deg=(10.0, 200.0)), dict(max_rate_deg_s=-1.0),
    dict(momentum_bias_max=float("nan")), dict(duration=10.0, sample_period=3.0),
])
def test_generator_rejects_bad_arguments(kwargs):
    args = dict(n=2, seed=0)
    args.update(kwargs)
    with pytest.raises(ValueError):
        random_cases(args.pop("n"), args.pop("seed"), **args)


# ------------------------------------------------------------------------------ command line
_HAS_CLI = (REPO / "benchmark" / "cli" / "__init__.py").exists()


def _run_cli(tmp_path, *args):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    return subprocess.run(
        [sys.executable, "-m", "benchmark", "run", *map(str, args), "--no-optimum",
         "--out", str(tmp_path / "out")],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=300,
    )


@pytest.mark.skipif(not _HAS_CLI, reason="benchmark/cli/ not written yet")
@pytest.mark.parametrize("old, new, field", [
    ("q0 = [0.0, 0.0, 1.0, 0.0]", "q0 = [0.0, 0.0, 0.52, 0.0]", "slew.q0"),
    ("qT = ", "qt = ", "slew.qt"),
    ("inertia = [1000.0, 1000.0, 1000.0]", "inertia = [1.0, 1.0, 5.0]", "body.inertia"),
    ("duration = 180.0", "duration = 180.5", "slew.duration"),
])
def test_cli_reports_bad_case_file_with_status_2(tmp_path, old, new, field):
    path = write(tmp_path, edit(GOOD_WT, old, new), "bad.toml")
    proc = _run_cli(tmp_path, path)
    assert proc.returncode == 2, proc.stderr
    assert f"error: {path}: {field}: " in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.skipif(not _HAS_CLI, reason="benchmark/cli/ not written yet")
def test_cli_reports_malformed_toml_with_status_2(tmp_path):
    path = write(tmp_path, edit(GOOD_WT, "duration = 180.0", "duration = = 180.0"), "bad.toml")
    proc = _run_cli(tmp_path, path)
    assert proc.returncode == 2, proc.stderr
    assert f"error: {path}: invalid TOML at line 5" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.skipif(not _HAS_CLI, reason="benchmark/cli/ not written yet")
def test_cli_reports_unknown_case_name_with_status_2(tmp_path):
    proc = _run_cli(tmp_path, "no-such-case-xyz")
    assert proc.returncode == 2, proc.stderr
    assert "error: unknown case 'no-such-case-xyz'" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_momentum_bias_far_too_large_for_the_inertia(tmp_path):
    """A 1e3 N m s bias on a 2 kg m^2 body (|h|/I = 500 rad/s) would stall the torque-free
    coasts; it is rejected with the field named."""
    from benchmark.cases.casefile import load_case
    from benchmark.errors import InputError

    text = (REPO / "cases" / "spherical-rest.toml").read_text().replace(
        "inertia = [1000.0, 1000.0, 1000.0]",
        "inertia = [2.0, 2.0, 2.0]\nmomentum_bias = [1000.0, 0.0, 0.0]")
    path = tmp_path / "bias.toml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_case(path)
    assert info.value.field == "body.momentum_bias" and "rad/s" in info.value.message
