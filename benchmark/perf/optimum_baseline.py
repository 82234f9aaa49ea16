"""The straightforward way to the certified optimum: ``casadi.Opti``, rebuilt for every solve.

This is the *performance baseline* of :mod:`solvers.optimal_control.optimum` (``slewbench
bench``, which is why it lives with the benchmark and not among the solvers): the same problem,
the same transcriptions (LGR collocation of :mod:`solvers.optimal_control.transcriptions.lgr`,
the Hermite-Simpson cross-check of
:mod:`solvers.optimal_control.transcriptions.hermite_simpson`), the same starts, global search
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

The problem itself (model, boundary conditions, objective, named parameters) is not written
here: it is :mod:`solvers.optimal_control.problem`, called on MX expressions with the case data
as constants. Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rate
in body axes; the scaled variables of :mod:`solvers.optimal_control.problem`.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from solvers.core.case import Case
from solvers.optimal_control.optimum import (OptimumOptions, OptimumResult, constraint_violation,
                                             search_and_certify)
from solvers.optimal_control.problem import (SlewParameters, dynamics_residual,
                                             initial_conditions, norm_bound_constraint,
                                             running_cost, state_derivative, terminal_conditions)
from solvers.optimal_control.transcriptions.base import nlp_ipopt_options
from solvers.optimal_control.transcriptions.lgr import (LGRTranscription, bound_points,
                                                        lagrange_basis_matrix, radau_data)

__all__ = ["solve_optimum_baseline"]


def _layout(N, d, bound_kind=None):
    """An LGR layout (node times, pack/unpack, evaluate) without a built solver."""
    tau, C, B = radau_data(d)
    return LGRTranscription(N, d, None, tau, B, np.zeros(0), np.zeros(0), {}, bound_kind), C


def _bound_control(opti, u, bound):
    """The control bound on one control value (a column of MX), as the built NLPs hold it."""
    if bound.kind == "box":
        b = np.asarray(bound.box, dtype=float)
        opti.subject_to(opti.bounded(-b, u, b))
    else:
        opti.subject_to(norm_bound_constraint(u) <= bound.norm**2)


def _constants(p):
    """The named parameters of ``p`` as CasADi constants (baked into the expressions)."""
    return SlewParameters.from_vector(ca.DM(np.asarray(p, dtype=float)))


def _run_opti(opti, x, J, x0, ipopt):
    """Solve a built Opti problem; returns the same dict as ``solvers.optimal_control.transcriptions.base.solve_nlp`` plus the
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
        viol = constraint_violation(g, lbg, ubg)
    out.update(x=xv, f=f, status=status,
               success=bool(stats.get("success", False)) and status == "Solve_Succeeded"
               and xv is not None and bool(np.all(np.isfinite(xv))) and viol < 1e-8,
               iterations=int(stats.get("iter_count", -1)), g_viol=viol,
               seconds=time.perf_counter() - t0, stats=dict(stats))
    return out


def _close_and_solve(opti, S, prm, J, x, x0, ipopt, t_build):
    """Initial and terminal conditions, objective and solve, shared by both baseline
    transcriptions (:func:`solvers.optimal_control.problem.initial_conditions`,
    :func:`solvers.optimal_control.problem.terminal_conditions`: q(T) equals the signed target
    up to the sign chosen by its scalar part >= 0, and the terminal rate). Returns the
    :func:`_run_opti` record with ``build_seconds`` (time since ``t_build``, before the solve).
    """
    opti.subject_to(initial_conditions(S[:, 0], prm) == 0)
    terminal, sign = terminal_conditions(S[:, -1], prm)
    opti.subject_to(terminal == 0)
    opti.subject_to(sign >= 0)
    opti.minimize(J)
    build = time.perf_counter() - t_build
    r = _run_opti(opti, x, J, x0, ipopt)
    r["build_seconds"] = build
    return r


