"""The optimal-control side: the certified minimum-torque optimum, its LGR and
Hermite-Simpson transcriptions (CasADi), the linearised convex programme
(cvxpy) and the optimum's parametric sensitivities.

One job per module (nothing is imported here, so ``import solvers.optimal_control`` stays light):

- the problem: :mod:`.problem` (scaled parameters, scale, control bound),
  :mod:`.slew_problem` (:class:`~.slew_problem.SlewProblem`) and :mod:`.model` (dynamics,
  boundary conditions, objective and bound rows as CasADi expressions);
- the NLPs: :mod:`.transcriptions` (:mod:`~.transcriptions.base`: layout, constraint assembly,
  IPOPT options, accepted exits, one solve; :mod:`~.transcriptions.lgr`,
  :mod:`~.transcriptions.hermite_simpson`, :mod:`~.transcriptions.free_time`) and
  :mod:`.backend` (each built once per mesh);
- the minimum-torque optimum: :mod:`.optimum` (the entry point
  :func:`~.optimum.solve_optimum`, re-exporting the public names of the pieces),
  :mod:`.options`, :mod:`.result`, :mod:`.guesses`, :mod:`.search`, :mod:`.second_order`,
  :mod:`.certify` (the one certification module, also used by the minimum time),
  :mod:`.feasibility`, :mod:`.family`;
- the minimum time: :mod:`.min_time`, :mod:`.min_time_collocation`, :mod:`.min_time_switching`;
- analyses and re-solves: :mod:`.optimum_sensitivity`, :mod:`.convex`, :mod:`.receding` and
  :mod:`.collocation_plan` (what the planners of :mod:`solvers.planners` use).
"""
