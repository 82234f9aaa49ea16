"""The bounded minimum-torque optimum: Eq 52 under an actuator limit.

Reference values and their sources:

* unbounded spherical / principal-axis rest-to-rest optimum: the cubic, ``J* = 12 I^2 Phi^2 /
  T^3`` with peak torque ``6 I Phi / T^2`` (analytic);
* bounded: the *saturated cubic* (analytic, derived below), the minimum-energy double
  integrator ``I phi'' = M``, ``|M| <= m``, rest to rest through ``Phi`` in ``T``. By the minimum
  principle ``M`` is the linear costate clipped to the bound, antisymmetric about ``T/2``:
  ``M = m`` on ``[0, t1]``, linear through zero, ``-m`` on ``[T - t1, T]``. With
  ``a = m / I`` and ``s1 = T/2 - t1`` the half-width of the linear part, the angle is
  ``Phi = 2 int_0^{T/2} s min(k s, a) ds = a (T^2/4 - s1^2/3)`` (``k = a / s1``), so
  ``s1 = sqrt(3 (T^2/4 - Phi/a))``, and ``J = 2 I^2 int_0^{T/2} min(k s, a)^2 ds =
  I^2 a^2 (T - 4 s1 / 3)``. It exists for ``6 Phi / T^2 > a`` (else the bound is inactive)
  and ``Phi <= a T^2 / 4`` (the bang-bang limit ``s1 = 0``: the minimum time
  ``2 sqrt(Phi I / m)``).
"""

import json

import numpy as np
import pytest

pytest.importorskip("casadi")

from solvers.core.attitude import quat_from_rotvec  # noqa: E402
from solvers.core.case import Case  # noqa: E402
from solvers.optimal_control.optimum import (OptimumOptions, minimum_time_lower_bound,  # noqa: E402
                                             observed_order_error, peak_torque_figures,
                                             solve_optimum)

I_SPHERE = 1000.0
PHI, T = np.radians(120.0), 60.0
AXIS = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
FAST = OptimumOptions(search=False)


def saturated_cubic_cost(inertia, phi, duration, max_torque):
    """``J*`` of the rest-to-rest single-axis slew under ``|M| <= max_torque`` (analytic, see
    the module docstring)."""
    a = max_torque / inertia
    assert 6 * phi / duration**2 > a and phi <= a * duration**2 / 4
    s1 = np.sqrt(3.0 * (duration**2 / 4 - phi / a))
    return inertia**2 * a**2 * (duration - 4.0 * s1 / 3.0)


def _sphere(max_torque=None, duration=T):
    qT = quat_from_rotvec(AXIS * PHI)
    return Case.build("sphere", [I_SPHERE] * 3, duration, duration / 60, [0, 0, 0, 1.0], np.zeros(3),
                      qT, wT=np.zeros(3), max_torque=max_torque)


def test_saturated_cubic_reference_limits():
    # analytic: at the unbounded peak the saturated cubic is the cubic, 12 I^2 Phi^2 / T^3
    peak = 6 * I_SPHERE * PHI / T**2
    J_cubic = 12 * I_SPHERE**2 * PHI**2 / T**3
    assert saturated_cubic_cost(I_SPHERE, PHI, T, peak * (1 - 1e-12)) == pytest.approx(
        J_cubic, rel=1e-9)
    # and at the bang-bang limit Phi = a T^2 / 4 it is m^2 T
    m = 4 * I_SPHERE * PHI / T**2
    assert saturated_cubic_cost(I_SPHERE, PHI, T, m) == pytest.approx(m**2 * T, rel=1e-12)


def test_inactive_bound_gives_the_unbounded_optimum():
    peak = 6 * I_SPHERE * PHI / T**2  # analytic peak of the cubic, 3.49 N m
    free = solve_optimum(_sphere(), FAST)
    bounded = solve_optimum(_sphere(max_torque=2.0 * peak), FAST)
    assert free.status == bounded.status == "certified", bounded.message
    assert abs(bounded.J - free.J) <= 1e-9 * free.J
    assert bounded.J == pytest.approx(12 * I_SPHERE**2 * PHI**2 / T**3, rel=1e-9)
    assert bounded.certification["bound_active"] is False
    assert bounded.peak_torque == pytest.approx(peak, rel=1e-6)
    assert bounded.bound_utilisation == pytest.approx(0.5, rel=1e-6)
    assert free.bound_utilisation is None and free.peak_torque == pytest.approx(peak, rel=1e-6)