def _solve_lgr(N, d, p, x0, ipopt, bound=None):
    """Build (Opti, MX, constants) and solve the LGR NLP of ``solvers.optimal_control.transcriptions.lgr``."""
    t_build = time.perf_counter()
    lay, C = _layout(N, d)
    prm = _constants(p)
    opti = ca.Opti()
    n_nodes, n_ctrl = N * d + 1, N * d
    x = opti.variable(7 * n_nodes + 3 * n_ctrl)
    S = ca.reshape(x[: 7 * n_nodes], 7, n_nodes)
    U = ca.reshape(x[7 * n_nodes:], 3, n_ctrl)
    h = 1.0 / N
    J = 0
    for k in range(N):
        Sk = S[:, k * d: k * d + d + 1]
        for r in range(d):
            col = k * d + r + 1
            deriv = ca.mtimes(Sk, ca.DM(C[:, r])) / h
            u = U[:, k * d + r]
            opti.subject_to(dynamics_residual(S[:, col], deriv, u, prm) == 0)
            J = J + h * lay.quad_weights[r] * running_cost(u)
        if bound is not None:  # at the points of transcriptions.lgr.bound_points
            L = lagrange_basis_matrix(lay.tau_colloc, bound_points(d))
            U_at = ca.mtimes(U[:, k * d: k * d + d], ca.DM(L.T))
            for j in range(L.shape[0]):
                _bound_control(opti, U_at[:, j], bound)
    r = _close_and_solve(opti, S, prm, J, x, x0, ipopt, t_build)
    return r, lay


def _solve_hs(N, p, x0, ipopt, bound=None):
    """Build (Opti, MX, constants) and solve the Hermite-Simpson NLP."""
    t_build = time.perf_counter()
    prm = _constants(p)
    n = 2 * N + 1
    opti = ca.Opti()
    x = opti.variable(10 * n)
    S = ca.reshape(x[: 7 * n], 7, n)
    U = ca.reshape(x[7 * n:], 3, n)
    h = 1.0 / N
    F = [state_derivative(S[:, i], U[:, i], prm) for i in range(n)]
    if bound is not None:
        for i in range(n):
            _bound_control(opti, U[:, i], bound)
    J = 0
    for k in range(N):
        a, m, b = 2 * k, 2 * k + 1, 2 * k + 2
        opti.subject_to(S[:, m] - 0.5 * (S[:, a] + S[:, b]) - h / 8.0 * (F[a] - F[b]) == 0)
        opti.subject_to(S[:, b] - S[:, a] - h / 6.0 * (F[a] + 4 * F[m] + F[b]) == 0)
        J = J + h / 6.0 * (running_cost(U[:, a]) + 4 * running_cost(U[:, m])
                           + running_cost(U[:, b]))
    r = _close_and_solve(opti, S, prm, J, x, x0, ipopt, t_build)
    return r


class _OptiRebuilt:
    """The straightforward backend of :func:`solvers.optimal_control.optimum.search_and_certify`: every solve
    builds a new ``casadi.Opti`` problem (MX, constants) and records its timings."""

    def __init__(self, options, record):
        self.ipopt = options.ipopt_options()
        self.degree = options.degree
        self.record = record

    def layout(self, N, solved_once=False, bound_kind=None):
        return _layout(N, self.degree, bound_kind)[0]

    def _ipopt(self, bound):
        return nlp_ipopt_options(self.ipopt, None if bound is None else bound.kind)

    def _log(self, kind, N, r):
        self.record.append({"kind": kind, "N": N, "build_seconds": r["build_seconds"],
                            "seconds": r["seconds"], "iterations": r["iterations"],
                            "stats": r["stats"]})
        return r

    def solve_lgr(self, tr, p, x0, kind, bound=None):
        r, _ = _solve_lgr(tr.N, self.degree, p, x0, self._ipopt(bound), bound)
        return self._log(kind, tr.N, r)

    def solve_hs(self, N, p, x0, bound=None):
        r = _solve_hs(N, p, x0, self._ipopt(bound), bound)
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
