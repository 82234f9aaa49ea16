"""Hermite-Simpson transcription of the minimum-torque slew: the independent cross-check.

The same problem as :mod:`solvers.optimal_control.transcriptions.lgr`, from the same definition
(:mod:`solvers.optimal_control.problem`: quaternions ``[x, y, z, w]`` scalar last, inertial to
body, body rates in body axes, the same scaled variables and named parameters), but a different
discretisation: separated Hermite-Simpson on a uniform mesh of ``N`` segments, state and torque
at the nodes and at the segment midpoints, the explicit dynamics
:func:`solvers.optimal_control.problem.state_derivative` (``dW/dtau = In^-1 (U - W x (In W +
Hn))`` with the parameter ``inertia_inv``), Simpson quadrature of the cost. Its cost converges as ``h^4``, so
:mod:`solvers.optimal_control.certify` uses two meshes and a Richardson extrapolation.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from ..problem import (CONTROL_SIZE, N_PARAMETERS, STATE_SIZE, SlewParameters,
                       control_bound_rows, running_cost, state_derivative)
from .base import Transcription, assemble_constraints, nlp_ipopt_options

__all__ = ["HSTranscription", "get_hs"]


@dataclasses.dataclass
class HSTranscription(Transcription):
    """Built Hermite-Simpson NLP. Decision vector: states (7, 2N+1) then controls (3, 2N+1),
    column-major, at scaled times ``tau_i = i / (2N)`` (even i: nodes, odd i: midpoints).

    The state rows are the quaternion ``[x, y, z, w]`` (inertial to body, norm not
    constrained) and the scaled body rate ``W = T omega`` (rad, body axes); the controls are
    the scaled torque ``U = M T^2 / I_c`` (body axes), as in
    :mod:`solvers.optimal_control.transcriptions.lgr`. Built and cached by :func:`get_hs`.

    Attributes
    ----------
    N : int
        Mesh segments (uniform, each of length ``1 / N`` in scaled time).
    solver : casadi.Function
        The IPOPT ``nlpsol``: inputs ``x0`` (decision vector), ``p``, ``lbg``, ``ubg``, where
        ``p`` is the parameter vector of
        :func:`solvers.optimal_control.problem.scaled_parameters`; output ``f`` is the Simpson quadrature
        of the scaled cost ``integral_0^1 U.U dtau``.
    lbg, ubg : ndarray, shape (14 N + 14,)
        Bounds of the constraints: initial state (7), the Hermite interpolation and Simpson
        defects of each segment (14 per segment), vector part of ``qT_s^-1 (x) q(1)`` (3),
        terminal rate (3), all equalities (zero bounds), then the sign-selecting scalar part
        of ``qT_s^-1 (x) q(1)`` in ``[0, inf)``; for a bounded NLP, then the control bound at
        every control column (nodes and midpoints: the three torque components for a box,
        ``U.U`` for a norm bound), filled in per case by :meth:`constraint_bounds`.
    bound_kind : str or None
        ``None``, ``"box"`` or ``"norm"``.
    """

    N: int
    solver: ca.Function
    lbg: np.ndarray
    ubg: np.ndarray
    bound_kind: str | None = None

    @property
    def n_state_nodes(self) -> int:
        """State columns: the ``N + 1`` segment ends and the ``N`` midpoints, ``2 N + 1``."""
        return 2 * self.N + 1

    @property
    def n_controls(self) -> int:
        """Control columns, at the same times as the states: ``2 N + 1``."""
        return 2 * self.N + 1

    def times(self) -> np.ndarray:
        """Scaled times of the state and control columns.

        Returns
        -------
        ndarray, shape (2 N + 1,)
            ``tau_i = i / (2N)`` in [0, 1] (even ``i``: segment ends, odd ``i``: midpoints).
        """
        return np.linspace(0.0, 1.0, 2 * self.N + 1)


def _build(N: int, ipopt_options: dict, bound_kind: str | None = None,
           expanded: bool = False) -> HSTranscription:
    # One segment's defects and cost as an SX function, mapped over the mesh in an MX NLP.
    # For one case this NLP is solved once (warm-started, a few iterations), so its build time
    # matters more than its evaluation speed, and mapping builds much faster than fully
    # expanding for the same J (measured by `slewbench bench`). A family solves it once per
    # case and optimum with one build: there ``expanded`` (CasADi's ``expand``: the same graph
    # as SX) buys faster evaluation for a build paid once.
    n = 2 * N + 1
    h = 1.0 / N
    sa, sm, sb = (ca.SX.sym(name, STATE_SIZE) for name in ("sa", "sm", "sb"))
    ua, um, ub = (ca.SX.sym(name, CONTROL_SIZE) for name in ("ua", "um", "ub"))
    prm_s, ps = SlewParameters.symbolic(ca.SX)
    Fa, Fm, Fb = (state_derivative(sv, uv, prm_s) for sv, uv in ((sa, ua), (sm, um), (sb, ub)))
    segment = ca.Function("hs_segment", [sa, sm, sb, ua, um, ub, ps], [
        ca.vertcat(sm - 0.5 * (sa + sb) - h / 8.0 * (Fa - Fb),
                   sb - sa - h / 6.0 * (Fa + 4 * Fm + Fb)),
        h / 6.0 * (running_cost(ua) + 4 * running_cost(um) + running_cost(ub)),  # Eq 52
    ])

    x = ca.MX.sym("x", 10 * n)
    p = ca.MX.sym("p", N_PARAMETERS)
    S = ca.reshape(x[: 7 * n], 7, n)
    U = ca.reshape(x[7 * n:], 3, n)
    a, m, b = list(range(0, 2 * N, 2)), list(range(1, 2 * N, 2)), list(range(2, 2 * N + 1, 2))
    defects, costs = segment.map(N, "serial")(S[:, a], S[:, m], S[:, b], U[:, a], U[:, m],
                                              U[:, b], ca.repmat(p, 1, N))
    g, lbg, ubg, _ = assemble_constraints(
        S[:, 0], ca.vec(defects), S[:, -1], SlewParameters.from_vector(p),
        None if bound_kind is None else control_bound_rows(U, bound_kind))
    name = f"hs_N{N}{'_' + bound_kind if bound_kind else ''}{'_expanded' if expanded else ''}"
    solver = ca.nlpsol(name, "ipopt", {"x": x, "p": p, "f": ca.sum2(costs), "g": g},
                       {"print_time": False, "expand": bool(expanded),
                        "ipopt": nlp_ipopt_options(ipopt_options, bound_kind)})
    return HSTranscription(N, solver, lbg, ubg, bound_kind)


_CACHE: dict = {}


def get_hs(N: int, ipopt_options: dict, bound_kind: str | None = None,
           expanded: bool = False) -> HSTranscription:
    """Hermite-Simpson NLP for ``(N, ipopt_options)``, built once and cached in-process.

    The cache is keyed by ``N`` and the (hashable) IPOPT options and holds only compiled NLP
    structure, never case data; the case enters each solve through the parameters ``p``.

    Parameters
    ----------
    N : int
        Mesh segments.
    ipopt_options : dict
        IPOPT options baked into the solver (e.g.
        :meth:`solvers.optimal_control.options.OptimumOptions.ipopt_options`); the values must
        be hashable.
    bound_kind : str or None, optional
        ``"box"`` or ``"norm"``: add the control-bound rows (see :class:`HSTranscription`).
    expanded : bool, optional
        Expand the NLP graph to SX (slower to build, faster to evaluate): for solvers that
        solve the mesh many times, such as a family of cases. The same NLP either way.

    Returns
    -------
    HSTranscription
        The cached transcription, shared by every caller with the same key (do not modify it).
    """
    key = (int(N), tuple(sorted(ipopt_options.items())), bound_kind, bool(expanded))
    if key not in _CACHE:
        _CACHE[key] = _build(int(N), ipopt_options, bound_kind, bool(expanded))
    return _CACHE[key]
