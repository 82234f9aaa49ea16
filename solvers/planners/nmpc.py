"""Receding-horizon re-planning (NMPC): the minimum-torque problem solved again at every update.

Source: nonlinear model predictive control with a shrinking horizon, the fixed-time optimal
control problem re-solved from each measured state to the fixed final time (J. B. Rawlings,
D. Q. Mayne and M. M. Diehl, *Model Predictive Control: Theory, Computation, and Design*, 2nd
ed., Nob Hill 2017), warm-started from the shifted previous primal-dual solution (M. Diehl,
H. G. Bock and J. P. Schloeder, "A real-time iteration scheme for nonlinear optimization in
optimal feedback control", SIAM J. Control Optim. 43(5), 2005, where the shifted start is
iterated once; here each re-solve is run to convergence). The problem is the benchmark's own
(Eqs 52, 53: ``min integral M.M dt`` under the rigid-body model with momentum bias, from (q, w)
to (+-qT, wT) at T, under the case's actuator limit when it has one): with the exact model and
no noise the closed loop is the optimum.

The NLP
-------
One parametric NLP per mesh and bound kind, built once per process:
:class:`solvers.optimal_control.receding.RecedingNLP`, the LGR transcription of the
optimal-control layer (:mod:`solvers.optimal_control.problem`, the model, boundary conditions,
objective and bounds the certified optimum uses), whose parameters are the initial state and
the horizon ``T - t_k`` (the problem is scaled by the horizon, so the mesh of ``intervals``
intervals of ``degree`` Radau points always covers ``[t_k, T]``). No second model of the
dynamics and no rebuilding per update.

What the law does
-----------------
Construction (the first plan)
    A global search over ``[0, T]`` from (q0, w0): the generic starts of the optimum's search
    (:func:`solvers.optimal_control.optimum.initial_guesses`: the eigen-axis smoothsteps
    through the windings -2..2, both quaternion signs, and the two coast guesses), each solved
    cold on the receding NLP; the cheapest converged one is the first plan and fixes the local
    optimum (winding, target sign ``+-qT``) that the re-plans follow. This is the optimum's
    search without its saddle escapes and certification (on the paper's cases it finds the
    certified optimum's local minimum).
Update at ``t_k`` (every sample period while ``T - t_k >= min_horizon``)
    The NLP from the measured attitude and body rate (``uses_rate = True``) over ``T - t_k``,
    warm-started (IPOPT ``warm_start_init_point``, ``mu_init`` a tenth of ``tol``, 1e-8 with a
    bound; :data:`solvers.optimal_control.receding.WARM_START`) from
    the previous plan *shifted*: its collocation polynomials evaluated on the new mesh of
    ``[t_k, T]`` (the initial node set to the measurement), its constraint multipliers carried
    over by physical time and re-scaled to the shorter horizon
    (:meth:`~solvers.optimal_control.receding.RecedingNLP.shifted_multipliers`). The measured
    quaternion gets the sign of the plan's (the NLP fixes ``q(t_k)`` as given); the target
    keeps the first plan's sign. A re-solve converges in about two IPOPT iterations without a
    bound (paper case 3: a median of 5 ms of CPU, against 36 ms and 16 iterations for a cold
    solve of the same NLP, ``python -m benchmark.perf --only nmpc``), in a dozen or two with an
    active one.
Applied over a segment: the plan's torque polynomial
    Over ``[t_k, t_k+1]`` (and to T after the last update) the command is the new plan's torque
    polynomial (``hold = "polynomial"``, the default), not its first sample: the polynomial is
    what the NLP optimised, so with the exact model the plan is executed exactly and nothing
    is lost, where a zero-order hold of the first sample (``hold = "zoh"``) loses ``O(dt^2)``
    per segment in the cost and drifts from the plan, which the next re-plan corrects at a
    price, and holds the last plan's first sample over the whole final horizon (on paper case
    3, dt = 1 s: a gap of -1.7e-3 and a terminal error of 0.11 deg, against 2e-10 and 7e-11
    deg). Either way the command is a function of time within a segment (``state_feedback =
    False``).
Horizon end
    The horizon shrinks with ``t_k``; re-planning stops ``min_horizon`` before T (default five
    sample periods, at most T / 2) and the last plan is followed to T. Over a very short
    horizon a re-plan answers a measurement error ``delta`` with torques of order ``I delta /
    (T - t)^2``, which only amplifies the attitude noise (and under an actuator limit may be
    infeasible). The update times are ``k dt`` for ``T - k dt >= min_horizon``.
Actuator limit
    With ``case.actuator`` the NLP is the bounded one (the optimum's bound rows: the torque
    polynomial held within the norm or box bound at ``10 d + 1`` points per interval), so the
    plan meets the bound instead of exceeding it. The command is the plan's torque projected
    onto the bound (:meth:`~solvers.core.actuator.ActuatorLimit.saturate`), which moves it only
    by IPOPT's bound relaxation (1e-10 relative) and the polynomial's overshoot between bound
    points (below 1e-6 relative): the loop's saturation (a command above the bound by more
    than 1e-12 relative) then sees only what the plan could not avoid.
A re-solve that is not accepted
    (IPOPT did not converge, or the point violates the constraints by more than 1e-8) keeps the
    previous plan, a valid open-loop command to T; the law counts such updates
    (:attr:`NMPCLaw.failed_solves`, the last reason in :attr:`NMPCLaw.last_failure`).
A case without a first plan
    (no start of the search converged, e.g. a duration below the minimum time under the
    actuator limit) is :meth:`not_applicable`, with every start's IPOPT exit: a planning law
    without a plan has nothing to follow.

Options
-------
intervals, degree
    The receding mesh over the remaining horizon (default 10 intervals of 5 Radau points:
    on the paper's cases the closed loop is within 2e-10 of J*, and a re-solve costs half of
    one on 20 intervals).
min_horizon
    Seconds before T after which no re-plan is made (default ``min(5 dt, T / 2)``).
hold
    ``"polynomial"`` (default) or ``"zoh"``: what of a plan is applied over a segment.
tol
    IPOPT ``tol`` of every solve (scaled NLP; default 1e-10).
max_iter
    IPOPT iteration limit per solve (default 100): a start of the first plan's search that has
    not converged by then is dropped (the optimum allows 1000; on the paper's cases the start
    of the first plan converges in at most 17 iterations, and the starts that need more than
    100 end at an optimum 70 times costlier (paper case 2) or nowhere (paper case 3); on a
    box-limited slew the windings the bound makes infeasible are dropped after 100 iterations
    instead of being proven infeasible after about 200).

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates and torques
in body axes; SI units.
"""

