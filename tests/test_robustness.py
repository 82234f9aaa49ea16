"""The robustness study: draws, parts, statistics and the robust leaderboard.

The checks take other paths than the code they check: the nominal run is a plain batch of
one, the drawn bodies are checked with numpy's eigenvalues against the rules written out
here, and the recipe of a draw is recomputed from the documented generator.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from benchmark.studies.robustness import run_parts, run_robustness, statistics, summarize_draws
from benchmark.sweep.executors import LocalExecutor
from benchmark.studies.uncertainty import (BLOCK, STANDARD_UNCERTAINTY, Uncertainty, draw_perturbation,
                                   perturbed_case)
from solvers.core.attitude import quat_from_rotvec, rotation_matrix
from solvers.core.case import Case, CaseBatch
from solvers.simulators.batch import simulate_batch
from solvers.simulators.loop import SimulationOptions


def short_case(name="short", **changes):
    fields = dict(name=name, inertia=[30.0, 20.0, 15.0], duration=10.0, sample_period=1.0,
                  q0=[0.0, 0.0, 0.0, 1.0], w0=np.radians([0.5, 0.0, 0.2]),
                  qT=[0.0, 0.2588190451, 0.0, 0.9659258263], wT=np.radians([0.0, 0.1, 0.0]),
                  momentum_bias=[0.5, 0.0, 0.2])
    fields.update(changes)
    return Case.build(**fields)


def _physical(inertia, bias, allow=False):
    """The rules of a rigid body, written out (not solvers.core.case's code)."""
    inertia = np.asarray(inertia)
    if not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12 * np.max(np.abs(inertia))):
        return False
    m = np.linalg.eigvalsh(inertia)
    if m[0] <= 0:
        return False
    if not allow and any(m[k] > sum(m) - m[k] + 1e-9 * sum(m) for k in range(3)):
        return False
    return np.linalg.norm(bias) / m[0] <= 1.0


@pytest.mark.parametrize("inertia, allow", [
    ([1000.0, 1000.0, 1000.0], False),   # spherical (paper-1)
    ([1.0, 1.0, 2.0], False),            # a flat plate: the triangle inequality is an equality
    ([10.0, 10.0, 0.01], False),         # a thin rod: nearly degenerate too
    ([4500.0, 2500.0, 1500.0], True),    # paper-3's unphysical body: positive definite only
])
def test_every_drawn_body_is_physical(inertia, allow):
    case = short_case(inertia=inertia, allow_unphysical_inertia=allow, momentum_bias=None)
    level = Uncertainty(inertia_error=0.1, bias_error=0.001)
    attempts = []
    for d in range(200):
        p = draw_perturbation(case, level, 3, d)
        assert _physical(p.model_inertia, p.model_momentum_bias, allow)
        attempts.append(p.attempts)
    assert max(attempts) == 1  # the mass distribution is perturbed: nothing to redraw
    if inertia == [1.0, 1.0, 2.0]:  # a plate stays a plate
        m = np.linalg.eigvalsh(p.model_inertia)
        assert m[2] == pytest.approx(m[0] + m[1], rel=1e-12)


def test_moment_errors_have_the_stated_rms():
    """The moments' 1-sigma relative errors have an rms over the three moments of F."""
    case = short_case(inertia=[1407.8, 2071.9, 3444.9], momentum_bias=None)  # near-flat
    F = 0.05
    errors = []
    for d in range(1500):
        p = draw_perturbation(case, Uncertainty(inertia_error=F), 11, d)
        errors.append(np.linalg.eigvalsh(p.model_inertia) / [1407.8, 2071.9, 3444.9] - 1.0)
    rms = math.sqrt(np.mean(np.var(np.array(errors), axis=0)))
    assert rms == pytest.approx(F, rel=0.06)


