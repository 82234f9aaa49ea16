"""The one definition of the slew OCP (solvers.optimal_control.problem) against the numeric core.

Every reference here is independent of the CasADi expressions under test: the NumPy rigid-body
model of solvers.core.dynamics / solvers.core.attitude (its own tests check it against finite
differences), central differences in time of an exact solution, and hand-made parameter vectors.
"""

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

from solvers.core.actuator import ActuatorLimit  # noqa: E402
from solvers.core.attitude import quat_from_rotvec, quat_multiply  # noqa: E402
from solvers.core.dynamics import angular_acceleration, quat_derivative  # noqa: E402
from solvers.optimal_control import problem  # noqa: E402
from solvers.optimal_control.problem import (N_PARAMETERS, ControlBound, SlewParameters,  # noqa: E402
                                             dynamics_function, scaled_parameters)


def _rng(test):
    """The generator of one test (seed 20261213 and the test's number): never one shared by
    the module, whose draws, and so what each test checks, would depend on which tests ran
    before it."""
    return np.random.default_rng((20261213, test))


INERTIA = np.array([[12.0, 0.4, -0.3], [0.4, 9.0, 0.2], [-0.3, 0.2, 15.0]])
BIAS = np.array([0.3, -0.2, 0.5])
T = 40.0


def _random_state(rng):
    q = quat_from_rotvec(rng.normal(size=3))
    w = 0.05 * rng.normal(size=3)
    M = 0.2 * rng.normal(size=3)
    return q, w, M


def _parameters(rng):
    q0, w0, _ = _random_state(rng)
    qT, wT, _ = _random_state(rng)
    return scaled_parameters(INERTIA, BIAS, T, q0, w0, qT, wT)


def test_named_layout_round_trip_numeric_and_symbolic():
    p, ic = _parameters(_rng(1))
    assert p.shape == (N_PARAMETERS,) and ic == pytest.approx(np.trace(INERTIA) / 3)
    named = SlewParameters.from_vector(p)
    # hand-made: each field is its physical value in the scaled variables
    assert np.allclose(named.inertia, INERTIA / ic, rtol=0, atol=1e-15)
    assert np.allclose(named.inertia_inv @ named.inertia, np.eye(3), atol=1e-13)
    assert np.allclose(named.bias, BIAS * T / ic, rtol=1e-15)
    np.testing.assert_array_equal(SlewParameters.from_vector(named.vector()).vector(), p)
    # the symbolic fields read the same entries of p as the numeric ones
    sym, ps = SlewParameters.symbolic(ca.SX)
    for name, _ in problem.PARAMETER_LAYOUT:
        f = ca.Function("field", [ps], [ca.vec(getattr(sym, name))])
        assert np.allclose(np.array(f(p)).ravel(), np.ravel(getattr(named, name), order="F"),
                           rtol=0, atol=0), name
    with pytest.raises(ValueError, match="entries"):
        SlewParameters.from_vector(np.zeros(26))


@pytest.mark.parametrize("s", [None, 1.0, 0.7])
def test_dynamics_match_the_numeric_core(s):
    rng = _rng(2)
    p, ic = _parameters(rng)
    q, w, M = _random_state(rng)
    S = np.concatenate([q, T * w])
    U = M * T**2 / ic
    scale = 1.0 if s is None else s
    # physical derivatives from solvers.core.dynamics, scaled: dq/dtau = s T q_dot and
    # dW/dtau = s T^2 w_dot (time t = s T tau, W = T w)
    expected = scale * np.concatenate([T * quat_derivative(q, w),
                                       T**2 * angular_acceleration(
                                           INERTIA, np.linalg.inv(INERTIA), BIAS, w, M)])
    free = s is not None
    args = [S, U, p] + ([s] if free else [])
    dS = np.array(dynamics_function("explicit", free)(*args)).ravel()
    assert np.allclose(dS, expected, rtol=1e-12, atol=1e-14)
    # the implicit form vanishes at the explicit derivative, and only there (linear in dS)
    res = dynamics_function("implicit", free)
    assert np.max(np.abs(np.array(res(S, expected, U, p, *args[3:])))) < 1e-12
    assert np.max(np.abs(np.array(res(S, expected + 1e-3, U, p, *args[3:])))) > 1e-4


