"""Plug-in laws: found by entry point or ``module:Class`` / ``file.py:Class`` spec, accepted by
``run`` and sweeps, rejected with one line when unknown or broken.

The example package examples/plugin-law is imported from its source tree (put on ``sys.path``
and ``PYTHONPATH``), never installed into the shared environment; its entry point is found
through a ``.dist-info`` written into a temporary directory on ``sys.path``, which is exactly
what ``pip install`` leaves for importlib.metadata.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import solvers.laws as laws_module
import solvers.laws.registry as registry_module
from benchmark.cli import main
from benchmark.sweep import LocalExecutor, read_results_csv, run_sweep
from benchmark.sweep.spec import load_spec
from solvers.laws import LawSpecError, get_law

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE_SRC = ROOT / "examples" / "plugin-law" / "src"
SPEC = "slewbench_example_laws.pd:EigenAxisPD"
NAME = "eigenaxis-pd"  # the registry name of SPEC: the class's ``name``
PATH_SPEC = f"{EXAMPLE_SRC / 'slewbench_example_laws' / 'pd.py'}:EigenAxisPD"


@pytest.fixture
def example_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE_SRC))
    monkeypatch.setenv("PYTHONPATH", f"{EXAMPLE_SRC}:{ROOT}")
    monkeypatch.setattr(registry_module, "_ENTRY_POINTS_LOADED", {})
    return EXAMPLE_SRC


def _fake_install(tmp_path, monkeypatch, entry="slewbench_example_laws.pd:EigenAxisPD",
                  name="eigenaxis-pd"):
    dist = tmp_path / "slewbench_example_laws-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: slewbench-example-laws\n"
                                   "Version: 0.1.0\n")
    (dist / "entry_points.txt").write_text(f"[slewbench.laws]\n{name} = {entry}\n")
    monkeypatch.syspath_prepend(str(tmp_path))


def test_module_and_file_specs_give_the_example_class(example_on_path):
    by_module = get_law(SPEC)
    by_file = get_law(PATH_SPEC)
    assert by_module.__name__ == by_file.__name__ == "EigenAxisPD"
    assert by_module.name == "eigenaxis-pd"


def test_entry_point_is_found_lazily_and_listed(example_on_path, tmp_path, monkeypatch):
    _fake_install(tmp_path, monkeypatch)
    sys.modules.pop("slewbench_example_laws.pd", None)
    assert "eigenaxis-pd" in laws_module.available_laws()
    assert "slewbench_example_laws.pd" not in sys.modules  # listing does not import it
    assert get_law("eigenaxis-pd").__name__ == "EigenAxisPD"


@pytest.mark.parametrize("spec, expected", [
    ("lagrang", "did you mean 'lagrange'"),
    ("no_such_module_xyz:Law", "cannot import 'no_such_module_xyz': ModuleNotFoundError"),
    ("slewbench_example_laws.pd:NoSuchLaw", "has no attribute 'NoSuchLaw'"),
    ("slewbench_example_laws.pd:np", "is not a subclass of solvers.laws.SlewLaw"),
    ("missing/file.py:Law", "no such file 'missing/file.py'"),
])
def test_bad_specs_are_one_line_errors(example_on_path, spec, expected):
    with pytest.raises(LawSpecError) as info:
        get_law(spec)
    message = str(info.value)
    assert expected in message and "\n" not in message
    assert spec in message


def test_a_law_missing_a_method_is_named(tmp_path):
    plugin = tmp_path / "half_law.py"
    plugin.write_text("from solvers.laws import SlewLaw\n\n"
                      "class HalfLaw(SlewLaw):\n"
                      "    def update_times(self):\n        return [0.0]\n"
                      "    def update(self, t, q, w=None):\n        return None\n")
    with pytest.raises(LawSpecError, match=r"HalfLaw does not implement command\(\)"):
        get_law(f"{plugin}:HalfLaw")


def test_broken_entry_point_and_cli_exit_2(example_on_path, tmp_path, monkeypatch, capsys):
    _fake_install(tmp_path, monkeypatch, entry="slewbench_example_laws.pd:Gone", name="gone")
    with pytest.raises(LawSpecError, match="entry point .* failed to load: AttributeError"):
        get_law("gone")
    code = main(["run", "spherical-rest", "--no-optimum", "--laws", "lagrange,gone",
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: --laws: law 'gone'")
    assert "Traceback" not in err


def test_cli_rejects_a_broken_spec_without_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "benchmark", "run", "spherical-rest",
                           "--no-optimum", "--laws", "lagrange,nosuch.mod:Law",
                           "--out", str(tmp_path)], capture_output=True, text=True, cwd=ROOT,
                          timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "error: --laws: law 'nosuch.mod:Law': cannot import 'nosuch.mod': "
        "ModuleNotFoundError: No module named 'nosuch'"]


def test_example_runs_through_run_and_a_batched_sweep_with_the_same_J_M(example_on_path,
                                                                        tmp_path):
    """`run` uses the adaptive reference simulator, the sweep the batched one: the same law
    object contract on both paths, J_M to 1e-8 (the batch's documented accuracy)."""
    laws = f"{SPEC},osculating-fd"
    code = main(["run", "spherical-rest", "--no-optimum", "--laws", laws,
                 "--out", str(tmp_path / "run")])
    assert code == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    run_J = {law: m["J_M"] for law, m in summary["cases"][0]["laws"].items()}
    assert set(run_J) == {NAME, "osculating-fd"}
    spec = tmp_path / "plugin.toml"
    spec.write_text(f'name = "plugin"\nlaws = ["{SPEC}", "osculating-fd"]\n'
                    '[options]\noptimum = false\n'
                    f'[grid]\nbase = "spherical-rest"\n[grid.parameters]\nduration = [60.0]\n')
    result = run_sweep(load_spec(spec), tmp_path / "sweep", executor=LocalExecutor(1),
                       progress=False)
    assert result["complete"] and result["failed"] == 0
    rows = read_results_csv(tmp_path / "sweep" / "results.csv")
    assert {r["law"] for r in rows} == set(run_J)
    for row in rows:
        assert row["status"] == "ok"
        assert float(row["J_M"]) == pytest.approx(run_J[row["law"]], rel=1e-8)
        # the example is a real law: it slews (a rest-to-rest 100 deg turn costs > 0)
        assert float(row["J_M"]) > 0


def test_the_simulators_hold_no_law_specific_branch():
    """The loop and both integrators never compare anything with a law's name: what a law
    does is decided by the law object (the contract of solvers.laws)."""
    import ast

    from solvers.laws import LAW_NAMES

    simulators = sorted((ROOT / "solvers" / "simulators").glob("*.py"))
    for rel in (str(path.relative_to(ROOT)) for path in simulators):
        tree = ast.parse((ROOT / rel).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Compare):
                for side in [node.left, *node.comparators]:
                    assert not (isinstance(side, ast.Constant) and side.value in LAW_NAMES), \
                        f"{rel}:{node.lineno} compares with a law name"
            if isinstance(node, ast.ImportFrom) and node.module:
                # no law module: neither "from ..laws import lagrange" nor "from ..laws.x ..."
                # (the contract, laws.base, and the registry, laws.registry, are not laws)
                module = node.module.removeprefix("solvers.")
                assert not module.startswith("laws.") or module in (
                    "laws.base", "laws.registry"), f"{rel} imports {node.module}"
                if module == "laws":
                    assert not {a.name for a in node.names} & {"lagrange", "osculating",
                                                               "osculating_fd"}, rel


def test_example_agrees_between_the_simulators_on_the_agile_paper_case(example_on_path,
                                                                       paper_cases):
    """Paper case 2 turns the body through more than 180 deg: the example's command must stay
    smooth within a segment (branch continued from the measurement) for the adaptive and the
    fixed-step integrators to agree (measured with the principal branch in command(): they
    differ by 1e-5 in J_M here, and by up to 4e-5 on random cases)."""
    from solvers.simulators.batch import simulate_batch
    from solvers.simulators.simulate import simulate

    case = paper_cases["paper-2"]
    (batched,) = simulate_batch([case], SPEC)
    reference = simulate(case, SPEC)
    assert batched.status == reference.status == "ok"
    assert batched.J_M == pytest.approx(reference.J_M, rel=1e-8)


@pytest.mark.slow
def test_pip_installed_example_is_found_by_its_entry_point(tmp_path):
    """The real thing: pip builds and installs the example into a temporary target directory
    (not into the environment), and a fresh interpreter with it on its path finds the law by
    its entry-point name and runs it."""
    target = tmp_path / "site"
    build = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                            "--target", str(target), str(ROOT / "examples" / "plugin-law")],
                           capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert build.returncode == 0, build.stderr
    env = {**__import__("os").environ, "PYTHONPATH": f"{target}:{ROOT}"}
    proc = subprocess.run([sys.executable, "-m", "benchmark", "run", "spherical-rest",
                           "--no-optimum", "--laws", "eigenaxis-pd", "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["cases"][0]["laws"]["eigenaxis-pd"]["status"] == "ok"


_RAISING_LAW = '''
import numpy as np
from solvers.laws import SlewLaw


class Raising(SlewLaw):
    name = "raising"
    uses_rate = True
    prior_samples = 0

    def update_times(self):
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def update(self, t, q_measured, w_measured=None):
        if t > 2.5:
            raise RuntimeError("gain table exhausted")
        return None

    def command(self, t, q, w):
        return np.zeros((self.cases.n, 3)), None, None
'''


def test_a_law_that_raises_is_a_result_of_that_law(tmp_path, capsys):
    law_file = tmp_path / "raising.py"
    law_file.write_text(_RAISING_LAW)
    spec = f"{law_file}:Raising"
    code = main(["run", "spherical-rest", "--no-optimum", "--laws", f"osculating,{spec}",
                 "--out", str(tmp_path / "out")])
    assert code == 0
    out = capsys.readouterr()
    assert "Traceback" not in out.out + out.err
    assert "gain table exhausted (raising.py, line 16, in update)" in out.out
    laws = json.loads((tmp_path / "out" / "summary.json").read_text())["cases"][0]["laws"]
    assert laws["raising"]["status"] == "error" and laws["raising"]["J_M"] is None
    assert laws["raising"]["message"] == ("raising raised RuntimeError: gain table exhausted "
                                          "(raising.py, line 16, in update)")
    assert laws["osculating"]["status"] == "ok" and laws["osculating"]["J_M"] > 0
