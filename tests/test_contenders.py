"""The field's standard contenders: quaternion-feedback and eigen-axis-ramp.

Independent checks, not captured outputs: the ramp's cost against its closed form (derived
here with sympy, and for an asymmetric body with bias by exact polynomial quadrature of the
feed-forward along the reference), the quaternion feedback's eigen-axis property and its
terminal error against the linear critically damped loop, the scope of the ramp
(not_applicable), the two simulators against each other, and the options.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from benchmark.cli import main
from solvers.core.attitude import (
    eigen_angle,
    quat_conjugate,
    quat_from_rotvec,
    quat_multiply,
    relative_rotvec,
    rotation_matrix,
    rotvec_from_quat,
)
from solvers.core.case import Case, CaseBatch
from solvers.core.dynamics import TargetMotion
from solvers.laws import get_law, resolve_law
from solvers.simulators.batch import simulate_batch
from solvers.simulators.simulate import simulate

# a generic (non-principal) asymmetric inertia, kg m^2, and a momentum bias, N m s
ASYM_INERTIA = np.array([[1200.0, 80.0, -45.0], [80.0, 900.0, 60.0], [-45.0, 60.0, 500.0]])
ASYM_BIAS = np.array([3.0, -2.0, 5.0])
Q0 = np.array([0.1, -0.3, 0.2, 0.9274])  # a generic start attitude (normalised by the case)


def rest_case(angle_deg, axis, inertia=1000.0, bias=None, duration=20.0, sample_period=1.0,
              name="rest"):
    """Rest-to-rest slew through ``angle_deg`` about the body ``axis`` (at q0)."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    inertia = np.eye(3) * inertia if np.ndim(inertia) == 0 else np.asarray(inertia, float)
    q0 = Q0 / np.linalg.norm(Q0)
    qT = quat_multiply(q0, quat_from_rotvec(np.radians(angle_deg) * axis))
    return Case.build(name=name, inertia=inertia, duration=duration,
                      sample_period=sample_period, q0=q0,
                      w0=np.zeros(3), qT=qT, wT=np.zeros(3), momentum_bias=bias)


# ---------------------------------------------------------------------------------------------
# the ramp-coast-ramp family, derived independently
# ---------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=None)
def ramp_pieces():
    """The profile by integrating its acceleration: ((lo, hi), accel, rate, angle) per phase."""
    t, T, tau, a = sp.symbols("t T tau a", positive=True)
    pieces, rate0, angle0 = [], sp.Integer(0), sp.Integer(0)
    for (lo, hi), acc in zip([(0, tau), (tau, T - tau), (T - tau, T)], [a, 0, -a]):
        rate = rate0 + sp.integrate(acc, (t, lo, t))
        angle = angle0 + sp.integrate(rate, (t, lo, t))
        pieces.append(((lo, hi), sp.sympify(acc), rate, angle))
        rate0, angle0 = rate.subs(t, hi), angle.subs(t, hi)
    return (t, T, tau, a), pieces, sp.simplify(rate0), sp.simplify(angle0)


def test_ramp_family_cost_is_least_at_a_third_and_one_eighth_above_the_cubic():
    """J = 2 I^2 Phi^2 / (tau (T - tau)^2), least at tau = T/3 (13.5 I^2 Phi^2 / T^3), 9/8 of
    the rest-to-rest cubic's 12 I^2 Phi^2 / T^3: derived with sympy from the profile."""
    (t, T, tau, a), pieces, rate_T, angle_T = ramp_pieces()
    I, Phi = sp.symbols("I Phi", positive=True)
    assert rate_T == 0  # arrives at rest
    (a_sol,) = sp.solve(sp.Eq(angle_T, Phi), a)
    J = sum(sp.integrate((I * acc) ** 2, (t, lo, hi)) for (lo, hi), acc, _, _ in pieces)
    J = sp.simplify(J.subs(a, a_sol))
    assert sp.simplify(J - 2 * I**2 * Phi**2 / (tau * (T - tau) ** 2)) == 0
    stationary = [s for s in sp.solve(sp.diff(J, tau), tau) if sp.simplify(s - T / 2) != 0
                  and (s / T).is_positive and sp.simplify(s / T - sp.Rational(1, 2)).is_negative]
    assert stationary == [T / 3]
    assert sp.simplify(sp.diff(J, tau, 2).subs(tau, T / 3)) .is_positive
    J_opt = sp.simplify(J.subs(tau, T / 3))
    assert sp.simplify(J_opt - sp.Rational(27, 2) * I**2 * Phi**2 / T**3) == 0
    s = sp.symbols("s")
    cubic = Phi * (3 * s**2 - 2 * s**3)  # phi(t) with s = t/T, rest to rest
    J_cubic = sp.integrate((I * sp.diff(cubic, s, 2) / T**2) ** 2 * T, (s, 0, 1))
    assert sp.simplify(J_cubic - 12 * I**2 * Phi**2 / T**3) == 0
    assert sp.simplify(J_opt / J_cubic) == sp.Rational(9, 8)
    assert sp.simplify(J.subs(tau, T / 2) - 16 * I**2 * Phi**2 / T**3) == 0  # bang-bang


