"""Actuator limits: the bound on the control torque and the one saturation rule.

A case may state a torque limit (``[actuator] max_torque`` in a case file, ``max_torque`` of
:meth:`solvers.core.case.Case.build`) in one of two forms:

* a **norm bound**, one number ``M_max`` (N m): ``|M| <= M_max``, the Euclidean norm of the body
  torque vector (a gimballed thruster, or wheels sized for any direction);
* a **box bound**, three numbers ``(M1, M2, M3)`` (N m): ``|M_i| <= M_i`` on each body axis
  (three independent reaction wheels or thruster pairs; the form used by the time-optimal
  benchmark problems of Bilimoria and Wie and of Betts).

Saturation is what an actuator does to a command it cannot deliver, and every simulator applies
it the same way through :func:`saturate_torque`: a box bound clips each axis separately (the
direction changes), a norm bound scales the whole vector down to the bound (the direction is
kept). The bounded optimal-control problem uses the same two sets as constraints.

Arrays carry a leading case axis so a batch of cases with different limits (or none) saturates
in one call: a missing bound is ``inf``.

An actuator also errs (:class:`ActuatorError`, ``[actuator] scale_error`` and
``misalignment_deg`` of a case file): a scale-factor error ``s_i`` per body axis and a small
misalignment rotation ``R_mis``, so that the torque it would deliver for a command ``M_c`` is
``diag(1 + s) R_mis M_c``, and saturation applies to that torque (the limit is the
actuator's, whatever it was asked). Both are the truth's, never a law's: the simulation loop
applies them (:class:`solvers.simulators.loop.ActuatedLaw`); zero by default.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["ActuatorLimit", "ActuatorError", "saturate_torque", "SATURATION_RTOL"]

#: A command counts as saturated when it exceeds the bound by more than this relative margin;
#: commands that sit exactly on the bound (as a bang-bang optimum does) are not clipped.
SATURATION_RTOL = 1e-12


@dataclasses.dataclass(frozen=True)
class ActuatorLimit:
    """A bound on the body torque (N m), as a norm or per body axis.

    Build one with :meth:`from_value`, which validates; the fields are read-only.

    Attributes
    ----------
    kind : str
        ``"norm"`` (``|M| <= norm_bound``) or ``"box"`` (``|M_i| <= box_bound[i]``).
    norm_bound : float
        The Euclidean-norm bound (N m); ``inf`` for a box limit.
    box_bound : tuple of float
        The per-axis bounds (N m, body axes); ``(inf, inf, inf)`` for a norm limit.
    """

    kind: str
    norm_bound: float
    box_bound: tuple

    @classmethod
    def from_value(cls, value) -> "ActuatorLimit":
        """The limit given by a case file's ``max_torque``: a number or three numbers.

        Parameters
        ----------
        value : float or sequence of 3 float
            One positive finite bound on ``|M|`` (N m), or three, one per body axis.

        Returns
        -------
        ActuatorLimit

        Raises
        ------
        ValueError
            With a message in the user's terms (the caller names the field): not a number or a
            list of three, not finite, or not positive.
        """
        if isinstance(value, (bool, np.bool_)):
            raise ValueError(f"expected a torque in N m or a list of three, got {value!r}")
        if np.ndim(value) == 0:
            bound = _positive_torque(value, "")
            return cls("norm", bound, (math.inf,) * 3)
        values = list(value)
        if len(values) != 3:
            raise ValueError("expected one bound on |M| or three, one per body axis "
                             f"[M1, M2, M3] (N m); got a list of {len(values)}")
        bounds = tuple(_positive_torque(v, f"element {i} ") for i, v in enumerate(values))
        return cls("box", math.inf, bounds)

    @property
    def value(self):
        """The limit as a case file writes it: a float (norm) or a list of three (box)."""
        return self.norm_bound if self.kind == "norm" else list(self.box_bound)

    @property
    def largest_torque(self) -> float:
        """The largest torque magnitude the actuator can give (N m): ``|M|`` at the bound."""
        if self.kind == "norm":
            return self.norm_bound
        return float(np.linalg.norm(self.box_bound))

    def saturate(self, torque) -> np.ndarray:
        """The torque the actuator delivers for a command (see :func:`saturate_torque`).

        Parameters
        ----------
        torque : array_like, shape (..., 3)
            Commanded body torque (N m, body axes).

        Returns
        -------
        ndarray, shape (..., 3)
            The delivered torque.
        """
        torque = np.asarray(torque, dtype=float)
        norm = np.full(torque.shape[:-1], self.norm_bound)
        box = np.broadcast_to(np.asarray(self.box_bound, dtype=float), torque.shape)
        return saturate_torque(torque, norm, box)[0]

    def __str__(self) -> str:
        if self.kind == "norm":
            return f"|M| <= {self.norm_bound:g} N m"
        return "|M_i| <= [" + ", ".join(f"{b:g}" for b in self.box_bound) + "] N m"


@dataclasses.dataclass(frozen=True)
class ActuatorError:
    """How the actuator errs: delivered torque ``diag(1 + s) R_mis M_c`` for a command ``M_c``.

    Build one with :meth:`from_values`, which validates (and returns ``None`` for no error);
    the fields are read-only tuples.

    Attributes
    ----------
    scale : tuple of float
        Scale-factor errors ``s_i`` per body axis (relative: 0.01 delivers 1 % more torque on
        that axis); each ``1 + s_i > 0``.
    misalignment : tuple of float
        The misalignment rotation ``R_mis`` as a rotation vector (rad, body axes): the
        delivered torque is the command turned about this axis by its length.
    """

    scale: tuple
    misalignment: tuple

    @classmethod
    def from_values(cls, scale=None, misalignment=None) -> "ActuatorError | None":
        """The error of the given scale factors and misalignment, or ``None`` if both are zero.

        Parameters
        ----------
        scale : array_like of 3 float, optional
            Scale-factor errors ``s_i`` (relative), default zero.
        misalignment : array_like of 3 float, optional
            Misalignment rotation vector (rad, body axes), default zero; its length below pi.

        Returns
        -------
        ActuatorError or None
            ``None`` when every value is zero (an exact actuator: the loop then leaves the
            torque untouched, bit for bit).

        Raises
        ------
        ValueError
            With a message in the user's terms (the caller names the field): not three finite
            numbers, a scale error ``<= -1`` (the axis would deliver nothing or reverse), or a
            misalignment of pi rad or more.
        """
        s = _three("scale error", scale)
        m = _three("misalignment", misalignment)
        bad = np.flatnonzero(s <= -1.0)
        if bad.size:
            raise ValueError(f"element {int(bad[0])} is {s[bad[0]]:g}: a scale error must be "
                             "> -1 (1 + s is the share of the command the axis delivers)")
        if float(np.linalg.norm(m)) >= math.pi:
            raise ValueError(f"misalignment of {math.degrees(float(np.linalg.norm(m))):g} deg: "
                             "must be below 180 deg")
        if not (np.any(s) or np.any(m)):
            return None
        return cls(tuple(float(v) + 0.0 for v in s), tuple(float(v) + 0.0 for v in m))

    @property
    def misalignment_deg(self) -> list:
        """The misalignment rotation vector in degrees (as a case file writes it)."""
        return [math.degrees(v) for v in self.misalignment]

    @property
    def matrix(self) -> np.ndarray:
        """``diag(1 + s) R_mis`` (3, 3): delivered torque = matrix @ command (before saturation)."""
        from .attitude import quat_from_rotvec, rotation_matrix

        rotation = rotation_matrix(quat_from_rotvec(np.asarray(self.misalignment, dtype=float)))
        return (1.0 + np.asarray(self.scale, dtype=float))[:, None] * rotation

    def as_dict(self) -> dict:
        """The error as recorded in results files.

        Returns
        -------
        dict
            ``scale_error`` (relative, per body axis) and ``misalignment_deg`` (rotation
            vector, deg).
        """
        return {"scale_error": list(self.scale), "misalignment_deg": self.misalignment_deg}

    def __str__(self) -> str:
        return ("scale error [" + ", ".join(f"{v:g}" for v in self.scale) + "], misalignment ["
                + ", ".join(f"{v:g}" for v in self.misalignment_deg) + "] deg")


def _three(what, values) -> np.ndarray:
    if values is None:
        return np.zeros(3)
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"expected three numbers ({what} per body axis), got {values!r}") \
            from None
    if arr.shape != (3,):
        raise ValueError(f"expected three numbers ({what} per body axis), got an array of "
                         f"shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(f"element {int(bad[0])} is {arr[bad[0]]}; values must be finite")
    return arr


def _positive_torque(value, where) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where}expected a torque in N m, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{where}is {x}; the bound must be finite (omit [actuator] for no "
                         "limit)")
    if x <= 0.0:
        raise ValueError(f"{where}must be positive, got {x:g} N m")
    return x


def saturate_torque(torque, norm_bound, box_bound):
    """Saturate commanded torques, case by case: the one rule every simulator applies.

    A box bound clips each body axis to ``[-b_i, b_i]``; a norm bound scales the vector to
    length ``b`` keeping its direction. A case has at most one of the two (the other is
    ``inf``); a case with neither passes through unchanged.

    Parameters
    ----------
    torque : array_like, shape (n, 3)
        Commanded body torques (N m, body axes), one row per case.
    norm_bound : array_like, shape (n,)
        Bound on ``|M|`` (N m); ``inf`` for none.
    box_bound : array_like, shape (n, 3)
        Per-axis bounds (N m); ``inf`` for none.

    Returns
    -------
    delivered : ndarray, shape (n, 3)
        The torque the actuator applies.
    saturated : ndarray of bool, shape (n,)
        Whether the command exceeded the bound (by more than :data:`SATURATION_RTOL`
        relative), i.e. the actuator is at its limit.
    """
    torque = np.asarray(torque, dtype=float)
    norm_bound = np.asarray(norm_bound, dtype=float)
    box_bound = np.asarray(box_bound, dtype=float)
    over_box = np.any(np.abs(torque) > box_bound * (1.0 + SATURATION_RTOL), axis=-1)
    delivered = np.clip(torque, -box_bound, box_bound)
    magnitude = np.linalg.norm(delivered, axis=-1)
    over_norm = magnitude > norm_bound * (1.0 + SATURATION_RTOL)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(over_norm, norm_bound / np.where(over_norm, magnitude, 1.0), 1.0)
    return delivered * scale[..., None], over_box | over_norm
