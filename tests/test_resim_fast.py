"""The fast paths of the certification: the single-state dynamics and the re-integration.

Reference values and their sources:

* ``rigid_body_rhs_1d`` against the array functions of :mod:`solvers.core.dynamics` on random
  states (the same formulas: equal to round-off), and against independent derivations: the
  kinematics by a complex-step derivative of the exact exponential ``q0 (x) exp(omega t)`` of
  a constant body rate (analytic), Euler's equations (Eq 53) by ``np.linalg.solve`` and
  ``np.cross`` (not the project's code);
* ``_resimulate`` against a plain reference integration written here with the array functions
  and the Lagrange form of the torque polynomials (``LGRTranscription.evaluate``), on the
  paper's cases (and one with a momentum bias) at their optima.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from solvers.core.attitude import eigen_angle
from solvers.core.dynamics import (_coast_rhs, angular_acceleration, propagate_torque_free,
                                   quat_derivative, rigid_body_rhs_1d)

RNG = np.random.default_rng(20261213)


def _random_body(rng):
    """A random rigid body: inertia (SPD, scaled over five decades), its inverse, a bias."""
    A = rng.normal(size=(3, 3))
    inertia = (A @ A.T + rng.uniform(0.1, 3.0) * np.eye(3)) * 10 ** rng.uniform(-1, 4)
    return inertia, np.linalg.inv(inertia), rng.normal(size=3) * 10 ** rng.uniform(-3, 2)


def _random_state(rng):
    q = rng.normal(size=4)
    return (q, rng.normal(size=3) * 10 ** rng.uniform(-4, 0),
            rng.normal(size=3) * 10 ** rng.uniform(-3, 2))


def _fast(q, w, M, inertia, inertia_inv, bias):
    out = rigid_body_rhs_1d(q.tolist(), w.tolist(), M.tolist(), inertia.tolist(),
                            inertia_inv.tolist(), bias.tolist())
    assert len(out) == 7 and all(type(v) is float for v in out)
    return np.array(out)


def test_fast_path_equals_the_array_functions():
    for _ in range(2000):
        inertia, inertia_inv, bias = _random_body(RNG)
        q, w, M = _random_state(RNG)
        got = _fast(q, w, M, inertia, inertia_inv, bias)
        q_dot = quat_derivative(q, w)
        w_dot = angular_acceleration(inertia, inertia_inv, bias, w, M)
        # scales of the terms (omega_dot can cancel: compare with what was summed)
        q_scale = np.linalg.norm(q) * np.linalg.norm(w)
        w_scale = np.abs(inertia_inv).max() * (
            np.linalg.norm(M) + np.linalg.norm(w) * np.linalg.norm(inertia @ w + bias))
        assert np.max(np.abs(got[:4] - q_dot)) <= 1e-15 * q_scale
        assert np.max(np.abs(got[4:] - w_dot)) <= 1e-15 * w_scale


def test_fast_path_accepts_arrays_and_zero_rates():
    inertia, inertia_inv, bias = _random_body(RNG)
    q = np.array([0.0, 0.0, 0.0, 1.0])
    out = rigid_body_rhs_1d(q, np.zeros(3), np.zeros(3), inertia, inertia_inv, bias)
    assert np.array_equal(np.array(out, dtype=float), np.zeros(7))  # at rest, no torque


def _hamilton(p, q):
    # the Hamilton product as a matrix (scalar last), written independently of attitude.py
    x, y, z, w = p
    L = np.array([[w, -z, y, x], [z, w, -x, y], [-y, x, w, z], [-x, -y, -z, w]])
    return L @ q


def test_kinematics_against_the_exponential_of_a_constant_rate():
    # analytic: for a constant body rate q(t) = q0 (x) [u sin(|w| t / 2), cos(|w| t / 2)];
    # its derivative at t = 0 by a complex step (exact to round-off, no difference error)
    for _ in range(200):
        q0 = RNG.normal(size=4)
        q0 /= np.linalg.norm(q0)
        w = RNG.normal(size=3) * 10 ** RNG.uniform(-3, 1)
        h = 1e-30
        rate = np.linalg.norm(w)
        half = rate * 1j * h / 2
        exp = np.concatenate([w / rate * np.sin(half), [np.cos(half)]])
        q_dot = np.imag(_hamilton(q0.astype(complex), exp)) / h
        got = _fast(q0, w, np.zeros(3), *_random_body(RNG))[:4]
        assert np.max(np.abs(got - q_dot)) <= 1e-15 * rate


def test_euler_equations_by_an_independent_solve():
    # Eq 53, I omega_dot + omega x (I omega + h) = M, solved by LAPACK with numpy's cross
    for _ in range(500):
        inertia, inertia_inv, bias = _random_body(RNG)
        q, w, M = _random_state(RNG)
        ref = np.linalg.solve(inertia, M - np.cross(w, inertia @ w + bias))
        got = _fast(q, w, M, inertia, inertia_inv, bias)[4:]
        scale = np.linalg.norm(inertia_inv, 2) * (
            np.linalg.norm(M) + np.linalg.norm(w) * np.linalg.norm(inertia @ w + bias))
        assert np.max(np.abs(got - ref)) <= 1e-13 * np.linalg.cond(inertia) * scale


def test_torque_free_coast_equals_the_array_path():
    """propagate_torque_free (fast right-hand side) against the same DOP853 integration with
    the array functions: the same numbers (the right-hand sides agree bit for bit with
    numpy 2, so this is far inside the 1e-15 asked)."""
    for _ in range(5):
        inertia, inertia_inv, bias = _random_body(RNG)
        q0 = RNG.normal(size=4)
        q0 /= np.linalg.norm(q0)
        w0 = RNG.normal(size=3) * 0.05

        def array_rhs(_t, y):
            return np.concatenate([quat_derivative(y[:4], y[4:]),
                                   angular_acceleration(inertia, inertia_inv, bias, y[4:], 0.0)])

        y0 = np.concatenate([q0, w0])
        ref = solve_ivp(array_rhs, (0.0, 7.0), y0, method="DOP853", rtol=1e-13, atol=1e-15)
        fast = solve_ivp(_coast_rhs(inertia, inertia_inv, bias), (0.0, 7.0), y0,
                         method="DOP853", rtol=1e-13, atol=1e-15)
        assert fast.nfev == ref.nfev
        y_ref, y_fast = ref.y[:, -1], fast.y[:, -1]
        assert np.max(np.abs(y_fast - y_ref)) <= 1e-15 * np.max(np.abs(y_ref))
        q1, w1 = propagate_torque_free(q0, w0, inertia, bias, 7.0)
        assert eigen_angle(q1, y_ref[:4]) <= 1e-15 and np.allclose(w1, y_ref[4:], rtol=1e-15,
                                                                  atol=0)


# ---------------------------------------------------------------------------------------------
# _resimulate against a reference integration
# ---------------------------------------------------------------------------------------------
def _reference_resimulation(case, tr, x):
    """The re-integration written plainly: the torque polynomials in Lagrange form, the array
    dynamics, DOP853 at the tolerances of _resimulate, interval by interval."""
    from solvers.optimal_control.transcription_lgr import lagrange_basis_matrix

    T, N = case.duration, tr.N
    ic = float(np.trace(case.inertia) / 3.0)
    I, Iinv, h = case.inertia, case.inertia_inv, case.momentum_bias
    J_scale = max(abs(tr.scaled_cost(x)) * ic**2 / T**3, 1e-300)
    atol = np.concatenate([np.full(4, 1e-14), np.full(3, 1e-16), [1e-15 * J_scale]])
    y = np.concatenate([case.q0, case.w0, [0.0]])
    _, U_all = tr.unpack(x)
    d = tr.degree
    for k in range(N):
        t_a, t_b = k * T / N, (k + 1) * T / N
        U = U_all[:, k * d:(k + 1) * d] * ic / T**2  # N m at the Radau points of interval k

        def rhs(t, yy, U=U, t_a=t_a):
            M = U @ lagrange_basis_matrix(tr.tau_colloc, np.array([(t - t_a) * N / T]))[0]
            return np.concatenate([quat_derivative(yy[:4], yy[4:7]),
                                   angular_acceleration(I, Iinv, h, yy[4:7], M), [M @ M]])

        sol = solve_ivp(rhs, (t_a, t_b), y, method="DOP853", rtol=1e-12, atol=atol)
        assert sol.success
        y = sol.y[:, -1]
    return y


@pytest.fixture(scope="module")
def optima(paper_cases):
    """Paper cases (and paper-1 with a momentum bias) at their optima on the search mesh."""
    from solvers.optimal_control.optimum import OptimumOptions, solve_optimum
    from solvers.optimal_control.transcription_lgr import get_lgr

    options = OptimumOptions(search=False, refine=False, second_transcription=False,
                             second_order=False)
    cases = dict(paper_cases)
    cases["paper-1-bias"] = paper_cases["paper-1"].with_changes(momentum_bias=[0.3, -0.2, 0.5])
    out = {}
    for name, case in cases.items():
        res = solve_optimum(case, options)
        sol = res.search_solution
        tr = get_lgr(sol["N"], options.degree, options.ipopt_options())
        out[name] = (case, tr, sol["x"], sol["sign"] * case.qT, res.J)
    return out


@pytest.mark.parametrize("name", ["paper-1", "paper-2", "paper-3", "paper-1-bias"])
def test_resimulate_against_a_reference_integration(optima, name):
    from solvers.optimal_control.optimum import _resimulate

    case, tr, x, qT, J = optima[name]
    got = _resimulate(case, tr, x, qT, case.wT)
    y = _reference_resimulation(case, tr, x)
    assert got["J"] == pytest.approx(y[7], rel=1e-12, abs=0)
    assert got["J"] == pytest.approx(J, rel=1e-6)  # and it is the optimum's cost
    assert got["quat_norm_T"] == pytest.approx(np.linalg.norm(y[:4]), rel=1e-12, abs=0)
    err_ref = np.degrees(eigen_angle(y[:4], qT))
    rate_ref = np.degrees(np.linalg.norm(y[4:7] - case.wT))
    # the errors are themselves near round-off: compare them absolutely (deg, deg/s)
    assert abs(got["err_T_deg"] - err_ref) <= 1e-11
    assert abs(got["rate_err_T_deg_s"] - rate_ref) <= 1e-13
    assert got["err_T_deg"] < 1e-3 and got["rate_err_T_deg_s"] < 1e-4
