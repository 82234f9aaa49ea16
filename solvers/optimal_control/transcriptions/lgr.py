"""Legendre-Gauss-Radau direct collocation of the minimum-torque slew (CasADi, built once).

The problem (rigid-body model with momentum bias, boundary conditions, objective, control
bounds), its scaled variables and its named parameters are those of
:mod:`solvers.optimal_control.problem`, the one definition every transcription uses; the
decision-vector layout, the constraint assembly and the IPOPT options are those of
:mod:`.base`. In short:
quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates in body axes; time
``tau = t / T`` in [0, 1], ``W = T omega``, ``U = M T^2 / I_c`` with ``I_c = trace(I) / 3``;
``J = I_c^2 / T^3 * integral_0^1 U.U dtau``. The duration T enters the NLP only through the
scaled parameters, all NLP *parameters* (``nlpsol`` ``p``), so the NLP of a given mesh is built
once and reused for every start and every case.

Transcription
-------------
Uniform mesh of ``N`` intervals, on each interval the state is a polynomial of degree ``d``
through the interval start and the ``d`` Radau IIA points (``casadi.collocation_points(d,
'radau')``, last point = interval end, shared with the next interval). The torque is the degree
``d - 1`` polynomial through the ``d`` collocation points (it is discontinuous at mesh points and
extrapolated to an interval's start). The Euler equation is collocated in implicit form
(``In * dW/dtau + ... - U = 0``), so no inverse inertia is needed. The cost uses the Radau
quadrature on the collocation points, which is exact for the degree ``2d - 2`` integrand ``U.U``.

Quaternion norm: the quaternion is a 4-component state and its norm is *not* constrained. The
exact kinematics conserve ``|q|``; Radau IIA collocation conserves it to the discretisation
error only (it damps it by ``O(h^(2d-1))`` per interval), which vanishes under mesh refinement
and is reported. Constraining ``|q| = 1`` at mesh points as well would over-determine the
collocation equations (the state is already fixed by ``q0`` and the controls). For the same
reason the terminal attitude constraint is the *vector part* of ``qT_s^-1 (x) q(T)`` = 0
(3 equations, which fix the attitude but leave the norm free) plus the inequality
"scalar part >= 0" that selects the sign ``qT_s = +qT`` or ``-qT`` (the two signs are distinct
local problems: reaching ``-qT`` from ``q0`` means one more half-turn in quaternion space).
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from ..problem import (CONTROL_SIZE, N_PARAMETERS, STATE_SIZE, SlewParameters,
                       control_bound_rows, dynamics_residual, running_cost)
from .base import Transcription, assemble_constraints, nlp_ipopt_options

__all__ = ["LGRTranscription", "get_lgr", "get_lgr_derivatives", "lagrange_basis_matrix",
           "radau_data", "DENSE_SAMPLES_PER_NODE", "bound_points", "lgr_layout"]

#: Samples per collocation point of the dense trajectory of an optimum (``10 N d + 1`` uniform
#: times on [0, 1]); a control bound is enforced at exactly these times (:func:`bound_points`).
DENSE_SAMPLES_PER_NODE = 10


def bound_points(d: int) -> np.ndarray:
    """Where a control bound is enforced in each mesh interval (local coordinate s in [0, 1]).

    The uniform points ``s = j / (10 d)``, ``j = 0 .. 10 d``: the interval's share of the dense
    trajectory's times (:data:`DENSE_SAMPLES_PER_NODE`) plus its end. The torque of an interval
    is a polynomial through its collocation points, so a bound held at the collocation points
    alone can be exceeded between them (and at the interval start, where the polynomial is
    extrapolated); held at these points, the reported dense trajectory respects it, and between
    them the polynomial of degree ``d - 1`` can move only by ``O((1 / (10 d))^2)`` of its
    curvature.

    Parameters
    ----------
    d : int
        Collocation points per interval.

    Returns
    -------
    ndarray, shape (10 d + 1,)
    """
    n = DENSE_SAMPLES_PER_NODE * int(d)
    return np.arange(n + 1) / n


def lagrange_basis_matrix(nodes, x):
    """Matrix ``L[i, j] = l_j(x_i)`` of the Lagrange basis on ``nodes`` evaluated at ``x``.

    ``l_j`` is the polynomial of degree ``m - 1`` that is 1 at ``nodes[j]`` and 0 at the other
    nodes, so ``values @ L.T`` interpolates ``values`` (one column per node) at ``x``.

    Parameters
    ----------
    nodes : array_like, shape (m,)
        Distinct interpolation nodes.
    x : float or array_like, shape (n,)
        Evaluation points (any unit, the same as ``nodes``).

    Returns
    -------
    ndarray, shape (n, m)
        ``L[i, j] = l_j(x_i)``; ``n = 1`` for a scalar ``x``.
    """
    nodes = np.asarray(nodes, dtype=float)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    L = np.ones((x.size, nodes.size))
    for j, xj in enumerate(nodes):
        for m, xm in enumerate(nodes):
            if m != j:
                L[:, j] *= (x - xm) / (xj - xm)
    return L


@dataclasses.dataclass
class LGRTranscription(Transcription):
    """One built LGR NLP (mesh ``N`` intervals, degree ``d``) and the helpers to use it.

    Decision vector layout: states ``S`` (7, N d + 1) column-major (state node ``k d + j`` is
    interval ``k``, point ``j`` in 0..d), then controls ``U`` (3, N d) (interval ``k``,
    collocation point ``r`` in 1..d at column ``k d + r - 1``). The rows of ``S`` are the
    quaternion ``[x, y, z, w]`` (inertial to body, norm not constrained) and the scaled body
    rate ``W = T omega`` (rad, body axes); ``U = M T^2 / I_c`` is the scaled torque (body axes).
    All of it is in the non-dimensional variables of the module docstring.

    Built and cached by :func:`get_lgr`; not meant to be constructed directly.

    Attributes
    ----------
    N : int
        Mesh intervals (uniform, each of length ``1 / N`` in scaled time).
    degree : int
        Radau IIA collocation points per interval, ``d``.
    solver : casadi.Function
        The IPOPT ``nlpsol``: inputs ``x0`` (decision vector), ``p`` (the parameters of
        :func:`solvers.optimal_control.problem.scaled_parameters`), ``lbg``, ``ubg``; output ``f`` is the scaled cost
        ``integral_0^1 U.U dtau``.
    tau_colloc : ndarray, shape (d,)
        Radau IIA points in (0, 1] of the unit interval (the last is 1).
    quad_weights : ndarray, shape (d,)
        Radau quadrature weights on ``tau_colloc`` for the unit interval (they sum to 1).
    lbg, ubg : ndarray, shape (7 N d + 14 + n_bound,)
        Bounds of the constraints: initial state (7), collocation defects (7 per collocation
        point), vector part of ``qT_s^-1 (x) q(1)`` (3), terminal rate (3), all equalities
        (zero bounds), then the sign-selecting scalar part of ``qT_s^-1 (x) q(1)`` in
        ``[0, inf)``; for a bounded NLP, then the control-bound rows (interval by interval, at
        the points of :func:`bound_points`: the three torque components for a box, ``U.U``
        for a norm bound), whose bounds :meth:`constraint_bounds` fills in per case.
    ipopt_options : dict
        The IPOPT options the solver was built with.
    bound_kind : str or None
        ``None`` (no control bound), ``"box"`` or ``"norm"``.
    """

    N: int
    degree: int
    solver: ca.Function
    tau_colloc: np.ndarray  # (d,) Radau IIA points in (0, 1]
    quad_weights: np.ndarray  # (d,) on [0, 1]
    lbg: np.ndarray
    ubg: np.ndarray
    ipopt_options: dict
    bound_kind: str | None = None

    @property
    def n_state_nodes(self) -> int:
        """Number of state nodes ``N d + 1`` (columns of ``S``)."""
        return self.N * self.degree + 1

    @property
    def n_controls(self) -> int:
        """Number of control nodes ``N d``, one per collocation point (columns of ``U``)."""
        return self.N * self.degree

    def node_times(self) -> np.ndarray:
        """Scaled times (in [0, 1]) of the state nodes.

        Returns
        -------
        ndarray, shape (N d + 1,)
            ``tau = t / T``, ascending: interval ``k`` contributes its start ``k / N`` and its
            first ``d - 1`` collocation points, and the last node is 1.
        """
        h = 1.0 / self.N
        pts = np.concatenate([[0.0], self.tau_colloc])
        t = [k * h + h * pts[:-1] for k in range(self.N)]
        return np.concatenate(t + [np.array([1.0])])

    def control_times(self) -> np.ndarray:
        """Scaled times (in (0, 1]) of the controls, i.e. of the collocation points.

        Returns
        -------
        ndarray, shape (N d,)
            ``tau = (k + tau_colloc[r]) / N`` for interval ``k`` and point ``r``, ascending
            (the columns of ``U``).
        """
        h = 1.0 / self.N
        return np.concatenate([k * h + h * self.tau_colloc for k in range(self.N)])

    def evaluate(self, x, tau):
        """Collocation polynomials of the solution ``x`` at scaled times ``tau``.

        At a mesh point the state is continuous and the control is taken from the interval to
        the right (the last point from the last interval).

        Parameters
        ----------
        x : array_like, shape (7 (N d + 1) + 3 N d,)
            Decision vector (scaled variables).
        tau : float or array_like, shape (n,)
            Scaled times ``t / T``; clipped to [0, 1].

        Returns
        -------
        S : ndarray, shape (7, n)
            State polynomials (degree ``d``): quaternion ``[x, y, z, w]`` (not normalised) and
            ``W = T omega`` (rad, body axes).
        U : ndarray, shape (3, n)
            Torque polynomials (degree ``d - 1``), scaled ``U = M T^2 / I_c`` (body axes).
        """
        S, U = self.unpack(x)
        tau = np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, 1.0)
        d, N, h = self.degree, self.N, 1.0 / self.N
        k = np.minimum((tau / h).astype(int), N - 1)
        s = tau / h - k
        pts = np.concatenate([[0.0], self.tau_colloc])
        # every sample at once: the basis at its local time, times the values of its interval
        # (state node k d + j, control k d + j), instead of one small product per interval
        Ls = lagrange_basis_matrix(pts, s)  # (n, d + 1)
        Lu = lagrange_basis_matrix(self.tau_colloc, s)  # (n, d)
        Sout = np.einsum("inj,nj->in", S[:, (k * d)[:, None] + np.arange(d + 1)], Ls)
        Uout = np.einsum("inj,nj->in", U[:, (k * d)[:, None] + np.arange(d)], Lu)
        return Sout, Uout

    def control_polynomial(self, x, interval):
        """``(nodes, values)`` of the torque polynomial on one interval (scaled units).

        Parameters
        ----------
        x : array_like, shape (7 (N d + 1) + 3 N d,)
            Decision vector (scaled variables).
        interval : int
            Mesh interval ``k`` in 0..N-1.

        Returns
        -------
        nodes : ndarray, shape (d,)
            The Radau points ``tau_colloc`` in the interval's local coordinate
            ``s = N tau - k`` in (0, 1] (a copy).
        values : ndarray, shape (3, d)
            Scaled torque ``U = M T^2 / I_c`` (body axes) at those nodes; the interpolating
            polynomial of degree ``d - 1`` through them is the interval's torque.
        """
        _, U = self.unpack(x)
        d = self.degree
        return self.tau_colloc.copy(), U[:, interval * d: interval * d + d]

    def scaled_cost(self, x) -> float:
        """The NLP objective of ``x``: ``integral_0^1 U.U dtau`` by the Radau quadrature.

        Parameters
        ----------
        x : array_like, shape (7 (N d + 1) + 3 N d,)
            Decision vector (scaled variables).

        Returns
        -------
        float
            Non-dimensional cost; ``J = I_c^2 / T^3`` times it (N^2 m^2 s).
        """
        _, U = self.unpack(x)
        w = np.tile(self.quad_weights, self.N) / self.N
        return float(np.sum(w * np.sum(U * U, axis=0)))


def radau_data(d: int):
    """Radau IIA collocation data of degree ``d`` on the unit interval [0, 1].

    Parameters
    ----------
    d : int
        Number of collocation points (>= 1).

    Returns
    -------
    tau : ndarray, shape (d,)
        Radau IIA points in (0, 1] (``casadi.collocation_points(d, "radau")``; the last is 1).
    C : ndarray, shape (d + 1, d)
        State-derivative matrix ``C[j, r] = l_j'(tau_r)`` for the Lagrange basis ``l_j`` on
        the ``d + 1`` points ``[0, tau...]``.
    B : ndarray, shape (d,)
        Quadrature weights on ``tau`` (integrals over [0, 1] of the Lagrange basis on
        ``tau``), exact for polynomials of degree ``2 d - 2``.
    """
    tau = np.array(ca.collocation_points(d, "radau"), dtype=float)
    pts = np.concatenate([[0.0], tau])
    C = np.zeros((d + 1, d))
    for j in range(d + 1):
        coeffs = np.poly1d([1.0])
        for m in range(d + 1):
            if m != j:
                coeffs *= np.poly1d([1.0, -pts[m]]) / (pts[j] - pts[m])
        C[j, :] = np.polyder(coeffs)(tau)
    B = np.zeros(d)
    for r in range(d):
        coeffs = np.poly1d([1.0])
        for m in range(d):
            if m != r:
                coeffs *= np.poly1d([1.0, -tau[m]]) / (tau[r] - tau[m])
        P = np.polyint(coeffs)
        B[r] = P(1.0) - P(0.0)
    return tau, C, B


def _nlp_expressions(N: int, d: int, mapped: bool, bound_kind: str | None = None):
    """Decision vector ``x``, parameters ``p``, cost ``f``, constraints ``g`` and their bounds of
    the scaled LGR NLP (the one definition used by the solver and by the second-order check)."""
    tau, C, B = radau_data(d)
    n_nodes = N * d + 1
    n_ctrl = N * d
    h = 1.0 / N
    # One interval's collocation defects and cost, written once as an SX function.
    Sk = ca.SX.sym("Sk", STATE_SIZE, d + 1)
    Uk = ca.SX.sym("Uk", CONTROL_SIZE, d)
    prm_k, ps = SlewParameters.symbolic(ca.SX)
    deriv = ca.mtimes(Sk, ca.DM(C)) / h
    defects, Jk = [], 0
    for r in range(d):
        defects.append(dynamics_residual(Sk[:, r + 1], deriv[:, r], Uk[:, r], prm_k))  # Eq 53
        Jk = Jk + h * B[r] * running_cost(Uk[:, r])  # Eq 52
    outputs = [ca.vertcat(*defects), Jk]
    if bound_kind is not None:
        # the torque polynomial at the bound points: U(s_j) = sum_r l_r(s_j) U_r
        U_at = ca.mtimes(Uk, ca.DM(lagrange_basis_matrix(tau, bound_points(d)).T))
        outputs.append(control_bound_rows(U_at, bound_kind))
    interval = ca.Function("lgr_interval", [Sk, Uk, ps], outputs)

    # Fully expanded SX for the meshes the global search solves many times (fast evaluation);
    # the interval function mapped in MX for refinement meshes, solved once warm-started in a
    # few iterations, where the faster build wins.
    sym = ca.MX if mapped else ca.SX
    x = sym.sym("x", STATE_SIZE * n_nodes + CONTROL_SIZE * n_ctrl)
    p = sym.sym("p", N_PARAMETERS)
    S = ca.reshape(x[: 7 * n_nodes], 7, n_nodes)
    U = ca.reshape(x[7 * n_nodes:], 3, n_ctrl)
    blocks = ca.horzcat(*[S[:, k * d: k * d + d + 1] for k in range(N)])
    if mapped:
        outs = interval.map(N, "serial")(blocks, U, ca.repmat(p, 1, N))
        all_defects, costs = outs[0], outs[1]
        bound_rows = outs[2] if bound_kind is not None else None
    else:
        outs = [interval(S[:, k * d: k * d + d + 1], U[:, k * d: k * d + d], p)
                for k in range(N)]
        all_defects = ca.horzcat(*[o[0] for o in outs])
        costs = ca.horzcat(*[o[1] for o in outs])
        bound_rows = ca.horzcat(*[o[2] for o in outs]) if bound_kind is not None else None
    g, lbg, ubg, _ = assemble_constraints(S[:, 0], ca.vec(all_defects), S[:, -1],
                                          SlewParameters.from_vector(p),
                                          None if bound_rows is None else ca.vec(bound_rows))
    return x, p, ca.sum2(costs), g, lbg, ubg, tau, B  # Eq 52 (objective)


def _build(N: int, degree: int, ipopt_options: dict, mapped: bool = False,
           bound_kind: str | None = None) -> LGRTranscription:
    d = int(degree)
    x, p, f, g, lbg, ubg, tau, B = _nlp_expressions(N, d, mapped, bound_kind)
    nlp = {"x": x, "p": p, "f": f, "g": g}
    opts = {"print_time": False, "ipopt": nlp_ipopt_options(ipopt_options, bound_kind)}
    name = f"lgr_N{N}_d{d}{'_mapped' if mapped else ''}{'_' + bound_kind if bound_kind else ''}"
    solver = ca.nlpsol(name, "ipopt", nlp, opts)
    return LGRTranscription(N, d, solver, tau, B, lbg, ubg, dict(ipopt_options), bound_kind)


def lgr_layout(N: int, degree: int) -> LGRTranscription:
    """The decision-vector layout of the LGR NLP of a mesh, without building the NLP.

    Parameters
    ----------
    N, degree : int
        Mesh intervals and Radau points per interval.

    Returns
    -------
    LGRTranscription
        With ``solver`` None and empty constraint bounds: for :meth:`~.base.Transcription.pack`,
        :meth:`~.base.Transcription.unpack`, :meth:`LGRTranscription.evaluate` and the node
        times of a decision vector (e.g. :attr:`~..result.OptimumResult.final_solution`).
    """
    tau, _, B = radau_data(int(degree))
    return LGRTranscription(int(N), int(degree), None, tau, B, np.zeros(0), np.zeros(0), {})


_DERIVATIVES: dict = {}


def get_lgr_derivatives(N: int, degree: int, bound_kind: str | None = None) -> ca.Function:
    """Derivatives of the scaled LGR NLP for the second-order check (built once per mesh).

    Parameters
    ----------
    N, degree : int
        Mesh intervals and Radau points per interval.
    bound_kind : str or None, optional
        The control-bound variant of the NLP (``None``, ``"box"``, ``"norm"``).

    Returns
    -------
    casadi.Function
        ``(x, p, lam) -> (grad_f, jac_g, hess_L)`` with ``L = f + lam.g``: the cost gradient
        (n,), the constraint Jacobian (m, n) and the Hessian of the Lagrangian (n, n), dense,
        in the scaled variables of :mod:`solvers.optimal_control.problem`.
    """
    key = (int(N), int(degree), bound_kind)
    if key not in _DERIVATIVES:
        x, p, f, g, *_ = _nlp_expressions(int(N), int(degree), False, bound_kind)
        lam = ca.SX.sym("lam", g.shape[0])
        hess, grad = ca.hessian(f + ca.dot(lam, g), x)
        _DERIVATIVES[key] = ca.Function("lgr_derivatives", [x, p, lam],
                                        [ca.gradient(f, x), ca.jacobian(g, x), hess])
    return _DERIVATIVES[key]


_CACHE: dict = {}


def get_lgr(N: int, degree: int, ipopt_options: dict, mapped: bool = False,
            bound_kind: str | None = None) -> LGRTranscription:
    """The LGR NLP for ``(N, degree, ipopt_options)``, built on first use and cached in-process.

    ``mapped=True`` builds the same NLP as one interval function mapped over the mesh (faster
    to build, slower to evaluate: for meshes solved once, such as refinement meshes).

    The cache is an explicit, private dict keyed by the mesh, the (hashable) IPOPT options and
    the bound kind; it holds only compiled NLP structure, never case data.

    Parameters
    ----------
    N : int
        Mesh intervals.
    degree : int
        Radau points per interval.
    ipopt_options : dict
        IPOPT options baked into the solver (e.g.
        :meth:`solvers.optimal_control.options.OptimumOptions.ipopt_options`); the values must
        be hashable (they are part of the cache key).
    mapped : bool, optional
        Build with the interval function mapped in MX instead of fully expanded SX.
    bound_kind : str or None, optional
        ``"box"`` or ``"norm"``: add the control-bound rows (:func:`bound_points`), whose
        bounds each case gives through :meth:`LGRTranscription.constraint_bounds`.

    Returns
    -------
    LGRTranscription
        The cached transcription, shared by every caller with the same key (do not modify it).
    """
    key = (int(N), int(degree), tuple(sorted(ipopt_options.items())), bool(mapped), bound_kind)
    if key not in _CACHE:
        _CACHE[key] = _build(int(N), int(degree), ipopt_options, bool(mapped), bound_kind)
    return _CACHE[key]
