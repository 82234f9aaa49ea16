"""Loading the library: its case files verified against the reference table."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

from solvers.core.case import Case

from ...errors import InputError
from ..casefile import load_case
from .definition import LIBRARY_DIR, REFERENCE_COLUMNS, reference_text

__all__ = ["LibraryEntry", "load_library"]


@dataclasses.dataclass(frozen=True)
class LibraryEntry:
    """A case of a library with its reference row (typed: floats, ints, bools, None)."""

    case: Case
    path: Path
    row: dict

    @property
    def category(self) -> str:
        return self.row["category"]

    @property
    def J_star(self) -> float:
        return self.row["J_star"]


_FLOAT_COLUMNS = ("momentum_bias_Nms", "slew_angle_deg", "duration_s", "sample_period_s",
                  "J_star", "J_star_rel_error", "eigen_axis_J")
_INT_COLUMNS = ("sign", "winding", "n_local_optima")


def _typed(row, where, name):
    out = dict(row)
    for column in _FLOAT_COLUMNS:
        text = row[column]
        try:
            out[column] = None if text == "" else float(text)
        except ValueError:
            raise InputError(f"expected a number, got {text!r}", path=where,
                             field=f"{name}.{column}") from None
    for column in _INT_COLUMNS:
        try:
            out[column] = int(row[column])
        except ValueError:
            raise InputError(f"expected an integer, got {row[column]!r}", path=where,
                             field=f"{name}.{column}") from None
    if row["analytic"] not in ("true", "false"):
        raise InputError(f"expected true or false, got {row['analytic']!r}", path=where,
                         field=f"{name}.analytic")
    out["analytic"] = row["analytic"] == "true"
    return out


def load_library(directory=None, names=None) -> list[LibraryEntry]:
    """Read a library (case files and reference table) and verify it.

    Checks, each failure an :class:`InputError` naming reference.csv (or the case file) and
    the row's field: the table has the columns of :data:`REFERENCE_COLUMNS`; every case file
    exists and its :attr:`Case.sha256` is the row's ``case_sha256``; the row's status is
    certified and J* finite and positive or zero; reference.json, if present, holds the same
    rows (a value edited in one table and not the other is refused).

    Parameters
    ----------
    directory : path, optional
        Default :data:`LIBRARY_DIR`.
    names : sequence of str, optional
        Only these cases (in table order); an unknown name is an error.

    Returns
    -------
    list of LibraryEntry
    """
    directory = Path(directory or LIBRARY_DIR)
    table = directory / "reference.csv"
    if not table.is_file():
        raise InputError("no reference.csv: not a case library", path=directory)
    with open(table, newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in REFERENCE_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise InputError(f"missing column(s) {', '.join(missing)}", path=table)
        raw = list(reader)
    json_rows = None
    if (directory / "reference.json").is_file():
        try:
            data = json.loads((directory / "reference.json").read_text())
            json_rows = {r["name"]: r for r in data["cases"]}
        except (ValueError, KeyError, TypeError) as exc:
            raise InputError(f"unreadable: {exc}", path=directory / "reference.json") from None
    by_name = {r["name"]: r for r in raw}
    if names is not None:
        unknown = [n for n in names if n not in by_name]
        if unknown:
            raise InputError(f"unknown case(s) {', '.join(unknown)} (the library has "
                             f"{len(by_name)} cases, e.g. {next(iter(by_name), '')})",
                             field="--only")
        raw = [r for r in raw if r["name"] in set(names)]
    entries = []
    for r in raw:
        name = r["name"]
        row = _typed(r, table, name)
        path = directory / f"{name}.toml"
        if not path.is_file():
            raise InputError(f"no case file {path.name} beside the table", path=table,
                             field=f"{name}")
        case = load_case(path)
        if case.sha256 != row["case_sha256"]:
            raise InputError(f"case file {path.name} has sha256 {case.sha256[:16]}..., the "
                             f"table records {row['case_sha256'][:16]}...: the case or its "
                             "reference row was changed", path=table,
                             field=f"{name}.case_sha256")
        if row["status"] != "certified":
            raise InputError(f"status {row['status']!r}: only certified optima are references",
                             path=table, field=f"{name}.status")
        if row["J_star"] is None or not math.isfinite(row["J_star"]) or row["J_star"] < 0:
            raise InputError(f"J_star {row['J_star']!r} is not a cost", path=table,
                             field=f"{name}.J_star")
        if json_rows is not None:
            other = json_rows.get(name)
            if other is None:
                raise InputError("row missing from reference.json", path=table, field=name)
            for column in REFERENCE_COLUMNS:
                in_json = str(reference_text(other.get(column)))
                if in_json != r[column]:
                    raise InputError(f"{r[column]!r} here, {in_json!r} in reference.json: the "
                                     "tables disagree (one was edited)", path=table,
                                     field=f"{name}.{column}")
        entries.append(LibraryEntry(case, path, row))
    return entries
