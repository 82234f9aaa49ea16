"""Tests of the certified minimum-torque optimum (solvers.optimal_control.optimum).

Spherical bodies of the paper's cases use I = 1000 kg m^2 here (the team has not fixed the
paper's spherical moment; costs scale with I^2).
"""

import json

import numpy as np
import pytest

pytest.importorskip("casadi")

from benchmark.cases.casefile import load_case, resolve_case  # noqa: E402
from solvers.core.attitude import eigen_angle, quat_from_rotvec  # noqa: E402
from solvers.core.case import Case  # noqa: E402
from solvers.core.dynamics import angular_acceleration, quat_derivative  # noqa: E402
from solvers.optimal_control.optimum import OptimumOptions, OptimumResult, solve_optimum  # noqa: E402
from solvers.optimal_control.transcriptions.lgr import get_lgr  # noqa: E402

I_SPHERE = 1000.0  # kg m^2, spherical test bodies (the paper cases' own moment is 1000 too)


def paper_case(n):
    """Paper case ``n`` (1-3) from its one definition, ``cases/paper-<n>.toml``."""
    return load_case(resolve_case(f"paper-{n}"))


@pytest.fixture(scope="module")
def paper2_global():
    return solve_optimum(paper_case(2))


def test_spherical_rest_to_rest_is_the_eigen_axis_cubic():
    # analytic: J* = 12 I^2 Phi^2 / T^3 for a spherical body, rest to rest
    phi, T = np.radians(120.0), 60.0
    qT = quat_from_rotvec(np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0) * phi)
    case = Case.build("sphere", [I_SPHERE] * 3, T, 1.0, [0, 0, 0, 1.0], np.zeros(3), qT,
                      wT=np.zeros(3))
    res = solve_optimum(case)
    assert res.status == "certified", res.message
    J_analytic = 12 * I_SPHERE**2 * phi**2 / T**3
    assert res.J == pytest.approx(J_analytic, rel=1e-8)
    assert res.sign == 1
    assert res.rel_error < 1e-9


def test_asymmetric_principal_axis_slew_betts():
    # Betts, Practical Methods for Optimal Control, ex. 10.15 inertia; 150 deg about the
    # principal x axis, rest to rest in 40 s: no gyroscopic torque, so the analytic
    # J* = 12 Ix^2 Phi^2 / T^3 of the single-axis cubic.
    inertia = [5621.0, 4547.0, 2364.0]
    phi, T = np.radians(150.0), 40.0
    qT = quat_from_rotvec(np.array([phi, 0.0, 0.0]))
    case = Case.build("betts", inertia, T, 1.0, [0, 0, 0, 1.0], np.zeros(3), qT, wT=np.zeros(3))
    res = solve_optimum(case, OptimumOptions(search=False))
    assert res.status == "certified", res.message
    assert res.J == pytest.approx(12 * inertia[0] ** 2 * phi**2 / T**3, rel=1e-8)


def _reintegrate(case, traj):
    # independent of the solver: piecewise-linear torque of the dense trajectory, RK4 through
    # solvers.core.dynamics (coarse check of the physics; the tight one is in result.resim)
    t, M = traj["t"], traj["M"]
    q, w = np.array(case.q0), np.array(case.w0)
    J = 0.0

    def f(y, m):
        return np.concatenate([quat_derivative(y[:4], y[4:]),
                               angular_acceleration(case.inertia, case.inertia_inv,
                                                    case.momentum_bias, y[4:], m)])

    y = np.concatenate([q, w])
    for i in range(len(t) - 1):
        h = t[i + 1] - t[i]
        m0, m1 = M[i], M[i + 1]
        mh = 0.5 * (m0 + m1)
        k1 = f(y, m0)
        k2 = f(y + h / 2 * k1, mh)
        k3 = f(y + h / 2 * k2, mh)
        k4 = f(y + h * k3, m1)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        J += h / 6 * (m0 @ m0 + 4 * mh @ mh + m1 @ m1)
    return y, J


def test_paper2_certification(paper2_global):
    res = paper2_global
    assert res.status == "certified", res.message
    # re-integrated (scipy DOP853 through solvers.core.dynamics) J equals J* to 1e-7
    assert res.resim["J"] == pytest.approx(res.J, rel=1e-7)
    assert res.resim["err_T_deg"] < 1e-6
    assert res.resim["rate_err_T_deg_s"] < 1e-6
    # Hermite-Simpson (independent transcription) agrees to 1e-7
    assert res.second_transcription_J == pytest.approx(res.J, rel=1e-7)
    assert res.rel_error < 1e-9
    # coarse independent re-integration of the dense trajectory reaches the target too
    y, J = _reintegrate(paper_case(2), res.trajectory)
    assert np.degrees(eigen_angle(y[:4], paper_case(2).qT)) < 1e-2
    assert J == pytest.approx(res.J, rel=1e-3)


