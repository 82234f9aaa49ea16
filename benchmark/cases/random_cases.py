"""Seeded random slew cases for sweeps.

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates in body axes,
drawn in deg/s and stored in the :class:`~solvers.core.case.Case` in rad/s (as a case file would give
them, so :func:`benchmark.cases.casefile.dump_case` round-trips them exactly).
"""

from __future__ import annotations

import numpy as np

from solvers.core.attitude import quat_from_rotvec, quat_multiply
from solvers.core.case import Case, canonical_unit_quaternion

__all__ = ["random_cases", "random_case"]

_MAX_INERTIA_DRAWS = 10_000


def random_cases(
    n,
    seed,
    *,
    duration=180.0,
    sample_period=1.0,
    max_rate_deg_s=1.0,
    inertia_range=(1000.0, 5000.0),
    slew_angle_range_deg=(0.0, 180.0),
    spherical=False,
    momentum_bias_max=0.0,
) -> list[Case]:
    """Draw ``n`` reproducible random slew cases.

    Case ``i`` is drawn from its own generator,
    ``numpy.random.default_rng(numpy.random.SeedSequence(seed, spawn_key=(i,)))`` (the same as
    ``SeedSequence(seed).spawn(n)[i]``), so it depends on ``seed``, ``i`` and the keyword
    options but not on ``n``: ``random_cases(5, s)`` is the first five of
    ``random_cases(50, s)``, and the same arguments always give the same cases (same
    :attr:`Case.sha256`).

    Distributions, in the order they are drawn for each case:

    * **principal inertia** ``(I1, I2, I3)``: uniform on the part of the box
      ``inertia_range**3`` where the triangle inequality ``Ik <= Ii + Ij`` holds (rejection
      sampling); the inertia matrix is diagonal (body axes are principal axes). With
      ``spherical=True`` one moment uniform in ``inertia_range``, used for all three.
    * **q0**: uniform on SO(3) (Haar), a normalised standard Gaussian 4-vector.
    * **qT**: if ``slew_angle_range_deg`` is a pair ``(lo, hi)``, ``qT = q0 (x) exp(angle u)``
      with the eigen-angle uniform in ``[lo, hi]`` degrees and the axis ``u`` uniform on the unit
      sphere (body axes of q0); this is *not* Haar-distributed unless conditioned on the angle.
      If it is ``None``, qT is uniform on SO(3), independent of q0 (eigen-angle density
      ``(1 - cos a)/pi`` on [0, 180] deg).
    * **w0**, then **wT**: direction uniform on the sphere, magnitude uniform in
      ``[0, max_rate_deg_s]`` deg/s, independently. The target is given as wT (``qT_next`` is
      derived by a torque-free coast).
    * **momentum bias**: direction uniform, magnitude uniform in ``[0, momentum_bias_max]``
      N m s (always drawn, so the other draws do not depend on whether it is zero).

    Parameters
    ----------
    n : int
        Number of cases, >= 0.
    seed : int
        Non-negative integer seed.
    duration, sample_period : float
        T and dt in seconds, T a whole multiple of dt (checked by comparing T/dt with its
        rounding, relative tolerance 1e-9).
    max_rate_deg_s : float
        Upper bound of |w0| and |wT| (deg/s), >= 0.
    inertia_range : (float, float)
        Bounds ``(lo, hi)`` of each principal moment (kg m^2), ``0 < lo <= hi``.
    slew_angle_range_deg : (float, float) or None
        Bounds of the eigen-angle between q0 and qT (deg), ``0 <= lo <= hi <= 180``, or None
        for an independent uniform qT.
    spherical : bool
        Spherical bodies (``I = I1 * eye(3)``).
    momentum_bias_max : float
        Upper bound of the momentum-bias magnitude (N m s), >= 0.

    Returns
    -------
    list of Case
        Named ``random-<seed>-<i>``; ``source`` records the generator call that made them.

    Raises
    ------
    ValueError
        For invalid arguments.

    Examples
    --------
    >>> cases = random_cases(3, seed=7, slew_angle_range_deg=(30.0, 90.0))
    >>> [c.name for c in cases]
    ['random-7-0', 'random-7-1', 'random-7-2']
    """
    if isinstance(n, bool) or int(n) != n or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    return [
        random_case(
            seed, i, duration=duration, sample_period=sample_period,
            max_rate_deg_s=max_rate_deg_s, inertia_range=inertia_range,
            slew_angle_range_deg=slew_angle_range_deg, spherical=spherical,
            momentum_bias_max=momentum_bias_max,
        )
        for i in range(int(n))
    ]


