"""``slewbench sweep``: spec validation, resumption, executors, failures and interruption.

Small sweeps (random T = 4 s slews, optimum off except in one test) keep this file fast on a
loaded machine. The reference for every comparison is an uninterrupted local sweep of the same
spec, compared row by row without the timing column (``seconds``); the results are
deterministic, so equality is exact.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from benchmark.cli import main
from benchmark.errors import InputError
from benchmark.sweep import DaskExecutor, LocalExecutor, read_results_csv, run_sweep
from benchmark.sweep.spec import load_spec, spec_from_dict
from sweep_faults import faulty

ROOT = Path(__file__).resolve().parent.parent

SMALL = """
name = "small"
laws = ["lagrange", "osculating"]
[options]
optimum = false
[random]
n = 4
seed = 11
duration = 4.0
sample_period = 1.0
max_rate_deg_s = 0.5
slew_angle_range_deg = [10.0, 120.0]
"""


def _write(path, text):
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def small_spec(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("spec") / "small.toml", SMALL)


@pytest.fixture(scope="module")
def reference(small_spec, tmp_path_factory):
    """Uninterrupted local sweep of SMALL (2 processes): the rows everything is compared to."""
    out = tmp_path_factory.mktemp("reference")
    summary = run_sweep(load_spec(small_spec), out, executor=LocalExecutor(2), progress=False)
    assert summary["complete"] and summary["failed"] == 0
    return read_results_csv(out / "results.csv"), out


def _no_partial_files(out):
    """Every visible result file parses completely (temporary files are hidden dot files)."""
    for path in Path(out).rglob("*.json"):
        json.loads(path.read_text())
    if (Path(out) / "results.csv").exists():
        rows = read_results_csv(Path(out) / "results.csv")
        assert all(len(row) == len(rows[0]) and None not in row.values() for row in rows)


# ------------------------------------------------------------------------------------------
# spec
# ------------------------------------------------------------------------------------------
def test_grid_is_a_cartesian_product_keeping_the_target_rate():
    spec = spec_from_dict({
        "options": {"optimum": False},
        "grid": {"base": "paper-1", "parameters": {"sample_period": [1.0, 0.5],
                                                   "w0_scale": [0.0, 2.0],
                                                   "inertia_asymmetry": [0.0, 0.5]}},
    })
    from benchmark.cases.casefile import load_case, resolve_case

    base = load_case(resolve_case("paper-1"))
    assert len(spec.cases) == 8 and spec.parameters == ("sample_period", "w0_scale",
                                                        "inertia_asymmetry")
    assert [sc.params["inertia_asymmetry"] for sc in spec.cases[:2]] == [0.0, 0.5]  # fastest
    for sc in spec.cases:
        c = sc.case
        assert c.sample_period == sc.params["sample_period"]
        np.testing.assert_allclose(c.wT, base.wT, rtol=0, atol=1e-15)  # wT kept (docs/interpretation.md)
        np.testing.assert_allclose(c.w0, sc.params["w0_scale"] * base.w0, rtol=1e-15)
        a = sc.params["inertia_asymmetry"]
        np.testing.assert_allclose(np.diag(c.inertia), 1000.0 * np.array([1 + a, 1, 1 - a]))
    assert len({sc.case.sha256 for sc in spec.cases}) == 8
    assert spec.cases[0].case.name == "paper-1@sample_period=1.0+w0_scale=0.0+inertia_asymmetry=0.0"


def test_random_family_matches_random_cases(small_spec):
    from benchmark.cases.random_cases import random_cases

    spec = load_spec(small_spec)
    direct = random_cases(4, 11, duration=4.0, sample_period=1.0, max_rate_deg_s=0.5,
                          slew_angle_range_deg=(10.0, 120.0))
    assert [sc.case.sha256 for sc in spec.cases] == [c.sha256 for c in direct]


@pytest.mark.parametrize("text, field, words", [
    ('[grid]\nbase = "paper-1"\n[grid.parameters]\n', "grid.parameters", "empty grid"),
    ('[grid]\nbase = "paper-1"\n[grid.parameters]\nsample_period = []\n',
     "grid.parameters.sample_period", "empty"),
    ('[grid]\nbase = "paper-1"\n[grid.parameters]\nsample_perod = [1.0]\n',
     "grid.parameters.sample_perod", "did you mean 'sample_period'"),
    ('[grid]\nbase = "paper-1"\n[grid.parameters]\nsample_period = [0.7]\n',
     "grid.parameters.sample_period[0]", "not a whole multiple of sample_period 0.7 s"),
    ('[grid]\nbase = "paper-1"\n[grid.parameters]\nw0_scale = ["x"]\n',
     "grid.parameters.w0_scale[0]", "expected a number"),
    ('[grid]\nbase = "paper-1"\n[grid.parameters]\ninertia_asymmetry = [0.7]\n',
     "grid.parameters.inertia_asymmetry[0]", "violate the triangle inequality"),
    ('laws = ["lagrang"]\n[random]\nn = 1\nseed = 0\n', "laws[0]", "did you mean 'lagrange'"),
    ('[options]\noptimun = false\n[random]\nn = 1\nseed = 0\n', "options.optimun",
     "did you mean 'optimum'"),
    ('[options]\noptimum = "no"\n[random]\nn = 1\nseed = 0\n', "options.optimum",
     "true or false"),
    ('[random]\nn = 2.5\nseed = 0\n', "random.n", "integer"),
    ('[random]\nn = 2\nseed = 0\nduration = 10.0\nsample_period = 3.0\n', "random.duration",
     "whole multiple"),
    ('[random]\nn = 1\nseed = 0\n[grid]\nbase = "paper-1"\n', None, "exactly one"),
    ('[grid]\nbase = "paper-9"\n[grid.parameters]\nw0_scale = [1.0]\n', "grid.base",
     "did you mean"),
])
def test_spec_errors_name_file_and_field(tmp_path, text, field, words):
    path = _write(tmp_path / "bad.toml", text)
    with pytest.raises(InputError) as info:
        load_spec(path)
    assert info.value.field == field and Path(info.value.path) == path
    assert words in str(info.value)


def test_spec_errors_via_the_command(tmp_path, capsys):
    bad = _write(tmp_path / "bad.toml",
                 '[grid]\nbase = "paper-1"\n[grid.parameters]\nspin = [1.0]\n')
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {bad}: grid.parameters.spin: unknown parameter 'spin'")
    assert "valid: inertia_scale" in err and "Traceback" not in err
    # a real process: exit status 2, one line, no traceback
    bad2 = _write(tmp_path / "bad2.toml", '[options]\nnoise_arcsec = -1\n[random]\nn = 1\n'
                                          'seed = 0\n')
    proc = subprocess.run([sys.executable, "-m", "benchmark", "sweep", str(bad2), "--out",
                           str(tmp_path / "o2")], capture_output=True, text=True, cwd=ROOT,
                          timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert f"{bad2}: options.noise_arcsec: must be >= 0" in proc.stderr


# ------------------------------------------------------------------------------------------
# outputs, resumption, executors
# ------------------------------------------------------------------------------------------
def test_outputs_and_aggregates(reference):
    rows, out = reference
    assert len(rows) == 8 and [r["law"] for r in rows[:2]] == ["lagrange", "osculating"]
    assert [r["index"] for r in rows[::2]] == ["0", "1", "2", "3"]
    assert all(r["status"] == "ok" and float(r["J_M"]) > 0 for r in rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["done"] == 4 and summary["git_commit"]
    assert summary["options"]["optimum"] is None and len(summary["options_sha256"]) == 64
    table = next(t for t in summary["aggregates"] if t["by"] == "all")
    for law in ("lagrange", "osculating"):
        values = [float(r["J_M"]) for r in rows if r["law"] == law]
        entry = next(e for e in table["rows"] if e["law"] == law)
        assert entry["median"] == pytest.approx(np.median(values), rel=1e-12)
        assert entry["p90"] == pytest.approx(np.percentile(values, 90), rel=1e-12)
        assert entry["worst"] == max(values)
    text = (out / "aggregate.md").read_text()
    assert "## J_M by slew_angle_deg" in text and "| median | p90 | worst |" in text
    assert len(list((out / "parts").glob("*.json"))) == 4


class _NoWork(LocalExecutor):
    def run(self, tasks, options):
        assert not tasks, "a complete sweep must recompute nothing"
        return iter(())


def test_rerun_recomputes_nothing(reference, small_spec, tmp_path):
    rows, out = reference
    before = {p: p.stat().st_mtime_ns for p in (out / "parts").iterdir()}
    summary = run_sweep(load_spec(small_spec), out, executor=_NoWork(1), progress=False)
    assert summary["complete"]
    assert {p: p.stat().st_mtime_ns for p in (out / "parts").iterdir()} == before
    assert read_results_csv(out / "results.csv") == rows


def test_dask_local_cluster_gives_the_same_rows(reference, small_spec, tmp_path):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        summary = run_sweep(load_spec(small_spec), tmp_path, progress=False,
                            executor=DaskExecutor(client=client))
    assert summary["complete"] and summary["executor"]["executor"] == "dask"
    assert read_results_csv(tmp_path / "results.csv") == reference[0]


def test_failures_are_rows_and_dead_workers_are_retried_once(reference, small_spec, tmp_path):
    spec = load_spec(small_spec)
    names = [sc.case.name for sc in spec.cases]
    marks = tmp_path / "marks"
    marks.mkdir()
    plan = {names[0]: "once", names[1]: "always", names[2]: "raise"}
    out = tmp_path / "out"
    summary = run_sweep(spec, out, executor=LocalExecutor(2, evaluate=faulty(plan, marks)),
                        progress=False)
    assert summary["done"] == 4 and summary["failed"] == 2
    rows = read_results_csv(out / "results.csv", drop=("seconds", "attempts"))
    ref = [{k: v for k, v in r.items() if k != "attempts"} for r in reference[0]]
    by_case = {}
    for row in rows:
        by_case.setdefault(row["case"], []).append(row)
    # crashed on the first attempt only: retried, result identical to the reference
    assert by_case[names[0]] == ref[0:2]
    assert {r["status"] for r in by_case[names[1]]} == {"worker-died"}
    assert "died twice" in by_case[names[1]][0]["message"]
    assert {r["status"] for r in by_case[names[2]]} == {"error"}
    assert "RuntimeError: injected fault" in by_case[names[2]][0]["message"]
    # unaffected case (it may have shared the broken pool: then it was retried alone)
    assert by_case[names[3]] == ref[6:8]
    attempts = {r["case"]: r["attempts"] for r in read_results_csv(out / "results.csv")}
    assert attempts[names[0]] == "2" and attempts[names[1]] == "2"
    # failures are kept on a rerun, recomputed with --retry-failed
    assert run_sweep(spec, out, executor=_NoWork(1), progress=False)["failed"] == 2
    summary = run_sweep(spec, out, executor=LocalExecutor(2), progress=False,
                        retry_failed=True)
    assert summary["failed"] == 0
    assert read_results_csv(out / "results.csv", drop=("seconds", "attempts")) == ref


def _parts(out):
    return len(list((Path(out) / "parts").glob("*.json")))


def _start(spec, out):
    # each task takes >= 0.5 s, however fast the simulator, so the kills land mid-sweep
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, str(ROOT / "tests" / "sweep_faults.py"), "0.5",
                             "sweep", str(spec), "--out", str(out), "--workers", "1",
                             "--no-cache"], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_interruptible)


def _interruptible():
    # A shell that starts the test suite in the background (`cmd &`) makes its children
    # ignore SIGINT, and Python then installs no KeyboardInterrupt handler: restore the
    # default disposition in the child, as an interactive terminal would have it.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_killed_sweep_resumes_to_the_uninterrupted_result(reference, small_spec, tmp_path):
    """SIGINT, SIGTERM then SIGKILL a real sweep process, after 1, 2, 3 parts; rerun to end."""
    for sig, parts, code in ((signal.SIGINT, 1, 130), (signal.SIGTERM, 2, 143),
                             (signal.SIGKILL, 3, -signal.SIGKILL)):
        proc = _start(small_spec, tmp_path)
        deadline = time.monotonic() + 120
        while _parts(tmp_path) < parts and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "sweep finished before it could be interrupted"
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == code, err
        assert "Traceback" not in err
        _no_partial_files(tmp_path)
        assert parts <= _parts(tmp_path) < 4
    proc = _start(small_spec, tmp_path)  # the rerun finishes it
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    assert read_results_csv(tmp_path / "results.csv") == reference[0]
    assert json.loads((tmp_path / "summary.json").read_text())["complete"]
    assert not list(tmp_path.rglob(".*.tmp"))


def test_optimum_on_gives_gaps(tmp_path):
    spec = _write(tmp_path / "opt.toml", """