def test_kinematics_by_central_differences_of_an_exact_rotation():
    # q(tau) = q0 exp(tau phi) has the constant body rate phi (per unit tau): analytic
    q0 = quat_from_rotvec(np.array([0.3, -0.5, 0.9]))
    phi = np.array([0.4, 1.1, -0.7])
    tau, eps = 0.37, 1e-6
    q = lambda t: quat_multiply(q0, quat_from_rotvec(t * phi))  # noqa: E731
    fd = (q(tau + eps) - q(tau - eps)) / (2 * eps)
    got = np.array(ca.evalf(problem.kinematics(ca.DM(q(tau)), ca.DM(phi)))).ravel()
    assert np.allclose(got, fd, atol=1e-9)
    prod = np.array(ca.evalf(problem.quat_product(ca.DM(q0), ca.DM(q(tau))))).ravel()
    assert np.allclose(prod, quat_multiply(q0, q(tau)), atol=1e-15)


def test_boundary_conditions_and_sign():
    p, _ = _parameters(_rng(3))
    named = SlewParameters.from_vector(p)
    S0 = np.concatenate([named.q0, named.w0])
    assert np.max(np.abs(np.array(ca.evalf(problem.initial_conditions(ca.DM(S0), named))))) == 0
    for sign, expect_positive in ((1, True), (-1, False)):
        Sf = ca.DM(np.concatenate([sign * named.qT, named.wT]))
        eq, scalar = problem.terminal_conditions(Sf, named)
        assert np.max(np.abs(np.array(ca.evalf(eq)))) < 1e-15
        assert (float(ca.evalf(scalar)) > 0) == expect_positive
    # a different attitude violates the vector part
    other = quat_multiply(named.qT, quat_from_rotvec(np.array([0.0, 0.01, 0.0])))
    eq, _ = problem.terminal_conditions(ca.DM(np.concatenate([other, named.wT])), named)
    assert np.max(np.abs(np.array(ca.evalf(eq))[0:3])) == pytest.approx(np.sin(0.005), rel=1e-9)


def test_control_bound_scaling():
    p, ic = _parameters(_rng(4))
    _, scale = SlewParameters.scaled(INERTIA, BIAS, T, [0, 0, 0, 1], np.zeros(3),
                                     [0, 0, 0, 1], np.zeros(3))
    assert scale.torque == pytest.approx(ic / T**2) and scale.cost == pytest.approx(ic**2 / T**3)
    norm = ControlBound.from_actuator(ActuatorLimit.from_value(0.3), scale)
    assert norm.kind == "norm" and norm.norm == pytest.approx(0.3 * T**2 / ic, rel=1e-15)
    box = ControlBound.from_actuator(ActuatorLimit.from_value([0.1, 0.2, 0.3]), scale)
    assert box.kind == "box" and np.allclose(box.box, np.array([0.1, 0.2, 0.3]) * T**2 / ic)
    assert ControlBound.from_actuator(None, scale) is None
    # utilisation: 1 on the bound (hand-computed)
    U = np.array([[box.box[0], 0.0], [0.0, 0.5 * box.box[1]], [0.0, 0.0]])
    assert np.allclose(box.utilisation(U), [1.0, 0.5])
    assert np.allclose(norm.utilisation(np.array([[0.6 * norm.norm], [0.8 * norm.norm], [0]])),
                       [1.0])


@pytest.mark.parametrize("kind", ["box", "norm"])
def test_both_transcriptions_fill_exactly_their_bound_rows(kind):
    # counted by hand: the bound rows are 3 (box) or 1 (norm) per point where the bound is
    # held: the 10 d + 1 uniform points of each LGR interval (bound_points) and every node and
    # midpoint of Hermite-Simpson (2 N + 1); every row before them keeps the bounds the NLP
    # was built with
    from solvers.optimal_control.optimum import OptimumOptions
    from solvers.optimal_control.transcriptions.hermite_simpson import get_hs
    from solvers.optimal_control.transcriptions.lgr import get_lgr

    _, scale = SlewParameters.scaled(INERTIA, BIAS, T, [0, 0, 0, 1], np.zeros(3),
                                     [0, 0, 0, 1], np.zeros(3))
    bound = ControlBound.from_actuator(
        ActuatorLimit.from_value(0.3 if kind == "norm" else [0.1, 0.2, 0.3]), scale)
    ipopt = OptimumOptions().ipopt_options()
    per_column = 3 if kind == "box" else 1
    N, d = 4, 5
    for nlp, columns in ((get_lgr(N, d, ipopt, bound_kind=kind), N * (10 * d + 1)),
                         (get_hs(N, ipopt, kind), 2 * N + 1)):
        n_rows = per_column * columns
        assert nlp.lbg.size == nlp.n_base_constraints + n_rows
        lbg, ubg = nlp.constraint_bounds(bound)
        low, high = bound.row_limits(n_rows)
        assert np.array_equal(lbg[-n_rows:], low) and np.array_equal(ubg[-n_rows:], high)
        assert np.array_equal(lbg[:-n_rows], nlp.lbg[:-n_rows])
        assert np.array_equal(ubg[:-n_rows], nlp.ubg[:-n_rows])
