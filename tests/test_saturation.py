"""Saturating laws: the actuator limit applied by the shared loop, in both simulators.

Reference values are analytic unless stated: a test law with a known torque profile
``M(t) = A sin(pi t / T)`` on a spherical body at rest (Euler's equations reduce to
``w' = M / I``), whose saturated torque, final rate, attitude, J_M and saturated fraction
follow in closed form (or by scipy's quad of the closed-form rate, for the attitude).
"""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from solvers.core.actuator import saturate_torque
from solvers.core.attitude import eigen_angle
from solvers.core.case import Case
from solvers.laws import SlewLaw
from solvers.simulators.batch import simulate_batch
from solvers.simulators.rk4 import time_above_zero
from solvers.simulators.simulate import simulate

HERE = Path(__file__).resolve()
T, DT, INERTIA = 10.0, 1.0, 10.0


class SineTorqueLaw(SlewLaw):
    """``M(t) = amplitude sin(pi t / T)`` (N m, body axes), open loop: a known profile."""

    name = "sine-torque"

    def __init__(self, cases, amplitude=(0.0, 0.0, 0.5), feedback=False):
        super().__init__(cases)
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.feedback = bool(feedback)  # drive the state-feedback path of the integrators

    def update_times(self):
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def update(self, t, q_measured, w_measured=None):
        return None

    @property
    def state_feedback(self):
        return self.feedback

    def command(self, t, q, w):
        torque = self.amplitude * math.sin(math.pi * float(t) / self.cases.duration)
        return np.broadcast_to(torque, (self.cases.n, 3)).copy(), None, None


SPEC = f"{HERE}:SineTorqueLaw"


def _case(max_torque):
    return Case.build(name="sine", inertia=[INERTIA] * 3, duration=T, sample_period=DT,
                      q0=[0.0, 0.0, 0.0, 1.0], w0=[0.0, 0.0, 0.0],
                      qT=[0.0, 0.0, math.sin(0.5), math.cos(0.5)], wT=[0.0, 0.0, 0.0],
                      max_torque=max_torque)


def _axis(A, b):
    """Closed form for one axis: ``m(t) = clip(A sin(pi t/T), -b, b)``, A >= 0.

    Returns (saturated interval (t1, t2) or None, int m dt, int m^2 dt, rate w(t) callable)."""
    if A <= b:
        t1 = t2 = None
        impulse = 2 * A * T / math.pi
        energy = A**2 * T / 2
    else:
        t1 = T / math.pi * math.asin(b / A)
        t2 = T - t1
        impulse = 2 * A * T / math.pi * (1 - math.cos(math.pi * t1 / T)) + b * (t2 - t1)
        energy = (2 * A**2 * (t1 / 2 - T / (4 * math.pi) * math.sin(2 * math.pi * t1 / T))
                  + b**2 * (t2 - t1))

    def rate(t):
        return quad(lambda s: min(A * math.sin(math.pi * s / T), b), 0.0, t,
                    points=[x for x in (t1, t2) if x is not None and x < t])[0] / INERTIA

    return (None if t1 is None else (t1, t2)), impulse, energy, rate


@pytest.mark.parametrize("feedback", [False, True], ids=["feedforward", "state-feedback"])
def test_norm_bound_on_one_axis_against_the_closed_form(feedback):
    A, b = 0.5, 0.37
    (t1, t2), impulse, energy, rate = _axis(A, b)
    case = _case(b)
    fraction = (t2 - t1) / T  # 0.4953...: onsets inside segments (t1 = 2.64 s)
    theta = quad(rate, 0.0, T, points=[t1, t2], epsabs=1e-13)[0]
    q_exact = np.array([0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2)])
    ref = simulate(case, SineTorqueLaw(case, (0.0, 0.0, A), feedback))
    batch = simulate_batch([case], SPEC, amplitude=(0.0, 0.0, A), feedback=feedback)[0]
    for result, rtol in ((ref, 1e-9), (batch, 1e-7)):
        assert result.status == "ok"
        assert result.saturated_fraction == pytest.approx(fraction, rel=rtol)
        assert result.J_M == pytest.approx(energy, rel=rtol)
        assert result.w_T[2] == pytest.approx(impulse / INERTIA, rel=rtol)
        assert abs(result.w_T[0]) + abs(result.w_T[1]) < 1e-15
        assert eigen_angle(result.q_T, q_exact) < rtol * theta
        assert result.peak_torque == pytest.approx(b, rel=1e-12)  # applied, not commanded


