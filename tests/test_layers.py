"""The layers of the tree import only downwards, and no module imports in a circle.

Two checks.

**Heavy imports.** The numeric core of ``solvers/`` imports neither casadi, cvxpy nor
matplotlib: everything in ``solvers/`` except the optimal-control side (the optimum, its
transcriptions and analyses) is imported in a fresh interpreter, and ``sys.modules`` is
inspected afterwards: a heavy import anywhere in the import closure, however indirect, shows up
there. A second run imports the optimum, which must show casadi (so the check can fail).

**Layer rules and cycles**, from the source alone: every module under ``solvers/``,
``benchmark/`` and ``slewbench/`` is parsed (:func:`scan_imports`) and every import statement
read, at module level and inside functions, absolute and relative (``from ..core import x``
is resolved against the importing module's package; ``from pkg import name`` counts as an
import of ``pkg.name`` when that is a module). Then (:func:`layer_violations`,
:data:`ALLOWED`):

* ``solvers.core`` imports nothing of the tree's packages but itself;
* ``solvers.laws`` and ``solvers.optimal_control`` import only ``solvers.core`` and themselves;
* ``solvers.planners`` (the planning laws, when the package exists) may import
  ``solvers.core``, ``solvers.laws`` and ``solvers.optimal_control``;
* ``solvers.simulators`` imports ``solvers.core`` and ``solvers.laws``;
* nothing in ``solvers`` imports ``benchmark`` or ``slewbench``, and a sub-package of
  ``solvers`` that the table does not name is a violation until it is given a rule;
* no module imports the ``__init__`` of a package it belongs to (a built-in law imports
  ``.base``, never ``solvers.laws``): a package's ``__init__`` is its public face and imports
  its modules, so importing it from inside runs in a circle.

Cycles (:func:`import_cycles`) are looked for among **module-level** imports only, those that
run while a module is being loaded, where a circle leaves one module half initialised. An
import inside a function runs when the function is called, after every module has finished
loading, so it cannot take part in such a circle; it is how a module defers a heavy or
optional dependency (CasADi, matplotlib). Function-level imports are nonetheless held to the
layer rules: a lazy import across layers is still a dependency across layers.

The checker itself is tested on a small synthetic tree written into ``tmp_path`` (a layer
violation at module and at function level, a relative import of the wrong layer, a cycle, and
the same imports inside functions, which are not a cycle), never by editing the real tree.
"""

from __future__ import annotations

import ast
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


# ---------------------------------------------------------------------------------------------
# Layer rules and import cycles, from the source
# ---------------------------------------------------------------------------------------------
#: The tree's top-level packages, scanned by the rules below.
PACKAGES = ("solvers", "benchmark", "slewbench")
#: For each layer of ``solvers``, the layers it may import (itself included).
ALLOWED = {
    "solvers.core": {"solvers.core"},
    "solvers.laws": {"solvers.core", "solvers.laws"},
    "solvers.optimal_control": {"solvers.core", "solvers.optimal_control"},
    "solvers.planners": {"solvers.core", "solvers.laws", "solvers.optimal_control",
                         "solvers.planners"},
    "solvers.simulators": {"solvers.core", "solvers.laws", "solvers.simulators"},
}
#: ``(importer module, target layer)`` pairs allowed despite the rules: none. (The planning
#: laws, which plan with the optimal-control layer, live in ``solvers.planners`` for that reason.)
KNOWN_EXCEPTIONS = frozenset()


def _module_name(root, path):
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _function_level(tree):
    """Ids of the import nodes that sit inside a function (or lambda) body."""
    inside = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            for sub in ast.walk(node):
                if isinstance(sub, (ast.Import, ast.ImportFrom)):
                    inside.add(id(sub))
    return inside


