"""``slewbench reproduce --check [--quick]``: recompute the committed numbers and compare.

The one command a reviewer runs. Every part of :data:`benchmark.studies.regenerate.PARTS` is
recomputed into a temporary folder, by the same commands (``--check``) or by a subset of them
that runs in minutes (``--check --quick``: fewer cases, draws and levels, chosen so that each
recomputed quantity is one the committed files hold, draw for draw), and each number is compared
with the committed one. One line is printed per quantity that moved; the exit status is non-zero
if any moved beyond its tolerance.

How files are compared: both JSON trees are flattened to ``path = value`` pairs. Lists of
records are keyed by their identity fields (case, law, level, value, ...), other lists by
position, so a quick run's first draws meet the committed file's first draws. Strings are
compared as text with their numbers compared numerically. Timings, commits, versions, paths,
machine descriptions and the global search's path to the optimum (iteration counts, which
start found it) are not reproducible quantities and are skipped (:data:`SKIPPED_KEYS`).

Tolerances (:data:`TOLERANCES`, ``|recomputed - committed| <= abs + rel |committed|``), chosen
for another machine with the pinned versions of ``constraints.txt``, where only floating-point
round-off differs:

============================================  ========  =========
quantity (last key)                            rel       abs
============================================  ========  =========
terminal errors (``err_*``, ``*_err_*``)       1e-4      1e-7
gaps (``gap*``, ``excess*``)                   1e-6      1e-6
anything else numeric (J*, J_M, ...)           1e-6      1e-9
============================================  ========  =========

Terminal errors get more room because many are at round-off level (1e-13 deg) or the
difference of two nearly equal attitudes, so their relative change means nothing. A gap is
``(J_M - J*)/J*``, so its absolute error is the relative error of J*, which for an optimum
under a torque bound is of order 1e-7 between runs (the bound's interior-point tolerance). Booleans
(completion) and the text of strings (status, verdicts) must match exactly.
"""

from __future__ import annotations

import json
import math
import re
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..io import REPO_ROOT
from .regenerate import PARTS, fresh_cache, run_command, working_directory

__all__ = ["CHECKS", "Check", "Moved", "compare_json", "flatten", "reproduce_check",
           "TOLERANCES", "SKIPPED_KEYS"]

#: (regex on the last key, rel, abs): the first that matches applies.
TOLERANCES = ((re.compile(r"(^|_)err(_|$)"), 1e-4, 1e-7),
              # a gap is (J_M - J*)/J*: its absolute error is J*'s relative error
              (re.compile(r"^(gap|excess)"), 1e-6, 1e-6),
              (re.compile(r".*"), 1e-6, 1e-9))

#: Keys whose values are not reproducible quantities (timing, provenance, paths, machine).
SKIPPED_KEYS = re.compile(
    r"^(seconds|total_seconds|git_commit|version|versions|provenance|machine|platform|directory|"
    r"computed_by|command|executor|figure|figures|per_draw_file|reference_code_versions|"
    r"cpu_per_update_s|cpu_setup_s|costs|baseline_seconds_per_case|candidate_seconds_per_case|"
    r"ratio|line|lines|load_average|load_average_end|wall_s|cpu_s|elapsed_s|solve_seconds|"
    r"t_wall|time_s|max_rel_diff_J_M|max_abs_diff_err_T_deg|message|library|"
    # the global search's path (which start found the optimum, iteration counts): diagnostics
    # of how IPOPT got there, not results; the optimum found, its status and certificate are
    r"iterations|starts|also_from|guess|local_optima|"
    # where the code lives (a law's class path, and the hash of options that name it)
    r"class|options_sha256)$")

#: Fields that identify a record in a list of records, in the order they are joined.
IDENTITY = ("case", "name", "group", "law", "level", "param", "value", "noise_arcsec", "dt",
            "lambda", "claim", "draw")

_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


@dataclass(frozen=True)
class Check:
    """How one committed part is recomputed for ``--check`` and what is compared.

    Parameters
    ----------
    part : str
        A part of :data:`~benchmark.studies.regenerate.PARTS`.
    quick_commands : tuple of tuple of str
        The subset run by ``--check --quick`` (``{out}``: the temporary folder); ``()``: the
        part is skipped by the quick check.
    files : tuple of str
        JSON files (relative to the part's folder; ``""`` for a part that is one file) that
        are compared.
    quick_skip : str
        Regex on a flattened path: what a quick run cannot reproduce (aggregates over the
        draws, cases or levels it ran fewer of, and the settings that say so).
    """

    part: str
    quick_commands: tuple
    files: tuple
    quick_skip: str = r"^$"


