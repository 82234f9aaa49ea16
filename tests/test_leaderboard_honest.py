"""A leaderboard that a law doing nothing cannot win: completion first, then the gap.

Adversarial laws (zero torque, a law that stops steering at T/2, one that overshoots with a
large torque) all spend less than J* or miss the target; none may outrank a law that
completes its cases. The completion rule's tolerances are checked against hand-made terminal
errors, and the ranking and the Markdown against the board's own records.
"""

from __future__ import annotations

import json

import pytest

from benchmark.cli import main
from solvers.core.completion import ATTITUDE_TOLERANCE_DEG, RATE_TOLERANCE_DEG_S, completed

ADVERSARIES = '''
import numpy as np
from solvers.laws import SlewLaw, get_law


class Zero(SlewLaw):
    name = "zero-torque"

    def update_times(self):
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def update(self, t, q_measured, w_measured=None):
        return None

    def command(self, t, q, w):
        return np.zeros((self.cases.n, 3)), None, None


class HalfWay(SlewLaw):
    """The osculating law until T/2, then nothing."""
    name = "half-way"
    uses_rate = True

    def __init__(self, cases):
        super().__init__(cases)
        self.inner = get_law("osculating")(self.cases)

    def update_times(self):
        return self.inner.update_times()

    def update(self, t, q_measured, w_measured=None):
        return self.inner.update(t, q_measured, w_measured)

    @property
    def state_feedback(self):
        return self.inner.state_feedback

    def time_scale(self, t_start, t_end):
        return self.inner.time_scale(t_start, t_end)

    def command(self, t, q, w):
        torque, _, _ = self.inner.command(t, q, w)
        return (torque if t < 0.5 * self.cases.duration else 0.0 * torque), None, None


class Overshoot(HalfWay):
    """Three times the osculating law's torque for the first half, then nothing: arrives
    early, fast, and flies past the target."""
    name = "overshoot"

    def command(self, t, q, w):
        torque, _, _ = self.inner.command(t, q, w)
        return (3.0 * torque if t < 0.5 * self.cases.duration else 0.0 * torque), None, None
'''

CASES = ("lib-analytic-principal-08", "lib-agile-01")


def test_the_completion_rule_is_the_stated_tolerances():
    assert completed("ok", 0.0, 0.0)
    assert completed("ok", ATTITUDE_TOLERANCE_DEG, RATE_TOLERANCE_DEG_S)
    assert not completed("ok", ATTITUDE_TOLERANCE_DEG * 1.0001, 0.0)
    assert not completed("ok", 0.0, RATE_TOLERANCE_DEG_S * 1.0001)
    assert not completed("ok", None, 0.0) and not completed("ok", float("nan"), 0.0)
    for status in ("diverged", "error", "not_applicable"):
        assert not completed(status, 0.0, 0.0)


def test_no_adversary_outranks_a_law_that_completes(tmp_path, capsys):
    path = tmp_path / "adversaries.py"
    path.write_text(ADVERSARIES)
    laws = ",".join(["osculating", f"{path}:Zero", f"{path}:HalfWay", f"{path}:Overshoot"])
    assert main(["leaderboard", "--laws", laws, "--only", ",".join(CASES), "--out",
                 str(tmp_path / "board"), "--workers", "1", "--no-progress"]) == 0
    capsys.readouterr()
    board = json.loads((tmp_path / "board" / "leaderboard.json").read_text())
    ranking = [g["law"] for g in board["ranking"]]
    assert ranking[0] == "osculating"
    groups = {g["law"]: g for g in board["ranking"]}
    assert groups["osculating"]["completed"] == 2
    for adversary in ("zero-torque", "half-way", "overshoot"):
        g = groups[adversary]
        assert g["completed"] == 0 and g["incomplete"] == 2
        assert g["gap"]["n"] == 0 and g["gap"]["median"] is None  # no gap is ranked
    # the zero-torque law's gap is -100 % on every case, recorded but never ranked
    for case in board["cases"]:
        zero = case["laws"]["zero-torque"]
        assert zero["gap"] == pytest.approx(-1.0) and zero["completed"] is False
        assert zero["err_T_deg"] > ATTITUDE_TOLERANCE_DEG
    text = (tmp_path / "board" / "leaderboard.md").read_text()
    first_row = next(line for line in text.splitlines() if line.startswith("| 1 |"))
    assert "`osculating`" in first_row and "| 2/2 |" in first_row
    assert "-100.000% (missed)" in text
    # compute cost per law: measured on one case per category, each alone
    assert board["costs"]["osculating"]["cpu_per_update_s"] > 0
    assert sorted(board["costs"]["osculating"]["cases"]) == sorted(CASES)
    assert (tmp_path / "board" / "leaderboard.png").stat().st_size > 0


def test_ranking_is_completion_then_median_gap():
    from benchmark.studies.leaderboard import rank_key

    def g(law, completion, median):
        return {"law": law, "completion": completion, "gap": {"median": median}}

    groups = [g("cheap-but-misses", 0.5, -0.9), g("complete-costly", 1.0, 0.5),
              g("complete-cheap", 1.0, 0.1), g("nothing", 0.0, None)]
    assert [x["law"] for x in sorted(groups, key=rank_key)] == [
        "complete-cheap", "complete-costly", "cheap-but-misses", "nothing"]
