"""The straightforward way to the certified optimum: ``casadi.Opti``, rebuilt for every solve.

This is the *performance baseline* of :mod:`solvers.optimal_control.optimum` (``slewbench bench``, which is
why it lives with the benchmark and not among the solvers): the same
problem, the same transcriptions (LGR collocation of :mod:`solvers.optimal_control.transcription_lgr`, the
Hermite-Simpson cross-check of :mod:`solvers.optimal_control.transcription_hs`), the same starts, global search
and certification, but written the way a first implementation usually is:

* a new ``casadi.Opti`` problem for every start, every refinement mesh and every
  Hermite-Simpson solve;
* MX expressions, no ``expand`` to SX;
* the case data (inertia, bias, boundary conditions) baked into the expressions as constants
  instead of NLP parameters, so nothing can be reused.

It is kept correct on purpose (tests/test_batch.py checks it against :func:`solve_optimum` on
the analytic sphere) so that the benchmark compares equal work: the search and certification
are :func:`solvers.optimal_control.optimum.search_and_certify` itself, and this module only supplies the way
each NLP is built and solved (the decision vector has the same layout as the built NLPs).

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rate in body axes;
``q_dot = 1/2 q (x) [omega, 0]``; ``I omega_dot + omega x (I omega + h) = M``; scaled variables
as in :mod:`solvers.optimal_control.transcription_lgr`.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from solvers.core.case import Case
from solvers.optimal_control.optimum import OptimumOptions, OptimumResult, search_and_certify
from solvers.optimal_control.transcription_lgr import N_PARAMS, LGRTranscription, _qmul, radau_data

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


def _close_and_solve(opti, S, qTs, WT, J, x, x0, ipopt, t_build):
    """Terminal conditions, objective and solve, shared by both baseline transcriptions.

    q(T) equals the signed target ``qTs`` up to the sign chosen by ``rel[3] >= 0`` (the scalar
    part of qTs^-1 (x) q(T)), and the scaled terminal rate equals ``WT``. Returns the
    :func:`_run_opti` record with ``build_seconds`` (time since ``t_build``, before the solve).
    """
    rel = _qmul(ca.vertcat(-qTs[0:3], qTs[3]), S[0:4, -1])
    opti.subject_to(rel[0:3] == 0)
    opti.subject_to(S[4:7, -1] - WT == 0)
    opti.subject_to(rel[3] >= 0)
    opti.minimize(J)
    build = time.perf_counter() - t_build
    r = _run_opti(opti, x, J, x0, ipopt)
    r["build_seconds"] = build
    return r


def _solve_lgr(N, d, p, x0, ipopt):
    """Build (Opti, MX, constants) and solve the LGR NLP of ``solvers.optimal_control.transcription_lgr``."""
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
    r = _close_and_solve(opti, S, qTs, WT, J, x, x0, ipopt, t_build)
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
    r = _close_and_solve(opti, S, qTs, WT, J, x, x0, ipopt, t_build)
    return r


class _OptiRebuilt:
    """The straightforward backend of :func:`solvers.optimal_control.optimum.search_and_certify`: every solve
    builds a new ``casadi.Opti`` problem (MX, constants) and records its timings."""

    def __init__(self, options, record):
        self.ipopt = options.ipopt_options()
        self.degree = options.degree
        self.record = record

    def layout(self, N, solved_once=False):
        return _layout(N, self.degree)[0]

    def _log(self, kind, N, r):
        self.record.append({"kind": kind, "N": N, "build_seconds": r["build_seconds"],
                            "seconds": r["seconds"], "iterations": r["iterations"],
                            "stats": r["stats"]})
        return r

    def solve_lgr(self, tr, p, x0, kind):
        r, _ = _solve_lgr(tr.N, self.degree, p, x0, self.ipopt)
        return self._log(kind, tr.N, r)

    def solve_hs(self, N, ph, x0):
        # ph = [LGR parameters, inverse scaled inertia (9)], as solvers.optimal_control.transcription_hs takes
        inv = np.asarray(ph[N_PARAMS:N_PARAMS + 9], dtype=float).reshape(3, 3)
        r = _solve_hs(N, ph[:N_PARAMS], inv, x0, self.ipopt)
        return self._log("hermite_simpson", N, r)


def solve_optimum_baseline(case: Case, options: OptimumOptions | None = None, warm_starts=None,
                           terminal=None, record=None) -> OptimumResult:
    """Same contract and result as :func:`solvers.optimal_control.optimum.solve_optimum`, built the slow way.

    Parameters
    ----------
    case, options, warm_starts, terminal
        As for :func:`solvers.optimal_control.optimum.solve_optimum`.
    record : list, optional
        If given, one dict per IPOPT solve is appended: ``{"kind", "N", "build_seconds",
        "seconds", "iterations", "stats"}`` (``stats`` is ``Opti.stats()``).
    """
    options = options or OptimumOptions()
    backend = _OptiRebuilt(options, [] if record is None else record)
    return search_and_certify(case, options, warm_starts, terminal, backend)
