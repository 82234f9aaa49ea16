"""The linearised QP (cvxpy) as an initial guess for IPOPT: what it changes.

Measured (this solver, N = 20, degree 5): on paper case 2 the QP start converges in 10 IPOPT
iterations to the same local optimum as the slerp start (28 iterations), J = 393.91; on paper
case 3, 26 vs 62 iterations to J = 6267.76. It never finds the global optimum (338.83 and
5943.30, reached from guesses that wind the other way): the QP only knows the principal branch.
"""

import pytest

from benchmark.cases.casefile import load_case, resolve_case
from solvers.optimal_control.optimum import OptimumOptions, solve_optimum


@pytest.mark.parametrize("name", ["paper-2"])
def test_qp_guess_same_local_optimum_in_fewer_iterations(name):
    case = load_case(resolve_case(name))
    result = solve_optimum(case, OptimumOptions(search=False, qp_guess=True, refine=False,
                                                second_transcription=False))
    starts = {s["guess"]: s for s in result.starts}
    qp, slerp = starts["qp"], starts["slerp:eigen[+0]"]
    assert qp["converged"] and slerp["converged"]
    assert qp["J"] == pytest.approx(slerp["J"], rel=1e-9)
    assert qp["iterations"] < slerp["iterations"]


def test_qp_guess_is_off_by_default_and_recorded_in_options():
    assert OptimumOptions().qp_guess is False
    assert OptimumOptions(qp_guess=True).as_dict()["qp_guess"] is True
