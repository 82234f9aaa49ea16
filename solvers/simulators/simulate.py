"""Closed-loop simulation of one case under one law (the adaptive reference path).

The law and the loop are shared with the batched simulator (:func:`solvers.simulators.loop.
run_loop`, contract in :mod:`solvers.laws`); what is particular here is the integrator,
:class:`~solvers.simulators.adaptive.AdaptiveIntegrator`: scipy's DOP853 separately over each
segment between a law's update times, at the tolerances of :class:`SimulationOptions`, with
J_M and Jr integrated as extra states and the saturation onsets located as events
(:mod:`solvers.simulators.adaptive`).

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally. Public metrics are in degrees, as in the paper.
"""

from __future__ import annotations

from ..core.case import CaseBatch
from ..laws.base import SlewLaw
from ..laws.registry import resolve_law
from .adaptive import AdaptiveIntegrator
from .loop import run_loop
from .measurement import ARCSEC, measure_attitude
from .results import SimulationOptions, SimulationResult

__all__ = ["SimulationOptions", "SimulationResult", "simulate", "measure_attitude",
           "AdaptiveIntegrator", "ARCSEC"]


def simulate(case, law="lagrange", options: SimulationOptions | None = None, **law_options):
    """Run one law on one case through the slew and the coast to T + dt.

    Parameters
    ----------
    case : Case
    law : str, type, LawSpec or SlewLaw
        A law name or spec, a law class or a :class:`~solvers.laws.registry.LawSpec`
        (:func:`solvers.laws.resolve_law`), or a law already constructed on
        ``case.model_case()`` (``case`` itself when it has no model: what the law believes;
        the simulation integrates ``case``, the truth).
    options : SimulationOptions, optional
    **law_options
        The law's options (not with a constructed law).

    Returns
    -------
    SimulationResult
        ``status`` ``"ok"``, ``"diverged"`` (with ``message`` and ``diverged_at``) or
        ``"error"`` (the law raised or broke the contract; ``message`` says which method).

    Raises
    ------
    LawSpecError
        Unknown law or option (an option value the constructor rejects is ``"error"``).
    """
    options = options or SimulationOptions()
    if isinstance(law, SlewLaw):
        if law_options:
            raise TypeError("law options go to the constructor: not with a constructed law")
        model = case.model_case()
        if law.cases.n != 1 or (law.cases.cases[0] is not model
                                and law.cases.cases[0].sha256 != model.sha256):
            raise ValueError(f"law {law.name!r} was constructed on other case(s) than "
                             f"{case.name!r}" + ("" if model is case else
                                                 " (a law is constructed on the case's "
                                                 "model: case.model_case())"))
        batch = law.cases if model is case else CaseBatch(case)
    else:
        law, batch = resolve_law(law, law_options), CaseBatch(case)
    (result,) = run_loop(batch, law, AdaptiveIntegrator(options.rtol, options.atol), options)
    return result