laws = ["lagrange"]
[options]
optimum = true
matched_gap = false
max_solve_seconds = 60.0
[options.optimum_options]
search = false
mesh_intervals = 8
hs_intervals = 40
max_refinements = 2
[random]
n = 1
seed = 3
duration = 4.0
sample_period = 1.0
max_rate_deg_s = 0.2
slew_angle_range_deg = [10.0, 30.0]
""")
    summary = run_sweep(load_spec(spec), tmp_path / "out", executor=LocalExecutor(1),
                        progress=False, cache_dir=tmp_path / "cache")
    (row,) = read_results_csv(tmp_path / "out" / "results.csv")
    assert row["optimum_status"] == "certified" and row["status"] == "ok"
    J, J_star = float(row["J_M"]), float(row["J_star"])
    assert float(row["gap"]) == pytest.approx((J - J_star) / J_star, rel=1e-12)
    assert summary["options"]["optimum"]["search"] is False
    text = (tmp_path / "out" / "aggregate.md").read_text()
    assert "## gap, all cases" in text and " by all" not in text
    # gaps in percent, as `slewbench run` prints them (benchmark.report.tables: "{:+.4%}")
    assert f"| {float(row['gap']):+.4%} |" in text


def test_example_specs_load():
    for path in sorted((ROOT / "cases" / "sweeps").glob("*.toml")):
        spec = load_spec(path)
        assert spec.cases and spec.name == path.stem


def test_reference_simulator_fallback_matches_simulate(tmp_path, monkeypatch):
    """Without solvers.simulators.batch the sweep's numbers are exactly simulate()'s."""
    from benchmark.sweep import worker
    from solvers.simulators.simulate import simulate

    monkeypatch.setattr(worker, "_batch_simulator", lambda: None)
    spec = spec_from_dict({"laws": ["lagrange"], "options": {"optimum": False},
                           "random": {"n": 1, "seed": 5, "duration": 4.0,
                                      "sample_period": 1.0}})
    summary = run_sweep(spec, tmp_path, executor=LocalExecutor(1), progress=False)
    assert summary["simulator"] == {"simulator": "solvers.simulators.simulate.simulate"}
    (row,) = read_results_csv(tmp_path / "results.csv")
    assert float(row["J_M"]) == simulate(spec.cases[0].case, "lagrange").J_M


def test_a_second_sweep_on_the_same_directory_is_refused(small_spec, tmp_path):
    """Another process holding DIR/.lock: the sweep is refused with an input error."""
    from benchmark.errors import InputError

    tmp_path.mkdir(exist_ok=True)
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import fcntl, sys, time; h = open(sys.argv[1], 'a'); "
         "fcntl.lockf(h, fcntl.LOCK_EX); print('locked', flush=True); time.sleep(30)",
         str(tmp_path / ".lock")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(InputError, match="another sweep"):
            run_sweep(load_spec(small_spec), tmp_path, executor=LocalExecutor(1),
                      progress=False)
    finally:
        holder.kill()
        holder.wait()


def test_command_prints_outcome_and_paths_to_stdout(small_spec, tmp_path, capsys):
    """As `slewbench run` and docs/errors.md: results and file paths on stdout, progress on stderr."""
    out = tmp_path / "cmd"
    assert main(["sweep", str(small_spec), "--out", str(out), "--workers", "1",
                 "--no-progress"]) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert lines[0] == "4 of 4 cases, 0 failed"
    assert lines[1] == (f"wrote {out / 'results.csv'}, {out / 'summary.json'}, "
                        f"{out / 'aggregate.md'}")
    assert all(Path(p).is_file() for p in lines[1][len("wrote "):].split(", "))
    assert "wrote" not in captured.err
