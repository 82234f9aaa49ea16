"""The law contract enforced where a law's output enters the loop, and laws with options.

Deliberately broken laws (wrong shape, wrong dtype, NaN, unsorted update times, exceptions in
each method) get the same one-line status on both simulators and through every command
(``run``, ``sweep``, ``sensitivity``, ``leaderboard``); a path spec writes only under
``--out``; ``--law-option`` reaches the law and the results; classes enter from Python.

The expected messages are written out here by hand from the contract (solvers/laws/base.py),
not captured from the code's output.
"""

from __future__ import annotations

import json
import pickle
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import slewbench
from benchmark.cli import main
from benchmark.cases.library import LIBRARY_DIR
from solvers.core.case import CaseBatch
from solvers.laws import LawSpecError, SlewLaw, resolve_law, resolve_laws
from solvers.simulators.batch import simulate_batch
from solvers.simulators.simulate import simulate

# A short slew (10 s, dt = 1 s, spherical body, rest to rest through 30 deg about z): every
# simulation in this file takes well under a second.
SHORT_CASE = """\
name = "short"
description = "10 s rest-to-rest slew of a spherical body through 30 deg about z"
[body]
inertia = [10.0, 10.0, 10.0]
[slew]
duration = 10.0
sample_period = 1.0
q0 = [0.0, 0.0, 0.0, 1.0]
w0 = [0.0, 0.0, 0.0]
qT = [0.0, 0.0, 0.25881904510252074, 0.9659258262890683]
wT = [0.0, 0.0, 0.0]
"""

# Broken laws, one module: each class breaks one rule. ``command`` of the base is a plain
# PD on the rotation vector (a real law: it slews), so each class differs in one place only.
BROKEN = '''
import numpy as np
from solvers.core.attitude import relative_rotvec
from solvers.laws import SlewLaw


class Healthy(SlewLaw):
    name = "nc3-pd"
    uses_rate = True

    def update_times(self):
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def update(self, t, q_measured, w_measured=None):
        return None

    def time_scale(self, t_start, t_end):
        return 0.45  # 1 / omega_n of the loop: a fixed-step integrator resolves it

    def command(self, t, q, w):
        err = relative_rotvec(q, self.cases.qT)
        return 10.0 * (0.5 * err - 1.0 * w), None, None


class Shape(Healthy):
    def command(self, t, q, w):
        return super().command(t, q, w)[0][0], None, None


class IntTorque(Healthy):
    def command(self, t, q, w):
        return np.zeros((self.cases.n, 3), dtype=np.int64), None, None


class NotATriple(Healthy):
    def command(self, t, q, w):
        return super().command(t, q, w)[0]


class NaNTorque(Healthy):
    def command(self, t, q, w):
        torque = super().command(t, q, w)[0]
        return (torque * np.nan if t >= 4.5 else torque), None, None


class Unsorted(Healthy):
    def update_times(self):
        return np.array([0.0, 2.0, 1.0, 3.0])


class LateStart(Healthy):
    def update_times(self):
        return np.array([1.0, 2.0])


class PastT(Healthy):
    def update_times(self):
        return np.arange(11.0)


class BadReasons(Healthy):
    def update(self, t, q_measured, w_measured=None):
        return ["ok"] * (self.cases.n + 1)


class FeedforwardShape(Healthy):
    state_feedback = False

    def command(self, t, q, w):
        return np.zeros((self.cases.n, 3)), None, None

    def feedforward(self, times):
        return np.zeros((self.cases.n, 3)), None, None


class RaisesInInit(Healthy):
    def __init__(self, cases, gain=1.0):
        super().__init__(cases)
        raise ValueError("gain table missing")


class RaisesInUpdateTimes(Healthy):
    def update_times(self):
        raise RuntimeError("no clock")


class RaisesInUpdate(Healthy):
    def update(self, t, q_measured, w_measured=None):
        if t >= 3.0:
            raise RuntimeError("gain table exhausted")
        return None


class RaisesInCommand(Healthy):
    def command(self, t, q, w):
        return [][1]


class RaisesInStart(Healthy):
    prior_samples = 1

    def start(self, q_prior):
        raise KeyError("prior")


class Tunable(Healthy):
    name = "tunable"

    def __init__(self, cases, gain=10.0):
        super().__init__(cases)
        self.gain = float(gain)

    def command(self, t, q, w):
        err = relative_rotvec(q, self.cases.qT)
        return self.gain * (0.5 * err - 1.0 * w), None, None
'''

