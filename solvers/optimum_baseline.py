"""The straightforward way to the certified optimum: ``casadi.Opti``, rebuilt for every solve.

This is the *performance baseline* of :mod:`solvers.optimum` (``slewbench bench``): the same
problem, the same transcriptions (LGR collocation of :mod:`solvers.transcription_lgr`, the
Hermite-Simpson cross-check of :mod:`solvers.transcription_hs`), the same starts, global search
and certification, but written the way a first implementation usually is:

* a new ``casadi.Opti`` problem for every start, every refinement mesh and every
  Hermite-Simpson solve;
* MX expressions, no ``expand`` to SX;
* the case data (inertia, bias, boundary conditions) baked into the expressions as constants
  instead of NLP parameters, so nothing can be reused.

It is kept correct on purpose (tests/test_batch.py checks it against :func:`solve_optimum` on
the analytic sphere) so that the benchmark compares equal work. The decision vector has the
same layout as the built NLPs, and the helpers that do not depend on the NLP construction
(initial guesses, interpolation onto the mesh, re-integration of the optimal torque) are
shared with :mod:`solvers.optimum`.

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rate in body axes;
``q_dot = 1/2 q (x) [omega, 0]``; ``I omega_dot + omega x (I omega + h) = M``; scaled variables
as in :mod:`solvers.transcription_lgr`.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .case import Case
from .optimum import (
    OptimumOptions,
    OptimumResult,
    _continuous_sign,
    _trajectory_to_lgr,
    certify_resimulation,
    distinct_local_optima,
    failed_search,
    initial_guesses,
    mesh_error_estimate,
)
from .transcription_lgr import LGRTranscription, _qmul, radau_data, scaled_parameters

__all__ = ["solve_optimum_baseline"]


def _layout(N, d):
    """An LGR layout (node times, pack/unpack, evaluate) without a built solver."""
    tau, C, B = radau_data(d)
    return LGRTranscription(N, d, None, tau, B, np.zeros(0), np.zeros(0), {}), C


def _split(p):
    p = np.asarray(p, dtype=float)
    return (ca.DM(p[0:9].reshape(3, 3, order="F")), ca.DM(p[9:12]), ca.DM(p[12:16]),
            ca.DM(p[16:19]), ca.DM(p[19:23]), ca.DM(p[23:26]))


def _run_opti(opti, x, J, x0, ipopt):
    """Solve a built Opti problem; returns the same dict as ``optimum._solve_nlp`` plus the
    CasADi/IPOPT timing statistics."""
    t0 = time.perf_counter()
    opti.set_initial(x, x0)
    # record_time: the stats then hold t_wall_total, the IPOPT call without the NLP setup that
    # Opti does inside solve() (derivative graphs, nlpsol construction)
    opti.solver("ipopt", {"print_time": False, "expand": False, "record_time": True}, dict(ipopt))
    out = {}
    try:
        sol = opti.solve()
        xv, f = np.array(sol.value(x)).ravel(), float(sol.value(J))
    except RuntimeError as exc:  # IPOPT did not succeed: a result, not an error
        out["exception"] = str(exc)
        try:
            xv, f = np.array(opti.debug.value(x)).ravel(), float(opti.debug.value(J))
        except Exception:  # pragma: no cover - nothing to read back
            xv, f = None, float("nan")
    stats = opti.stats()
    status = str(stats.get("return_status", "unknown"))
    viol = float("nan")
    if xv is not None:
        g = np.array(opti.debug.value(opti.g)).ravel()
        lbg = np.array(opti.debug.value(opti.lbg)).ravel()
        ubg = np.array(opti.debug.value(opti.ubg)).ravel()
        viol = float(np.max(np.maximum(lbg - g, 0) + np.maximum(g - ubg, 0))) if g.size else 0.0
    out.update(x=xv, f=f, status=status,
               success=bool(stats.get("success", False)) and status == "Solve_Succeeded"
               and xv is not None and bool(np.all(np.isfinite(xv))) and viol < 1e-8,
               iterations=int(stats.get("iter_count", -1)), g_viol=viol,
               seconds=time.perf_counter() - t0, stats=dict(stats))
    return out


def _solve_lgr(N, d, p, x0, ipopt):
    """Build (Opti, MX, constants) and solve the LGR NLP of ``solvers.transcription_lgr``."""
    t_build = time.perf_counter()
    lay, C = _layout(N, d)
    In, Hn, q0, W0, qTs, WT = _split(p)
    opti = ca.Opti()
    n_nodes, n_ctrl = N * d + 1, N * d
    x = opti.variable(7 * n_nodes + 3 * n_ctrl)
    S = ca.reshape(x[: 7 * n_nodes], 7, n_nodes)
    U = ca.reshape(x[7 * n_nodes:], 3, n_ctrl)
    h = 1.0 / N
    opti.subject_to(S[0:4, 0] - q0 == 0)
    opti.subject_to(S[4:7, 0] - W0 == 0)
    J = 0
    for k in range(N):
        Sk = S[:, k * d: k * d + d + 1]
        for r in range(d):
            col = k * d + r + 1
            deriv = ca.mtimes(Sk, ca.DM(C[:, r])) / h
            q, W = S[0:4, col], S[4:7, col]
            u = U[:, k * d + r]
            opti.subject_to(deriv[0:4] - 0.5 * _qmul(q, ca.vertcat(W, 0)) == 0)
            opti.subject_to(ca.mtimes(In, deriv[4:7]) + ca.cross(W, ca.mtimes(In, W) + Hn) - u
                            == 0)
            J = J + h * lay.quad_weights[r] * ca.dot(u, u)
    rel = _qmul(ca.vertcat(-qTs[0:3], qTs[3]), S[0:4, -1])
    opti.subject_to(rel[0:3] == 0)
    opti.subject_to(S[4:7, -1] - WT == 0)
    opti.subject_to(rel[3] >= 0)
    opti.minimize(J)
    build = time.perf_counter() - t_build
    r = _run_opti(opti, x, J, x0, ipopt)
    r["build_seconds"] = build
    return r, lay


def _solve_hs(N, p, Inv, x0, ipopt):
    """Build (Opti, MX, constants) and solve the Hermite-Simpson NLP."""
    t_build = time.perf_counter()
    In, Hn, q0, W0, qTs, WT = _split(p)
    Inv = ca.DM(np.asarray(Inv, dtype=float))
    n = 2 * N + 1
    opti = ca.Opti()
    x = opti.variable(10 * n)
    S = ca.reshape(x[: 7 * n], 7, n)
    U = ca.reshape(x[7 * n:], 3, n)
    h = 1.0 / N

    def f(s, u):
        q, W = s[0:4], s[4:7]
        return ca.vertcat(0.5 * _qmul(q, ca.vertcat(W, 0)),
                          ca.mtimes(Inv, u - ca.cross(W, ca.mtimes(In, W) + Hn)))

    opti.subject_to(S[0:4, 0] - q0 == 0)
    opti.subject_to(S[4:7, 0] - W0 == 0)
    F = [f(S[:, i], U[:, i]) for i in range(n)]
    J = 0
    for k in range(N):
        a, m, b = 2 * k, 2 * k + 1, 2 * k + 2
        opti.subject_to(S[:, m] - 0.5 * (S[:, a] + S[:, b]) - h / 8.0 * (F[a] - F[b]) == 0)
        opti.subject_to(S[:, b] - S[:, a] - h / 6.0 * (F[a] + 4 * F[m] + F[b]) == 0)
        J = J + h / 6.0 * (ca.dot(U[:, a], U[:, a]) + 4 * ca.dot(U[:, m], U[:, m])
                           + ca.dot(U[:, b], U[:, b]))
    rel = _qmul(ca.vertcat(-qTs[0:3], qTs[3]), S[0:4, -1])
    opti.subject_to(rel[0:3] == 0)
    opti.subject_to(S[4:7, -1] - WT == 0)
    opti.subject_to(rel[3] >= 0)
    opti.minimize(J)
    build = time.perf_counter() - t_build
    r = _run_opti(opti, x, J, x0, ipopt)
    r["build_seconds"] = build
    return r


def solve_optimum_baseline(case: Case, options: OptimumOptions | None = None, warm_starts=None,
                           terminal=None, record=None) -> OptimumResult:
    """Same contract and result as :func:`solvers.optimum.solve_optimum`, built the slow way.

    Parameters
    ----------
    case, options, warm_starts, terminal
        As for :func:`solvers.optimum.solve_optimum`.
    record : list, optional
        If given, one dict per IPOPT solve is appended: ``{"kind", "N", "build_seconds",
        "seconds", "iterations", "stats"}`` (``stats`` is ``Opti.stats()``).
    """
    options = options or OptimumOptions()
    t_start = time.perf_counter()
    qT, wT = (case.qT, case.wT) if terminal is None else terminal
    qT = np.asarray(qT, float) / np.linalg.norm(qT)
    wT = np.asarray(wT, float)
    T = case.duration
    ic = float(np.trace(case.inertia) / 3.0)
    Jfac = ic**2 / T**3
    ipopt = options.ipopt_options()
    d = options.degree
    record = [] if record is None else record

    def params(sign):
        return scaled_parameters(case.inertia, case.momentum_bias, T, case.q0, case.w0,
                                 sign * qT, wT)[0]

    def lgr(N, p, x0, kind):
        r, lay = _solve_lgr(N, d, p, x0, ipopt)
        record.append({"kind": kind, "N": N, "build_seconds": r["build_seconds"],
                       "seconds": r["seconds"], "iterations": r["iterations"],
                       "stats": r["stats"]})
        return r, lay

    lay, _ = _layout(options.mesh_intervals, d)
    guesses = initial_guesses(case, qT, wT, options.windings)
    if not options.search:
        name = "eigen[+0]" if guesses["eigen[+0]"][0] == 1 else "eigen[-1]"
        starts = {f"slerp:{name}": guesses[name]}
    else:
        starts = dict(guesses)
    for wname, traj in (warm_starts or {}).items():
        q_end = _continuous_sign(traj["q"])[-1]
        starts[f"warm:{wname}"] = (1 if np.dot(q_end, qT) >= 0 else -1, traj)

    records, solutions = [], []
    for name, (sign, traj) in starts.items():
        try:
            x0, _ = _trajectory_to_lgr(lay, traj, case)
        except Exception as exc:
            records.append(dict(guess=name, sign=sign, J=float("nan"), status=f"bad guess: {exc}",
                                iterations=0, converged=False))
            continue
        r, _ = lgr(options.mesh_intervals, params(sign), x0, "search")
        rec = dict(guess=name, sign=int(sign), J=r["f"] * Jfac, status=r["status"],
                   iterations=r["iterations"], converged=r["success"], seconds=r["seconds"])
        records.append(rec)
        if r["success"]:
            solutions.append((rec, r["x"]))

    local = distinct_local_optima(solutions, options.distinct_tol)
    iterations = int(sum(max(r["iterations"], 0) for r in records))
    if not solutions:
        return failed_search(records, iterations, time.perf_counter() - t_start, options)

    best_rec, best_x = min(solutions, key=lambda s: s[0]["J"])
    sign = best_rec["sign"]
    p = params(sign)
    problems = []
    cert = {"guess": best_rec["guess"], "meshes": [{"N": lay.N, "J": best_rec["J"]}]}

    rel_error = None
    J_best = best_rec["J"]
    tr = lay
    if options.refine:
        for _ in range(options.max_refinements):
            tr2, _ = _layout(2 * tr.N, d)
            S, U = tr.evaluate(best_x, tr2.node_times())
            _, U = tr.evaluate(best_x, tr2.control_times())
            r, _ = lgr(tr2.N, p, tr2.pack(S, U), "refine")
            iterations += max(r["iterations"], 0)
            cert["meshes"].append({"N": tr2.N, "J": r["f"] * Jfac, "status": r["status"],
                                   "iterations": r["iterations"]})
            if not r["success"]:
                problems.append(f"refinement to N={tr2.N} did not converge ({r['status']})")
                break
            J_new = r["f"] * Jfac
            rel_error = mesh_error_estimate(J_best, J_new, d)
            tr, best_x, J_best = tr2, r["x"], J_new
            if rel_error < options.mesh_tol:
                break
        if rel_error is None or rel_error >= options.mesh_tol:
            problems.append(f"mesh refinement: estimated relative error {rel_error} >= "
                            f"{options.mesh_tol}")
    else:
        problems.append("mesh refinement switched off")

    resim = certify_resimulation(case, tr, best_x, qT, wT, J_best, options, problems)
    S, _ = tr.unpack(best_x)
    cert["collocation_quat_norm_T"] = float(np.linalg.norm(S[0:4, -1]))

    J2 = None
    if options.second_transcription:
        Inv = np.linalg.inv(case.inertia / ic)
        Js, info = [], []
        for Nh in (options.hs_intervals // 2, options.hs_intervals):
            times = np.linspace(0.0, 1.0, 2 * Nh + 1)
            Sh, Uh = tr.evaluate(best_x, times)
            x0 = np.concatenate([Sh.ravel(order="F"), Uh.ravel(order="F")])
            r = _solve_hs(Nh, p, Inv, x0, ipopt)
            record.append({"kind": "hermite_simpson", "N": Nh, "build_seconds": r["build_seconds"],
                           "seconds": r["seconds"], "iterations": r["iterations"],
                           "stats": r["stats"]})
            info.append({"N": Nh, "status": r["status"], "iterations": r["iterations"],
                         "seconds": r["seconds"]})
            if not r["success"]:
                Js = None
                break
            Js.append(r["f"] * ic**2 / T**3)
            info[-1]["J"] = Js[-1]
        cert["hermite_simpson"] = info
        if Js is None:
            problems.append("Hermite-Simpson transcription did not converge")
        else:
            J2 = (16 * Js[1] - Js[0]) / 15.0
            cert["second_rel_diff"] = abs(J2 - J_best) / abs(J_best)
            if cert["second_rel_diff"] > options.second_tol:
                problems.append(f"Hermite-Simpson J differs by {cert['second_rel_diff']:.2e}")
    else:
        problems.append("second transcription switched off")

    tau = np.linspace(0.0, 1.0, 10 * tr.N * tr.degree + 1)
    Sd, Ud = tr.evaluate(best_x, tau)
    qd = Sd[0:4].T / np.linalg.norm(Sd[0:4].T, axis=1, keepdims=True)
    traj = {"t": tau * T, "q": qd, "w": Sd[4:7].T / T, "M": Ud.T * ic / T**2}

    status = "certified" if not problems else "unconverged"
    message = "all certification checks passed" if not problems else "; ".join(problems)
    return OptimumResult(status, message, float(J_best), rel_error, int(sign), iterations,
                         time.perf_counter() - t_start, local, resim, J2, options.as_dict(),
                         traj, records, cert)