def scan_imports(root, packages=PACKAGES):
    """Every import of every module of ``packages`` under ``root``, resolved.

    Parameters
    ----------
    root : Path
        The directory holding the packages.
    packages : sequence of str
        Top-level package directories to scan.

    Returns
    -------
    modules : dict
        Module name -> True for a package (``__init__.py``), False for a plain module.
    imports : list of tuple
        ``(importer, target, module_level, lineno)`` for every import whose target is a
        module or package of ``packages``; ``target`` is the module imported (``pkg.name``
        for ``from pkg import name`` when that is a module, else ``pkg``).
    """
    files = {}
    for package in packages:
        base = Path(root) / package
        if base.is_dir():
            for path in sorted(base.rglob("*.py")):
                files[_module_name(root, path)] = path
    modules = {name: path.name == "__init__.py" for name, path in files.items()}
    imports = []
    for name, path in files.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        lazy = _function_level(tree)
        package = name if modules[name] else name.rpartition(".")[0]
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    anchor = package.split(".")
                    anchor = anchor[:len(anchor) - (node.level - 1)]
                    base_name = ".".join(anchor + ([node.module] if node.module else []))
                else:
                    base_name = node.module
                for alias in node.names:
                    sub = f"{base_name}.{alias.name}"
                    targets.append(sub if sub in modules else base_name)
            for target in targets:
                if target.split(".")[0] in packages:
                    imports.append((name, target, id(node) not in lazy, node.lineno))
    return modules, imports


def _layer(module):
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == "solvers" and len(parts) > 1 else parts[0]


def layer_violations(modules, imports, allowed=None, exceptions=frozenset()):
    """The imports that break the layer rules (module docstring).

    Parameters
    ----------
    modules : dict
        As :func:`scan_imports` returns it.
    imports : list of tuple
        As :func:`scan_imports` returns it.
    allowed : dict, optional
        Layer -> layers it may import (default :data:`ALLOWED`).
    exceptions : set of (str, str)
        ``(importer module, target layer)`` pairs allowed anyway.

    Returns
    -------
    list of str
        One line per violation: importer, line, target and the rule broken.
    """
    allowed = ALLOWED if allowed is None else allowed
    out = []
    for importer, target, _, lineno in imports:
        where = f"{importer}:{lineno} imports {target}"
        # a module importing the __init__ of its own package (a package importing itself is
        # its own business)
        if modules.get(target) and importer != target and importer.startswith(target + "."):
            out.append(f"{where}: the __init__ of its own package (import the module instead)")
        if not importer.startswith("solvers"):
            continue
        layer, target_layer = _layer(importer), _layer(target)
        if target_layer in ("benchmark", "slewbench"):
            out.append(f"{where}: solvers never imports {target_layer}")
        elif importer == "solvers" or target == "solvers":
            continue  # the root package: only __version__, imports nothing itself
        elif layer not in allowed:
            out.append(f"{where}: {layer} has no layer rule (add it to ALLOWED)")
        elif target_layer not in allowed[layer] and (importer, target_layer) not in exceptions:
            out.append(f"{where}: {layer} may import only {sorted(allowed[layer])}")
    return out


def import_cycles(imports):
    """Cycles among module-level imports (strongly connected components of two or more
    modules, or a module importing itself).

    Parameters
    ----------
    imports : list of tuple
        As :func:`scan_imports` returns it; function-level imports are ignored.

    Returns
    -------
    list of list of str
        The modules of each cycle, sorted.
    """
    graph = {}
    for importer, target, module_level, _ in imports:
        if module_level:
            graph.setdefault(importer, set()).add(target)
            graph.setdefault(target, set())
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph[v]:
                out.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10000))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_tree_keeps_its_layers():
    modules, imports = scan_imports(ROOT)
    assert {"solvers.core.case", "solvers.laws.base", "solvers.simulators.loop",
            "benchmark.run", "slewbench"} <= set(modules)
    assert any(not level for _, _, level, _ in imports)  # function-level imports are read
    assert layer_violations(modules, imports, exceptions=KNOWN_EXCEPTIONS) == []


def test_the_tree_has_no_import_cycle():
    _, imports = scan_imports(ROOT)
    assert import_cycles(imports) == []


