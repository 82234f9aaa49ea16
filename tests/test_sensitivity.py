"""Scaled sensitivities of Eqs 60-62, checked independently of the paper's basis formulas."""

import numpy as np
import pytest

from solvers.core.sensitivity import (scaled_sensitivities, scaled_sensitivities_numeric,
                                 sensitivity_table)


def _accel_from_points(tau, lam, T, dphi0, phiT, dphiT):
    """Acceleration of the cubic through (-dt, -dt dphi0), (0, 0), (T, phiT), (T+dt, phiT +
    dt dphiT), from numpy's exact 4-point polynomial fit (independent of Eqs 30-48)."""
    dt = lam * T
    ts = np.array([-dt, 0.0, T, T + dt])
    ys = np.array([-dt * dphi0, 0.0, phiT, phiT + dt * dphiT])
    c = np.polyfit(ts, ys, 3)
    return np.polyval(np.polyder(c, 2), tau * dt)


@pytest.mark.parametrize("lam", [0.02, 0.1, 0.25, 0.4, 0.5, 0.75, 1.0])
def test_closed_form_matches_finite_differences_of_fitted_cubic(lam):
    T = 50.0  # arbitrary remaining span: the scaled sensitivities do not depend on it
    tau = np.linspace(0.0, 1.0, 2001)
    base = dict(dphi0=0.003, phiT=0.7, dphiT=-0.002)
    h = {"dphi0": 1e-3, "phiT": 1e-1, "dphiT": 1e-3}
    scale = {"dphi0": T, "phiT": T**2 / 2, "dphiT": T}
    name = {"dphi0": "S_r_kk", "phiT": "S_p_kN", "dphiT": "S_r_kN"}
    expected = scaled_sensitivities(lam)
    for key in base:
        up, dn = dict(base), dict(base)
        up[key] += h[key]
        dn[key] -= h[key]
        # the acceleration is affine in the control values: central differences are exact
        d = (_accel_from_points(tau, lam, T, **up) - _accel_from_points(tau, lam, T, **dn)) / (2 * h[key])
        got = np.max(np.abs(d)) * scale[key]
        assert got == pytest.approx(float(expected[name[key]]), rel=1e-6), key


def test_numeric_maximum_over_tau_agrees_with_closed_form():
    for lam in np.linspace(0, 1, 11):
        num = scaled_sensitivities_numeric(lam)
        ana = scaled_sensitivities(lam)
        for k, v in num.items():
            assert v == pytest.approx(float(ana[k]), rel=1e-9, abs=1e-12)


def test_paper_claim_at_most_four_times_constant_acceleration():
    lams = np.linspace(0, 1, 1001)
    s = scaled_sensitivities(lams)
    assert max(float(np.max(v)) for v in s.values()) == pytest.approx(4.0, abs=1e-12)
    assert float(s["S_r_kk"][0]) == pytest.approx(4.0)  # osculating limit lambda -> 0
    assert float(s["S_p_kN"][0]) == pytest.approx(3.0)
    assert float(s["S_r_kN"][0]) == pytest.approx(2.0)
    # S_r(k|k) and S_p(k|N) decrease monotonically as the slew progresses, S_r(k|N) does not
    assert np.all(np.diff(s["S_r_kk"]) < 0) and np.all(np.diff(s["S_p_kN"]) < 0)
    i = int(np.argmin(s["S_r_kN"]))
    assert lams[i] == pytest.approx(0.4, abs=1e-3) and s["S_r_kN"][i] == pytest.approx(10 / 21)
    assert float(s["S_r_kN"][-1]) == pytest.approx(1.0)


def _constant_acceleration_sensitivities(T, h=1e-3):
    """d a / d Phi and d a / d delta of the constant-acceleration reference trajectories the
    paper scales by, each found by solving for the quadratic and differencing (exact: a is
    linear in the datum): from rest through displacement Phi at T (phi(0) = phi'(0) = 0,
    phi(T) = Phi), and from rest to slope delta at T (phi'(0) = 0, phi'(T) = delta)."""
    def accel_through_point(Phi):
        A = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, T, T**2]])
        return 2.0 * np.linalg.solve(A, [0.0, 0.0, Phi])[2]

    def accel_to_slope(delta):
        A = np.array([[1.0, 0.0], [1.0, 2.0 * T]])  # phi' = c1 + 2 c2 t
        return 2.0 * np.linalg.solve(A, [0.0, delta])[1]

    return ((accel_through_point(h) - accel_through_point(-h)) / (2 * h),
            (accel_to_slope(h) - accel_to_slope(-h)) / (2 * h))


