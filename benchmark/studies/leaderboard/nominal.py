"""The nominal leaderboard: every law over the library with the exact model, ranked by
completion, then median gap (the package docstring says what it does and writes)."""
from __future__ import annotations

import math
from pathlib import Path

from ...errors import InputError
from ...io import provenance_comments, repo_relative
from ...report.leaderboard_tables import (category_sections, completion_then_gap, grouped_rows,
                                         pct, per_case_table, ranking_table, sci, write_board)

__all__ = ["run_leaderboard", "leaderboard_tables", "law_costs", "rank_key", "ranking_markdown",
           "OUTPUT_FILES"]

OUTPUT_FILES = ("leaderboard.md", "leaderboard.json", "leaderboard.csv", "leaderboard.png")
_METRICS = ("gap", "gap_matched")
_TERMINAL = ("err_T_deg", "rate_err_T_deg_s")
_CASE_COLUMNS = ("J_M", "err_T_deg", "err_T_next_deg", "rate_err_T_deg_s", "peak_torque")


# ---------------------------------------------------------------------------------------------
def _library_spec(entries, laws, options, library_dir):
    """The sweep of the leaderboard: one :class:`SweepCase` per library case, binned by
    category (a :class:`benchmark.sweep.spec.SweepSpec` made in code, not read from TOML)."""
    import hashlib

    from ...cases.library import LIBRARY_NAME
    from ...sweep.spec import SweepCase, SweepSpec

    table = Path(library_dir) / "reference.csv"
    source = {"library": LIBRARY_NAME, "reference": str(table),
              "reference_sha256": hashlib.sha256(table.read_bytes()).hexdigest(),
              "laws": list(laws), "cases": [e.case.name for e in entries]}
    return SweepSpec(
        name="leaderboard", description=f"{LIBRARY_NAME} leaderboard", kind="library",
        parameters=("category",),
        cases=[SweepCase(i, {"category": e.category}, e.case) for i, e in enumerate(entries)],
        options=options, bins={"category": None}, source=source, path=str(table))


def run_leaderboard(entries, laws, out_dir, *, executor=None, progress=None,
                    retry_failed=False, resolve_optimum=False, cache_dir=None,
                    library_dir=None) -> dict:
    """Run (or resume) the leaderboard of ``laws`` over ``entries``; returns leaderboard.json.

    Parameters
    ----------
    entries : list of LibraryEntry
        From :func:`benchmark.cases.library.load_library` (verified against the reference table).
    laws : sequence
        The laws: :class:`solvers.laws.LawSpec` (with their options), or anything
        :func:`solvers.laws.resolve_laws` takes.
    out_dir : path
        Output directory: the leaderboard files, and the sweep's under ``sweep/``.
    executor : LocalExecutor or DaskExecutor, optional
        Default one local process per usable core.
    progress : bool, optional
        A tqdm bar; default only when stderr is a terminal.
    retry_failed : bool
        Recompute cases whose part records a failure.
    resolve_optimum : bool
        Solve J* and the matched optima again (``gap_matched``); else J* from the table.
    cache_dir : path, optional
        Optimum cache for ``resolve_optimum``.
    library_dir : path, optional
        Directory of the reference table (default that of the first entry).

    Returns
    -------
    dict
        The content of ``leaderboard.json``.
    """
    from solvers.simulators.simulate import SimulationOptions

    from ...io import provenance
    from ...run import RunOptions
    from ...sweep import run_sweep

    if not entries:
        raise InputError("no cases to run", field="--only")
    optimum = None
    if resolve_optimum:
        from ...cases.library import reference_options

        optimum = reference_options()
    options = RunOptions(laws=laws, simulation=SimulationOptions(), optimum=optimum,
                         matched_gap=resolve_optimum, curvature_audit=False)
    laws = options.law_names
    library_dir = Path(library_dir or entries[0].path.parent)
    spec = _library_spec(entries, laws, options, library_dir)
    out = Path(out_dir)
    summary = run_sweep(spec, out / "sweep", executor=executor, progress=progress,
                        retry_failed=retry_failed, cache_dir=cache_dir)
    from ...sweep import read_results_csv

    rows = read_results_csv(out / "sweep" / "results.csv")
    board = leaderboard_tables(entries, laws, rows, spec)
    board["costs"] = law_costs(entries, options.laws)
    board["figure"] = "leaderboard.png"
    board["computed_by"] = _part_versions(out / "sweep" / "parts", entries,
                                          summary["options_sha256"])
    board = {**provenance(), "library": {**spec.source, "directory": repo_relative(library_dir),
                                         "reference_code_versions": sorted(
                                             {e.row["code_version"] for e in entries})},
             "laws": [{"law": s.name, "class": s.class_path, "source": s.source,
                       "options": dict(s.options)} for s in options.laws],
             "options": options.as_dict(),
             "options_sha256": summary["options_sha256"], "resolve_optimum": resolve_optimum,
             "simulator": summary["simulator"], "complete": summary["complete"],
             "total": summary["total"], "done": summary["done"], "failed": summary["failed"],
             **board}
    _write(out, board)
    return board


