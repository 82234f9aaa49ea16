"""The mathematical core and the case: attitude kinematics, interpolation polynomials,
rigid-body dynamics, the Case and JSON-safe data (numpy and scipy only: no casadi,
cvxpy or matplotlib, enforced by tests/test_layers.py).
"""
