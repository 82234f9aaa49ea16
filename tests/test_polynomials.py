"""Interpolation bases against sympy (symbolic differentiation of Eqs 11-14) and each other."""

import numpy as np
import pytest
import sympy as sp

from solvers.core.polynomials import hermite_basis, lagrange_basis, lagrange_tilde_basis

T, DT = 37.0, 1.5
TIMES = np.linspace(-DT, T + DT, 41)


def _sympy_lagrange():
    """Eqs 11-14 typed from the paper, differentiated by sympy (independent of our code)."""
    t, Ts, d = sp.symbols("t T d")
    basis = [
        -t * (t - Ts) * (t - Ts - d) / (d * (Ts + d) * (Ts + 2 * d)),
        (t - Ts) * (t - Ts - d) * (t + d) / (Ts * d * (Ts + d)),
        -t * (t + d) * (t - Ts - d) / (Ts * d * (Ts + d)),
        t * (t - Ts) * (t + d) / (d * (Ts + d) * (Ts + 2 * d)),
    ]
    out = []
    for order in range(3):
        exprs = [sp.diff(b, t, order) for b in basis]
        out.append(sp.lambdify((t, Ts, d), exprs, "numpy"))
    return out


def test_lagrange_hat_basis_and_derivatives_match_sympy():
    funcs = _sympy_lagrange()
    ours = lagrange_basis(TIMES, T, DT)
    for order in range(3):
        ref = np.array([np.broadcast_to(v, TIMES.shape) for v in funcs[order](TIMES, T, DT)])
        np.testing.assert_allclose(ours[order], ref, rtol=1e-12, atol=1e-14)


def test_eq20_as_printed_is_wrong():
    """docs/errata.md: p0''(t) = 2(3t - 2T)/(T dt (T + dt)), the paper prints 3t - T."""
    printed = 2 * (3 * TIMES - T) / (T * DT * (T + DT))
    ours = lagrange_basis(TIMES, T, DT)[2][1]
    ref = np.broadcast_to(_sympy_lagrange()[2](TIMES, T, DT)[1], TIMES.shape)
    np.testing.assert_allclose(ours, ref, rtol=1e-12)
    assert np.max(np.abs(printed - ref)) > 1e-3


def test_basis_interpolation_properties_eqs_23_to_27():
    nodes = np.array([-DT, 0.0, T, T + DT])
    value, _, _ = lagrange_basis(nodes, T, DT)
    # rows [p-, p0, pT, p+], columns the nodes [-dt, 0, T, T + dt]
    np.testing.assert_allclose(value, np.eye(4), atol=1e-14)
    # partition of unity and exactness for linear functions (Lagrange interpolation)
    v, d1, d2 = lagrange_basis(TIMES, T, DT)
    np.testing.assert_allclose(v.sum(axis=0), 1.0, atol=1e-12)
    np.testing.assert_allclose(v.T @ nodes, TIMES, atol=1e-10)
    np.testing.assert_allclose(d1.sum(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(d2.sum(axis=0), 0.0, atol=1e-12)


def test_tilde_form_equals_hat_combinations_eqs_30_to_33():
    hat = lagrange_basis(TIMES, T, DT)
    tilde = lagrange_tilde_basis(TIMES, T, DT)
    for order in range(3):
        pm, p0, pT, pp = hat[order]
        expected = np.array([p0 + pm, -pm * DT, pT + pp, pp * DT])
        np.testing.assert_allclose(tilde[order], expected, rtol=1e-11, atol=1e-13)


def test_eq44_as_printed_is_wrong():
    """docs/errata.md: r~T' = -lam(1 + 2 tau - 2 tau lam - 3 tau^2 lam)/((1+lam)(1+2lam))."""
    tau = TIMES / DT
    lam = DT / T
    printed = -lam * (1 + 2 * lam - 2 * tau * lam - 3 * tau**2 * lam) / ((1 + lam) * (1 + 2 * lam))
    corrected = -lam * (1 + 2 * tau - 2 * tau * lam - 3 * tau**2 * lam) / ((1 + lam) * (1 + 2 * lam))
    ours = lagrange_tilde_basis(TIMES, T, DT)[1][3]
    np.testing.assert_allclose(ours, corrected, rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(printed - ours)) > 1e-3


@pytest.mark.parametrize("basis", ["tilde", "hermite"])
def test_derivative_forms_are_derivatives_of_value_forms(basis):
    h = 1e-4
    f = (lambda t: lagrange_tilde_basis(t, T, DT)) if basis == "tilde" else (
        lambda t: hermite_basis(t, T))
    v, d1, d2 = f(TIMES)
    vp, d1p, _ = f(TIMES + h)
    vm, d1m, _ = f(TIMES - h)
    np.testing.assert_allclose(d1, (vp - vm) / (2 * h), rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(d2, (d1p - d1m) / (2 * h), rtol=1e-7, atol=1e-9)


def test_hermite_end_conditions():
    v, d1, _ = hermite_basis(np.array([0.0, T]), T)
    np.testing.assert_allclose(v, [[1, 0], [0, 0], [0, 1], [0, 0]], atol=1e-15)
    np.testing.assert_allclose(d1, [[0, 0], [1, 0], [0, 0], [0, 1]], atol=1e-15)


def test_small_sample_period_limit_is_the_osculating_basis():
    """Paper, after Eq 48: the tilde basis tends to the 2-point osculating one as dt -> 0."""
    t = np.linspace(0, T, 25)
    herm = hermite_basis(t, T)
    errors = []
    for dt in [1e-1, 1e-2, 1e-3, 1e-4]:
        tilde = lagrange_tilde_basis(t, T, dt)
        errors.append(max(np.max(np.abs(a - b)) for a, b in zip(tilde, herm)))
    np.testing.assert_allclose(lagrange_tilde_basis(t, T, 0.0), herm, atol=1e-14)
    assert errors[-1] < 1e-4
    assert all(b < a / 5 for a, b in zip(errors, errors[1:]))  # first order in dt