def closed_form_J(I, Phi, T, tau):
    return 2.0 * I**2 * Phi**2 / (tau * (T - tau) ** 2)


@pytest.mark.parametrize("fraction", [1.0 / 3.0, 0.23])
def test_ramp_on_a_spherical_body_costs_the_closed_form(fraction):
    """Spherical rest to rest: J_M = 2 I^2 Phi^2 / (tau (T - tau)^2) to 1e-6 (the feed-forward
    is exact, the feedback stays ~0), 1.125 times the cubic at tau = T/3, err_T ~ 0. tau =
    0.23 T = 4.6 s is between samples (an extra update time); the bang-bang end of the family
    (0.5) is checked through the command line in test_options_change_the_result_..."""
    case = rest_case(100.0, [1.0, 2.0, 2.0], duration=20.0, sample_period=2.0)
    T, tau, Phi = case.duration, fraction * case.duration, float(eigen_angle(case.q0, case.qT))
    r = simulate(case, "eigen-axis-ramp", accel_fraction=fraction)
    assert r.status == "ok"
    assert r.J_M == pytest.approx(closed_form_J(1000.0, Phi, T, tau), rel=1e-6)
    if fraction == 1.0 / 3.0:
        assert r.J_M / (12.0 * 1000.0**2 * Phi**2 / T**3) == pytest.approx(1.125, rel=1e-6)
    assert r.err_T_deg < 1e-8 and r.rate_err_T_deg_s < 1e-8


def test_ramp_update_times_hold_the_switches():
    """The acceleration jumps at tau and T - tau: both are update times (sorted, unique, from
    0), so no segment contains a torque jump; a switch on a sample time is not doubled."""
    case = rest_case(100.0, [1.0, 2.0, 2.0], duration=20.0)
    law = get_law("eigen-axis-ramp")(case, accel_fraction=0.23)
    times = law.update_times()
    assert times[0] == 0.0 and np.all(np.diff(times) > 0) and times[-1] < 20.0
    assert set(np.round(times, 12)) == set(np.arange(20.0)) | {4.6, 15.4}
    third = get_law("eigen-axis-ramp")(rest_case(50.0, [0, 0, 1], duration=18.0)).update_times()
    assert np.array_equal(third, np.arange(18.0))  # tau = 6 s and 12 s are sample times
    bang = get_law("eigen-axis-ramp")(case, accel_fraction=0.5).update_times()
    assert np.array_equal(bang, np.arange(20.0))


def ramp_feedforward_J(case, fraction):
    """int |M_ff|^2 along the reference, M_ff = phi'' I e + phi'^2 e x I e + phi' e x h (the
    rate phi' e is constant in direction): the profile from ramp_pieces, the integrand a
    polynomial of degree 4 on each phase, integrated exactly by 8-point Gauss-Legendre."""
    (t, T, tau, a), pieces, _, angle_T = ramp_pieces()
    phi = rotvec_from_quat(quat_multiply(quat_conjugate(case.q0), case.qT))
    Phi = float(np.linalg.norm(phi))
    e = phi / Phi
    Ie, h = case.inertia @ e, case.momentum_bias
    values = {T: case.duration, tau: fraction * case.duration}
    values[a] = sp.solve(sp.Eq(angle_T.subs(values), Phi), a)[0]
    nodes, weights = np.polynomial.legendre.leggauss(8)
    total = 0.0
    for (lo, hi), acc, rate, _ in pieces:
        lo, hi = (float(sp.sympify(x).subs(values)) for x in (lo, hi))
        ts = 0.5 * (hi - lo) * nodes + 0.5 * (hi + lo)
        acc_t = np.broadcast_to(sp.lambdify(t, acc.subs(values))(ts), ts.shape)
        rate_t = np.broadcast_to(sp.lambdify(t, rate.subs(values))(ts), ts.shape)
        M = (acc_t[:, None] * Ie + rate_t[:, None] ** 2 * np.cross(e, Ie)
             + rate_t[:, None] * np.cross(e, h))
        total += 0.5 * (hi - lo) * float(weights @ np.sum(M * M, axis=1))
    return total


