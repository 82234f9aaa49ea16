"""Numeric side of slewbench, in layers that import only downwards.

- :mod:`solvers.core`: attitude kinematics, interpolation polynomials, rigid-body dynamics,
  the :class:`~solvers.core.case.Case` and JSON-safe data; numpy and scipy only;
- :mod:`solvers.laws`: the closed-loop slew laws (Lagrange interpolation, osculating);
- :mod:`solvers.simulators`: the closed-loop simulators (per-case reference, batched);
- :mod:`solvers.optimal_control`: the certified optimum, its transcriptions and analyses
  (CasADi, cvxpy), imported only by the code that needs them;
- :mod:`solvers.planners`: the planning laws (``tvlqr``, ``nmpc``), which plan with
  :mod:`solvers.optimal_control` and obey the law contract of :mod:`solvers.laws.base`.

Who may import whom: core imports nothing else of the tree; laws and optimal_control import
only core; the simulators import core and laws; the planning laws (:mod:`solvers.planners`,
where that package exists) import core, laws and optimal_control; nothing here imports
``benchmark`` or ``slewbench``, and no module imports in a circle. No module outside
:mod:`solvers.optimal_control` imports casadi, cvxpy or matplotlib. tests/test_layers.py checks
all of it (the rules from the source of every module, the heavy imports in a fresh
interpreter).
"""

__version__ = "0.1.0"