@pytest.fixture(scope="module")
def norm_bounded():
    m = 0.8 * 6 * I_SPHERE * PHI / T**2
    return m, solve_optimum(_sphere(max_torque=m), FAST)


def test_norm_bound_active_is_the_saturated_cubic(norm_bounded):
    m, res = norm_bounded
    assert res.status == "certified", res.message
    J_ref = saturated_cubic_cost(I_SPHERE, PHI, T, m)
    assert res.J > 12 * I_SPHERE**2 * PHI**2 / T**3
    assert res.J == pytest.approx(J_ref, rel=1e-6)
    assert res.peak_torque <= m * (1 + 1e-6) and res.peak_torque >= m * (1 - 1e-6)
    assert res.bound_utilisation <= 1 + 1e-6
    # independent of the collocation: the re-integrated torque polynomial (DOP853)
    assert res.resim["rel_diff_J"] < 1e-7 and res.resim["err_T_deg"] < 1e-6
    second = res.certification["second_order"]
    assert second["negative"] == 0 and second["active_bounds"] > 0
    json.dumps(res.to_dict())


def test_box_bound_active_about_a_principal_axis():
    # Betts' inertia, 150 deg about body x, rest to rest in 40 s: no gyroscopic torque, so the
    # single-axis saturated cubic of M_x (analytic, module docstring) with |M_x| <= b_x
    inertia = [5621.0, 4547.0, 2364.0]
    phi, duration = np.radians(150.0), 40.0
    b = 0.85 * 6 * inertia[0] * phi / duration**2
    case = Case.build("betts-box", inertia, duration, 1.0, [0, 0, 0, 1.0], np.zeros(3),
                      quat_from_rotvec(np.array([phi, 0.0, 0.0])), wT=np.zeros(3),
                      max_torque=[b, 50.0, 50.0])
    res = solve_optimum(case, FAST)
    assert res.status == "certified", res.message
    assert res.J > 12 * inertia[0] ** 2 * phi**2 / duration**3
    assert res.J == pytest.approx(saturated_cubic_cost(inertia[0], phi, duration, b), rel=1e-6)
    assert res.peak_torque_axes[0] == pytest.approx(b, rel=1e-6)
    assert res.bound_utilisation <= 1 + 1e-6
    assert res.resim["rel_diff_J"] < 1e-7


def test_too_short_is_infeasible_with_the_minimum_time():
    m = 2.0
    T_min = 2 * np.sqrt(PHI * I_SPHERE / m)  # analytic: eigen-axis bang-bang of a sphere
    case = _sphere(max_torque=m, duration=0.9 * T_min)
    assert minimum_time_lower_bound(case) == pytest.approx(T_min, rel=1e-12)
    res = solve_optimum(case, FAST)
    assert res.status == "infeasible"
    assert not np.isfinite(res.J) and res.peak_torque is None
    assert "minimum time" in res.message and f"{0.9 * T_min:g} s" in res.message
    json.dumps(res.to_dict())


def test_peak_figures_and_observed_order_by_hand():
    from solvers.core.actuator import ActuatorLimit

    M = np.array([[3.0, 4.0, 0.0], [0.0, -1.0, 2.0]])
    f = peak_torque_figures(M, ActuatorLimit.from_value(10.0))
    assert f["peak_torque"] == 5.0 and f["peak_torque_axes"] == [3.0, 4.0, 2.0]
    assert f["bound_utilisation"] == 0.5
    assert peak_torque_figures(M, ActuatorLimit.from_value([3.0, 8.0, 4.0]))[
        "bound_utilisation"] == 1.0
    assert peak_torque_figures(M)["bound_utilisation"] is None
    # J_n = 1 + 2^(-3n): the error of the last is its distance to 1 (order 3, exact tail)
    costs = [1 + 2.0 ** (-3 * n) for n in (3, 4, 5)]
    assert observed_order_error(costs) == pytest.approx((costs[-1] - 1) / costs[-1], rel=1e-12)
    assert observed_order_error(costs[:2]) == pytest.approx(abs(costs[1] - costs[0]) / costs[1])


