"""The mesh-refinement error estimate of the optimum against a finer mesh (independent)."""

import pytest

from benchmark.cases.casefile import load_case, resolve_case
from solvers.optimal_control.optimum import OptimumOptions, mesh_error_estimate, solve_optimum


def test_richardson_estimate_matches_the_error_measured_on_a_finer_mesh():
    case = load_case(resolve_case("paper-3"))
    result = solve_optimum(case, OptimumOptions(search=False, mesh_tol=0.0, max_refinements=2,
                                                second_transcription=False))
    meshes = result.certification["meshes"]
    assert [m["N"] for m in meshes] == [20, 40, 80]
    J20, J40, J80 = (m["J"] for m in meshes)
    estimate = mesh_error_estimate(J20, J40, degree=5)
    actual = abs(J40 - J80) / J80  # the N = 80 solution as reference for the N = 40 error
    assert actual / 3 < estimate < actual * 3
    # the estimate is far below the raw change: order 2d - 1 = 9 convergence
    assert estimate < abs(J40 - J20) / J40 / 100


def test_estimate_is_the_raw_change_outside_the_asymptotic_regime():
    assert mesh_error_estimate(1.0, 1.01, degree=5) == pytest.approx(0.01 / 1.01)
    assert mesh_error_estimate(1.0, 1.0 + 1e-8, degree=5) == pytest.approx(1e-8 / 511, rel=1e-6)
