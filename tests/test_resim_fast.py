"""The fast paths of the certification: the single-state dynamics and the re-integration.

Reference values and their sources:

* ``rigid_body_rhs_1d`` against the array functions of :mod:`solvers.core.dynamics` on random
  states (the same formulas: equal to round-off), and against independent derivations: the
  kinematics by a complex-step derivative of the exact exponential ``q0 (x) exp(omega t)`` of
  a constant body rate (analytic), Euler's equations (Eq 53) by ``np.linalg.solve`` and
  ``np.cross`` (not the project's code);
* ``resimulate`` (:mod:`solvers.optimal_control.certify`) against a plain reference integration written here with the array functions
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

# Each test draws from its own generator (seed 20261213 and the test's number), never from a
# shared one: a test's draws, and so whether its tolerances hold, must not depend on which
# tests ran before it.
def _rng(test):
    return np.random.default_rng((20261213, test))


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
    rng = _rng(1)
    for _ in range(2000):
        inertia, inertia_inv, bias = _random_body(rng)
        q, w, M = _random_state(rng)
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
    inertia, inertia_inv, bias = _random_body(_rng(2))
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
    rng = _rng(3)
    for _ in range(200):
        q0 = rng.normal(size=4)
        q0 /= np.linalg.norm(q0)
        w = rng.normal(size=3) * 10 ** rng.uniform(-3, 1)
        h = 1e-30
        rate = np.linalg.norm(w)
        half = rate * 1j * h / 2
        exp = np.concatenate([w / rate * np.sin(half), [np.cos(half)]])
        q_dot = np.imag(_hamilton(q0.astype(complex), exp)) / h
        got = _fast(q0, w, np.zeros(3), *_random_body(rng))[:4]
        assert np.max(np.abs(got - q_dot)) <= 1e-15 * rate


def test_euler_equations_by_an_independent_solve():
    # Eq 53, I omega_dot + omega x (I omega + h) = M, solved by LAPACK with numpy's cross
    rng = _rng(4)
    for _ in range(500):
        inertia, inertia_inv, bias = _random_body(rng)
        q, w, M = _random_state(rng)
        ref = np.linalg.solve(inertia, M - np.cross(w, inertia @ w + bias))
        got = _fast(q, w, M, inertia, inertia_inv, bias)[4:]
        scale = np.linalg.norm(inertia_inv, 2) * (
            np.linalg.norm(M) + np.linalg.norm(w) * np.linalg.norm(inertia @ w + bias))
        assert np.max(np.abs(got - ref)) <= 1e-13 * np.linalg.cond(inertia) * scale


#: Round-off allowed per accepted integrator step when two integrations of the same ODE by
#: the same method differ only in rounding (see test_torque_free_coast_equals_the_array_path).
ULPS_PER_STEP = 8


def test_torque_free_coast_equals_the_array_path():
    """propagate_torque_free (fast right-hand side) against the same DOP853 integration with
    the array functions: equal to round-off accumulated over the steps.

    The tolerance. Two integrations that take the same steps but round differently (the
    fast path sums in Python floats, the array path in numpy's einsum, which may sum in
    another order on another numpy or CPU; propagate_torque_free also normalises q0 again,
    an ulp away from the q0 given) differ by the rounding of each step's update, a few ulps
    of the state per step, not amplified over a 7 s coast at 0.05 rad/s (a rotation of
    0.35 rad): at most ``ULPS_PER_STEP * eps * n_steps`` of the state's magnitude (measured
    over 2000 random bodies: at most 1.5 eps per step; for the angle between the attitudes
    too). Components are compared against the vector's norm, not their own size (a small
    component of w carries the round-off of the whole vector).

    Why it once depended on the test order: the bodies came from the module's shared
    generator, so this test drew the first five bodies of the seed when it ran alone (where
    the old bit-level tolerances, ``rtol=1e-15`` per component and 1e-15 rad, happened to
    hold) and five others after the file's earlier tests had drawn 2000+ states from it. In
    one of those, q0 was not a fixed point of normalisation, so propagate_torque_free started
    an ulp away and rounded differently over its 9 steps: a small component of w differed by
    1.5e-15 of itself (0.13 eps per step of |w|; 4.8e-16 rad in attitude). The old
    tolerances, ~4.5 ulps of each component whatever its size and the number of steps, were
    not what the arithmetic guarantees. Each test now draws from its own generator, and the
    tolerance is the round-off bound above.
    """
    rng = _rng(5)
    eps = np.finfo(float).eps
    for _ in range(5):
        inertia, inertia_inv, bias = _random_body(rng)
        q0 = rng.normal(size=4)
        q0 /= np.linalg.norm(q0)
        w0 = rng.normal(size=3) * 0.05

        def array_rhs(_t, y):
            return np.concatenate([quat_derivative(y[:4], y[4:]),
                                   angular_acceleration(inertia, inertia_inv, bias, y[4:], 0.0)])

        y0 = np.concatenate([q0, w0])
        ref = solve_ivp(array_rhs, (0.0, 7.0), y0, method="DOP853", rtol=1e-13, atol=1e-15)
        fast = solve_ivp(_coast_rhs(inertia, inertia_inv, bias), (0.0, 7.0), y0,
                         method="DOP853", rtol=1e-13, atol=1e-15)
        n_steps = ref.t.size - 1
        tol = ULPS_PER_STEP * eps * n_steps
        y_ref, y_fast = ref.y[:, -1], fast.y[:, -1]
        fast_tol = tol
        if fast.nfev != ref.nfev:
            # only where the two right-hand sides round differently (not numpy 2.0-2.4 on
            # x86-64, where they agree bit for bit): an error estimate within round-off of
            # the acceptance threshold made one path take another step, and the two are
            # different DOP853 solutions, each within rtol |y| + atol per step
            fast_tol = max(tol, 2 * n_steps * (1e-13 + 1e-15))
        assert np.max(np.abs(y_fast - y_ref)) <= fast_tol * np.max(np.abs(y_ref))
        q1, w1 = propagate_torque_free(q0, w0, inertia, bias, 7.0)
        assert eigen_angle(q1, y_ref[:4]) <= tol
        assert np.max(np.abs(w1 - y_ref[4:])) <= tol * np.linalg.norm(y_ref[4:])


# ---------------------------------------------------------------------------------------------
# resimulate against a reference integration
# ---------------------------------------------------------------------------------------------
def _reference_resimulation(case, tr, x):
    """The re-integration written plainly: the torque polynomials in Lagrange form, the array
    dynamics, DOP853 at the tolerances of resimulate, interval by interval."""
    from solvers.optimal_control.transcriptions.lgr import lagrange_basis_matrix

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
    from solvers.optimal_control.transcriptions.lgr import get_lgr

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
    from solvers.optimal_control.resimulation import resimulate

    case, tr, x, qT, J = optima[name]
    got = resimulate(case, tr, x, qT, case.wT)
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


# ---------------------------------------------------------------------------------------------
# second_order_check against the definition written densely
# ---------------------------------------------------------------------------------------------
def _dense_second_order(N, degree, x, p, generators=(), bound=None):
    """The second-order figures by their definition, with dense linear algebra throughout:
    least-squares multipliers (dense normal equations or LAPACK lstsq), the feasible
    directions ``basis = [dS/dU; I]`` by a dense solve of the linearised dynamics, ``Zu`` an
    SVD null space of the reduced terminal and active-bound rows, the generalised eigenproblem ``(Z^T H Z, Z^T Z)`` with
    ``Z = basis Zu`` and its eigenvectors."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):  # as second_order_check runs
        return _dense_second_order_figures(N, degree, x, p, generators, bound)


