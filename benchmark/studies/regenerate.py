"""``slewbench reproduce --all``: regenerate every committed result at one commit.

Every folder under ``results/`` is the output of one or more ``slewbench`` commands; this
module holds the list (:data:`PARTS`), the one definition of how each committed result is
made. :func:`reproduce_all` runs the parts in order, each into a staging folder that replaces
the committed one only when all its commands succeeded, and says how long each part took.

A committed result must name a state anybody can recover, so the committed folders are
regenerated only from a clean tree (``allow_dirty`` overrides this for trial runs, which then
record ``<commit>-dirty``). :func:`audit_results` reads the provenance every result file
carries (the commit, and the library versions of :func:`benchmark.io.library_versions`) and
lists the files that name another commit, a dirty tree or no versions; the test suite runs it
on the committed ``results/``.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from ..io import REPO_ROOT, provenance, write_json

__all__ = ["Part", "PARTS", "part_names", "reproduce_all", "audit_results", "ResultMark",
           "KEPT_FILES", "fresh_cache", "working_directory", "run_command"]


@dataclass(frozen=True)
class Part:
    """One committed result: the folder (or file) it occupies and the commands that make it.

    Parameters
    ----------
    name : str
        The part's name on the command line (``--parts``).
    target : str
        The committed folder or file, relative to the repository root.
    commands : tuple of tuple of str
        ``slewbench`` command lines; ``{out}`` is replaced by the staging path of ``target``.
    description : str
        One line for the progress report.
    keep : tuple of str
        Files inside ``target`` that are inputs or hand-written notes, not outputs: carried
        over unchanged (for example a case file a command reads).
    """

    name: str
    target: str
    commands: tuple
    description: str
    keep: tuple = field(default=())


_NOISE = ("sensitivity", "{case}", "--param", "noise_arcsec", "--values", "0,1,3,10,30,100",
          "--draws", "200", "--out", "{out}")

#: Every committed result, in the order ``--all`` regenerates them (cheap parts first).
PARTS = (
    Part("paper", "results/paper", (("reproduce", "--out", "{out}", "--no-pdf"),),
         "the paper's figures, tables, claims and REPORT.md (paper-1..3)",
         keep=(".gitignore",)),
    Part("noise", "results/noise",
         tuple(tuple(a.replace("{case}", c) for a in _NOISE) for c in ("paper-1", "paper-3")),
         "attitude noise on paper-1 and paper-3, 200 draws per level"),
    Part("actuator", "results/actuator",
         (("sensitivity", "paper-1", "--param", "max_torque", "--values",
           "0.5,0.4,0.35,0.3,0.28,0.27,0.25,0.2", "--out", "{out}"),),
         "paper-1 under a torque bound"),
    Part("leaderboard", "results/leaderboard",
         (("leaderboard", "--workers", "2", "--no-progress", "--out", "{out}"),),
         "the seven built-in laws over the 64-case library"),
    Part("robustness", "results/robustness",
         (("robustness", "paper-1", "paper-3", "--laws",
           "lagrange,osculating,osculating-fd,quaternion-feedback", "--inertia-error",
           "0,0.02,0.05,0.1", "--draws", "256", "--seed", "1", "--workers", "2",
           "--no-progress", "--out", "{out}"),
          ("robustness", "results/robustness/paper-3-wT/paper-3-wT.toml", "--laws",
           "lagrange,osculating,osculating-fd", "--inertia-error", "0,0.02,0.05,0.1",
           "--draws", "256", "--seed", "1", "--workers", "2", "--no-progress", "--out",
           "{out}/paper-3-wT"),
          ("robustness", "paper-1", "paper-3", "--laws", "tvlqr,nmpc", "--inertia-error",
           "0,0.02,0.05,0.1", "--draws", "64", "--seed", "1", "--workers", "2",
           "--no-progress", "--out", "{out}/planners")),
         "model error on paper-1 and paper-3 (the paper's laws, the control, the planners)",
         keep=("README.md", "paper-3-wT/paper-3-wT.toml")),
    Part("leaderboard-robust", "results/leaderboard-robust",
         (("leaderboard", "--uncertainty", "standard", "--workers", "2", "--no-progress",
           "--out", "{out}"),),
         "the seven laws over the library under the standard uncertainty, 16 draws per case"),
    Part("perf", "results/perf.json", (("bench", "--out", "{out}"),),
         "slewbench bench: every speed target, baseline and candidate in one process"),
)

#: Files under results/ that are inputs or hand-written notes, not outputs of a command.
KEPT_FILES = tuple(f"{p.target}/{k}" for p in PARTS for k in p.keep)


@contextlib.contextmanager
def working_directory(path):
    """``os.chdir`` for the duration (``contextlib.chdir`` needs Python 3.11)."""
    saved = os.getcwd()
    os.chdir(path)
    try:
        yield Path(path)
    finally:
        os.chdir(saved)


@contextlib.contextmanager
def fresh_cache():
    """Point ``SLEWBENCH_CACHE`` at an empty temporary folder for the duration.

    A reproduction recomputes every optimum: nothing solved by earlier runs (or earlier code)
    is read back. Parts of one run share the folder, so a J* solved for one is reused by the
    next at the same commit.
    """
    saved = os.environ.get("SLEWBENCH_CACHE")
    with tempfile.TemporaryDirectory(prefix="slewbench-reproduce-") as tmp:
        os.environ["SLEWBENCH_CACHE"] = tmp
        try:
            yield Path(tmp)
        finally:
            if saved is None:
                os.environ.pop("SLEWBENCH_CACHE", None)
            else:
                os.environ["SLEWBENCH_CACHE"] = saved


def part_names():
    return [p.name for p in PARTS]


def _select(names):
    if not names:
        return list(PARTS)
    by_name = {p.name: p for p in PARTS}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise InputError(f"unknown part(s) {', '.join(unknown)}; the parts are "
                         f"{', '.join(by_name)}", field="--parts")
    return [by_name[n] for n in names]


def run_command(argv, quiet=False):
    """Run one ``slewbench`` command line in its own process (``python -m benchmark``).

    A process per command: each starts from a clean state and returns its memory, and the
    studies do not import the command line back (no import cycle). ``quiet``: the command's
    output is kept back and shown (its last lines) only if it fails.
    """
    out = subprocess.run([sys.executable, "-m", "benchmark", *argv], text=True,
                         capture_output=quiet)
    if out.returncode:
        tail = "\n".join(((out.stdout or "") + (out.stderr or "")).splitlines()[-20:])
        raise RuntimeError(f"`slewbench {' '.join(argv)}` exited with status "
                           f"{out.returncode}" + (f":\n{tail}" if tail else ""))


def reproduce_all(root=None, parts=None, allow_dirty=False, say=print, run=run_command):
    """Regenerate the committed results (all parts, or those named) at the current commit.

    Parameters
    ----------
    root : path, optional
        The repository root whose ``results/`` is regenerated (default: this checkout).
    parts : list of str, optional
        Part names (:data:`PARTS`); default all.
    allow_dirty : bool
        Regenerate although the tree has uncommitted changes (the files then say ``-dirty``).
    say : callable
        Progress lines.
    run : callable
        Runs one command line (the ``slewbench`` entry point; replaceable in tests).

    Returns
    -------
    dict
        ``{"git_commit", "versions", "parts": [{"name", "target", "seconds", "commands"}],
        "seconds"}``; merged into ``results/reproduce-all.json`` (committed with the results:
        how long each part took at that commit, ``complete`` once every part has run there).
    """
    root = Path(root or REPO_ROOT)
    prov = provenance()
    if prov["git_commit"].endswith("-dirty") and not allow_dirty:
        raise InputError("the working tree has uncommitted changes; committed results must "
                         "name a clean commit (commit first, or pass --allow-dirty for a trial "
                         "run)", field="reproduce --all")
    chosen = _select(parts)
    staging_root = root / "results" / ".staging"
    record = {"git_commit": prov["git_commit"], "versions": prov["versions"], "parts": []}
    started = time.perf_counter()
    # Commands name committed inputs relative to the repository root (a case file under results/).
    with fresh_cache(), working_directory(root):
        for part in chosen:
            _run_part(part, root, staging_root, record, say, run)
    if staging_root.exists() and not any(staging_root.iterdir()):
        staging_root.rmdir()
    record["seconds"] = time.perf_counter() - started
    _update_record(root / "results" / "reproduce-all.json", prov, record)
    return record


def _update_record(path, prov, record):
    """Merge this run's parts into ``results/reproduce-all.json`` (a result itself).

    Runs of some parts at the same commit add up (parts may run as separate processes, side by
    side); a run at another commit starts the record afresh.
    """
    parts = {}
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = {}
        if old.get("git_commit") == prov["git_commit"]:
            parts = {p["name"]: p for p in old.get("parts", [])}
    parts.update({p["name"]: p for p in record["parts"]})
    order = {p.name: i for i, p in enumerate(PARTS)}
    merged = sorted(parts.values(), key=lambda p: order.get(p["name"], len(order)))
    write_json(path, {**prov, "parts": merged,
                      "complete": set(parts) >= set(order),
                      "seconds": sum(p["seconds"] for p in merged)})


def _run_part(part, root, staging_root, record, say, run):
    t0 = time.perf_counter()
    target = root / part.target
    stage = staging_root / Path(part.target).name
    if stage.exists():
        shutil.rmtree(stage) if stage.is_dir() else stage.unlink()
    is_file = target.suffix == ".json"
    if not is_file:
        stage.mkdir(parents=True)
        for kept in part.keep:  # inputs a command may read stay where the command reads
            src = target / kept
            if src.exists():
                (stage / kept).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, stage / kept)
    else:
        stage.parent.mkdir(parents=True, exist_ok=True)
    say(f"[{part.name}] {part.description}")
    for command in part.commands:
        argv = [a.replace("{out}", str(stage)) for a in command]
        say(f"[{part.name}] slewbench {' '.join(command)}")
        run(argv)
    _replace(stage, target)
    seconds = time.perf_counter() - t0
    record["parts"].append({"name": part.name, "target": part.target,
                            "seconds": seconds,
                            "commands": [" ".join(c) for c in part.commands]})
    say(f"[{part.name}] done in {seconds:.0f} s")


def _replace(stage, target):
    """Put the staged output in the committed place; the old copy goes only after that."""
    if stage.is_file():
        stage.replace(target)
        return
    # Resumable runs leave their parts beside the results; they are not committed results.
    for parts_dir in list(stage.rglob("parts")):
        if parts_dir.is_dir():
            shutil.rmtree(parts_dir)
    old = target.with_name(target.name + ".old")
    if old.exists():
        shutil.rmtree(old)
    if target.exists():
        target.rename(old)
    stage.rename(target)
    if old.exists():
        shutil.rmtree(old)


@dataclass(frozen=True)
class ResultMark:
    """The provenance one result file carries (``None`` where it carries none)."""

    path: str
    commit: str | None
    versions: dict | None

    @property
    def problem(self):
        """Why this file fails the audit against ``commit``, or None."""
        if self.commit is None:
            return "names no commit"
        if self.commit.endswith("-dirty"):
            return f"made from a dirty tree ({self.commit})"
        if not self.versions:
            return "records no library versions"
        return None


_SHA = r"([0-9a-f]{7,40}(?:-dirty)?|unknown)"
# CSV and LaTeX: the comment lines at the top; Markdown: the italic footer line at the end
# (:func:`benchmark.io.provenance_footer`). Other "slewbench ... git ..." text in a file (the
# frozen library's own provenance, say) is not the file's provenance.
_COMMENT_COMMIT = re.compile(r"^[#%] slewbench \S+ git " + _SHA + r"$", re.M)
_COMMENT_VERSIONS = re.compile(r"^[#%] versions: (.+)$", re.M)
_FOOTER = re.compile(r"^\*slewbench \S+ git " + _SHA + r"; versions: ([^*\n]+)\*$", re.M)


def _parse_versions(text):
    return dict(item.strip().split(" ", 1) for item in text.split(", ") if " " in item.strip())


def _text_mark(text, markdown=False):
    if markdown:
        found = _FOOTER.findall(text)
        if not found:
            return None, None
        commit, versions = found[-1]
        return commit, _parse_versions(versions)
    commit = _COMMENT_COMMIT.search(text)
    versions = _COMMENT_VERSIONS.search(text)
    return (commit.group(1) if commit else None,
            _parse_versions(versions.group(1)) if versions else None)


def _json_mark(data):
    if not isinstance(data, dict):
        return None, None
    holder = data.get("provenance") if isinstance(data.get("provenance"), dict) else data
    return holder.get("git_commit"), holder.get("versions")


def _png_mark(path):
    from PIL import Image

    with Image.open(path) as image:
        text = dict(getattr(image, "text", {}) or {})
    commit = text.get("slewbench-git")
    versions = json.loads(text["slewbench-versions"]) if "slewbench-versions" in text else None
    return commit, versions


def _git_ignored(folder, files):
    """The files git ignores (a leaderboard's sweep/ folder, say): not committed results."""
    try:
        out = subprocess.run(["git", "-C", str(folder), "check-ignore", "--stdin"],
                             input="\n".join(str(f) for f in files), capture_output=True,
                             text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return set()
    return {Path(line) for line in out.stdout.splitlines() if line}


def audit_results(results_dir=None):
    """The provenance mark of every committed result file under ``results_dir``.

    Returns
    -------
    list of ResultMark
        One per file (JSON: ``git_commit``/``versions`` at the top or under ``provenance``;
        CSV and LaTeX: the ``slewbench <v> git <commit>`` and ``versions:`` comment lines;
        Markdown: the italic provenance footer; PNG: the
        ``slewbench-git`` and ``slewbench-versions`` text chunks), except :data:`KEPT_FILES`
        and files that are not committed results (dot-files, resumable ``parts/``, files
        git ignores).
    """
    results_dir = Path(results_dir or REPO_ROOT / "results")
    kept = {str(Path(k).relative_to("results")) for k in KEPT_FILES}
    files = [p for p in sorted(results_dir.rglob("*")) if p.is_file()]
    ignored = _git_ignored(results_dir, files)
    marks = []
    for path in files:
        rel = path.relative_to(results_dir)
        if (str(rel) in kept or path in ignored
                or any(p.startswith(".") or p == "parts" for p in rel.parts)):
            continue
        suffix = path.suffix.lower()
        if suffix == ".json":
            commit, versions = _json_mark(json.loads(path.read_text()))
        elif suffix in (".csv", ".md", ".tex"):
            commit, versions = _text_mark(path.read_text(), markdown=suffix == ".md")
        elif suffix == ".png":
            commit, versions = _png_mark(path)
        else:
            commit, versions = None, None
        marks.append(ResultMark(str(rel), commit, versions))
    return marks
