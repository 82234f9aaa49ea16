"""The continuous solution of an LGR collocation NLP in physical units: a plan.

The continuous solution of an LGR collocation NLP (:mod:`.transcriptions.lgr`) in physical
units: per mesh interval, the state polynomial of degree ``d`` (quaternion and body rate)
and the torque polynomial of degree ``d - 1``, on a time window ``[t0, t0 + span]``. It is
made either from a decision vector (:meth:`CollocationPlan.from_solution`) or from a
solved :class:`~.optimum.OptimumResult` (:meth:`CollocationPlan.from_optimum`), whose
``trajectory`` samples the polynomials of the final mesh at ``10 d`` uniform points per
interval (:data:`.transcriptions.lgr.DENSE_SAMPLES_PER_NODE`): a polynomial of degree at
most ``d`` is recovered from those samples by least squares, exactly up to round-off for
the rate and the torque; the quaternion samples are normalised, so its polynomial is
recovered to the (tiny) variation of the collocation quaternion's norm within an
interval. This uses only the public ``trajectory`` and ``options["degree"]`` of the
result. The torque is right-continuous at mesh points (the interval to the right), as in
:meth:`.transcriptions.lgr.LGRTranscription.evaluate`.

It is what the planning laws (:mod:`solvers.planners`) follow, and what the receding-horizon
NLP (:mod:`.receding`) shifts from one update to the next.

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates and torques
in body axes; SI units (s, rad, rad/s, N m, kg m^2).
"""

from __future__ import annotations

import numpy as np

from .transcriptions.lgr import DENSE_SAMPLES_PER_NODE, lgr_layout

__all__ = ["CollocationPlan"]


def _horner(coeffs, k, s):
    """``sum_j coeffs[k, j] s^j`` per sample: coeffs (N, p, dim), k and s (m,) -> (m, dim)."""
    if k.size == 1:  # one time (an adaptive integrator's right-hand side): no gathers
        c = coeffs[int(k[0])]
        x = float(s[0])
        out = c[-1]
        for j in range(c.shape[0] - 2, -1, -1):
            out = out * x + c[j]
        return out[None, :]
    c = coeffs[k]  # (m, p, dim)
    out = c[:, -1]
    for j in range(c.shape[1] - 2, -1, -1):
        out = out * s[:, None] + c[:, j]
    return out


def _derivative(coeffs):
    """Monomial coefficients (ascending) of the derivative in the same local variable."""
    p = coeffs.shape[1]
    if p == 1:
        return np.zeros_like(coeffs)
    return coeffs[:, 1:] * np.arange(1, p)[None, :, None]


