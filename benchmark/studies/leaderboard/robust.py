"""``slewbench leaderboard --uncertainty standard``: the leaderboard when the laws do not know
the body exactly.

Every law runs every case of the library :data:`~benchmark.studies.uncertainty.STANDARD_DRAWS` times,
each draw with a model of the body and an actuator error drawn from
:data:`~benchmark.studies.uncertainty.STANDARD_UNCERTAINTY` (5 % inertia, 1 % actuator scale factor,
0.1 deg misalignment, 10 arcsec star-tracker noise, all 1 sigma; the values and why:
docs/robustness.md; how a draw is made: :mod:`benchmark.studies.uncertainty`) with seed
:data:`~benchmark.studies.uncertainty.STANDARD_SEED`. The body stays the truth, so J* is the library's
reference J* (``reference.csv``, not re-solved). Draws of all the cases of one duration and
sample period run as batches of :data:`UNITS_PER_PART` (:func:`benchmark.studies.robustness.run_parts`:
local processes or Dask, resumable, a progress bar).

Ranking: by **completion** (the share of all (case, draw) runs that completed, the rule of
:mod:`solvers.core.completion` against the true target; a case a law declares not applicable
counts as not completed), then by the **p90 gap** over the completed runs of all cases
pooled (lower first). The tables also give the median and worst gap, the p99, and the
terminal errors over every run that ended, over all cases and per category.

Output under ``--out``: ``leaderboard-robust.md``, ``leaderboard-robust.json`` (with every
case's per-law completion and gap statistics) and ``leaderboard-robust.csv``; the parts under
``parts/``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ...errors import InputError
from ...io import provenance_comments, repo_relative
from ...report.leaderboard_tables import (category_sections, completion_then_gap, grouped_rows,
                                         pct, per_case_table, ranking_table, sci, write_board)

__all__ = ["run_robust_leaderboard", "robust_tables", "robust_leaderboard_command",
           "rank_key", "ranking_markdown",
           "UNITS_PER_PART", "OUTPUT_FILES", "UNCERTAINTY_SETS"]

#: (case, draw) runs per batch of the robust leaderboard.
UNITS_PER_PART = 128
OUTPUT_FILES = ("leaderboard-robust.md", "leaderboard-robust.json", "leaderboard-robust.csv")
_TERMINAL = ("err_T_deg", "rate_err_T_deg_s")


def _sets():
    from ..uncertainty import STANDARD_DRAWS, STANDARD_SEED, STANDARD_UNCERTAINTY

    return {"standard": (STANDARD_UNCERTAINTY, STANDARD_DRAWS, STANDARD_SEED)}


#: The named uncertainty sets of ``--uncertainty``.
UNCERTAINTY_SETS = ("standard",)


def run_robust_leaderboard(entries, laws, out_dir, *, uncertainty=None, draws=None, seed=None,
                           executor=None, progress=None, retry_failed=False,
                           library_dir=None, name="standard") -> dict:
    """Run (or resume) the robust leaderboard; returns leaderboard-robust.json's content.

    Parameters
    ----------
    entries : list of LibraryEntry
        From :func:`benchmark.cases.library.load_library` (verified against the reference table).
    laws : sequence
        LawSpecs, or anything :func:`solvers.laws.resolve_laws` takes.
    out_dir : path
        Output directory.
    uncertainty : Uncertainty, optional
        Default the standard set.
    draws, seed : int, optional
        Draws per case and the seed; default the standard ones.
    executor : LocalExecutor or DaskExecutor, optional
        Where the batches run.
    progress : bool, optional
        The progress bar (None: only when stderr is a terminal).
    retry_failed : bool
        Run again the parts stored as failed.
    library_dir : path, optional
        Directory of the reference table (default that of the first entry).
    name : str
        The set's name, recorded (``"standard"``, or ``"custom"`` for other values).

    Returns
    -------
    dict
    """
    import hashlib

    from solvers.laws import resolve_laws
    from solvers.simulators.loop import SimulationOptions

    from ...io import provenance
    from ...cases.library import LIBRARY_NAME
    from ..robustness import collect, plan_parts, run_parts
    from ...sweep.worker import simulator_id

    standard, standard_draws, standard_seed = _sets()["standard"]
    uncertainty = uncertainty or standard
    draws = standard_draws if draws is None else draws
    seed = standard_seed if seed is None else seed
    if not entries:
        raise InputError("no cases to run", field="--only")
    laws = resolve_laws(laws)
    cases = [e.case for e in entries]
    parts, _ = plan_parts(cases, laws, [uncertainty], draws, seed, SimulationOptions(),
                          [None] * len(cases),
                          group=lambda c: (c.duration, c.sample_period),
                          per_part=UNITS_PER_PART)
    executor_info = executor.describe() if executor is not None else {"executor": "local"}
    stored = run_parts(parts, out_dir, executor=executor, progress=progress,
                       retry_failed=retry_failed, desc="robust leaderboard")
    records = collect(parts, stored)
    board = robust_tables(entries, [law.name for law in laws], records, draws)
    library_dir = Path(library_dir or entries[0].path.parent)
    table = library_dir / "reference.csv"
    board = {**provenance(),
             "library": {"library": LIBRARY_NAME, "directory": repo_relative(library_dir),
                         "reference": str(table),
                         "reference_sha256": hashlib.sha256(table.read_bytes()).hexdigest(),
                         "cases": [e.case.name for e in entries]},
             "uncertainty": {"name": name, **uncertainty.as_dict(), "label": uncertainty.label,
                             "draws": draws, "seed": seed},
             "laws": [law.as_dict() for law in laws], "simulator": simulator_id(),
             "executor": executor_info,
             "command": ("slewbench leaderboard --uncertainty standard --out "
                         "results/leaderboard-robust"),
             **board}
    _write(Path(out_dir), board)
    return board


def robust_tables(entries, laws, records, draws) -> dict:
    """Completion and gap statistics per law: all cases, per category, per case.

    Parameters
    ----------
    entries : list of LibraryEntry
    laws : sequence of str
    records : dict
        :func:`benchmark.studies.robustness.collect`'s ``(case, level, law) -> {draw: record}``.
    draws : int
        Draws per case.

    Returns
    -------
    dict
        ``ranking`` (all cases, ranked), ``by_category``, ``cases`` (per case and law:
        completed, draws, gap median and p90), ``completion_rule``, ``complete``.
    """
    from solvers.core.completion import completion_rule
    from solvers.core.gap import cost_floor

    from ..robustness import statistics, summarize_draws

    per_case, complete = {}, True
    for e in entries:
        for law in laws:
            got = records.get((e.case.name, 0, law), {})
            if len(got) < draws:
                complete = False
                continue
            _, per = summarize_draws([got[d] for d in range(draws)], e.J_star,
                                     cost_floor(e.case.inertia, e.case.duration))
            per_case[(e.case.name, law)] = (e.category, per)

    def group(label, members, law):
        pers = [per for (case, name), (category, per) in per_case.items()
                if name == law and case in members]
        status = [s for per in pers for s in per["status"]]
        done = [d for per in pers for d in per["completed"]]
        out = {"group": label, "law": law, "cases": len(pers), "runs": len(done),
               "completed": sum(done), "completion": sum(done) / len(done) if done else None,
               "failures": sum(s in ("diverged", "error") for s in status),
               "not_applicable": status.count("not_applicable")}
        out["gap"] = statistics(g for per in pers
                                for g, d in zip(per["gap"], per["completed"]) if d)
        for metric in _TERMINAL:
            out[metric] = statistics(v for per in pers
                                     for v, s in zip(per[metric], per["status"]) if s == "ok")
        return out

    names = {e.case.name for e in entries}
    ranking = sorted((group("all", names, law) for law in laws), key=rank_key)
    categories = list(dict.fromkeys(e.category for e in entries))
    by_category = [group(c, {e.case.name for e in entries if e.category == c}, law)
                   for c in categories for law in laws]
    cases = []
    for e in entries:
        row = {"case": e.case.name, "category": e.category, "J_star": e.J_star, "laws": {}}
        for law in laws:
            got = per_case.get((e.case.name, law))
            if got is None:
                continue
            per = got[1]
            gaps = statistics(g for g, d in zip(per["gap"], per["completed"]) if d)
            row["laws"][law] = {"completed": sum(per["completed"]), "draws": draws,
                                "gap_median": gaps["median"], "gap_p90": gaps["p90"]}
        cases.append(row)
    return {"ranking": ranking, "by_category": by_category, "cases": cases,
            "completion_rule": completion_rule(), "complete": complete}


def rank_key(group):
    """The ranking's sort key: completion first (higher is better), then the p90 gap over
    completed runs.

    Parameters
    ----------
    group : dict
        One law's statistics over a set of cases (:func:`robust_tables`).

    Returns
    -------
    tuple
    """
    return completion_then_gap(group, "p90")


_HEAD = ("| law | completed | failed | n/a | gap median | gap p90 | gap p99 | gap worst | "
         "err_T p90 [deg] | err_T worst [deg] | rate err p90 [deg/s] | rate err worst "
         "[deg/s] |")


def _row(g, rank=None):
    cells = ([str(rank)] if rank is not None else []) + [
        f"`{g['law']}`", f"{g['completed']}/{g['runs']}", str(g["failures"]),
        str(g["not_applicable"]), pct(g["gap"]["median"]), pct(g["gap"]["p90"]),
        pct(g["gap"]["p99"]), pct(g["gap"]["worst"]), sci(g["err_T_deg"]["p90"]),
        sci(g["err_T_deg"]["worst"]), sci(g["rate_err_T_deg_s"]["p90"]),
        sci(g["rate_err_T_deg_s"]["worst"])]
    return "| " + " | ".join(cells) + " |"


def ranking_markdown(board) -> str:
    """The ranked table of all cases (also printed by the command).

    Parameters
    ----------
    board : dict
        leaderboard-robust.json's content.

    Returns
    -------
    str
    """
    return ranking_table(_HEAD, board["ranking"], _row)


def _case_cell(r):
    return "" if r is None else (f"{r['completed']}/{r['draws']}: "
                                 f"{pct(r['gap_median'])} / {pct(r['gap_p90'])}")


def _markdown(board) -> str:
    u, lib, rule = board["uncertainty"], board["library"], board["completion_rule"]
    laws = [law["name"] for law in board["laws"]]
    lines = [f"# Robust leaderboard: {lib['library']}, uncertainty '{u['name']}'", "",
             f"{len(lib['cases'])} cases x {u['draws']} seeded draws (seed {u['seed']}) per "
             f"law, {len(laws)} laws; written by slewbench {board['version']} git "
             f"{board['git_commit']}" + ("" if board["complete"] else " (incomplete)") + ". "
             f"Regenerate with `{board['command']}`.", "",
             f"Each draw gives the laws a model of the body and the actuator an error, 1 sigma: "
             f"inertia {100 * u['inertia_error']:g}% (principal moments, and the principal "
             f"axes turned by {u['inertia_error']:g} rad per axis), momentum bias "
             f"{u['bias_error']:g} N m s, actuator scale factor {100 * u['actuator_scale']:g}%,"
             f" misalignment {u['actuator_misalignment_deg']:g} deg per axis, star-tracker "
             f"noise {u['noise_arcsec']:g} arcsec per axis (why these values and how draws "
             "are made: `docs/robustness.md`). The body stays the truth: J* is the library's "
             f"reference J* (`{Path(lib['reference']).name}`, sha256 "
             f"{lib['reference_sha256'][:16]}...).", "",
             f"A run **completes** when it ends within {rule['attitude_tolerance_deg']:g} deg of "
             f"qT with a rate within {rule['rate_tolerance_deg_s']:g} deg/s of wT. Laws are "
             "ranked by the share of (case, draw) runs they completed, then by the 90th "
             "percentile of the gap (J_M - J*)/J* over the completed runs of all cases pooled; "
             "terminal errors over every run that ended. The nominal leaderboard (exact model, "
             "no noise) is `results/leaderboard/leaderboard.md`.", "",
             "## All cases, ranked by completion, then p90 gap", "", ranking_markdown(board),
             "", "## By category", ""]
    lines += category_sections(board, _HEAD, _row, rank_key)
    lines += ["## Per case", "", "Per law: completed draws of the case, and the median / p90 "
              "gap over them.", ""]
    lines += per_case_table(board, laws, _case_cell)
    return "\n".join(lines) + "\n"


def _write(out, board):
    stats = ("gap", *_TERMINAL)
    columns = (["group_by", "group", "law", "cases", "runs", "completed", "completion",
                "failures", "not_applicable"]
               + [f"{m}_{s}" for m in stats for s in ("n", "median", "p90", "p99", "worst")])

    def cells(g):
        return ([g["cases"], g["runs"], g["completed"], g["completion"], g["failures"],
                 g["not_applicable"]]
                + [g[m][s] for m in stats for s in ("n", "median", "p90", "p99", "worst")])

    u = board["uncertainty"]
    comments = [*provenance_comments(board),
                f"uncertainty {u['name']}: {u['label']}; {u['draws']} draws per case, seed "
                f"{u['seed']}",
                f"reference sha256 {board['library']['reference_sha256']}",
                "gaps as fractions over completed runs"]
    write_board(out, "leaderboard-robust", board, _markdown(board), columns,
                grouped_rows(board, cells), comments)


def robust_leaderboard_command(args, entries, laws, executor, directory):
    """``slewbench leaderboard --uncertainty NAME``: run, print the ranking, name the files.

    Parameters
    ----------
    args : argparse.Namespace
        The leaderboard's parsed options (``uncertainty``, ``out``, ``no_progress``,
        ``retry_failed``).
    entries : list of LibraryEntry
    laws : tuple of LawSpec
    executor : LocalExecutor or DaskExecutor
    directory : Path
        The library directory.

    Returns
    -------
    int
        The exit status.
    """
    from ...sweep.orchestrate import Terminated

    if args.uncertainty not in UNCERTAINTY_SETS:
        raise InputError(f"unknown set {args.uncertainty!r}; known: "
                         f"{', '.join(UNCERTAINTY_SETS)}", field="--uncertainty")
    uncertainty, draws, seed = _sets()[args.uncertainty]
    try:
        board = run_robust_leaderboard(entries, laws, args.out, uncertainty=uncertainty,
                                       draws=draws, seed=seed, executor=executor,
                                       progress=False if args.no_progress else None,
                                       retry_failed=args.retry_failed, library_dir=directory,
                                       name=args.uncertainty)
    except Terminated:
        print("terminated", file=sys.stderr)
        return 143
    print(ranking_markdown(board))
    print("wrote " + ", ".join(str(Path(args.out) / n) for n in OUTPUT_FILES))
    return 0
