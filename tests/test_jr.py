"""Jr (Eq 64) against its analytic value on the eigen-axis cubic.

Reference (analytic): a spherical body slewing rest to rest through Phi in T along the cubic
phi(t) = Phi (3 s^2 - 2 s^3), s = t/T, has |w'| = (6 Phi / T^2) |1 - 2 s|, so
Jr(T) = integral of |w'| = 3 Phi / T. The osculating law follows this cubic exactly on this case
(tests/test_laws.py), so its Jr must equal 3 Phi / T up to the integration error.
"""

import pytest

from benchmark.cases.casefile import load_case, resolve_case
from solvers.simulators.simulate import simulate


def test_jr_of_the_eigen_axis_cubic():
    case = load_case(resolve_case("spherical-rest"))
    sim = simulate(case, "osculating")
    assert sim.status == "ok"
    assert sim.Jr == pytest.approx(3 * case.slew_angle / case.duration, rel=1e-4)