def test_ramp_on_an_asymmetric_body_with_bias_flies_the_profile():
    """Generic inertia and a momentum bias: the feed-forward carries the gyroscopic term, the
    body arrives within 1e-6 deg and J_M is the feed-forward's along the reference."""
    case = rest_case(120.0, [0.3, -1.0, 0.6], inertia=ASYM_INERTIA, bias=ASYM_BIAS,
                     duration=20.0, sample_period=2.0)
    r = simulate(case, "eigen-axis-ramp")
    assert r.status == "ok"
    assert r.err_T_deg < 1e-6 and r.rate_err_T_deg_s < 1e-6
    assert r.J_M == pytest.approx(ramp_feedforward_J(case, 1.0 / 3.0), rel=1e-6)


# ---------------------------------------------------------------------------------------------
# scope: rest to rest only
# ---------------------------------------------------------------------------------------------
def test_ramp_is_not_applicable_to_the_moving_target_of_paper_1(paper_cases, tmp_path,
                                                                 capsys):
    assert main(["run", "paper-1", "--laws", "eigen-axis-ramp", "--no-optimum", "--out",
                 str(tmp_path)]) == 0
    capsys.readouterr()
    summary = json.loads((Path(tmp_path) / "summary.json").read_text())
    entry = summary["cases"][0]["laws"]["eigen-axis-ramp"]
    reason = "eigen-axis-ramp is rest to rest: w0 = 0.055 deg/s, wT = 0.957474 deg/s"
    assert entry["status"] == "not_applicable" and entry["message"] == reason
    assert entry["J_M"] is None and entry["err_T_deg"] is None
    (batched,) = simulate_batch([paper_cases["paper-1"]], "eigen-axis-ramp")
    assert (batched.status, batched.message, batched.J_M) == ("not_applicable", reason, None)
    # in a batch with rest-to-rest cases: test_ramp_simulators_agree_on_paper_like_cases


# ---------------------------------------------------------------------------------------------
# quaternion feedback
# ---------------------------------------------------------------------------------------------
def test_quaternion_feedback_turns_an_asymmetric_body_about_the_eigen_axis():
    """K = k I, C = c I and the gyroscopic term: from rest the rotation q0^-1 q(t) keeps the
    eigen-axis of q0^-1 qT to round-off (generic inertia with products, momentum bias)."""
    case = rest_case(120.0, [0.3, -1.0, 0.6], inertia=ASYM_INERTIA, bias=ASYM_BIAS,
                     duration=20.0)
    r = simulate(case, "quaternion-feedback")
    assert r.status == "ok"
    axis = relative_rotvec(case.q0, case.qT)
    axis /= np.linalg.norm(axis)
    turned = relative_rotvec(case.q0, r.history["q"])  # (samples, 3)
    angles = np.linalg.norm(turned, axis=-1)
    moving = angles > 1e-3
    assert moving.sum() > 150 and angles[-1] > np.radians(119.0)
    off_axis = np.linalg.norm(np.cross(turned[moving] / angles[moving, None], axis), axis=-1)
    assert off_axis.max() < 1e-9


def test_quaternion_feedback_small_slew_is_the_critically_damped_linear_loop():
    """A 1 deg rest-to-rest slew (linear regime): err_T / Phi = (1 + b) e^-b, the rate error
    Phi omega_n b e^-b and J = I^2 Phi^2 b^3 / (4 T^3) of phi'' + 2 w phi' + w^2 phi = 0 (this
    checks k = 2 omega_n^2 and c = 2 omega_n), with the default b = 10."""
    case = rest_case(1.0, [1.0, 2.0, 2.0], duration=20.0, sample_period=2.0)
    Phi, T, b = np.radians(1.0), case.duration, 10.0
    r = simulate(case, "quaternion-feedback")
    assert r.status == "ok"
    residual = (1.0 + b) * np.exp(-b)
    assert np.radians(r.err_T_deg) / Phi == pytest.approx(residual, rel=1e-3)
    assert np.radians(r.rate_err_T_deg_s) == pytest.approx(Phi * b / T * b * np.exp(-b),
                                                           rel=1e-3)
    assert r.J_M == pytest.approx(1000.0**2 * Phi**2 * b**3 / (4.0 * T**3), rel=1e-3)