def test_a_draw_is_the_documented_recipe():
    """Recompute draw d from numpy.random.default_rng([seed, d]) as docs/robustness.md says."""
    case = short_case(inertia=[1000.0, 1000.0, 1000.0], momentum_bias=[1.0, 2.0, 3.0])
    level = Uncertainty(inertia_error=0.05, bias_error=0.5, actuator_scale=0.01,
                        actuator_misalignment_deg=0.1)
    for d in range(5):
        z = np.random.default_rng([7, d]).standard_normal(BLOCK)
        p = draw_perturbation(case, level, 7, d)
        assert p.attempts == 1 and p.noise_seed == 7 + d
        # spherical truth: second moments 500 (1 + sqrt(2) F z_i), m_i' = s_j' + s_k'
        s2 = 500.0 * (1.0 + math.sqrt(2.0) * 0.05 * z[0:3])
        assert np.allclose(np.linalg.eigvalsh(p.model_inertia),
                           np.sort([s2[1] + s2[2], s2[0] + s2[2], s2[0] + s2[1]]), rtol=1e-13)
        assert np.allclose(p.model_momentum_bias, [1.0, 2.0, 3.0] + 0.5 * z[6:9], rtol=1e-15)
        gain = (1.0 + 0.01 * z[9:12])[:, None] * rotation_matrix(
            quat_from_rotvec(np.radians(0.1) * z[12:15]))
        drawn = perturbed_case(case, p)
        assert np.allclose(CaseBatch(drawn).actuator_gain[0], gain, rtol=0, atol=1e-15)
        assert np.array_equal(drawn.inertia, case.inertia)  # the truth is untouched
    # an asymmetric diagonal truth: axes turned by the rotation vector F z[3:6]
    case = short_case()
    z = np.random.default_rng([7, 0]).standard_normal(BLOCK)
    R = rotation_matrix(quat_from_rotvec(0.05 * z[3:6]))
    s2 = np.array([2.5, 12.5, 17.5])  # (30 + 20 + 15)/2 - m_i
    share = [(12.5**2 + 17.5**2) / 30**2, (2.5**2 + 17.5**2) / 20**2, (2.5**2 + 12.5**2) / 15**2]
    s2 = s2 * (1.0 + 0.05 / math.sqrt(np.mean(share)) * z[0:3])
    expected = R @ np.diag([s2[1] + s2[2], s2[0] + s2[2], s2[0] + s2[1]]) @ R.T
    p = draw_perturbation(case, Uncertainty(inertia_error=0.05), 7, 0)
    assert np.allclose(p.model_inertia, expected, rtol=0, atol=1e-12)
    assert p.actuator_scale is None and p.model_momentum_bias is not None


def test_zero_perturbation_is_the_nominal_run_bit_for_bit(tmp_path):
    case = short_case()
    p = draw_perturbation(case, Uncertainty(), 0, 0)
    assert perturbed_case(case, p) is case
    study = run_robustness([case], ["lagrange", "osculating-fd"], tmp_path, levels=[
        Uncertainty()], draws=3, seed=5, executor=LocalExecutor(1), progress=False,
        figure=False)
    for law in ("lagrange", "osculating-fd"):
        (nominal,) = simulate_batch([case], law)
        per = study["draws_data"][f"short/0/{law}"]
        assert per["J_M"] == [nominal.J_M]  # no error at all: the nominal case, run once
        assert per["err_T_deg"] == [nominal.err_T_deg]
    assert {r["draws"] for r in study["rows"]} == {1}
    # with noise: draw d is the nominal run with noise seed 5 + d
    study = run_robustness([case], ["lagrange"], tmp_path / "noisy", levels=[
        Uncertainty(noise_arcsec=30.0)], draws=2, seed=5, executor=LocalExecutor(1),
        progress=False, figure=False)
    for d in range(2):
        (nominal,) = simulate_batch([case], "lagrange",
                                    SimulationOptions(noise_arcsec=30.0, seed=5 + d))
        assert study["draws_data"]["short/0/lagrange"]["J_M"][d] == nominal.J_M