class CollocationPlan:
    """The collocation polynomials of a solution on ``[t0, t0 + span]`` (physical units).

    Parameters
    ----------
    t0 : float
        Start of the plan (s).
    span : float
        Its length (s); ``N`` uniform mesh intervals of ``span / N``.
    state_coeffs : ndarray, shape (N, d + 1, 7)
        Per interval, monomial coefficients (ascending) in the local time ``s`` in [0, 1] of
        the quaternion ``[x, y, z, w]`` (inertial to body, not normalised) and of the body
        rate (rad/s, body axes).
    control_coeffs : ndarray, shape (N, d, 3)
        Per interval, monomial coefficients of the torque (N m, body axes).

    Attributes
    ----------
    t0, span : float
        The window (s).
    N, degree : int
        Mesh intervals and collocation points per interval.
    """

    def __init__(self, t0, span, state_coeffs, control_coeffs):
        self.t0, self.span = float(t0), float(span)
        self.state_coeffs = np.asarray(state_coeffs, dtype=float)
        self.control_coeffs = np.asarray(control_coeffs, dtype=float)
        self.N = self.state_coeffs.shape[0]
        self.degree = self.control_coeffs.shape[1]
        self._h = self.span / self.N
        self._state_d = _derivative(self.state_coeffs)
        # q, w, w' (per unit local time) and M stacked: one Horner pass for all of them
        p = self.state_coeffs.shape[1]
        pad = np.zeros((self.N, 1, 3))
        self._all = np.concatenate(
            [self.state_coeffs, np.concatenate([self._state_d[:, :, 4:7], pad], axis=1),
             np.concatenate([self.control_coeffs, np.zeros((self.N, p - self.degree, 3))],
                            axis=1)], axis=2)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_solution(cls, tr, x, t0, span, inertia_scale) -> "CollocationPlan":
        """The plan of a decision vector of an LGR NLP whose scaled time spans ``span``.

        Parameters
        ----------
        tr : LGRTranscription
            The mesh of ``x``.
        x : array_like
            Decision vector (scaled variables, :mod:`.transcriptions.lgr`).
        t0 : float
            Physical time (s) of ``tau = 0``.
        span : float
            ``T_ref`` of the NLP (s): ``t = t0 + tau span``.
        inertia_scale : float
            ``I_c = trace(I) / 3`` (kg m^2).

        Returns
        -------
        CollocationPlan
        """
        S, U = tr.unpack(x)
        d, N = tr.degree, tr.N
        pts = np.concatenate([[0.0], tr.tau_colloc])
        starts = (np.arange(N) * d)[:, None]
        vals_S = S[:, starts + np.arange(d + 1)].transpose(1, 2, 0)  # (N, d + 1, 7)
        vals_U = U[:, starts + np.arange(d)].transpose(1, 2, 0)  # (N, d, 3)
        cs = np.linalg.solve(np.vander(pts, increasing=True)[None], vals_S)
        cu = np.linalg.solve(np.vander(tr.tau_colloc, increasing=True)[None], vals_U)
        cs[:, :, 4:7] /= span
        cu *= inertia_scale / span**2
        return cls(t0, span, cs, cu)

    @classmethod
    def from_optimum(cls, result) -> "CollocationPlan":
        """The collocation polynomials of a solved optimum, from its dense trajectory.

        Parameters
        ----------
        result : OptimumResult
            A result with a trajectory (``status`` certified or unconverged): ``t`` is
            ``10 N d + 1`` uniform times on [0, T] of the final mesh (``d`` =
            ``result.options["degree"]``).

        Returns
        -------
        CollocationPlan
            On ``[0, T]``.

        Raises
        ------
        ValueError
            If the trajectory is missing or its length is not ``10 N d + 1``.
        """
        traj = result.trajectory or {}
        if "t" not in traj:
            raise ValueError(f"the optimum ({result.status}) has no trajectory")
        d = int(result.options["degree"])
        t = np.asarray(traj["t"], dtype=float)
        m = DENSE_SAMPLES_PER_NODE * d
        N, rest = divmod(t.size - 1, m)
        if rest or N < 1:
            raise ValueError(f"an optimum's trajectory has 10 N d + 1 samples, got {t.size} "
                             f"for d = {d}")
        state = np.concatenate([np.asarray(traj["q"], float), np.asarray(traj["w"], float)],
                               axis=1)
        M = np.asarray(traj["M"], dtype=float)
        # each sample belongs to the interval that evaluated it (LGRTranscription.evaluate on
        # uniform scaled times): the torque is right-continuous, but round-off in tau / h can
        # give a mesh point's sample to the interval on its left, so membership and local
        # time are recomputed exactly as there
        tau = np.linspace(0.0, 1.0, t.size)
        u = tau * N
        k_of = np.minimum((tau / (1.0 / N)).astype(int), N - 1)
        s_of = tau / (1.0 / N) - k_of
        cs = np.empty((N, d + 1, 7))
        cu = np.empty((N, d, 3))
        for k in range(N):
            mine = k_of == k
            s = s_of[mine]
            cu[k] = np.linalg.lstsq(np.vander(s, d, increasing=True), M[mine], rcond=None)[0]
            # the state is continuous: both ends of the interval belong to its polynomial
            both = (u >= k - 1e-9) & (u <= k + 1 + 1e-9)
            cs[k] = np.linalg.lstsq(np.vander(u[both] - k, d + 1, increasing=True),
                                    state[both], rcond=None)[0]
        return cls(0.0, float(t[-1]), cs, cu)

    @classmethod
    def from_final_solution(cls, result) -> "CollocationPlan":
        """The collocation polynomials of a solved optimum, from its final decision vector.

        The polynomials through the collocation nodes themselves
        (:attr:`~.result.OptimumResult.final_solution`, :meth:`from_solution`), not a fit to
        the dense trajectory: the quaternion polynomial is the collocation's own (not
        normalised), where :meth:`from_optimum` fits the normalised samples.

        Parameters
        ----------
        result : OptimumResult
            A result solved in this process (``final_solution`` is not None).

        Returns
        -------
        CollocationPlan
            On ``[0, T]``.
        """
        final = result.final_solution
        if final is None:
            raise ValueError(f"the optimum ({result.status}) has no final solution")
        scale = final["scale"]
        return cls.from_solution(lgr_layout(final["N"], final["degree"]), final["x"], 0.0,
                                 scale.time, scale.inertia)

    # ------------------------------------------------------------------ evaluation
    def _locate(self, t):
        if np.ndim(t) == 0:
            u = (min(max(float(t), self.t0), self.t0 + self.span) - self.t0) / self._h
            k = min(int(u), self.N - 1)
            return np.array([k]), np.array([u - k])
        u = (np.clip(np.asarray(t, dtype=float).ravel(), self.t0, self.t0 + self.span)
             - self.t0) / self._h
        k = np.minimum(u.astype(int), self.N - 1)
        return k, u - k

    def mesh_times(self) -> np.ndarray:
        """The mesh points of the plan.

        Returns
        -------
        ndarray, shape (N + 1,)
            ``t0 + k span / N``, ``k = 0 .. N`` (s).
        """
        return self.t0 + self._h * np.arange(self.N + 1)

    @property
    def interval(self) -> float:
        """Length of a mesh interval (s)."""
        return self._h

    def evaluate(self, t):
        """Everything of the plan at ``t`` in one pass over the polynomials.

        Parameters
        ----------
        t : float or array_like, shape (m,)
            Times (s), clipped to the window.

        Returns
        -------
        q : ndarray, shape (m, 4)
            Attitude ``[x, y, z, w]`` (inertial to body), normalised.
        w : ndarray, shape (m, 3)
            Body rate (rad/s, body axes).
        w_dot : ndarray, shape (m, 3)
            Time derivative of the rate polynomial (rad/s^2, body axes).
        M : ndarray, shape (m, 3)
            Torque (N m, body axes), right-continuous at mesh points.
        """
        k, s = self._locate(t)
        out = _horner(self._all, k, s)
        q = out[:, 0:4]
        return (q / np.linalg.norm(q, axis=1, keepdims=True), out[:, 4:7],
                out[:, 7:10] / self._h, out[:, 10:13])

    def state(self, t) -> np.ndarray:
        """The state polynomials at ``t``: quaternion (not normalised) and body rate.

        Parameters
        ----------
        t : float or array_like, shape (m,)
            Times (s), clipped to the window.

        Returns
        -------
        ndarray, shape (m, 7)
            ``[q (4), w (3) rad/s]``.
        """
        k, s = self._locate(t)
        return _horner(self.state_coeffs, k, s)

    def attitude(self, t) -> np.ndarray:
        """Normalised attitude of the plan.

        Parameters
        ----------
        t : float or array_like, shape (m,)
            Times (s), clipped to the window.

        Returns
        -------
        ndarray, shape (m, 4)
            ``[x, y, z, w]``, inertial to body.
        """
        q = self.state(t)[:, :4]
        return q / np.linalg.norm(q, axis=1, keepdims=True)

    def rate(self, t) -> np.ndarray:
        """Body rate of the plan.

        Parameters
        ----------
        t : float or array_like, shape (m,)
            Times (s), clipped to the window.

        Returns
        -------
        ndarray, shape (m, 3)
            rad/s, body axes.
        """
        return self.state(t)[:, 4:7]

    def rate_derivative(self, t) -> np.ndarray:
        """Time derivative of the plan's rate polynomial.

        Parameters
        ----------
        t : float or array_like, shape (m,)
            Times (s), clipped to the window.

        Returns
        -------
        ndarray, shape (m, 3)
            rad/s^2, body axes.
        """
        k, s = self._locate(t)
        return _horner(self._state_d[:, :, 4:7], k, s) / self._h

    def torque(self, t) -> np.ndarray:
        """Torque polynomial of the plan (right-continuous at mesh points).

        Parameters
        ----------
        t : float or array_like, shape (m,)
            Times (s), clipped to the window.

        Returns
        -------
        ndarray, shape (m, 3)
            N m, body axes.
        """
        k, s = self._locate(t)
        return _horner(self.control_coeffs, k, s)
