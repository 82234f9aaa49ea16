"""A seeded stress family for the optimum: the corners where direct collocation gets hard.

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates in body axes
(rad/s in the :class:`~solvers.core.case.Case`); inertia in kg m^2, durations in s.

Each member is a :class:`StressCase`: the case, what kind of corner it is, and the analytic
eigen-axis cost where one is known. Members cover

* principal inertias from 0.01 kg m^2 (CubeSat) to 1e6 kg m^2 (the scale drawn log-uniformly);
  ratios from the spherical body through axisymmetric bodies to the flat body on the
  triangle-inequality equality ``I3 = I1 + I2``;
* slew angles from 0 to 180 degrees, exactly 0 and exactly 180 included;
* durations from 1 s to 3600 s (log-uniform);
* rest-to-rest slews about a principal axis (analytic eigen-axis cost ``12 I_k^2 Phi^2 / T^3``),
  rest-to-rest slews of a spherical body about any axis (the same formula with ``I_k = I``, the
  optimum), and tumbling starts and ends (no closed form).

For a rest-to-rest slew about a principal axis ``k`` the eigen-axis cubic (smoothstep angle) is
an extremal of the minimum-torque problem: no gyroscopic torque arises, and its cost is the
analytic value. It is the optimum of a spherical body. For other bodies it is only an upper
bound of J*: about the major axis of a flat or near-flat body it is a saddle, and a cheaper
path leaves the eigen-axis (inertia [10, 20, 30] kg m^2 at 150 degrees about z: J* = 0.3056
against the eigen-axis 0.3427).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from solvers.core.attitude import quat_from_rotvec, quat_multiply
from solvers.core.case import Case

__all__ = ["StressCase", "stress_cases", "eigen_axis_cost", "SHAPES"]

#: Principal-moment ratios (before the overall scale) of the body shapes the family draws.
SHAPES = {
    "spherical": (1.0, 1.0, 1.0),
    "prolate": (1.0, 1.0, 0.3),
    "oblate": (1.0, 1.0, 1.6),
    "flat": (1.0, 2.0, 3.0),  # I3 = I1 + I2, the triangle-inequality equality
    "flat-axisymmetric": (1.0, 1.0, 2.0),
    "near-flat": (1.0, 2.0, 2.97),
    "triaxial": None,  # drawn, triangle inequality with margin
}


@dataclasses.dataclass(frozen=True)
class StressCase:
    """One member of the stress family.

    Attributes
    ----------
    case : solvers.core.case.Case
        The slew.
    kind : str
        ``"principal"`` (rest to rest about principal axis ``axis``), ``"spherical"`` (rest to
        rest of a spherical body about any axis) or ``"tumbling"`` (nonzero start and end rates).
    shape : str
        Key of :data:`SHAPES`.
    axis : int or None
        Principal axis (0, 1, 2) of a ``"principal"`` member.
    eigen_axis_J : float or None
        Analytic cost of the eigen-axis cubic (N^2 m^2 s) for the rest-to-rest kinds: the
        optimum of a spherical body, an upper bound of J* otherwise.
    """

    case: Case
    kind: str
    shape: str
    axis: int | None
    eigen_axis_J: float | None


def eigen_axis_cost(moment, angle, duration) -> float:
    """Cost ``12 I^2 Phi^2 / T^3`` of the rest-to-rest eigen-axis cubic about a principal axis.

    Parameters
    ----------
    moment : float
        Principal moment of inertia about the slew axis, kg m^2.
    angle : float
        Eigen-angle Phi of the slew, rad.
    duration : float
        Duration T, s.

    Returns
    -------
    float
        The cost integral of M.M dt, N^2 m^2 s (the torque is ``I Phi s''(t/T) / T^2`` with
        the smoothstep ``s = 3 tau^2 - 2 tau^3``, whose squared second derivative integrates to
        12).
    """
    return 12.0 * float(moment) ** 2 * float(angle) ** 2 / float(duration) ** 3


def _moments(shape, rng):
    ratios = SHAPES[shape]
    if ratios is None:
        while True:
            r = rng.uniform(0.3, 1.0, 3)
            if all(r[k] <= 0.9 * (r.sum() - r[k]) for k in range(3)):
                return r / r.max()
    return np.asarray(ratios, dtype=float)


def stress_cases(n, seed=11) -> list[StressCase]:
    """Draw ``n`` reproducible members of the stress family.

    Member ``i`` is drawn from ``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,)))``
    so it depends on ``seed`` and ``i`` only (``stress_cases(5)`` is the start of
    ``stress_cases(50)``). The first members are the fixed corners, cycled in this order: a
    flat body about its major axis at 150 deg, exactly 0 deg, exactly 180 deg, a spherical body
    about a random axis, a tumbling start, a CubeSat-scale and a 1e6 kg m^2 body; then random
    members of every kind.

    Parameters
    ----------
    n : int
        Number of members.
    seed : int, optional
        Seed of the family.

    Returns
    -------
    list of StressCase
    """
    out = []
    for i in range(int(n)):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i,)))
        scale = 10.0 ** rng.uniform(-2.0, 6.0)
        duration = float(10.0 ** rng.uniform(0.0, np.log10(3600.0)))
        angle = float(np.radians(rng.uniform(0.0, 180.0)))
        kind = ("principal", "spherical", "tumbling")[int(rng.integers(3))]
        shape = list(SHAPES)[int(rng.integers(len(SHAPES)))]
        axis = int(rng.integers(3))
        corner = i % 10 if i < 10 else None
        if corner == 0:
            kind, shape, axis, angle = "principal", "flat", 2, np.radians(150.0)
        elif corner == 1:
            kind, angle = "principal", 0.0
        elif corner == 2:
            kind, angle = "principal", np.pi
        elif corner == 3:
            kind, shape = "spherical", "spherical"
        elif corner == 4:
            kind = "tumbling"
        elif corner == 5:
            kind, scale = "principal", 0.01
        elif corner == 6:
            kind, scale = "principal", 1e6
        elif corner == 7:
            kind, duration = "principal", 1.0
        elif corner == 8:
            kind, duration = "principal", 3600.0
        elif corner == 9:
            kind, shape, axis = "principal", "flat-axisymmetric", 2
        if kind == "spherical":
            shape = "spherical"
        moments = scale * _moments(shape, rng)
        q0 = rng.normal(size=4)
        q0 /= np.linalg.norm(q0)
        if kind == "principal":
            u = np.eye(3)[axis]
        else:
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            axis = None
        qT = quat_multiply(q0, quat_from_rotvec(angle * u))
        w0 = wT = np.zeros(3)
        if kind == "tumbling":
            # rates such that the drift over the slew is at most about a radian
            w0 = rng.normal(size=3)
            w0 *= rng.uniform(0.1, 1.0) / (np.linalg.norm(w0) * duration)
            wT = rng.normal(size=3)
            wT *= rng.uniform(0.1, 1.0) / (np.linalg.norm(wT) * duration)
        J_eigen = (eigen_axis_cost(moments[axis] if axis is not None else moments[0], angle,
                                   duration) if kind != "tumbling" else None)
        # A whole number of samples (a rule of Case), at least 4 and about 1 s apart.
        sample_period = duration / max(4, round(duration))
        case = Case.build(f"stress-{i:03d}-{kind}-{shape}", moments, duration,
                          sample_period, q0, w0, qT, wT=wT,
                          description=f"stress family seed {seed} member {i}: {kind}, {shape}, "
                                      f"angle {np.degrees(angle):.6g} deg")
        out.append(StressCase(case, kind, shape, axis, J_eigen))
    return out
