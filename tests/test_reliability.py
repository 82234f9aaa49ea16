"""Reliability of ``slewbench run``: failures are results, runs are deterministic, the optimum
cache is never trusted blindly, and result files are written atomically with provenance.

Cases are built in ``tmp_path`` with durations of 10 s so the whole file stays short on a loaded
machine; only the solver-failure test uses the shipped ``spherical-rest`` case (its solves are
cut off after 1e-4 s). Expected values come from the definitions (exit codes documented in
``benchmark/cli/``, the cache contract in ``benchmark/optimum_cache.py``), not from captured
output.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmark import io as bio
from benchmark import optimum_cache
from benchmark.cases.casefile import load_case
from benchmark.cli import main
from benchmark.optimum_cache import CachedOptimum, cache_key, cached_optimum
from benchmark.run import RunOptions, run_case, write_run
from solvers.optimal_control.optimum import OptimumOptions, OptimumResult

ROOT = Path(__file__).resolve().parent.parent

# 60 deg about z, rest to rest, spherical body: a certified optimum in a few seconds
SPHERE = """\
name = "{name}"
[body]
inertia = [10.0, 10.0, 10.0]
[slew]
duration = 10.0
sample_period = 1.0
q0 = [0.0, 0.0, 0.0, 1.0]
w0 = [0.0, 0.0, 0.0]
qT = [0.0, 0.0, 0.5, 0.8660254037844386]
wT = [0.0, 0.0, 0.0]
"""

# Body spinning away at 200 deg/s from a target 170 deg about z: the osculating law's target
# rotation vector runs past 360 deg and the law diverges.
DIVERGING = """\
name = "spin-away"
[body]
inertia = [100.0, 100.0, 100.0]
[slew]
duration = 10.0
sample_period = 1.0
q0 = [0.0, 0.0, 0.0, 1.0]
w0 = [0.0, 0.0, -200.0]
qT = [0.0, 0.0, {s}, {c}]
wT = [0.0, 0.0, 0.0]
""".format(s=math.sin(math.radians(85.0)), c=math.cos(math.radians(85.0)))


def _write_case(tmp_path, text, name="sphere"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text.format(name=name) if "{name}" in text else text)
    return path


def _reject_constant(token):
    raise AssertionError(f"non-standard JSON constant {token!r} in a result file")


def _load_json(path):
    """Parse strictly: NaN / Infinity are not JSON and must never be written."""
    return json.loads(Path(path).read_text(), parse_constant=_reject_constant)


def _strip_timing(value):
    """Drop every key naming a duration or a clock (``seconds``, ``solve_seconds``,
    ``cpu_per_update_s``, ...)."""
    if isinstance(value, dict):
        return {k: _strip_timing(v) for k, v in value.items()
                if "seconds" not in k and "time" not in k and not k.startswith("cpu_")}
    if isinstance(value, list):
        return [_strip_timing(v) for v in value]
    return value


def _numbers(value):
    """All numbers anywhere in a JSON value."""
    if isinstance(value, dict):
        for v in value.values():
            yield from _numbers(v)
    elif isinstance(value, list):
        for v in value:
            yield from _numbers(v)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield value


def _slewbench(*args, cwd):
    """``slewbench`` in a fresh interpreter (its real exit code, its own hash seed)."""
    return subprocess.run([sys.executable, "-m", "benchmark", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


# ---------------------------------------------------------------------------------------------
# Failures are results
# ---------------------------------------------------------------------------------------------
def test_solver_failure_is_a_result(tmp_path, capsys):
    """IPOPT cut off after 1e-4 s: exit 0, the optimum reported as not certified with a message,
    the laws' results intact and every gap null, never computed from the failed optimum."""
    out = tmp_path / "out"
    code = main(["run", "spherical-rest", "--max-solve-seconds", "1e-4", "--no-cache",
                 "--out", str(out)])
    assert code == 0
    summary = _load_json(out / "summary.json")
    (entry,) = summary["cases"]
    optimum = entry["optimum"]
    assert optimum["status"] != "certified"
    assert isinstance(optimum["message"], str) and optimum["message"]
    assert set(entry["laws"]) == {"lagrange", "osculating"}
    for name, law in entry["laws"].items():
        assert law["status"] == "ok", name
        assert isinstance(law["J_M"], float) and law["J_M"] > 0
        assert law["gap"] is None
        assert law["gap_matched"] is None
        matched = law.get("optimum_matched")
        if matched is not None:
            assert matched["status"] != "certified"
    # the table shows the failed optimum and no gap
    table = capsys.readouterr().out
    opt_line = next(line for line in table.splitlines() if " optimum " in line)
    assert optimum["status"] in opt_line