def law_costs(entries, laws):
    """Compute cost per law: ``cpu_per_update_s`` and ``cpu_setup_s`` on one case per category.

    Each law runs each chosen case alone (a batch of one), where the loop measures the CPU
    time of one update plus one command and of the law's set-up
    (:class:`solvers.simulators.loop.SimulationResult`); the figures are the medians over the
    cases. One case per category (the first of the library's order) keeps the pass short
    while covering every kind of case.

    Parameters
    ----------
    entries : list of LibraryEntry
    laws : sequence of LawSpec

    Returns
    -------
    dict
        Law name -> ``{"cpu_per_update_s", "cpu_setup_s", "cases"}`` (``None`` values where no
        case ran ``ok``).
    """
    import statistics

    from solvers.simulators.batch import simulate_batch

    firsts = {}
    for e in entries:
        firsts.setdefault(e.category, e)
    out = {}
    for spec in laws:
        runs = [(e.case.name, simulate_batch([e.case], spec)[0]) for e in firsts.values()]
        ok = [r for _, r in runs if r.status == "ok"]
        per_update = [r.cpu_per_update_s for r in ok if r.cpu_per_update_s is not None]
        setup = [r.cpu_setup_s for r in ok if r.cpu_setup_s is not None]
        out[spec.name] = {
            "cpu_per_update_s": statistics.median(per_update) if per_update else None,
            "cpu_setup_s": statistics.median(setup) if setup else None,
            "cases": [name for name, r in runs if r.status == "ok"]}
    return out


def _part_versions(parts_dir, entries, opt_hash):
    """The code versions that computed the cases' parts (a resumed run may span several)."""
    from ...sweep.parts import part_key, part_path, read_part

    versions = set()
    for e in entries:
        part = read_part(part_path(parts_dir, e.case.sha256, opt_hash),
                         part_key(e.case.sha256, opt_hash))
        if part is not None:
            versions.add(f"slewbench {part.get('version')} git {part.get('git_commit')}")
    return sorted(versions)


def _float(text):
    if text in (None, ""):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


