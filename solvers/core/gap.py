"""Relative optimality gaps that stay defined when the optimum costs (almost) nothing.

The one definition of the gap of a law against the optimum, used by ``slewbench run``, the
tables and the sweep aggregates, and of the relative change between two costs used by the
certification of the optimum (mesh refinement, re-integration, second transcription).

Costs are J = integral M.M dt in N^2 m^2 s. Their natural unit for a case is the cost scale
``I_c^2 / T^3`` with ``I_c = trace(I) / 3`` (the unit of the scaled NLP of
:mod:`solvers.optimal_control.transcriptions.lgr`; a rest-to-rest slew of one radian about a
principal axis of a spherical body of inertia ``I_c`` costs 12 of it). The *floor* is ``COST_FLOOR_REL`` times that
scale: an optimum below it (a zero-angle slew, J* = 0) has no meaningful relative gap, so the gap
is ``None`` and the absolute excess ``J - J*`` is what is reported.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["COST_FLOOR_REL", "cost_scale", "cost_floor", "relative_gap", "relative_change"]

#: Optima below ``COST_FLOOR_REL * I_c^2 / T^3`` get no relative gap (the cost of a slew of
#: about 3e-7 rad: below it J* is round-off of the NLP, not a cost).
COST_FLOOR_REL = 1e-12


def cost_scale(inertia, duration) -> float:
    """Natural cost unit ``(trace(I)/3)^2 / T^3`` of a case (N^2 m^2 s).

    Parameters
    ----------
    inertia : array_like, shape (3, 3) or (3,)
        Inertia matrix in body axes (or its principal moments), kg m^2.
    duration : float
        Slew duration T, s.

    Returns
    -------
    float
        The cost scale, N^2 m^2 s.
    """
    inertia = np.asarray(inertia, dtype=float)
    ic = float(np.trace(inertia) if inertia.ndim == 2 else np.sum(inertia)) / 3.0
    return ic**2 / float(duration) ** 3


def cost_floor(inertia, duration) -> float:
    """Cost below which an optimum is treated as zero for relative figures (N^2 m^2 s).

    Parameters
    ----------
    inertia : array_like, shape (3, 3) or (3,)
        Inertia matrix in body axes (or its principal moments), kg m^2.
    duration : float
        Slew duration T, s.

    Returns
    -------
    float
        ``COST_FLOOR_REL * cost_scale(inertia, duration)``.
    """
    return COST_FLOOR_REL * cost_scale(inertia, duration)


def relative_gap(J, J_star, floor):
    """Gap of a cost ``J`` against the optimum ``J_star``.

    Parameters
    ----------
    J : float or None
        Cost of the law, N^2 m^2 s.
    J_star : float or None
        Certified optimum, N^2 m^2 s.
    floor : float
        Optima at or below this (see :func:`cost_floor`) get no relative gap.

    Returns
    -------
    gap : float or None
        ``(J - J_star) / J_star``; ``None`` if either cost is missing or not finite, or if
        ``J_star <= floor``.
    excess : float or None
        The absolute excess ``J - J_star`` (N^2 m^2 s); ``None`` if either cost is missing.
    """
    if J is None or J_star is None:
        return None, None
    J, J_star = float(J), float(J_star)
    if not (math.isfinite(J) and math.isfinite(J_star)):
        return None, None
    excess = J - J_star
    if not J_star > floor:
        return None, excess
    return excess / J_star, excess


def relative_change(a, b, floor) -> float:
    """``|a - b| / max(|b|, floor)``: the relative difference of two costs, never 0/0.

    Parameters
    ----------
    a, b : float
        Costs, N^2 m^2 s (``b`` is the reference).
    floor : float
        Positive lower bound of the denominator (:func:`cost_floor`).

    Returns
    -------
    float
        The relative difference (absolute difference over ``floor`` when ``|b| <= floor``).
    """
    return abs(float(a) - float(b)) / max(abs(float(b)), float(floor))
