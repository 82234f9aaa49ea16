"""Every public function and class in ``solvers/`` has a numpydoc docstring.

Public: a name without a leading underscore, listed in the module's ``__all__`` or defined
in the module, and the public methods of those classes. A docstring
passes when it has the sections a numpydoc reader looks for:

- ``Parameters`` when the callable takes arguments (for a class: those of its constructor,
  in the class docstring as ``Parameters`` or, for a record type, ``Attributes``), naming
  every argument;
- ``Returns`` (or ``Yields``) when it returns a value.

A method without a docstring of its own inherits its base class's, as :func:`inspect.getdoc`
does (the laws implement :class:`solvers.laws.SlewLaw`'s documented contract). Properties
need only a summary line. The parser is deliberately small (section title underlined with
dashes; ``name : type`` entries), and checked on examples below.
"""

from __future__ import annotations

import ast
import functools
import importlib
import inspect
import pkgutil
import re
import textwrap

import pytest

import solvers


_UNDERLINE = re.compile(r"\s*-{3,}\s*")
_ENTRY = re.compile(r"^(\*{0,2}[A-Za-z_][A-Za-z0-9_]*(?:\s*,\s*\*{0,2}[A-Za-z_][A-Za-z0-9_]*)*)"
                    r"\s*(?::.*)?$")


def numpydoc_sections(doc):
    """Section title -> list of its lines, for the sections underlined with dashes."""
    lines = inspect.cleandoc(doc or "").splitlines()
    out, current = {}, None
    for i, line in enumerate(lines):
        if (i + 1 < len(lines) and line.strip() and _UNDERLINE.fullmatch(lines[i + 1])
                and len(lines[i + 1].strip()) == len(line.strip())):
            current = line.strip()
            out[current] = []
            continue
        if current is not None and not _UNDERLINE.fullmatch(line):
            out[current].append(line)
    return out


def documented_names(section_lines):
    """Parameter names of a Parameters/Attributes section (unindented ``name : type`` lines)."""
    names = set()
    for line in section_lines:
        if not line.strip() or line[:1].isspace():
            continue
        match = _ENTRY.match(line.strip())
        if match:
            names.update(n.strip().lstrip("*") for n in match.group(1).split(","))
    return names


def _arguments(func, bound):
    try:
        params = list(inspect.signature(func).parameters.values())
    except (TypeError, ValueError):
        return []
    if bound and params and params[0].name in ("self", "cls"):
        params = params[1:]
    return [p.name for p in params]


def _returns_value(func):
    """True if the function's own body returns (or yields) something other than None."""
    func = inspect.unwrap(func)
    try:
        source = textwrap.dedent(inspect.getsource(func))
    except (OSError, TypeError):
        return False
    tree = ast.parse(source).body[0]
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            continue
        if isinstance(node, (ast.Yield, ast.YieldFrom)):
            return True
        if isinstance(node, ast.Return) and node.value is not None and not (
                isinstance(node.value, ast.Constant) and node.value.value is None):
            return True
        stack.extend(ast.iter_child_nodes(node))
    return False


def problems(name, func, doc, args, returns, record=False):
    """What ``doc`` lacks for a callable with ``args`` that returns a value if ``returns``."""
    if not doc:
        return [f"{name}: no docstring"]
    sections = numpydoc_sections(doc)
    found = []
    if args:
        titles = ("Parameters", "Attributes") if record else ("Parameters",)
        present = [t for t in titles if t in sections]
        if not present:
            found.append(f"{name}: no {' or '.join(titles)} section for {args}")
        else:
            named = set().union(*(documented_names(sections[t]) for t in present))
            missing = [a for a in args if a not in named]
            if missing:
                found.append(f"{name}: {present[0]} does not describe {missing}")
    if returns and not ({"Returns", "Yields"} & set(sections)):
        found.append(f"{name}: returns a value but has no Returns section")
    return found