def _dense_second_order_figures(N, degree, x, p, generators, bound):
    import scipy.linalg as sl

    from solvers.optimal_control.second_order import active_bound_rows
    from solvers.optimal_control.transcriptions.lgr import get_lgr_derivatives

    fun = get_lgr_derivatives(N, degree, None if bound is None else bound.kind)
    m = fun.size1_out(1)
    grad, A_all, _ = (np.array(v) for v in fun(x, p, np.zeros(m)))
    grad = grad.ravel()
    n_states = 7 * (N * degree + 1)
    n_base = n_states + 7
    active = (np.zeros(0, int) if bound is None else active_bound_rows(N, degree, x, bound)[0])
    rows = np.concatenate([np.arange(n_base - 1), n_base + active])
    A = A_all[rows]
    if active.size:  # A A^T singular: LAPACK least squares (minimum norm)
        lam = np.linalg.lstsq(A.T, -grad, rcond=None)[0]
    else:
        # the normal equations, as the check solves them (sparse there, dense here): with
        # LAPACK's lstsq instead the multipliers, and through H the eigenvalues, move by
        # ~1e-8 relative (the normal equations square the condition number of A)
        lam = np.linalg.solve(A @ A.T, -(A @ grad))
    lam_all = np.zeros(m)
    lam_all[rows] = lam
    H = np.array(fun(x, p, lam_all)[2])
    sens = -np.linalg.solve(A[:n_states, :n_states], A[:n_states, n_states:])
    basis = np.vstack([sens, np.eye(sens.shape[1])])
    Z = basis @ sl.null_space(A[n_states:] @ basis, rcond=1e-12)
    eig, vec = sl.eigh(Z.T @ H @ Z, Z.T @ Z)
    out = {"stationarity": np.max(np.abs(grad + A.T @ lam)), "min_eig": eig[0],
           "max_eig": eig[-1], "negative": int(np.sum(eig < -1e-8 * abs(eig[-1])))}
    out["directions"] = Z @ vec[:, :out["negative"]]
    flat = [g / np.linalg.norm(g) for g in generators
            if np.linalg.norm(A @ g) <= 1e-6 * np.linalg.norm(g) * max(1.0, np.abs(A).max())
            and abs(g @ H @ g) <= 1e-8 * abs(eig[-1]) * (g @ g)]
    if generators:
        Zc = Z
        if flat:
            coef = np.linalg.lstsq(Z, np.array(flat).T, rcond=None)[0]
            Zc = Z @ np.linalg.qr(coef, mode="complete")[0][:, len(flat):]
        out["symmetric"] = len(flat)
        out["min_eig_transverse"] = sl.eigh(Zc.T @ H @ Zc, Zc.T @ Zc, eigvals_only=True)[0]
    if bound is not None:
        out["active_bounds"] = int(active.size)
    return out


