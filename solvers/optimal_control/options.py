"""The options of the certified minimum-torque optimum (:func:`solvers.optimal_control.optimum.solve_optimum`).

Every tolerance of the search and of the certification, the meshes and the IPOPT settings of
the NLPs, as one frozen (hashable) dataclass whose :meth:`OptimumOptions.as_dict` is part of the
cache key of a solved optimum.
"""

from __future__ import annotations

import dataclasses

from .transcriptions.base import ipopt_options

__all__ = ["OptimumOptions"]


@dataclasses.dataclass(frozen=True)
class OptimumOptions:
    """Options of :func:`solve_optimum` (hashable; :meth:`as_dict` is used as a cache key).

    Attributes
    ----------
    mesh_intervals, degree : int
        LGR mesh of the search (uniform, ``mesh_intervals`` intervals of ``degree`` Radau points).
    ipopt_tol : float
        IPOPT ``tol`` on the scaled NLP.
    max_iter : int
        IPOPT iteration limit per solve.
    max_solve_seconds : float
        IPOPT ``max_wall_time`` per solve (s).
    search : bool
        Global search (all guesses, both signs). If False only the slerp guess towards the
        target quaternion *as given* is solved.
    windings : tuple of int
        Eigen-axis guesses turn ``theta + 2 pi m`` about the eigen-axis for each ``m``
        (``theta`` principal in [0, pi]; odd ``m`` reach ``-qT``).
    refine : bool
        Mesh refinement of the best optimum (required for ``status == "certified"``).
    mesh_tol : float
        Estimated relative error of J* (:func:`mesh_error_estimate`) that ends the refinement.
    max_refinements : int
        At most this many doublings of the mesh.
    resim_tol : float
        Relative agreement required between re-integrated J and J*.
    terminal_tol_deg, rate_tol_deg_s : float
        Re-integrated terminal attitude (eigen-angle, deg) and rate (deg/s) errors allowed.
    second_transcription : bool
        Run the Hermite-Simpson cross-check (required for ``"certified"``).
    hs_intervals : int
        Finer Hermite-Simpson mesh (the coarser one is half of it).
    second_tol : float
        Relative agreement required between the Hermite-Simpson J and J*.
    distinct_tol : float
        Two optima of the same sign are the same if their J agree to this relative tolerance.
    qp_guess : bool
        Add the linearised minimum-torque QP (:func:`solvers.optimal_control.convex.linearised_min_torque`,
        cvxpy) as one more start, named ``"qp"`` (only towards the case's own target).
    second_order : bool
        Second-order check of the best search optimum (:func:`second_order_check`, required for
        ``"certified"``): the reduced Hessian of the Lagrangian must be positive definite; at a
        saddle the search restarts along the directions of negative curvature.
    saddle_escapes : int
        At most this many rounds of restarts from saddles.
    mumps_permuting_scaling : int
        IPOPT's ``mumps_permuting_scaling`` of every NLP (0: none; IPOPT's default is 7, an
        automatic choice). The NLPs are solved in scaled variables, so the permuting scaling
        buys no accuracy here, while it costs most of the factorisation time of the
        Hermite-Simpson NLP (README, "Performance").
    mu_init_unbounded : float or None
        IPOPT's initial barrier parameter ``mu_init`` of the NLPs without a control bound (see
        :func:`solvers.optimal_control.transcriptions.lgr.nlp_ipopt_options`: their one
        inequality is inactive at every feasible point); None keeps IPOPT's default 0.1.
        Bounded NLPs always start at the default, since their bounds are active at the
        optimum.
    bounded_tol : float
        With an actuator limit that is active at the optimum, the mesh tolerance (instead of
        ``mesh_tol``) and the Hermite-Simpson agreement (instead of ``second_tol``). The
        torque of such an optimum has kinks where it meets and leaves the bound, so a uniform
        mesh converges at a low algebraic order (the error is estimated at the measured order,
        :func:`observed_order_error`) and the Hermite-Simpson cost is not extrapolated.

    Notes
    -----
    The IPOPT options (tol, max_iter, max_solve_seconds) are baked into the built NLP, so they
    are part of the NLP cache key: changing them builds (once) a new NLP for the mesh.
    """

    mesh_intervals: int = 20
    degree: int = 5
    ipopt_tol: float = 1e-12
    max_iter: int = 1000
    max_solve_seconds: float = 120.0
    search: bool = True
    windings: tuple = (-2, -1, 0, 1, 2)
    refine: bool = True
    mesh_tol: float = 1e-9
    max_refinements: int = 4
    resim_tol: float = 1e-7
    terminal_tol_deg: float = 1e-6
    rate_tol_deg_s: float = 1e-6
    second_transcription: bool = True
    hs_intervals: int = 200
    second_tol: float = 1e-7
    distinct_tol: float = 1e-6
    qp_guess: bool = False
    second_order: bool = True
    saddle_escapes: int = 3
    bounded_tol: float = 1e-6
    mumps_permuting_scaling: int = 0
    mu_init_unbounded: float | None = 1e-9

    def as_dict(self) -> dict:
        """The options as a plain dict (recorded in :attr:`OptimumResult.options`).

        Returns
        -------
        dict
            ``{field: value}`` for every field, ``windings`` as a list (JSON-safe).
        """
        d = dataclasses.asdict(self)
        d["windings"] = list(self.windings)
        return d

    def ipopt_options(self) -> dict:
        """The IPOPT options of every NLP these options build (part of the NLP cache key).

        Returns
        -------
        dict
            ``print_level`` 0, ``sb`` "yes", ``tol`` = ``ipopt_tol``, ``max_iter``,
            ``max_wall_time`` = ``max_solve_seconds`` (s), ``linear_solver`` "mumps",
            ``mumps_permuting_scaling`` and, unless None, ``mu_init_unbounded`` (applied by
            :func:`solvers.optimal_control.transcriptions.lgr.nlp_ipopt_options` to the NLPs
            without a control bound).
        """
        return ipopt_options(
            self.ipopt_tol, self.max_iter,
            max_wall_time=float(self.max_solve_seconds),
            linear_solver="mumps",
            mumps_permuting_scaling=int(self.mumps_permuting_scaling),
            **({} if self.mu_init_unbounded is None
               else {"mu_init_unbounded": float(self.mu_init_unbounded)}),
        )
