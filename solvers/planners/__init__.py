"""Planning laws: closed-loop slew laws that plan with the optimal-control layer.

A planner is a :class:`~solvers.laws.base.SlewLaw` (the same contract, the same two
simulators) whose commands come from an optimal-control solution rather than from a closed
form. This layer sits above :mod:`solvers.laws` and :mod:`solvers.optimal_control`: it may
import :mod:`solvers.core`, :mod:`solvers.laws.base` and :mod:`solvers.optimal_control`, while
the plain laws of :mod:`solvers.laws` import only :mod:`solvers.core`. The optimal-control
modules (CasADi) are imported inside the planners' constructors, so importing this package
stays light.

- :mod:`solvers.planners.tvlqr`: plan the certified optimum once, track it with a
  time-varying LQR on the linearised error dynamics (law name ``"tvlqr"``);
- :mod:`solvers.planners.nmpc`: re-plan the minimum-torque problem from the measured state at
  every sample, warm-started (law name ``"nmpc"``).

Both are registered by name in :data:`solvers.laws.registry.BUILTIN_LAWS`.
"""