def leaderboard_tables(entries, laws, rows, spec) -> dict:
    """Completion, gaps against the reference J* and their statistics, from results.csv rows.

    A run **completes** its case when its status is ``ok`` and its terminal attitude and rate
    errors are within :mod:`solvers.core.completion`'s tolerances. Gaps enter the statistics
    only for completed runs: a law that misses the target spends less than J*, and its gap
    would reward it. The ranking is by completion rate over all cases (a case a law declares
    not applicable counts as not completed, so no law can choose its cases), then by the
    median gap over its completed cases. ``gap_matched`` (against the optimum to the state
    the law reached, with ``--resolve-optimum``) is reported beside the gap and not ranked:
    for a completed run the two differ only by the tolerated terminal error.

    Parameters
    ----------
    entries : list of LibraryEntry
    laws : sequence of str
    rows : list of dict
        :func:`benchmark.sweep.read_results_csv` rows (strings).
    spec : SweepSpec
        The leaderboard's sweep (its bins: ``category``).

    Returns
    -------
    dict
        ``"ranking"`` (all cases), ``"by_category"`` (both: per law the cases, completed,
        completion, failures, not_applicable, incomplete and the statistics of ``gap``,
        ``gap_matched``, ``err_T_deg`` and ``rate_err_T_deg_s``), ``"cases"`` (per case: J*,
        the re-solved J* if any, per law status, completion, J_M, gaps and terminal errors)
        and ``"completion_rule"``.
    """
    from solvers.core.completion import completed, completion_rule
    from solvers.core.gap import cost_floor, relative_gap

    from ...sweep.aggregates import summary_statistics

    by_name = {e.case.name: e for e in entries}
    runs, cases = [], {}
    for row in rows:
        entry = by_name[row["case"]]
        case = entry.case
        status = row["status"]
        # an uncertified re-solve (optimum-<status>) does not make the law's run a failure
        law_ok = status == "ok" or status.startswith("optimum-")
        values = {c: _float(row.get(c)) for c in _CASE_COLUMNS}
        done = completed("ok" if law_ok else status, values["err_T_deg"],
                         values["rate_err_T_deg_s"])
        gap = relative_gap(values["J_M"], entry.J_star,
                           cost_floor(case.inertia, case.duration))[0] if law_ok else None
        gap_matched = _float(row.get("gap_matched")) if law_ok else None
        runs.append({"category": entry.category, "law": row["law"], "ok": law_ok,
                     "status": status, "completed": done, "gap": gap,
                     "gap_matched": gap_matched, **values})
        record = cases.setdefault(case.name, {
            "case": case.name, "category": entry.category, "case_sha256": case.sha256,
            "J_star": entry.J_star, "J_star_resolved": None, "J_star_resolved_status": None,
            "laws": {}})
        if row.get("optimum_status") not in (None, "", "off"):
            record["J_star_resolved"] = _float(row["J_star"])
            record["J_star_resolved_status"] = row["optimum_status"]
        record["laws"][row["law"]] = {
            "status": status, "message": row.get("message") or "", "completed": done,
            **values, "gap": gap, "gap_matched": gap_matched}

    def group(members, label, law):
        mine = [r for r in members if r["law"] == law]
        finished = [r for r in mine if r["completed"]]
        empty = {"n": 0, "median": None, "p90": None, "worst": None}
        out = {"group": label, "law": law, "cases": len(mine), "completed": len(finished),
               "completion": len(finished) / len(mine) if mine else None,
               "failures": sum(r["status"] in ("error", "diverged") for r in mine),
               "not_applicable": sum(r["status"] == "not_applicable" for r in mine),
               "incomplete": sum(r["ok"] and not r["completed"] for r in mine)}
        for metric in _METRICS:  # over the completed runs only
            out[metric] = summary_statistics(r[metric] for r in finished) or empty
        for metric in _TERMINAL:  # over every run that ended with a state
            out[metric] = summary_statistics(r[metric] for r in mine if r["ok"]) or empty
        return out

    laws = list(laws)
    ranking = [group(runs, "all", law) for law in laws]
    ranking.sort(key=rank_key)
    categories = list(dict.fromkeys(e.category for e in entries))
    by_category = [group([r for r in runs if r["category"] == c], c, law)
                   for c in categories for law in laws]
    resolved = [abs(c["J_star_resolved"] / c["J_star"] - 1.0) for c in cases.values()
                if c["J_star_resolved"] is not None and c["J_star"] > 0
                and c["J_star_resolved_status"] == "certified"]
    return {"ranking": ranking, "by_category": by_category,
            "completion_rule": completion_rule(),
            "max_rel_diff_resolved_J_star": max(resolved) if resolved else None,
            "cases": [cases[e.case.name] for e in entries if e.case.name in cases]}


def rank_key(group):
    """The ranking's sort key: completion rate first (higher is better), then the median gap
    over completed cases.

    Parameters
    ----------
    group : dict
        One law's statistics over a set of cases (:func:`leaderboard_tables`).

    Returns
    -------
    tuple
    """
    return completion_then_gap(group, "median")


# ---------------------------------------------------------------------------------------------
def _cost_cell(law, costs):
    value = (costs.get(law) or {}).get("cpu_per_update_s")
    return "" if value is None else f"{value * 1e3:.3g} ms"


_TABLE_HEAD = ("| law | completed | failed | n/a | gap median | gap p90 | gap worst | "
               "gap_matched median | err_T p90 [deg] | err_T worst [deg] | rate err p90 "
               "[deg/s] | rate err worst [deg/s] | CPU per update |")


def _group_row(g, costs, rank=None):
    cells = ([str(rank)] if rank is not None else []) + [
        f"`{g['law']}`", f"{g['completed']}/{g['cases']}", str(g["failures"]),
        str(g["not_applicable"]), pct(g["gap"]["median"]), pct(g["gap"]["p90"]),
        pct(g["gap"]["worst"]), pct(g["gap_matched"]["median"]),
        sci(g["err_T_deg"]["p90"]), sci(g["err_T_deg"]["worst"]),
        sci(g["rate_err_T_deg_s"]["p90"]), sci(g["rate_err_T_deg_s"]["worst"]),
        _cost_cell(g["law"], costs)]
    return "| " + " | ".join(cells) + " |"


def ranking_markdown(board) -> str:
    """The ranked table of all cases (also printed by the command).

    Parameters
    ----------
    board : dict
        leaderboard.json's content.

    Returns
    -------
    str
    """
    costs = board.get("costs") or {}
    return ranking_table(_TABLE_HEAD, board["ranking"], lambda g, k: _group_row(g, costs, k))


def _case_cell(r):
    r = r or {}
    if r.get("gap") is not None:
        return pct(r["gap"]) + ("" if r.get("completed") else " (missed)")
    return r.get("status") or ""


