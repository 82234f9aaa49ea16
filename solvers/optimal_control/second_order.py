"""The second-order check of an optimum of the scaled LGR NLP, and the problem's symmetries.

A point of the NLP (:mod:`solvers.optimal_control.transcriptions.lgr`, scaled variables of
:mod:`solvers.optimal_control.problem`) is a strict local minimum when the reduced Hessian of
the Lagrangian, on the null space of the equality constraints and of the active control
bounds, is positive definite; a negative eigenvalue is a saddle, whose directions of negative
curvature the search restarts along (:mod:`solvers.optimal_control.search`). A slew with a
rotational symmetry (:func:`symmetry_axes`) has families of equal optima, judged by the
curvature across the family. Body axes throughout; quaternions ``[x, y, z, w]`` scalar last,
inertial to body.
"""

from __future__ import annotations

import numpy as np

from ..core.attitude import (quat_conjugate, quat_from_rotvec, quat_multiply, rotation_matrix,
                             rotvec_from_quat)
from .problem import STATE_SIZE
from .transcriptions.lgr import get_lgr_derivatives, lgr_layout

__all__ = ["second_order_check", "symmetry_axes", "symmetry_generator", "active_bound_rows",
           "ACTIVE_RTOL"]


def symmetry_axes(case, qT, wT, tol=1e-9):
    """Body axes about which the slew problem is invariant (unit vectors, body frame).

    A rotation ``r`` of the body axes about a body axis ``a`` maps solutions to solutions with
    the same boundary conditions when the inertia is axisymmetric about ``a`` (``I a = lam a``
    and the other two moments equal), the momentum bias and the rates ``w0``, ``wT`` are along
    ``a``, and ``q0^-1 qT`` is a rotation about ``a``. Its optima then come in one-parameter
    families of equal cost (zero curvature along the family).

    Parameters
    ----------
    case : Case
        The slew.
    qT, wT : array_like
        Target quaternion ``[x, y, z, w]`` (inertial to body) and body rate (rad/s).
    tol : float, optional
        Relative tolerance of the equalities.

    Returns
    -------
    list of ndarray
        The symmetry axes (at most one per distinct principal moment; none for a spherical body
        at rest with a zero-angle slew, whose optimum is the trivial one).
    """
    moments, vectors = np.linalg.eigh(case.inertia)
    scale = float(np.max(moments))
    rel = rotvec_from_quat(quat_multiply(quat_conjugate(case.q0), qT))
    axes = []
    for k in range(3):
        others = [moments[j] for j in range(3) if j != k]
        if abs(others[0] - others[1]) > tol * scale:
            continue
        a = vectors[:, k]
        if all(np.linalg.norm(np.cross(a, v)) <= tol * max(1.0, np.linalg.norm(v))
               for v in (rel, case.w0, wT, case.momentum_bias)):
            axes.append(a)
    return axes[:1] if len(axes) == 3 else axes  # spherical: the slew axis only


def symmetry_generator(tr, x, axis, q0):
    """Tangent (scaled decision vector) of the family ``q -> L q r``, ``W -> R(r)^T W``,
    ``U -> R(r)^T U`` with ``r`` a rotation about the body axis ``axis`` and
    ``L = q0 r^-1 q0^-1`` (which keeps ``q(0) = q0``), by a central difference in the rotation
    angle.

    Parameters
    ----------
    tr : LGRTranscription
        The mesh of ``x``.
    x : ndarray
        Decision vector (scaled variables).
    axis : array_like, shape (3,)
        Unit symmetry axis (body frame, :func:`symmetry_axes`).
    q0 : array_like, shape (4,)
        Initial attitude ``[x, y, z, w]`` (inertial to body).

    Returns
    -------
    ndarray
        The tangent, the size of ``x``.
    """
    S, U = tr.unpack(x)

    def moved(eps):
        r = quat_from_rotvec(eps * np.asarray(axis, float))
        L = quat_multiply(quat_multiply(q0, quat_conjugate(r)), quat_conjugate(q0))
        q = quat_multiply(quat_multiply(L, S[0:4].T), r).T
        R = rotation_matrix(r).T
        return tr.pack(np.vstack([q, R @ S[4:7]]), R @ U)

    eps = 1e-6
    return (moved(eps) - moved(-eps)) / (2 * eps)


