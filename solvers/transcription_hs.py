"""Hermite-Simpson transcription of the minimum-torque slew: the independent cross-check.

Same problem, conventions and nondimensionalisation as :mod:`solvers.transcription_lgr`
(quaternions ``[x, y, z, w]`` scalar last, inertial to body, body rates in body axes,
``q_dot = 1/2 q (x) [omega, 0]``), but a different discretisation: separated Hermite-Simpson
on a uniform mesh of ``N`` segments, state and torque at the nodes and at the segment midpoints,
explicit dynamics ``dW/dtau = In^-1 (U - W x (In W + Hn))`` (the inverse scaled inertia is an
extra parameter), Simpson quadrature of the cost. Its cost converges as ``h^4``, so
:func:`solvers.optimum` uses two meshes and a Richardson extrapolation.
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
    n = 2 * N + 1
    x = ca.SX.sym("x", 10 * n)
    p = ca.SX.sym("p", N_PARAMS + 9)
    In = ca.reshape(p[0:9], 3, 3)
    Hn = p[9:12]
    q0, W0 = p[12:16], p[16:19]
    qTs, WT = p[19:23], p[23:26]
    Inv = ca.reshape(p[26:35], 3, 3)
    S = ca.reshape(x[: 7 * n], 7, n)
    U = ca.reshape(x[7 * n:], 3, n)
    h = 1.0 / N

    def f(s, u):
        q, W = s[0:4], s[4:7]
        return ca.vertcat(0.5 * _qmul(q, ca.vertcat(W, 0)),
                          ca.mtimes(Inv, u - ca.cross(W, ca.mtimes(In, W) + Hn)))

    g = [S[0:4, 0] - q0, S[4:7, 0] - W0]
    J = 0
    F = [f(S[:, i], U[:, i]) for i in range(n)]
    for k in range(N):
        a, m, b = 2 * k, 2 * k + 1, 2 * k + 2
        g.append(S[:, m] - 0.5 * (S[:, a] + S[:, b]) - h / 8.0 * (F[a] - F[b]))
        g.append(S[:, b] - S[:, a] - h / 6.0 * (F[a] + 4 * F[m] + F[b]))
        J = J + h / 6.0 * (ca.dot(U[:, a], U[:, a]) + 4 * ca.dot(U[:, m], U[:, m])
                           + ca.dot(U[:, b], U[:, b]))
    rel = _qmul(ca.vertcat(-qTs[0:3], qTs[3]), S[0:4, -1])
    g += [rel[0:3], S[4:7, -1] - WT]
    g = ca.vertcat(*g)
    lbg = np.zeros(g.shape[0] + 1)
    ubg = np.zeros(g.shape[0] + 1)
    ubg[-1] = np.inf
    g = ca.vertcat(g, rel[3])
    solver = ca.nlpsol(f"hs_N{N}", "ipopt", {"x": x, "p": p, "f": J, "g": g},
                       {"print_time": False, "ipopt": dict(ipopt_options)})
    return HSTranscription(N, solver, lbg, ubg)


_CACHE: dict = {}


def get_hs(N: int, ipopt_options: dict) -> HSTranscription:
    """Hermite-Simpson NLP for ``(N, ipopt_options)``, built once and cached in-process."""
    key = (int(N), tuple(sorted(ipopt_options.items())))
    if key not in _CACHE:
        _CACHE[key] = _build(int(N), ipopt_options)
    return _CACHE[key]