def _assert_second_order_agrees(got, ref, x):
    """``got`` (second_order_check) against ``ref`` (_dense_second_order). The tolerance,
    1e-8 of the largest eigenvalue, is set by the multipliers: the normal equations square
    the condition number of A, so a dense and a sparse solve of them differ by ~1e-12 in the
    multipliers and ~1e-10 in the eigenvalues; with an active bound the minimum-norm
    multipliers of the dependent bound rows are more sensitive still (the figures move by
    ~1e-8 when only the number of BLAS threads changes)."""
    from scipy.linalg import subspace_angles

    scale = abs(ref["max_eig"])
    assert abs(got["max_eig"] - ref["max_eig"]) <= 1e-8 * scale
    # the smallest eigenvalue can be a round-off zero: relative to the spectrum's scale
    assert abs(got["min_eig"] - ref["min_eig"]) <= 1e-8 * scale
    assert got["negative"] == ref["negative"]
    # a residual at the level of IPOPT's tolerance and of the solves' round-off
    assert got["stationarity"] == pytest.approx(ref["stationarity"], rel=1e-3, abs=1e-9)
    assert got["directions"].shape == ref["directions"].shape == (x.size, ref["negative"])
    if ref["negative"]:
        # eigenvectors of a repeated eigenvalue are any basis of its space: compare spans
        assert np.max(subspace_angles(got["directions"], ref["directions"])) <= 1e-6
    for key in ("symmetric", "active_bounds"):
        assert got.get(key) == ref.get(key)
    if "min_eig_transverse" in ref:
        assert abs(got["min_eig_transverse"] - ref["min_eig_transverse"]) <= 1e-8 * scale


def _search_point(case):
    """(N, degree, x, p, bound) of the optimum of ``case`` on the search mesh (one solve)."""
    from solvers.optimal_control.optimum import OptimumOptions, solve_optimum
    from solvers.optimal_control.problem import ControlBound, Scale, scaled_parameters

    options = OptimumOptions(search=False, refine=False, second_transcription=False,
                             second_order=False)
    sol = solve_optimum(case, options).search_solution
    p = scaled_parameters(case.inertia, case.momentum_bias, case.duration, case.q0, case.w0,
                          sol["sign"] * case.qT, case.wT)[0]
    ic = float(np.trace(case.inertia) / 3.0)
    bound = ControlBound.from_actuator(case.actuator, Scale(ic, case.duration))
    return sol["N"], options.degree, sol["x"], p, bound


