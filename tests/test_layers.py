"""The numeric core of ``solvers/`` imports neither casadi, cvxpy nor matplotlib.

Everything in ``solvers/`` except the optimal-control side (the optimum, its transcriptions and
analyses) is imported in a fresh interpreter, and ``sys.modules`` is inspected afterwards: a
heavy import anywhere in the import closure, however indirect, shows up there. A second run
imports the optimum, which must show casadi (so the check can fail).
"""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import solvers

ROOT = Path(__file__).resolve().parent.parent
FORBIDDEN = ("casadi", "cvxpy", "matplotlib")
# the optimal-control side: allowed to import CasADi and cvxpy
OPTIMAL_CONTROL = (
    "solvers.optimal_control.optimum",
    "solvers.optimal_control.transcriptions.lgr",
    "solvers.optimal_control.transcriptions.hermite_simpson",
    "solvers.optimal_control.convex",
    "solvers.optimal_control.optimum_sensitivity",
)
OPTIMAL_CONTROL_PACKAGE = "solvers.optimal_control"
MUST_BE_CORE = ("solvers.core.attitude", "solvers.core.polynomials", "solvers.core.dynamics",
                "solvers.core.case", "solvers.core.jsonsafe")


def numeric_modules():
    """Every module of ``solvers`` outside the optimal-control side."""
    names = ["solvers"] + [info.name for info in
                           pkgutil.walk_packages(solvers.__path__, "solvers.")]
    return [n for n in names if n not in OPTIMAL_CONTROL
            and n != OPTIMAL_CONTROL_PACKAGE
            and not n.startswith(OPTIMAL_CONTROL_PACKAGE + ".")]


def loaded_after_import(modules):
    """Top-level packages in ``sys.modules`` of a fresh interpreter after importing modules."""
    code = ("import importlib, json, sys\n"
            f"for name in {list(modules)!r}:\n"
            "    importlib.import_module(name)\n"
            "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def test_core_imports_no_casadi_cvxpy_or_matplotlib():
    modules = numeric_modules()
    assert set(MUST_BE_CORE) <= set(modules)
    assert any(m.startswith("solvers.laws.") for m in modules)
    loaded = loaded_after_import(modules)
    assert "numpy" in loaded and "solvers" in loaded
    assert not loaded & set(FORBIDDEN), sorted(loaded & set(FORBIDDEN))


def test_the_check_sees_casadi_when_the_optimum_is_imported():
    assert "casadi" in loaded_after_import([OPTIMAL_CONTROL[0]])


def test_the_optimal_control_side_names_real_modules():
    names = {info.name for info in pkgutil.walk_packages(solvers.__path__, "solvers.")}
    assert set(OPTIMAL_CONTROL) <= names


def test_plain_laws_import_neither_optimal_control_nor_planners():
    """Layer rule: a module of ``solvers.laws`` imports only ``solvers.core`` (and its own
    package); the planners, which plan with the optimal-control layer, live in
    ``solvers.planners``. Checked on the source, so lazy imports inside functions count."""
    import ast

    offenders = []
    for path in sorted((ROOT / "solvers" / "laws").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                name = ("." * node.level) + (node.module or "")
            elif isinstance(node, ast.Import):
                name = ",".join(a.name for a in node.names)
            else:
                continue
            if "optimal_control" in name or "planners" in name:
                offenders.append(f"{path.name}: {name}")
    assert not offenders, offenders
