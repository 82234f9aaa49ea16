"""The :class:`Case` record: its fields, how it is built and derived, and its identity.

What a case is (fields, units, truth and model) is the docstring of :mod:`solvers.core.case`,
the module the rest of the tree imports it from; the rules :meth:`Case.build` enforces are
:mod:`solvers.core.case_rules`. Identity: :meth:`Case.defining_data` (the inputs as a case
file gives them) and :attr:`Case.sha256` (their canonical JSON, floats to 12 significant
digits, hashed).

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates in body axes (rad/s); SI
units.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from functools import cached_property

import numpy as np

from .actuator import ActuatorError, ActuatorLimit
from .attitude import eigen_angle
from .case_rules import (
    MODEL_FIELDS,
    CaseError,
    check_body,
    check_whole_multiple,
    checked_actuator_error,
    checked_array,
    checked_time,
    checked_unit_quaternion,
)
from .dynamics import implied_target_rate, propagate_torque_free

__all__ = ["Case"]


def _frozen(arr) -> np.ndarray:
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


def _rounded(value):
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    if isinstance(value, float):
        return float(f"{value:.12g}") + 0.0  # + 0.0 turns -0.0 into 0.0
    return value


@dataclasses.dataclass(frozen=True, eq=False)
class Case:
    """A fixed-time slew of a rigid body (fields and units: :mod:`solvers.core.case`; rules: :mod:`solvers.core.case_rules`).

    Build one with :meth:`Case.build` (or derive one with :meth:`with_changes` or
    :meth:`with_sample_period`), which enforces the rules and derives the missing target datum.
    The raw constructor is the dataclass's and checks nothing; it is not meant for use outside
    this module, and neither is ``dataclasses.replace``.

    ``allow_unphysical_inertia`` is a permission, not data: it is not part of
    :meth:`defining_data` or :attr:`sha256` (the same body and boundary data are the same case
    whether or not the check was waived).

    Attributes
    ----------
    name : str
        Case name (the file stem for built-in cases).
    inertia : ndarray, shape (3, 3)
        Inertia (kg m^2, body axes).
    momentum_bias : ndarray, shape (3,)
        Momentum bias (N m s, body axes, constant in the body).
    duration : float
        Slew time T (s).
    sample_period : float
        Measurement period dt (s); T is a whole multiple of it.
    q0, qT : ndarray, shape (4,)
        Unit attitudes ``[x, y, z, w]`` (inertial to body) at 0 and T.
    w0, wT : ndarray, shape (3,)
        Body rates (rad/s, body axes) at 0 and T.
    qT_next : ndarray, shape (4,)
        Attitude at T + dt reached from (qT, wT) by a torque-free coast.
    target_given : str
        ``"qT_next"`` or ``"wT"``: which target datum the source gave (the other is derived).
    description, source : str
        Free text: what the case is and where it comes from.
    allow_unphysical_inertia : bool
        Whether the triangle-inequality check of the principal moments was waived.
    actuator : ActuatorLimit or None
        The torque limit (N m, body axes), or None for unbounded torque.
    model : Case or None
        What the laws believe (:mod:`solvers.core.case`, *Truth and model*): a case with the model's
        inertia and momentum bias, this case's boundary data and limit, and its own derived
        target datum; ``None`` when the laws know the body exactly.
    actuator_error : ActuatorError or None
        The actuator's scale-factor and misalignment errors (the truth's; ``None``: exact).
    """

    name: str
    inertia: np.ndarray
    momentum_bias: np.ndarray
    duration: float
    sample_period: float
    q0: np.ndarray
    w0: np.ndarray
    qT: np.ndarray
    wT: np.ndarray
    qT_next: np.ndarray
    target_given: str = "qT_next"
    description: str = ""
    source: str = ""
    allow_unphysical_inertia: bool = False
    actuator: ActuatorLimit | None = None
    model: "Case | None" = None
    actuator_error: ActuatorError | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def build(
        cls,
        name,
        inertia,
        duration,
        sample_period,
        q0,
        w0,
        qT,
        qT_next=None,
        wT=None,
        momentum_bias=None,
        description="",
        source="",
        allow_unphysical_inertia=False,
        max_torque=None,
        model_inertia=None,
        model_momentum_bias=None,
        actuator_scale_error=None,
        actuator_misalignment=None,
    ) -> "Case":
        """Create a case, enforcing the rules of :mod:`solvers.core.case_rules`.

        Parameters
        ----------
        name : str
            Case name (recorded in results and in the hash).
        inertia : array_like, shape (3,) or (3, 3)
            Principal moments or the inertia matrix, kg m^2, body axes.
        duration, sample_period : float
            T and dt (s); T a whole number of sample periods.
        q0, qT : array_like, shape (4,)
            Attitudes ``[x, y, z, w]`` (scalar last, inertial to body) at 0 and T; norm within
            1e-3 of 1, then normalised (:func:`~solvers.core.case_rules.canonical_unit_quaternion`).
        w0 : array_like, shape (3,)
            Body rate at 0 (rad/s, body axes).
        qT_next : array_like, shape (4,), optional
            Attitude at T + dt reached from (qT, wT) by a torque-free coast ...
        wT : array_like, shape (3,), optional
            ... or the body rate at T (rad/s, body axes): exactly one of the two.
        momentum_bias : array_like, shape (3,), optional
            Stored angular momentum (N m s, body axes); default zero.
        description, source : str
            Free text: what the case is and where its numbers come from.
        allow_unphysical_inertia : bool
            Accept principal moments that violate the triangle inequality.
        max_torque : float or array_like of 3 float or ActuatorLimit, optional
            Actuator limit (N m): a bound on the torque norm ``|M|``, or one bound per body
            axis (a box). Default None: unbounded torque.
        model_inertia : array_like, shape (3,) or (3, 3), optional
            The model's inertia (what the laws believe, kg m^2); default the body's when a
            model bias is given. Without both model arguments the case has no model.
        model_momentum_bias : array_like, shape (3,), optional
            The model's momentum bias (N m s); default the body's.
        actuator_scale_error : array_like of 3 float, optional
            Scale-factor error ``s_i`` per body axis (relative, each > -1); default zero.
        actuator_misalignment : array_like of 3 float, optional
            Misalignment rotation vector (rad, body axes); default zero.

        Returns
        -------
        Case

        Raises
        ------
        CaseError
            On the first rule broken, with ``field`` the argument at fault.
        """
        if (qT_next is None) == (wT is None):
            raise CaseError("target", "give exactly one of qT_next and wT"
                            + (", not both" if qT_next is not None else ""))
        if not isinstance(allow_unphysical_inertia, (bool, np.bool_)):
            raise CaseError("allow_unphysical_inertia",
                            f"expected true or false, got {allow_unphysical_inertia!r}")
        allow = bool(allow_unphysical_inertia)
        inertia, bias = check_body(inertia, momentum_bias, allow)
        duration = checked_time("duration", duration)
        sample_period = checked_time("sample_period", sample_period)
        check_whole_multiple(duration, sample_period)
        if max_torque is None or isinstance(max_torque, ActuatorLimit):
            actuator = max_torque
        else:
            try:
                actuator = ActuatorLimit.from_value(max_torque)
            except ValueError as exc:
                raise CaseError("max_torque", str(exc)) from None
        q0 = checked_unit_quaternion("q0", q0)
        w0 = checked_array("w0", w0, (3,), "a body rate [wx, wy, wz] (rad/s)")
        qT = checked_unit_quaternion("qT", qT)
        if qT_next is not None:
            qT_next = checked_unit_quaternion("qT_next", qT_next)
            try:
                wT = implied_target_rate(qT, qT_next, inertia, bias, sample_period)
            except ValueError as exc:
                raise CaseError("qT_next", str(exc)) from None
            given = "qT_next"
        else:
            wT = checked_array("wT", wT, (3,), "a body rate [wx, wy, wz] (rad/s)")
            qT_next, _ = propagate_torque_free(qT, wT, inertia, bias, sample_period)
            given = "wT"
        case = cls(
            name=str(name),
            inertia=_frozen(inertia),
            momentum_bias=_frozen(bias),
            duration=duration,
            sample_period=sample_period,
            q0=_frozen(q0),
            w0=_frozen(w0),
            qT=_frozen(qT),
            wT=_frozen(wT),
            qT_next=_frozen(qT_next),
            target_given=given,
            description=str(description),
            source=str(source),
            allow_unphysical_inertia=allow,
            actuator=actuator,
        )
        error = checked_actuator_error(actuator_scale_error, actuator_misalignment)
        if model_inertia is None and model_momentum_bias is None and error is None:
            return case
        return case._with(model_inertia, model_momentum_bias, error)

    def _with(self, model_inertia, model_momentum_bias, error):
        """This truth (unchanged, bit for bit) with a model built by the rules and an error."""
        model = None
        if model_inertia is not None or model_momentum_bias is not None:
            inertia, bias = check_body(
                self.inertia if model_inertia is None else model_inertia,
                self.momentum_bias if model_momentum_bias is None else model_momentum_bias,
                self.allow_unphysical_inertia, fields=("model_inertia", "model_momentum_bias"))
            target = ({"qT_next": self.qT_next} if self.target_given == "qT_next"
                      else {"wT": self.wT})
            try:
                model = Case.build(self.name, inertia, self.duration, self.sample_period,
                                   self.q0, self.w0, self.qT, momentum_bias=bias,
                                   description=self.description, source=self.source,
                                   allow_unphysical_inertia=self.allow_unphysical_inertia,
                                   max_torque=self.actuator, **target)
            except CaseError as exc:  # the target datum under the model body
                raise CaseError(MODEL_FIELDS.get(exc.field, "model_inertia"),
                                f"under the model body: {exc.message}") from None
        return dataclasses.replace(self, model=model, actuator_error=error)

    def with_model(self, model_inertia=None, model_momentum_bias=None) -> "Case":
        """The same truth (bit for bit) with another model; no model when both are None.

        Parameters
        ----------
        model_inertia : array_like, shape (3,) or (3, 3), optional
            The model's inertia (kg m^2); default the body's.
        model_momentum_bias : array_like, shape (3,), optional
            The model's momentum bias (N m s); default the body's.

        Returns
        -------
        Case
            The actuator error is kept.

        Raises
        ------
        CaseError
            ``model_inertia`` or ``model_momentum_bias`` breaking a rule of :func:`check_body`.
        """
        return self._with(model_inertia, model_momentum_bias, self.actuator_error)

    def with_actuator_error(self, scale=None, misalignment=None) -> "Case":
        """The same truth and model with another actuator error (none when both are zero).

        Parameters
        ----------
        scale : array_like of 3 float, optional
            Scale-factor errors per body axis (relative, each > -1).
        misalignment : array_like of 3 float, optional
            Misalignment rotation vector (rad, body axes).

        Returns
        -------
        Case

        Raises
        ------
        CaseError
            ``actuator_scale_error`` or ``actuator_misalignment`` out of range.
        """
        return dataclasses.replace(self, actuator_error=checked_actuator_error(scale, misalignment))

    def model_case(self) -> "Case":
        """What the laws are constructed on: :attr:`model`, or the case itself without one.

        Returns
        -------
        Case
            A case without a model or actuator error.
        """
        if self.model is None and self.actuator_error is None:
            return self
        if self.model is not None:
            return self.model
        return dataclasses.replace(self, actuator_error=None)

    def with_sample_period(self, sample_period: float) -> "Case":
        """Same body and (q0, w0, qT, wT); qT_next recomputed for the new sample period.

        Parameters
        ----------
        sample_period : float
            The new dt (s); the duration must remain a whole multiple of it.

        Returns
        -------
        Case

        Raises
        ------
        CaseError
            If the duration is not a whole number of the new sample periods (or it is not
            positive), as :meth:`build` does.
        """
        return self.with_changes(sample_period=sample_period)

    def with_changes(self, **changes) -> "Case":
        """Copy with fields replaced, keeping (qT, wT) and recomputing qT_next.

        Accepts the keyword arguments of :meth:`build` except ``qT_next``; every rule of
        :meth:`build` applies to the result. ``allow_unphysical_inertia`` and the actuator limit
        are kept unless given (``max_torque=None`` removes the limit), and so are the model and
        the actuator error.

        Parameters
        ----------
        **changes
            Field name -> new value, with the units of :meth:`build`.

        Returns
        -------
        Case

        Raises
        ------
        CaseError
            As :meth:`build`.
        ValueError
            For ``qT_next`` or an unknown field.
        """
        if "qT_next" in changes:
            raise ValueError("with_changes keeps wT and recomputes qT_next; pass wT instead")
        error = self.actuator_error
        fields = dict(
            name=self.name, inertia=self.inertia, duration=self.duration,
            sample_period=self.sample_period, q0=self.q0, w0=self.w0, qT=self.qT, wT=self.wT,
            momentum_bias=self.momentum_bias, description=self.description, source=self.source,
            allow_unphysical_inertia=self.allow_unphysical_inertia, max_torque=self.actuator,
            model_inertia=None if self.model is None else self.model.inertia,
            model_momentum_bias=None if self.model is None else self.model.momentum_bias,
            actuator_scale_error=None if error is None else error.scale,
            actuator_misalignment=None if error is None else error.misalignment,
        )
        unknown = set(changes) - set(fields)
        if unknown:
            raise ValueError(f"unknown case field(s) {sorted(unknown)}; valid: {sorted(fields)}")
        fields.update(changes)
        return Case.build(**fields)

    # ------------------------------------------------------------------ derived quantities
    @property
    def n_samples(self) -> int:
        """Number of measurements N during the slew (T = N dt)."""
        return int(round(self.duration / self.sample_period))

    @cached_property
    def inertia_inv(self) -> np.ndarray:
        """Inverse inertia (1/(kg m^2), body axes), computed once."""
        return np.linalg.inv(self.inertia)

    @cached_property
    def q_before(self) -> np.ndarray:
        """q(-dt): the attitude dt before t = 0, coasting torque-free from (q0, w0) backwards."""
        q, _ = propagate_torque_free(self.q0, self.w0, self.inertia, self.momentum_bias,
                                     -self.sample_period)
        return q

    @property
    def slew_angle(self) -> float:
        """Eigen-angle between q0 and qT (rad, principal, in [0, pi])."""
        return float(eigen_angle(self.q0, self.qT))

    def is_spherical(self) -> bool:
        """True if the inertia is exactly a multiple of the identity.

        Returns
        -------
        bool
        """
        return bool(np.allclose(self.inertia, self.inertia[0, 0] * np.eye(3), rtol=0, atol=0))

    # ------------------------------------------------------------------ identity
    def defining_data(self) -> dict:
        """The inputs that define the case (as a case file gives them; rates in deg/s).

        Returns
        -------
        dict
            ``name``, ``inertia``, ``momentum_bias``, ``duration``, ``sample_period``, ``q0``,
            ``w0_deg_s``, ``qT``, the given target datum (``qT_next`` or ``wT_deg_s``) and, for
            a case with an actuator limit only (so that the hash of every unbounded case is
            what it was before limits existed), ``max_torque``; likewise ``model``
            (``inertia``, ``momentum_bias``) for a case with a model and ``actuator_error``
            (``scale_error``, ``misalignment_deg``) for one with an actuator error.
        """
        data = {
            "name": self.name,
            "inertia": self.inertia.tolist(),
            "momentum_bias": self.momentum_bias.tolist(),
            "duration": self.duration,
            "sample_period": self.sample_period,
            "q0": self.q0.tolist(),
            "w0_deg_s": np.degrees(self.w0).tolist(),
            "qT": self.qT.tolist(),
        }
        if self.target_given == "qT_next":
            data["qT_next"] = self.qT_next.tolist()
        else:
            data["wT_deg_s"] = np.degrees(self.wT).tolist()
        if self.actuator is not None:
            data["max_torque"] = self.actuator.value
        if self.model is not None:
            data["model"] = {"inertia": self.model.inertia.tolist(),
                             "momentum_bias": self.model.momentum_bias.tolist()}
        if self.actuator_error is not None:
            data["actuator_error"] = self.actuator_error.as_dict()
        return data

    @cached_property
    def sha256(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`defining_data`, floats to 12 significant digits.

        The rounding makes the hash blind to last-ulp differences (re-normalising a unit
        quaternion, converting deg/s to rad/s and back) that do not change the case, so a case
        built in code, written to a file and read back keeps its hash.
        """
        text = json.dumps(_rounded(self.defining_data()), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def __repr__(self) -> str:
        limit = "" if self.actuator is None else f", {self.actuator}"
        if self.model is not None:
            limit += ", with a model"
        if self.actuator_error is not None:
            limit += f", actuator {self.actuator_error}"
        return (
            f"Case({self.name!r}, T={self.duration:g} s, dt={self.sample_period:g} s, "
            f"slew={np.degrees(self.slew_angle):.3f} deg{limit}, sha256={self.sha256[:12]})"
        )