def test_paper2_global_search_beats_slerp_guess(paper2_global):
    # Pinned from this solver (I = 1000): slerp guess towards qT as given converges to
    # J = 393.90953 ("this solver, slerp guess"); the global search finds J = 338.82959 on -qT
    # ("global search"), ~14% lower. Assert the ratio, not the digits.
    slerp = solve_optimum(paper_case(2), OptimumOptions(search=False, refine=False,
                                                        second_transcription=False))
    assert slerp.status == "unconverged"  # refinement switched off: not certified
    assert np.isfinite(slerp.J) and slerp.sign == 1
    assert slerp.J == pytest.approx(393.90953, rel=1e-5)  # this solver, slerp guess
    assert paper2_global.J == pytest.approx(338.82959, rel=1e-5)  # this solver, global search
    ratio = paper2_global.J / slerp.J
    assert ratio < 0.9
    # several distinct local optima, sorted, the best first
    Js = [o["J"] for o in paper2_global.local_optima]
    assert len(Js) >= 3 and Js == sorted(Js) and Js[0] == pytest.approx(paper2_global.J, rel=1e-8)


def test_warm_start_and_terminal_override(paper2_global):
    case = paper_case(2)
    traj = paper2_global.trajectory
    opts = OptimumOptions(search=False, refine=False, second_transcription=False)
    res = solve_optimum(case, opts, warm_starts={"best": traj})
    warm = [s for s in res.starts if s["guess"] == "warm:best"]
    assert warm and warm[0]["converged"] and warm[0]["sign"] == -1
    assert res.J == pytest.approx(paper2_global.J, rel=1e-8)
    # terminal override with the other quaternion sign is the same attitude: same optimum
    res2 = solve_optimum(case, OptimumOptions(refine=False, second_transcription=False),
                         terminal=(-case.qT, case.wT))
    assert res2.J == pytest.approx(paper2_global.J, rel=1e-8)
    assert res2.sign == +1


@pytest.mark.parametrize("opts", [OptimumOptions(max_iter=1),
                                  OptimumOptions(max_solve_seconds=1e-6)])
def test_forced_failure_is_a_result(opts):
    res = solve_optimum(paper_case(3), opts)
    assert isinstance(res, OptimumResult)
    assert res.status != "certified"
    assert res.message
    assert not np.isfinite(res.J) or res.status == "unconverged"
    json.dumps(res.to_dict())


def test_result_is_json_safe_and_nlp_is_cached(paper2_global):
    d = paper2_global.to_dict()
    assert "trajectory" not in d
    text = json.dumps(d)
    assert "certified" in text
    opts = OptimumOptions()
    assert hash(opts) == hash(OptimumOptions()) and opts.as_dict()["mesh_intervals"] == 20
    a = get_lgr(20, 5, opts.ipopt_options())
    assert get_lgr(20, 5, opts.ipopt_options()) is a
    tr = paper2_global.trajectory
    assert tr["q"].shape[1] == 4 and tr["w"].shape[1] == 3 and tr["M"].shape == tr["w"].shape
    assert np.allclose(np.linalg.norm(tr["q"], axis=1), 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("n", [1, 3])
def test_paper_cases_certified(n):
    res = solve_optimum(paper_case(n))
    assert res.status == "certified", res.message


def test_nlp_ipopt_options_barrier_only_for_unbounded_nlps():
    from solvers.optimal_control.transcriptions.base import nlp_ipopt_options

    ipopt = OptimumOptions().ipopt_options()
    assert ipopt["mumps_permuting_scaling"] == 0 and ipopt["mu_init_unbounded"] == 1e-9
    unbounded = nlp_ipopt_options(ipopt, None)
    assert unbounded["mu_init"] == 1e-9 and "mu_init_unbounded" not in unbounded
    for kind in ("box", "norm"):
        bounded = nlp_ipopt_options(ipopt, kind)
        assert "mu_init" not in bounded and "mu_init_unbounded" not in bounded
        assert bounded["bound_relax_factor"] == 1e-10
    # an explicit mu_init wins; None keeps IPOPT's default barrier
    assert nlp_ipopt_options(dict(ipopt, mu_init=0.5), None)["mu_init"] == 0.5
    assert "mu_init" not in nlp_ipopt_options(OptimumOptions(mu_init_unbounded=None)
                                              .ipopt_options(), None)


def test_solver_settings_do_not_move_the_optimum():
    # the same certified J* with this release's IPOPT settings and with IPOPT's defaults
    # (MUMPS' automatic permuting scaling, initial barrier 0.1) on an asymmetric body with a
    # tumbling start, where no closed form exists; and both equal to the analytic cubic on a
    # spherical body (J* = 12 I^2 Phi^2 / T^3)
    default = OptimumOptions()
    release = OptimumOptions(mumps_permuting_scaling=7, mu_init_unbounded=None)
    qT = quat_from_rotvec(np.array([0.3, -0.8, 0.5]))
    case = Case.build("tumbling", [30.0, 45.0, 60.0], 50.0, 1.0, [0, 0, 0, 1.0],
                      np.radians([0.4, -0.2, 0.1]), qT, wT=np.zeros(3))
    a, b = solve_optimum(case, default), solve_optimum(case, release)
    assert a.status == b.status == "certified", (a.message, b.message)
    assert a.J == pytest.approx(b.J, rel=1e-10) and a.sign == b.sign
    phi, T = np.radians(90.0), 30.0
    sphere = Case.build("sphere", [I_SPHERE] * 3, T, 1.0, [0, 0, 0, 1.0], np.zeros(3),
                        quat_from_rotvec(np.array([0.0, phi, 0.0])), wT=np.zeros(3))
    for options in (default, release):
        res = solve_optimum(sphere, options)
        assert res.status == "certified", res.message
        assert res.J == pytest.approx(12 * I_SPHERE**2 * phi**2 / T**3, rel=1e-9)