def linear_terminal_error_deg(case, bandwidth=10.0):
    """Bound of the linear critically damped loop on the initial tracking errors:
    |phi(T)| <= [(1 + b) |phi(0)| + T |dw(0)|] e^-b (deg)."""
    q_ref, w_ref, _ = TargetMotion(CaseBatch(case))(0.0)
    q_err = quat_multiply(quat_conjugate(q_ref[0]), case.q0)
    phi0 = np.linalg.norm(rotvec_from_quat(q_err))
    dw0 = np.linalg.norm(case.w0 - rotation_matrix(q_err).T @ w_ref[0])
    b = bandwidth
    return np.degrees(((1.0 + b) * phi0 + case.duration * dw0) * np.exp(-b))


@pytest.fixture(scope="module")
def paper_1_quaternion_feedback(paper_cases):
    case = paper_cases["paper-1"]
    return simulate(case, "quaternion-feedback"), simulate_batch([case],
                                                                 "quaternion-feedback")[0]


def test_quaternion_feedback_reaches_the_moving_target_of_paper_1(paper_cases,
                                                                   paper_1_quaternion_feedback):
    """It tracks the target's torque-free motion: err_T is of the order of the linear loop's
    prediction from its initial errors (122.7 deg and 0.95 deg/s at t = 0; 0.069 deg). The
    initial error is large, where sin(theta/2) < theta/2 softens the loop, so the measured
    error (0.083 deg) exceeds the linear one somewhat (from rest the scalar nonlinear loop
    leaves 1.44 times the linear residual at 122.7 deg, 2.0 times at 170 deg); a factor 2
    either way is asserted."""
    reference, _ = paper_1_quaternion_feedback
    predicted = linear_terminal_error_deg(paper_cases["paper-1"])
    assert predicted == pytest.approx(0.0690, rel=1e-2)
    assert reference.status == "ok"
    assert predicted / 2.0 < reference.err_T_deg < 2.0 * predicted


# ---------------------------------------------------------------------------------------------
# the two simulators agree
# ---------------------------------------------------------------------------------------------
def _agree(case, law, **options):
    ref = simulate(case, law, **options)
    (bat,) = simulate_batch([case], law, **options)
    assert ref.status == bat.status == "ok", (ref.message, bat.message)
    assert bat.J_M == pytest.approx(ref.J_M, rel=1e-8)
    assert bat.err_T_deg == pytest.approx(ref.err_T_deg, rel=1e-6, abs=1e-9)


def test_quaternion_feedback_simulators_agree_on_paper_1(paper_1_quaternion_feedback):
    reference, batched = paper_1_quaternion_feedback
    assert batched.J_M == pytest.approx(reference.J_M, rel=1e-8)
    assert batched.err_T_deg == pytest.approx(reference.err_T_deg, rel=1e-6)


def test_quaternion_feedback_simulators_agree_on_a_paper_3_like_case(paper_cases):
    """Paper 3's asymmetric body and its moving target (5.55 deg/s at the start), in 30 s
    (2 s samples)."""
    _agree(paper_cases["paper-3"].with_changes(duration=30.0).with_sample_period(2.0),
           "quaternion-feedback")


def test_ramp_simulators_agree_on_paper_like_cases(paper_cases):
    """Paper 1's and paper 3's bodies and attitudes, rest to rest in 30 s (2 s samples), tau =
    8.7 s between samples, in one batch with paper 1's moving target (set aside: not
    applicable). Paper 1's body is spherical: there the reference is the closed form, which
    the adaptive simulator meets to round-off (test_ramp_on_a_spherical_body_...)."""
    rest = [paper_cases[name].with_changes(duration=30.0, w0=np.zeros(3), wT=np.zeros(3))
            .with_sample_period(2.0) for name in ("paper-1", "paper-3")]
    moving = paper_cases["paper-1"].with_changes(duration=30.0).with_sample_period(2.0)
    batched = simulate_batch([rest[0], moving, rest[1]], "eigen-axis-ramp", accel_fraction=0.29)
    assert batched[1].status == "not_applicable" and batched[1].message.startswith(
        "eigen-axis-ramp is rest to rest: w0 = 0.055 deg/s, wT = ")
    Phi = float(eigen_angle(rest[0].q0, rest[0].qT))
    assert batched[0].status == "ok"
    assert batched[0].J_M == pytest.approx(closed_form_J(1000.0, Phi, 30.0, 8.7), rel=1e-8)
    ref = simulate(rest[1], "eigen-axis-ramp", accel_fraction=0.29)
    assert ref.status == batched[2].status == "ok"
    assert batched[2].J_M == pytest.approx(ref.J_M, rel=1e-8)
    assert ref.err_T_deg < 1e-6 and batched[0].err_T_deg < 1e-6 and batched[2].err_T_deg < 1e-6