from __future__ import annotations

import numpy as np

from ..laws.base import SlewLaw

__all__ = ["NMPCLaw"]


class NMPCLaw(SlewLaw):
    """Shrinking-horizon NMPC on the minimum-torque problem (see the module docstring).

    Parameters
    ----------
    cases : CaseBatch, Case or sequence of Case
        Uses the whole case (body, boundary conditions, actuator limit).
    intervals : int, optional
        LGR intervals of the receding mesh over the remaining horizon.
    degree : int, optional
        Radau points per interval.
    min_horizon : float, optional
        No re-plan when less than this remains (s); default ``min(5 dt, T / 2)``.
    hold : {"polynomial", "zoh"}, optional
        Apply the plan's torque polynomial over a segment, or its first sample.
    tol : float, optional
        IPOPT ``tol`` of the solves.
    max_iter : int, optional
        IPOPT iterations allowed per solve.

    Attributes
    ----------
    solves : list of list of RecedingSolution
        Per case, every warm re-solve in order (timings, iterations, status).
    cold_solves : list of RecedingSolution or None
        Per case, the cold solve of the first plan (None without one).
    first_plan_start : list of str
        Per case, the start of the search that gave the first plan (``"eigen[+0]"``...).
    target_signs : ndarray, shape (n,)
        Per case, +1 if the plans end on ``qT`` as given, -1 for ``-qT``.
    failed_solves : ndarray of int, shape (n,)
        Re-solves that were not accepted (the previous plan was kept).
    last_failure : list of str
        Per case, why the last rejected re-solve was rejected (empty if none).
    """

    name = "nmpc"
    uses_rate = True

    def __init__(self, cases, intervals=10, degree=5, min_horizon=None, hold="polynomial",
                 tol=1e-10, max_iter=100):
        super().__init__(cases)
        from ..optimal_control.collocation_plan import CollocationPlan
        from ..optimal_control.slew_problem import SlewProblem

        b = self.cases
        T, dt = b.duration, b.sample_period
        if min_horizon is None:
            min_horizon = min(5.0 * dt, 0.5 * T)
        if not 0.0 < float(min_horizon) <= T:
            raise ValueError(f"min_horizon must be in (0, T], got {min_horizon}")
        if int(intervals) < 1 or int(degree) < 1:
            raise ValueError("intervals and degree must be positive integers")
        if hold not in ("polynomial", "zoh"):
            raise ValueError(f"hold must be 'polynomial' or 'zoh', got {hold!r}")
        self.intervals, self.degree = int(intervals), int(degree)
        self.min_horizon, self.hold = float(min_horizon), hold
        self.tol, self.max_iter = float(tol), int(max_iter)
        self._plan_class = CollocationPlan
        self._nlps = {}
        self._inapplicable = [""] * b.n
        self._plans = [None] * b.n  # CollocationPlan in physical units
        self._points = [None] * b.n  # (x, lam_g, t, horizon) of the last accepted solve
        self.target_signs = np.ones(b.n)
        self._t_update = 0.0
        self.solves = [[] for _ in range(b.n)]
        self.cold_solves = [None] * b.n
        self.first_plan_start = [""] * b.n
        self.failed_solves = np.zeros(b.n, dtype=int)
        self.last_failure = [""] * b.n
        #: Per case its :class:`~solvers.optimal_control.slew_problem.SlewProblem`, which every
        #: re-solve starts from.
        self.problems = [SlewProblem.from_case(case) for case in b.cases]
        for i, problem in enumerate(self.problems):
            self._first_plan(i, problem)

    def _first_plan(self, i, problem):
        """The global search of the first plan: every generic start, solved cold over [0, T]."""
        nlp = self._nlp(problem)
        case = problem.case
        best, rejected = None, []
        for name, (sign, p, x0) in nlp.cold_starts(problem, 0.0, case.q0, case.w0).items():
            _, scale = nlp.parameters(problem, 0.0, case.q0, case.w0, sign * case.qT)
            sol = nlp.solve(p, x0, nlp.bound(problem, scale), warm=False)
            if not sol.accepted:
                rejected.append(f"{name}: IPOPT exit {sol.status}")
            elif best is None or sol.f < best[1].f:
                best = (sign, sol, scale, name)
        if best is None:
            self._inapplicable[i] = ("no first plan: no start of the minimum-torque NLP over "
                                     "[0, T] converged (" + "; ".join(rejected) + ")")
            return
        sign, sol, scale, name = best
        self.target_signs[i] = sign
        self.cold_solves[i] = sol
        self.first_plan_start[i] = name
        self._accept(i, nlp, sol, 0.0, scale)

    def _nlp(self, problem):
        kind = problem.bound_kind
        if kind not in self._nlps:
            from ..optimal_control.receding import RecedingNLP

            self._nlps[kind] = RecedingNLP(self.intervals, self.degree, kind, self.tol,
                                           self.max_iter)
        return self._nlps[kind]

    def _accept(self, i, nlp, sol, t, scale):
        self._plans[i] = self._plan_class.from_solution(nlp.layout, sol.x, t, scale.time,
                                                        scale.inertia)
        self._points[i] = (sol.x, sol.lam_g, float(t), scale.time)

    def plan(self, i):
        """The current plan of case ``i``.

        Parameters
        ----------
        i : int
            Case index in the batch.

        Returns
        -------
        CollocationPlan or None
            Its collocation polynomials on ``[t_k, T]`` (None for a case without a plan).
        """
        return self._plans[i]

    def options(self):
        return {"intervals": self.intervals, "degree": self.degree,
                "min_horizon": self.min_horizon, "hold": self.hold, "tol": self.tol,
                "max_iter": self.max_iter}

    def not_applicable(self):
        return None if not any(self._inapplicable) else list(self._inapplicable)

    def update_times(self):
        b = self.cases
        times = np.arange(b.n_samples) * b.sample_period
        keep = b.duration - times >= self.min_horizon - 1e-9 * b.duration
        keep[0] = True
        return times[keep]

    def update(self, t, q_measured, w_measured=None):
        b = self.cases
        t = float(t)
        self._t_update = t
        for i, problem in enumerate(self.problems):
            if self._plans[i] is None:
                continue
            nlp = self._nlp(problem)
            plan = self._plans[i]
            q = np.asarray(q_measured[i], dtype=float)
            if np.dot(q, plan.attitude(t)[0]) < 0:
                q = -q  # the plan's quaternion sign (the NLP fixes S(0) = q as given)
            w = np.asarray(w_measured[i], dtype=float)
            p, scale = nlp.parameters(problem, t, q, w, self.target_signs[i] * problem.case.qT)
            x0 = nlp.shifted_guess(plan, t, q, w, scale)
            _, lam_prev, t_prev, horizon_prev = self._points[i]
            lam0 = nlp.shifted_multipliers(lam_prev, t_prev, horizon_prev, t, scale.time)
            sol = nlp.solve(p, x0, nlp.bound(problem, scale), lam0, warm=True)
            self.solves[i].append(sol)
            if sol.accepted:
                self._accept(i, nlp, sol, t, scale)
            else:
                self.failed_solves[i] += 1
                self.last_failure[i] = (f"t = {t:.6g} s: IPOPT exit {sol.status}, constraint "
                                        f"violation {sol.constraint_violation:.2e}")
        return None

    @property
    def state_feedback(self):
        """False: over a segment the command is the current plan's torque, a function of time."""
        return False

    def time_scale(self, t_start, t_end):
        # the torque is a polynomial of degree d - 1 on each mesh interval of the plan (a zero
        # order hold is constant over the segment)
        if self.hold == "zoh":
            return None
        spans = [p.interval for p in self._plans if p is not None]
        return min(spans) if spans else None

    def _command(self, times):
        b = self.cases
        times = np.asarray(times, dtype=float)  # a 0-d time: the plans' scalar fast path
        m = times.size
        M = np.zeros((b.n, m, 3))
        w_des = np.zeros((b.n, m, 3))
        w_dot = np.zeros((b.n, m, 3))
        for i, plan in enumerate(self._plans):
            if plan is None:
                continue
            _, w_des[i], w_dot[i], torque = plan.evaluate(times)
            if self.hold == "zoh":
                torque = np.broadcast_to(plan.torque(self._t_update), (m, 3))
            limit = b.cases[i].actuator
            M[i] = torque if limit is None else limit.saturate(torque)
        return M, w_des, w_dot

    def command(self, t, q, w):
        M, w_des, w_dot = self._command(float(t))
        return M[:, 0], w_des[:, 0], w_dot[:, 0]

    def feedforward(self, times):
        return self._command(times)
