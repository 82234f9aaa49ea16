"""What a results directory holds, read into one model of the site.

A directory is recognised by its files:

* ``leaderboard.json``: a leaderboard (``slewbench leaderboard``): ranking, categories, costs,
  every case's metrics per law; its cases are the library's (case files found by hash).
* ``REPORT.md``: the paper reproduction (``slewbench reproduce``); its ``summary.json`` adds
  the paper cases.
* ``summary.json`` with per-case law metrics: a run (``slewbench run``), its histories in
  ``<case>/<law>.csv``.
* ``results.csv`` beside ``summary.json``: a sweep (its tables become a study page).
* anything else with Markdown tables or PNG figures (noise, actuator, robustness studies, the
  robust leaderboard): a study page, one per directory (sub-directories become their own).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

__all__ = ["Site", "CaseInfo", "LawInfo", "Study", "load_sources", "default_sources",
           "display_name"]


@dataclasses.dataclass
class LawInfo:
    name: str
    class_path: str | None = None
    source: str | None = None
    options: dict = dataclasses.field(default_factory=dict)
    rankings: list = dataclasses.field(default_factory=list)   # (board label, group rows)
    costs: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class CaseInfo:
    name: str
    sha256: str | None
    category: str | None = None
    origin: str = ""                       # "leaderboard", "run" or "paper"
    origin_path: str = ""
    case: object | None = None             # solvers Case when its file was found
    case_file: str | None = None
    description: str | None = None
    reference: dict | None = None          # the library's reference row
    optimum: dict | None = None            # a run's optimum entry
    J_star: float | None = None
    wT_deg_s: list | None = None
    laws: dict = dataclasses.field(default_factory=dict)    # law -> metrics
    run_dir: Path | None = None            # where stored histories may be
    simulation: dict = dataclasses.field(default_factory=dict)
    law_options: dict = dataclasses.field(default_factory=dict)
    histories: dict = dataclasses.field(default_factory=dict)
    history_note: str = ""


@dataclasses.dataclass
class Study:
    title: str
    path: Path
    slug: str
    markdown: list = dataclasses.field(default_factory=list)   # Paths of .md files
    figures: list = dataclasses.field(default_factory=list)    # Paths of .png/.svg
    data: list = dataclasses.field(default_factory=list)       # .json/.csv offered for download
    provenance: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class Site:
    boards: list = dataclasses.field(default_factory=list)     # (Path, leaderboard.json)
    runs: list = dataclasses.field(default_factory=list)       # (Path, summary.json)
    paper: Study | None = None
    studies: list = dataclasses.field(default_factory=list)
    cases: dict = dataclasses.field(default_factory=dict)      # name -> CaseInfo
    laws: dict = dataclasses.field(default_factory=dict)       # name -> LawInfo
    sources: list = dataclasses.field(default_factory=list)    # provenance per source dir


def default_sources():
    """The committed result directories: every sub-directory of the repository's ``results/``."""
    from .deps import library_dir

    root = Path(library_dir()).parent.parent / "results"
    return sorted(p for p in root.iterdir() if p.is_dir()) if root.is_dir() else []


def _json(path):
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def _prov(kind, path, data):
    data = data or {}
    lib = data.get("library") or {}
    return {"kind": kind, "path": display_name(path), "version": data.get("version"),
            "git_commit": data.get("git_commit"), "options_sha256": data.get("options_sha256"),
            "reference_sha256": lib.get("reference_sha256")}


def display_name(path):
    """``path`` as a page shows it: relative to the working directory when inside it."""
    path = Path(path).resolve()
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def _library_rows(directory):
    data = _json(Path(directory) / "reference.json") or {}
    return {r["name"]: r for r in data.get("cases") or []}, data.get("categories") or {}


def _find_case(name, sha, dirs):
    """The case file named ``name`` in ``dirs`` whose case hashes to ``sha``."""
    from .deps import load_case

    for d in dirs:
        path = Path(d) / f"{name}.toml"
        if path.is_file():
            try:
                case = load_case(path)
            except Exception:  # noqa: BLE001 - an unreadable file is simply not this case
                continue
            if sha is None or case.sha256 == sha:
                return case, path
    return None, None


def _law(site, spec):
    name = spec.get("law") or spec.get("name")
    info = site.laws.setdefault(name, LawInfo(name))
    info.class_path = info.class_path or spec.get("class")
    info.source = info.source or spec.get("source")
    info.options = info.options or dict(spec.get("options") or {})
    return info