def _public_modules():
    yield solvers
    for info in pkgutil.walk_packages(solvers.__path__, "solvers."):
        yield importlib.import_module(info.name)


def _public_objects(module):
    names = list(getattr(module, "__all__", ()))
    names += [n for n, obj in vars(module).items() if not n.startswith("_") and n not in names
              and getattr(obj, "__module__", None) == module.__name__]
    for n in names:
        obj = getattr(module, n)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == module.__name__:
            yield n, obj


def _check_class(qual, cls):
    found = []
    is_record = hasattr(cls, "__dataclass_fields__")
    init_args = _arguments(cls, bound=False)
    init_doc = cls.__dict__.get("__init__").__doc__ if "__init__" in cls.__dict__ else None
    doc = inspect.getdoc(cls)
    if init_doc and "Parameters" in numpydoc_sections(init_doc):
        doc = f"{doc}\n\n{inspect.cleandoc(init_doc)}"
    found += problems(qual, cls, doc, init_args, False, record=is_record)
    for name, attr in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(attr, (property, functools.cached_property)):
            if not (attr.__doc__ or "").strip():
                found.append(f"{qual}.{name}: property without a docstring")
            continue
        if not callable(getattr(attr, "__func__", attr)):
            continue
        func = getattr(attr, "__func__", attr)
        bound = not isinstance(attr, staticmethod)
        found += problems(f"{qual}.{name}", func, inspect.getdoc(getattr(cls, name)),
                          _arguments(func, bound), _returns_value(func))
    return found


def all_problems():
    found = []
    for module in _public_modules():
        for name, obj in _public_objects(module):
            qual = f"{module.__name__}.{name}"
            if inspect.isclass(obj):
                found += _check_class(qual, obj)
            else:
                found += problems(qual, obj, inspect.getdoc(obj), _arguments(obj, False),
                                  _returns_value(obj))
    return found


def test_public_solvers_api_has_numpydoc_sections():
    found = all_problems()
    assert not found, "\n".join(found)


def test_every_layer_is_covered():
    """The check walks every layer of solvers/ (a package it skipped would pass silently)."""
    names = {m.__name__ for m in _public_modules()}
    for layer in ("core", "laws", "simulators", "optimal_control"):
        assert any(n.startswith(f"solvers.{layer}.") or n == f"solvers.{layer}" for n in names)
    assert "solvers.optimal_control.optimum" in names


# ------------------------------------------------------------------------------------------
# the checker on examples (it must fail where a reader would complain)
# ------------------------------------------------------------------------------------------
def _good(q, w=None):
    """Do something.

    Parameters
    ----------
    q : (4,) array_like
        Quaternion [x, y, z, w].
    w : (3,) array_like, optional
        Body rate (rad/s).

    Returns
    -------
    float
    """
    return 1.0


def _no_returns(q):
    """Do something.

    Parameters
    ----------
    q : array
    """
    return q


def _incomplete(q, w):
    """Do something.

    Parameters
    ----------
    q : array
    """


def _no_sections(q):
    """Do something with q, returning nothing."""


@pytest.mark.parametrize("func, expected", [
    (_good, []),
    (_no_returns, ["no Returns section"]),
    (_incomplete, ["does not describe ['w']"]),
    (_no_sections, ["no Parameters section"]),
])
def test_checker_on_examples(func, expected):
    found = problems(func.__name__, func, inspect.getdoc(func), _arguments(func, False),
                     _returns_value(func))
    assert len(found) == len(expected)
    for message, words in zip(found, expected):
        assert words in message


def test_sections_parser_reads_titles_and_names():
    sections = numpydoc_sections(_good.__doc__)
    assert set(sections) == {"Parameters", "Returns"}
    assert documented_names(sections["Parameters"]) == {"q", "w"}
    assert documented_names(["x, y : float", "    both", "**kwargs", "t"]) == {"x", "y",
                                                                              "kwargs", "t"}
