"""Convex programs (cvxpy) around the paper's least-curvature and minimum-torque arguments.

Two tools live here; both consume a frozen :class:`solvers.core.case.Case` and import cvxpy, so this
module is *not* imported by :mod:`solvers` itself (keep the numeric core light).

* :func:`curvature_audit` checks the claim of Eqs 49-51 that the 4-point Lagrange cubic
  (Eqs 8-14) through phi(-dt), phi(0), phi(T), phi(T+dt) is the least-curved trajectory. It
  solves the discretised variational problem ``min int phi_ddot^2`` subject to the four point
  constraints as a QP and compares it with the single cubic.
* :func:`linearised_min_torque` solves the small-angle, gyroscope-free approximation of the
  minimum-torque problem (Eqs 52-55) as a QP, with exact double-integrator (zero-order hold)
  discretisation, and maps the result back to quaternions so it can seed a nonlinear solve.

Conventions (slewbench-wide, see docs/conventions.md): quaternions ``[x, y, z, w]`` scalar last,
inertial to body; body rates in body axes, rad/s; rotation vectors ``phi`` are relative to the
initial attitude, ``q = q0 (x) exp(phi)``, so ``phi`` has components in the body frame at
t = 0 (the frame of measurement k = 0). Internally SI and radians; costs without a 1/2 factor.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import Polynomial

from ..core.attitude import (
    quat_from_rotvec,
    quat_multiply,
    accel_from_rotvec,
    rate_from_rotvec,
    relative_rotvec,
    rotvec_rate_from_rate,
)

__all__ = ["control_points", "curvature_audit", "linearised_min_torque"]

_DEFAULT_SOLVER = "CLARABEL"


def _cvxpy():
    import cvxpy as cp  # deferred: the numeric core must not import cvxpy

    return cp


def _solve(problem, solver):
    cp = _cvxpy()
    problem.solve(solver=solver)
    if problem.status not in (cp.OPTIMAL,):
        raise RuntimeError(f"cvxpy {solver} returned status {problem.status!r}")
    return problem


# ---------------------------------------------------------------------------------------------
# 1. Least-curvature audit (Eqs 49-51)
# ---------------------------------------------------------------------------------------------
def control_points(case):
    """The four interpolation nodes of the k = 0 Lagrange cubic (Eq 8) and their values.

    Parameters
    ----------
    case : solvers.core.case.Case

    Returns
    -------
    times : ndarray, shape (4,)
        ``[-dt, 0, T, T + dt]`` in seconds.
    values : ndarray, shape (4, 3)
        Rotation vectors (rad) relative to ``q0``, components in the body frame at t = 0:
        ``phi_- = relative_rotvec(q0, q(-dt))`` (principal; q(-dt) from the torque-free backward
        coast, :attr:`Case.q_before`), ``phi_0 = 0``, ``phi_T = relative_rotvec(q0, qT)``
        (principal, ``|phi_T| <= pi``) and ``phi_+ = relative_rotvec(q0, qT_next)`` on the branch
        nearest ``phi_T``.
    """
    dt, T = case.sample_period, case.duration
    phi_minus = relative_rotvec(case.q0, case.q_before)
    phi_T = relative_rotvec(case.q0, case.qT)
    phi_plus = relative_rotvec(case.q0, case.qT_next, reference=phi_T)
    times = np.array([-dt, 0.0, T, T + dt])
    values = np.vstack([phi_minus, np.zeros(3), phi_T, phi_plus])
    return times, values


def _cubic_curvature(times, values, a, b):
    """Exact int_a^b p''(t)^2 dt of the cubic through (times, values[:, i]) for each i."""
    out = np.empty(values.shape[1])
    shift = times[1]  # t = 0; keeps the monomial coefficients well scaled enough for T ~ 1e2
    for i in range(values.shape[1]):
        # deg-3 fit through 4 points is the interpolant; convert() -> plain monomial basis
        p = Polynomial.fit(times - shift, values[:, i], 3).convert()
        c2 = p.deriv(2) ** 2
        F = c2.integ()
        out[i] = F(b - shift) - F(a - shift)
    return out


def curvature_audit(case, n_grid=20, solver=_DEFAULT_SOLVER):
    """Audit Eq 51: is the 4-point Lagrange cubic the least-curved rotation-vector path?

    The continuous problem, per component ``i`` of the rotation vector (relative to ``q0``,
    components in the body frame at t = 0, see :func:`control_points`), is

        minimise  J(phi_i) = int_{-dt}^{T+dt} phi_i''(t)^2 dt
        subject to phi_i(t_j) = phi_{i,j}  at  t_j in {-dt, 0, T, T + dt}.

    It is discretised on a uniform grid of step ``h = dt / n_grid`` (so the four nodes are grid
    points) as ``h * sum_k ((x_{k+1} - 2 x_k + x_{k-1}) / h^2)^2`` over the interior nodes and
    solved as one QP for all three components with cvxpy. With point constraints only, the
    Euler-Lagrange condition phi'''' = 0 holds *between* nodes, and the natural boundary terms
    force phi'' = 0 at both ends and phi''' continuous at the inner nodes: the minimiser is the
    natural cubic spline, not the single cubic, so ``J_min <= J_cubic`` with equality only when
    the cubic happens to have zero curvature at -dt and T + dt.

    Interval choice. The main audit uses [-dt, T + dt], the span of the four points. The paper
    writes Eq 49 over [0, T]; with the four point constraints only, that problem is degenerate:
    a straight line from phi(0) to phi(T) plus arbitrary excursions outside [0, T] reaching
    phi(-dt) and phi(T + dt) gives J = 0, so the infimum is 0 and Eq 51 cannot hold in that
    form. The [0, T] numbers are reported for the cubic and the natural spline, together with the
    QP infimum on [0, T] (which comes out 0 to solver precision) to show the degeneracy.

    Parameters
    ----------
    case : solvers.core.case.Case
    n_grid : int
        Grid intervals per sample period dt (grid step h = dt / n_grid). The discrete minimum
        converges to the natural spline's J as h -> 0.
    solver : str
        cvxpy solver name (default Clarabel).

    Returns
    -------
    dict
        ``times`` (4,), ``points`` (4, 3) rad: the control points.
        ``J_min`` (3,): discrete QP minimum per component, rad^2/s^3.
        ``J_cubic`` (3,): exact int phi''^2 of the single 4-point cubic over [-dt, T + dt].
        ``J_spline`` (3,): exact int phi''^2 of the natural cubic spline through the points
        (computed here from its closed-form moments, for reporting; the tests use scipy).
        ``ratio`` (3,): ``J_min / J_cubic`` (nan for a component whose cubic is a line).
        ``J_min_total``, ``J_cubic_total``, ``J_spline_total``, ``ratio_total``: sums over the
        three components and their ratio (nan when every cubic is a line, e.g. a zero-angle
        slew at rest, where both curvatures are 0 and the cubic is trivially least-curved).
        ``J_cubic_0T``, ``J_spline_0T`` (3,): the same integrals over [0, T] only;
        ``J_min_0T`` (3,): the QP infimum on [0, T] (degenerate, ~0; see above).
        ``grid`` (n,): the grid, ``phi_grid`` (n, 3): the QP minimiser, ``h``: the step,
        ``status``: solver status.
    """
    times, values = control_points(case)
    dt, T = case.sample_period, case.duration
    n_grid = int(n_grid)
    if n_grid < 1:
        raise ValueError("n_grid must be a positive integer")
    n_inner = case.n_samples * n_grid  # intervals in [0, T]
    h = dt / n_grid
    n_int = n_inner + 2 * n_grid
    grid = -dt + h * np.arange(n_int + 1)
    node_index = np.array([0, n_grid, n_grid + n_inner, n_int])
    centre = grid[1:-1]
    weights_all = np.ones(n_int - 1)
    weights_0T = ((centre >= -1e-12 * T) & (centre <= T * (1 + 1e-12))).astype(float)
    phi_grid, status = _min_curvature_qp(grid, node_index, values, weights_all, solver)
    d2v = phi_grid[2:] - 2 * phi_grid[1:-1] + phi_grid[:-2]
    J_min = np.sum(d2v**2, axis=0) / h**3
    phi_0T, _ = _min_curvature_qp(grid, node_index, values, weights_0T, solver)
    d20 = phi_0T[2:] - 2 * phi_0T[1:-1] + phi_0T[:-2]
    J_min_0T = np.sum(weights_0T[:, None] * d20**2, axis=0) / h**3

    J_cubic = _cubic_curvature(times, values, -dt, T + dt)
    J_cubic_0T = _cubic_curvature(times, values, 0.0, T)
    J_spline, J_spline_0T = _natural_spline_curvature(times, values)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(J_cubic > 0, J_min / J_cubic, np.nan)
    return dict(
        times=times,
        points=values,
        J_min=J_min,
        J_cubic=J_cubic,
        J_spline=J_spline,
        ratio=ratio,
        J_min_total=float(J_min.sum()),
        J_cubic_total=float(J_cubic.sum()),
        J_spline_total=float(J_spline.sum()),
        ratio_total=float(J_min.sum() / J_cubic.sum()) if J_cubic.sum() > 0 else float("nan"),
        J_min_0T=J_min_0T,
        J_cubic_0T=J_cubic_0T,
        J_spline_0T=J_spline_0T,
        grid=grid,
        phi_grid=phi_grid,
        h=h,
        status=status,
    )


def _min_curvature_qp(grid, node_index, values, weights, solver):
    """Solve min h sum_k w_k phi''_k^2 (phi''_k the central second difference / h^2 at interior
    node k) subject to phi(grid[node_index]) = values, all components at once.

    The grid values are not the decision variables: the biharmonic operator D2^T D2 on a few
    thousand nodes has a condition number ~n^4 (1e14), which interior-point solvers cannot
    resolve. The QP is instead written in the curvature itself, ``u_k = phi''_k`` (scaled to
    O(1)), plus the initial value and slope: with ``s = (x_1 - x_0)/h``,

        x_K = x_0 + (t_K - t_0) s + h sum_{0<j<K} (t_K - t_j) u_j,

    the exact discrete double sum of the second differences. The four node constraints become
    twelve dense rows and the objective is a plain sum of squares: well conditioned.
    """
    cp = _cvxpy()
    n = grid.size - 1
    h = grid[1] - grid[0]
    span = grid[-1] - grid[0]
    # scale of phi'': that of a cubic through the data (any O(1)-correct value will do)
    # (all-zero data, a zero-angle slew at rest: any positive scale; 1e-300 would underflow)
    peak = float(np.max(np.abs(values)))
    u_ref = (peak if peak > 0 else 1.0) / span**2
    t_int = grid[1:-1]
    rows = []
    for K in node_index:
        rows.append(h * np.clip(grid[K] - t_int, 0.0, None))
    B = np.array(rows) * u_ref  # (4, n - 1)
    lever = grid[node_index] - grid[0]
    # node 0 is the first grid point, so x_0 is known; scale the slope like the data
    x0 = values[0]
    v_ref = u_ref * span
    A = np.hstack([(lever * v_ref)[:, None], B])  # unknowns [s / v_ref, u / u_ref]
    rhs = values - x0
    # drop the trivial row of node 0 and normalise the rows (Clarabel is sensitive to scale)
    A, rhs = A[1:], rhs[1:]
    norms = np.linalg.norm(A, axis=1)
    A, rhs = A / norms[:, None], rhs / norms[:, None]
    z = cp.Variable((n, values.shape[1]))
    w = np.sqrt(weights) * np.sqrt(h / span)
    objective = cp.Minimize(cp.sum_squares(cp.multiply(w[:, None], z[1:])))
    prob = _solve(cp.Problem(objective, [A @ z == rhs]), solver)
    zv = np.asarray(z.value)
    s_value = zv[0] * v_ref
    uv = zv[1:] * u_ref
    # rebuild the grid values from x0, s and the curvature (exact double sum)
    x = np.empty((n + 1, values.shape[1]))
    x[0] = x0
    x[1] = x0 + h * s_value
    for k in range(1, n):
        x[k + 1] = 2 * x[k] - x[k - 1] + h * h * uv[k - 1]
    return x, prob.status


def _natural_spline_curvature(times, values):
    """int phi''^2 of the natural cubic spline, over the whole span and over [t_1, t_2].

    phi'' is piecewise linear through the moments m_j (m_0 = m_3 = 0) that solve the standard
    tridiagonal system; on a piece of length L from a to b, int = L (a^2 + a b + b^2) / 3.
    """
    L = np.diff(times)
    slopes = np.diff(values, axis=0) / L[:, None]
    A = np.array([[2 * (L[0] + L[1]), L[1]], [L[1], 2 * (L[1] + L[2])]])
    rhs = 6 * np.diff(slopes, axis=0)
    m = np.zeros((4, values.shape[1]))
    m[1:3] = np.linalg.solve(A, rhs)
    a, b = m[:-1], m[1:]
    piece = L[:, None] * (a * a + a * b + b * b) / 3
    return piece.sum(axis=0), piece[1]


# ---------------------------------------------------------------------------------------------
# 2. Linearised minimum-torque QP (Eqs 52-55 with the gyroscopic terms dropped)
# ---------------------------------------------------------------------------------------------
def linearised_min_torque(case, n_nodes=101, terminal_rate="jacobian", solver=_DEFAULT_SOLVER):
    """Minimum-torque slew of the linearised model, as a QP; an initial guess for IPOPT.

    Model (small angles, gyroscopic and momentum-bias terms of Eq 53 dropped, Eq 54):
    ``I phi'' = M``, with ``phi`` the rotation vector relative to ``q0`` (components in the body
    frame at t = 0) and ``M`` the body torque (N m). Boundary conditions:

    * ``phi(0) = 0`` and ``phi'(0) = w0`` (exact: J_r(0) = identity);
    * ``phi(T) = phi_T = relative_rotvec(q0, qT)``, principal branch (``|phi_T| <= pi``);
    * ``phi'(T)``: with ``terminal_rate="jacobian"`` (default) ``J_r(phi_T)^-1 wT``, the rotation
      vector rate that Eq 3 maps exactly to the target body rate, so the returned trajectory
      meets (qT, wT) exactly; with ``"small_angle"`` simply ``wT`` (J_r ~ identity), which the
      paper's small-angle argument implies but which misses wT by O(|phi_T| |wT|).

    Discretisation: ``N = n_nodes - 1`` equal intervals of length ``h = T / N``, torque constant on
    each (zero-order hold), exact double-integrator transition
    ``phi_{k+1} = phi_k + h v_k + h^2/2 a_k``, ``v_{k+1} = v_k + h a_k``, ``a_k = I^-1 M_k``; the
    cost ``J = sum_k h M_k^T M_k`` is then the exact ``int_0^T M^T M dt`` of the piecewise-constant
    torque. For a rest-to-rest eigen-axis slew of a spherical body the discrete optimum is
    ``J_N = 12 I^2 Phi^2 / (T^3 (1 - 1/N^2))``, converging to the continuous
    ``12 I^2 Phi^2 / T^3`` (analytic) at O(1/N^2).

    Parameters
    ----------
    case : solvers.core.case.Case
        ``momentum_bias`` is ignored (dropped with the gyroscopic terms).
    n_nodes : int
        Number of time nodes (>= 3).
    terminal_rate : {"jacobian", "small_angle"}
        How the terminal body rate wT becomes a rotation-vector rate (see above).
    solver : str
        cvxpy solver name (default Clarabel).

    Returns
    -------
    dict
        ``t`` (n,) s, node times. ``q`` (n, 4): ``q0 (x) exp(phi_k)``, ``[x, y, z, w]``, inertial
        to body, continuous sign. ``w`` (n, 3) rad/s: body rate from Eq 3,
        ``rate_from_rotvec(phi_k, phi'_k)``. ``M`` (n - 1, 3) N m: torque held on
        ``[t_k, t_{k+1})``. ``J``: ``int M^T M dt`` of the linearised model (N^2 m^2 s); it is
        not the cost of flying this attitude path with the full dynamics, which is
        ``J_full``: Eq 52 with the torque of Eq 53 (momentum bias included) along the same
        path, omega from Eq 3 and omega_dot from the corrected Eq 4 (phi is quadratic on each
        interval; 4-point Gauss-Legendre per interval). Also ``phi`` (n, 3), ``phi_dot``
        (n, 3), ``status``.
    """
    cp = _cvxpy()
    n_nodes = int(n_nodes)
    if n_nodes < 3:
        raise ValueError("n_nodes must be >= 3")
    if terminal_rate not in ("jacobian", "small_angle"):
        raise ValueError(f"unknown terminal_rate {terminal_rate!r}; valid: 'jacobian', 'small_angle'")
    N = n_nodes - 1
    T = case.duration
    h = T / N
    inertia_inv = np.asarray(case.inertia_inv)
    phi_T = relative_rotvec(case.q0, case.qT)
    if terminal_rate == "jacobian":
        phidot_T = rotvec_rate_from_rate(phi_T, case.wT)
    else:
        phidot_T = np.asarray(case.wT, dtype=float)

    phi = cp.Variable((n_nodes, 3))
    v = cp.Variable((n_nodes, 3))
    M = cp.Variable((N, 3))
    a = M @ inertia_inv.T
    constraints = [
        phi[0] == 0,
        v[0] == np.asarray(case.w0, dtype=float),
        phi[N] == phi_T,
        v[N] == phidot_T,
        phi[1:] == phi[:-1] + h * v[:-1] + (0.5 * h * h) * a,
        v[1:] == v[:-1] + h * a,
    ]
    prob = _solve(cp.Problem(cp.Minimize(h * cp.sum_squares(M)), constraints), solver)
    phi_v = np.asarray(phi.value)
    v_v = np.asarray(v.value)
    M_v = np.asarray(M.value)
    q = quat_multiply(np.broadcast_to(case.q0, (n_nodes, 4)), quat_from_rotvec(phi_v))
    w = rate_from_rotvec(phi_v, v_v)
    J_full = _full_dynamics_cost(case, h, phi_v, v_v, M_v @ inertia_inv.T)
    return dict(
        t=np.linspace(0.0, T, n_nodes),
        q=q,
        w=w,
        M=M_v,
        J=float(h * np.sum(M_v**2)),
        J_full=J_full,
        phi=phi_v,
        phi_dot=v_v,
        status=prob.status,
    )


def _full_dynamics_cost(case, h, phi, phi_dot, accel):
    """int_0^T M^T M dt of Eq 53 along the piecewise-quadratic phi(t) (Gauss-Legendre)."""
    nodes, weights = np.polynomial.legendre.leggauss(4)
    tau = 0.5 * h * (nodes + 1.0)  # (4,) offsets within an interval
    p = phi[:-1, None, :] + phi_dot[:-1, None, :] * tau[:, None] \
        + 0.5 * accel[:, None, :] * tau[:, None] ** 2
    pd = phi_dot[:-1, None, :] + accel[:, None, :] * tau[:, None]
    pdd = np.broadcast_to(accel[:, None, :], p.shape)
    omega = rate_from_rotvec(p, pd)
    omega_dot = accel_from_rotvec(p, pd, pdd)
    inertia = np.asarray(case.inertia)
    torque = omega_dot @ inertia.T + np.cross(omega, omega @ inertia.T + case.momentum_bias)
    return float(np.sum(0.5 * h * weights[:, None] * torque**2))
