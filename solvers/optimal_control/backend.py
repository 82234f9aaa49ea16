"""The built-once backend of the optimum: each NLP built once per mesh, the case passed as
parameters per solve (:func:`solvers.optimal_control.optimum.solve_optimum`,
:func:`solvers.optimal_control.family.solve_optimum_family`).

The backend is the one seam between the search and certification
(:func:`solvers.optimal_control.search.search_and_certify`) and the NLPs: the benchmark's
``casadi.Opti`` baseline supplies another object with the same three methods.
"""

from __future__ import annotations

from .transcriptions.base import solve_nlp
from .transcriptions.hermite_simpson import get_hs
from .transcriptions.lgr import get_lgr

__all__ = ["BuiltOnce"]


class BuiltOnce:
    """How :func:`~.optimum.solve_optimum` builds and solves its NLPs: each mesh built once
    (:mod:`.transcriptions.lgr`, :mod:`.transcriptions.hermite_simpson`), the case data passed
    as parameters per solve. :mod:`benchmark.optimum_baseline` has the same three methods.

    Parameters
    ----------
    options : OptimumOptions
        Their IPOPT options and degree are those of every NLP built.
    family : bool, optional
        Build the refinement and Hermite-Simpson meshes as SX (for a family of cases, which
        solves every mesh once per case) instead of mapped MX.
    """

    def __init__(self, options, family=False):
        self.ipopt = options.ipopt_options()
        self.degree = options.degree
        # A family solves every mesh once per case and optimum: the refinement and
        # Hermite-Simpson meshes, built for one solve as mapped MX graphs elsewhere, are then
        # worth building as SX, which evaluates faster (the benchmark's sweep_optimum target).
        self.family = bool(family)

    def layout(self, N, solved_once=False, bound_kind=None):
        """The LGR transcription of ``N`` intervals (built on first use, then cached).

        Parameters
        ----------
        N : int
            Mesh intervals.
        solved_once : bool, optional
            A refinement mesh (solved once per case): built as a mapped MX graph unless ``family``.
        bound_kind : str or None, optional
            ``None``, ``"box"`` or ``"norm"``: the control-bound variant.

        Returns
        -------
        LGRTranscription
        """
        return get_lgr(N, self.degree, self.ipopt, mapped=solved_once and not self.family,
                       bound_kind=bound_kind)

    def solve_lgr(self, tr, p, x0, kind, bound=None):
        """One solve of the LGR NLP ``tr`` for a case.

        Parameters
        ----------
        tr : LGRTranscription
            The mesh.
        p : ndarray
            The case's scaled parameters towards the signed target.
        x0 : ndarray
            Start (decision vector, scaled variables).
        kind : str
            ``"search"``, ``"screen"`` or ``"refine"`` (for the benchmarks' records).
        bound : ControlBound or None, optional
            The case's scaled control bound.

        Returns
        -------
        dict
            As :func:`~.transcriptions.base.solve_nlp`.
        """
        lbg, ubg = tr.constraint_bounds(bound)
        return solve_nlp(tr.solver, x0, p, lbg, ubg)

    def solve_hs(self, N, p, x0, bound=None):
        """One solve of the Hermite-Simpson NLP of ``N`` segments for a case.

        Parameters
        ----------
        N : int
            Mesh segments.
        p : ndarray
            The case's scaled parameters towards the signed target.
        x0 : ndarray
            Start (decision vector on the Hermite-Simpson columns).
        bound : ControlBound or None, optional
            The case's scaled control bound.

        Returns
        -------
        dict
            As :func:`~.transcriptions.base.solve_nlp`.
        """
        hs = get_hs(N, self.ipopt, None if bound is None else bound.kind, expanded=self.family)
        lbg, ubg = hs.constraint_bounds(bound)
        return solve_nlp(hs.solver, x0, p, lbg, ubg)