def _write_tree(root, files):
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_checker_finds_planted_violations_and_cycles(tmp_path):
    _write_tree(tmp_path, {
        "solvers/__init__.py": "",
        "solvers/core/__init__.py": "",
        "solvers/core/good.py": "import numpy\nfrom . import helper\n",
        "solvers/core/helper.py": "",
        # a module-level violation (core imports a law) and a function-level one, relative
        "solvers/core/bad.py": "from solvers.laws import base\n\n\ndef later():\n"
                               "    from ..simulators import loop\n",
        "solvers/laws/__init__.py": "from .base import Law\n",
        "solvers/laws/base.py": "from ..core import good\n\n\nclass Law:\n    pass\n",
        # a law importing its package's __init__ instead of .base
        "solvers/laws/mine.py": "from solvers.laws import Law\n",
        # a cycle at module level ...
        "solvers/laws/ping.py": "from . import pong\n",
        "solvers/laws/pong.py": "from .ping import x\n",
        # ... and the same circle through function-level imports, which is not one
        "solvers/laws/lazy_a.py": "def f():\n    from . import lazy_b\n",
        "solvers/laws/lazy_b.py": "def g():\n    from . import lazy_a\n",
        "solvers/simulators/__init__.py": "",
        "solvers/simulators/loop.py": "from ..laws import base\nimport benchmark.run\n",
        "solvers/planners/__init__.py": "",
        "solvers/planners/plan.py": "from ..optimal_control import opt\nfrom ..laws import base\n"
                                    "from ..simulators import loop\n",
        "solvers/optimal_control/__init__.py": "",
        "solvers/optimal_control/opt.py": "from ..core import good\n",
        "solvers/extra/__init__.py": "from ..core import good\n",
        "benchmark/__init__.py": "",
        "benchmark/run.py": "from solvers.core import good\n",
    })
    modules, imports = scan_imports(tmp_path)
    assert modules["solvers.laws"] and not modules["solvers.laws.base"]
    found = layer_violations(modules, imports)
    expected = [
        "solvers.core.bad:1 imports solvers.laws.base",  # module level
        "solvers.core.bad:5 imports solvers.simulators.loop",  # function level, relative
        "solvers.laws.mine:1 imports solvers.laws: the __init__ of its own package",
        "solvers.simulators.loop:2 imports benchmark.run: solvers never imports benchmark",
        "solvers.planners.plan:3 imports solvers.simulators.loop",
        "solvers.extra:1 imports solvers.core.good: solvers.extra has no layer rule",
    ]
    for line in expected:
        assert sum(f.startswith(line) for f in found) == 1, (line, found)
    assert len(found) == len(expected), found
    # the planners may import the optimum and the laws; the simulators the laws
    assert not [f for f in found if "plan:1" in f or "plan:2" in f or "loop:1" in f]
    # an allowance silences exactly its pair
    assert len(layer_violations(modules, imports,
                                exceptions={("solvers.core.bad", "solvers.laws")})) == 5
    assert import_cycles(imports) == [["solvers.laws.ping", "solvers.laws.pong"]]


def private_imports(root, packages=PACKAGES):
    """``from module import _name`` statements of the tree (private names crossing modules).

    Returns a list of ``"file:line imports _name from module"``; dunder names are public."""
    out = []
    for package in packages:
        for path in sorted((Path(root) / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
                if isinstance(node, ast.ImportFrom):
                    out += [f"{path.relative_to(root)}:{node.lineno} imports {a.name} from "
                            f"{'.' * node.level}{node.module or ''}" for a in node.names
                            if a.name.startswith("_") and not a.name.startswith("__")]
    return out


def test_no_private_name_is_imported_across_modules(tmp_path):
    assert private_imports(ROOT) == []
    _write_tree(tmp_path, {"solvers/__init__.py": "", "solvers/a.py": "_hidden = 1\n",
                           "solvers/b.py": "def f():\n    from .a import _hidden\n"})
    assert private_imports(tmp_path) == ["solvers/b.py:2 imports _hidden from .a"]
