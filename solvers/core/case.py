"""The slew case: one frozen object that every law and every solver consumes.

A :class:`Case` holds a rigid body and fixed-time boundary conditions, in SI units and radians:

* ``inertia`` (3, 3) kg m^2 and ``momentum_bias`` (3,) N m s, body axes;
* ``duration`` T (s) and ``sample_period`` dt (s), T a whole multiple of dt;
* ``q0``, ``qT`` unit quaternions ``[x, y, z, w]``, inertial to body;
* ``w0``, ``wT`` body rates (rad/s, body axes) at 0 and T;
* ``qT_next``, the attitude at T + dt reached from (qT, wT) by a torque-free coast;
* ``actuator``, an optional torque limit (:class:`~solvers.core.actuator.ActuatorLimit`: a bound
  on ``|M|`` or one per body axis, N m); ``None`` means unbounded torque, as in the paper.

The target rate is given by the case file either as ``qT_next`` (as in the paper) or as ``wT``;
the other is derived (a torque-free coast over dt) and ``target_given`` records which. The lagrange law uses
(qT, qT_next); the osculating law and the optimum use (qT, wT). Changing the sample period with
:meth:`Case.with_sample_period` keeps (qT, wT) fixed and recomputes qT_next, which is the only
way to compare laws at different dt without silently changing the target rate.

The rules every case obeys live here, in :meth:`Case.build`, and nowhere else: a case file, a
sweep grid, a random family, a sensitivity study, :meth:`Case.with_sample_period`,
:meth:`Case.with_changes` and library code all get the same checks and the same messages. A
violation raises :class:`CaseError` (a ``ValueError``) naming the offending field of the case;
front ends translate it into their own terms (``error: <file>: <field>: <what>``).

The rules:

* every number finite; arrays of the documented shapes;
* ``duration`` and ``sample_period`` positive, T a whole number N >= 1 of sample periods
  (``|T - N dt| <= 1e-9 T``, so 0.3 s of 0.1 s periods is three samples);
* ``inertia`` symmetric (within 1e-9 of its largest element; then symmetrised) and positive
  definite; its principal moments satisfy the triangle inequality ``I_k <= I_i + I_j`` (within
  1e-9 of their sum) unless ``allow_unphysical_inertia`` is true (the paper's case 3 is such
  a body: Euler's equations are still well defined);
* the momentum bias at most 1 rad/s per unit of the smallest principal moment,
  ``|h| / I_min <= 1 rad/s``: a larger bias spins the body faster than any slew, and the
  torque-free coasts that define q(-dt) and qT_next would need millions of steps;
* quaternions non-zero with ``|norm - 1| <= 1e-3`` (:data:`QUATERNION_NORM_TOLERANCE`);
  within that they are normalised to the float vector that normalisation leaves unchanged
  (:func:`canonical_unit_quaternion`), so the :attr:`Case.sha256` of a case built in code, of
  the same case written to a file and read back, and of a copy made by :meth:`with_changes` are
  the same;
* exactly one of ``qT_next`` and ``wT``, and a ``qT_next`` that a torque-free motion reaches;
* ``max_torque`` (the actuator limit), when given, one positive finite number or three.

Truth and model
---------------
The body above (``inertia``, ``momentum_bias``) is the **truth**: what both simulators
integrate and what the optimum (and so every gap) is computed for. A case may also hold a
**model** (``model_inertia``, ``model_momentum_bias`` of :meth:`Case.build`; ``[model]`` of a
case file): what the laws believe. :attr:`Case.model` is then a case of its own, built by
:meth:`Case.build` from the model body and this case's boundary data, so the model obeys the
same rules as the body (:func:`check_body`: symmetric, positive definite, the triangle
inequality unless the case allows unphysical inertia, the momentum-bias limit), and its
derived target datum is derived with the model: a case that gives ``qT_next`` lets the laws
derive ``wT`` from their model, a case that gives ``wT`` lets them derive ``qT_next``. The loop
constructs a law on :meth:`CaseBatch.model_batch` (a batch of :meth:`Case.model_case`), so
``self.cases`` of a law holds the model and the truth never reaches it. A case without a model
is its own model: the same object, the same hash, the same results.

A case may also hold an **actuator error** (:class:`~solvers.core.actuator.ActuatorError`:
``actuator_scale_error``, ``actuator_misalignment``): the truth's, applied by the loop before
saturation, never seen by a law (the model's actuator is exact). A model and an actuator error
enter :meth:`Case.defining_data` (and the hash) only when present: every case without them
hashes as before they existed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from functools import cached_property

import numpy as np

from .actuator import ActuatorError, ActuatorLimit
from .attitude import eigen_angle, quat_normalize
from .dynamics import implied_target_rate, propagate_torque_free

__all__ = [
    "Case",
    "CaseBatch",
    "CaseError",
    "check_body",
    "canonical_unit_quaternion",
    "principal_moments",
    "satisfies_triangle_inequality",
    "asymmetric_inertia",
    "QUATERNION_NORM_TOLERANCE",
    "MAX_BIAS_RATE",
]

#: A quaternion given to a case must have ``|norm - 1| <= QUATERNION_NORM_TOLERANCE``.
QUATERNION_NORM_TOLERANCE = 1e-3
#: Largest momentum bias per unit of the smallest principal moment, ``|h| / I_min`` (rad/s).
MAX_BIAS_RATE = 1.0
_SYMMETRY_RTOL = 1e-9  # |I - I^T| <= rtol * max|I|; within it the matrix is symmetrised
_TRIANGLE_RTOL = 1e-9  # I_k <= I_i + I_j + rtol * (I_1 + I_2 + I_3): thin rods and plates pass
_MULTIPLE_RTOL = 1e-9  # |T - N dt| <= rtol * T


class CaseError(ValueError):
    """A case that breaks one of the rules of :mod:`solvers.core.case`.

    Parameters
    ----------
    field : str
        The :class:`Case` field (argument of :meth:`Case.build`) at fault: ``"inertia"``,
        ``"momentum_bias"``, ``"duration"``, ``"sample_period"``, ``"q0"``, ``"w0"``, ``"qT"``,
        ``"qT_next"``, ``"wT"``, ``"max_torque"``, ``"model_inertia"``,
        ``"model_momentum_bias"``, ``"actuator_scale_error"``, ``"actuator_misalignment"`` or
        ``"target"`` (both or neither of ``qT_next`` and ``wT``).
    message : str
        What is wrong, in the user's terms and units; the same text whichever front end made
        the case.

    Notes
    -----
    ``str(e)`` is ``"<field>: <message>"``. Front ends map ``field`` to their own name for it
    (``body.inertia`` in a case file, ``grid.parameters.inertia_asymmetry`` in a sweep spec)
    and keep ``message`` unchanged. Instances pickle.
    """

    def __init__(self, field: str, message: str):
        super().__init__(field, message)
        self.field = str(field)
        self.message = str(message)

    def __str__(self) -> str:
        return f"{self.field}: {self.message}"


# ------------------------------------------------------------------------------------------
# Helpers that are part of the rules
# ------------------------------------------------------------------------------------------
def canonical_unit_quaternion(q) -> np.ndarray:
    """``q`` normalised to a float vector that normalisation leaves exactly unchanged.

    ``q / |q|`` in floating point is not idempotent: normalising a normalised quaternion moves
    it by an ulp about a third of the time, so a case written to a file and read back would
    change its :attr:`Case.sha256`. This returns ``q / |q|`` if that is a fixed point of
    normalisation, else the first fixed point among its neighbours within 2 ulp per component
    (nearest first; one practically always exists). :meth:`Case.build` passes every quaternion
    through it; applying it twice gives the same vector.

    Parameters
    ----------
    q : array_like, shape (4,)
        Non-zero quaternion ``[x, y, z, w]``.

    Returns
    -------
    ndarray, shape (4,)
        Within a few ulp of ``q / |q|``; ``quat_normalize`` of it is itself.
    """
    unit = quat_normalize(np.asarray(q, dtype=float))
    candidates = unit + _ULP_STEPS * np.spacing(np.abs(unit))
    fixed = np.all(quat_normalize(candidates) == candidates, axis=1)
    return candidates[int(np.argmax(fixed))].copy() if fixed.any() else unit


# Neighbours of a unit quaternion, +-2 ulp per component, nearest first (the first is zero).
_ULP_STEPS = np.array(sorted(itertools.product(range(-2, 3), repeat=4),
                             key=lambda s: sum(map(abs, s))), dtype=float)


def principal_moments(inertia) -> np.ndarray:
    """Principal moments of an inertia matrix, or three moments sorted.

    Parameters
    ----------
    inertia : array_like, shape (3,) or (3, 3)
        Principal moments or a symmetric inertia matrix (kg m^2, body axes).

    Returns
    -------
    ndarray, shape (3,)
        The principal moments (kg m^2) in ascending order.
    """
    inertia = np.asarray(inertia, dtype=float)
    if inertia.shape == (3,):
        return np.sort(inertia)
    return np.linalg.eigvalsh(0.5 * (inertia + inertia.T))


def satisfies_triangle_inequality(inertia) -> bool:
    """Whether the principal moments satisfy ``I_k <= I_i + I_j`` (relative slack 1e-9).

    Every rigid body does; a set of moments that does not belong to no body.

    Parameters
    ----------
    inertia : array_like, shape (3,) or (3, 3)
        Principal moments or a symmetric inertia matrix (kg m^2, body axes).

    Returns
    -------
    bool
        True when each principal moment is at most the sum of the other two.
    """
    return _triangle_violation(principal_moments(inertia)) is None


def _triangle_violation(moments):
    total = float(np.sum(moments))
    for k in range(3):
        if moments[k] > total - moments[k] + _TRIANGLE_RTOL * total:
            return k
    return None


def asymmetric_inertia(inertia, asymmetry) -> np.ndarray:
    """The asymmetry family of the sweep grid and the sensitivity study.

    ``I_c diag(1 + a, 1, 1 - a)`` with ``I_c = trace(inertia) / 3``: the same trace (mean
    moment) as ``inertia``, asymmetry ``a >= 0``. The family stays inside the rules of
    :meth:`Case.build` for ``a <= 0.5`` (the triangle inequality ``1 + a <= 1 + (1 - a)``);
    for ``0.5 < a < 1`` the moments belong to no rigid body and :meth:`Case.build` rejects them
    unless the case allows unphysical inertia; ``a >= 1`` is not positive definite.

    Parameters
    ----------
    inertia : array_like, shape (3, 3) or (3,)
        The base inertia (kg m^2, body axes), or its principal moments.
    asymmetry : float
        ``a >= 0``.

    Returns
    -------
    ndarray, shape (3,)
        The principal moments (kg m^2), body axes the principal axes.

    Raises
    ------
    CaseError
        ``field = "inertia"`` for a negative or non-finite ``a`` (a negative ``a`` is the same
        body with the first and third axes swapped; the family uses a >= 0 only).
    """
    a = float(asymmetry)
    if not (math.isfinite(a) and a >= 0.0):
        raise CaseError("inertia", f"inertia asymmetry must be a finite number >= 0, got {a:g}")
    inertia = np.asarray(inertia, dtype=float)
    mean = float(np.sum(inertia) if inertia.shape == (3,) else np.trace(inertia)) / 3.0
    return mean * np.array([1.0 + a, 1.0, 1.0 - a])


def _fmt_list(values) -> str:
    return ", ".join(f"{float(v):g}" for v in values)


def _fmt_bad(x: float) -> str:
    return "NaN" if math.isnan(x) else ("infinity" if x > 0 else "-infinity")


def _finite_array(field, values, shape, what) -> np.ndarray:
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise CaseError(field, f"expected {what}, got {values!r}") from None
    if arr.shape != shape:
        raise CaseError(field, f"expected {what}, got an array of shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr.ravel()))
    if bad.size:
        index = np.unravel_index(int(bad[0]), shape)
        where = "".join(f"[{i}]" for i in index) if len(shape) > 1 else str(index[0])
        raise CaseError(field, f"element {where} is {_fmt_bad(arr.ravel()[bad[0]])}; values "
                               "must be finite")
    return arr


def _positive_time(field, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise CaseError(field, f"expected a number of seconds, got {value!r}") from None
    if not math.isfinite(x):
        raise CaseError(field, f"{_fmt_bad(x)} is not allowed; values must be finite")
    if x <= 0.0:
        raise CaseError(field, f"must be positive, got {x:g} s")
    return x


def _unit_quaternion(field, values) -> np.ndarray:
    q = _finite_array(field, values, (4,), "a quaternion [x, y, z, w]")
    norm = float(np.linalg.norm(q))
    if norm == 0.0:
        raise CaseError(field, "quaternion is all zeros")
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise CaseError(field, f"quaternion norm {norm:.3g} is not within "
                               f"{QUATERNION_NORM_TOLERANCE:g} of 1")
    return canonical_unit_quaternion(q)


def _checked_inertia(values, allow_unphysical, field="inertia") -> np.ndarray:
    shape_msg = "3 principal moments or a 3x3 matrix (kg m^2)"
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise CaseError(field, f"expected {shape_msg}, got {values!r}") from None
    if arr.shape == (3,):
        moments = _finite_array(field, arr, (3,), shape_msg)
        if np.min(moments) <= 0.0:
            raise CaseError(field, "inertia is not positive definite: principal moments "
                                   f"must be positive, got {_fmt_list(moments)}")
        matrix = np.diag(moments)
    else:
        matrix = _finite_array(field, arr, (3, 3), shape_msg)
        scale = float(np.max(np.abs(matrix)))
        asym = np.abs(matrix - matrix.T)
        if float(np.max(asym)) > _SYMMETRY_RTOL * scale:
            i, j = np.unravel_index(int(np.argmax(asym)), asym.shape)
            raise CaseError(field, f"inertia matrix is not symmetric: [{i}][{j}] = "
                                   f"{matrix[i, j]:g} but [{j}][{i}] = {matrix[j, i]:g}")
        if not np.array_equal(matrix, matrix.T):
            matrix = 0.5 * (matrix + matrix.T)
        moments = np.linalg.eigvalsh(matrix)
        if np.min(moments) <= 0.0:
            raise CaseError(field, "inertia matrix is not positive definite (principal "
                                   f"moments {_fmt_list(moments)})")
    k = _triangle_violation(moments)
    if k is not None and not allow_unphysical:
        a, b = (moments[j] for j in range(3) if j != k)
        raise CaseError(
            field,
            f"principal moments {_fmt_list(moments)} violate the triangle inequality "
            f"({moments[k]:g} > {a:g} + {b:g}); no rigid body has them (set "
            "allow_unphysical_inertia = true to run it anyway, as paper-3 does)",
        )
    return matrix


def check_body(inertia, momentum_bias=None, allow_unphysical_inertia=False,
               fields=("inertia", "momentum_bias")):
    """The rules of a rigid body, the one rule set of a case's body and of its model.

    Parameters
    ----------
    inertia : array_like, shape (3,) or (3, 3)
        Principal moments or the inertia matrix (kg m^2, body axes).
    momentum_bias : array_like, shape (3,), optional
        Momentum bias (N m s, body axes); default zero.
    allow_unphysical_inertia : bool
        Waive the triangle inequality of the principal moments.
    fields : (str, str)
        How a :class:`CaseError` names the inertia and the bias (``"model_inertia"``,
        ``"model_momentum_bias"`` for a model).

    Returns
    -------
    inertia : ndarray, shape (3, 3)
        The inertia matrix (symmetrised within the symmetry tolerance).
    momentum_bias : ndarray, shape (3,)
        The bias.

    Raises
    ------
    CaseError
        The first rule broken (module docstring): shapes, finiteness, symmetry, positive
        definiteness, the triangle inequality, ``|h| / I_min <= 1 rad/s``.
    """
    inertia_field, bias_field = fields
    inertia = _checked_inertia(inertia, bool(allow_unphysical_inertia), inertia_field)
    bias = (np.zeros(3) if momentum_bias is None else
            _finite_array(bias_field, momentum_bias, (3,),
                          "a momentum bias [hx, hy, hz] (N m s)"))
    nutation = float(np.linalg.norm(bias) / np.min(np.linalg.eigvalsh(inertia)))
    if nutation > MAX_BIAS_RATE:
        raise CaseError(bias_field,
                        f"|h|/I_min = {nutation:.3g} rad/s exceeds {MAX_BIAS_RATE:g} rad/s: "
                        "the bias would spin the body faster than any slew (check the "
                        "units: N m s)")
    return inertia, bias


_MODEL_FIELDS = {"inertia": "model_inertia", "momentum_bias": "model_momentum_bias"}


def _actuator_error(scale, misalignment):
    """The :class:`ActuatorError` (or None) of the build arguments; a bad one names its field."""
    try:
        ActuatorError.from_values(scale=scale)
    except ValueError as exc:
        raise CaseError("actuator_scale_error", str(exc)) from None
    try:
        ActuatorError.from_values(misalignment=misalignment)
    except ValueError as exc:
        raise CaseError("actuator_misalignment", str(exc)) from None
    return ActuatorError.from_values(scale, misalignment)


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
    """A fixed-time slew of a rigid body (see the module docstring for fields, units and rules).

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
        What the laws believe (module docstring, *Truth and model*): a case with the model's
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
        """Create a case, enforcing the rules of :mod:`solvers.core.case`.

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
            1e-3 of 1, then normalised (:func:`canonical_unit_quaternion`).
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
        duration = _positive_time("duration", duration)
        sample_period = _positive_time("sample_period", sample_period)
        n = round(duration / sample_period)
        if n < 1 or abs(duration - n * sample_period) > _MULTIPLE_RTOL * duration:
            raise CaseError("duration", f"duration {duration:g} s is not a whole multiple of "
                                        f"sample_period {sample_period:g} s")
        if max_torque is None or isinstance(max_torque, ActuatorLimit):
            actuator = max_torque
        else:
            try:
                actuator = ActuatorLimit.from_value(max_torque)
            except ValueError as exc:
                raise CaseError("max_torque", str(exc)) from None
        q0 = _unit_quaternion("q0", q0)
        w0 = _finite_array("w0", w0, (3,), "a body rate [wx, wy, wz] (rad/s)")
        qT = _unit_quaternion("qT", qT)
        if qT_next is not None:
            qT_next = _unit_quaternion("qT_next", qT_next)
            try:
                wT = implied_target_rate(qT, qT_next, inertia, bias, sample_period)
            except ValueError as exc:
                raise CaseError("qT_next", str(exc)) from None
            given = "qT_next"
        else:
            wT = _finite_array("wT", wT, (3,), "a body rate [wx, wy, wz] (rad/s)")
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
        error = _actuator_error(actuator_scale_error, actuator_misalignment)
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
                raise CaseError(_MODEL_FIELDS.get(exc.field, "model_inertia"),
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
        return dataclasses.replace(self, actuator_error=_actuator_error(scale, misalignment))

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


class CaseBatch:
    """Cases of one duration and sample period stacked on a leading case axis (n cases).

    What a law is constructed from (a single case is a batch of one). Arrays are read-only
    views; quaternions ``[x, y, z, w]`` inertial to body, rates in body axes, SI units.

    Parameters
    ----------
    cases : Case or sequence of Case
        The cases; all must share ``duration`` and ``sample_period``.

    Attributes
    ----------
    cases : tuple of Case
    n : int
        Number of cases.
    duration, sample_period : float
        T and dt (s), common to the batch.
    n_samples : int
        Measurements N during the slew (T = N dt).
    inertia, inertia_inv : ndarray, shape (n, 3, 3)
        Inertia (kg m^2, body axes) and its inverse.
    momentum_bias : ndarray, shape (n, 3)
        Momentum bias (N m s, body axes).
    q0, qT, qT_next : ndarray, shape (n, 4)
        Initial attitude, target at T and target at T + dt.
    w0, wT : ndarray, shape (n, 3)
        Body rates at 0 and T (rad/s).
    max_torque_norm : ndarray, shape (n,)
        Bound on ``|M|`` (N m); ``inf`` for a case without a norm limit.
    max_torque_box : ndarray, shape (n, 3)
        Per-axis torque bounds (N m, body axes); ``inf`` for a case without a box limit.
    has_actuator_limit : bool
        Whether any case of the batch has a limit.
    actuator_gain : ndarray, shape (n, 3, 3)
        ``diag(1 + s) R_mis`` of each case's actuator error (identity without one): delivered
        torque = gain @ command, before saturation.
    has_actuator_error : bool
        Whether any case of the batch has an actuator error.
    """

    def __init__(self, cases):
        cases = (cases,) if isinstance(cases, Case) else tuple(cases)
        if not cases:
            raise ValueError("a CaseBatch needs at least one case")
        first = cases[0]
        for c in cases[1:]:
            if (c.duration, c.sample_period) != (first.duration, first.sample_period):
                raise ValueError("the cases of a CaseBatch must share duration and sample "
                                 f"period: {c.name!r} has ({c.duration}, {c.sample_period}), "
                                 f"{first.name!r} ({first.duration}, {first.sample_period})")
        self.cases = cases
        self.n = len(cases)
        self.duration = float(first.duration)
        self.sample_period = float(first.sample_period)
        self.n_samples = first.n_samples

        def stack(name):
            arr = np.array([getattr(c, name) for c in cases], dtype=float)
            arr.setflags(write=False)
            return arr

        self.inertia = stack("inertia")
        self.inertia_inv = stack("inertia_inv")
        self.momentum_bias = stack("momentum_bias")
        self.q0, self.w0 = stack("q0"), stack("w0")
        self.qT, self.wT, self.qT_next = stack("qT"), stack("wT"), stack("qT_next")
        limits = [c.actuator for c in cases]
        self.max_torque_norm = np.array([np.inf if a is None else a.norm_bound for a in limits])
        self.max_torque_box = np.array([(np.inf,) * 3 if a is None else a.box_bound
                                        for a in limits], dtype=float).reshape(self.n, 3)
        self.max_torque_norm.setflags(write=False)
        self.max_torque_box.setflags(write=False)
        self.has_actuator_limit = any(a is not None for a in limits)
        errors = [c.actuator_error for c in cases]
        self.has_actuator_error = any(e is not None for e in errors)
        self.actuator_gain = np.array([np.eye(3) if e is None else e.matrix for e in errors])
        self.actuator_gain.setflags(write=False)
        self._model = None

    def model_batch(self) -> "CaseBatch":
        """The batch a law is constructed on: the cases' models (:meth:`Case.model_case`).

        Returns
        -------
        CaseBatch
            This batch itself when no case has a model or an actuator error (the same object:
            nothing changes for such a batch), else a batch of the models, computed once.
        """
        if self._model is None:
            if any(c.model_case() is not c for c in self.cases):
                self._model = CaseBatch([c.model_case() for c in self.cases])
            else:
                self._model = self
        return self._model

    def __len__(self) -> int:
        return self.n

    def __repr__(self) -> str:
        return (f"CaseBatch(n={self.n}, duration={self.duration}, "
                f"sample_period={self.sample_period})")
