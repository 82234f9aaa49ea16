"""Hermite-Simpson transcription of the minimum-torque slew: the independent cross-check.

Same problem, conventions and nondimensionalisation as :mod:`solvers.optimal_control.transcription_lgr`
(quaternions ``[x, y, z, w]`` scalar last, inertial to body, body rates in body axes,
``q_dot = 1/2 q (x) [omega, 0]``), but a different discretisation: separated Hermite-Simpson
on a uniform mesh of ``N`` segments, state and torque at the nodes and at the segment midpoints,
explicit dynamics ``dW/dtau = In^-1 (U - W x (In W + Hn))`` (the inverse scaled inertia is an
extra parameter), Simpson quadrature of the cost. Its cost converges as ``h^4``, so
:func:`solvers.optimal_control.optimum` uses two meshes and a Richardson extrapolation.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from .transcription_lgr import N_PARAMS, _qmul

__all__ = ["HSTranscription", "get_hs"]


@dataclasses.dataclass
class HSTranscription:
    """Built Hermite-Simpson NLP. Decision vector: states (7, 2N+1) then controls (3, 2N+1),
    column-major, at scaled times ``tau_i = i / (2N)`` (even i: nodes, odd i: midpoints)."""

    N: int
    solver: ca.Function
    lbg: np.ndarray
    ubg: np.ndarray

    def times(self) -> np.ndarray:
        return np.linspace(0.0, 1.0, 2 * self.N + 1)

    def pack(self, S, U) -> np.ndarray:
        return np.concatenate([np.asarray(S, float).ravel(order="F"),
                               np.asarray(U, float).ravel(order="F")])

    def unpack(self, x):
        n = 2 * self.N + 1
        x = np.asarray(x, dtype=float).ravel()
        return x[: 7 * n].reshape((7, n), order="F"), x[7 * n:].reshape((3, n), order="F")


def _build(N: int, ipopt_options: dict) -> HSTranscription:
    # One segment's defects and cost as an SX function, mapped over the mesh in an MX NLP.
    # This NLP is solved once per case (warm-started, a few iterations), so its build time
    # matters more than its evaluation speed, and mapping builds much faster than fully
    # expanding for the same J (measured by `slewbench bench`).
    n = 2 * N + 1
    h = 1.0 / N
    sa, sm, sb = (ca.SX.sym(name, 7) for name in ("sa", "sm", "sb"))
    ua, um, ub = (ca.SX.sym(name, 3) for name in ("ua", "um", "ub"))
    ps = ca.SX.sym("p", N_PARAMS + 9)
    In = ca.reshape(ps[0:9], 3, 3)
    Hn = ps[9:12]
    Inv = ca.reshape(ps[26:35], 3, 3)

    def f(s, u):
        q, W = s[0:4], s[4:7]
        return ca.vertcat(0.5 * _qmul(q, ca.vertcat(W, 0)),
                          ca.mtimes(Inv, u - ca.cross(W, ca.mtimes(In, W) + Hn)))

    Fa, Fm, Fb = f(sa, ua), f(sm, um), f(sb, ub)
    segment = ca.Function("hs_segment", [sa, sm, sb, ua, um, ub, ps], [
        ca.vertcat(sm - 0.5 * (sa + sb) - h / 8.0 * (Fa - Fb),
                   sb - sa - h / 6.0 * (Fa + 4 * Fm + Fb)),
        h / 6.0 * (ca.dot(ua, ua) + 4 * ca.dot(um, um) + ca.dot(ub, ub)),  # Eq 52
    ])

    x = ca.MX.sym("x", 10 * n)
    p = ca.MX.sym("p", N_PARAMS + 9)
    S = ca.reshape(x[: 7 * n], 7, n)
    U = ca.reshape(x[7 * n:], 3, n)
    a, m, b = list(range(0, 2 * N, 2)), list(range(1, 2 * N, 2)), list(range(2, 2 * N + 1, 2))
    defects, costs = segment.map(N, "serial")(S[:, a], S[:, m], S[:, b], U[:, a], U[:, m],
                                              U[:, b], ca.repmat(p, 1, N))
    q0, W0 = p[12:16], p[16:19]
    qTs, WT = p[19:23], p[23:26]
    rel = _qmul(ca.vertcat(-qTs[0:3], qTs[3]), S[0:4, -1])
    g = ca.vertcat(S[0:4, 0] - q0, S[4:7, 0] - W0, ca.vec(defects), rel[0:3],
                   S[4:7, -1] - WT, rel[3])
    lbg = np.zeros(g.shape[0])
    ubg = np.zeros(g.shape[0])
    ubg[-1] = np.inf  # scalar part of qTs^-1 q(T) >= 0 selects the sign
    solver = ca.nlpsol(f"hs_N{N}", "ipopt", {"x": x, "p": p, "f": ca.sum2(costs), "g": g},
                       {"print_time": False, "ipopt": dict(ipopt_options)})
    return HSTranscription(N, solver, lbg, ubg)


_CACHE: dict = {}


def get_hs(N: int, ipopt_options: dict) -> HSTranscription:
    """Hermite-Simpson NLP for ``(N, ipopt_options)``, built once and cached in-process."""
    key = (int(N), tuple(sorted(ipopt_options.items())))
    if key not in _CACHE:
        _CACHE[key] = _build(int(N), ipopt_options)
    return _CACHE[key]
