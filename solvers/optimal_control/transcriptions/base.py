"""What every transcription of the slew problem shares: layout, constraints, IPOPT, one solve.

A transcription turns the continuous problem of :mod:`solvers.optimal_control.problem` (model,
boundary conditions, objective, control bounds, all in the scaled variables ``tau = t / T``,
``W = T omega``, ``U = M T^2 / I_c``) into an NLP whose decision vector holds the states at
its state nodes and the controls at its control nodes. This module owns, once for all of them:

* the decision-vector layout (:class:`Transcription`): the states ``S`` (7, n_state_nodes),
  rows quaternion ``[x, y, z, w]`` (inertial to body, norm not constrained) and ``W`` (body
  axes), then the controls ``U`` (3, n_controls) (body axes), each flattened column-major;
  :meth:`Transcription.pack` and :meth:`Transcription.unpack`;
* the constraint vector and its bounds (:func:`assemble_constraints`): initial state (7), the
  transcription's defects, the terminal conditions (3 + 3), all equalities, then the
  sign-selecting inequality (scalar part of ``qT_s^-1 (x) q(1)`` >= 0), then the control-bound
  rows, whose limits each case fills in (:meth:`Transcription.constraint_bounds`);
* the IPOPT options (:func:`ipopt_options`, :func:`nlp_ipopt_options`), the IPOPT exits whose
  point is taken to certification (:data:`ACCEPTED_EXITS`), the feasibility test of a point
  (:data:`FEASIBILITY_TOL`, :func:`constraint_violation`) and one solve (:func:`solve_nlp`,
  :func:`accepted`, :func:`rejection`).

A subclass adds only its defects and its quadrature (:mod:`.lgr`, :mod:`.hermite_simpson`,
and the free-final-time NLPs of the minimum time, :mod:`.free_time`, whose decision vector
starts with :attr:`Transcription.n_leading` time variables and which bound the variables,
:meth:`Transcription.variable_bounds`).
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ..problem import CONTROL_SIZE, STATE_SIZE, ControlBound, initial_conditions, \
    terminal_conditions, with_bound_rows

__all__ = ["ACCEPTED_EXITS", "FEASIBILITY_TOL", "Transcription", "assemble_constraints",
           "ipopt_options", "nlp_ipopt_options", "constraint_violation", "solve_nlp",
           "accepted", "rejection"]

#: IPOPT exits whose point is taken to the certification checks. ``Solved_To_Acceptable_Level``
#: is IPOPT stopping on its looser ``acceptable_tol`` after several iterations without reaching
#: ``tol``: the point is primal feasible and nearly stationary, and the certification (second
#: order check, mesh refinement, re-integration, second transcription) decides whether its J is
#: trusted. On the saddle of a flat body slewing about its major axis (inertia
#: [10, 20, 30] kg m^2, 150 degrees about z) it is exactly this exit that IPOPT reports.
ACCEPTED_EXITS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

#: A solve's point is feasible when its largest constraint violation (scaled NLP,
#: :func:`constraint_violation`) is below this.
FEASIBILITY_TOL = 1e-8


def ipopt_options(tol: float, max_iter: int, **extra) -> dict:
    """The IPOPT options of an NLP of this package: silent, ``tol``, ``max_iter``, then
    ``extra`` (any further IPOPT option, e.g. ``max_wall_time`` in s, ``mu_strategy``).

    Parameters
    ----------
    tol : float
        IPOPT ``tol`` on the scaled NLP.
    max_iter : int
        IPOPT iteration limit.
    **extra
        More IPOPT options, by their IPOPT names.

    Returns
    -------
    dict
        ``{"print_level": 0, "sb": "yes", "tol": tol, "max_iter": max_iter, **extra}``.
    """
    return {"print_level": 0, "sb": "yes", "tol": float(tol), "max_iter": int(max_iter),
            **extra}


def nlp_ipopt_options(ipopt: dict, bound_kind) -> dict:
    """IPOPT options of an NLP, from the options of a solve and the NLP's control-bound kind.

    * A bounded NLP relaxes its inequality bounds by 1e-10 (relative) instead of IPOPT's
      default 1e-8, so that a control bound is met well inside the 1e-8 feasibility test of
      every solve; its barrier starts at IPOPT's default ``mu_init``.
    * An NLP without a control bound has one inequality, the sign selection (scalar part of
      ``qT_s^-1 (x) q(1)`` >= 0). The terminal conditions make that scalar part +1 at every
      feasible point, so the inequality is never active near a solution and a large initial
      barrier only spends iterations on its slack: such an NLP takes ``mu_init`` from the
      pseudo-option ``mu_init_unbounded`` when it is given.

    Parameters
    ----------
    ipopt : dict
        The IPOPT options of the solve (:meth:`~solvers.optimal_control.options.OptimumOptions.ipopt_options`),
        optionally with ``mu_init_unbounded`` (not an IPOPT option; removed here).
    bound_kind : str or None
        The NLP's control-bound kind (None, ``"box"``, ``"norm"``).

    Returns
    -------
    dict
        A copy, with ``bound_relax_factor`` for a bounded NLP (unless already given), or
        ``mu_init`` for an unbounded one (unless ``mu_init`` is already given).
    """
    opts = dict(ipopt)
    mu_init_unbounded = opts.pop("mu_init_unbounded", None)
    if bound_kind is not None:
        opts.setdefault("bound_relax_factor", 1e-10)
    elif mu_init_unbounded is not None:
        opts.setdefault("mu_init", float(mu_init_unbounded))
    return opts


def assemble_constraints(S_first, defects, S_last, prm, bound_rows=None):
    """The constraint vector of a transcription of the slew and its bounds.

    Parameters
    ----------
    S_first, S_last : casadi.SX or casadi.MX, shape (7, 1)
        The state at ``tau = 0`` and at ``tau = 1``. ``S_first`` None: no initial-condition
        rows (a transcription that starts its integration from the initial state, such as
        the switch-time problem of :mod:`.free_time`).
    defects : casadi.SX or casadi.MX, column, or None
        The transcription's dynamics defects, one column (zero at a solution); None for none.
    prm : SlewParameters
        The symbolic slew parameters (:meth:`solvers.optimal_control.problem.SlewParameters.from_vector`).
    bound_rows : casadi.SX or casadi.MX, column, optional
        The control-bound rows (:func:`solvers.optimal_control.problem.control_bound_rows`).

    Returns
    -------
    g : casadi.SX or casadi.MX
        Initial conditions (7), ``defects``, terminal conditions (3 + 3), the sign row, then
        ``bound_rows`` (the initial conditions and the defects only when given).
    lbg, ubg : ndarray
        Zero bounds for the equalities, ``[0, inf)`` for the sign row and ``(-inf, inf)`` for
        the bound rows (the case's limits are filled in per solve,
        :meth:`Transcription.constraint_bounds`).
    n_base : int
        Rows before the bound rows.
    """
    terminal, sign = terminal_conditions(S_last, prm)
    parts = [part for part in (None if S_first is None else initial_conditions(S_first, prm),
                               defects) if part is not None] + [terminal, sign]
    n_base = sum(part.shape[0] for part in parts)
    if bound_rows is not None:
        parts.append(bound_rows)
    g = ca.vertcat(*parts)
    lbg = np.zeros(g.shape[0])
    ubg = np.zeros(g.shape[0])
    ubg[n_base - 1] = np.inf  # scalar part of qTs^-1 q(T) >= 0 selects the sign
    lbg[n_base:], ubg[n_base:] = -np.inf, np.inf  # control bound: per case
    return g, lbg, ubg, n_base


class Transcription:
    """A built NLP of the slew: its layout, its constraint bounds and one solve.

    A subclass (a dataclass) gives ``solver`` (the IPOPT ``nlpsol``: inputs ``x0``, ``p`` the
    parameters of :func:`solvers.optimal_control.problem.scaled_parameters`, ``lbg``, ``ubg``),
    ``lbg``, ``ubg`` (from :func:`assemble_constraints`), ``bound_kind`` (None, ``"box"``,
    ``"norm"``) and the node counts :attr:`n_state_nodes`, :attr:`n_controls`.

    The decision vector is ``[lead, vec(S), vec(U)]``: :attr:`n_leading` leading variables
    (none for a fixed-time transcription; the free time of :mod:`.free_time`), the states,
    the controls. A transcription with free time also bounds its variables
    (:meth:`variable_bounds`) and may override :meth:`constraint_bounds`.
    """

    @property
    def n_leading(self) -> int:
        """Leading decision variables before the states (0: fixed final time)."""
        return 0

    @property
    def n_state_nodes(self) -> int:  # pragma: no cover - every subclass defines it
        """Columns of ``S``."""
        raise NotImplementedError

    @property
    def n_controls(self) -> int:  # pragma: no cover - every subclass defines it
        """Columns of ``U``."""
        raise NotImplementedError

    @property
    def n_decision(self) -> int:
        """Length of the decision vector, ``n_leading + 7 n_state_nodes + 3 n_controls``."""
        return self.n_leading + STATE_SIZE * self.n_state_nodes + CONTROL_SIZE * self.n_controls

    @property
    def n_base_constraints(self) -> int:
        """Rows of the constraints without the control bound: the initial state (7), one
        defect per state node after the first (7 each), the terminal conditions (6) and the
        sign row: ``7 n_state_nodes + 7``."""
        return STATE_SIZE * self.n_state_nodes + STATE_SIZE

    @staticmethod
    def pack(S, U, leading=None) -> np.ndarray:
        """Decision vector from states and controls (the inverse of :meth:`unpack`); the
        layout is the same for every transcription, so this needs no built NLP.

        Parameters
        ----------
        S : array_like, shape (7, n_state_nodes)
            Quaternion ``[x, y, z, w]`` (inertial to body) and scaled body rate
            ``W = T omega`` (rad, body axes) at the state nodes.
        U : array_like, shape (3, n_controls)
            Scaled torque ``U = M T^2 / I_c`` (body axes) at the control nodes.
        leading : array_like, shape (n_leading,), optional
            The leading variables of a free-time transcription (:attr:`n_leading`).

        Returns
        -------
        ndarray, shape (n_decision,)
            ``leading`` (when given), ``S`` then ``U``, each flattened column-major.
        """
        parts = [np.asarray(S, float).ravel(order="F"), np.asarray(U, float).ravel(order="F")]
        if leading is not None:
            parts.insert(0, np.atleast_1d(np.asarray(leading, float)))
        return np.concatenate(parts)

    def split(self, x):
        """Leading variables, states and controls of a decision vector.

        The returned arrays may share memory with ``x``.

        Parameters
        ----------
        x : array_like, shape (n_decision,)
            Decision vector (scaled variables).

        Returns
        -------
        lead : ndarray, shape (n_leading,)
        S : ndarray, shape (7, n_state_nodes)
        U : ndarray, shape (3, n_controls)
        """
        x = np.asarray(x, dtype=float).ravel()
        n0 = self.n_leading
        ns = n0 + STATE_SIZE * self.n_state_nodes
        S = x[n0:ns].reshape((STATE_SIZE, self.n_state_nodes), order="F")
        U = x[ns:].reshape((CONTROL_SIZE, self.n_controls), order="F")
        return x[:n0], S, U

    def unpack(self, x):
        """States and controls of a decision vector (the inverse of :meth:`pack`; the leading
        variables of a free-time transcription are left out, :meth:`split`).

        The returned arrays may share memory with ``x``.

        Parameters
        ----------
        x : array_like, shape (n_decision,)
            Decision vector (scaled variables).

        Returns
        -------
        S : ndarray, shape (7, n_state_nodes)
        U : ndarray, shape (3, n_controls)
        """
        _, S, U = self.split(x)
        return S, U

    def variable_bounds(self):
        """``(lbx, ubx)`` of the decision variables, or ``(None, None)`` for none (the
        fixed-time transcriptions bound their controls by constraint rows).

        Returns
        -------
        lbx, ubx : ndarray or None
        """
        return None, None

    def constraint_bounds(self, bound: ControlBound | None):
        """``(lbg, ubg)`` of this NLP for a case's control bound.

        Parameters
        ----------
        bound : ControlBound or None
            The scaled bound (its kind must be the NLP's ``bound_kind``).

        Returns
        -------
        lbg, ubg : ndarray
            Copies of ``lbg``, ``ubg`` with the control-bound rows filled in.
        """
        return with_bound_rows(self.lbg, self.ubg, self.n_base_constraints, self.bound_kind,
                               bound)

    def solve(self, x0, p, bound: ControlBound | None = None, multipliers: bool = False) -> dict:
        """One IPOPT solve of this NLP for a case (:func:`solve_nlp`).

        Parameters
        ----------
        x0 : ndarray
            Start (decision vector).
        p : ndarray
            The case's scaled parameters.
        bound : ControlBound or None, optional
            The case's scaled control bound.
        multipliers : bool, optional
            Also return the constraint multipliers ``lam_g``.

        Returns
        -------
        dict
            As :func:`solve_nlp`.
        """
        lbg, ubg = self.constraint_bounds(bound)
        lbx, ubx = self.variable_bounds()
        return solve_nlp(self.solver, x0, p, lbg, ubg, lbx, ubx, multipliers)


def constraint_violation(g, lbg, ubg) -> float:
    """Largest violation of ``lbg <= g <= ubg``, relative to ``max(1, |bound|)``.

    Relative as IPOPT's own relaxation of the bounds is (``bound_relax_factor``): a control
    bound ``U.U <= U_max^2`` of a slew with a large scaled torque is met to ``1e-8 U_max^2``,
    not to ``1e-8``; the equality rows have zero bounds and are measured absolutely.

    Parameters
    ----------
    g, lbg, ubg : array_like, shape (m,)
        Constraint values and their bounds (infinite bounds are no constraint).

    Returns
    -------
    float
        ``max_i`` of the relative violation of row ``i``; 0 when every row holds.
    """
    g, lbg, ubg = (np.asarray(v, dtype=float).ravel() for v in (g, lbg, ubg))
    if not g.size:
        return 0.0
    with np.errstate(invalid="ignore"):
        low = np.where(np.isfinite(lbg), (lbg - g) / np.maximum(1.0, np.abs(lbg)), 0.0)
        high = np.where(np.isfinite(ubg), (g - ubg) / np.maximum(1.0, np.abs(ubg)), 0.0)
    return float(np.max(np.maximum(low, 0) + np.maximum(high, 0)))


def accepted(r) -> bool:
    """Whether a solve's point goes on to certification (the same rule for every backend):
    an exit of :data:`ACCEPTED_EXITS`, a finite point and cost, and a constraint violation
    below :data:`FEASIBILITY_TOL`.

    Parameters
    ----------
    r : dict
        A result of :func:`solve_nlp` (``x``, ``f``, ``status``, ``g_viol``).

    Returns
    -------
    bool
    """
    x = r.get("x")
    return (r.get("status") in ACCEPTED_EXITS and x is not None
            and bool(np.all(np.isfinite(x))) and np.isfinite(r.get("f", np.nan))
            and r.get("g_viol", np.inf) < FEASIBILITY_TOL)


def rejection(r) -> str:
    """Why a solve's point was not taken (never a success-looking exit on its own).

    Parameters
    ----------
    r : dict
        A result of :func:`solve_nlp`.

    Returns
    -------
    str
    """
    status = r.get("status", "unknown")
    if status in ACCEPTED_EXITS:
        viol = r.get("g_viol")
        if r.get("x") is None or not np.all(np.isfinite(r.get("x"))):
            return f"IPOPT exit {status} but the point is not finite"
        return (f"IPOPT exit {status} but the constraint violation {viol:.2e} exceeds "
                f"{FEASIBILITY_TOL:g}")
    return f"IPOPT exit {status}"


def solve_nlp(solver, x0, p, lbg, ubg, lbx=None, ubx=None, multipliers=False) -> dict:
    """Run an IPOPT ``nlpsol``; solver and evaluation errors are results, not exceptions.

    Parameters
    ----------
    solver : casadi.Function
        The built NLP.
    x0, p, lbg, ubg : ndarray
        Start, parameters and constraint bounds.
    lbx, ubx : ndarray, optional
        Bounds of the decision variables (passed only when given).
    multipliers : bool, optional
        Also return the constraint multipliers ``lam_g``.

    Returns
    -------
    dict
        ``x`` (ndarray or None), ``f`` (scaled cost), ``status`` (the IPOPT exit or
        ``"exception: ..."``), ``success`` (:func:`accepted`), ``iterations``, ``seconds``
        (wall time) and ``g_viol`` (:func:`constraint_violation`); with ``multipliers``
        also ``lam_g`` (ndarray, None after an exception).
    """
    t0 = time.perf_counter()
    bounds = {} if lbx is None else {"lbx": lbx, "ubx": ubx}
    try:
        sol = solver(x0=x0, p=p, lbg=lbg, ubg=ubg, **bounds)
        stats = solver.stats()
        x = np.array(sol["x"]).ravel()
        g = np.array(sol["g"]).ravel()
        viol = constraint_violation(g, lbg, ubg)
        status = str(stats.get("return_status", "unknown"))
        out = dict(x=x, f=float(sol["f"]), status=status,
                   iterations=int(stats.get("iter_count", -1)), g_viol=viol)
        out["success"] = accepted(out)
        if multipliers:
            out["lam_g"] = np.array(sol["lam_g"]).ravel()
    except Exception as exc:  # IPOPT / CasADi evaluation errors are results
        out = dict(x=None, f=float("nan"), status=f"exception: {exc}", success=False,
                   iterations=-1, g_viol=float("nan"))
        if multipliers:
            out["lam_g"] = None
    out["seconds"] = time.perf_counter() - t0
    return out