# what each broken law gets: (status, message), the same on both simulators and everywhere
EXPECTED = {
    "Shape": ("error", "nc3-pd.command returned torque of shape (3,), expected ({n}, 3)"),
    "IntTorque": ("error", "nc3-pd.command returned torque of dtype int64, expected float"),
    "NotATriple": ("error", "nc3-pd.command returned an array of shape ({n}, 3), expected "
                            "(torque, w_des, w_dot_des)"),
    "NaNTorque": ("diverged", "diverged at t = {t} s: nc3-pd.command returned a non-finite "
                              "torque"),
    "Unsorted": ("error", "nc3-pd.update_times must be strictly increasing, got 2 then 1 at "
                          "index 2"),
    "LateStart": ("error", "nc3-pd.update_times must start at 0, starts at 1"),
    "PastT": ("error", "nc3-pd.update_times returned 10, expected times in [0, T) with T = 10"),
    "BadReasons": ("error", "nc3-pd.update returned {n1} reasons of type str, expected None or "
                            "{n} strings (one per case)"),
    "FeedforwardShape": ("error", "nc3-pd.feedforward returned torque of shape ({n}, 3), "
                                  "expected ({n}, {m}, 3)"),
    "RaisesInInit": ("error", "nc3-pd raised ValueError: gain table missing (broken_laws.py, "
                              "line 79, in __init__)"),
    "RaisesInUpdateTimes": ("error", "nc3-pd raised RuntimeError: no clock (broken_laws.py, "
                                     "line 84, in update_times)"),
    "RaisesInUpdate": ("error", "nc3-pd raised RuntimeError: gain table exhausted "
                                "(broken_laws.py, line 90, in update)"),
    "RaisesInCommand": ("error", "nc3-pd raised IndexError: list index out of range "
                                 "(broken_laws.py, line 96, in command)"),
    "RaisesInStart": ("error", "nc3-pd raised KeyError: 'prior' (broken_laws.py, line 103, "
                               "in start)"),
}


@pytest.fixture
def broken(tmp_path):
    """The module of broken laws, written to a file (loaded by file spec and imported)."""
    path = tmp_path / "src" / "broken_laws.py"
    path.parent.mkdir()
    path.write_text(BROKEN)
    return path


@pytest.fixture
def short_case(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SHORT_CASE)
    return path


def _check(result, name, n, m=None):
    status, message = EXPECTED[name]
    assert result.status == status
    if status == "diverged":
        # the first time the torque was NaN: a stage time of the integrator, >= 4.5 s, before
        # the end of the segment that starts at the first update after 4.5 s
        assert 4.5 <= result.diverged_at < 6.0
        assert result.message == message.format(t=f"{result.diverged_at:.6g}")
        assert result.J_M is None and result.err_T_deg is None
    else:
        assert result.message == message.format(n=n, n1=n + 1, m=m)
        assert result.J_M is None


def _the_line_numbers_are_right():
    """EXPECTED's line numbers point into BROKEN at the raising statements."""
    lines = BROKEN.splitlines()
    for name, (status, message) in EXPECTED.items():
        if "line" in message:
            number = int(message.split("line ")[1].split(",")[0])
            assert "raise" in lines[number - 1] or "[][1]" in lines[number - 1], name


def test_expected_line_numbers_point_at_the_raises():
    _the_line_numbers_are_right()


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_a_broken_law_gets_the_same_status_on_both_simulators(broken, short_case, name):
    case = slewbench.load_case(short_case)
    spec = f"{broken}:{name}"
    reference = simulate(case, spec)
    batched = simulate_batch([case, case, case, case], spec)
    # the batched path's feed-forward has its own time grid: m half-steps + 1 of a segment
    _check(reference, name, 1, m=None if name != "FeedforwardShape" else _grid_size(
        reference.message))
    for result in batched:
        _check(result, name, 4, m=None if name != "FeedforwardShape" else _grid_size(
            result.message))


