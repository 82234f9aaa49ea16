"""The slew as an optimal-control problem (:class:`SlewProblem`), built once from a case: the
rockit model, the problem kept apart from the method that transcribes it.

The scaled parameters, the scale and the control bound it holds are defined in
:mod:`.problem`; the transcriptions that solve it are in :mod:`.transcriptions`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .problem import ControlBound, Scale, SlewParameters, scaled_parameters

__all__ = ["SlewProblem", "as_problem"]


@dataclasses.dataclass(frozen=True)
class SlewProblem:
    """One slew as an optimal-control problem, built once from a case: what every consumer
    (the optimum, its bounded variant, the minimum time, the sensitivities, the receding
    re-solves) starts from.

    The dynamics, boundary conditions, objective and path constraints are those of this
    module (:func:`dynamics_function`, :func:`initial_conditions`, :func:`terminal_conditions`,
    :func:`running_cost`, :func:`control_bound_rows`); a :class:`SlewProblem` holds the case's
    data for them: the target, the scale of the scaled variables, the scaled control bound,
    and which problem it is (fixed or free final time, minimum torque or minimum time).

    Attributes
    ----------
    case : Case
        The slew (body, ``q0``, ``w0``, duration, actuator).
    qT : ndarray, shape (4,)
        Target attitude ``[x, y, z, w]`` (unit, inertial to body); the reference of a target
        sign ``+-1``.
    wT : ndarray, shape (3,)
        Target body rate (rad/s, body axes).
    scale : Scale
        ``I_c`` and the reference time ``T_ref`` (the duration of a fixed-time problem, a
        guess of the minimum time of a free-time one).
    bound : ControlBound or None
        The scaled control bound of ``case.actuator``.
    objective : str
        ``"min_torque"`` (``integral M.M dt``) or ``"min_time"``.
    free_time : bool
        Whether the final time is a decision variable (``T = s T_ref``).
    """

    case: Any
    qT: np.ndarray
    wT: np.ndarray
    scale: Scale
    bound: ControlBound | None
    objective: str = "min_torque"
    free_time: bool = False

    @classmethod
    def from_case(cls, case, terminal=None) -> "SlewProblem":
        """The fixed-time minimum-torque problem of a case (Eq 52, 53).

        Parameters
        ----------
        case : Case
        terminal : (qT, wT), optional
            Overrides the case's target (quaternion ``[x, y, z, w]`` inertial to body,
            normalised here; body rate rad/s), e.g. the state a law actually reached.

        Returns
        -------
        SlewProblem
        """
        qT, wT = (case.qT, case.wT) if terminal is None else terminal
        qT = np.asarray(qT, float) / np.linalg.norm(qT)
        wT = np.asarray(wT, float)
        scale = Scale.of(case.inertia, case.duration)
        return cls(case, qT, wT, scale,
                   ControlBound.from_actuator(getattr(case, "actuator", None), scale))

    @classmethod
    def minimum_time(cls, case, reference_time, q_target) -> "SlewProblem":
        """The free-time minimum-time problem of a case under its actuator limit.

        Parameters
        ----------
        case : Case
            With an actuator limit.
        reference_time : float
            ``T_ref`` (s), a guess of the minimum time.
        q_target : array_like, shape (4,)
            The signed target attitude ``[x, y, z, w]`` (inertial to body), taken as given.

        Returns
        -------
        SlewProblem
        """
        scale = Scale.of(case.inertia, reference_time)
        return cls(case, np.asarray(q_target, dtype=float), np.asarray(case.wT, dtype=float),
                   scale, ControlBound.from_actuator(case.actuator, scale), "min_time", True)

    @property
    def duration(self) -> float:
        """The case's duration T (s)."""
        return self.case.duration

    @property
    def bound_kind(self) -> str | None:
        """``None``, ``"box"`` or ``"norm"``: the control-bound variant of the NLPs."""
        return None if self.bound is None else self.bound.kind

    @property
    def cost_floor(self) -> float:
        """The cost floor of relative cost figures (:func:`solvers.core.gap.cost_floor`)."""
        from ..core.gap import cost_floor

        return cost_floor(self.case.inertia, self.case.duration)

    def horizon_parameters(self, t, q, w, qT_signed):
        """NLP parameters and scale of the receding problem from ``(q, w)`` at ``t`` to the
        target at T (the same problem over the horizon ``T - t``, :mod:`.receding`).

        Parameters
        ----------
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
            :func:`scaled_parameters` with ``T_ref = T - t``.
        scale : Scale
            ``I_c`` and ``T_ref``.
        """
        c = self.case
        horizon = self.duration - float(t)
        p, ic = scaled_parameters(c.inertia, c.momentum_bias, horizon, q, w, qT_signed,
                                  self.wT)
        return p, Scale(ic, horizon)

    def parameters(self, sign: int) -> np.ndarray:
        """The NLP parameters towards the target ``sign * qT`` (:func:`scaled_parameters`).

        Parameters
        ----------
        sign : int
            +1 or -1.

        Returns
        -------
        ndarray, shape (N_PARAMETERS,)
        """
        c = self.case
        if self.free_time:
            params, _ = SlewParameters.scaled(c.inertia, c.momentum_bias, self.scale.time,
                                              c.q0, c.w0, sign * self.qT, self.wT)
            return params.vector()
        return scaled_parameters(c.inertia, c.momentum_bias, self.case.duration, c.q0, c.w0,
                                 sign * self.qT, self.wT)[0]


def as_problem(problem) -> SlewProblem:
    """The :class:`~.slew_problem.SlewProblem` of a problem or a case.

    Parameters
    ----------
    problem : SlewProblem or Case

    Returns
    -------
    SlewProblem
        ``problem`` itself, or :meth:`SlewProblem.from_case` of a case.
    """
    return problem if isinstance(problem, SlewProblem) else SlewProblem.from_case(problem)
