"""The leaderboards' tables, shared by :mod:`benchmark.studies.leaderboard.nominal` and
:mod:`benchmark.studies.leaderboard.robust`: the cells, the ranked table, a section per
category, the per-case table, the grouped CSV rows and the three files of a board.

A *group* is one law's statistics over a set of cases (``"group"``, ``"law"``,
``"completion"`` and per metric a dict of statistics); a *board* holds ``"ranking"`` (the
groups over all cases, ranked), ``"by_category"`` and ``"cases"``.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["pct", "sci", "completion_then_gap", "ranking_table", "category_sections",
           "per_case_table", "grouped_rows", "write_board"]


def pct(value):
    """A fraction as a signed percentage with three decimals (``""`` for None).

    Parameters
    ----------
    value : float or None

    Returns
    -------
    str
    """
    return "" if value is None else f"{100.0 * value:+.3f}%"


def sci(value, unit=""):
    """A value to two significant digits, with ``unit`` appended (``""`` for None).

    Parameters
    ----------
    value : float or None
    unit : str

    Returns
    -------
    str
    """
    return "" if value is None else f"{value:.2g}{unit}"


def completion_then_gap(group, statistic):
    """The sort key of a group: completion first (higher is better), then the gap's
    ``statistic`` over completed runs (lower is better, none last).

    Parameters
    ----------
    group : dict
    statistic : str
        ``"median"``, ``"p90"``, ...

    Returns
    -------
    tuple
    """
    value = group["gap"][statistic]
    return (-(group["completion"] or 0.0), value is None, value if value is not None else 0.0)


def _rule(head):
    return "|---" * (head.count("|") - 1) + "|"


def ranking_table(head, ranking, row):
    """The ranked table: a rank column before ``head``'s, one line per group.

    Parameters
    ----------
    head : str
        The header line of the group columns (``"| law | ... |"``).
    ranking : list of dict
        The groups, best first.
    row : callable
        ``row(group, rank) -> str``, the table line of a group.

    Returns
    -------
    str
    """
    lines = ["| rank " + head, "|---" + _rule(head)]
    lines += [row(g, k) for k, g in enumerate(ranking, 1)]
    return "\n".join(lines)


def category_sections(board, head, row, key):
    """A section per category of ``board["by_category"]``: its title, the category's
    description and its groups' table, sorted by ``key``.

    Parameters
    ----------
    board : dict
    head : str
        The header line of the group columns.
    row : callable
        ``row(group) -> str``.
    key : callable
        The groups' sort key.

    Returns
    -------
    list of str
        Markdown lines.
    """
    from ..cases.library import CATEGORIES

    lines = []
    for category in dict.fromkeys(g["group"] for g in board["by_category"]):
        lines += [f"### {category}", "", CATEGORIES.get(category, ""), "", head, _rule(head)]
        lines += [row(g) for g in sorted((g for g in board["by_category"]
                                          if g["group"] == category), key=key)]
        lines.append("")
    return lines


def per_case_table(board, laws, cell):
    """The per-case table: case, category, J* and one cell per law.

    Parameters
    ----------
    board : dict
    laws : list of str
    cell : callable
        ``cell(record) -> str`` of a case's record of one law (None when absent).

    Returns
    -------
    list of str
        Markdown lines.
    """
    lines = ["| case | category | J* | " + " | ".join(f"`{law}`" for law in laws) + " |",
             "|---|---|---|" + "---|" * len(laws)]
    for c in board["cases"]:
        cells = [cell(c["laws"].get(law)) for law in laws]
        lines.append(f"| {c['case']} | {c['category']} | {c['J_star']:.6g} | "
                     + " | ".join(cells) + " |")
    return lines


def grouped_rows(board, cells):
    """The CSV rows of a board: ``group_by`` (``all`` or ``category``), group, law, then
    ``cells(group)``.

    Parameters
    ----------
    board : dict
    cells : callable
        ``cells(group) -> list``.

    Returns
    -------
    list of list
    """
    return [[by, g["group"], g["law"], *cells(g)]
            for by, groups in (("all", board["ranking"]), ("category", board["by_category"]))
            for g in groups]


def write_board(out, stem, board, markdown, columns, table, comments):
    """Write ``stem``.csv, ``stem``.json and ``stem``.md under ``out`` (atomically); the
    Markdown ends with the board's provenance (:func:`benchmark.io.provenance_footer`).

    Parameters
    ----------
    out : path
    stem : str
        ``"leaderboard"`` or ``"leaderboard-robust"``.
    board : dict
        The JSON content.
    markdown : str
    columns : list of str
        The CSV header.
    table : list of list
        The CSV rows.
    comments : list of str
        The CSV's leading comment lines.

    Returns
    -------
    None
    """
    from ..io import atomic_write_text, provenance_footer, write_csv, write_json

    out = Path(out)
    write_csv(out / f"{stem}.csv", columns, table, comments)
    write_json(out / f"{stem}.json", board)
    atomic_write_text(out / f"{stem}.md", markdown + provenance_footer(board))