def _markdown(board) -> str:
    lib = board["library"]
    laws = [entry["law"] for entry in board["laws"]]
    rule = board["completion_rule"]
    costs = board.get("costs") or {}
    lines = [f"# Leaderboard: {lib['library']}", "",
             f"{board['done']} of {board['total']} cases"
             f"{'' if board['complete'] else ' (incomplete)'}, {len(laws)} laws; "
             f"computed by {', '.join(board['computed_by'])}; tables written by slewbench "
             f"{board['version']} git {board['git_commit']}.",
             f"J* from `{Path(lib['reference']).name}` (sha256 {lib['reference_sha256'][:16]}..., "
             f"solved by {', '.join(lib['reference_code_versions'])}); options sha256 "
             f"{board['options_sha256'][:16]}...; simulator {board['simulator']['simulator']}.",
             "",
             f"A law **completes** a case when it arrives within {rule['attitude_tolerance_deg']:g}"
             f" deg of qT with a rate within {rule['rate_tolerance_deg_s']:g} deg/s of wT at T "
             "(the same tolerances for every law; `solvers/core/completion.py` says why). Laws "
             "are ranked by the number of cases they completed, then by the median gap over "
             "the cases they completed: a law that misses the target spends less than J* and "
             "cannot win by it. gap = (J_M - J*)/J* in percent, J_M the law's integral of M.M "
             "over [0, T]; failed counts runs that diverged or raised, n/a cases the law "
             "declared outside its scope (not completed either); terminal errors over every run "
             "that ended; CPU per update is the median CPU time of one update plus one command "
             "on one case" + (f" ({costs_note(board)})" if costs else "") + ".", ""]
    tuned = [e for e in board["laws"] if e.get("options") or e.get("source", e["law"]) != e["law"]]
    if tuned:  # what a name stands for, where it is not a built-in with its defaults
        lines += ["Laws: " + "; ".join(
            f"`{e['law']}` = `{e.get('source', e['law'])}`"
            + (" with " + ", ".join(f"{k} = {v!r}" for k, v in e["options"].items())
               if e.get("options") else "") for e in tuned) + ".", ""]
    if not board["resolve_optimum"]:
        lines += ["gap_matched: not computed (it needs a matched optimum per law and case: "
                  "run with `--resolve-optimum`).", ""]
    elif board.get("max_rel_diff_resolved_J_star") is not None:
        lines += ["gap_matched: against the optimum re-solved (`--resolve-optimum`) to the "
                  "terminal state each law reached. The re-solved J* differs from the table by "
                  f"at most {board['max_rel_diff_resolved_J_star']:.2e} relative.", ""]
    if board.get("figure"):
        lines += [f"![gap against compute cost per law]({board['figure']})", ""]
    lines += ["## All cases, ranked by completion, then median gap", "",
              ranking_markdown(board), "", "## By category", ""]
    lines += category_sections(board, _TABLE_HEAD, lambda g: _group_row(g, costs), rank_key)
    lines += ["## Per case", "", "J* in N^2 m^2 s; gap per law, `(missed)` after a gap the "
              "law did not complete, a status instead when it failed.", ""]
    lines += per_case_table(board, laws, _case_cell)
    return "\n".join(lines) + "\n"


def costs_note(board):
    """Where the CPU figures come from (the leaderboard's timing pass)."""
    cases = sorted({c for v in (board.get("costs") or {}).values() for c in v.get("cases", ())})
    return (f"measured on {len(cases)} case{'s' if len(cases) != 1 else ''}, one per category, "
            "each alone")


_GROUP_COLUMNS = ("cases", "completed", "completion", "failures", "not_applicable",
                  "incomplete")


def _write(out, board):
    from ...report.figures import pareto_figure, save_png

    stats = _METRICS + _TERMINAL
    columns = (["group_by", "group", "law", *_GROUP_COLUMNS]
               + [f"{m}_{s}" for m in stats for s in ("n", "median", "p90", "worst")]
               + ["cpu_per_update_s", "cpu_setup_s"])
    costs = board.get("costs") or {}

    def cells(g):
        cost = costs.get(g["law"]) or {}
        return ([g[c] for c in _GROUP_COLUMNS]
                + [(g.get(m) or {}).get(s) for m in stats for s in ("n", "median", "p90",
                                                                     "worst")]
                + [cost.get("cpu_per_update_s"), cost.get("cpu_setup_s")])

    lib = board["library"]
    comments = [*provenance_comments(board),
                f"{lib['library']} reference sha256 {lib['reference_sha256']}",
                f"options sha256 {board['options_sha256']}",
                "gaps as fractions: (J_M - J*)/J*, over completed runs; completion rule "
                f"{board['completion_rule']}"]
    save_png(pareto_figure(board), out / "leaderboard.png")
    write_board(out, "leaderboard", board, _markdown(board), columns,
                grouped_rows(board, cells), comments)