CHECKS = (
    Check("paper", (("reproduce", "--cases", "paper-1", "--no-figures", "--no-study",
                     "--out", "{out}"),), ("summary.json",),
          r"^(claims|findings|torque_breakdown|dt_convergence|rate_error_study|sensitivity_dt|"
          r"optimum_sensitivity)"),
    Check("noise", (("sensitivity", "paper-1", "--param", "noise_arcsec", "--values", "10",
                     "--draws", "2", "--out", "{out}"),),
          ("noise_paper-1.json", "noise_paper-3.json"),
          r"^(rows|values|seeds|draws|J_m_first_order_error_max)(\[|/|$)"),
    # the bounded optima take minutes: the quick check compares the saturated runs only
    Check("actuator", (("sensitivity", "paper-1", "--param", "max_torque", "--values", "0.3",
                        "--no-optimum", "--out", "{out}"),), ("sensitivity_max_torque.json",),
          r"^(values\[|options/|rows\[.*\]/(gap|gap_matched|J_opt|optimum_status)$)"),
    Check("leaderboard", (("leaderboard", "--only", "lib-agile-01",
                           "--no-progress", "--out", "{out}"),), ("leaderboard.json",),
          r"^(ranking|by_category|total|done|complete|library)(\[|/|$)"),
    Check("robustness", (("robustness", "paper-1", "--laws", "lagrange,osculating",
                          "--inertia-error", "0,0.02", "--draws", "4", "--seed", "1",
                          "--no-progress", "--out", "{out}"),),
          ("robustness_draws.json", "robustness.json", "paper-3-wT/robustness_draws.json",
           "paper-3-wT/robustness.json", "planners/robustness_draws.json",
           "planners/robustness.json"),
          r"^(rows|levels|draws|noise_seeds|statistics|complete)(\[|/|$)"),
    Check("leaderboard-robust", (("leaderboard", "--uncertainty", "standard", "--only",
                                  "lib-analytic-spherical-01", "--laws", "lagrange,osculating",
                                  "--no-progress", "--out", "{out}"),),
          ("leaderboard-robust.json",), r"^(ranking|by_category|library|complete)(\[|/|$)"),
    Check("perf", (), ("",)),
)


@dataclass(frozen=True)
class Moved:
    """One quantity that differs: where, the two values, and whether it is beyond tolerance."""

    file: str
    path: str
    committed: object
    recomputed: object
    beyond: bool

    def line(self):
        mark = "MOVED" if self.beyond else "moved"
        return f"{mark} {self.file}: {self.path}: {self.committed!r} -> {self.recomputed!r}"


def _record_key(item):
    parts = [f"{k}={item[k]}" for k in IDENTITY
             if k in item and not isinstance(item[k], (dict, list))]
    return ",".join(parts) or None


def flatten(tree, prefix=""):
    """``{path: leaf}`` of a JSON tree; records keyed by identity fields, other lists by index."""
    out = {}
    if isinstance(tree, dict):
        for key, value in tree.items():
            if SKIPPED_KEYS.match(str(key)):
                continue
            out.update(flatten(value, f"{prefix}/{key}" if prefix else str(key)))
    elif isinstance(tree, list):
        keys = [_record_key(v) if isinstance(v, dict) else None for v in tree]
        keyed = all(keys) and len(set(keys)) == len(keys)
        for i, value in enumerate(tree):
            out.update(flatten(value, f"{prefix}[{keys[i] if keyed else i}]"))
    else:
        out[prefix] = tree
    return out


def _tolerance(path):
    last = re.sub(r"\[.*?\]", "", path.rsplit("/", 1)[-1])
    for pattern, rel, abs_ in TOLERANCES:
        if pattern.search(last):
            return rel, abs_
    return 1e-6, 1e-9  # pragma: no cover  (the last pattern matches everything)


def _close(a, b, rel, abs_):
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
        return a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        if math.isinf(a) or math.isinf(b):
            return a == b
        return abs(a - b) <= abs_ + rel * abs(a)
    if isinstance(a, str) and isinstance(b, str):
        if _NUMBER.sub("#", a) != _NUMBER.sub("#", b):
            return False
        # numbers printed with a few digits: compare at the printed precision
        return all(_close_printed(x, y, rel, abs_)
                   for x, y in zip(_NUMBER.findall(a), _NUMBER.findall(b)))
    return a == b