def test_solver_failure_via_options_gives_null_gaps(tmp_path):
    """Same through the Python API with ``OptimumOptions(max_iter=1)``: no gap is a number."""
    case = load_case(_write_case(tmp_path, SPHERE))
    options = RunOptions(optimum=OptimumOptions(max_iter=1, search=False))
    outcome = run_case(case, options)
    entry = outcome["entry"]
    assert entry["optimum"]["status"] != "certified"
    assert entry["optimum"]["message"]
    for law in entry["laws"].values():
        assert law["status"] == "ok" and law["J_M"] > 0
        assert law["gap"] is None and law["gap_matched"] is None
    summary = _load_json(write_run([outcome], tmp_path / "out", options))
    for law in summary["cases"][0]["laws"].values():
        assert law["gap"] is None and law["gap_matched"] is None


def test_diverged_law_is_a_result(tmp_path, capsys):
    path = _write_case(tmp_path, DIVERGING, name="spin-away")
    out = tmp_path / "out"
    code = main(["run", str(path), "--no-optimum", "--out", str(out)])
    assert code == 0
    summary = _load_json(out / "summary.json")  # rejects NaN / Infinity
    laws = summary["cases"][0]["laws"]
    osc = laws["osculating"]
    assert osc["status"] == "diverged"
    assert osc["message"] and "diverged" in osc["message"]
    assert 0.0 <= osc["diverged_at"] <= 10.0
    for key in ("J_M", "Jr", "peak_torque", "err_T_deg", "err_T_next_deg", "rate_err_T_deg_s"):
        assert osc[key] is None, key
    assert all(math.isfinite(x) for x in _numbers(summary))
    # the other law is unaffected
    assert laws["lagrange"]["status"] == "ok" and laws["lagrange"]["J_M"] > 0
    # no time history for a diverged law
    assert not (out / "spin-away" / "osculating.csv").exists()
    assert (out / "spin-away" / "lagrange.csv").exists()
    # the table prints '-' for every metric of the diverged law
    table = capsys.readouterr().out
    row = next(line for line in table.splitlines() if "osculating" in line).split()
    assert row[:3] == ["spin-away", "osculating", "diverged"]
    assert row[3:] and all(cell == "-" for cell in row[3:])


