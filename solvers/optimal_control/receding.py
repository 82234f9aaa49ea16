"""Planning building blocks of the planning laws: a plan's collocation polynomials, and the
minimum-torque NLP from a measured state over the remaining time, built once, re-solved warm.

Two public pieces, used by :mod:`solvers.planners.tvlqr` and :mod:`solvers.planners.nmpc` (which import
this module lazily, inside their constructors: it imports CasADi):

:class:`~.collocation_plan.CollocationPlan` (:mod:`.collocation_plan`)
    A plan: the continuous solution of an LGR NLP in physical units, which the receding
    solves return and shift.

:class:`RecedingNLP`
    The fixed-time minimum-torque problem of :mod:`.problem` (Eq 52, 53; the same model,
    boundary conditions, objective and control bounds as the certified optimum) from a state
    ``(q, w)`` at time ``t`` to the target ``(+-qT, wT)`` at T, over the horizon ``T - t``. It
    is *one* parametric NLP per mesh: the LGR transcription (:func:`.transcriptions.lgr.get_lgr`)
    already takes the initial state and the duration as NLP parameters (the scaled parameters
    of :func:`.problem.scaled_parameters` with ``T_ref = T - t``: time ``tau = (t' - t) /
    (T - t)``, ``W = (T - t) w``, ``U = M (T - t)^2 / I_c``), so the receding horizon needs no
    second model of the dynamics and no rebuilding: only ``p`` (and, with an actuator limit,
    the scaled bound rows) change from one update to the next. Two IPOPT solvers of the same
    NLP are built once per process: a *cold* one (the optimum's IPOPT settings,
    :meth:`.options.OptimumOptions.ipopt_options`) and a *warm* one (``warm_start_init_point``
    with the previous primal-dual point, small ``mu_init`` and pushes, :data:`WARM_START`).
    Starts: :meth:`RecedingNLP.cold_starts` (the generic guesses of the optimum's search,
    :func:`.guesses.initial_guesses`, for the slew from the current state),
    :meth:`RecedingNLP.shifted_guess` (a previous plan's polynomials on the new mesh) and
    :meth:`RecedingNLP.shifted_multipliers` (its multipliers carried by physical time and
    re-scaled to the new horizon).

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates and torques
in body axes; SI units (s, rad, rad/s, N m, kg m^2).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from .options import OptimumOptions
from .problem import ControlBound
from .slew_problem import as_problem
from .transcriptions.base import FEASIBILITY_TOL, accepted, constraint_violation
from .collocation_plan import CollocationPlan
from .transcriptions.lgr import get_lgr

__all__ = ["CollocationPlan", "RecedingNLP", "RecedingSolution", "WARM_START",
           "FEASIBILITY_TOL"]

#: IPOPT options added to the receding NLP's solver for warm re-solves: start from the given
#: primal-dual point (``x0``, ``lam_g0``), hardly pushed off the bounds. The barrier starts
#: small (set by :class:`RecedingNLP`): without a control bound at a tenth of ``tol`` (the NLP's
#: one inequality, the sign row, is inactive; on paper case 3 a re-solve then takes 2 IPOPT
#: iterations, against 2 or 3 at the optimum's 1e-9); with one at 1e-8, whose active rows start
#: on their bounds (on a box-limited slew a median of 14 iterations per re-solve, against 24 at
#: 1e-6 and 31 at 1e-4).
WARM_START = {"warm_start_init_point": "yes", "warm_start_bound_push": 1e-9,
              "warm_start_bound_frac": 1e-9, "warm_start_slack_bound_push": 1e-9,
              "warm_start_slack_bound_frac": 1e-9, "warm_start_mult_bound_push": 1e-9}


@dataclasses.dataclass
class RecedingSolution:
    """One solve of a :class:`RecedingNLP`.

    Attributes
    ----------
    x : ndarray or None
        Decision vector (scaled variables).
    lam_g : ndarray or None
        Constraint multipliers (for the next warm start).
    f : float
        Scaled cost ``integral_0^1 U.U dtau``; ``J = I_c^2 / (T - t)^3 f`` (N^2 m^2 s).
    status : str
        IPOPT's return status (or ``"exception: ..."``).
    iterations : int
        IPOPT iterations.
    seconds : float
        Wall time of the solver call (s).
    cpu_seconds : float
        CPU time of the solver call (s, ``time.process_time``).
    constraint_violation : float
        Largest relative constraint violation (:func:`.optimum.constraint_violation`).
    accepted : bool
        Exit in :data:`.transcriptions.base.ACCEPTED_EXITS`, finite point, violation below
        :data:`FEASIBILITY_TOL` (:func:`.transcriptions.base.accepted`).
    """

    x: np.ndarray | None
    lam_g: np.ndarray | None
    f: float
    status: str
    iterations: int
    seconds: float
    cpu_seconds: float
    constraint_violation: float
    accepted: bool


class RecedingNLP:
    """The minimum-torque NLP from a measured state over the remaining time (module docstring).

    Parameters
    ----------
    intervals, degree : int, optional
        LGR mesh over the horizon (uniform, ``intervals`` intervals of ``degree`` points).
    bound_kind : {None, "box", "norm"}, optional
        The control-bound variant (a case's ``actuator.kind``).
    tol : float, optional
        IPOPT ``tol`` (scaled NLP).
    max_iter : int, optional
        IPOPT iteration limit per solve.
    max_seconds : float, optional
        IPOPT ``max_wall_time`` per solve (s).

    Attributes
    ----------
    cold, warm : LGRTranscription
        The same NLP with the cold and the warm-start IPOPT settings (built once per process
        and mesh, :func:`.transcriptions.lgr.get_lgr`).
    """

    def __init__(self, intervals=10, degree=5, bound_kind=None, tol=1e-10, max_iter=100,
                 max_seconds=30.0):
        base = OptimumOptions(mesh_intervals=int(intervals), degree=int(degree),
                              ipopt_tol=float(tol), max_iter=int(max_iter),
                              max_solve_seconds=float(max_seconds)).ipopt_options()
        warm = dict(base, **WARM_START)
        warm.pop("mu_init_unbounded", None)
        if bound_kind is None:
            # the one inequality (the sign row) is inactive: a barrier below tol costs nothing
            warm["mu_init"] = min(1e-9, 0.1 * float(tol))
            warm["mu_min"] = min(1e-11, warm["mu_init"])
        else:
            warm["mu_init"] = 1e-8
        self.bound_kind = bound_kind
        self.cold = get_lgr(int(intervals), int(degree), base, bound_kind=bound_kind)
        self.warm = get_lgr(int(intervals), int(degree), warm, bound_kind=bound_kind)

    @property
    def layout(self):
        """The transcription (mesh helpers: ``pack``, ``unpack``, ``node_times``...)."""
        return self.warm

    @staticmethod
    def parameters(problem, t, q, w, qT_signed):
        """NLP parameters and scale of the problem from ``(q, w)`` at ``t`` to T
        (:meth:`.slew_problem.SlewProblem.horizon_parameters`).

        Parameters
        ----------
        problem : SlewProblem or Case
            The slew's problem (a case is taken as :meth:`SlewProblem.from_case`): body
            (inertia, bias), target rate ``wT`` and duration T.
        t : float
            Start of the horizon (s), ``t < T``.
        q : array_like, shape (4,)
            Initial attitude ``[x, y, z, w]`` (inertial to body), as measured.
        w : array_like, shape (3,)
            Initial body rate (rad/s, body axes).
        qT_signed : array_like, shape (4,)
            The target quaternion with the sign the plan reaches.

        Returns
        -------
        p : ndarray
            :func:`.problem.scaled_parameters` with ``T_ref = T - t``.
        scale : Scale
            ``I_c`` and ``T_ref``.
        """
        return as_problem(problem).horizon_parameters(t, q, w, qT_signed)

    def bound(self, problem, scale):
        """The case's actuator limit in the scaled control of a horizon.

        Parameters
        ----------
        problem : SlewProblem or Case
            The slew's problem (its case's ``actuator``, or none).
        scale : Scale
            The horizon's scale (:meth:`parameters`).

        Returns
        -------
        ControlBound or None
            :meth:`.problem.ControlBound.from_actuator` (None without a limit).
        """
        return ControlBound.from_actuator(getattr(as_problem(problem).case, "actuator", None),
                                          scale)

    def shifted_guess(self, plan, t, q, w, scale):
        """A start for the horizon ``[t, T]``: ``plan`` evaluated on the new mesh, scaled.

        Parameters
        ----------
        plan : CollocationPlan
            The previous plan (it must cover ``[t, T]``).
        t : float
            Start of the new horizon (s).
        q, w : array_like
            The measured state at ``t`` (the initial node, which the NLP fixes).
        scale : Scale
            The new horizon's scale (``scale.time = T - t``).

        Returns
        -------
        ndarray
            Decision vector on the receding mesh.
        """
        tr = self.warm
        span = scale.time
        S = plan.state(t + tr.node_times() * span).T.copy()  # (7, N d + 1)
        S[4:7] *= span
        S[0:4, 0], S[4:7, 0] = q, np.asarray(w, dtype=float) * span
        U = plan.torque(t + tr.control_times() * span).T * (span**2 / scale.inertia)
        return tr.pack(S, U)

    def interpolated_guess(self, trajectory, q, w, scale):
        """A start for the horizon ``[t, T]`` from sampled trajectory data (cold starts).

        Parameters
        ----------
        trajectory : dict
            ``t`` (m,) times from the horizon's start (s, 0 to ``scale.time``), ``q`` (m, 4),
            ``w`` (m, 3) rad/s, ``M`` (m, 3) N m, as the guesses of
            :func:`.guesses.initial_guesses`; interpolated linearly onto the mesh.
        q, w : array_like
            The state at the horizon's start (the initial node, which the NLP fixes).
        scale : Scale
            The horizon's scale.

        Returns
        -------
        ndarray
            Decision vector on the receding mesh.
        """
        tr = self.warm
        span = scale.time
        ts = np.asarray(trajectory["t"], dtype=float)
        qs = np.array(trajectory["q"], dtype=float)
        for j in range(1, len(qs)):  # one continuous quaternion sign
            if np.dot(qs[j], qs[j - 1]) < 0:
                qs[j] = -qs[j]
        tn, tu = tr.node_times() * span, tr.control_times() * span
        S = np.vstack([np.array([np.interp(tn, ts, qs[:, i]) for i in range(4)]),
                       np.array([np.interp(tn, ts, np.asarray(trajectory["w"])[:, i])
                                 for i in range(3)]) * span])
        S[0:4] /= np.linalg.norm(S[0:4], axis=0)
        U = np.array([np.interp(tu, ts, np.asarray(trajectory["M"])[:, i]) for i in range(3)])
        S[0:4, 0], S[4:7, 0] = q, np.asarray(w, dtype=float) * span
        return tr.pack(S, U * (span**2 / scale.inertia))

    def shifted_multipliers(self, lam_g, t_old, span_old, t_new, span_new):
        """The previous solve's constraint multipliers carried to the new horizon.

        The multipliers of the scaled NLP are the scaled costates times quadrature weights:
        along one optimal trajectory the defect multiplier of collocation point ``r`` is about
        ``B_r / N`` times the costate at that point's time, the bound multipliers a density
        per bound point. Each row is therefore mapped by *physical* time: the defect rows'
        multipliers divided by their Radau weight, interpolated linearly at the new
        collocation times and multiplied by the new weight; the bound rows' interpolated at
        the new bound points; the initial and terminal rows kept. Then the change of scale:
        with ``T_ref`` the horizon the scaled cost is ``T_ref^3 / I_c^2 J`` and ``W = T_ref
        w``, ``U = T_ref^2 M / I_c``, so the attitude rows (initial attitude, kinematics
        defects, terminal attitude) scale as ``T_ref^3``, the rate rows (initial rate, Euler
        defects, terminal rate) and the bound rows (in ``U``) as ``T_ref^2``, and a bound
        point's share of the horizon as ``T_ref``.

        Parameters
        ----------
        lam_g : ndarray
            Multipliers of the previous solve (on this NLP).
        t_old, span_old : float
            Start (s) and length (s) of the previous horizon.
        t_new, span_new : float
            Start and length of the new one (within the old).

        Returns
        -------
        ndarray
            A start for ``lam_g0`` of the warm solve.
        """
        from .transcriptions.lgr import bound_points

        tr = self.warm
        N, d = tr.N, tr.degree
        lam = np.array(lam_g, dtype=float)
        out = lam.copy()
        r = span_new / span_old
        ns = 7 * tr.n_state_nodes
        weights = np.tile(tr.quad_weights, N)[:, None]
        t_c_old = t_old + span_old * tr.control_times()
        t_c_new = t_new + span_new * tr.control_times()
        density = lam[7:ns].reshape(N * d, 7) / weights  # defect rows, one block per point
        moved = np.stack([np.interp(t_c_new, t_c_old, density[:, j]) for j in range(7)],
                         axis=1) * weights
        moved[:, :4] *= r**3
        moved[:, 4:] *= r**2
        out[7:ns] = moved.ravel()
        out[0:4] *= r**3
        out[4:7] *= r**2
        out[ns:ns + 3] *= r**3
        out[ns + 3:ns + 6] *= r**2
        n_bound = lam.size - tr.n_base_constraints
        if n_bound:
            pts = bound_points(d)
            per_point = n_bound // (N * pts.size)  # 3 rows (box) or 1 (norm) per point
            t_b_old = (t_old + span_old / N * (np.arange(N)[:, None] + pts[None, :])).ravel()
            t_b_new = (t_new + span_new / N * (np.arange(N)[:, None] + pts[None, :])).ravel()
            old = lam[tr.n_base_constraints:].reshape(-1, per_point)
            out[tr.n_base_constraints:] = (np.stack(
                [np.interp(t_b_new, t_b_old, old[:, j]) for j in range(per_point)], axis=1)
                * r**3).ravel()
        return out

    def cold_starts(self, problem, t, q, w, windings=(-2, -1, 0, 1, 2)):
        """The generic starts of the global search for the horizon ``[t, T]`` from ``(q, w)``.

        The guesses of :func:`.guesses.initial_guesses` (eigen-axis smoothsteps through the
        windings ``theta + 2 pi m``, and the two coast guesses), for the slew from ``(q, w)``
        to ``(qT, wT)`` in ``T - t``, on the receding mesh.

        Parameters
        ----------
        problem : SlewProblem or Case
            The slew's problem (body, target, duration, actuator of its case).
        t : float
            Start of the horizon (s).
        q, w : array_like
            The state at ``t``: attitude ``[x, y, z, w]`` (inertial to body), body rate (rad/s).
        windings : sequence of int, optional
            The windings of the eigen-axis guesses.

        Returns
        -------
        dict
            ``{name: (sign, p, x0)}``: the target sign (relative to ``case.qT``), the NLP
            parameters and the decision vector of each start; names as in
            :func:`.guesses.initial_guesses`.
        """
        from .guesses import initial_guesses

        problem = as_problem(problem)
        case = problem.case
        horizon = case.duration - float(t)
        rest = case.with_changes(q0=q, w0=w, duration=horizon, sample_period=horizon)
        out = {}
        for name, (sign, traj) in initial_guesses(rest, case.qT, case.wT, windings).items():
            p, scale = self.parameters(problem, t, rest.q0, rest.w0, sign * case.qT)
            out[name] = (sign, p, self.interpolated_guess(traj, rest.q0, rest.w0, scale))
        return out

    def solve(self, p, x0, bound=None, lam_g0=None, warm=True) -> RecedingSolution:
        """Solve the NLP for parameters ``p`` from ``x0`` (and ``lam_g0`` when warm).

        Parameters
        ----------
        p : ndarray
            NLP parameters (:meth:`parameters`).
        x0 : ndarray
            Initial decision vector.
        bound : ControlBound or None, optional
            The scaled control bound (its kind must be :attr:`bound_kind`).
        lam_g0 : ndarray, optional
            Initial constraint multipliers (warm solves; zero if not given).
        warm : bool, optional
            Use the warm-start solver (else the cold one, which ignores ``lam_g0``).

        Returns
        -------
        RecedingSolution
            Never raises for solver trouble (``accepted`` says whether to use it).
        """
        tr = self.warm if warm else self.cold
        lbg, ubg = tr.constraint_bounds(bound)
        args = dict(x0=x0, p=p, lbg=lbg, ubg=ubg)
        if warm and lam_g0 is not None:
            args["lam_g0"] = lam_g0
        started, cpu = time.perf_counter(), time.process_time()
        try:
            sol = tr.solver(**args)
            stats = tr.solver.stats()
            x = np.array(sol["x"]).ravel()
            g = np.array(sol["g"]).ravel()
            lam_g = np.array(sol["lam_g"]).ravel()
            f = float(sol["f"])
            status = str(stats.get("return_status", "unknown"))
            iterations = int(stats.get("iter_count", -1))
            viol = constraint_violation(g, lbg, ubg)
        except Exception as exc:  # noqa: BLE001 - IPOPT / CasADi trouble is a result
            x = lam_g = None
            f, status, iterations, viol = float("nan"), f"exception: {exc}", -1, float("nan")
        seconds, cpu = time.perf_counter() - started, time.process_time() - cpu
        ok = accepted({"status": status, "x": x, "f": f, "g_viol": viol})
        return RecedingSolution(x, lam_g, f, status, iterations, seconds, cpu, viol, ok)
