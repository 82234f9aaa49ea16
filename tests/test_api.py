"""The Python interface (``import slewbench``): the example of docs/commands.md runs as printed,
and the API
returns what the command line computes.

Reference values: J_M of the lagrange law on paper-1 from ``slewbench run`` through
:func:`benchmark.run.run_case` in the same process (not a stored number), and the paper-1 row
of the committed ``results/paper/table.csv`` to 1e-6 (as tests/test_reproduce.py).
"""

import contextlib
import csv
import io
import re
from pathlib import Path

import numpy as np
import pytest

import slewbench

ROOT = Path(__file__).resolve().parent.parent


def _readme_example():
    text = (ROOT / "docs" / "commands.md").read_text()
    section = text[text.index("\n## Python\n"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_readme_example_runs_exactly_as_printed(tmp_path, monkeypatch):
    monkeypatch.setenv("SLEWBENCH_CACHE", str(tmp_path))
    code = _readme_example()
    assert len(code.strip().splitlines()) == 5
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "docs/commands.md", "exec"), {})
    printed = out.getvalue()
    assert "| paper-1 | lagrange | ok |" in printed and "| paper-1 | optimum | certified |" in printed
    last = printed.strip().splitlines()[-1].split()
    assert float(last[0]) == 180.0
    rows = [r for r in csv.DictReader(line for line in (ROOT / "results/paper/table.csv").open()
                                      if not line.startswith("#"))
            if r["case"] == "paper-1" and r["law"] == "lagrange"]
    assert float(last[1]) == pytest.approx(float(rows[0]["J_M"]), rel=1e-6)


def test_load_case_by_name_path_dict_and_keywords():
    by_name = slewbench.load_case("paper-1")
    by_path = slewbench.load_case(ROOT / "cases" / "paper-1.toml")
    assert by_name.sha256 == by_path.sha256
    data = {"name": "mine", "body": {"inertia": [10.0, 10.0, 10.0]},
            "slew": {"duration": 20.0, "sample_period": 1.0, "q0": [0.0, 0.0, 0.0, 1.0],
                     "w0": [0.0, 0.0, 0.0], "qT": [0.0, 0.0, 0.5, 0.8660254037844386],
                     "wT": [0.0, 0.0, 0.0]}}
    assert slewbench.load_case(data).sha256 == slewbench.load_case(**data).sha256
    assert slewbench.load_case(by_name) is by_name


def test_bad_input_names_the_field():
    """The API names its own arguments, never a command-line flag."""
    with pytest.raises(slewbench.InputError, match="^laws: unknown law 'no-such-law'"):
        slewbench.run("paper-1", laws="no-such-law", optimum=False)
    with pytest.raises(slewbench.InputError, match="^law_options: law 'lagrange': unknown "
                                                   "option 'gain'; valid options: branch "
                                                   r"\(default 'continuous'\)$"):
        slewbench.run("paper-1", laws="lagrange", optimum=False,
                      law_options={"lagrange": {"gain": 1.0}})
    with pytest.raises(slewbench.InputError, match="^noise_arcsec: must be >= 0"):
        slewbench.run("paper-1", laws="lagrange", optimum=False, noise_arcsec=-1.0)
    with pytest.raises(slewbench.InputError):
        slewbench.load_case({"name": "x"})


def test_run_matches_run_case_and_returns_histories():
    from benchmark.run import RunOptions, run_case

    result = slewbench.run(["paper-1"], laws=["lagrange"], optimum=False)
    direct = run_case(slewbench.load_case("paper-1"), RunOptions(laws=("lagrange",)))
    assert result.records[0]["laws"]["lagrange"]["J_M"] == direct["entry"]["laws"]["lagrange"]["J_M"]
    h = result.history("lagrange", case="paper-1")
    assert h["q"].shape == (h["t"].size, 4) and np.all(np.isfinite(h["w"]))
    with pytest.raises(KeyError):
        result.history("optimum")
    assert [r["law"] for r in result.table()] == ["lagrange"]


def test_import_from_the_folder_that_holds_a_clone_named_slewbench(tmp_path):
    """Run from the parent of a clone named ``slewbench``, ``import slewbench`` must find this
    package, not the clone as an empty namespace package (the editable install is a path
    entry, pyproject.toml's package-dir)."""
    import subprocess
    import sys

    (tmp_path / "slewbench").mkdir()  # the clone, as Python sees it: a folder, no __init__
    proc = subprocess.run([sys.executable, "-c", "import slewbench; print(slewbench.run)"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("<function run")
