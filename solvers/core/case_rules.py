"""The rules of a slew case, written once: every way of making a case obeys them.

:meth:`solvers.core.case.Case.build` applies these checks to every case, whichever front end
made it (a case file, a sweep grid, a random family, a sensitivity study,
:meth:`~solvers.core.case.Case.with_sample_period`, :meth:`~solvers.core.case.Case.with_changes`,
library code), so all get the same checks and the same messages. A violation raises
:class:`CaseError` (a ``ValueError``) naming the offending field of the case; front ends
translate it into their own terms (``error: <file>: <field>: <what>``).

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
  (:func:`canonical_unit_quaternion`), so the :attr:`~solvers.core.case.Case.sha256` of a case built in code, of
  the same case written to a file and read back, and of a copy made by :meth:`~solvers.core.case.Case.with_changes` are
  the same;
* exactly one of ``qT_next`` and ``wT``, and a ``qT_next`` that a torque-free motion reaches;
* ``max_torque`` (the actuator limit), when given, one positive finite number or three.

Units: inertia kg m^2 and momentum bias N m s (body axes), times s, rates rad/s (body axes),
quaternions ``[x, y, z, w]`` inertial to body.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .actuator import ActuatorError
from .attitude import quat_normalize

__all__ = [
    "CaseError",
    "check_body",
    "check_whole_multiple",
    "checked_array",
    "checked_time",
    "checked_unit_quaternion",
    "checked_actuator_error",
    "canonical_unit_quaternion",
    "principal_moments",
    "satisfies_triangle_inequality",
    "asymmetric_inertia",
    "QUATERNION_NORM_TOLERANCE",
    "MAX_BIAS_RATE",
    "MODEL_FIELDS",
]

QUATERNION_NORM_TOLERANCE = 1e-3
#: Largest momentum bias per unit of the smallest principal moment, ``|h| / I_min`` (rad/s).
MAX_BIAS_RATE = 1.0
_SYMMETRY_RTOL = 1e-9  # |I - I^T| <= rtol * max|I|; within it the matrix is symmetrised
_TRIANGLE_RTOL = 1e-9  # I_k <= I_i + I_j + rtol * (I_1 + I_2 + I_3): thin rods and plates pass
_MULTIPLE_RTOL = 1e-9  # |T - N dt| <= rtol * T


class CaseError(ValueError):
    """A case that breaks one of the rules of :mod:`solvers.core.case_rules`.

    Parameters
    ----------
    field : str
        The :class:`~solvers.core.case.Case` field (argument of
        :meth:`~solvers.core.case.Case.build`) at fault: ``"inertia"``,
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
    change its :attr:`~solvers.core.case.Case.sha256`. This returns ``q / |q|`` if that is a fixed point of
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


def checked_array(field, values, shape, what) -> np.ndarray:
    """``values`` as a float array of ``shape`` with every element finite.

    Parameters
    ----------
    field : str
        The case field that a :class:`CaseError` names.
    values : array_like
        What was given.
    shape : tuple of int
        The required shape.
    what : str
        What the field holds, for the message (e.g. ``"a body rate [wx, wy, wz] (rad/s)"``).

    Returns
    -------
    ndarray
        A new float array of ``shape``.

    Raises
    ------
    CaseError
        Not convertible to floats, another shape, or a NaN or infinite element (named).
    """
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


def checked_time(field, value) -> float:
    """``value`` as a positive, finite number of seconds.

    Parameters
    ----------
    field : str
        The case field that a :class:`CaseError` names (``"duration"``, ``"sample_period"``).
    value : float
        What was given (s).

    Returns
    -------
    float
        The time (s).

    Raises
    ------
    CaseError
        Not a number, not finite, or not positive.
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise CaseError(field, f"expected a number of seconds, got {value!r}") from None
    if not math.isfinite(x):
        raise CaseError(field, f"{_fmt_bad(x)} is not allowed; values must be finite")
    if x <= 0.0:
        raise CaseError(field, f"must be positive, got {x:g} s")
    return x


def checked_unit_quaternion(field, values) -> np.ndarray:
    """``values`` as a unit quaternion ``[x, y, z, w]`` that normalisation leaves unchanged.

    Parameters
    ----------
    field : str
        The case field that a :class:`CaseError` names (``"q0"``, ``"qT"``, ``"qT_next"``).
    values : array_like, shape (4,)
        What was given, norm within :data:`QUATERNION_NORM_TOLERANCE` of 1.

    Returns
    -------
    ndarray, shape (4,)
        :func:`canonical_unit_quaternion` of ``values``.

    Raises
    ------
    CaseError
        Not four finite numbers, all zeros, or a norm too far from 1.
    """
    q = checked_array(field, values, (4,), "a quaternion [x, y, z, w]")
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
        moments = checked_array(field, arr, (3,), shape_msg)
        if np.min(moments) <= 0.0:
            raise CaseError(field, "inertia is not positive definite: principal moments "
                                   f"must be positive, got {_fmt_list(moments)}")
        matrix = np.diag(moments)
    else:
        matrix = checked_array(field, arr, (3, 3), shape_msg)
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
            checked_array(bias_field, momentum_bias, (3,),
                          "a momentum bias [hx, hy, hz] (N m s)"))
    nutation = float(np.linalg.norm(bias) / np.min(np.linalg.eigvalsh(inertia)))
    if nutation > MAX_BIAS_RATE:
        raise CaseError(bias_field,
                        f"|h|/I_min = {nutation:.3g} rad/s exceeds {MAX_BIAS_RATE:g} rad/s: "
                        "the bias would spin the body faster than any slew (check the "
                        "units: N m s)")
    return inertia, bias


#: The case fields of a model's body, by the name :func:`check_body` gives the truth's.
MODEL_FIELDS = {"inertia": "model_inertia", "momentum_bias": "model_momentum_bias"}


def checked_actuator_error(scale, misalignment):
    """The actuator error of the build arguments, or ``None`` for an exact actuator.

    Parameters
    ----------
    scale : array_like of 3 float or None
        Scale-factor error per body axis (relative, each > -1).
    misalignment : array_like of 3 float or None
        Misalignment rotation vector (rad, body axes).

    Returns
    -------
    ActuatorError or None

    Raises
    ------
    CaseError
        ``field`` ``"actuator_scale_error"`` or ``"actuator_misalignment"``: the one at fault.
    """
    try:
        ActuatorError.from_values(scale=scale)
    except ValueError as exc:
        raise CaseError("actuator_scale_error", str(exc)) from None
    try:
        ActuatorError.from_values(misalignment=misalignment)
    except ValueError as exc:
        raise CaseError("actuator_misalignment", str(exc)) from None
    return ActuatorError.from_values(scale, misalignment)


def check_whole_multiple(duration, sample_period) -> None:
    """The slew time is a whole number N >= 1 of sample periods, ``|T - N dt| <= 1e-9 T``.

    Parameters
    ----------
    duration, sample_period : float
        T and dt (s), both positive (:func:`checked_time`).

    Raises
    ------
    CaseError
        ``field = "duration"`` when T is not such a multiple.
    """
    n = round(duration / sample_period)
    if n < 1 or abs(duration - n * sample_period) > _MULTIPLE_RTOL * duration:
        raise CaseError("duration", f"duration {duration:g} s is not a whole multiple of "
                                    f"sample_period {sample_period:g} s")
