"""Atomic result files and provenance (code version, git commit, library versions).

Every file slewbench writes goes to a temporary file in the target directory and is renamed
into place (``os.replace`` is atomic on POSIX), so a run killed at any moment leaves either
the old file or the complete new one, never a half-written one.
"""

from __future__ import annotations

import csv
import importlib.metadata
import importlib.util
import io
import json
import math
import os
import platform
import re
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np

from solvers import __version__
from solvers.core.jsonsafe import json_safe

__all__ = ["REPO_ROOT", "atomic_write_text", "atomic_write_bytes", "write_json", "write_csv",
           "provenance", "provenance_comments", "provenance_footer", "git_commit", "png_metadata", "repo_relative", "library_versions", "json_safe",
           "VERSIONED_PACKAGES"]


@lru_cache(maxsize=1)
def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results are for sharing
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path, data) -> Path:
    return atomic_write_text(path, json.dumps(json_safe(data), indent=2, sort_keys=False) + "\n")


def write_csv(path, header, rows, comments=()) -> Path:
    """CSV with ``# key: value`` provenance comment lines before the header."""
    buffer = io.StringIO()
    for line in comments:
        buffer.write(f"# {line}\n")
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([_fmt(v) for v in row])
    return atomic_write_text(path, buffer.getvalue())


def _fmt(value):
    if isinstance(value, (float, np.floating)):
        return repr(float(value)) if math.isfinite(value) else ""
    return value


#: The repository root: the directory holding ``benchmark/``, ``solvers/`` and ``cases/``.
REPO_ROOT = Path(__file__).resolve().parent.parent


def git_commit(root=None) -> str:
    """The commit checked out at ``root`` (default: this repository), ``-dirty`` if changed.

    A tree is dirty when a tracked file outside ``results/`` differs from the commit: what is
    under ``results/`` is output, and regenerating the committed results rewrites it (the
    code that runs is still the commit's). ``"unknown"`` outside a git checkout.
    """
    root = Path(root or REPO_ROOT)
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10)
        if out.returncode != 0:
            return "unknown"
        commit = out.stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no", "--", ".", ":(exclude)results"],
                               capture_output=True, text=True, timeout=10)
        return commit + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


@lru_cache(maxsize=1)
def _git_commit() -> str:
    return git_commit(REPO_ROOT)


#: The packages whose versions every result file records (distribution names).
VERSIONED_PACKAGES = ("numpy", "scipy", "casadi", "cvxpy", "matplotlib")


def _ipopt_version() -> str:
    """The IPOPT bundled with CasADi, read from its shared library's name (no casadi import)."""
    spec = importlib.util.find_spec("casadi")
    if spec is None or not spec.submodule_search_locations:
        return "not installed"
    for folder in spec.submodule_search_locations:
        try:
            names = os.listdir(folder)
        except OSError:
            continue
        for name in sorted(names):
            # libipopt.so.3.14.19 (Linux), libipopt.3.14.19.dylib (macOS), ipopt-3.dll has none
            match = re.fullmatch(r"libipopt[.-](?:so[.])?(\d+[.]\d+[.]\d+)(?:[.]dylib)?", name)
            if match:
                return match.group(1)
    return "unknown"


@lru_cache(maxsize=1)
def library_versions() -> dict:
    """Python, the platform and the numeric libraries the results depend on.

    Read from the installed distributions' metadata, so that recording them imports nothing
    heavy (the numeric core stays free of casadi and matplotlib).
    """
    versions = {"python": platform.python_version(), "platform": platform.platform()}
    for name in VERSIONED_PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "not installed"
    versions["ipopt"] = _ipopt_version()
    return versions


def provenance() -> dict:
    """``{"version", "git_commit", "versions"}`` of the code that is running.

    ``versions`` is :func:`library_versions`: Python, the platform, numpy, scipy, CasADi and
    its IPOPT, cvxpy and matplotlib.
    """
    return {"version": __version__, "git_commit": _git_commit(), "versions": library_versions()}


def provenance_comments(prov=None) -> list:
    """The two provenance lines every CSV and Markdown result starts or ends with.

    ``slewbench <version> git <commit>`` and ``versions: python 3.11.7, numpy 2.4.6, ...``.
    """
    prov = prov or provenance()
    versions = prov.get("versions") or library_versions()
    return [f"slewbench {prov['version']} git {prov['git_commit']}",
            "versions: " + ", ".join(f"{k} {v}" for k, v in versions.items())]


def png_metadata(prov=None) -> dict:
    """``metadata=`` for matplotlib's ``savefig`` of a result PNG: the commit and versions.

    Written as PNG text chunks ``slewbench-git`` and ``slewbench-versions`` (JSON), and no
    ``Software`` chunk (it names matplotlib's version only and is already in the versions), so
    a figure drawn twice at one commit is the same file byte for byte.
    """
    prov = prov or provenance()
    return {"Software": None, "slewbench-git": prov["git_commit"],
            "slewbench-versions": json.dumps(prov.get("versions") or library_versions(),
                                             sort_keys=True)}


def repo_relative(path) -> str:
    """``path`` relative to the repository root when it lies inside it, else absolute.

    Result files name inputs this way, so that they do not record the checkout's location.
    """
    path = Path(path).resolve()
    try:
        return str(path.relative_to(REPO_ROOT))
    except ValueError:
        return str(path)


def provenance_footer(prov=None) -> str:
    """The provenance line a Markdown result ends with (after a rule), as one italic line."""
    first, versions = provenance_comments(prov)
    return f"\n---\n\n*{first}; {versions}*\n"