def test_statistics_and_the_completion_rule():
    st = statistics([1.0, None, 2.0, float("nan"), 3.0, 4.0])
    assert st == {"n": 4, "median": 2.5, "p90": pytest.approx(3.7), "p99": pytest.approx(3.97),
                  "worst": 4.0}
    ok = {"status": "ok", "J_matched": None, "matched_failed": False, "peak_torque": 1.0}
    records = [dict(ok, J_M=1.1, err_T_deg=0.01, rate_err_T_deg_s=0.01),
               dict(ok, J_M=0.2, err_T_deg=5.0, rate_err_T_deg_s=0.01),  # missed: cheap
               {"status": "diverged", "message": "x", "matched_failed": False}]
    row, per = summarize_draws(records, 1.0, 1e-12)
    assert row["completed"] == 1 and row["completion"] == pytest.approx(1 / 3)
    assert row["failures"] == 1 and row["ok"] == 2
    assert row["gap"]["n"] == 1 and row["gap"]["worst"] == pytest.approx(0.1)
    assert row["err_T_deg"]["n"] == 2 and row["err_T_deg"]["worst"] == 5.0
    assert per["gap"][1] == pytest.approx(-0.8)  # recorded, but not in the statistics


def test_resume_reuses_parts_and_gives_the_same_numbers(tmp_path, monkeypatch):
    import benchmark.studies.robustness.parts as rb

    monkeypatch.setattr(rb, "DRAWS_PER_PART", 2)
    cases = [short_case(), short_case("other", inertia=[25.0, 20.0, 18.0])]
    level = Uncertainty(inertia_error=0.05, actuator_scale=0.02, noise_arcsec=5.0)
    kwargs = dict(levels=[level], draws=3, seed=2, progress=False, figure=False)
    first = run_robustness(cases, ["lagrange"], tmp_path, executor=LocalExecutor(2), **kwargs)
    parts = sorted((tmp_path / "parts").glob("*.json"))
    assert len(parts) == 4  # 2 cases x ceil(3 / 2) parts
    parts[0].unlink()

    class Counting(LocalExecutor):
        ran = 0

        def run(self, tasks, options):
            Counting.ran += len(tasks)
            yield from super().run(tasks, options)

    again = run_robustness(cases, ["lagrange"], tmp_path, executor=Counting(1), **kwargs)
    assert Counting.ran == 1
    assert again["draws_data"] == first["draws_data"] and again["rows"] == first["rows"]
    on_disk = json.loads((tmp_path / "robustness.json").read_text())
    assert on_disk["rows"] == json.loads(json.dumps(first["rows"]))


def test_a_failing_part_is_a_result(tmp_path):
    from benchmark.studies.robustness import plan_parts

    case = short_case()
    parts, _ = plan_parts([case], [_law("lagrange")], [Uncertainty()], 2, 0,
                          SimulationOptions(), [None])
    parts[0].payload["simulation"] = "not options"  # simulate_batch raises on it
    stored = run_parts(parts, tmp_path, executor=LocalExecutor(1), progress=False)
    (record,) = stored.values()
    assert record["status"] == "error" and "Error" in record["message"]


def _law(name):
    from solvers.laws.registry import resolve_law

    return resolve_law(name)


def test_seeded_study_is_the_same_on_local_and_dask_executors(tmp_path):
    pytest.importorskip("distributed")
    from benchmark.sweep.executors import DaskExecutor

    case = short_case()
    kwargs = dict(levels=[STANDARD_UNCERTAINTY], draws=4, seed=1, progress=False, figure=False)
    local = run_robustness([case], ["lagrange"], tmp_path / "local",
                           executor=LocalExecutor(2), **kwargs)
    dask = run_robustness([case], ["lagrange"], tmp_path / "dask",
                          executor=DaskExecutor("local", workers=1), **kwargs)
    assert dask["draws_data"] == local["draws_data"]
    assert dask["perturbations"] == local["perturbations"]
    assert dask["executor"]["executor"] == "dask"