@pytest.mark.parametrize("name", ["max_torque",
                                  pytest.param("duration", marks=pytest.mark.slow)])
def test_bounded_sensitivity_against_the_saturated_cubic(norm_bounded, name):
    # dJ*/dm and dJ*/dT of the saturated cubic (analytic J, central differences of it) and
    # of re-solved optima (finite differences of resolve_J): the bound's multipliers enter
    from solvers.optimal_control.optimum_sensitivity import optimum_sensitivity, resolve_J

    m, res = norm_bounded
    case = _sphere(max_torque=m)
    s = optimum_sensitivity(case, res, parameters=[name])
    assert s["converged"]
    h, ref = {"max_torque": (1e-4 * m, lambda e: saturated_cubic_cost(I_SPHERE, PHI, T, m + e)),
              "duration": (1e-4 * T, lambda e: saturated_cubic_cost(I_SPHERE, PHI, T + e, m))
              }[name]
    analytic = (ref(h) - ref(-h)) / (2 * h)
    # the optimum is certified to bounded_tol, its derivative to about 1e-3
    assert s["gradient"][name] == pytest.approx(analytic, rel=1e-3)
    fd = (resolve_J(case, res, name, h) - resolve_J(case, res, name, -h)) / (2 * h)
    assert s["gradient"][name] == pytest.approx(fd, rel=1e-5)
    if name == "max_torque":
        assert s["gradient"][name] < 0  # a stronger actuator costs less


@pytest.mark.slow  # about 45 s (the law's matched re-solve and the minimum time); the API
# path of the infeasible status is checked in the default suite
def test_infeasible_case_from_the_command_line(tmp_path, monkeypatch):
    # a case file with [actuator] whose duration is below the minimum time: exit 0, the
    # optimum's status "infeasible" in summary.json, no gaps, no traceback
    from benchmark.cli import main

    m = 2.0
    T_short = 0.9 * 2 * np.sqrt(PHI * I_SPHERE / m)  # analytic minimum time, shortened
    q = quat_from_rotvec(AXIS * PHI)
    case_file = tmp_path / "short.toml"
    case_file.write_text(
        'name = "short"\n[body]\ninertia = [1000.0, 1000.0, 1000.0]\n[slew]\n'
        f"duration = {float(T_short)!r}\nsample_period = {float(T_short) / 60!r}\n"
        "q0 = [0.0, 0.0, 0.0, 1.0]\nw0 = [0.0, 0.0, 0.0]\n"
        f"qT = {list(map(float, q))!r}\nwT = [0.0, 0.0, 0.0]\n[actuator]\nmax_torque = {m}\n")
    monkeypatch.setenv("SLEWBENCH_CACHE", str(tmp_path / "cache"))
    assert main(["run", str(case_file), "--out", str(tmp_path / "out"), "--laws",
                 "osculating"]) == 0
    entry = json.loads((tmp_path / "out" / "summary.json").read_text())["cases"][0]
    assert entry["optimum"]["status"] == "infeasible"
    assert "minimum time" in entry["optimum"]["message"]
    assert entry["laws"]["osculating"]["gap"] is None


@pytest.mark.slow
def test_paper_case_1_at_0p3_newton_metre():
    # the showcase: paper case 1 (unbounded J* = 9.6358 N^2 m^2 s, peak 0.40 N m) under
    # |M| <= 0.3 N m; certified, on the bound, dearer than the unbounded optimum
    from benchmark.cases.casefile import load_case, resolve_case

    case = load_case(resolve_case("paper-1"))
    free = solve_optimum(case)
    res = solve_optimum(case.with_changes(max_torque=0.3))
    assert res.status == "certified", res.message
    assert res.J > free.J * (1 + 1e-3)
    assert abs(res.peak_torque - 0.3) <= 1e-6 * 0.3
    assert res.certification["bound_utilisation_fine"] <= 1 + 1e-6
    assert res.resim["rel_diff_J"] < 1e-7
    assert res.certification["second_order"]["negative"] == 0
    print("paper-1 at 0.3 N m:", res.J, res.certification["meshes"], res.second_transcription_J)