def test_box_bound_clips_each_axis_against_the_closed_form():
    A = (0.5, 0.8, 0.0)
    bounds = (0.3, 0.6, 1.0)
    case = _case(list(bounds))
    axes = [_axis(a, bi) for a, bi in zip(A, bounds)]
    # saturated while any axis is: the union of the two intervals (x: asin(0.6), y: asin(0.75))
    intervals = [ax[0] for ax in axes if ax[0] is not None]
    fraction = (max(t2 for _, t2 in intervals) - min(t1 for t1, _ in intervals)) / T
    energy = sum(ax[2] for ax in axes)
    w_exact = np.array([ax[1] for ax in axes]) / INERTIA
    for result, rtol in ((simulate(case, SineTorqueLaw(case, A)), 1e-9),
                         (simulate_batch([case], SPEC, amplitude=A)[0], 1e-7)):
        assert result.saturated_fraction == pytest.approx(fraction, rel=rtol)
        assert result.J_M == pytest.approx(energy, rel=rtol)
        np.testing.assert_allclose(result.w_T, w_exact, rtol=rtol, atol=1e-15)


def test_a_limit_that_is_never_reached_changes_nothing(paper_cases):
    base = paper_cases["paper-1"].with_changes(duration=20.0)
    far = base.with_changes(max_torque=1000.0)
    for law in ("lagrange", "osculating"):
        plain, limited = simulate(base, law), simulate(far, law)
        assert limited.saturated_fraction == 0.0 and plain.saturated_fraction is None
        for key in ("J_M", "Jr", "peak_torque", "err_T_deg", "err_T_next_deg",
                    "rate_err_T_deg_s"):
            assert getattr(limited, key) == getattr(plain, key), (law, key)  # bit-identical
        np.testing.assert_array_equal(limited.history["M"], plain.history["M"])
        (b_plain,), (b_limited,) = simulate_batch([base], law), simulate_batch([far], law)
        assert b_limited.J_M == b_plain.J_M and b_limited.w_T.tolist() == b_plain.w_T.tolist()


@pytest.mark.parametrize("law", ["lagrange", "osculating"])
@pytest.mark.parametrize("limit", [2.5, [1.5, 1.5, 1.5]], ids=["norm", "box"])
def test_batch_and_reference_agree_under_saturation(paper_cases, law, limit):
    # paper-1 shortened to 60 s peaks near 3.5 N m: both limits are active, with onsets
    case = paper_cases["paper-1"].with_changes(duration=60.0, max_torque=limit)
    ref = simulate(case, law)
    (batch,) = simulate_batch([case], law)
    assert 0.05 < ref.saturated_fraction < 0.95
    assert batch.saturated_fraction == pytest.approx(ref.saturated_fraction, abs=1e-6)
    assert batch.J_M == pytest.approx(ref.J_M, rel=1e-6)
    assert batch.err_T_deg == pytest.approx(ref.err_T_deg, rel=1e-5, abs=1e-8)
    M = ref.history["M"]
    if np.ndim(limit) == 0:
        assert np.max(np.linalg.norm(M, axis=1)) <= limit * (1 + 1e-12)
    else:
        assert np.max(np.abs(M)) <= limit[0] * (1 + 1e-12)


def test_tight_limit_misses_the_target_without_crashing(paper_cases):
    case = paper_cases["paper-1"].with_changes(duration=60.0, max_torque=0.5)  # peak 3.5 N m
    for result in (simulate_batch([case], "osculating")[0],
                   simulate_batch([case], "lagrange")[0]):
        assert result.status == "ok"
        assert result.saturated_fraction > 0.5
        assert result.err_T_deg > 1.0 and result.rate_err_T_deg_s > 0.01  # says so, in errors
        assert result.peak_torque <= 0.5 * (1 + 1e-12)


def test_mixed_batch_keeps_unlimited_neighbours(paper_cases):
    base = paper_cases["paper-1"].with_changes(duration=60.0)
    limited = base.with_changes(max_torque=2.5)
    plain, sat = simulate_batch([base, limited], "lagrange")
    assert plain.saturated_fraction is None and sat.saturated_fraction > 0
    assert plain.J_M == pytest.approx(simulate_batch([base], "lagrange")[0].J_M, rel=1e-8)
    assert sat.J_M == pytest.approx(simulate_batch([limited], "lagrange")[0].J_M, rel=1e-12)


def test_plugin_law_saturates_without_change(paper_cases):
    spec = (f"{HERE.parent.parent / 'examples/plugin-law/src/slewbench_example_laws/pd.py'}"
            ":EigenAxisPD")
    case = paper_cases["paper-1"].with_changes(duration=60.0, max_torque=[0.2, 0.2, 0.2])
    (result,) = simulate_batch([case], spec)
    assert result.status == "ok" and result.saturated_fraction > 0
    assert result.peak_torque <= math.sqrt(3) * 0.2 * (1 + 1e-12)


