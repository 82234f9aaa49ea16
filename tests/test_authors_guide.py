"""docs/authors-guide.md runs as written, and what it promises holds.

* The guide's worked example (the law block) and its testing snippet (the pytest block) are
  extracted from the Markdown and executed: the law is loaded from a file by its spec, as
  ``slewbench run --laws tracking_pd.py:TrackingPD`` loads it, and the snippet's own tests run
  on it. So the law reaches paper case 1 and the moving-target library case on both
  simulators, and the figures the guide quotes are the ones measured here.
* The example plug-in (examples/plugin-law, imported from its source tree, never installed)
  is the same law: it reaches the moving target, with the worked example's J_M.
* Every helper of the guide's stability table exists with the stated signature, and the
  worked example and the plug-in use no other helper of slewbench.
* The fixed-qT regulator the README used to show does not reach paper case 1 (the reaching
  check can fail), and the skeleton of docs/laws.md ("Add your own law") is the guide's law.

Tolerances (measured values in docs/authors-guide.md, section 10):

* simulators: J_M to 1e-8 relative, the batched simulator's documented accuracy (measured
  3.5e-11 on both cases);
* reaching: err T and err T+dt below 0.05 deg and |w(T) - wT| below 0.005 deg/s, on both
  simulators (measured 0.0094 deg and 6.0e-4 deg/s: a margin of 5 and 8 for another platform's
  round-off, and a thousand times below the 28-43 deg that a fixed-qT regulator misses by);
* quoted figures: the digits printed in the guide (6 significant digits of J_M, 4 of the
  errors), far above the 1e-13 deg by which the two simulators' errors differ.

Runtime: two adaptive runs and one batch of two for the guide's law, one batch for the
plug-in and one for the fixed-qT regulator, about 30 s on one core.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re
import types
from pathlib import Path

import numpy as np
import pytest

import slewbench
from benchmark.cases.library import LIBRARY_DIR
from solvers.core.attitude import relative_rotvec
from solvers.core.case import CaseBatch
from solvers.core.dynamics import torque_for
from solvers.laws import SlewLaw, divergence_reasons
from solvers.simulators.batch import simulate_batch

ROOT = Path(__file__).resolve().parent.parent
GUIDE = ROOT / "docs" / "authors-guide.md"
EXAMPLE_SRC = ROOT / "examples" / "plugin-law" / "src"
PLUGIN_SPEC = "slewbench_example_laws.pd:EigenAxisPD"
MOVING = "lib-moving-target-03"

ERR_T_DEG = 0.05
RATE_ERR_DEG_S = 0.005

_BLOCK = re.compile(r"<!-- authors-guide:(\w+) (\S+) -->\n```python\n(.*?)```", re.S)


def _blocks():
    found = {}
    for kind, name, code in _BLOCK.findall(GUIDE.read_text()):
        assert kind not in found, f"two '{kind}' blocks in {GUIDE.name}"
        found[kind] = (name, code)
    return found


def _section(text, heading):
    """The Markdown section under ``heading`` (to the next heading of the same level)."""
    level = heading.split(" ", 1)[0]
    start = text.index(heading + "\n")
    end = text.find(f"\n{level} ", start + len(heading))
    return text[start:] if end < 0 else text[start:end]


@pytest.fixture(scope="module")
def guide(tmp_path_factory):
    """The guide's testing snippet as a module, its LAW the guide's law written to a file."""
    blocks = _blocks()
    directory = tmp_path_factory.mktemp("guide")
    law_name, law_code = blocks["law"]
    (directory / law_name).write_text(law_code)
    test_name, test_code = blocks["test"]
    module = types.ModuleType(test_name.removesuffix(".py"))
    exec(compile(test_code, str(directory / test_name), "exec"), module.__dict__)
    assert module.LAW == f"{law_name}:TrackingPD"  # the spec the guide tells the reader to use
    module.LAW = f"{directory / law_name}:TrackingPD"
    return module


def test_the_guide_has_its_two_code_blocks():
    blocks = _blocks()
    assert set(blocks) == {"law", "test"}
    assert blocks["law"][0] == "tracking_pd.py" and "class TrackingPD(SlewLaw)" in blocks["law"][1]


def test_the_worked_example_agrees_between_the_simulators(guide):
    for i in range(len(guide.CASES)):
        guide.test_the_simulators_agree(i)


def test_the_worked_example_reaches_paper_1_and_the_moving_target(guide):
    assert [Path(c).stem for c in guide.CASES] == ["paper-1", MOVING]
    for i, name in enumerate(guide.CASES):
        guide.test_it_reaches_the_moving_target(i)
        case = slewbench.load_case(name)
        assert np.degrees(np.linalg.norm(case.wT)) > 0.1  # a moving target, not a fixed one
        for result in (r[i] for r in guide.results()):
            assert result.status == "ok", result.message
            assert result.err_T_deg < ERR_T_DEG
            assert result.err_T_next_deg < ERR_T_DEG
            assert result.rate_err_T_deg_s < RATE_ERR_DEG_S


def _row(result):
    return (f"| {result.J_M:.6g} | {result.err_T_deg:.3e} | {result.err_T_next_deg:.3e} | "
            f"{result.rate_err_T_deg_s:.3e} |")


def test_the_guide_quotes_the_measured_figures(guide):
    text = GUIDE.read_text()
    for reference, batched in zip(*guide.results()):
        assert _row(reference) in text, _row(reference)
        assert _row(batched) in text, _row(batched)
        assert f"{reference.J_M:.6g}" == f"{batched.J_M:.6g}"


def test_the_example_plugin_is_the_worked_example_and_reaches_the_moving_target(
        guide, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE_SRC))
    from solvers.laws import get_law, law_option_defaults

    plugin = get_law(PLUGIN_SPEC)
    assert plugin.name == "eigenaxis-pd"
    guide_law = get_law(guide.LAW)
    assert law_option_defaults(plugin) == law_option_defaults(guide_law) == {"bandwidth": 12.0}
    case = slewbench.load_case(LIBRARY_DIR / f"{MOVING}.toml")
    (result,) = simulate_batch([case], PLUGIN_SPEC)
    guide.assert_reaches(result)
    assert result.err_T_next_deg < ERR_T_DEG
    # the same equations and operations as the guide's law (batched there with paper-1)
    assert result.J_M == pytest.approx(guide.results()[1][1].J_M, rel=1e-12)
    # its docstring and README quote the same figures
    doc = importlib.import_module("slewbench_example_laws.pd").__doc__
    readme = (EXAMPLE_SRC.parent / "README.md").read_text()
    for reference in guide.results()[0]:
        for text in (doc, readme):
            assert f"{reference.J_M:.6g}" in text and f"{reference.err_T_deg:.3e}" in text


# ---------------------------------------------------------------------------------------------
# the stability promise
# ---------------------------------------------------------------------------------------------
_KINDS = ("class attribute", "attribute", "property", "field", "constant")
_TABLE_ROW = re.compile(r"^\| `([\w.]+)` \| (`\([^`]*\)`|" + "|".join(_KINDS) + r") \|", re.M)


def _promised():
    section = _section(GUIDE.read_text(), "## 4. The helpers you may rely on (stability promise)")
    return [(name, kind.strip("`")) for name, kind in _TABLE_ROW.findall(section)]


def _resolve(dotted):
    """(module, [attribute names]) for the longest importable prefix of ``dotted``."""
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        try:
            return importlib.import_module(".".join(parts[:k])), parts[k:]
        except ModuleNotFoundError:
            continue
    raise AssertionError(f"{dotted}: no importable module")


def _expected_parameters(signature):
    args = ast.parse(f"def f{signature}: pass").body[0].args
    out = []
    positional = args.posonlyargs + args.args
    defaults = [None] * (len(positional) - len(args.defaults)) + list(args.defaults)
    for arg, default in zip(positional, defaults):
        out.append((arg.arg, inspect.Parameter.POSITIONAL_OR_KEYWORD,
                    inspect.Parameter.empty if default is None else ast.literal_eval(default)))
    if args.vararg:
        out.append((args.vararg.arg, inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.empty))
    for arg, default in zip(args.kwonlyargs, args.kw_defaults):
        out.append((arg.arg, inspect.Parameter.KEYWORD_ONLY,
                    inspect.Parameter.empty if default is None else ast.literal_eval(default)))
    if args.kwarg:
        out.append((args.kwarg.arg, inspect.Parameter.VAR_KEYWORD, inspect.Parameter.empty))
    return out


def _assert_keeps(name, actual, expected):
    """The promise: the stated parameters, in order, with their defaults; a new parameter
    only after them and only with a default (before a ``**kwargs``, which stays)."""
    var_kw = inspect.Parameter.VAR_KEYWORD
    plain = [p for p in actual if p[1] is not var_kw]
    stated = [p for p in expected if p[1] is not var_kw]
    assert plain[:len(stated)] == stated, f"{name}: {actual} does not keep {expected}"
    assert all(p[2] is not inspect.Parameter.empty for p in plain[len(stated):]), name
    assert ([p[0] for p in actual if p[1] is var_kw]
            == [p[0] for p in expected if p[1] is var_kw]), name


def test_every_promised_helper_exists_with_its_signature():
    rows = _promised()
    names = {name for name, _ in rows}
    assert len(rows) >= 60 and len(names) == len(rows)
    assert {"solvers.core.dynamics.TargetMotion", "solvers.core.attitude.relative_rotvec",
            "solvers.core.dynamics.torque_for", "solvers.laws.SlewLaw"} <= names
    batch = CaseBatch(slewbench.load_case("paper-1"))
    for name, kind in rows:
        module, chain = _resolve(name)
        assert chain, f"{name}: a module, not a helper"
        if len(chain) == 1 and hasattr(module, "__all__"):
            assert chain[0] in module.__all__, f"{name} is not in {module.__name__}.__all__"
        holder = module
        for part in chain[:-1]:
            holder = getattr(holder, part)
        attr = chain[-1]
        if kind == "attribute":
            assert holder is CaseBatch, name
            assert hasattr(batch, attr), name
        elif kind == "field":
            assert attr in {f.name for f in dataclasses.fields(holder)}, name
        elif kind == "property":
            assert isinstance(inspect.getattr_static(holder, attr), property), name
        elif kind == "class attribute":
            assert hasattr(holder, attr) and not callable(getattr(holder, attr)), name
        elif kind == "constant":
            value = getattr(holder, attr)
            assert not callable(value), name
            if isinstance(value, Path):
                assert value.is_dir(), name
        else:
            obj = getattr(holder, attr)
            actual = [(p.name, p.kind, p.default)
                      for p in inspect.signature(obj).parameters.values()]
            _assert_keeps(name, actual, _expected_parameters(kind))


def _imported_names(code):
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in (
                "solvers", "benchmark", "slewbench"):
            for alias in node.names:
                yield f"{node.module}.{alias.name}"


def test_the_example_laws_use_only_promised_helpers():
    promised = {name for name, _ in _promised()}
    plugin = (EXAMPLE_SRC / "slewbench_example_laws" / "pd.py").read_text()
    for label, code in (("guide", _blocks()["law"][1]), ("guide test", _blocks()["test"][1]),
                        ("plug-in", plugin)):
        used = set(_imported_names(code))
        assert used and used <= promised, (label, sorted(used - promised))


# ---------------------------------------------------------------------------------------------
# the wrong pattern fails, and docs/laws.md shows the right one
# ---------------------------------------------------------------------------------------------
class FixedTargetPD(SlewLaw):
    """The pattern README.md showed before the guide: regulate to the fixed qT, rate error
    ``w - wT``. Wrong for a moving target."""

    name = "fixed-target-pd"
    uses_rate = True
    prior_samples = 0

    def __init__(self, cases, bandwidth=8.0):
        super().__init__(cases)
        self.bandwidth = bandwidth
        self.k = bandwidth / self.cases.duration

    def options(self):
        return {"bandwidth": self.bandwidth}

    def update_times(self):
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def update(self, t, q_measured, w_measured=None):
        return divergence_reasons(~np.isfinite(q_measured).all(axis=1), "non-finite measurement")

    def command(self, t, q, w):
        phi = relative_rotvec(q, self.cases.qT)
        w_dot = self.k**2 * phi - 2 * self.k * (w - self.cases.wT)
        return torque_for(self.cases.inertia, self.cases.momentum_bias, w, w_dot), None, None


def test_a_fixed_target_regulator_misses_paper_1(guide):
    (result,) = simulate_batch([slewbench.load_case("paper-1")], FixedTargetPD)
    assert result.status == "ok", result.message
    assert result.err_T_deg > 10.0  # measured 42.55 deg
    with pytest.raises(AssertionError):
        guide.assert_reaches(result)  # the guide's check catches it
    # the guide's comparison table quotes this run
    assert (f"{result.J_M:.3f} / {result.err_T_deg:.2f} deg / {result.rate_err_T_deg_s:.3f} "
            f"deg/s") in GUIDE.read_text()


def test_the_readme_skeleton_is_the_guide_law(guide):
    section = _section((ROOT / "docs" / "laws.md").read_text(), "## Add your own law")
    assert "](authors-guide.md)" in section  # the short version links the guide
    (code,) = [c for c in re.findall(r"```python\n(.*?)```", section, re.S)
               if "class " in c]
    namespace = {}
    exec(compile(code, "docs/laws.md", "exec"), namespace)
    skeleton = next(v for v in namespace.values()
                    if isinstance(v, type) and issubclass(v, SlewLaw) and v is not SlewLaw)
    from solvers.laws import get_law

    reference = get_law(guide.LAW)
    cases = [slewbench.load_case(c) for c in guide.CASES]
    mine, theirs = skeleton(cases), reference(cases)
    rng = np.random.default_rng(7)
    b = mine.cases
    for t in (0.0, 41.5, 179.0):
        q = b.q0 + 0.1 * rng.normal(size=(b.n, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        w = b.w0 + 0.01 * rng.normal(size=(b.n, 3))
        assert mine.update(t, q, w) is None and theirs.update(t, q, w) is None
        np.testing.assert_allclose(mine.command(t + 0.5, q, w)[0],
                                   theirs.command(t + 0.5, q, w)[0], rtol=1e-12, atol=1e-15)
