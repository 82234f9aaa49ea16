"""Transcriptions of the slew problem (:mod:`solvers.optimal_control.problem`) into NLPs.

- :mod:`.base`: what every transcription shares: the decision-vector layout (states, then
  controls, column-major) with its pack / unpack, the assembly of the constraint vector and
  its bounds, the IPOPT options, the accepted IPOPT exits (:data:`.base.ACCEPTED_EXITS`), one
  solve (:func:`.base.solve_nlp`) and its acceptance test;
- :mod:`.lgr`: Legendre-Gauss-Radau collocation (fixed final time), the search and
  certification mesh of the optimum;
- :mod:`.hermite_simpson`: separated Hermite-Simpson, the independent second transcription of
  the certification;
- :mod:`.free_time`: the minimum time's NLPs, free-final-time LGR and the switch-time
  (Runge-Kutta phase) problem, with leading time variables and variable bounds.

Each subclass of :class:`.base.Transcription` adds only its defects and its quadrature. The
NLPs are built once per mesh and cached in-process (:func:`clear_built_nlps` forgets them).
"""

from .base import ACCEPTED_EXITS, FEASIBILITY_TOL, Transcription, constraint_violation

__all__ = ["ACCEPTED_EXITS", "FEASIBILITY_TOL", "Transcription", "constraint_violation",
           "clear_built_nlps"]


def clear_built_nlps() -> None:
    """Forget every built NLP of this process (LGR, its second-order derivatives and
    Hermite-Simpson), so that the next solve pays its builds (used by the benchmarks)."""
    from . import hermite_simpson, lgr

    lgr._CACHE.clear()
    lgr._DERIVATIVES.clear()
    hermite_simpson._CACHE.clear()