def _close_printed(x, y, rel, abs_):
    if x == y:
        return True
    decimals = len(x.split("e")[0].split("E")[0].partition(".")[2])
    exponent = int(re.split("[eE]", x)[1]) if re.search("[eE]", x) else 0
    step = 10.0 ** (exponent - decimals)  # one unit in the last printed place
    return abs(float(x) - float(y)) <= max(step, abs_ + rel * abs(float(x)))


def compare_json(committed, recomputed, name="", subset=False):
    """The quantities of ``recomputed`` that differ from ``committed``.

    Parameters
    ----------
    committed, recomputed : JSON trees
    name : str
        The file name reported in each :class:`Moved`.
    subset : bool
        ``recomputed`` is a subset run: quantities it does not hold are not reported, and
        neither are aggregates over draws, cases or levels (they depend on which were run).

    Returns
    -------
    list of Moved
    """
    a, b = flatten(committed), flatten(recomputed)
    moved = []
    for path in sorted(set(a) | set(b)):
        if path not in b:
            if not subset:
                moved.append(Moved(name, path, a[path], "<missing>", True))
            continue
        if path not in a:
            if not subset:
                moved.append(Moved(name, path, "<missing>", b[path], True))
            continue
        if a[path] == b[path]:
            continue
        rel, abs_ = _tolerance(path)
        moved.append(Moved(name, path, a[path], b[path], not _close(a[path], b[path], rel, abs_)))
    return moved


def _run_quietly(argv):
    run_command(argv, quiet=True)


def reproduce_check(quick=False, parts=None, root=None, say=print, run=_run_quietly):
    """Recompute the committed results (or a quick subset) and compare them with the files.

    Parameters
    ----------
    quick : bool
        Run the subsets of :data:`CHECKS` (minutes) instead of the full commands.
    parts : list of str, optional
        Part names; default all (the quick check skips parts without a subset).
    root : path, optional
        Repository root holding the committed ``results/``.
    say : callable
        One line per moved quantity and per part.
    run : callable
        Runs one ``slewbench`` command line (default: in its own process, its output shown
        only if it fails, so that what is printed is what moved).

    Returns
    -------
    dict
        ``{"moved": [Moved...], "beyond": int, "compared": int, "parts": [...]}``.
    """
    root = Path(root or REPO_ROOT)
    by_part = {p.name: p for p in PARTS}
    checks = [c for c in CHECKS if not parts or c.part in parts]
    unknown = sorted(set(parts or ()) - set(by_part))
    if unknown:
        raise InputError(f"unknown part(s) {', '.join(unknown)}", field="--parts")
    report = {"moved": [], "beyond": 0, "compared": 0, "parts": []}
    with fresh_cache() as tmp, working_directory(root):
        for check in checks:
            part = by_part[check.part]
            commands = check.quick_commands if quick else part.commands
            if not commands:
                say(f"[{check.part}] skipped (no quick subset)")
                continue
            t0 = time.perf_counter()
            out = Path(tmp) / check.part
            target = root / part.target
            if target.suffix == ".json":
                out = out.with_suffix(".json")
            for command in commands:
                argv = [a.replace("{out}", str(out)) for a in command]
                say(f"[{check.part}] slewbench {' '.join(argv)}")
                run(argv)
            compared = 0
            for rel in check.files:
                committed_file = target / rel if rel else target
                recomputed_file = out / rel if rel else out
                if not recomputed_file.exists():
                    if quick:
                        continue
                    raise RuntimeError(f"{recomputed_file} was not written")
                committed = json.loads(committed_file.read_text())
                recomputed = json.loads(recomputed_file.read_text())
                moved = compare_json(committed, recomputed,
                                     str(committed_file.relative_to(root)), subset=quick)
                if quick:
                    skip = re.compile(check.quick_skip)
                    moved = [m for m in moved if not skip.search(m.path)]
                compared += len(set(flatten(committed)) & set(flatten(recomputed)))
                report["moved"].extend(moved)
                for m in moved:
                    say(m.line())
            report["compared"] += compared
            seconds = time.perf_counter() - t0
            report["parts"].append({"name": check.part, "seconds": seconds,
                                    "compared": compared})
            say(f"[{check.part}] {compared} quantities compared in {seconds:.0f} s")
    report["beyond"] = sum(m.beyond for m in report["moved"])
    return report
