"""The command line: import structure, help texts, where outputs go and what gets printed."""

from __future__ import annotations

import argparse
import ast
import re
import subprocess
from pathlib import Path

import pytest

from benchmark.cli import build_parser, main

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("benchmark", "solvers")


# ------------------------------------------------------------------------------------------
# import graph
# ------------------------------------------------------------------------------------------
def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(root=ROOT, packages=PACKAGES) -> dict:
    """Module -> the project modules it imports, at any depth (function-level imports too).

    Read from the source with :mod:`ast`, so a lazy import inside a function counts: that is
    where hidden cycles live; so does a string that is exactly a project module's name (what
    ``importlib.import_module`` is given, as the command line does for its subcommands). ``from pkg import name`` counts as importing ``pkg.name`` when
    that is a module, else ``pkg``. A module's own ancestor packages are left out: Python
    imports them before the module anyway, so they are not a dependency the code chose.
    """
    files = {}
    for pkg in packages:
        for path in sorted((Path(root) / pkg).rglob("*.py")):
            files[_module_name(path, Path(root))] = path
    graph = {}
    for name, path in files.items():
        package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                deps.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package[:len(package) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module
                subs = [f"{target}.{alias.name}" for alias in node.names
                        if f"{target}.{alias.name}" in files]
                deps.update(subs)
                if len(subs) < len(node.names):
                    deps.add(target)
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                deps.add(node.value)  # a module named in a string: importlib.import_module
        ancestors = {".".join(name.split(".")[:i]) for i in range(1, name.count(".") + 1)}
        graph[name] = {d for d in deps if d in files and d != name and d not in ancestors}
    return graph


def find_cycle(graph):
    """One import cycle as a list of modules (first repeated at the end), or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == "open":
                return stack[stack.index(dep):] + [dep]
            if dep not in state:
                found = visit(dep)
                if found:
                    return found
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_cycle_finder_finds_a_planted_cycle(tmp_path):
    """The check itself: a lazy import back into the importer is found (and only then)."""
    pkg = tmp_path / "benchmark"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "cli.py").write_text("def f():\n    importlib.import_module('benchmark.sub')\n")
    (pkg / "sub.py").write_text("def g():\n    from .cli import helper\n")
    graph = import_graph(tmp_path, ("benchmark",))
    assert find_cycle(graph) == ["benchmark.cli", "benchmark.sub", "benchmark.cli"]
    (pkg / "sub.py").write_text("def g():\n    from .cli_options import helper\n")
    (pkg / "cli_options.py").write_text("")
    assert find_cycle(import_graph(tmp_path, ("benchmark",))) is None


def test_no_import_cycles_and_nothing_imports_the_cli_back():
    graph = import_graph()
    assert "benchmark.cli" in graph and "benchmark.sweep.worker" in graph
    assert find_cycle(graph) is None
    importers = {m for m, deps in graph.items() if "benchmark.cli" in deps}
    assert importers == {"benchmark.__main__"}


# ------------------------------------------------------------------------------------------
# help texts
# ------------------------------------------------------------------------------------------
def _subparsers():
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, action.choices


def test_every_subcommand_has_a_description_and_plain_help():
    parser, subs = _subparsers()
    assert set(subs) >= {"run", "reproduce", "sensitivity", "sweep", "bench"}
    rest = re.compile(r"``|:(mod|func|class|meth|data|attr):`")
    for name, sub in [("slewbench", parser), *subs.items()]:
        assert sub.description, f"{name} has no description"
        text = sub.format_help()
        assert not rest.search(text), f"reST markup in `{name} --help`:\n{text}"


def test_help_shows_every_meaningful_default():
    """Each option whose default is a value (not None, not an off switch) states it."""
    _, subs = _subparsers()
    for name, sub in subs.items():
        formatter = sub._get_formatter()
        for action in sub._actions:
            if (not action.option_strings or action.default in (None, False, argparse.SUPPRESS)
                    or action.required):
                continue
            text = formatter._expand_help(action)
            shown = {str(action.default)} | ({f"{action.default:g}"}
                                             if isinstance(action.default, float) else set())
            assert "default" in text and any(s in text for s in shown), (name, action.dest, text)


def test_reproduce_does_not_write_into_the_committed_results_by_default():
    _, subs = _subparsers()
    args = subs["reproduce"].parse_args([])
    out = (ROOT / args.out).resolve()
    committed = (ROOT / "results" / "paper").resolve()
    assert out != committed and committed not in out.parents
    ignored = subprocess.run(["git", "check-ignore", "-q", str(ROOT / args.out / "REPORT.md")],
                             cwd=ROOT)
    assert ignored.returncode == 0, f"{args.out} is not ignored by git"
    help_text = subs["reproduce"].format_help()
    assert "results/paper" in help_text  # how to regenerate the committed reproduction


# ------------------------------------------------------------------------------------------
# what the commands print
# ------------------------------------------------------------------------------------------
def test_sensitivity_prints_every_file_it_writes(tmp_path, capsys):
    out = tmp_path / "sens"
    assert main(["sensitivity", "paper-1", "--param", "dt", "--values", "1", "--no-optimum",
                 "--laws", "lagrange", "--out", str(out)]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("wrote ")
    printed = sorted(Path(p) for p in last[len("wrote "):].split(", "))
    written = sorted(p for p in out.iterdir() if not p.name.startswith("."))
    assert printed == written and {p.suffix for p in written} == {".json", ".csv", ".md"}


@pytest.mark.parametrize("argv", [["--help"], ["sweep", "--help"], ["bench", "--help"]])
def test_help_exits_cleanly(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 0 and "usage: slewbench" in capsys.readouterr().out


def test_a_case_error_without_a_file_is_one_line_and_exit_2(monkeypatch, capsys):
    """A CaseError that no front end translated still gives ``error: <field>: <what>``."""
    from benchmark import cli
    from solvers.core.case import Case

    def make_bad_case(args):
        Case.build("x", [1.0, 1.0, 3.0], 10.0, 1.0, [0, 0, 0, 1], [0, 0, 0], [0, 0, 0, 1],
                   wT=[0, 0, 0])
        return 0

    parser = cli.build_parser()
    args = parser.parse_args(["run", "paper-1"])
    args.func = make_bad_case
    monkeypatch.setattr(cli, "build_parser", lambda: _Fixed(parser, args))
    assert cli.main(["run", "paper-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: inertia: "), err


class _Fixed:
    def __init__(self, parser, args):
        self.parser, self.args = parser, args

    def parse_args(self, argv):
        return self.args

    def print_help(self):
        self.parser.print_help()