def _grid_size(message):
    return int(message.rsplit(", ", 2)[-2])


def test_a_healthy_law_is_untouched_by_the_checks(broken, short_case):
    """The checks change nothing: the healthy PD gives the same J_M on both simulators
    (the batch's documented accuracy, 1e-8), and a result 'ok'."""
    case = slewbench.load_case(short_case)
    reference = simulate(case, f"{broken}:Healthy")
    (batched,) = simulate_batch([case], f"{broken}:Healthy")
    assert reference.status == batched.status == "ok"
    assert batched.J_M == pytest.approx(reference.J_M, rel=1e-8)
    assert reference.J_M > 0


def test_one_broken_case_of_a_batch_does_not_leak_into_a_healthy_law(broken, short_case):
    case = slewbench.load_case(short_case)
    results = simulate_batch([case, case], f"{broken}:NaNTorque")
    assert [r.status for r in results] == ["diverged", "diverged"]
    healthy = simulate_batch([case, case], f"{broken}:Healthy")
    assert [r.status for r in healthy] == ["ok", "ok"]


def _summary(out):
    return json.loads((Path(out) / "summary.json").read_text())


# the wrong shape in the default suite; the other two kinds (each ~20 s) with `-m slow`
@pytest.mark.parametrize("name", ["Shape", pytest.param("NaNTorque", marks=pytest.mark.slow),
                                  pytest.param("Unsorted", marks=pytest.mark.slow)])
def test_every_command_reports_the_same_status(broken, short_case, tmp_path, capsys, name):
    """run (adaptive simulator), sweep, sensitivity and leaderboard (batched): one line."""
    spec = f"{broken}:{name}"
    laws = f"lagrange,{spec}"
    assert main(["run", str(short_case), "--no-optimum", "--laws", laws,
                 "--out", str(tmp_path / "run")]) == 0
    run = _summary(tmp_path / "run")["cases"][0]["laws"]["nc3-pd"]
    status, message = EXPECTED[name]
    assert run["status"] == status
    sweep_spec = tmp_path / "sweep.toml"
    sweep_spec.write_text(f'laws = ["lagrange", "{spec}"]\n[options]\noptimum = false\n'
                          f'[grid]\nbase = "{short_case}"\n[grid.parameters]\n'
                          f'w0_scale = [0.0, 1.0]\n')
    assert main(["sweep", str(sweep_spec), "--out", str(tmp_path / "sweep"), "--workers", "1",
                 "--no-progress"]) == 0
    sweep_rows = [json.loads(p.read_text()) for p in (tmp_path / "sweep" / "parts").glob("*")]
    assert len(sweep_rows) == 2
    assert main(["sensitivity", str(short_case), "--param", "dt", "--values", "1",
                 "--no-optimum", "--laws", laws, "--out", str(tmp_path / "sens")]) == 0
    sens = json.loads((tmp_path / "sens" / "sensitivity_dt.json").read_text())
    capsys.readouterr()
    messages = [run["message"]]
    for part in sweep_rows:
        law = part["laws"]["nc3-pd"]
        assert law["status"] == status
        messages.append(law["message"])
    (sens_row,) = [r for r in sens["rows"] if r["law"] == "nc3-pd"]
    assert sens_row["status"] == status
    if status == "error":
        # the message is the law's, word for word, whichever simulator ran it
        assert set(messages) == {message.format(n=1)}
    else:
        assert all(m.startswith("diverged at t = ") and m.endswith(
            "nc3-pd.command returned a non-finite torque") for m in messages)
    assert "Traceback" not in capsys.readouterr().err


def test_the_leaderboard_reports_a_broken_law_as_a_failure(broken, tmp_path, capsys):
    case = "lib-analytic-principal-08"
    assert main(["leaderboard", "--laws", f"lagrange,{broken}:Shape", "--only", case,
                 "--out", str(tmp_path / "board"), "--workers", "1", "--no-progress"]) == 0
    board = json.loads((tmp_path / "board" / "leaderboard.json").read_text())
    (record,) = board["cases"]
    law = record["laws"]["nc3-pd"]
    assert law["status"] == "error"
    assert law["message"] == "nc3-pd.command returned torque of shape (3,), expected (1, 3)"
    assert record["laws"]["lagrange"]["status"] == "ok"
    ranking = {g["law"]: g for g in board["ranking"]}
    assert ranking["nc3-pd"]["failures"] == 1 and ranking["lagrange"]["failures"] == 0
    capsys.readouterr()