def test_command_writes_tables_and_figure_and_repeats(tmp_path):
    from benchmark.cases.casefile import dump_case
    from benchmark.cli import main

    path = tmp_path / "short.toml"
    path.write_text(dump_case(short_case()))
    out = []
    for k in range(2):
        argv = [str(path), "--laws", "lagrange", "--inertia-error", "0.02,0.1",
                "--noise-arcsec", "10", "--actuator-scale", "0.01", "--draws", "3", "--seed",
                "1", "--no-optimum", "--workers", "1", "--no-progress", "--out",
                str(tmp_path / f"run{k}")]
        assert main(["robustness", *argv]) == 0
        for name in ("robustness.md", "robustness.csv", "robustness_short.png"):
            assert (tmp_path / f"run{k}" / name).stat().st_size > 0
        out.append({**json.loads((tmp_path / f"run{k}" / "robustness.json").read_text()),
                    **json.loads((tmp_path / f"run{k}" / "robustness_draws.json").read_text())})
    assert out[0]["rows"] == out[1]["rows"] and out[0]["draws_data"] == out[1]["draws_data"]
    assert out[0]["perturbations"] == out[1]["perturbations"]
    assert [lv["inertia_error"] for lv in out[0]["levels"]] == [0.02, 0.1]
    # more inertia error, more terminal error for the same draws (common random numbers)
    worst = [r["err_T_deg"]["worst"] for r in out[0]["rows"]]
    assert worst[1] > worst[0]


def test_command_errors_are_one_line(tmp_path, capsys):
    from benchmark.cli import main

    assert main(["robustness", "paper-1", "--draws", "0", "--out", str(tmp_path)]) == 2
    assert "--draws" in capsys.readouterr().err
    assert main(["robustness", "paper-1", "--inertia-error", "0.1,x", "--out",
                 str(tmp_path)]) == 2
    assert "--inertia-error" in capsys.readouterr().err
    assert main(["robustness", "paper-1", "--actuator-scale", "-1", "--out",
                 str(tmp_path)]) == 2
    assert "--actuator-scale" in capsys.readouterr().err


def test_robust_leaderboard_ranks_by_completion_then_p90(tmp_path):
    from benchmark.cases.library import load_library
    from benchmark.studies.leaderboard.robust import rank_key, run_robust_leaderboard

    groups = [{"completion": 0.9, "gap": {"p90": 0.01}}, {"completion": 1.0, "gap": {"p90": 0.5}},
              {"completion": 1.0, "gap": {"p90": 0.1}}, {"completion": 1.0, "gap": {"p90": None}}]
    assert [groups.index(g) for g in sorted(groups, key=rank_key)] == [2, 1, 3, 0]
    entries = load_library(names=["lib-analytic-principal-02"])
    board = run_robust_leaderboard(entries, ["lagrange"], tmp_path, draws=2,
                                   executor=LocalExecutor(1), progress=False)
    (top,) = board["ranking"]
    assert top["runs"] == 2 and top["law"] == "lagrange" and board["complete"]
    assert board["uncertainty"]["inertia_error"] == 0.05 and board["uncertainty"]["seed"] == 1
    assert (tmp_path / "leaderboard-robust.md").read_text().count("lagrange") >= 2
    assert math.isfinite(top["gap"]["p90"])


@pytest.mark.slow
def test_paper_1_study_with_the_optimum_gives_the_same_numbers_twice(tmp_path, monkeypatch):
    """The issue's command (with --out): tables, a figure, gaps against the certified J*."""
    from benchmark.cli import main

    monkeypatch.chdir(tmp_path)
    runs = []
    for k in range(2):
        argv = ["robustness", "paper-1", "--laws", "lagrange,osculating", "--inertia-error",
                "0.05", "--noise-arcsec", "10", "--draws", "16", "--seed", "1", "--no-progress",
                "--out", f"run{k}"]
        assert main(argv) == 0
        assert (tmp_path / f"run{k}" / "robustness_paper-1.png").stat().st_size > 0
        runs.append(json.loads((tmp_path / f"run{k}" / "robustness.json").read_text()))
    assert runs[0]["rows"] == runs[1]["rows"]
    assert runs[0]["cases"][0]["optimum_status"] == "certified"
    for row in runs[0]["rows"]:
        assert row["completed"] == 16
        assert row["gap_matched"]["n"] == 16 and row["gap_matched"]["median"] > -1e-6
