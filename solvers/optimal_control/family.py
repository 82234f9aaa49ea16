"""Certified optima of whole families of cases (sweeps), with fewer solves.

Every result is certified exactly as by :func:`solvers.optimal_control.optimum.solve_optimum`;
only the starts differ: coarse-mesh screening, the nearest already solved case of the family
(:class:`NeighbourStore`), and matched re-solves started from the case's own optimum. Body
axes; quaternions ``[x, y, z, w]`` scalar last, inertial to body.
"""

from __future__ import annotations

import numpy as np

from ..core.attitude import quat_conjugate, quat_multiply, rotvec_from_quat
from .backend import BuiltOnce
from .options import OptimumOptions
from .problem import Scale
from .search import SearchPlan, search_and_certify

__all__ = ["solve_optimum_family", "NeighbourStore", "PROCESS_NEIGHBOURS"]


def _family_features(case):
    """Scaled description of a case for the nearest-neighbour warm start: the problem depends
    on q0 and qT only through q0^-1 qT, and on I, T through In, W0 = T w0, WT = T wT."""
    ic = Scale.of(case.inertia, case.duration).inertia
    rel = rotvec_from_quat(quat_multiply(quat_conjugate(case.q0), case.qT))
    return np.concatenate([np.diag(case.inertia) / ic, rel, case.w0 * case.duration,
                           case.wT * case.duration])


def _moved_solution(tr, solution, case, qT):
    """A neighbour's search solution as a start for ``case``: its attitudes rotated (left, in
    the inertial frame) so that they start at ``case.q0``; rates and torques (body frame,
    scaled) unchanged. Returns ``(sign, x0)`` with the sign of ``qT`` it ends nearest."""
    S, U = tr.unpack(solution["x"])
    L = quat_multiply(case.q0, quat_conjugate(solution["q0"]))
    q = quat_multiply(L, S[0:4].T)
    sign = 1 if np.dot(q[-1], qT) >= 0 else -1
    return sign, tr.pack(np.vstack([q.T, S[4:7]]), U)


class NeighbourStore:
    """Certified search solutions of solved cases, for nearest-neighbour warm starts.

    Each entry is ``(features, search solution)``: the case's scaled description
    (:func:`_family_features`) and :attr:`~.result.OptimumResult.search_solution`. The nearest
    entry (Euclidean in the features) on the same mesh, moved to start at the new case's
    ``q0`` (:func:`_moved_solution`), is a start of the new case's search.

    Parameters
    ----------
    entries : list, optional
        The list to hold the entries (used in place; a new one by default).
    capacity : int or None, optional
        Keep at most this many entries, the newest (None: all).
    """

    def __init__(self, entries: list | None = None, capacity: int | None = None):
        self.entries = [] if entries is None else entries
        self.capacity = capacity

    def __len__(self) -> int:
        return len(self.entries)

    def clear(self) -> None:
        """Forget every entry."""
        del self.entries[:]

    def add(self, case, solution: dict) -> None:
        """Add a case's certified search solution (the oldest entry leaves when full).

        Parameters
        ----------
        case : Case
        solution : dict
            Its :attr:`~.result.OptimumResult.search_solution`.
        """
        self.entries.append((_family_features(case), solution))
        if self.capacity is not None and len(self.entries) > self.capacity:
            del self.entries[0]

    def nearest(self, case, tr, qT):
        """The nearest entry on the mesh ``tr`` as a start of ``case``, or None.

        Parameters
        ----------
        case : Case
        tr : LGRTranscription
            The search mesh (entries solved on another mesh are skipped).
        qT : ndarray, shape (4,)
            The case's unit target attitude ``[x, y, z, w]`` (inertial to body).

        Returns
        -------
        (int, ndarray) or None
            ``(sign, x0)``, as :func:`_moved_solution`.
        """
        usable = [(f, sol) for f, sol in self.entries
                  if sol["N"] == tr.N and sol["x"].size == tr.n_decision]
        if not usable:
            return None
        feats = _family_features(case)
        j = int(np.argmin([np.linalg.norm(f - feats) for f, _ in usable]))
        return _moved_solution(tr, usable[j][1], case, qT)


