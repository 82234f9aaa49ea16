"""Every way of making a case obeys the rules of :meth:`solvers.core.case.Case.build`, with its message.

The ways: the library (``Case.build``, ``with_changes``, ``with_sample_period``), a case file,
a sweep grid, a random family and a sensitivity study (function and command line). Two rules
are checked on each: the triangle inequality of the principal moments (the body
``1000 diag(1.7, 1, 0.3)``, the asymmetry family at a = 0.7, as a sensitivity study of paper
case 1 would make it) and a duration that is a whole number of samples (180 s at 0.7 s).
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from benchmark.cases import random_cases as random_module
from benchmark.cases.casefile import load_case, resolve_case
from benchmark.cli import main
from benchmark.errors import InputError
from benchmark.studies.sensitivity import vary_case
from benchmark.sweep.spec import spec_from_dict
from solvers.core.case import (Case, CaseError, asymmetric_inertia, canonical_unit_quaternion,
                          satisfies_triangle_inequality)

UNPHYSICAL = [1700.0, 1000.0, 300.0]  # 1700 > 1000 + 300
CASE_FILE = """name = "rules"
[body]
inertia = {inertia}
[slew]
duration = 180.0
sample_period = {dt}
q0 = [0.0, 0.0, 1.0, 0.0]
w0 = [0.0, 0.0, 0.055]
qT = [-0.3829, -0.6621, 0.4139, 0.4936]
qT_next = [-0.3840, -0.6675, 0.4101, 0.4886]
"""


@pytest.fixture(scope="module")
def base():
    return load_case(resolve_case("paper-1"))


def _library_error(base, **changes) -> CaseError:
    with pytest.raises(CaseError) as info:
        base.with_changes(**changes)
    return info.value


@pytest.fixture(scope="module")
def triangle_message(base):
    return _library_error(base, inertia=UNPHYSICAL).message


@pytest.fixture(scope="module")
def samples_message(base):
    return _library_error(base, sample_period=0.7).message


def test_the_messages_say_what_is_wrong(triangle_message, samples_message):
    assert triangle_message.startswith("principal moments 1700, 1000, 300 violate the triangle "
                                       "inequality (1700 > 1000 + 300)")
    assert "allow_unphysical_inertia" in triangle_message
    assert samples_message == "duration 180 s is not a whole multiple of sample_period 0.7 s"


# ------------------------------------------------------------------------------ library
def test_case_build(base, triangle_message, samples_message):
    args = dict(name="x", duration=180.0, q0=base.q0, w0=base.w0, qT=base.qT, wT=base.wT)
    with pytest.raises(CaseError) as info:
        Case.build(inertia=UNPHYSICAL, sample_period=1.0, **args)
    assert (info.value.field, info.value.message) == ("inertia", triangle_message)
    with pytest.raises(CaseError) as info:
        Case.build(inertia=[1000.0] * 3, sample_period=0.7, **args)
    assert (info.value.field, info.value.message) == ("duration", samples_message)
    assert isinstance(info.value, ValueError)
    back = pickle.loads(pickle.dumps(info.value))
    assert (back.field, back.message) == (info.value.field, info.value.message)


def test_with_sample_period(base, samples_message):
    """0.7 s on a 180 s case used to give 257 updates and a last segment of 0.8 s."""
    with pytest.raises(CaseError) as info:
        base.with_sample_period(0.7)
    assert info.value.message == samples_message
    assert base.with_sample_period(0.5).n_samples == 360


def test_with_changes_keeps_the_permission_of_paper_3():
    paper_3 = load_case(resolve_case("paper-3"))
    assert paper_3.allow_unphysical_inertia and not satisfies_triangle_inequality(paper_3.inertia)
    assert paper_3.with_changes(duration=60.0).allow_unphysical_inertia
    with pytest.raises(CaseError, match="triangle inequality"):
        paper_3.with_changes(allow_unphysical_inertia=False)


# ------------------------------------------------------------------------------ front ends
def _file_error(tmp_path, inertia, dt) -> InputError:
    path = tmp_path / "rules.toml"
    path.write_text(CASE_FILE.format(inertia=inertia, dt=dt))
    with pytest.raises(InputError) as info:
        load_case(path)
    assert info.value.path == path
    return info.value


def test_case_file(tmp_path, triangle_message, samples_message):
    err = _file_error(tmp_path, UNPHYSICAL, 1.0)
    assert (err.field, err.message) == ("body.inertia", triangle_message)
    err = _file_error(tmp_path, [1000.0] * 3, 0.7)
    assert (err.field, err.message) == ("slew.duration", samples_message)


def _grid_error(parameters) -> InputError:
    with pytest.raises(InputError) as info:
        spec_from_dict({"grid": {"base": "paper-1", "parameters": parameters},
                        "options": {"optimum": False}}, path="spec.toml")
    return info.value


def test_sweep_grid(triangle_message, samples_message):
    err = _grid_error({"inertia_asymmetry": [0.25, 0.7]})
    assert (err.field, err.message) == ("grid.parameters.inertia_asymmetry[1]", triangle_message)
    err = _grid_error({"sample_period": [1.0, 0.7]})
    assert (err.field, err.message) == ("grid.parameters.sample_period[1]", samples_message)


def _random_error() -> InputError:
    with pytest.raises(InputError) as info:
        spec_from_dict({"random": {"n": 2, "seed": 0, "duration": 180.0, "sample_period": 0.7},
                        "options": {"optimum": False}}, path="spec.toml")
    return info.value


def test_random_family(monkeypatch, triangle_message, samples_message):
    err = _random_error()
    assert (err.field, err.message) == ("random.duration", samples_message)
    with pytest.raises(CaseError) as info:
        random_module.random_case(0, 0, duration=180.0, sample_period=0.7)
    assert info.value.message == samples_message
    # the generator only draws bodies that obey the rule; make it draw one that does not, to
    # show its cases are not exempt from Case.build's check
    monkeypatch.setattr(random_module, "_draw_moments",
                        lambda rng, lo, hi, spherical: np.array(UNPHYSICAL))
    with pytest.raises(CaseError) as info:
        random_module.random_case(0, 0)
    assert info.value.message == triangle_message


def test_sensitivity(base, triangle_message, samples_message):
    with pytest.raises(InputError) as info:
        vary_case(base, "asymmetry", 0.7)
    assert info.value.field == "--values"
    assert info.value.message == f"asymmetry = 0.7: {triangle_message}"
    with pytest.raises(InputError) as info:
        vary_case(base, "dt", 0.7)
    assert info.value.message == f"dt = 0.7: {samples_message}"
    assert vary_case(base, "asymmetry", 0.5).n_samples == 180  # the boundary: a thin plate


def test_sensitivity_command_line(tmp_path, capsys, triangle_message):
    code = main(["sensitivity", "paper-1", "--param", "asymmetry", "--values", "0.25,0.7",
                 "--no-optimum", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip() == f"error: --values: asymmetry = 0.7: {triangle_message}"
    assert not list(tmp_path.iterdir())  # rejected before anything ran


# ------------------------------------------------------------------------------ one definition
def test_asymmetry_family_is_one_definition(base):
    """The sweep grid and the sensitivity study make the same body for the same a."""
    spec = spec_from_dict({"grid": {"base": "paper-1",
                                    "parameters": {"inertia_asymmetry": [0.3]}},
                           "options": {"optimum": False}})
    studied = vary_case(base, "asymmetry", 0.3)
    np.testing.assert_array_equal(spec.cases[0].case.inertia, studied.inertia)
    np.testing.assert_array_equal(np.diag(studied.inertia), asymmetric_inertia(base.inertia, 0.3))
    with pytest.raises(CaseError, match=">= 0"):
        asymmetric_inertia(base.inertia, -0.1)


def test_hash_is_the_same_built_in_code_or_read_from_a_file(tmp_path, base):
    """Quaternions are canonicalised in Case.build, so the library path gives the file's hash."""
    raw = np.array([0.1, -0.2, 0.3, 0.9]) / np.sqrt(0.95)
    built = base.with_changes(qT=raw)
    assert np.array_equal(built.qT, canonical_unit_quaternion(raw))
    from benchmark.cases.casefile import dump_case

    path = tmp_path / "x.toml"
    path.write_text(dump_case(built.with_changes(name="x")))
    assert load_case(path).sha256 == built.with_changes(name="x").sha256


@pytest.mark.parametrize("changes, field, words", [
    (dict(inertia=[1000.0, np.nan, 1000.0]), "inertia", "element 1 is NaN"),
    (dict(inertia=[[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), "inertia",
     "not positive definite"),
    (dict(momentum_bias=[2000.0, 0.0, 0.0]), "momentum_bias", "exceeds 1 rad/s"),
    (dict(duration=-1.0), "duration", "must be positive"),
    (dict(q0=[0.0, 0.0, 0.5, 0.0]), "q0", "quaternion norm 0.5 is not within 0.001 of 1"),
    (dict(wT=[0.0, np.inf, 0.0]), "wT", "element 1 is infinity"),
])
def test_other_rules_in_case_build(base, changes, field, words):
    err = _library_error(base, **changes)
    assert err.field == field and words in err.message, str(err)
