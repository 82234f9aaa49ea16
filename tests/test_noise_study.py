"""The noise study (benchmark/studies/noise.py): batch vs the per-case reference, percentiles,
matched optimum, bad input."""

import numpy as np
import pytest

from benchmark.cli import main
from benchmark.studies.noise import NOISE_LAWS, run_noise_study, summarize, terminal_deviation
from benchmark.run import RunOptions
from solvers.core.attitude import quat_from_rotvec, quat_multiply
from solvers.simulators.simulate import SimulationOptions, simulate


def test_percentiles_hand_checked():
    # 1..10: median (5 + 6)/2 = 5.5; p90 by linear interpolation at index 0.9 * 9 = 8.1 between
    # the sorted values 9 and 10: 9.1 (hand computed). None and nan (diverged draws) are dropped.
    vals = [7, 3, None, 10, 1, 5, float("nan"), 2, 9, 4, 8, 6]
    out = summarize(vals)
    assert out["median"] == pytest.approx(5.5, abs=1e-15)
    assert out["p90"] == pytest.approx(9.1, abs=1e-12)
    assert summarize([None, float("nan")]) == {"median": None, "p90": None}


def test_percentile_columns_of_the_study_are_those_of_its_draws(paper_cases):
    base = paper_cases["paper-1"].with_changes(duration=20.0)
    opts = RunOptions(laws=NOISE_LAWS, optimum=None, simulation=SimulationOptions(seed=5))
    study = run_noise_study(base, [30.0], opts, draws=5, laws=("lagrange",))
    row = study["rows"][0]
    J = sorted(study["draws_data"]["30/lagrange"]["J_M"])
    # 5 draws: median is the 3rd sorted value; p90 at index 3.6: J[3] + 0.6 (J[4] - J[3])
    assert row["J_M_median"] == J[2]
    assert row["J_M_p90"] == pytest.approx(J[3] + 0.6 * (J[4] - J[3]), rel=1e-14)
    assert row["gap_median"] is None and row["diverged"] == 0


def test_batched_study_equals_the_per_case_reference(paper_cases):
    """Each draw of the one-batch study is the reference simulate() with the same seed."""
    base = paper_cases["paper-1"].with_changes(duration=20.0)
    opts = RunOptions(laws=NOISE_LAWS, optimum=None, simulation=SimulationOptions(seed=11))
    study = run_noise_study(base, [0.0, 20.0], opts, draws=2)
    ref_opts = SimulationOptions(rtol=1e-11, atol=1e-13, noise_arcsec=20.0)
    for law in NOISE_LAWS:
        batched = study["draws_data"][f"20/{law}"]
        for k, seed in ((1, 12),):  # the second batch member: its own seed, not the first's
            ref = simulate(base, law, _with_seed(ref_opts, seed))
            assert batched["J_M"][k] == pytest.approx(ref.J_M, rel=1e-8), law
            assert batched["err_T_deg"][k] == pytest.approx(ref.err_T_deg, rel=1e-6, abs=1e-9)
        assert batched["J_M"][0] != batched["J_M"][1]  # each draw has its own noise stream


def _with_seed(options, seed):
    import dataclasses

    return dataclasses.replace(options, seed=seed)


def test_terminal_deviation_recovers_a_body_frame_rotation(paper_cases):
    case = paper_cases["paper-1"]
    dphi = np.array([1e-4, -2e-4, 3e-5])
    q = quat_multiply(case.qT, quat_from_rotvec(dphi))  # qT (x) exp(dphi): body-frame rotation
    got_phi, got_w = terminal_deviation(case, -q, np.asarray(case.wT) + [1e-3, 0, 0])
    assert np.allclose(got_phi, dphi, atol=1e-15) and np.allclose(got_w, [1e-3, 0, 0])


@pytest.mark.parametrize("values,draws", [("0,-1", "3"), ("0,abc", "3"), ("0,nan", "3"),
                                          ("0,10", "0")])
def test_bad_values_exit_2(values, draws, capsys, tmp_path):
    code = main(["sensitivity", "paper-1", "--param", "noise_arcsec", "--values", values,
                 "--draws", draws, "--no-optimum", "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: ")
    assert "--values" in err[0] or "--draws" in err[0]


@pytest.mark.slow
def test_matched_resolve_equals_a_full_matched_solve(paper_cases, tmp_path):
    """gap_matched's per-draw re-solve (exact_matched_J, warm start on the optimum's mesh) is the
    matched optimum run_case solves from scratch (cached_optimum with terminal=), to 1e-6; at
    the case's own terminal state it is J* itself."""
    from benchmark.studies.noise import exact_matched_J
    from benchmark.optimum_cache import cached_optimum
    from solvers.optimal_control.optimum import OptimumOptions

    base = paper_cases["paper-1"].with_changes(duration=60.0)
    optimum = cached_optimum(base, OptimumOptions(), None)
    assert exact_matched_J(base, optimum, base.qT, base.wT) == pytest.approx(optimum.J, rel=1e-8)
    sim = simulate(base, "lagrange", SimulationOptions(noise_arcsec=30.0, seed=2))
    full = cached_optimum(base, OptimumOptions(), None, warm_starts={"lagrange": sim.history},
                          terminal=(sim.q_T, sim.w_T))
    assert full.status == "certified"
    assert exact_matched_J(base, optimum, sim.q_T, sim.w_T) == pytest.approx(full.J, rel=1e-6)