@pytest.mark.slow  # 26 s: a leaderboard run; the options' recording in run and sweep stays default
def test_the_leaderboard_records_law_options(broken, tmp_path, capsys):
    case = "lib-analytic-principal-08"
    assert main(["leaderboard", "--laws", f"osculating-fd,{broken}:Tunable", "--only", case,
                 "--law-option", "osculating-fd.order=1", "--law-option", "tunable.gain=4.0",
                 "--out", str(tmp_path / "board"), "--workers", "1", "--no-progress"]) == 0
    capsys.readouterr()
    board = json.loads((tmp_path / "board" / "leaderboard.json").read_text())
    assert [(e["law"], e["options"]) for e in board["laws"]] == [
        ("osculating-fd", {"order": 1}), ("tunable", {"gain": 4.0})]
    text = (tmp_path / "board" / "leaderboard.md").read_text()
    assert (f"Laws: `osculating-fd` = `osculating-fd` with order = 1; `tunable` = "
            f"`{broken}:Tunable` with gain = 4.0.") in text


def test_a_path_spec_writes_only_under_out(broken, short_case, tmp_path, capsys):
    source_dir = broken.parent
    before = sorted(p.name for p in source_dir.iterdir())
    out = tmp_path / "out"
    assert main(["run", str(short_case), "--no-optimum", "--laws",
                 f"{broken}:Healthy,{broken}:Tunable", "--out", str(out)]) == 0
    capsys.readouterr()
    assert sorted(p.name for p in source_dir.iterdir() if p.suffix != ".pyc"
                  and p.name != "__pycache__") == [n for n in before if n != "__pycache__"]
    assert sorted(p.name for p in (out / "short").iterdir()) == ["nc3-pd.csv", "tunable.csv"]
    summary = _summary(out)
    assert set(summary["cases"][0]["laws"]) == {"nc3-pd", "tunable"}
    assert [s["source"] for s in summary["options"]["law_specs"]] == [
        f"{broken}:Healthy", f"{broken}:Tunable"]


