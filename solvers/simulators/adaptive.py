"""The adaptive integrator of the reference simulator: :class:`AdaptiveIntegrator`.

The contract is :class:`~solvers.simulators.integrator.Integrator`'s and the loop
(:func:`solvers.simulators.loop.run_loop`) is shared with the batched simulator. The rigid body
(Eq 53, quaternion kinematics) is integrated with scipy's DOP853 separately over each segment
between a law's update times, so the integrator never steps across the discontinuities of a
sampled law. J_M (Eq 52) and Jr (Eq 64) are integrated as extra states, so they are as accurate
as the trajectory (the default tolerances give J_M to better than 1e-9 relative;
tests/test_simulate.py shows it by tightening them). The torque-free coasts (q(-dt) before the
start, T to T + dt after the end) use :func:`solvers.core.dynamics.propagate_torque_free`
(DOP853, rtol 1e-13).

With an actuator limit the law is driven through :class:`~solvers.simulators.actuated.ActuatedLaw`
(saturation is the loop's, not the law's). Saturation puts a kink in the right-hand side
wherever a command crosses its bound, where an 8th-order method loses its order; each
segment is therefore integrated in pieces that end exactly at the crossings (terminal events
on ``load_c - 1`` for every bound of every case), so no step spans a kink, the accuracy is
the tolerance's, and the ends of the saturated arcs (``saturated_fraction``) are located to
round-off. A limit that is never reached fires no event: the steps, and the results, are
bit-identical to those without a limit.

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally. Public metrics are in degrees, as in the paper.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..core.dynamics import angular_acceleration, propagate_torque_free, quat_derivative
from .integrator import Integrator, Segment

__all__ = ["AdaptiveIntegrator", "MAX_PIECES"]


class AdaptiveIntegrator(Integrator):
    """DOP853 per segment on the stacked state of the batch (one case: the reference).

    The contract (what ``coast`` and ``segment`` do, the law they see, saturation) is
    :class:`~solvers.simulators.integrator.Integrator`'s.

    With several cases the step size is common (error control over the stacked state).

    Parameters
    ----------
    rtol, atol : float
        DOP853 tolerances on the state ``[q, w, J_M, Jr]`` of each case.
    """

    #: the loop measures the law's CPU time per update here (one case per call: the reference)
    times_law = True

    def __init__(self, rtol, atol):
        super().__init__()
        self.rtol, self.atol = rtol, atol

    def coast(self, b, q, w, duration):
        """Torque-free motion of every case over ``duration`` (s; negative: backwards).

        Parameters
        ----------
        b : CaseBatch
            The cases.
        q, w : ndarray, shape (n, 4) and (n, 3)
            Initial attitudes and body rates.
        duration : float
            Coast time (s).

        Returns
        -------
        q_end, w_end : ndarray, shape (n, 4) and (n, 3)
        """
        out = [propagate_torque_free(q[i], w[i], b.inertia[i], b.momentum_bias[i], duration)
               for i in range(b.n)]
        return np.array([o[0] for o in out]), np.array([o[1] for o in out])

    def segment(self, b, law, t0, t1, q, w, alive, grid):
        """Integrate the closed loop of every case over ``[t0, t1]`` (see :class:`Segment`).

        Parameters
        ----------
        b : CaseBatch
            The cases.
        law : SlewLaw
            The law, updated at ``t0``.
        t0, t1 : float
            The segment (s).
        q, w : ndarray, shape (n, 4) and (n, 3)
            State at ``t0``.
        alive : ndarray of bool, shape (n,)
            Cases still running (the others get no torque).
        grid : ndarray, shape (g,)
            History nodes.

        Returns
        -------
        Segment
        """
        n = b.n
        counter = [0]
        mask = alive[:, None]

        def rhs(t, y):
            counter[0] += 1
            Y = y.reshape(n, 9)
            qs, ws = Y[:, :4], Y[:, 4:7]
            torque = np.where(mask, law.command(t, qs, ws)[0], 0.0)
            w_dot = angular_acceleration(b.inertia, b.inertia_inv, b.momentum_bias, ws, torque)
            # Eq 52 (J_M), Eq 64 (Jr)
            return np.concatenate([quat_derivative(qs, ws), w_dot,
                                   np.einsum("ij,ij->i", torque, torque)[:, None],
                                   np.sqrt(np.einsum("ij,ij->i", w_dot, w_dot))[:, None]],
                                  axis=1).ravel()

        y0 = np.concatenate([q, w, np.zeros((n, 2))], axis=1).ravel()
        saturated_time = None
        if law.limited:  # stop at every crossing of a bound
            pieces, saturated_time = self._saturating(b, law, rhs, t0, t1, y0, alive, grid)
        else:
            pieces = [solve_ivp(rhs, (t0, t1), y0, method="DOP853", rtol=self.rtol,
                                atol=self.atol, dense_output=True)]
        failed = [p for p in pieces if not p.success]
        end = pieces[-1].y[:, -1].reshape(n, 9)
        ok = np.full(n, not failed) & np.all(np.isfinite(end), axis=1)
        states = _dense(pieces, grid).reshape(len(grid), n, 9).transpose(1, 0, 2)  # (n, g, 9)
        q_grid, w_grid = states[..., :4], states[..., 4:7]
        if law.state_feedback:
            rows = [law.command(t, q_grid[:, j], w_grid[:, j]) for j, t in enumerate(grid)]
            M, w_des, w_dot_des = (None if rows[0][i] is None else
                                   np.stack([r[i] for r in rows], axis=1) for i in range(3))
        else:
            M, w_des, w_dot_des = law.feedforward(grid)
        message = (failed or pieces)[0].message
        return Segment(q=end[:, :4], w=end[:, 4:7], J_M=end[:, 7], Jr=end[:, 8],
                       q_grid=q_grid, w_grid=w_grid, M_grid=M,
                       w_des=w_des, w_dot_des=w_dot_des, ok=ok,
                       failure=f"integration failed: {message}", evaluations=counter[0],
                       saturated_time=saturated_time)

    def _saturating(self, b, law, rhs, t0, t1, y0, alive, grid):
        """DOP853 in pieces that end where a command crosses its bound (no step over a kink).

        Every bound ``c`` of every live case is an event ``load_c - 1`` (terminal; its
        direction the crossing that can come next, so a restart on a root does not find it
        again). Within a piece no case crosses a bound, so whether a case is saturated is
        decided at the piece's midpoint. Events see the ends of steps only: a bound on
        different sides at the midpoints of a piece's steps means an arc that began and ended
        within one step, and the piece is integrated again with steps no longer than the
        history spacing (an arc shorter than half a step can still pass unseen).

        Returns
        -------
        pieces : list of OdeResult
            The consecutive solutions covering ``[t0, t1]``.
        saturated_time : ndarray, shape (n,)
            Time (s) each case's command spent above its bound.
        """
        n = b.n
        cache = {}

        def loads(t, y):
            key = (t, y.tobytes())
            if cache.get("key") != key:
                Y = y.reshape(n, 9)
                cache["key"], cache["value"] = key, law.actuate(t, Y[:, :4], Y[:, 4:7])[3]
            return cache["value"]

        def event(i, c):
            def crossing(t, y):
                return loads(t, y)[i, c] - 1.0
            crossing.terminal = True
            return crossing

        watched = [(i, c) for i in np.flatnonzero(alive) for c in np.flatnonzero(
            law.constrained[i])]
        events = [event(i, c) for i, c in watched]
        max_step = (grid[1] - grid[0]) if len(grid) > 1 else (t1 - t0)
        saturated_time = np.zeros(n)
        pieces, t, y, fired = [], t0, y0, None
        while True:
            above = loads(t, y) > 1.0
            for k, (ev, (i, c)) in enumerate(zip(events, watched)):
                # after a crossing the function sits on zero: its side is the crossing's
                side = (ev.direction > 0) if k == fired else above[i, c]
                ev.direction = -1.0 if side else 1.0
            if len(pieces) >= MAX_PIECES:  # (never seen) endless crossings: finish plainly
                events = []
            sol = solve_ivp(rhs, (t, t1), y, method="DOP853", rtol=self.rtol, atol=self.atol,
                            dense_output=True, events=events or None)
            if events and self._missed_arc(sol, loads, watched):
                # a bound was crossed twice within one step (events see step ends only):
                # again with steps no longer than the history spacing
                sol = solve_ivp(rhs, (t, t1), y, method="DOP853", rtol=self.rtol,
                                atol=self.atol, dense_output=True, events=events,
                                max_step=max_step)
            pieces.append(sol)
            t_end = sol.t[-1]
            middle = law.margins(loads(0.5 * (t + t_end), sol.sol(0.5 * (t + t_end))))
            saturated_time += np.where(alive & (middle > 0.0), t_end - t, 0.0)
            if sol.status != 1 or t_end >= t1:  # the end of the segment, or a failure
                break
            fired = next((k for k, te in enumerate(sol.t_events) if len(te) and te[-1] == t_end),
                         None)
            t, y = t_end, sol.y[:, -1]
        return pieces, saturated_time

    @staticmethod
    def _missed_arc(sol, loads, watched):
        """Whether some bound is on different sides at the midpoints of the piece's steps."""
        if len(sol.t) < 3:
            return False
        mids = 0.5 * (sol.t[1:] + sol.t[:-1])
        states = sol.sol(mids).T
        sides = np.array([loads(t, y) > 1.0 for t, y in zip(mids, states)])  # (m, n, 4)
        rows, cols = zip(*watched)
        sides = sides[:, rows, cols]
        return bool(np.any(np.any(sides, axis=0) & ~np.all(sides, axis=0)))


#: Most pieces (saturation onsets and ends) the adaptive path integrates in one segment.
MAX_PIECES = 10000


def _dense(pieces, times):
    """The state at ``times`` from consecutive dense solutions, shape (len(times), size)."""
    if len(pieces) == 1:
        return pieces[0].sol(times).T
    starts = np.array([p.t[0] for p in pieces])
    which = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(pieces) - 1)
    out = np.empty((len(times), pieces[0].y.shape[0]))
    for k in np.unique(which):
        out[which == k] = pieces[k].sol(np.asarray(times)[which == k]).T
    return out
