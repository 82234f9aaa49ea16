"""The slew optimal-control problem, defined once: model, boundary conditions, objective, bounds.

Every transcription of slewbench (Legendre-Gauss-Radau collocation,
:mod:`solvers.optimal_control.transcriptions.lgr`; Hermite-Simpson,
:mod:`solvers.optimal_control.transcriptions.hermite_simpson`; the ``casadi.Opti`` performance baseline,
:mod:`benchmark.optimum_baseline`; the minimum-time problem) builds its NLP from the functions of
this module and from nothing else: the rigid-body model, the boundary conditions, the objective
and the control bounds exist here only. The functions take and return CasADi expressions of any
kind (``SX``, ``MX`` or ``DM``), so a transcription chooses how its graph is built.

Conventions
-----------
Quaternions ``[x, y, z, w]``, scalar last, inertial to body; Hamilton product. Body rate
``omega`` and torque ``M`` in body axes. The physical problem (paper Eqs 52, 53)::

    q_dot = 1/2 q (x) [omega, 0],    I omega_dot + omega x (I omega + h) = M,
    q(0) = q0, omega(0) = w0,  q(T) = +-qT (one attitude, two quaternions),  omega(T) = wT,
    min J = integral_0^T M.M dt,     optionally |M| <= m  or  |M_i| <= b_i.

Scaled variables
----------------
One NLP serves every case and IPOPT sees O(1) numbers: with a *reference time* ``T_ref`` (the
slew time T of a fixed-time problem) and the inertia scale ``I_c = trace(I) / 3``,

* time ``tau = t / T`` in [0, 1], where the slew time is ``T = s T_ref`` (``s`` the
  *time-scale multiplier*, 1 for a fixed-time problem, a decision variable for a free one);
* state ``S = [q; W]`` with ``W = T_ref omega`` (rad per reference time);
* control ``U = M T_ref^2 / I_c``; parameters ``In = I / I_c``, ``Hn = h T_ref / I_c``,
  ``W0 = T_ref w0``, ``WT = T_ref wT``.

Then (:func:`state_derivative`, :func:`dynamics_residual`)::

    dq/dtau = s 1/2 q (x) [W, 0],        In dW/dtau = s (U - W x (In W + Hn)),

and the cost is ``J = I_c^2 / T_ref^3 * s * integral_0^1 U.U dtau`` (:func:`running_cost`,
:attr:`Scale.cost`). With ``s = 1`` this is the fixed-time problem of the transcriptions.

Parameters by name
------------------
The case enters an NLP only through the parameter vector ``p`` (:data:`PARAMETER_LAYOUT`), so a
transcription is built once per mesh and reused for every case. :class:`SlewParameters` names
its fields numerically and symbolically: ``SlewParameters.from_vector(p).q0`` is the scaled
initial attitude whether ``p`` is an array or a CasADi symbol.

Boundary conditions
-------------------
The quaternion is a 4-component state whose norm the NLP leaves free (the exact kinematics keep
it, collocation keeps it to the discretisation error). The terminal attitude is therefore the
*vector part* of ``qT_s^-1 (x) q(T)`` = 0 (three equations that fix the attitude and leave the
norm free) plus the inequality "scalar part >= 0" that selects the sign: ``qT_s`` is ``+qT`` or
``-qT``, two distinct local problems (reaching ``-qT`` is one more half-turn in quaternion space).

Control bounds
--------------
A :class:`solvers.core.actuator.ActuatorLimit` becomes a :class:`ControlBound` in the scaled
control: a box ``-b_i T_ref^2 / I_c <= U_i <= b_i T_ref^2 / I_c`` (three rows per point) or a
norm bound ``U.U <= (m T_ref^2 / I_c)^2`` (one row per point, :func:`norm_bound_constraint`).
A transcription chooses the points where it holds them (the LGR one: wherever the reported
torque is sampled, not only at the collocation points, since a torque polynomial bounded at its
nodes can exceed the bound between them), builds the rows there with
:func:`control_bound_rows` and fills their limits per case with :func:`with_bound_rows`, so
the NLP is built once per bound kind.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import casadi as ca
import numpy as np

# the model's expressions (CasADi) are defined in .model and named here too: the problem's one
# place for transcriptions to import from
from .model import (CONTROL_SIZE, STATE_SIZE, control_bound_rows, dynamics_residual,
                    euler_residual, initial_conditions, kinematics, norm_bound_constraint,
                    quat_product, rate_derivative, running_cost, state_derivative,
                    terminal_conditions)

__all__ = ["STATE_SIZE", "CONTROL_SIZE", "PARAMETER_LAYOUT", "N_PARAMETERS", "SlewParameters",
           "Scale", "ControlBound", "quat_product", "kinematics", "euler_residual",
           "rate_derivative", "state_derivative", "dynamics_residual", "dynamics_function",
           "initial_conditions", "terminal_conditions", "running_cost",
           "norm_bound_constraint", "control_bound_rows", "scaled_parameters",
           "with_bound_rows"]


#: ``(name, shape)`` of each field of the parameter vector, in order. Matrices are stored
#: column-major (they are symmetric, so either order reads the same). ``inertia_inv`` is derived
#: (the inverse of ``inertia``), there so that explicit dynamics need no symbolic inverse.
PARAMETER_LAYOUT = (("inertia", (3, 3)), ("bias", (3,)), ("q0", (4,)), ("w0", (3,)),
                    ("qT", (4,)), ("wT", (3,)), ("inertia_inv", (3, 3)))


def _layout_slices():
    out, start = {}, 0
    for name, shape in PARAMETER_LAYOUT:
        size = int(np.prod(shape))
        out[name] = (slice(start, start + size), shape)
        start += size
    return out, start


_SLICES, N_PARAMETERS = _layout_slices()


@dataclasses.dataclass(frozen=True)
class SlewParameters:
    """The scaled parameters of one slew, by name (numbers or CasADi expressions).

    Attributes
    ----------
    inertia : (3, 3)
        ``In = I / I_c`` (body axes).
    bias : (3,)
        ``Hn = h T_ref / I_c`` (body axes).
    q0 : (4,)
        Initial attitude ``[x, y, z, w]``, inertial to body (used as given, not normalised).
    w0 : (3,)
        ``W0 = T_ref w0`` (body axes).
    qT : (4,)
        Target attitude ``[x, y, z, w]``, inertial to body, with the sign the NLP must reach.
    wT : (3,)
        ``WT = T_ref wT`` (body axes).
    inertia_inv : (3, 3)
        ``In^-1``.
    """

    inertia: Any
    bias: Any
    q0: Any
    w0: Any
    qT: Any
    wT: Any
    inertia_inv: Any

    @classmethod
    def from_vector(cls, p) -> "SlewParameters":
        """Name the fields of a parameter vector (:data:`PARAMETER_LAYOUT`).

        Parameters
        ----------
        p : ndarray or casadi.SX / MX / DM, shape (N_PARAMETERS,)
            The parameter vector.

        Returns
        -------
        SlewParameters
            Slices of ``p`` (NumPy arrays for an array, CasADi expressions for a CasADi
            ``p``); matrices reshaped to 3 x 3.
        """
        symbolic = isinstance(p, (ca.SX, ca.MX, ca.DM))
        if not symbolic:
            p = np.asarray(p, dtype=float).ravel()
        if p.shape[0] != N_PARAMETERS:
            raise ValueError(f"a slew parameter vector has {N_PARAMETERS} entries, got "
                             f"{p.shape[0]}")
        fields = {}
        for name, (sl, shape) in _SLICES.items():
            block = p[sl]
            if len(shape) == 2:
                block = ca.reshape(block, 3, 3) if symbolic else block.reshape(3, 3, order="F")
            fields[name] = block
        return cls(**fields)

    @classmethod
    def symbolic(cls, sym=ca.SX, name: str = "p"):
        """A symbolic parameter vector and its named fields.

        Parameters
        ----------
        sym : casadi.SX or casadi.MX, optional
            The symbol type.
        name : str, optional
            Name of the symbol.

        Returns
        -------
        params : SlewParameters
            The named fields (expressions in ``p``).
        p : casadi.SX or casadi.MX, shape (N_PARAMETERS, 1)
            The parameter symbol (the ``p`` of an ``nlpsol``).
        """
        p = sym.sym(name, N_PARAMETERS)
        return cls.from_vector(p), p

    @classmethod
    def scaled(cls, inertia, bias, reference_time, q0, w0, qT_signed, wT):
        """The scaled parameters of a physical slew, and their scale.

        Parameters
        ----------
        inertia : array_like, shape (3, 3)
            Inertia ``I`` (kg m^2, body axes).
        bias : array_like, shape (3,)
            Momentum bias ``h`` (N m s, body axes).
        reference_time : float
            ``T_ref`` (s): the slew time of a fixed-time problem.
        q0, qT_signed : array_like, shape (4,)
            Initial and (signed) target attitudes ``[x, y, z, w]``, inertial to body.
        w0, wT : array_like, shape (3,)
            Initial and target body rates (rad/s, body axes).

        Returns
        -------
        params : SlewParameters
            NumPy fields in the scaled variables of the module docstring.
        scale : Scale
            ``I_c`` and ``T_ref``.
        """
        inertia = np.asarray(inertia, dtype=float)
        scale = Scale.of(inertia, reference_time)
        ic, T = scale.inertia, scale.time
        In = inertia / ic
        params = cls(In, np.asarray(bias, dtype=float) * T / ic, np.asarray(q0, dtype=float),
                     np.asarray(w0, dtype=float) * T, np.asarray(qT_signed, dtype=float),
                     np.asarray(wT, dtype=float) * T, np.linalg.inv(In))
        return params, scale

    def vector(self) -> np.ndarray:
        """The parameter vector of numeric fields (the inverse of :meth:`from_vector`).

        Returns
        -------
        ndarray, shape (N_PARAMETERS,)
            The fields in the order of :data:`PARAMETER_LAYOUT`, matrices column-major.
        """
        return np.concatenate([np.asarray(getattr(self, name), dtype=float).ravel(order="F")
                               for name, _ in PARAMETER_LAYOUT])


@dataclasses.dataclass(frozen=True)
class Scale:
    """The scales between physical and scaled variables.

    Attributes
    ----------
    inertia : float
        ``I_c = trace(I) / 3`` (kg m^2).
    time : float
        The reference time ``T_ref`` (s).
    """

    inertia: float
    time: float

    @classmethod
    def of(cls, inertia, reference_time) -> "Scale":
        """The scale of a body and a reference time.

        Parameters
        ----------
        inertia : array_like, shape (3, 3)
            Inertia ``I`` (kg m^2, body axes).
        reference_time : float
            ``T_ref`` (s).

        Returns
        -------
        Scale
            ``I_c = trace(I) / 3`` and ``T_ref``.
        """
        return cls(float(np.trace(np.asarray(inertia, dtype=float)) / 3.0), float(reference_time))

    @property
    def cost(self) -> float:
        """``I_c^2 / T_ref^3`` (N^2 m^2 s): ``J`` of a fixed-time problem per unit
        ``integral_0^1 U.U dtau``."""
        return self.inertia**2 / self.time**3

    @property
    def torque(self) -> float:
        """``I_c / T_ref^2`` (N m): the torque of ``U = 1``, ``M = torque * U``."""
        return self.inertia / self.time**2

    @property
    def rate(self) -> float:
        """``1 / T_ref`` (1/s): the body rate of ``W = 1``, ``omega = rate * W``."""
        return 1.0 / self.time


@dataclasses.dataclass(frozen=True)
class ControlBound:
    """An actuator limit in the scaled control ``U = M T_ref^2 / I_c``.

    Attributes
    ----------
    kind : str
        ``"norm"`` (``|U| <= norm``) or ``"box"`` (``|U_i| <= box[i]``).
    norm : float
        Scaled norm bound; ``inf`` for a box.
    box : tuple of float
        Scaled per-axis bounds (body axes); ``inf`` for a norm bound.
    """

    kind: str
    norm: float
    box: tuple

    @classmethod
    def from_actuator(cls, limit, scale: Scale) -> "ControlBound | None":
        """The scaled bound of an actuator limit (None for no limit).

        Parameters
        ----------
        limit : solvers.core.actuator.ActuatorLimit or None
            The physical bound (N m, body axes).
        scale : Scale
            The problem's scales.

        Returns
        -------
        ControlBound or None
        """
        if limit is None:
            return None
        f = 1.0 / scale.torque
        return cls(limit.kind, limit.norm_bound * f, tuple(b * f for b in limit.box_bound))

    def row_limits(self, n_rows: int):
        """``(lower, upper)`` of ``n_rows`` consecutive bound rows of an NLP.

        A box bound's rows are the torque components, three per point (body axes in order);
        a norm bound's rows are :func:`norm_bound_constraint`, one per point.

        Parameters
        ----------
        n_rows : int
            Number of rows (a multiple of 3 for a box).

        Returns
        -------
        lower, upper : ndarray, shape (n_rows,)
        """
        if self.kind == "box":
            b = np.tile(np.asarray(self.box, dtype=float), n_rows // 3)
            return -b, b
        return np.full(n_rows, -np.inf), np.full(n_rows, self.norm**2)

    def utilisation(self, U) -> np.ndarray:
        """How much of the bound each control uses: ``|U| / norm`` or ``max_i |U_i| / box_i``.

        Parameters
        ----------
        U : array_like, shape (3, n) or (n, 3) when ``n != 3``
            Controls, one column per time (scaled, or physical with a bound in the same unit).

        Returns
        -------
        ndarray, shape (n,)
            1 on the bound, above 1 outside it.
        """
        U = np.asarray(U, dtype=float)
        if U.shape[0] != 3:
            U = U.T
        if self.kind == "norm":
            return np.linalg.norm(U, axis=0) / self.norm
        return np.max(np.abs(U) / np.asarray(self.box, dtype=float)[:, None], axis=0)


def with_bound_rows(lbg, ubg, n_base: int, nlp_bound_kind, bound: "ControlBound | None"):
    """Copies of an NLP's constraint bounds with its control-bound rows (every row after the
    first ``n_base``) set for a case's bound (:meth:`ControlBound.row_limits`).

    Parameters
    ----------
    lbg, ubg : ndarray
        The NLP's constraint bounds.
    n_base : int
        Its rows before the control-bound rows (dynamics, boundary conditions, sign).
    nlp_bound_kind : str or None
        The bound kind the NLP was built for.
    bound : ControlBound or None
        The case's scaled bound; its kind must be ``nlp_bound_kind``.

    Returns
    -------
    lbg, ubg : ndarray
    """
    kind = None if bound is None else bound.kind
    if kind != nlp_bound_kind:
        raise ValueError(f"this NLP has bound kind {nlp_bound_kind!r}, the case {kind!r}")
    lbg, ubg = np.array(lbg, dtype=float), np.array(ubg, dtype=float)
    n_rows = lbg.size - int(n_base)
    if bound is not None and n_rows:
        lbg[-n_rows:], ubg[-n_rows:] = bound.row_limits(n_rows)
    return lbg, ubg


_FUNCTIONS: dict = {}


def dynamics_function(form: str = "explicit", free_time: bool = False) -> ca.Function:
    """The scaled dynamics as one CasADi function (SX, built once per process).

    Parameters
    ----------
    form : {"explicit", "implicit"}, optional
        ``"explicit"``: ``(S, U, p[, s]) -> dS/dtau`` (:func:`state_derivative`);
        ``"implicit"``: ``(S, dS, U, p[, s]) -> residual`` (:func:`dynamics_residual`).
    free_time : bool, optional
        Add the time-scale multiplier ``s = T / T_ref`` as the last input (for a free final
        time: ``T = s T_ref`` a decision variable, the state and control scaled by ``T_ref``).

    Returns
    -------
    casadi.Function
        Inputs ``S`` (7), [``dS`` (7),] ``U`` (3), ``p`` (:data:`N_PARAMETERS`)[, ``s``
        (1)]; output (7).
    """
    key = (form, bool(free_time))
    if key not in _FUNCTIONS:
        S, dS, U = ca.SX.sym("S", STATE_SIZE), ca.SX.sym("dS", STATE_SIZE), ca.SX.sym("U", 3)
        params, p = SlewParameters.symbolic()
        s = ca.SX.sym("s") if free_time else None
        extra = [s] if free_time else []
        if form == "explicit":
            out = state_derivative(S, U, params, s)
            inputs, names = [S, U, p] + extra, ["S", "U", "p"]
        elif form == "implicit":
            out = dynamics_residual(S, dS, U, params, s)
            inputs, names = [S, dS, U, p] + extra, ["S", "dS", "U", "p"]
        else:
            raise ValueError(f"form must be 'explicit' or 'implicit', got {form!r}")
        _FUNCTIONS[key] = ca.Function(f"slew_dynamics_{form}{'_free_time' if free_time else ''}",
                                      inputs, [out], names + (["s"] if free_time else []),
                                      ["dS" if form == "explicit" else "residual"])
    return _FUNCTIONS[key]


def scaled_parameters(inertia, bias, duration, q0, w0, qT_signed, wT):
    """Parameter vector ``p`` of a fixed-time slew (``T_ref = T``) and the scale ``I_c``.

    A shorthand of :meth:`SlewParameters.scaled` followed by :meth:`SlewParameters.vector`.

    Parameters
    ----------
    inertia : array_like, shape (3, 3)
        Inertia ``I`` (kg m^2, body axes).
    bias : array_like, shape (3,)
        Momentum bias ``h`` (N m s, body axes).
    duration : float
        Slew time T (s).
    q0, qT_signed : array_like, shape (4,)
        Initial and target attitudes ``[x, y, z, w]`` (inertial to body); ``qT_signed`` is
        ``+qT`` or ``-qT``, the sign the NLP must reach.
    w0, wT : array_like, shape (3,)
        Initial and target body rates (rad/s, body axes).

    Returns
    -------
    p : ndarray, shape (N_PARAMETERS,)
        :data:`PARAMETER_LAYOUT` in the scaled variables.
    ic : float
        ``I_c = trace(I) / 3`` (kg m^2); ``J = I_c^2 / T^3 f`` for the scaled cost ``f``.
    """
    params, scale = SlewParameters.scaled(inertia, bias, duration, q0, w0, qT_signed, wT)
    if not math.isfinite(scale.inertia) or scale.inertia <= 0:
        raise ValueError(f"the inertia scale trace(I)/3 must be positive, got {scale.inertia}")
    return params.vector(), scale.inertia