def test_delivered_torque_is_the_one_rule():
    """Box: per-axis clip; norm: scaled along the command (hand values, 3-4-0 triangle)."""
    torque = np.array([[3.0, -4.0, 0.0], [3.0, -4.0, 0.0]])
    delivered, flag = saturate_torque(torque, [np.inf, 2.5], [[1.0, 2.0, 1.0], [np.inf] * 3])
    np.testing.assert_allclose(delivered, [[1.0, -2.0, 0.0], [1.5, -2.0, 0.0]], rtol=1e-15)
    assert flag.tolist() == [True, True]


def test_time_above_zero_is_exact_for_parabolas():
    # g(t) = (t - 0.3)(0.8 - t) on [0, 1] in one step, and split in 4 steps: 0.5 s positive
    for steps in (1, 4):
        edges = np.linspace(0.0, 1.0, steps + 1)
        g = lambda t: (t - 0.3) * (0.8 - t)  # noqa: E731
        mids = 0.5 * (edges[1:] + edges[:-1])
        total = time_above_zero(g(edges[:-1]), g(mids), g(edges[1:]), 1.0 / steps)
        assert total == pytest.approx(0.5, rel=1e-14)
    # constant sign and a linear function with its root inside the step
    assert time_above_zero(np.array([1.0]), np.array([2.0]), np.array([1.0]), 2.0) == 2.0
    assert time_above_zero(np.array([-1.0]), np.array([0.0]), np.array([1.0]), 2.0) == \
        pytest.approx(1.0, rel=1e-15)


# ------------------------------------------------------------------ studies, sweeps, tables
def test_sensitivity_parameters_set_the_limit(paper_cases):
    from benchmark.errors import InputError
    from benchmark.studies.sensitivity import vary_case

    base = paper_cases["paper-1"]
    assert vary_case(base, "max_torque", 0.3).actuator.norm_bound == 0.3
    assert vary_case(base, "max_torque_box", 0.2).actuator.box_bound == (0.2, 0.2, 0.2)
    with pytest.raises(InputError) as info:
        vary_case(base, "max_torque", -0.1)
    assert info.value.field == "--values" and "must be positive" in str(info.value)


def test_sensitivity_cli_rejects_a_bad_bound(tmp_path, capsys):
    from benchmark.cli import main

    assert main(["sensitivity", "paper-1", "--param", "max_torque", "--values", "0.3,0",
                 "--out", str(tmp_path), "--no-optimum"]) == 2
    err = capsys.readouterr().err
    assert "--values" in err and "max_torque = 0.0" in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())


def test_sweep_grid_max_torque_and_its_errors():
    from benchmark.errors import InputError
    from benchmark.sweep.spec import spec_from_dict

    def spec(parameters):
        return spec_from_dict({"grid": {"base": "paper-1", "parameters": parameters},
                               "options": {"optimum": False}})

    cases = spec({"max_torque": [1.0, 0.3]}).cases
    assert [c.case.actuator.norm_bound for c in cases] == [1.0, 0.3]
    assert spec({"max_torque_box": [0.2]}).cases[0].case.actuator.kind == "box"
    for parameters, field in (({"max_torque": [1.0, -0.3]}, "grid.parameters.max_torque[1]"),
                              ({"max_torque": [1.0, 1.0]}, "grid.parameters.max_torque"),
                              ({"max_torque": [1.0], "max_torque_box": [1.0]},
                               "grid.parameters.max_torque_box")):
        with pytest.raises(InputError) as info:
            spec(parameters)
        assert info.value.field == field, str(info.value)


def test_run_table_has_the_saturation_column_only_with_a_limit(paper_cases):
    from benchmark.run import RunOptions, run_case
    from benchmark.report.tables import format_markdown

    base = paper_cases["paper-1"].with_changes(duration=20.0)
    options = RunOptions(laws=("lagrange",), optimum=None, curvature_audit=False)
    plain = {"cases": [run_case(base, options)["entry"]]}
    limited_entry = run_case(base.with_changes(max_torque=[5.0, 5.0, 5.0]), options)["entry"]
    assert limited_entry["actuator"] == {"kind": "box", "max_torque": [5.0, 5.0, 5.0]}
    assert "actuator" not in plain["cases"][0]
    assert "saturated" not in format_markdown(plain)
    table = format_markdown({"cases": [plain["cases"][0], limited_entry]})
    header, _, row_plain, row_limited = table.splitlines()[:4]
    assert "saturated [of T]" in header
    fraction = limited_entry["laws"]["lagrange"]["saturated_fraction"]
    assert 0 < fraction <= 1 and f"{fraction:.2%}" in row_limited
    assert row_plain.split("|")[header.split("|").index(" saturated [of T] ")].strip() == "-"
