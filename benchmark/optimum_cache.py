"""On-disk cache of solved optima, keyed by everything that determines the answer.

The key is the SHA-256 of: the case hash, the optimal solver's options, the code version (the
release number and a digest of the solver's source files and CasADi version), the
terminal-state override (for matched gaps) and a digest of the warm-start trajectories. An entry
stores its own checksum; an entry that does not parse, or whose checksum or key does not match,
is treated as absent and recomputed, never trusted. Entries are written atomically.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
from functools import lru_cache
from pathlib import Path

import numpy as np

from solvers import __version__

from .io import atomic_write_text, json_safe

__all__ = ["cached_optimum", "CachedOptimum", "cache_key"]

_TRAJECTORY_KEYS = ("t", "q", "w", "M")


class CachedOptimum:
    """An optimum read back from the cache: the attributes and ``to_dict()`` the runner uses."""

    def __init__(self, data: dict, trajectory: dict):
        self._data = data
        self.trajectory = trajectory
        for key in ("status", "message", "J", "rel_error", "sign", "iterations", "options"):
            setattr(self, key, data.get(key))

    def to_dict(self) -> dict:
        return dict(self._data)


def _digest_arrays(trajectories) -> str:
    h = hashlib.sha256()
    for name in sorted(trajectories or {}):
        h.update(name.encode())
        for key in _TRAJECTORY_KEYS:
            arr = np.asarray(trajectories[name].get(key, ()), dtype=float)
            h.update(np.round(arr, 9).tobytes())
    return h.hexdigest()


# The modules whose source determines a solved optimum. Their content, not only the release
# number, is part of the key, so a change to the solver between releases cannot serve a stale
# optimum from the cache.
_SOLVER_MODULES = (
    "solvers.optimal_control.optimum",
    "solvers.optimal_control.options",
    "solvers.optimal_control.result",
    "solvers.optimal_control.guesses",
    "solvers.optimal_control.search",
    "solvers.optimal_control.second_order",
    "solvers.optimal_control.certify",
    "solvers.optimal_control.feasibility",
    "solvers.optimal_control.family",
    "solvers.optimal_control.backend",
    "solvers.optimal_control.problem",
    "solvers.optimal_control.slew_problem",
    "solvers.optimal_control.model",
    "solvers.optimal_control.transcriptions.base",
    "solvers.optimal_control.transcriptions.lgr",
    "solvers.optimal_control.transcriptions.hermite_simpson",
    "solvers.core.dynamics",
    "solvers.core.attitude",
    "solvers.core.case",
    "solvers.optimal_control.convex",
)


@lru_cache(maxsize=1)
def solver_code_digest() -> str:
    """SHA-256 of the solver's source files and the CasADi version."""
    import casadi

    h = hashlib.sha256(casadi.__version__.encode())
    for name in _SOLVER_MODULES:  # by module name, wherever the package puts the file
        h.update(Path(importlib.util.find_spec(name).origin).read_bytes())
    return h.hexdigest()


def cache_key(case, options, terminal=None, warm_starts=None) -> str:
    spec = {
        "case": case.sha256,
        "options": options.as_dict(),
        "version": __version__,
        "solver_code": solver_code_digest(),
        "terminal": None if terminal is None else [np.asarray(x, float).round(12).tolist()
                                                    for x in terminal],
        "warm_starts": _digest_arrays(warm_starts),
    }
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()


def _payload_checksum(payload) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def _read(path: Path, key: str):
    try:
        stored = json.loads(path.read_text())
        payload = stored["payload"]
        if stored.get("key") != key or stored.get("checksum") != _payload_checksum(payload):
            return None
        trajectory = {k: np.asarray(v, dtype=float) for k, v in payload["trajectory"].items()}
        return CachedOptimum(payload["result"], trajectory)
    except (OSError, ValueError, KeyError, TypeError):
        return None


def cached_optimum(case, options, cache_dir=None, warm_starts=None, terminal=None):
    """``solve_optimum`` through the cache in ``cache_dir`` (no caching when ``None``)."""
    from solvers.optimal_control.optimum import solve_optimum

    if cache_dir is None:
        return solve_optimum(case, options, warm_starts=warm_starts, terminal=terminal)
    key = cache_key(case, options, terminal, warm_starts)
    path = Path(cache_dir) / f"{case.name}-{key[:24]}.json"
    hit = _read(path, key) if path.exists() else None
    if hit is not None:
        return hit
    result = solve_optimum(case, options, warm_starts=warm_starts, terminal=terminal)
    # only certified optima are kept: "unconverged" may come from a wall-time limit on a busy
    # machine, and a later run should get the chance to certify it
    if result.status == "certified":
        payload = json_safe({
            "result": result.to_dict(),
            "trajectory": {k: np.asarray(v) for k, v in (result.trajectory or {}).items()},
        })
        atomic_write_text(path, json.dumps({"key": key, "checksum": _payload_checksum(payload),
                                            "payload": payload}))
    return result