def second_order_check(N, degree, x, p, generators=(), bound=None):
    """First- and second-order optimality figures of a point of the scaled LGR NLP.

    The multipliers are the least-squares solution of ``grad f + A^T lam = 0`` (independent of
    the solver that produced ``x``), ``A`` the Jacobian of the equality constraints and of the
    *active* inequalities (the sign selecting inequality ``scalar part >= 0`` is never active
    at a solution that reaches the target; a control-bound row is active when its slack is
    below ``1e-6`` of the bound, :data:`ACTIVE_RTOL`). An active bound is part of the
    constraint Jacobian: the directions that would leave the bound are not feasible, so a
    bound-constrained optimum is judged on the null space of the equalities *and* the active
    bounds, not on the unconstrained reduced Hessian. The reduced Hessian ``Z^T H Z`` (``Z`` an orthonormal basis of the null space of
    ``A``, ``H`` the Hessian of ``f + lam.g``) is positive definite at a strict local minimum;
    a negative eigenvalue means a saddle: a feasible direction along which J decreases to
    second order.

    Parameters
    ----------
    N, degree : int
        Mesh of the LGR NLP (:func:`solvers.optimal_control.transcriptions.lgr.get_lgr_derivatives`).
    x : ndarray
        Decision vector (scaled variables).
    p : ndarray
        NLP parameters (:func:`solvers.optimal_control.problem.scaled_parameters`).
    generators : sequence of ndarray, optional
        Tangents of continuous symmetries of the problem (:func:`symmetry_axes`), decision
        vectors of the same size as ``x``.
    bound : ControlBound or None, optional
        The scaled control bound of the NLP (its bound rows, :func:`transcriptions.lgr.bound_points`).

    Returns
    -------
    dict
        With a bound also ``active_bounds`` (rows at the bound) and ``bound_multiplier_min``
        (the smallest least-squares multiplier of an active row, signed so that a KKT point
        has it >= 0; with many active rows per interval the multipliers are not unique, so it
        is reported, not tested). ``stationarity`` (max-norm of ``grad f + A^T lam``, scaled units), ``min_eig`` and
        ``max_eig`` of the reduced Hessian, ``negative`` (number of eigenvalues below
        ``-1e-8 max_eig``), ``directions`` ((n, k) feasible directions of negative curvature,
        most negative first, for restarts; not JSON), and with ``generators``: ``symmetric``
        (number of them that are feasible flat directions) and ``min_eig_transverse`` (the
        smallest eigenvalue on the complement of their span, the curvature that decides
        certification of a family of optima).
    """
    from threadpoolctl import threadpool_limits

    # dense products of a few hundred columns: one BLAS thread (on a loaded machine a
    # multithreaded BLAS is many times slower here, and the sweeps run one process per core)
    with threadpool_limits(limits=1, user_api="blas"):
        return _second_order_check(N, degree, x, p, generators, bound)


#: A control-bound row counts as active in :func:`second_order_check` when its slack is below
#: this share of the bound (IPOPT leaves active bounds within about 1e-8 of them).
ACTIVE_RTOL = 1e-6


def active_bound_rows(N, degree, x, bound):
    """Indices (among the bound rows of the LGR NLP) of the active rows, and the side of each.

    Parameters
    ----------
    N, degree : int
        The mesh.
    x : ndarray
        Decision vector (scaled variables).
    bound : ControlBound
        The scaled control bound.

    Returns
    -------
    rows : ndarray of int
        Active rows (slack below :data:`ACTIVE_RTOL` of the bound), in the NLP's row order.
    sides : ndarray of float
        +1 at an upper bound, -1 at a lower one.
    """
    from .transcriptions.lgr import bound_points, lagrange_basis_matrix, radau_data

    tau = radau_data(degree)[0]
    _, U = lgr_layout(N, degree).unpack(x)
    L = lagrange_basis_matrix(tau, bound_points(degree))  # (n_pts, d)
    rows, sides = [], []
    n_pts = L.shape[0]
    for k in range(N):
        Up = U[:, k * degree:(k + 1) * degree] @ L.T  # (3, n_pts)
        if bound.kind == "box":
            b = np.asarray(bound.box, float)[:, None]
            slack = (b - np.abs(Up)) / b
            for j, i in zip(*np.nonzero(slack.T <= ACTIVE_RTOL)):  # row order: vec(Up)
                rows.append(k * 3 * n_pts + 3 * j + i)
                sides.append(1 if Up[i, j] > 0 else -1)
        else:
            slack = 1.0 - np.sum(Up * Up, axis=0) / bound.norm**2
            for j in np.nonzero(slack <= ACTIVE_RTOL)[0]:
                rows.append(k * n_pts + j)
                sides.append(1)
    return np.array(rows, dtype=int), np.array(sides, dtype=float)


