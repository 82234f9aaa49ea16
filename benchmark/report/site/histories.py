"""Time histories for the case pages: read where a run kept them, else re-simulated and cached.

A case page plots, against t, the torque norm ``|M|``, the eigen-angle to qT and the rate error
``|w - wT|`` of every law, with the optimum overlaid: the quantities of
:func:`benchmark.report.figures.history_figure`. Where they come from:

* ``slewbench run`` keeps them: ``DIR/<case>/<law>.csv`` and ``optimum.csv`` are read as they
  are (the same data the run's own plots would use).
* The leaderboard and the paper reproduction keep only the metrics. Their cases are
  re-simulated here, each law with the options the results record, by the batched simulator
  the leaderboard itself runs (:func:`solvers.simulators.batch.simulate_batch`), and the
  optimum is the certified one of the optimum cache (solved with the library's reference
  options the first time). The page reports the largest relative difference between the
  re-simulated J_M and the recorded one, so a reader sees the curves are those of the table.
  The plot-ready curves (at most :data:`MAX_POINTS` points each) are cached per case, law and
  options under ``<cache>/site-histories`` (``$SLEWBENCH_CACHE``, else the user cache): the
  first build of the committed leaderboard re-simulates 64 cases (minutes, in parallel); every
  later build reads the cache in seconds.

``histories="stored"`` never simulates: a case without stored histories gets its metrics and
a note saying how to obtain the plots.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
from pathlib import Path

import numpy as np

__all__ = ["MAX_POINTS", "read_run_histories", "cache_root", "regenerate", "cached_curves"]

MAX_POINTS = 800
_FORMAT = 1  # bump when the cached arrays change meaning


def _reduce(t, m, e, w):
    """At most :data:`MAX_POINTS` samples (evenly spaced indices, both ends kept)."""
    t = np.asarray(t, float)
    if len(t) > MAX_POINTS:
        idx = np.unique(np.round(np.linspace(0, len(t) - 1, MAX_POINTS)).astype(int))
        t, m, e, w = t[idx], np.asarray(m)[idx], np.asarray(e)[idx], np.asarray(w)[idx]
    return {"t": t, "M": np.asarray(m, float), "err_deg": np.asarray(e, float),
            "rate_err_deg_s": np.asarray(w, float)}


def _read_csv(path):
    text = Path(path).read_text()
    rows = [line for line in text.splitlines() if line and not line.startswith("#")]
    reader = csv.reader(io.StringIO("\n".join(rows)))
    header = next(reader)
    data = np.array([[float(x) if x else np.nan for x in r] for r in reader], float)
    return {h: data[:, i] for i, h in enumerate(header)}


def read_run_histories(case_dir, wT_deg_s):
    """``{law: curves}`` from a run's ``<case>/<law>.csv`` files (``optimum`` included).

    Parameters
    ----------
    case_dir : Path
        The run's directory of one case.
    wT_deg_s : sequence of 3 floats
        The target rate (deg/s), for the rate error.
    """
    out = {}
    case_dir = Path(case_dir)
    if not case_dir.is_dir():
        return out
    wT = np.asarray(wT_deg_s, float)
    for path in sorted(case_dir.glob("*.csv")):
        try:
            cols = _read_csv(path)
            M = np.stack([cols["M_x_Nm"], cols["M_y_Nm"], cols["M_z_Nm"]], axis=1)
            w = np.stack([cols["w_x_deg_s"], cols["w_y_deg_s"], cols["w_z_deg_s"]], axis=1)
            out[path.stem] = _reduce(cols["t_s"], np.linalg.norm(M, axis=1),
                                     cols["err_qT_deg"], np.linalg.norm(w - wT, axis=1))
        except (KeyError, ValueError, StopIteration, IndexError):
            continue  # not a time-history CSV
    return out


def cache_root(cache_dir=None) -> Path:
    """``<cache>/site-histories``: beside the optimum cache (``$SLEWBENCH_CACHE`` or the user's)."""
    if cache_dir is not None:
        return Path(cache_dir)
    from .deps import default_cache_dir

    return Path(default_cache_dir()).parent / "site-histories"


def _key(case_sha, what) -> str:
    from .deps import __version__

    blob = json.dumps({"format": _FORMAT, "case": case_sha, "what": what,
                       "version": __version__}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def _path(root, case, what):
    return Path(root) / f"{case.name}-{_key(case.sha256, what)}.npz"


def _load(path):
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            return {"curves": {k: z[k] for k in ("t", "M", "err_deg", "rate_err_deg_s")},
                    **meta}
    except (OSError, ValueError, KeyError):
        return None


def _save(path, curves, meta):
    from .deps import atomic_write_bytes

    buf = io.BytesIO()
    np.savez_compressed(buf, meta=np.array(json.dumps(meta)),
                        **{k: np.asarray(v) for k, v in curves.items()})
    atomic_write_bytes(path, buf.getvalue())


def _law_curves(case, sim):
    from solvers.core.attitude import eigen_angle

    h = sim.history
    return _reduce(h["t"], np.linalg.norm(h["M"], axis=1),
                   np.degrees(eigen_angle(h["q"], case.qT)),
                   np.degrees(np.linalg.norm(h["w"] - case.wT, axis=1)))


def _one_case(job):
    """Worker: the missing curves of one case; writes each to the cache, returns their paths."""
    case, laws, simulation, root, optimum, opt_cache = job
    from solvers.laws import resolve_law
    from solvers.simulators.batch import simulate_batch
    from solvers.simulators.loop import SimulationOptions

    options = SimulationOptions(**simulation)
    for name, law_options in laws:
        spec = resolve_law(name, law_options)
        sim = simulate_batch([case], spec, options, histories=True)[0]
        meta = {"law": name, "status": sim.status, "message": sim.message,
                "J_M": sim.J_M, "how": "re-simulated (batched simulator)"}
        curves = (_law_curves(case, sim) if sim.status == "ok" and sim.history else
                  {k: np.zeros(0) for k in ("t", "M", "err_deg", "rate_err_deg_s")})
        _save(_path(root, case, ["law", name, law_options, simulation]), curves, meta)
    if optimum:
        from solvers.core.attitude import eigen_angle

        from .deps import cached_optimum, reference_options

        res = cached_optimum(case, reference_options(), opt_cache)
        tr = res.trajectory or {}
        if tr:
            q, w, M = (np.asarray(tr[k], float) for k in ("q", "w", "M"))
            curves = _reduce(tr["t"], np.linalg.norm(M, axis=1),
                             np.degrees(eigen_angle(q, case.qT)),
                             np.degrees(np.linalg.norm(w - case.wT, axis=1)))
        else:
            curves = {k: np.zeros(0) for k in ("t", "M", "err_deg", "rate_err_deg_s")}
        _save(_path(root, case, ["optimum", "reference"]), curves,
              {"law": "optimum", "status": res.status, "J_M": res.J,
               "how": "optimum cache (library reference options)"})
    return case.name


def cached_curves(case, laws, simulation, root, optimum=True):
    """``({law: entry}, missing)``: the cached curves of ``case`` and what is not cached yet.

    ``laws`` is a list of ``(name, options)``; ``simulation`` the recorded simulation options.
    Each entry is ``{"curves": {...}, "status", "J_M", "how"}``.
    """
    found, missing = {}, []
    for name, law_options in laws:
        hit = _load(_path(root, case, ["law", name, law_options, simulation]))
        if hit is None:
            missing.append(name)
        else:
            found[name] = hit
    if optimum:
        hit = _load(_path(root, case, ["optimum", "reference"]))
        if hit is None:
            missing.append("optimum")
        else:
            found["optimum"] = hit
    return found, missing


def regenerate(jobs, root, workers=None, progress=None):
    """Re-simulate the cases of ``jobs`` (``(case, laws, simulation, optimum)``) into the cache.

    Runs in ``workers`` processes (default the usable cores); ``progress(done, total, name)``
    is called after each case.
    """
    from .deps import default_cache_dir

    opt_cache = default_cache_dir()
    work = [(case, laws, simulation, str(root), optimum, opt_cache)
            for case, laws, simulation, optimum in jobs]
    if not work:
        return
    workers = workers or max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                             else (os.cpu_count() or 1))
    if workers <= 1 or len(work) == 1:
        for i, job in enumerate(work):
            name = _one_case(job)
            if progress:
                progress(i + 1, len(work), name)
        return
    import concurrent.futures as cf
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=min(workers, len(work)), mp_context=ctx) as pool:
        futures = [pool.submit(_one_case, job) for job in work]
        for i, fut in enumerate(cf.as_completed(futures)):
            name = fut.result()
            if progress:
                progress(i + 1, len(work), name)