@pytest.mark.slow
def test_simulators_agree_on_the_paper_cases(paper_cases):
    """The full paper cases: quaternion-feedback on paper-2 and paper-3 (moving targets), the
    ramp on rest-to-rest versions of paper-1 and paper-3 (180 s)."""
    for name in ("paper-2", "paper-3"):
        _agree(paper_cases[name], "quaternion-feedback")
    for name in ("paper-1", "paper-3"):
        _agree(paper_cases[name].with_changes(w0=np.zeros(3), wT=np.zeros(3)),
               "eigen-axis-ramp")


# ---------------------------------------------------------------------------------------------
# options
# ---------------------------------------------------------------------------------------------
SHORT = """\
name = "short"
description = "10 s rest-to-rest slew of a spherical body through 30 deg about z"
[body]
inertia = [10.0, 10.0, 10.0]
[slew]
duration = 10.0
sample_period = 2.0
q0 = [0.0, 0.0, 0.0, 1.0]
w0 = [0.0, 0.0, 0.0]
qT = [0.0, 0.0, 0.25881904510252074, 0.9659258262890683]
wT = [0.0, 0.0, 0.0]
"""


def _run(tmp_path, name, *extra):
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    out = tmp_path / name
    code = main(["run", str(path), "--no-optimum", "--laws",
                 "quaternion-feedback,eigen-axis-ramp", "--out", str(out), *extra])
    laws = (json.loads((out / "summary.json").read_text())["cases"][0]["laws"]
            if code == 0 else None)
    return code, laws


def test_options_change_the_result_and_are_validated(tmp_path, capsys):
    _, default = _run(tmp_path, "default")
    _, changed = _run(tmp_path, "changed", "--law-option", "quaternion-feedback.bandwidth=12",
                      "--law-option", "eigen-axis-ramp.accel_fraction=0.5")
    capsys.readouterr()
    qf, ramp = "quaternion-feedback", "eigen-axis-ramp"
    assert default[qf]["options"]["bandwidth"] == 10.0
    assert changed[qf]["options"]["bandwidth"] == 12.0
    assert changed[qf]["J_M"] > 1.5 * default[qf]["J_M"]  # J ~ b^3: (12/10)^3 = 1.73
    assert changed[qf]["err_T_deg"] < default[qf]["err_T_deg"] / 4
    Phi, T = np.radians(30.0), 10.0
    assert default[ramp]["J_M"] == pytest.approx(13.5 * 100.0 * Phi**2 / T**3, rel=1e-6)
    assert changed[ramp]["J_M"] == pytest.approx(16.0 * 100.0 * Phi**2 / T**3, rel=1e-6)

    code, _ = _run(tmp_path, "unknown", "--law-option", "quaternion-feedback.gain=1")
    err = capsys.readouterr().err
    assert code == 2 and err.strip() == (
        "error: --law-option: law 'quaternion-feedback': unknown option 'gain'; valid "
        "options: bandwidth (default 10.0), damping (default 1.0)")
    code, laws = _run(tmp_path, "bad", "--law-option", "eigen-axis-ramp.accel_fraction=0.6",
                      "--law-option", "quaternion-feedback.bandwidth=-1")
    capsys.readouterr()
    assert code == 0
    assert laws[ramp]["status"] == "error" and "accel_fraction must be in (0, 1/2], got 0.6" in \
        laws[ramp]["message"]
    assert laws[qf]["status"] == "error" and "bandwidth must be a positive number, got -1" in \
        laws[qf]["message"]


def test_options_are_the_constructor_keywords():
    assert resolve_law("eigen-axis-ramp", {"accel_fraction": 0.25}).options == {
        "accel_fraction": 0.25}
    law = get_law("quaternion-feedback")(rest_case(10.0, [1, 0, 0]), bandwidth=8.0,
                                         damping=0.7)
    assert law.options() == {"bandwidth": 8.0, "damping": 0.7}
    assert law.k == pytest.approx(2.0 * (8.0 / 20.0) ** 2)
    assert law.c == pytest.approx(2.0 * 0.7 * 8.0 / 20.0)
    assert law.time_scale(0.0, 1.0) == pytest.approx(20.0 / 8.0)
