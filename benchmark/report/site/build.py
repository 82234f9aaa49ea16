"""Build the site: read the sources, get the case histories, write every page, swap it in.

The site is written to a fresh directory beside ``out`` and renamed into place only when it is
complete, so an interrupted build leaves the previous site (or nothing) and never a mix; a
directory that exists and is not a slewbench site (no ``.slewbench-site`` marker) is refused,
not replaced. Re-running gives the same files.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import struct
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path

from . import plots
from .layout import page as page_html

__all__ = ["build_site", "MARKER"]

MARKER = ".slewbench-site"


@dataclasses.dataclass
class Context:
    site: object
    staging: Path
    builder: dict
    plots: object = plots
    written: dict = dataclasses.field(default_factory=dict)
    nav: set = dataclasses.field(default_factory=set)

    @staticmethod
    def display(path):
        from .sources import display_name

        return display_name(path)

    def _write(self, rel, data: bytes):
        from .deps import atomic_write_bytes

        atomic_write_bytes(self.staging / rel, data)
        self.written[rel] = len(data)

    def page(self, rel, title, body, root="", active=None, footer=None):
        self._write(rel, page_html(title, body, root=root, active=active, footer=footer,
                                   nav=self.nav).encode("utf-8"))

    def image(self, rel, rendered):
        data, w, h = rendered
        self._write(rel, data)
        return rel, w, h

    def copy(self, src, rel):
        if rel not in self.written:
            self._write(rel, Path(src).read_bytes())

    @staticmethod
    def png_size(path):
        with open(path, "rb") as f:
            head = f.read(24)
        if head[:8] == b"\x89PNG\r\n\x1a\n":
            return struct.unpack(">II", head[16:24])
        return None, None

    def footer(self, kinds=None, hashes=None, options=None, extra=()):
        sources = [s for s in self.site.sources if kinds is None or s.get("kind") in kinds]
        return {"builder": self.builder, "sources": list(extra) or sources,
                "case_hashes": hashes or {}, "options": options}

    def all_hashes(self):
        return {n: c.sha256 for n, c in self.site.cases.items()}

    def hashes_of(self, names):
        return {n: self.site.cases[n].sha256 for n in names}

    def law_rows(self, law):
        """The law's metrics per case: of the leaderboard's cases when it is on one (gaps of
        one definition, against the library's J*), else of every run."""
        rows = []
        on_board = any(law in c.laws and c.origin == "leaderboard"
                       for c in self.site.cases.values())
        for name, info in self.site.cases.items():
            m = info.laws.get(law)
            if m is None or (on_board and info.origin != "leaderboard"):
                continue
            done = m.get("completed")
            if done is None:  # a run without the completion rule: ok and a gap is what it has
                done = m.get("status") == "ok"
            rows.append({"case": name, "category": info.category or info.origin,
                         "gap": m.get("gap"), "err_T_deg": m.get("err_T_deg"),
                         "rate_err_T_deg_s": m.get("rate_err_T_deg_s"), "completed": bool(done),
                         "status": m.get("status")})
        return rows


def _histories(site, mode, cache_dir, workers, log):
    """Fill every case's ``histories`` (stored, cached or re-simulated, see histories.py)."""
    from . import histories as H

    root = H.cache_root(cache_dir)
    jobs = []
    for name, info in site.cases.items():
        if info.run_dir is not None:
            stored = H.read_run_histories(info.run_dir, info.wT_deg_s or [0.0, 0.0, 0.0])
            if stored:
                info.histories = {k: {"curves": v, "status": "ok", "J_M": None,
                                      "how": "stored"} for k, v in stored.items()}
                info.history_note = (f"Time histories as the run stored them "
                                     f"({info.run_dir.name}/*.csv).")
                continue
        if info.case is None:
            info.history_note = ("No time histories: the run kept none and the case file was "
                                 "not found to re-simulate it.")
            continue
        laws = [(law, info.law_options.get(law, {})) for law in info.laws]
        found, missing = H.cached_curves(info.case, laws, info.simulation, root)
        info.histories = found
        if missing and mode == "auto":
            jobs.append((info.case, [(l, o) for l, o in laws if l in missing], info.simulation,
                         "optimum" in missing))
    if jobs:
        log(f"re-simulating the time histories of {len(jobs)} case(s) for the case pages: the "
            f"results keep only metrics (once: cached in {root}; about 30 s of CPU per case "
            f"of 7 laws and its optimum; --histories stored skips this)")
        started = time.perf_counter()
        H.regenerate(jobs, root, workers=workers, progress=lambda d, n, name: log(
            f"  {d}/{n} {name} ({time.perf_counter() - started:.0f} s)"))
    for name, info in site.cases.items():
        if info.run_dir is not None and info.histories and info.history_note:
            continue
        if info.case is None:
            continue
        laws = [(law, info.law_options.get(law, {})) for law in info.laws]
        found, missing = H.cached_curves(info.case, laws, info.simulation, root)
        info.histories = found
        if found:
            info.history_note = ("Re-simulated for this page (the results keep only metrics): "
                                 "each law with its recorded options by the batched simulator, "
                                 "the optimum from the certified-optimum cache.")
            if missing:
                info.history_note += f" Not available: {', '.join(missing)}."
        else:
            info.history_note = ("No time histories in this build (built with --histories "
                                 "stored): slewbench site without it re-simulates the case "
                                 "once and caches the curves.")


def _assets(ctx):
    for name in ("style.css", "site.js"):
        data = resources.files("benchmark.report.site").joinpath("static", name).read_bytes()
        ctx._write(f"assets/{name}", data)


def _swap(staging, out):
    out = Path(out)
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.replace(out, old)
        os.replace(staging, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(staging, out)


def build_site(dirs, out, histories="auto", workers=None, cache_dir=None, log=None):
    """Build the static site of the result directories ``dirs`` into ``out``.

    Parameters
    ----------
    dirs : sequence of path
        Result directories (:mod:`benchmark.report.site.sources`); default the committed ``results/``.
    out : path
        The site's directory (replaced atomically; refused if it exists and is not a site).
    histories : ``"auto"`` or ``"stored"``
        ``auto`` re-simulates (once, cached) the cases whose results keep no time histories;
        ``stored`` uses only stored and cached histories.
    workers : int, optional
        Processes for the re-simulation (default the usable cores).
    cache_dir : path, optional
        The history cache (default ``<cache>/site-histories``).

    Returns
    -------
    dict
        ``pages``, ``files``, ``bytes``, ``seconds`` and ``out``.
    """
    from .deps import input_error, provenance
    from .sources import default_sources, load_sources

    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    started = time.perf_counter()
    out = Path(out)
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not (out / MARKER).exists())):
        raise input_error(f"{out} exists and is not a slewbench site (no {MARKER}); "
                          "choose another --out or remove it", field="--out")
    if histories not in ("auto", "stored"):
        raise input_error(f"--histories must be auto or stored, got {histories!r}",
                          field="--histories")
    site = load_sources(list(dirs) if dirs else default_sources())
    _histories(site, histories, cache_dir, workers, log)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    try:
        from . import pages_board, pages_cases, pages_docs

        ctx = Context(site, staging, provenance())
        ctx.nav = {"leaderboard", "laws", "cases", "about"}
        if site.paper is not None:
            ctx.nav.add("paper")
        if site.studies:
            ctx.nav.add("studies")
        _assets(ctx)
        pages_board.index_page(ctx)
        pages_board.law_pages(ctx)
        pages_cases.case_pages(ctx)
        pages_docs.paper_pages(ctx)
        pages_docs.study_pages(ctx)
        pages_docs.about_page(ctx, histories)
        ctx._write(MARKER, (json.dumps({**ctx.builder, "sources": site.sources}, indent=1)
                            + "\n").encode())
        os.chmod(staging, 0o755)
        _swap(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    pages = sum(1 for k in ctx.written if k.endswith(".html"))
    return {"pages": pages, "files": len(ctx.written), "bytes": sum(ctx.written.values()),
            "seconds": time.perf_counter() - started, "out": str(out)}
