"""Eqs 15-22 and 37-48 typed from the paper as printed, against sympy; the Fig 3 text's readings.

* Eqs 15-22 (first and second derivatives of the 4-point Lagrange basis) against sympy's
  derivatives of Eqs 11-14 typed from the paper: all agree except Eq 20.
* The tilde basis of Eqs 30-33 (p~0 = p0 + p-, r~0 = -dt p-, p~T = pT + p+, r~T = dt p+) is
  built by sympy from the 4-point Lagrange basis of Eqs 11-14 typed from the paper, differentiated
  in t and written in tau = t/dt, lambda = dt/T. Eqs 37-43 and 45-48 as printed equal it
  identically; Eq 44 as printed does not (the corrected form does). Neither side uses
  ``solvers/``.
* Fig 3 text, "less sensitive ... as the maneuver progresses": read for the largest of the three
  scaled sensitivities (or their sum), it holds (monotone from 4 to 1); read for each one, it
  fails for S_r(k|N) (``tests/test_sensitivity.py``).
"""

import numpy as np
import pytest
import sympy as sp

t, T, d, tau, lam = sp.symbols("t T d tau lambda", positive=True)

#: Eqs 11-14 as printed: p-, p0, pT, p+ at the nodes -dt, 0, T, T + dt
HAT = [
    -t * (t - T) * (t - T - d) / (d * (T + d) * (T + 2 * d)),
    (t - T) * (t - T - d) * (t + d) / (T * d * (T + d)),
    -t * (t + d) * (t - T - d) / (T * d * (T + d)),
    t * (t - T) * (t + d) / (d * (T + d) * (T + 2 * d)),
]
D = (1 + lam) * (1 + 2 * lam)

#: Eqs 37-48 as printed (t = tau lambda T, dt = lambda T): {(name, order): expression}
PRINTED = {
    ("p0", 0): (1 - tau * lam) * (1 + lam - tau * lam) * (1 + 2 * lam + 2 * tau * lam) / D,  # 37
    ("r0", 0): tau * lam * (1 - tau * lam) * (1 + lam - tau * lam) / D * T,  # 38
    ("pT", 0): tau * (1 + tau) * lam**2 * (3 + 2 * lam - 2 * tau * lam) / D,  # 39
    ("rT", 0): -tau * (1 + tau) * lam**2 * (1 - tau * lam) / D * T,  # 40
    ("p0", 1): -lam * (3 + 6 * tau + 2 * lam - 6 * tau**2 * lam) / D / T,  # 41
    ("r0", 1): (1 + lam - 4 * tau * lam - 2 * tau * lam**2 + 3 * tau**2 * lam**2) / D,  # 42
    ("pT", 1): lam * (3 + 6 * tau + 2 * lam - 6 * tau**2 * lam) / D / T,  # 43
    ("rT", 1): -lam * (1 + 2 * lam - 2 * tau * lam - 3 * tau**2 * lam) / D,  # 44 as printed
    ("p0", 2): -3 * (1 - 2 * tau * lam) / D * 2 / T**2,  # 45
    ("r0", 2): -2 * (2 + lam - 3 * tau * lam) / D / T,  # 46
    ("pT", 2): 3 * (1 - 2 * tau * lam) / D * 2 / T**2,  # 47
    ("rT", 2): -2 * (1 - lam - 3 * tau * lam) / D / T,  # 48
}
EQ = {("p0", 0): 37, ("r0", 0): 38, ("pT", 0): 39, ("rT", 0): 40, ("p0", 1): 41, ("r0", 1): 42,
      ("pT", 1): 43, ("rT", 1): 44, ("p0", 2): 45, ("r0", 2): 46, ("pT", 2): 47, ("rT", 2): 48}
EQ44_CORRECTED = -lam * (1 + 2 * tau - 2 * tau * lam - 3 * tau**2 * lam) / D


#: Eqs 15-22 as printed: {equation: (basis index in HAT, derivative order, expression)}
PRINTED_HAT = {
    15: (0, 1, -(3 * t**2 - 4 * T * t + T**2 - d * (2 * t - T)) / (d * (T + d) * (T + 2 * d))),
    16: (1, 1, (3 * t**2 + T**2 - d**2 - T * (4 * t + d)) / (T * d * (T + d))),
    17: (2, 1, -(3 * t**2 - T * (2 * t + d) - d**2) / (T * d * (T + d))),
    18: (3, 1, (t * (3 * t + 2 * d) - T * (2 * t + d)) / (d * (T + d) * (T + 2 * d))),
    19: (0, 2, -2 * (3 * t - 2 * T - d) / (d * (T + d) * (T + 2 * d))),
    20: (1, 2, 2 * (3 * t - T) / (T * d * (T + d))),
    21: (2, 2, -2 * (3 * t - T) / (T * d * (T + d))),
    22: (3, 2, 2 * (3 * t - T + d) / (d * (T + d) * (T + 2 * d))),
}


def test_eqs_15_to_22_as_printed_against_sympy():
    wrong = sorted(eq for eq, (i, order, printed) in PRINTED_HAT.items()
                   if sp.simplify(sp.diff(HAT[i], t, order) - printed) != 0)
    assert wrong == [20]  # Eqs 15-19 and 21-22 are right as printed
    assert sp.simplify(sp.diff(HAT[1], t, 2) - 2 * (3 * t - 2 * T) / (T * d * (T + d))) == 0


def _tilde_from_eqs_11_to_14():
    pm, p0, pT, pp = HAT
    tilde = {"p0": p0 + pm, "r0": -pm * d, "pT": pT + pp, "rT": pp * d}  # Eqs 30-33
    out = {}
    for name, expr in tilde.items():
        for order in range(3):
            out[name, order] = sp.diff(expr, t, order).subs({t: tau * lam * T, d: lam * T})
    return out


def test_eqs_37_to_48_as_printed_against_sympy():
    derived = _tilde_from_eqs_11_to_14()
    wrong = sorted(EQ[key] for key, printed in PRINTED.items()
                   if sp.simplify(derived[key] - printed) != 0)
    assert wrong == [44]  # Eqs 37-43 and 45-48 are right as printed
    assert sp.simplify(derived["rT", 1] - EQ44_CORRECTED) == 0


def test_the_largest_sensitivity_decreases_as_the_slew_progresses():
    from solvers.core.sensitivity import scaled_sensitivities

    lams = np.linspace(0.0, 1.0, 1001)  # lambda = dt / T_k grows as the slew progresses
    s = scaled_sensitivities(lams)
    stacked = np.vstack([s[k] for k in ("S_r_kk", "S_p_kN", "S_r_kN")])
    largest, total = stacked.max(axis=0), stacked.sum(axis=0)
    assert np.all(np.diff(largest) <= 0) and np.all(np.diff(total) < 0)
    assert largest[0] == pytest.approx(4.0) and largest[-1] == pytest.approx(1.0)
    assert np.any(np.diff(s["S_r_kN"]) > 0)  # the per-sensitivity reading fails for S_r(k|N)
