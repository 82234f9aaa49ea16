"""Numeric core of slewbench: attitude math, interpolation polynomials, laws, simulator.

This package imports only numpy and scipy, except :mod:`solvers.optimum` (CasADi) and
:mod:`solvers.convex` (cvxpy), which are imported explicitly by the layers that need them.
"""

__version__ = "0.1.0"
