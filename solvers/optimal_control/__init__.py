"""The optimal-control side: the certified minimum-torque optimum, its LGR and
Hermite-Simpson transcriptions (CasADi), the linearised convex programme
(cvxpy) and the optimum's parametric sensitivities.
"""
