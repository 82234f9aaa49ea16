"""Atomic result files and provenance (code version, git commit).

Every file slewbench writes goes to a temporary file in the target directory and is renamed
into place (``os.replace`` is atomic on POSIX), so a run killed at any moment leaves either
the old file or the complete new one, never a half-written one.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np

from solvers import __version__
from solvers.core.jsonsafe import json_safe

__all__ = ["REPO_ROOT", "atomic_write_text", "atomic_write_bytes", "write_json", "write_csv",
           "provenance", "json_safe"]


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


@lru_cache(maxsize=1)
def _git_commit() -> str:
    root = REPO_ROOT
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10)
        if out.returncode != 0:
            return "unknown"
        commit = out.stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10)
        return commit + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance() -> dict:
    """``{"version", "git_commit"}`` of the code that is running."""
    return {"version": __version__, "git_commit": _git_commit()}