def test_second_order_check_on_a_random_case_and_paper_1(paper_cases):
    from benchmark.cases.random_cases import random_cases
    from solvers.optimal_control.optimum import second_order_check

    for case in (random_cases(1, 11, duration=60.0, sample_period=1.0)[0],
                 paper_cases["paper-1"]):
        N, d, x, p, bound = _search_point(case)
        got = second_order_check(N, d, x, p)
        _assert_second_order_agrees(got, _dense_second_order(N, d, x, p), x)
        assert got["negative"] == 0 and got["directions"].shape == (x.size, 0)


def test_second_order_check_at_a_saddle():
    """The eigen-axis extremal of the flat plate (test_optimum_stress): two negative
    eigenvalues, and the directions are feasible directions of negative curvature."""
    from test_optimum_stress import _about_z, _eigen_axis_stationary_point

    from solvers.optimal_control.optimum import second_order_check
    from solvers.optimal_control.transcriptions.lgr import get_lgr_derivatives

    tr, x, p, _ = _eigen_axis_stationary_point(_about_z([10.0, 20.0, 30.0], 150.0))
    got = second_order_check(tr.N, tr.degree, x, p)
    ref = _dense_second_order(tr.N, tr.degree, x, p)
    _assert_second_order_agrees(got, ref, x)
    assert got["negative"] == 2
    fun = get_lgr_derivatives(tr.N, tr.degree)
    A = np.array(fun(x, p, np.zeros(fun.size1_out(1)))[1])[:-1]
    for v in got["directions"].T:
        assert np.max(np.abs(A @ v)) <= 1e-10 * np.max(np.abs(v))


def test_second_order_check_with_a_flat_symmetry_generator():
    """A disk (I1 = I2) slewing 150 deg about its symmetry axis leaves the eigen-axis, so its
    optima are a family (rotations about the axis): one flat generator."""
    from solvers.core.case import Case
    from solvers.optimal_control.optimum import (OptimumOptions, second_order_check,
                                                 solve_optimum, symmetry_axes)
    from solvers.optimal_control.second_order import symmetry_generator
    from solvers.optimal_control.problem import scaled_parameters
    from solvers.optimal_control.transcriptions.lgr import get_lgr

    half = np.radians(150.0) / 2
    case = Case.build("disk-z", [10.0, 10.0, 19.8], 60.0, 1.0, [0, 0, 0, 1], [0, 0, 0],
                      [0, 0, np.sin(half), np.cos(half)], wT=[0, 0, 0])
    options = OptimumOptions(refine=False, second_transcription=False)
    res = solve_optimum(case, options)
    sol = res.search_solution
    tr = get_lgr(sol["N"], options.degree, options.ipopt_options())
    qT = sol["sign"] * case.qT
    p = scaled_parameters(case.inertia, case.momentum_bias, case.duration, case.q0, case.w0,
                          qT, case.wT)[0]
    generators = [symmetry_generator(tr, sol["x"], a, case.q0)
                  for a in symmetry_axes(case, qT, case.wT)]
    got = second_order_check(tr.N, tr.degree, sol["x"], p, generators)
    ref = _dense_second_order(tr.N, tr.degree, sol["x"], p, generators)
    _assert_second_order_agrees(got, ref, sol["x"])
    assert got["symmetric"] == 1 and got["min_eig_transverse"] > 1e-3 * got["max_eig"]
    assert abs(got["min_eig"]) <= 1e-8 * got["max_eig"]  # the flat direction


def test_second_order_check_with_an_active_norm_bound():
    from solvers.core.attitude import quat_from_rotvec
    from solvers.core.case import Case
    from solvers.optimal_control.optimum import second_order_check

    inertia, phi, T = 1000.0, np.radians(120.0), 60.0
    axis = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    m = 0.8 * 6 * inertia * phi / T**2  # 80% of the unbounded peak (analytic): active
    case = Case.build("sphere", [inertia] * 3, T, 1.0, [0, 0, 0, 1.0], np.zeros(3),
                      quat_from_rotvec(axis * phi), wT=np.zeros(3), max_torque=m)
    N, d, x, p, bound = _search_point(case)
    got = second_order_check(N, d, x, p, bound=bound)
    ref = _dense_second_order(N, d, x, p, bound=bound)
    _assert_second_order_agrees(got, ref, x)
    assert got["active_bounds"] > 0 and got["negative"] == 0