def test_interrupt_exits_130_without_a_summary(tmp_path, monkeypatch, capsys):
    import benchmark.run

    def interrupted(case, options):
        raise KeyboardInterrupt

    monkeypatch.setattr(benchmark.run, "run_case", interrupted)
    path = _write_case(tmp_path, SPHERE)
    assert main(["run", str(path), "--no-optimum", "--out", str(tmp_path / "out")]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert not (tmp_path / "out" / "summary.json").exists()


# ---------------------------------------------------------------------------------------------
# Determinism and complete, provenance-carrying output files
# ---------------------------------------------------------------------------------------------
def _comparable(summary):
    # git_commit is provenance, checked separately: another engineer's commit landing between
    # the two runs changes it without any change in the results.
    out = _strip_timing(summary)
    out.pop("git_commit")
    return out


def _check_outputs(out_dir, summary):
    """Every file is complete JSON / CSV; CSVs carry version, commit, case sha256, options."""
    files = sorted(p for p in Path(out_dir).rglob("*") if p.is_file())
    assert not [p for p in files if p.name.startswith(".") or p.name.endswith(".tmp")], files
    shas = {c["name"]: c["case_sha256"] for c in summary["cases"]}
    n_csv = 0
    for path in files:
        text = path.read_text()
        assert text.endswith("\n"), path
        if path.suffix == ".json":
            _load_json(path)
            continue
        assert path.suffix == ".csv", path
        n_csv += 1
        comments = [line for line in text.splitlines() if line.startswith("#")]
        body = [line for line in text.splitlines() if not line.startswith("#")]
        assert text.splitlines()[:len(comments)] == comments  # comments first
        assert comments[0] == f"# slewbench {summary['version']} git {summary['git_commit']}"
        case_name = path.parent.name
        assert f"# case {case_name} sha256 {shas[case_name]}" in comments
        assert any(" options " in line for line in comments[2:]), comments
        rows = list(csv.reader(io.StringIO("\n".join(body))))
        header, data = rows[0], rows[1:]
        assert header[0] == "t_s" and len(data) > 10
        for row in data:
            assert len(row) == len(header)
            for cell in row:
                assert cell == "" or math.isfinite(float(cell))
        t = [float(r[0]) for r in data]
        assert t == sorted(t) and t[-1] == pytest.approx(summary["cases"][0]["duration"])
    assert n_csv >= 1


def _read_csvs(out_dir):
    return {str(p.relative_to(out_dir)): [line for line in p.read_text().splitlines()
                                          if not line.startswith("# slewbench ")]
            for p in sorted(Path(out_dir).rglob("*.csv"))}


@pytest.mark.parametrize("extra", [
    ("--no-optimum",),
    ("--no-optimum", "--noise-arcsec", "5", "--seed", "3"),
], ids=["no-optimum", "noise"])
def test_identical_runs_give_identical_results(tmp_path, extra):
    case = _write_case(tmp_path, SPHERE)
    runs = []
    for k in range(2):
        out = tmp_path / f"out{k}"
        proc = _slewbench("run", case, "--out", out, *extra, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        summary = _load_json(out / "summary.json")
        _check_outputs(out, summary)
        runs.append((summary, _read_csvs(out)))
    (s0, c0), (s1, c1) = runs
    assert s0["git_commit"] and s1["git_commit"]
    assert _comparable(s0) == _comparable(s1)
    assert c0 == c1
    if "--noise-arcsec" in extra:
        assert s0["options"]["simulation"]["noise_arcsec"] == 5.0
        assert s0["options"]["simulation"]["seed"] == 3


def test_noise_seed_changes_the_result(tmp_path):
    """The determinism above is not vacuous: another seed gives another lagrange cost."""
    case = load_case(_write_case(tmp_path, SPHERE))
    from solvers.simulators.simulate import SimulationOptions

    J = [run_case(case, RunOptions(laws=("lagrange",), simulation=SimulationOptions(
        noise_arcsec=5.0, seed=seed)))["entry"]["laws"]["lagrange"]["J_M"] for seed in (3, 3, 4)]
    assert J[0] == J[1] != J[2]


def test_identical_optimum_runs_give_identical_results(tmp_path):
    """Two runs, each solving afresh (its own empty cache), agree apart from timing."""
    case = _write_case(tmp_path, SPHERE)
    summaries = []
    for k in range(2):
        out = tmp_path / f"out{k}"
        proc = _slewbench("run", case, "--out", out, "--cache-dir", tmp_path / f"cache{k}",
                          cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        summary = _load_json(out / "summary.json")
        _check_outputs(out, summary)
        assert (out / "sphere" / "optimum.csv").exists()
        summaries.append(summary)
    s0, s1 = summaries
    assert s0["cases"][0]["optimum"]["status"] == "certified"
    assert _comparable(s0) == _comparable(s1)


# ---------------------------------------------------------------------------------------------
# The optimum cache
# ---------------------------------------------------------------------------------------------
class _CountingSolver:
    """Stands in for ``solvers.optimal_control.optimum.solve_optimum``; counts calls."""

    def __init__(self, wrapped=None):
        self.wrapped = wrapped
        self.calls = 0

    def __call__(self, case, options, warm_starts=None, terminal=None):
        self.calls += 1
        if self.wrapped is not None:
            return self.wrapped(case, options, warm_starts=warm_starts, terminal=terminal)
        return _fake_result(options)


J_FAKE = 1.2345678


def _fake_result(options, status="certified"):
    t = np.linspace(0.0, 10.0, 5)
    return OptimumResult(
        status=status, message="fake", J=J_FAKE if status != "failed" else float("nan"),
        rel_error=0.0, sign=1, iterations=3, solve_seconds=0.01, local_optima=[], resim={},
        second_transcription_J=None, options=options.as_dict(),
        trajectory={"t": t, "q": np.tile([0.0, 0.0, 0.0, 1.0], (5, 1)),
                    "w": np.zeros((5, 3)), "M": np.full((5, 3), 0.4321)})


@pytest.fixture
def sphere_case(tmp_path):
    return load_case(_write_case(tmp_path, SPHERE))


@pytest.fixture
def fake_solver(monkeypatch):
    import solvers.optimal_control.optimum

    solver = _CountingSolver()
    monkeypatch.setattr(solvers.optimal_control.optimum, "solve_optimum", solver)
    return solver


def test_second_run_with_same_cache_does_not_solve(tmp_path, sphere_case, monkeypatch):
    import solvers.optimal_control.optimum

    solver = _CountingSolver(solvers.optimal_control.optimum.solve_optimum)
    monkeypatch.setattr(solvers.optimal_control.optimum, "solve_optimum", solver)
    options = RunOptions(optimum=OptimumOptions(), cache_dir=str(tmp_path / "cache"))
    first = run_case(sphere_case, options)
    n_first = solver.calls
    assert n_first == 3  # the optimum and one matched optimum per law
    assert first["entry"]["optimum"]["status"] == "certified"
    second = run_case(sphere_case, options)
    assert solver.calls == n_first  # everything came from the cache
    assert isinstance(second["optimum"], CachedOptimum)
    # compared as written to summary.json (json_safe: NaN -> null, which also makes NaN == NaN)
    assert (_strip_timing(bio.json_safe(second["entry"]))
            == _strip_timing(bio.json_safe(first["entry"])))
    for key in ("t", "q", "w", "M"):
        np.testing.assert_array_equal(second["optimum"].trajectory[key],
                                      first["optimum"].trajectory[key])


def _entry_path(cache_dir):
    (path,) = list(Path(cache_dir).glob("*.json"))
    return path


def _flip_digit(text, number):
    """Change the last digit of ``number`` where it appears (once) in ``text``."""
    old = repr(number)
    assert text.count(old) >= 1
    new = old[:-1] + ("0" if old[-1] != "0" else "1")
    return text.replace(old, new, 1)


CORRUPTIONS = {
    "truncated": lambda text: text[: len(text) // 2],
    "empty": lambda text: "",
    "garbage": lambda text: "\x00\xff not json {{{",
    "flipped J": lambda text: _flip_digit(text, J_FAKE),
    "flipped trajectory": lambda text: _flip_digit(text, 0.4321),
    "wrong key": lambda text: json.dumps({**json.loads(text), "key": "0" * 64}),
    "not an object": lambda text: "[1, 2, 3]",
}


@pytest.mark.parametrize("corrupt", list(CORRUPTIONS), ids=list(CORRUPTIONS))
def test_corrupted_cache_entry_is_recomputed(tmp_path, sphere_case, fake_solver, corrupt):
    cache = tmp_path / "cache"
    options = OptimumOptions()
    cached_optimum(sphere_case, options, cache)
    assert fake_solver.calls == 1
    hit = cached_optimum(sphere_case, options, cache)
    assert fake_solver.calls == 1 and isinstance(hit, CachedOptimum)  # the intact entry is used

    path = _entry_path(cache)
    bad = CORRUPTIONS[corrupt](path.read_text())
    if corrupt.startswith("flipped"):
        json.loads(bad)  # still valid JSON: only the checksum can catch it
    path.write_text(bad)
    again = cached_optimum(sphere_case, options, cache)
    assert fake_solver.calls == 2  # detected and solved again
    assert not isinstance(again, CachedOptimum)
    assert again.J == J_FAKE
    # the entry was rewritten and is trusted again
    hit = cached_optimum(sphere_case, options, cache)
    assert fake_solver.calls == 2 and hit.J == J_FAKE
    np.testing.assert_array_equal(hit.trajectory["M"], np.full((5, 3), 0.4321))


def test_failed_optimum_is_not_cached(tmp_path, sphere_case, monkeypatch):
    import solvers.optimal_control.optimum

    calls = []

    def failing(case, options, warm_starts=None, terminal=None):
        calls.append(1)
        return _fake_result(options, status="failed")

    monkeypatch.setattr(solvers.optimal_control.optimum, "solve_optimum", failing)
    for _ in range(2):
        assert cached_optimum(sphere_case, OptimumOptions(), tmp_path / "cache").status == "failed"
    assert len(calls) == 2
    assert not list((tmp_path / "cache").glob("*.json"))  # glob of a missing dir is empty


def test_cache_key_depends_on_case_options_version_terminal_and_warm_starts(
        sphere_case, monkeypatch):
    options = OptimumOptions()
    base = cache_key(sphere_case, options)
    assert cache_key(sphere_case, OptimumOptions()) == base  # deterministic
    warm = {"lagrange": {"t": np.linspace(0, 10, 3), "q": np.tile([0, 0, 0, 1.0], (3, 1)),
                         "w": np.zeros((3, 3)), "M": np.zeros((3, 3))}}
    variants = {
        "case": cache_key(sphere_case.with_changes(duration=11.0), options),
        "case target": cache_key(sphere_case.with_changes(wT=np.array([0.0, 0.0, 1e-3])),
                                 options),
        "max_iter": cache_key(sphere_case, OptimumOptions(max_iter=999)),
        "max_solve_seconds": cache_key(sphere_case, OptimumOptions(max_solve_seconds=5.0)),
        "mesh": cache_key(sphere_case, OptimumOptions(mesh_intervals=21)),
        "terminal": cache_key(sphere_case, options,
                              terminal=(sphere_case.qT, np.array([0.0, 0.0, 1e-6]))),
        "warm starts": cache_key(sphere_case, options, warm_starts=warm),
    }
    monkeypatch.setattr(optimum_cache, "__version__", "999.0.0")
    variants["version"] = cache_key(sphere_case, options)
    keys = list(variants.values())
    assert base not in keys, [k for k, v in variants.items() if v == base]
    assert len(set(keys)) == len(keys)


def test_code_version_change_solves_again(tmp_path, sphere_case, fake_solver, monkeypatch):
    cache = tmp_path / "cache"
    cached_optimum(sphere_case, OptimumOptions(), cache)
    cached_optimum(sphere_case, OptimumOptions(), cache)
    assert fake_solver.calls == 1
    monkeypatch.setattr(optimum_cache, "__version__", "999.0.0")
    cached_optimum(sphere_case, OptimumOptions(), cache)
    assert fake_solver.calls == 2
    cached_optimum(sphere_case, OptimumOptions(max_iter=999), cache)
    assert fake_solver.calls == 3


# ---------------------------------------------------------------------------------------------
# Atomic writes
# ---------------------------------------------------------------------------------------------
def _listing(directory):
    return sorted(p.name for p in Path(directory).iterdir())


@pytest.mark.parametrize("stage", ["write", "fsync", "replace"])
@pytest.mark.parametrize("error", [OSError, KeyboardInterrupt])
def test_atomic_write_keeps_old_content_on_failure(tmp_path, monkeypatch, stage, error):
    target = tmp_path / "summary.json"
    target.write_text('{"old": true}\n')

    def boom(*args, **kwargs):
        raise error("simulated failure")

    if stage == "write":
        real_fdopen = os.fdopen

        class HalfWriter:
            def __init__(self, handle):
                self.handle = handle

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                self.handle.close()
                return False

            def write(self, data):
                self.handle.write(data[: len(data) // 2])  # half, then the failure
                self.handle.flush()
                raise error("simulated failure mid-write")

        monkeypatch.setattr(bio.os, "fdopen", lambda fd, mode: HalfWriter(real_fdopen(fd, mode)))
    elif stage == "fsync":
        monkeypatch.setattr(bio.os, "fsync", boom)
    else:
        monkeypatch.setattr(bio.os, "replace", boom)

    with pytest.raises(error):
        bio.atomic_write_text(target, '{"new": true, "long": "' + "x" * 10000 + '"}\n')
    assert target.read_text() == '{"old": true}\n'
    assert _listing(tmp_path) == ["summary.json"]  # no temp file left behind


def test_writers_fail_before_touching_the_file(tmp_path):
    """A failing row generator (CSV) or an unserialisable value (JSON) leaves the old file."""
    target = tmp_path / "law.csv"
    target.write_text("old\n")

    def rows():
        yield [0.0, 1.0]
        raise RuntimeError("simulated failure in the row generator")

    with pytest.raises(RuntimeError):
        bio.write_csv(target, ["a", "b"], rows(), comments=["slewbench test"])
    assert target.read_text() == "old\n"
    with pytest.raises(TypeError):
        bio.write_json(tmp_path / "law.csv", {"bad": object()})
    assert target.read_text() == "old\n"
    assert _listing(tmp_path) == ["law.csv"]


def test_atomic_write_replaces_content_and_json_is_strict(tmp_path):
    target = tmp_path / "a" / "b.json"
    bio.write_json(target, {"x": float("nan"), "y": np.float64(np.inf), "z": np.arange(2)})
    assert _load_json(target) == {"x": None, "y": None, "z": [0, 1]}
    bio.write_json(target, {"x": 1.5})
    assert _load_json(target) == {"x": 1.5}
    assert _listing(target.parent) == ["b.json"]


def test_cache_key_changes_with_the_solver_source(sphere_case, monkeypatch):
    """A change to the solver's code between releases must not serve a stale optimum."""
    from benchmark import optimum_cache
    from solvers.optimal_control.optimum import OptimumOptions

    before = optimum_cache.cache_key(sphere_case, OptimumOptions())
    monkeypatch.setattr(optimum_cache, "solver_code_digest", lambda: "0" * 64)
    assert optimum_cache.cache_key(sphere_case, OptimumOptions()) != before
