"""The outcome of the certified minimum-torque optimum: :class:`OptimumResult` and the peak
torque figures it reports (N m, body axes)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..core.jsonsafe import json_safe

__all__ = ["OptimumResult", "peak_torque_figures", "PEAK_RTOL"]

#: A certified bounded optimum's torque exceeds the bound by at most this relative margin
#: (:attr:`OptimumResult.bound_utilisation`); the NLP holds it at the dense trajectory's times
#: (:func:`solvers.optimal_control.transcriptions.lgr.bound_points`), IPOPT to its tolerance.
PEAK_RTOL = 1e-6


def peak_torque_figures(M, limit=None) -> dict:
    """Peak torque of a torque history and the share of an actuator limit it uses.

    Parameters
    ----------
    M : array_like, shape (n, 3)
        Body torque (N m, body axes) at n times.
    limit : solvers.core.actuator.ActuatorLimit or None, optional
        The bound.

    Returns
    -------
    dict
        ``peak_torque`` (``max |M|``, N m), ``peak_torque_axes`` (``max |M_i|`` per axis, N m)
        and ``bound_utilisation`` (``max |M| / M_max`` for a norm bound, ``max_i |M_i| / M_i``
        for a box, None without a limit).
    """
    M = np.asarray(M, dtype=float)
    out = {"peak_torque": float(np.max(np.linalg.norm(M, axis=1))),
           "peak_torque_axes": [float(v) for v in np.max(np.abs(M), axis=0)],
           "bound_utilisation": None}
    if limit is not None:
        if limit.kind == "norm":
            out["bound_utilisation"] = out["peak_torque"] / limit.norm_bound
        else:
            out["bound_utilisation"] = float(np.max(np.abs(M) / np.asarray(limit.box_bound)))
    return out


#: Fields of :class:`OptimumResult` that :meth:`OptimumResult.to_dict` leaves out.
_NOT_SERIALISED = ("trajectory", "search_solution", "final_solution")


@dataclasses.dataclass
class OptimumResult:
    """Outcome of :func:`solve_optimum`.

    ``status`` is ``"certified"`` (every check passed), ``"unconverged"`` (an optimum was found
    but a certification check failed or was switched off; see ``message``), ``"failed"`` (no
    start converged; ``J`` is nan) or, for a case with an actuator limit, ``"infeasible"`` (the
    duration is shorter than the minimum time under the bound; ``message`` gives it, and
    ``certification`` holds ``min_time`` and ``lower_bound_T``, :func:`minimum_time_lower_bound`). ``J`` in N^2 m^2 s, ``sign`` is +1 if the optimum ends on
    ``+qT`` (the target as given) and -1 for ``-qT``. ``trajectory`` holds the collocation
    polynomials on a dense grid: ``t`` (s), ``q`` (n, 4) normalised, ``w`` (n, 3) rad/s body,
    ``M`` (n, 3) N m body.

    Attributes
    ----------
    status : str
        ``"certified"``, ``"unconverged"``, ``"failed"`` or ``"infeasible"``.
    message : str
        ``"all certification checks passed"``, else every failed or skipped check (joined by
        ``"; "``); for ``"failed"``, why each start's point was rejected.
    J : float
        The collocation cost J* (N^2 m^2 s) of the best optimum on the finest mesh whose
        solve was accepted; nan when ``"failed"``.
    rel_error : float or None
        Estimated relative mesh error of ``J`` (:func:`mesh_error_estimate`); None when no
        refinement was accepted (or refinement is switched off).
    sign : int
        +1 if the optimum ends on ``+qT``, -1 for ``-qT``; 0 when ``"failed"``.
    iterations : int
        IPOPT iterations of the search (every start, the screening and the saddle escapes) and
        of the mesh refinement (the Hermite-Simpson solves are counted in ``certification``).
    solve_seconds : float
        Wall time of the whole search and certification (s).
    local_optima : list of dict
        The distinct local optima found (:func:`distinct_local_optima`), cheapest first.
    resim : dict
        The re-integration check (:func:`certify_resimulation`): ``J``, ``err_T_deg``,
        ``rate_err_T_deg_s``, ``quat_norm_T``, ``rel_diff_J``; empty if it failed or no
        start converged.
    second_transcription_J : float or None
        The Richardson-extrapolated Hermite-Simpson J (N^2 m^2 s); None when switched off,
        when a Hermite-Simpson solve was rejected or when no start converged.
    options : dict
        :meth:`OptimumOptions.as_dict` of the options used.
    trajectory : dict
        ``t`` (n,) s, ``q`` (n, 4) ``[x, y, z, w]`` inertial to body, normalised, ``w`` (n, 3)
        rad/s body axes, ``M`` (n, 3) N m body axes: the collocation polynomials of the
        optimum on the final mesh, ``n = 10 N d + 1`` uniform times; empty when ``"failed"``.
    starts : list of dict
        One record per start on the search mesh (``guess``, ``sign``, ``J`` in N^2 m^2 s,
        ``status``, ``iterations``, ``converged``, ``seconds``, ``constraint_violation``,
        ``rejected`` when its point was not taken, ``second_order`` on the checked best
        one; a guess that could not be put on the mesh has status ``"not solved"``), plus
        one ``"screening"`` record when the starts were screened on a coarse mesh.
    certification : dict
        Details of the checks that were run: ``guess`` (the start of the best optimum),
        ``meshes`` (N and J of the search mesh and of each refinement), ``search_exit``,
        ``second_order``, ``collocation_quat_norm_T``, ``hermite_simpson`` (per mesh),
        ``second_rel_diff`` and, for a family of equal optima, ``degenerate_by_symmetry``;
        for a bounded case also ``bound_utilisation`` (dense trajectory) and
        ``bound_utilisation_fine`` (the torque polynomials on a 4x finer grid) and
        ``bound_active`` (whether the bound holds with equality anywhere at the search
        optimum, which selects the bounded tolerances); empty when
        ``"failed"``.
    peak_torque : float or None
        ``max_t |M(t)|`` (N m, Euclidean norm) on the dense trajectory, for every case with an
        optimum (bounded or not); None when ``"failed"`` or ``"infeasible"``.
    peak_torque_axes : list of float or None
        ``max_t |M_i(t)|`` per body axis (N m) on the dense trajectory.
    bound_utilisation : float or None
        For a case with an actuator limit, the largest share of the bound the optimum uses on
        the dense trajectory: ``max_t |M| / M_max`` (norm) or ``max_t max_i |M_i| / M_i``
        (box); 1 on the bound, and never above ``1 + 1e-6`` for a certified optimum
        (:data:`PEAK_RTOL`). None without a limit.

    search_solution : dict or None
        The best optimum on the search mesh: ``N`` (intervals of the search mesh), ``x`` (its
        LGR decision vector, scaled variables, :class:`~.transcriptions.lgr.LGRTranscription`
        layout), ``sign`` and the case's ``q0``; the warm start of a neighbour in
        :func:`~.family.solve_optimum_family`. None when ``"failed"``. Not in :meth:`to_dict`.
    final_solution : dict or None
        The optimum on the final (finest accepted) mesh: ``N``, ``degree``, ``x`` (the LGR
        decision vector, scaled variables, whose collocation polynomials ``trajectory``
        samples; layout :func:`~.transcriptions.lgr.lgr_layout`) and ``scale``
        (:class:`~.problem.Scale`: ``I_c`` and T, to physical units). None when ``"failed"``
        and for a result read back from a cache. Not in :meth:`to_dict`.
    """

    status: str
    message: str
    J: float
    rel_error: float | None
    sign: int
    iterations: int
    solve_seconds: float
    local_optima: list
    resim: dict
    second_transcription_J: float | None
    options: dict
    trajectory: dict = dataclasses.field(default_factory=dict, repr=False)
    starts: list = dataclasses.field(default_factory=list, repr=False)
    certification: dict = dataclasses.field(default_factory=dict)
    peak_torque: float | None = None
    peak_torque_axes: list | None = None
    bound_utilisation: float | None = None
    search_solution: dict | None = dataclasses.field(default=None, repr=False, compare=False)
    final_solution: dict | None = dataclasses.field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        """JSON-safe content, without the trajectory.

        Returns
        -------
        dict
            ``{field: value}`` for every field except ``trajectory``, ``search_solution`` and
            ``final_solution`` (arrays of the NLP), each value passed through
            :func:`solvers.core.jsonsafe.json_safe`.
        """
        out = {}
        for f in dataclasses.fields(self):
            if f.name in _NOT_SERIALISED:
                continue
            out[f.name] = json_safe(getattr(self, f.name))
        return out