@pytest.mark.parametrize("T", [1.0, 7.0, 300.0])
@pytest.mark.parametrize("lam", [0.1, 0.5, 1.0])
def test_scaling_is_by_the_constant_acceleration_reference(T, lam):
    """The scaled sensitivities (Eqs 60-62) are the cubic's sensitivities divided by those of a
    constant-acceleration trajectory through the same control point (Phi -> 2/T^2, slope ->
    1/T), for any remaining span T: the module's scale factors T and T^2/2 against the reference
    trajectories solved here, and the cubic's sensitivities from numpy's 4-point fit (so a
    factor that is right only at T = 1, such as T in place of T^2/2, fails)."""
    per_point, per_slope = _constant_acceleration_sensitivities(T)
    tau = np.linspace(0.0, 1.0, 2001)
    base = dict(dphi0=0.003, phiT=0.7, dphiT=-0.002)
    h = {"dphi0": 1e-3, "phiT": 1e-1, "dphiT": 1e-3}
    reference = {"dphi0": per_slope, "phiT": per_point, "dphiT": per_slope}
    name = {"dphi0": "S_r_kk", "phiT": "S_p_kN", "dphiT": "S_r_kN"}
    got = scaled_sensitivities_numeric(lam, T=T)
    for key in base:
        up, dn = dict(base), dict(base)
        up[key] += h[key]
        dn[key] -= h[key]
        d = (_accel_from_points(tau, lam, T, **up)
             - _accel_from_points(tau, lam, T, **dn)) / (2 * h[key])
        expected = np.max(np.abs(d)) / reference[key]
        assert got[name[key]] == pytest.approx(expected, rel=1e-6), key
        assert got[name[key]] == pytest.approx(float(scaled_sensitivities(lam)[name[key]]),
                                               rel=1e-9), key


def test_table_and_bad_lambda():
    rows = sensitivity_table()
    assert len(rows) == 21 and rows[0]["lambda"] == 0.0 and rows[-1]["lambda"] == 1.0
    with pytest.raises(ValueError):
        scaled_sensitivities(1.5)


# ---------------------------------------------------------------------------------------------
# sensitivity of the optimum (envelope theorem) vs finite differences of re-solved J*
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sphere_optimum():
    from benchmark.cases.casefile import load_case, resolve_case
    from solvers.optimal_control.optimum import OptimumOptions, solve_optimum

    case = load_case(resolve_case("spherical-rest"))
    opt = solve_optimum(case, OptimumOptions(search=False, second_transcription=False))
    assert opt.status in ("certified", "unconverged") and np.isfinite(opt.J)
    return case, opt


def test_optimum_sensitivity_analytic_sphere(sphere_optimum):
    """Analytic anchor: J* = 12 I^2 Phi^2 / T^3 for a rest-to-rest slew of a
    spherical body, so dJ*/dT = -3 J*/T, sum_i dJ*/dI_ii = 2 J*/I (uniform scaling of the
    inertia) and dJ*/dPhi = 2 J*/Phi (rotation of qT about the eigen-axis)."""
    from solvers.core.attitude import rotvec_from_quat
    from solvers.optimal_control.optimum_sensitivity import optimum_sensitivity

    case, opt = sphere_optimum
    s = optimum_sensitivity(case, opt)
    J, T, I = s["J"], case.duration, 1000.0
    phi = rotvec_from_quat(case.qT)
    Phi = np.linalg.norm(phi)
    assert J == pytest.approx(12 * I**2 * Phi**2 / T**3, rel=1e-8)
    g = s["gradient"]
    assert g["duration"] == pytest.approx(-3 * J / T, rel=1e-6)
    assert sum(g[f"inertia[{i}]"] for i in range(3)) == pytest.approx(2 * J / I, rel=1e-6)
    # qT -> qT exp(eps e_i): in the body frame at T the eigen-axis has the same components
    dphi = sum(g[f"qT_rot[{i}]"] * phi[i] / Phi for i in range(3))
    assert dphi == pytest.approx(2 * J / Phi, rel=1e-6)


@pytest.mark.parametrize("name,h", [("inertia[1]", 1.0), ("duration", 0.01), ("w0[0]", 1e-5),
                                    ("wT[2]", 1e-5), ("q0_rot[1]", 1e-5), ("qT_rot[0]", 1e-5),
                                    ("bias[2]", 0.01)])
def test_optimum_sensitivity_matches_finite_differences(sphere_optimum, name, h):
    from solvers.optimal_control.optimum_sensitivity import optimum_sensitivity, resolve_J

    case, opt = sphere_optimum
    g = optimum_sensitivity(case, opt, parameters=[name])["gradient"][name]
    fd = (resolve_J(case, opt, name, h) - resolve_J(case, opt, name, -h)) / (2 * h)
    assert g == pytest.approx(fd, rel=1e-5, abs=1e-7 * abs(opt.J))
