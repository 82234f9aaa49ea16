"""The slew case: one frozen object that every law and every solver consumes.

A :class:`Case` holds a rigid body and fixed-time boundary conditions, in SI units and radians:

* ``inertia`` (3, 3) kg m^2 and ``momentum_bias`` (3,) N m s, body axes;
* ``duration`` T (s) and ``sample_period`` dt (s), T a whole multiple of dt;
* ``q0``, ``qT`` unit quaternions ``[x, y, z, w]``, inertial to body;
* ``w0``, ``wT`` body rates (rad/s, body axes) at 0 and T;
* ``qT_next``, the attitude at T + dt reached from (qT, wT) by a torque-free coast.

The target rate is given by the case file either as ``qT_next`` (as in the paper) or as ``wT``;
the other is derived (NOTES section 4) and ``target_given`` records which. The lagrange law uses
(qT, qT_next); the osculating law and the optimum use (qT, wT). Changing the sample period with
:meth:`Case.with_sample_period` keeps (qT, wT) fixed and recomputes qT_next, which is the only
way to compare laws at different dt without silently changing the target rate.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from functools import cached_property

import numpy as np

from .attitude import eigen_angle, quat_normalize
from .dynamics import implied_target_rate, propagate_torque_free

__all__ = ["Case"]


def _frozen_array(values, shape) -> np.ndarray:
    arr = np.array(values, dtype=float).reshape(shape)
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
    """A fixed-time slew of a rigid body (see the module docstring for fields and units).

    Build one with :meth:`Case.build`, which validates shapes and derives the missing target
    datum; the raw constructor expects everything already consistent.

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
    ) -> "Case":
        """Create a case; exactly one of ``qT_next`` and ``wT`` (rad/s) must be given.

        ``inertia`` may be the three principal moments or a 3x3 matrix (kg m^2). Quaternions are
        normalised here; callers that must reject far-from-unit input check before.

        Parameters
        ----------
        name : str
            Case name.
        inertia : array_like, shape (3,) or (3, 3)
            Principal moments or the inertia matrix (kg m^2, body axes).
        duration : float
            Slew time T (s).
        sample_period : float
            Measurement period dt (s).
        q0, qT : array_like, shape (4,)
            Attitudes ``[x, y, z, w]`` (inertial to body) at 0 and T; normalised here.
        w0 : array_like, shape (3,)
            Body rate at 0 (rad/s, body axes).
        qT_next : array_like, shape (4,), optional
            Attitude at T + dt; the target rate wT is derived from it.
        wT : array_like, shape (3,), optional
            Body rate at T (rad/s, body axes); qT_next is derived from it.
        momentum_bias : array_like, shape (3,), optional
            Momentum bias (N m s, body axes); default zero.
        description, source : str
            Free text recorded with the case.

        Returns
        -------
        Case

        Raises
        ------
        ValueError
            Both or neither of ``qT_next`` and ``wT`` given, wrong shapes, or a ``qT_next`` that no
            torque-free motion reaches from ``qT`` in one sample period.
        """
        if (qT_next is None) == (wT is None):
            raise ValueError("give exactly one of qT_next and wT")
        inertia = np.asarray(inertia, dtype=float)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        inertia = _frozen_array(inertia, (3, 3))
        bias = _frozen_array(np.zeros(3) if momentum_bias is None else momentum_bias, (3,))
        q0 = _frozen_array(quat_normalize(np.asarray(q0, dtype=float)), (4,))
        qT = _frozen_array(quat_normalize(np.asarray(qT, dtype=float)), (4,))
        duration = float(duration)
        sample_period = float(sample_period)
        if qT_next is not None:
            qT_next = quat_normalize(np.asarray(qT_next, dtype=float))
            wT = implied_target_rate(qT, qT_next, inertia, bias, sample_period)
            given = "qT_next"
        else:
            wT = np.asarray(wT, dtype=float)
            qT_next, _ = propagate_torque_free(qT, wT, inertia, bias, sample_period)
            given = "wT"
        return cls(
            name=str(name),
            inertia=inertia,
            momentum_bias=bias,
            duration=duration,
            sample_period=sample_period,
            q0=q0,
            w0=_frozen_array(w0, (3,)),
            qT=qT,
            wT=_frozen_array(wT, (3,)),
            qT_next=_frozen_array(qT_next, (4,)),
            target_given=given,
            description=str(description),
            source=str(source),
        )

    def with_sample_period(self, sample_period: float) -> "Case":
        """Same body and (q0, w0, qT, wT); qT_next recomputed for the new sample period.

        Parameters
        ----------
        sample_period : float
            The new dt (s); the duration must remain a whole multiple of it.

        Returns
        -------
        Case
        """
        return Case.build(
            self.name, self.inertia, self.duration, sample_period, self.q0, self.w0, self.qT,
            wT=self.wT, momentum_bias=self.momentum_bias, description=self.description,
            source=self.source,
        )

    def with_changes(self, **changes) -> "Case":
        """Copy with fields replaced, keeping (qT, wT) and recomputing qT_next.

        Accepts the keyword arguments of :meth:`build` except ``qT_next``.

        Parameters
        ----------
        **changes
            Field name -> new value, with the units of :meth:`build`.

        Returns
        -------
        Case

        Raises
        ------
        ValueError
            ``qT_next`` or an unknown field given.
        """
        if "qT_next" in changes:
            raise ValueError("with_changes keeps wT and recomputes qT_next; pass wT instead")
        fields = dict(
            name=self.name, inertia=self.inertia, duration=self.duration,
            sample_period=self.sample_period, q0=self.q0, w0=self.w0, qT=self.qT, wT=self.wT,
            momentum_bias=self.momentum_bias, description=self.description, source=self.source,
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
            ``w0_deg_s``, ``qT`` and the given target datum (``qT_next`` or ``wT_deg_s``).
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
        return (
            f"Case({self.name!r}, T={self.duration:g} s, dt={self.sample_period:g} s, "
            f"slew={np.degrees(self.slew_angle):.3f} deg, sha256={self.sha256[:12]})"
        )