def _add_board(site, path, board):
    from .deps import library_dir

    label = display_name(path)
    site.boards.append((path, board))
    site.sources.append(_prov("leaderboard", path, board))
    lib = board.get("library") or {}
    # this tree's library first (found by hash); the directory the board recorded as a fallback
    dirs = [d for d in (library_dir(), lib.get("directory")) if d and Path(d).is_dir()]
    rows, categories = ({}, {})
    for d in dirs:
        rows, categories = _library_rows(d)
        if rows:
            break
    board.setdefault("_categories", categories)
    for spec in board.get("laws") or []:
        info = _law(site, spec)
        info.rankings.append((label, [g for g in board.get("ranking", []) + board.get(
            "by_category", []) if g["law"] == info.name]))
        info.costs[label] = (board.get("costs") or {}).get(info.name)
    law_options = {s["law"]: dict(s.get("options") or {}) for s in board.get("laws") or []}
    simulation = (board.get("options") or {}).get("simulation") or {}
    for entry in board.get("cases") or []:
        name = entry["case"]
        case, file = _find_case(name, entry.get("case_sha256"), dirs)
        info = site.cases.get(name) or CaseInfo(name, entry.get("case_sha256"))
        info.category = entry.get("category")
        info.origin, info.origin_path = "leaderboard", label
        info.case, info.case_file = case or info.case, display_name(file) if file else info.case_file
        info.reference = rows.get(name)
        info.J_star = entry.get("J_star")
        info.description = case.description if case is not None else info.description
        info.wT_deg_s = None
        info.laws.update(entry.get("laws") or {})
        info.simulation, info.law_options = simulation, law_options
        site.cases[name] = info


def _add_run(site, path, summary, kind):
    from .deps import resolve_case

    site.runs.append((path, summary))
    site.sources.append(_prov(kind, path, summary))
    options = summary.get("options") or {}
    specs = options.get("law_specs") or [{"name": n} for n in options.get("laws") or []]
    for spec in specs:
        _law(site, spec)
    law_options = {s.get("name"): dict(s.get("options") or {}) for s in specs}
    for entry in summary.get("cases") or []:
        name = entry["name"]
        if name in site.cases and site.cases[name].origin == "leaderboard":
            continue  # the library case's page already holds the leaderboard's metrics
        try:
            case, file = _find_case(name, entry.get("case_sha256"),
                                    [Path(resolve_case(name)).parent])
        except Exception:  # noqa: BLE001 - a generated case without a file
            case, file = None, None
        info = CaseInfo(name, entry.get("case_sha256"), origin=kind, origin_path=display_name(path))
        info.case, info.case_file = case, display_name(file) if file else None
        info.description = entry.get("description")
        info.optimum = entry.get("optimum")
        info.J_star = (info.optimum or {}).get("J")
        info.wT_deg_s = entry.get("wT_deg_s")
        info.laws = dict(entry.get("laws") or {})
        info.run_dir = Path(path) / name
        info.simulation = options.get("simulation") or {}
        info.law_options = law_options
        site.cases[name] = info


def _study(path, title=None):
    path = Path(path)
    md = sorted(p for p in path.glob("*.md"))
    figs = sorted(p for p in path.iterdir() if p.suffix in (".png", ".svg"))
    data = sorted(p for p in path.iterdir() if p.suffix in (".csv", ".json", ".tex"))
    prov = {}
    for p in data:
        if p.suffix == ".json":
            d = _json(p)
            if isinstance(d, dict) and d.get("version"):
                prov = _prov("study", path, d)
                break
    name = display_name(path).replace("/", "-").replace("\\", "-").strip("-.")
    name = name.removeprefix("results-") or "study"
    return Study(title or path.name, path, name, md, figs, data, prov)


def _add_dir(site, path, top=True):
    path = Path(path)
    if (path / "leaderboard.json").is_file():
        _add_board(site, path, _json(path / "leaderboard.json"))
        return
    if (path / "REPORT.md").is_file():
        site.paper = _study(path, "Paper reproduction")
        summary = _json(path / "summary.json")
        if summary and summary.get("cases"):
            _add_run(site, path, summary, "paper")
        else:
            site.sources.append(_prov("paper", path, summary))
        return
    summary = _json(path / "summary.json") if (path / "summary.json").is_file() else None
    if (summary and isinstance(summary.get("cases"), list) and summary["cases"]
            and isinstance(summary["cases"][0], dict) and "laws" in summary["cases"][0]
            and not (path / "results.csv").is_file()):
        _add_run(site, path, summary, "run")
        return
    study = _study(path)
    if study.markdown or study.figures or (path / "results.csv").is_file():
        if summary and not study.provenance:
            study.provenance = _prov("sweep" if (path / "results.csv").is_file() else "study",
                                     path, summary)
        site.studies.append(study)
        if study.provenance:
            site.sources.append(study.provenance)
    for sub in sorted(p for p in path.iterdir() if p.is_dir() and not p.name.startswith(".")):
        if sub.name in ("parts", "sweep", "figures"):
            continue  # a sweep's or leaderboard's working files, a report's figures
        _add_dir(site, sub, top=False)
    if top and not (study.markdown or study.figures) and not any(
            s.path.is_relative_to(path) for s in site.studies):
        from .deps import input_error

        raise input_error(f"{path}: not a results directory (no leaderboard.json, "
                          "summary.json, REPORT.md, Markdown tables or figures)", field="RESULT_DIRS")


def load_sources(dirs) -> Site:
    """Read every directory of ``dirs`` (see the module docstring) into a :class:`Site`."""
    from .deps import input_error

    site = Site()
    for d in dirs:
        d = Path(d)
        if not d.is_dir():
            raise input_error(f"{d}: no such directory", field="RESULT_DIRS")
        _add_dir(site, d)
    if not (site.boards or site.runs or site.paper or site.studies):
        raise input_error("nothing to build a site from", field="RESULT_DIRS")
    return site