def random_case(
    seed,
    index,
    *,
    duration=180.0,
    sample_period=1.0,
    max_rate_deg_s=1.0,
    inertia_range=(1000.0, 5000.0),
    slew_angle_range_deg=(0.0, 180.0),
    spherical=False,
    momentum_bias_max=0.0,
) -> Case:
    """Case ``index`` of :func:`random_cases` with the same ``seed`` and options.

    See :func:`random_cases` for the parameters and distributions.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise ValueError(f"index must be a non-negative integer, got {index!r}")
    # duration and sample_period obey the case's rules, checked by Case.build
    duration, sample_period = float(duration), float(sample_period)
    lo, hi = (float(v) for v in inertia_range)
    if not (np.isfinite(hi) and 0 < lo <= hi):
        raise ValueError(f"inertia_range must satisfy 0 < lo <= hi, got {inertia_range!r}")
    if slew_angle_range_deg is not None:
        a_lo, a_hi = (float(v) for v in slew_angle_range_deg)
        if not 0.0 <= a_lo <= a_hi <= 180.0:
            raise ValueError("slew_angle_range_deg must satisfy 0 <= lo <= hi <= 180, got "
                             f"{slew_angle_range_deg!r}")
    max_rate = float(max_rate_deg_s)
    bias_max = float(momentum_bias_max)
    if not (np.isfinite(max_rate) and max_rate >= 0):
        raise ValueError(f"max_rate_deg_s must be >= 0, got {max_rate_deg_s!r}")
    if not (np.isfinite(bias_max) and bias_max >= 0):
        raise ValueError(f"momentum_bias_max must be >= 0, got {momentum_bias_max!r}")

    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(index),)))

    moments = _draw_moments(rng, lo, hi, spherical)

    # attitudes normalised as Case.build does (so dump_case round-trips exactly)
    q0 = canonical_unit_quaternion(rng.standard_normal(4))
    if slew_angle_range_deg is None:
        qT = canonical_unit_quaternion(rng.standard_normal(4))
    else:
        angle = np.radians(rng.uniform(a_lo, a_hi))
        qT = quat_multiply(q0, quat_from_rotvec(angle * _unit_vector(rng)))

    # rates, drawn in deg/s like a case file
    w0_deg = rng.uniform(0.0, max_rate) * _unit_vector(rng)
    wT_deg = rng.uniform(0.0, max_rate) * _unit_vector(rng)
    bias = rng.uniform(0.0, bias_max) * _unit_vector(rng)

    options = (
        f"duration={duration!r}, sample_period={sample_period!r}, "
        f"max_rate_deg_s={max_rate!r}, inertia_range=({lo!r}, {hi!r}), "
        f"slew_angle_range_deg={_tuple_repr(slew_angle_range_deg)}, spherical={bool(spherical)}, "
        f"momentum_bias_max={bias_max!r}"
    )
    return Case.build(
        f"random-{int(seed)}-{int(index)}",
        moments,
        duration,
        sample_period,
        q0,
        np.radians(w0_deg),
        qT,
        wT=np.radians(wT_deg),
        momentum_bias=bias,
        description=f"random case {int(index)} of seed {int(seed)}",
        # the source names the module as it was at slewbench library v1 (benchmark.random_cases):
        # it is written into case files, the library's among them, whose values are frozen
        source=f"benchmark.random_cases.random_case({int(seed)}, {int(index)}, {options})",
    )


def _draw_moments(rng, lo, hi, spherical) -> np.ndarray:
    """Principal moments uniform on the part of ``[lo, hi]**3`` obeying the triangle inequality
    (rejection sampling), or one moment for all three axes of a spherical body."""
    if spherical:
        return np.full(3, rng.uniform(lo, hi))
    for _ in range(_MAX_INERTIA_DRAWS):
        moments = rng.uniform(lo, hi, size=3)
        if np.all(2.0 * moments <= np.sum(moments)):  # Ik <= Ii + Ij for every k
            return moments
    # pragma: no cover - acceptance probability is >= 1/2 for any 0 < lo <= hi
    raise RuntimeError("could not draw principal moments satisfying the triangle inequality")


def _unit_vector(rng) -> np.ndarray:
    """Uniform on the unit sphere (normalised Gaussian 3-vector)."""
    while True:
        v = rng.standard_normal(3)
        norm = np.linalg.norm(v)
        if norm > 1e-12:
            return v / norm


def _tuple_repr(pair) -> str:
    return "None" if pair is None else f"({float(pair[0])!r}, {float(pair[1])!r})"