def test_a_class_without_a_name_is_named_after_the_class(tmp_path, short_case, capsys):
    path = tmp_path / "plain.py"
    path.write_text(BROKEN.replace('name = "nc3-pd"', 'name = ""'))
    out = tmp_path / "out"
    assert main(["run", str(short_case), "--no-optimum", "--laws", f"{path}:Healthy",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    assert (out / "short" / "Healthy.csv").is_file()


def test_two_specs_of_one_name_are_an_input_error(broken, short_case, tmp_path, capsys):
    code = main(["run", str(short_case), "--no-optimum", "--laws",
                 f"{broken}:Healthy,{broken}:Shape", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("error: --laws: 2 laws resolve to the name 'nc3-pd' (")
    assert not (tmp_path / "summary.json").exists()


def test_law_option_changes_the_result_and_is_recorded(short_case, tmp_path, capsys):
    """osculating-fd order 1 (a first-order difference, lagged by dt/2) and order 2 give
    different costs; the option is in summary.json (the run's options and the law's entry)
    and in the CSV header."""
    costs = {}
    for order in (1, 2):
        out = tmp_path / f"order{order}"
        assert main(["run", str(short_case), "--no-optimum", "--laws", "osculating-fd",
                     "--law-option", f"osculating-fd.order={order}", "--out", str(out)]) == 0
        summary = _summary(out)
        law = summary["cases"][0]["laws"]["osculating-fd"]
        assert law["options"]["order"] == order
        assert summary["options"]["law_specs"] == [
            {"name": "osculating-fd", "source": "osculating-fd",
             "class": "solvers.laws.osculating_fd.OsculatingFDLaw", "options": {"order": order}}]
        header = (out / "short" / "osculating-fd.csv").read_text().splitlines()[:4]
        assert any(f"'order': {order}" in line for line in header)
        costs[order] = law["J_M"]
    capsys.readouterr()
    assert costs[1] != pytest.approx(costs[2], rel=1e-6)


@pytest.mark.parametrize("option, message", [
    ("osculating-fd.gain=1", "error: --law-option: law 'osculating-fd': unknown option "
                             "'gain'; valid options: order (default 2)"),
    ("osculating.order=1", "error: --law-option: options for 'osculating', which is not among "
                           "the laws run: unknown law 'osculating'; did you mean "
                           "'osculating-fd'? (valid: osculating-fd)"),
    ("osculating-fd.order", "error: --law-option: 'osculating-fd.order': expected "
                            "LAW.KEY=VALUE, e.g. osculating-fd.order=1"),
    ("osculating-fd.order=two", "error: --law-option: 'osculating-fd.order=two': 'two' is not "
                                "a TOML value (a string needs quotes: order='\"two\"')"),
])
def test_bad_law_options_are_exit_2_naming_the_law_and_key(short_case, tmp_path, capsys,
                                                           option, message):
    code = main(["run", str(short_case), "--no-optimum", "--laws", "osculating-fd",
                 "--law-option", option, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip() == message


def test_an_option_value_the_law_rejects_is_the_laws_error(short_case, tmp_path, capsys):
    assert main(["run", str(short_case), "--no-optimum", "--laws", "osculating-fd",
                 "--law-option", "osculating-fd.order=3", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    law = _summary(tmp_path)["cases"][0]["laws"]["osculating-fd"]
    assert law["status"] == "error"
    assert law["message"].startswith("osculating-fd raised ValueError: order must be 1 or 2, "
                                     "got 3 (osculating_fd.py, line ")


def test_sweep_spec_law_tables_and_the_command_line_option(broken, short_case, tmp_path,
                                                           capsys):
    spec = tmp_path / "tables.toml"
    spec.write_text(f'[laws."{broken}:Tunable"]\ngain = 5.0\n[laws.lagrange]\n'
                    f'[options]\noptimum = false\n[grid]\nbase = "{short_case}"\n'
                    f'[grid.parameters]\nw0_scale = [0.0]\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "a"), "--workers", "1",
                 "--no-progress"]) == 0
    assert main(["sweep", str(spec), "--out", str(tmp_path / "b"), "--workers", "1",
                 "--no-progress", "--law-option", "tunable.gain=20.0"]) == 0
    capsys.readouterr()
    costs = {}
    for run in ("a", "b"):
        summary = json.loads((tmp_path / run / "summary.json").read_text())
        (entry,) = [s for s in summary["options"]["law_specs"] if s["name"] == "tunable"]
        (part,) = [json.loads(p.read_text()) for p in (tmp_path / run / "parts").glob("*")]
        costs[run] = (entry["options"]["gain"], part["laws"]["tunable"]["J_M"])
    assert costs["a"][0] == 5.0 and costs["b"][0] == 20.0
    assert costs["a"][1] != pytest.approx(costs["b"][1], rel=1e-6)
    bad = tmp_path / "bad.toml"
    bad.write_text(spec.read_text().replace("gain = 5.0", "gian = 5.0"))
    assert main(["sweep", str(bad), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"error: {bad}: laws.{broken}:Tunable: law 'tunable': unknown option "
                   f"'gian'; valid options: gain (default 10.0)")


def test_python_takes_classes_and_rereads_a_redefined_one(broken, short_case):
    """A class from Python is used as given: redefining it (a notebook cell run again with
    another gain) changes the result; a `__main__:Cell` spec reads the class anew too."""
    import importlib.util

    loader = importlib.util.spec_from_file_location("broken_laws_for_api", broken)
    module = importlib.util.module_from_spec(loader)
    loader.loader.exec_module(module)

    def cell(gain):
        class Cell(module.Tunable):
            name = "cell"

            def __init__(self, cases):
                super().__init__(cases, gain=gain)
        return Cell

    costs = []
    main_module = sys.modules["__main__"]
    for gain in (6.0, 12.0):
        Cell = cell(gain)
        result = slewbench.run(short_case, laws=[Cell, "lagrange"], optimum=False)
        costs.append(result.records[0]["laws"]["cell"]["J_M"])
        assert result.history(Cell)["t"][-1] == 10.0
        setattr(main_module, "SlewbenchTestCell", Cell)
        try:
            by_spec = slewbench.run(short_case, laws="__main__:SlewbenchTestCell",
                                    optimum=False)
        finally:
            delattr(main_module, "SlewbenchTestCell")
        assert by_spec.records[0]["laws"]["cell"]["J_M"] == costs[-1]
    assert costs[0] != pytest.approx(costs[1], rel=1e-6)
    # an instance stands for its class; options by dict
    instance = module.Tunable(slewbench.load_case(short_case))
    by_dict = slewbench.run(short_case, laws={instance: {"gain": 6.0}}, optimum=False)
    via_options = slewbench.run(short_case, laws=[module.Tunable], optimum=False,
                                law_options={"tunable": {"gain": 6.0}})
    assert (by_dict.records[0]["laws"]["tunable"]["J_M"]
            == via_options.records[0]["laws"]["tunable"]["J_M"])


def test_a_file_spec_is_executed_again_when_the_file_changes(tmp_path, short_case):
    path = tmp_path / "edited.py"
    path.write_text(BROKEN)
    first = resolve_law(f"{path}:Tunable").law_class
    assert resolve_law(f"{path}:Tunable").law_class is first  # unchanged file: same class
    path.write_text(BROKEN.replace("gain=10.0", "gain=11.0"))
    second = resolve_law(f"{path}:Tunable").law_class
    assert second is not first
    assert resolve_law(f"{path}:Tunable").options == {}


def test_a_spec_pickles_to_the_same_law(broken):
    """Sweep workers receive laws pickled: a spec string re-resolves, with its options."""
    (spec,) = resolve_laws(f"{broken}:Tunable", {"tunable": {"gain": 3.0}})
    again = pickle.loads(pickle.dumps(spec))
    assert again == spec and again.options == {"gain": 3.0}
    (builtin,) = resolve_laws("osculating-fd", {"osculating-fd": {"order": 1}})
    assert pickle.loads(pickle.dumps(builtin)) == builtin


def test_the_class_is_never_modified(broken):
    spec = resolve_law(f"{broken}:Healthy")
    law = spec.build(CaseBatch(slewbench.load_case({
        "name": "x", "body": {"inertia": [1.0, 1.0, 1.0]},
        "slew": {"duration": 10.0, "sample_period": 1.0, "q0": [0, 0, 0, 1], "w0": [0, 0, 0],
                 "qT": [0, 0, 0, 1], "wT": [0, 0, 0]}})))
    assert law.name == "nc3-pd"
    nameless = type("Nameless", (spec.law_class,), {"name": ""})
    built = resolve_law(nameless).build(law.cases)
    assert built.name == "Nameless" and nameless.name == ""


def test_resolve_rejects_what_is_not_a_law():
    with pytest.raises(LawSpecError, match="is not a subclass of solvers.laws.SlewLaw"):
        resolve_law(dict)
    with pytest.raises(LawSpecError, match="^laws: no law given$"):
        resolve_laws("")


def test_the_slewbench_namespace_holds_its_api_only():
    public = {n for n in dir(slewbench) if not n.startswith("_")}
    assert public == {"load_case", "run", "plot", "Result", "InputError"}
    assert slewbench.__version__


def test_plot_draws_every_law_and_the_optimum(short_case, tmp_path):
    result = slewbench.run(short_case, laws="lagrange,osculating", optimum=False)
    fig = slewbench.plot(result, path=tmp_path / "h.png")
    assert (tmp_path / "h.png").stat().st_size > 0
    axes = fig.get_axes()
    assert len(axes) == 3
    labels = [line.get_label() for line in axes[0].get_lines()]
    assert labels == ["lagrange", "osculating"]
    # the torque panel is |M| of the history, point for point
    h = result.history("lagrange")
    np.testing.assert_array_equal(axes[0].get_lines()[0].get_ydata(),
                                  np.linalg.norm(h["M"], axis=1))
    with pytest.raises(KeyError, match="no history of"):
        slewbench.plot(result, laws=["optimum"])


def test_target_motion_is_the_torque_free_motion_through_the_target():
    """Closed form for a spherical body without bias (the body rate is constant and
    q(t) = qT (x) exp(wT (t - T))); for an asymmetric biased body the inertial angular momentum
    and the kinetic energy are conserved and the motion passes through (qT, wT) at T and
    through the case's qT_next at T + dt."""
    from solvers.core.attitude import eigen_angle, quat_from_rotvec, quat_multiply, rotation_matrix
    from solvers.core.dynamics import TargetMotion

    sphere = slewbench.load_case({
        "name": "sphere", "body": {"inertia": [5.0, 5.0, 5.0]},
        "slew": {"duration": 20.0, "sample_period": 1.0, "q0": [0, 0, 0, 1], "w0": [0, 0, 0],
                 "qT": [0.0, 0.6, 0.0, 0.8], "wT": [1.0, -2.0, 0.5]}})
    target = TargetMotion(CaseBatch(sphere))
    for t in (0.0, 7.3, 20.0, 21.0):
        q, w, w_dot = target(t)
        exact = quat_multiply(sphere.qT, quat_from_rotvec(sphere.wT * (t - 20.0)))
        assert eigen_angle(q[0], exact) < 1e-10
        np.testing.assert_allclose(w[0], sphere.wT, atol=1e-12)
        np.testing.assert_allclose(w_dot[0], 0.0, atol=1e-12)
    case = slewbench.load_case({
        "name": "tumbling", "body": {"inertia": [3.0, 5.0, 7.0],
                                     "momentum_bias": [0.2, -0.1, 0.3]},
        "slew": {"duration": 30.0, "sample_period": 2.0, "q0": [0, 0, 0, 1], "w0": [0, 0, 0],
                 "qT": [0.5, 0.5, 0.5, 0.5], "wT": [2.0, 3.0, -1.0]}})
    target = TargetMotion(CaseBatch([case, case]))

    def invariants(q, w):
        momentum = case.inertia @ w + case.momentum_bias  # body axes
        inertial = rotation_matrix(q) @ momentum  # R maps body to inertial components
        return inertial, 0.5 * w @ case.inertia @ w

    h_T, e_T = invariants(case.qT, case.wT)
    for t in (0.0, 11.0, 30.0, 32.0):
        q, w, _ = target(t)
        np.testing.assert_array_equal(q[0], q[1])
        h, e = invariants(q[0], w[0])
        np.testing.assert_allclose(h, h_T, rtol=1e-10, atol=1e-10)
        assert e == pytest.approx(e_T, rel=1e-10)
    q, w, _ = target(30.0)
    assert eigen_angle(q[0], case.qT) < 1e-12 and np.allclose(w[0], case.wT, atol=1e-14)
    assert eigen_angle(target(32.0)[0][0], case.qT_next) < 1e-9
    with pytest.raises(ValueError, match="outside"):
        target(33.0)


def _install_broken_plugin(tmp_path, monkeypatch):
    """A distribution whose entry point names a module that does not exist (what pip leaves
    for importlib.metadata), on sys.path for this test only."""
    import solvers.laws.registry as registry

    dist = tmp_path / "site" / "broken_plugin-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[slewbench.laws]\nbroken-law = no_such_pkg.x:Law\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.setattr(registry, "_WARNED", set())


def test_a_broken_plugin_is_skipped_with_one_warning_unless_named(tmp_path, monkeypatch,
                                                                   capsys):
    from solvers.laws import LawPluginWarning, registered_laws

    _install_broken_plugin(tmp_path, monkeypatch)
    with pytest.warns(LawPluginWarning, match="law 'broken-law': entry point 'no_such_pkg.x:Law'"
                                              " failed to load: ModuleNotFoundError"):
        names = [s.name for s in registered_laws()]
    assert "broken-law" not in names and names[:3] == ["lagrange", "osculating",
                                                       "osculating-fd"]
    assert main(["leaderboard", "--only", "lib-analytic-principal-08", "--out",
                 str(tmp_path / "board"), "--workers", "1", "--no-progress",
                 "--laws", "broken-law"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --laws: law 'broken-law': entry point") and err.count("\n") == 1


def test_the_leaderboard_default_laws_skip_a_broken_plugin(tmp_path, monkeypatch, capsys):
    _install_broken_plugin(tmp_path, monkeypatch)
    import benchmark.studies.leaderboard.command as leaderboard

    seen = {}

    def fake_run(entries, laws, out_dir, **kwargs):
        seen["laws"] = [s.name for s in laws]
        raise SystemExit(0)  # the laws are what this test is about: stop before the work

    monkeypatch.setattr(leaderboard, "run_leaderboard", fake_run)
    with pytest.raises(SystemExit):
        main(["leaderboard", "--only", "lib-analytic-principal-08", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert seen["laws"][:3] == ["lagrange", "osculating", "osculating-fd"]
    assert "broken-law" not in seen["laws"]
    assert err.count("warning: law 'broken-law'") == 1


def test_leaderboard_cases_that_do_not_exist_are_named(tmp_path, capsys):
    missing = tmp_path / "nonexistent"
    assert main(["leaderboard", "--cases", str(missing), "--laws", "lagrange",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"error: --cases: no such directory '{missing}' (give 'library' or a "
                   f"directory of case files with a reference.csv)")


_SCOPED = '''
import time
import numpy as np
from solvers.laws import SlewLaw


class RestToRestOnly(SlewLaw):
    """Zero torque, but only for rest-to-rest cases; burns known CPU in update and command."""
    name = "rest-only"

    def not_applicable(self):
        moving = np.linalg.norm(self.cases.wT, axis=1) > 0
        return ["moving target (wT != 0)" if m else "" for m in moving] if moving.any() else None

    def update_times(self):
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def update(self, t, q_measured, w_measured=None):
        end = time.process_time() + 0.004
        while time.process_time() < end:
            pass
        return None

    def command(self, t, q, w):
        end = time.process_time() + 0.0005
        while time.process_time() < end:
            pass
        return np.zeros((self.cases.n, 3)), None, None
'''


def test_not_applicable_cases_are_neither_run_nor_failures(tmp_path, short_case):
    path = tmp_path / "scoped.py"
    path.write_text(_SCOPED)
    rest = slewbench.load_case(short_case)
    moving = slewbench.load_case({"name": "moving", "body": {"inertia": [10.0, 10.0, 10.0]},
                                  "slew": {"duration": 10.0, "sample_period": 1.0,
                                           "q0": [0, 0, 0, 1], "w0": [0, 0, 0],
                                           "qT": [0, 0, 0, 1], "wT": [0.0, 0.0, 1.0]}})
    results = simulate_batch([rest, moving, rest], f"{path}:RestToRestOnly")
    assert [r.status for r in results] == ["ok", "not_applicable", "ok"]
    assert results[1].message == "moving target (wT != 0)" and results[1].J_M is None
    assert results[0].J_M == 0.0
    alone = simulate(moving, f"{path}:RestToRestOnly")
    assert alone.status == "not_applicable" and alone.message == "moving target (wT != 0)"


def test_cpu_per_update_is_one_update_plus_one_command(tmp_path, short_case):
    """The law burns 4 ms of CPU per update and 0.5 ms per command (busy loops on
    process_time): one control cycle is 4.5 ms, whatever the integrator's number of calls."""
    path = tmp_path / "scoped.py"
    path.write_text(_SCOPED)
    case = slewbench.load_case(short_case)
    reference = simulate(case, f"{path}:RestToRestOnly")
    assert 0.0045 <= reference.cpu_per_update_s < 0.0045 + 0.002
    assert 0.0 <= reference.cpu_setup_s < 0.01
    (alone,) = simulate_batch([case], f"{path}:RestToRestOnly")  # a batch of one: timed too
    assert 0.0045 <= alone.cpu_per_update_s < 0.0045 + 0.002
    batched = simulate_batch([case, case], f"{path}:RestToRestOnly")
    assert all(r.cpu_per_update_s is None and r.cpu_setup_s is None for r in batched)
    assert reference.metrics()["cpu_per_update_s"] == reference.cpu_per_update_s
