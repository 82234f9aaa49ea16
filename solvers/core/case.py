"""The slew case: one frozen object that every law and every solver consumes.

This module is the public face of the case: :class:`Case` (defined in
:mod:`solvers.core.case_data`), :class:`CaseBatch` (defined here), and the rules and
:class:`CaseError` (defined in :mod:`solvers.core.case_rules`), all importable from here.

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

The rules every case obeys (finite numbers, T a whole number of sample periods, a
physical, symmetric, positive-definite inertia, a bounded momentum bias, unit quaternions,
one target datum, a valid actuator limit) are enforced by :meth:`Case.build` and written
out in :mod:`solvers.core.case_rules`, with :class:`CaseError`.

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

import numpy as np

from .case_data import Case
from .case_rules import (
    MAX_BIAS_RATE,
    QUATERNION_NORM_TOLERANCE,
    CaseError,
    asymmetric_inertia,
    canonical_unit_quaternion,
    check_body,
    principal_moments,
    satisfies_triangle_inequality,
)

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