def _second_order_check(N, degree, x, p, generators, bound=None):
    # The reduced Hessian is formed in the control coordinates: the feasible directions are
    # Z = basis Zu, basis = [dS/dU; I] (the linearised dynamics) and Zu an orthonormal basis of
    # the null space of the reduced terminal (and active bound) rows. Its eigenvalues in an
    # orthonormal basis of range(Z) are those of the pencil (Z^T H Z, Z^T Z), and with
    # Hu = basis^T H basis, Gu = basis^T basis = I + dS/dU^T dS/dU both are Zu^T (.) Zu: the
    # products with the long (n, .) matrices are done once on the control columns, and Zu is
    # applied as a few Householder reflectors instead of as a dense matrix.
    from scipy.linalg import eigh, lapack
    from scipy.sparse import csc_matrix, vstack
    from scipy.sparse.linalg import splu

    def complement_basis(V):
        # Householder QR of V (n, r), full column rank: Q = [Q_1 Q_2] orthogonal, Q_2 an
        # orthonormal basis of the complement of range(V); kept as LAPACK's r reflectors,
        # which cost O(r n^2) on an (n, n) matrix (a dense Q_2 would cost O(n^3))
        qr, tau, _, info = lapack.dgeqrf(np.asarray(V, dtype=float))
        if info != 0:  # pragma: no cover - LAPACK argument error
            raise RuntimeError(f"dgeqrf failed (info {info})")
        return qr, tau

    def apply_q(reflectors, C, side="L", trans="N"):
        # Q C, Q^T C (side "L") or C Q, C Q^T (side "R")
        qr, tau = reflectors
        C = np.asfortranarray(C, dtype=float)
        lwork = max(1, 64 * (C.shape[1] if side == "L" else C.shape[0]))
        out, _, info = lapack.dormqr(side, trans, qr, tau, C, lwork)
        if info != 0:  # pragma: no cover - LAPACK argument error
            raise RuntimeError(f"dormqr failed (info {info})")
        return out

    def on_complement(reflectors, M, r):
        # Q_2^T M Q_2
        return apply_q(reflectors, apply_q(reflectors, M, "L", "T"), "R", "N")[r:, r:]

    fun = get_lgr_derivatives(N, degree, None if bound is None else bound.kind)
    m = fun.size1_out(1)
    grad, A_all, _ = fun(x, p, np.zeros(m))
    grad = np.array(grad).ravel()
    A_all = csc_matrix(A_all.sparse())
    layout = lgr_layout(N, degree)
    n_states = STATE_SIZE * layout.n_state_nodes
    n_base = layout.n_base_constraints
    A = A_all[:n_base - 1]  # drop the inactive sign-selecting inequality
    active, sides = (np.zeros(0, int), np.zeros(0)) if bound is None else \
        active_bound_rows(N, degree, x, bound)
    if active.size:
        A = vstack([A, A_all.tocsr()[n_base + active]]).tocsc()
    # Rows: initial state and collocation defects (square in the states: the initial value
    # problem, invertible), then the 6 terminal conditions. Feasible directions: any control
    # change dU, the states following from the linearised dynamics, projected on the terminal
    # conditions.
    A = A.tocsr()
    dyn, term = A[:n_states], A[n_states:]
    dyn_S, dyn_U = dyn[:, :n_states].tocsc(), dyn[:, n_states:].toarray()
    lu = splu(dyn_S)
    sens = -lu.solve(dyn_U)  # dS/dU, (n_states, n_controls)
    n_controls = sens.shape[1]
    term_red = term[:, :n_states] @ sens + term[:, n_states:]  # term @ basis
    _, sv, vt = np.linalg.svd(term_red, full_matrices=False)
    rank = int(np.sum(sv > 1e-12 * max(sv[0], 1e-300))) if sv.size else 0
    reflectors = complement_basis(vt[:rank].T) if rank else None
    if active.size:
        # many active rows per interval make A A^T singular: dense least squares
        lam = np.linalg.lstsq(A.T.toarray(), -grad, rcond=None)[0]
    else:
        # least-squares multipliers from the normal equations (A A^T is sparse and nonsingular)
        lam = splu(csc_matrix(A @ A.T)).solve(-(A @ grad))
    residual = grad + A.T @ lam
    lam_all = np.zeros(m)
    lam_all[:n_base - 1] = lam[:n_base - 1]
    lam_all[n_base + active] = lam[n_base - 1:]
    H = fun(x, p, lam_all)[2]
    H = csc_matrix(H.sparse())
    H_basis = H @ np.vstack([sens, np.eye(n_controls)])  # H @ basis (H is very sparse)
    Hu = sens.T @ H_basis[:n_states] + H_basis[n_states:]
    Gu = sens.T @ sens
    Gu[np.diag_indices(n_controls)] += 1.0
    if rank:
        Hr = on_complement(reflectors, Hu, rank)
        Gr = on_complement(reflectors, Gu, rank)
    else:
        Hr, Gr = Hu, Gu
    # eigenvalues only: the eigenvectors are needed for the directions of a saddle
    eig = eigh(Hr, Gr, eigvals_only=True, driver="gv")
    scale = max(abs(eig[-1]), 1e-300)
    negative = int(np.sum(eig < -1e-8 * scale))

    def to_x(coords):
        # null-space coordinates (columns) to decision-vector directions Z @ coords
        du = coords
        if rank:
            du = apply_q(reflectors, np.vstack([np.zeros((rank, coords.shape[1])), coords]))
        return np.vstack([sens @ du, du])

    if negative:
        _, vec = eigh(Hr, Gr, subset_by_index=[0, negative - 1])
        directions = to_x(vec)
    else:
        directions = np.zeros((x.size, 0))
    extra = {}
    flat = []
    for gen in generators:
        gen = np.asarray(gen, float)
        norm = np.linalg.norm(gen)
        # a generator that (nearly) vanishes leaves the point fixed: no family through it
        if (norm <= 1e-6 * max(1.0, np.linalg.norm(x))
                or np.linalg.norm(A @ gen) > 1e-6 * norm * max(1.0, abs(A).max())):
            continue
        if abs(gen @ (H @ gen)) <= 1e-8 * scale * norm**2:
            flat.append(gen / norm)
    if generators:
        # eigenvalues of the reduced Hessian on the complement of the symmetry directions:
        # project the generators out of the null-space basis (Gram-weighted); without a flat
        # generator that is the whole null space, whose eigenvalues are known
        eig_c = eig
        if flat:
            G = np.array(flat).T
            # generators in the basis Z: least squares Z c = G by its normal equations,
            # Z^T Z c = Z^T G (Z^T Z = Gr >= I is well conditioned)
            ZtG = sens.T @ G[:n_states] + G[n_states:]
            if rank:
                ZtG = apply_q(reflectors, ZtG, "L", "T")[rank:]
            coef = np.linalg.solve(Gr, ZtG)
            within = complement_basis(coef)
            eig_c = eigh(on_complement(within, Hr, len(flat)),
                         on_complement(within, Gr, len(flat)), eigvals_only=True)
        extra = {"symmetric": len(flat), "min_eig_transverse": float(eig_c[0])}
    if bound is not None:
        extra["active_bounds"] = int(active.size)
        extra["bound_multiplier_min"] = (float(np.min(lam[n_base - 1:] * sides))
                                         if active.size else None)
    return {"stationarity": float(np.max(np.abs(residual))), "min_eig": float(eig[0]),
            "max_eig": float(eig[-1]), "negative": negative, **extra,
            "directions": directions}