#: The store of this process, for neighbour warm starts across calls (a sweep's worker solves
#: one task after another): bounded, newest last.
PROCESS_NEIGHBOURS = NeighbourStore(capacity=512)


def solve_optimum_family(cases, options: OptimumOptions | None = None, warm_starts=None,
                         matched=None, screen_intervals=8, screen_keep=2, neighbours=None):
    """Certified optima of a family of cases, and of each law's matched terminal state, fast.

    Every result is certified exactly as by :func:`solve_optimum` (second-order check, mesh
    refinement, re-integration, Hermite-Simpson); only the choice of starts differs:

    * the case's own optimum: the generic guesses and the laws' trajectories are screened on a
      coarse LGR mesh (``screen_intervals``) and only the ``screen_keep`` cheapest distinct
      coarse optima, plus the solution of the nearest already solved case of the family (in the
      scaled parameters In, q0^-1 qT, T w0, T wT), are solved on the search mesh;
    * a law's matched optimum (the terminal state the law reached): started from the case's
      own optimum and from the law's trajectory only (no generic guesses).

    The NLPs are built once per process (:func:`solvers.optimal_control.transcriptions.lgr.get_lgr`) and reused
    for every case; the refinement and Hermite-Simpson meshes are built as SX (the same NLPs,
    slower to build and faster to evaluate, which pays when every case solves them).

    Parameters
    ----------
    cases : sequence of Case
        The family.
    options : OptimumOptions, optional
        As for :func:`solve_optimum`.
    warm_starts : sequence of dict, optional
        Per case, ``{name: {"t", "q", "w", "M"}}`` trajectories (e.g. the laws' histories).
    matched : sequence of dict, optional
        Per case, ``{law: (q_T, w_T, trajectory)}``: the terminal state (quaternion ``[x, y, z,
        w]`` inertial to body, body rate rad/s) a law reached and its trajectory.
    screen_intervals : int, optional
        Coarse mesh of the screening (``None``: no screening).
    screen_keep : int, optional
        Coarse optima taken to the search mesh.
    neighbours : NeighbourStore or list, optional
        Store of solved cases searched for the nearest neighbour and added to (a list is
        the entries of a :class:`NeighbourStore` without a capacity, used in place); by
        default :data:`PROCESS_NEIGHBOURS`, so that successive calls in one worker (one per
        task of a sweep) warm-start from each other.

    Returns
    -------
    list of dict
        Per case ``{"optimum": OptimumResult, "matched": {law: OptimumResult}}``.
    """
    options = options or OptimumOptions()
    backend = BuiltOnce(options, family=True)
    tr = backend.layout(options.mesh_intervals)
    store = (PROCESS_NEIGHBOURS if neighbours is None else neighbours
             if isinstance(neighbours, NeighbourStore) else NeighbourStore(neighbours))
    out = []
    for i, case in enumerate(cases):
        warm = (warm_starts[i] if warm_starts is not None else None) or {}
        qT = np.asarray(case.qT, float) / np.linalg.norm(case.qT)
        extra = {}
        nearest = store.nearest(case, tr, qT)
        if nearest is not None:
            extra["neighbour"] = nearest
        plan = SearchPlan(guesses=True, screen_intervals=screen_intervals,
                          screen_keep=screen_keep, starts=extra)
        own = search_and_certify(case, options, warm, None, backend, plan)
        own_solution = own.search_solution
        if own.status == "certified" and own_solution is not None:
            store.add(case, own_solution)
        results = {"optimum": own, "matched": {}}
        for law, (q_T, w_T, traj) in ((matched[i] if matched is not None else None)
                                      or {}).items():
            starts = {}
            if own_solution is not None:
                qTl = np.asarray(q_T, float) / np.linalg.norm(q_T)
                sign = 1 if np.dot(own_solution["sign"] * qT, qTl) >= 0 else -1
                starts["own optimum"] = (sign, own_solution["x"])
            mplan = SearchPlan(guesses=own_solution is None, starts=starts)
            results["matched"][law] = search_and_certify(case, options, {law: traj},
                                                         (q_T, w_T), backend, mplan)
        out.append(results)
    return out
