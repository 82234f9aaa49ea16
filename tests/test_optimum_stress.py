"""A certified optimum on degenerate and badly scaled cases, and J* = 0.

Reference values and their sources:

* eigen-axis cost ``12 I^2 Phi^2 / T^3`` (analytic: the smoothstep angle profile, exact in
  closed form; it is the optimum of a spherical body and an extremal about any principal axis);
* the flat-body optima below the eigen-axis cost: regression values from commit 858fe92, each
  checked here independently by the DOP853 re-integration of the optimal torque and by the
  second-order check showing the eigen-axis extremal is a saddle.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from benchmark.cases.stress_cases import eigen_axis_cost, stress_cases
from solvers.core.case import Case
from solvers.core.gap import cost_floor, cost_scale, relative_change, relative_gap
from solvers.optimal_control.guesses import trajectory_to_lgr
from solvers.optimal_control.optimum import (OptimumOptions, failed_search, initial_guesses,
                                             mesh_error_estimate, second_order_check,
                                             solve_optimum)
from solvers.optimal_control.problem import scaled_parameters
from solvers.optimal_control.transcriptions.base import rejection
from solvers.optimal_control.transcriptions.lgr import get_lgr


def _about_z(inertia, angle_deg, T=60.0):
    half = np.radians(angle_deg) / 2
    return Case.build("about-z", inertia, T, 1.0, [0, 0, 0, 1], [0, 0, 0],
                      [0, 0, np.sin(half), np.cos(half)], wT=[0, 0, 0])


def _eigen_axis_stationary_point(case):
    """The eigen-axis extremal as IPOPT finds it from the eigen-axis guess (no search).

    The problem depends on q0 and qT only through ``q0^-1 qT``; solved from q0 = identity the
    eigen-axis guess has exactly zero transverse components, and IPOPT stays on the extremal
    even where it is a saddle."""
    from solvers.core.attitude import quat_conjugate, quat_multiply

    rel = quat_multiply(quat_conjugate(case.q0), case.qT)
    rel[np.abs(rel) < 1e-12] = 0.0  # round-off of q0 would break the symmetry
    case = Case.build(case.name, case.inertia, case.duration, case.sample_period,
                      [0, 0, 0, 1], case.w0, rel, wT=case.wT)
    options = OptimumOptions()
    tr = get_lgr(options.mesh_intervals, options.degree, options.ipopt_options())
    sign, traj = initial_guesses(case, case.qT, case.wT)["eigen[+0]"]
    x0, _ = trajectory_to_lgr(tr, traj, case)
    p = scaled_parameters(case.inertia, case.momentum_bias, case.duration, case.q0, case.w0,
                          sign * case.qT, case.wT)[0]
    sol = tr.solver(x0=x0, p=p, lbg=tr.lbg, ubg=tr.ubg)
    J = float(sol["f"]) * cost_scale(case.inertia, case.duration)
    return tr, np.array(sol["x"]).ravel(), p, J


@pytest.mark.parametrize("inertia, J_reference", [
    ([10.0, 20.0, 30.0], 0.30559363594409),   # flat plate, I3 = I1 + I2
    ([10.0, 20.0, 29.7], 0.30310885575547),   # near-flat, I3 = 0.99 (I1 + I2)
])
def test_flat_body_about_major_axis_leaves_the_saddle(inertia, J_reference):
    case = _about_z(inertia, 150.0)
    J_eigen = eigen_axis_cost(inertia[2], np.radians(150.0), 60.0)
    # the eigen-axis extremal: IPOPT's point matches the analytic cost to 1e-9 (a user's
    # report gave 0.33587497 for the near-flat body) but the reduced Hessian has negative
    # eigenvalues
    tr, x, p, J_stationary = _eigen_axis_stationary_point(case)
    assert abs(J_stationary - J_eigen) <= 1e-9 * J_eigen
    if inertia[2] == 29.7:
        assert abs(J_eigen - 0.33587497) < 5e-9
    check = second_order_check(tr.N, tr.degree, x, p)
    assert check["negative"] >= 1 and check["min_eig"] < -1e-3 * check["max_eig"]

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = solve_optimum(case)
    assert result.status == "certified", result.message
    assert result.J < J_eigen * (1 - 0.05)
    assert abs(result.J - J_reference) <= 1e-8 * J_reference
    # independent of the collocation: the re-integrated optimal torque reaches the target
    assert result.resim["rel_diff_J"] < 1e-9
    assert result.resim["err_T_deg"] < 1e-6 and result.resim["rate_err_T_deg_s"] < 1e-6
    assert result.certification["second_order"]["negative"] == 0
    assert "Solved_To_Acceptable_Level" not in result.message


def test_eigen_axis_is_the_optimum_off_the_flat_limit():
    """[10, 20, 25] about z: the eigen-axis is a strict local minimum and the certified J*."""
    case = _about_z([10.0, 20.0, 25.0], 150.0)
    result = solve_optimum(case)
    assert result.status == "certified", result.message
    J_eigen = eigen_axis_cost(25.0, np.radians(150.0), 60.0)
    assert abs(result.J - J_eigen) <= 1e-9 * J_eigen
    assert result.certification["second_order"]["min_eig"] > 0


def test_zero_angle_slew_certified_zero_without_warnings(tmp_path, monkeypatch):
    from benchmark.cli import main

    case_file = tmp_path / "zero.toml"
    case_file.write_text(
        'name = "zero"\n[body]\ninertia = [10.0, 20.0, 30.0]\n[slew]\nduration = 60.0\n'
        "sample_period = 1.0\nq0 = [0.0, 0.0, 0.0, 1.0]\nw0 = [0.0, 0.0, 0.0]\n"
        "qT = [0.0, 0.0, 0.0, 1.0]\nwT = [0.0, 0.0, 0.0]\n")
    monkeypatch.setenv("SLEWBENCH_CACHE", str(tmp_path / "cache"))
    import json

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["run", str(case_file), "--out", str(tmp_path / "out")]) == 0
    entry = json.loads((tmp_path / "out" / "summary.json").read_text())["cases"][0]
    assert entry["optimum"]["status"] == "certified"
    assert entry["optimum"]["J"] == 0.0
    for law in entry["laws"].values():
        assert law["gap"] is None and law["excess"] == pytest.approx(law["J_M"], abs=1e-30)
    assert entry["curvature_audit"]["status"] == "optimal"
    assert entry["curvature_audit"]["ratio"] is None and "undefined" in \
        entry["curvature_audit"]["message"]


def test_relative_gap_floor_and_excess():
    # hand-computed
    assert relative_gap(1.5, 1.0, 1e-12) == (0.5, 0.5)
    assert relative_gap(2e-13, 0.0, 1e-12) == (None, 2e-13)
    assert relative_gap(None, 1.0, 0.0) == (None, None)
    assert relative_gap(float("nan"), 1.0, 0.0) == (None, None)
    assert relative_change(0.0, 0.0, 1e-12) == 0.0
    assert relative_change(1e-15, 0.0, 1e-12) == pytest.approx(1e-3)
    # the floor is 1e-12 of (trace(I)/3)^2 / T^3
    assert cost_floor([10.0, 20.0, 30.0], 10.0) == pytest.approx(1e-12 * 400.0 / 1000.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert mesh_error_estimate(0.0, 0.0, 5) == 0.0
        assert mesh_error_estimate(0.0, 1e-20, 5, floor=1e-12) < 1e-8


def test_failure_message_never_gives_success_as_reason():
    records = [dict(guess="a", sign=1, J=1.0, status="Solved_To_Acceptable_Level",
                    iterations=3, converged=False,
                    rejected=rejection({"status": "Solved_To_Acceptable_Level",
                                         "x": np.zeros(3), "f": 1.0, "g_viol": 1e-3})),
               dict(guess="b", sign=1, J=1.0, status="Maximum_Iterations_Exceeded",
                    iterations=3, converged=False,
                    rejected=rejection({"status": "Maximum_Iterations_Exceeded"}))]
    msg = failed_search(records, 6, 0.0, OptimumOptions()).message
    assert "a: IPOPT exit Solved_To_Acceptable_Level but the constraint violation 1.00e-03" in msg
    assert "b: IPOPT exit Maximum_Iterations_Exceeded" in msg


def _check_member(member):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = solve_optimum(member.case)
    assert result.status == "certified", (member.case.name, result.message)
    floor = cost_floor(member.case.inertia, member.case.duration)
    if member.eigen_axis_J is not None:
        rel = relative_change(result.J, member.eigen_axis_J, floor)
        if member.kind == "spherical" or member.eigen_axis_J <= floor:
            assert rel <= 1e-9, (member.case.name, result.J, member.eigen_axis_J)
        else:
            # about a principal axis the eigen-axis cubic is an extremal and an upper bound:
            # J* equals it, or it is cheaper and then the eigen-axis point is a saddle
            assert result.J <= member.eigen_axis_J * (1 + 1e-9), member.case.name
            if rel > 1e-9:
                tr, x, p, _ = _eigen_axis_stationary_point(member.case)
                assert second_order_check(tr.N, tr.degree, x, p)["negative"] >= 1
    return result


# the default suite: exactly 0 deg, exactly 180 deg, a spherical body about a random axis, a
# tumbling start (member 0, a flat body about its major axis, is the flat-plate test above)
@pytest.mark.parametrize("index", [1, 2, 3, 4])
def test_stress_family_representatives(index):
    _check_member(stress_cases(index + 1)[index])


@pytest.mark.slow
def test_stress_family_full():
    worst = {"mesh": 0.0, "resim": 0.0, "second": 0.0}
    for member in stress_cases(40):
        r = _check_member(member)
        worst["mesh"] = max(worst["mesh"], r.rel_error or 0.0)
        worst["resim"] = max(worst["resim"], r.resim["rel_diff_J"])
        worst["second"] = max(worst["second"], r.certification["second_rel_diff"])
    print("worst certification figures:", worst)


def test_second_order_check_against_dense_null_space():
    """Sparse sensitivity reduction against a dense SVD null space and dense least squares."""
    import scipy.linalg as sl

    from solvers.optimal_control.transcriptions.lgr import get_lgr_derivatives

    case = _about_z([10.0, 20.0, 30.0], 150.0)
    tr, x, p, _ = _eigen_axis_stationary_point(case)
    check = second_order_check(tr.N, tr.degree, x, p)
    fun = get_lgr_derivatives(tr.N, tr.degree)
    grad, A, _ = (np.array(v) for v in fun(x, p, np.zeros(fun.size1_out(1))))
    A = A[:-1]
    lam = np.linalg.lstsq(A.T, -grad.ravel(), rcond=None)[0]
    H = np.array(fun(x, p, np.concatenate([lam, [0.0]]))[2])
    Z = sl.null_space(A)
    eig = np.linalg.eigvalsh(Z.T @ H @ Z)
    assert check["min_eig"] == pytest.approx(eig[0], rel=1e-6)
    assert check["max_eig"] == pytest.approx(eig[-1], rel=1e-6)
    assert check["negative"] == int(np.sum(eig < -1e-8 * eig[-1])) == 2


def test_family_path_equals_per_case_path():
    """solve_optimum_family: the same certified J* (own and matched) as solve_optimum."""
    from benchmark.perf.optimum import family_inputs
    from benchmark.cases.random_cases import random_cases
    from solvers.optimal_control.optimum import solve_optimum_family

    cases = random_cases(2, 11, duration=60.0, sample_period=1.0)
    warm, matched = family_inputs(cases)
    family = solve_optimum_family(cases, warm_starts=warm, matched=matched, neighbours=[])
    for case, w, m, got in zip(cases, warm, matched, family):
        own = solve_optimum(case, warm_starts=w)
        assert own.status == got["optimum"].status == "certified"
        assert abs(own.J - got["optimum"].J) <= 1e-9 * own.J
        # screening kept at most two starts (plus the neighbour) on the search mesh
        fine = [r for r in got["optimum"].starts if "@N8" in r["guess"]]
        assert 1 <= len(fine) <= 2
        for law, (q_T, w_T, traj) in m.items():
            ref = solve_optimum(case, warm_starts={law: traj}, terminal=(q_T, w_T))
            assert got["matched"][law].status == "certified"
            assert abs(ref.J - got["matched"][law].J) <= 1e-9 * ref.J
