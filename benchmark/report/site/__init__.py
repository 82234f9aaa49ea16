"""``slewbench site``: the results as a static web site (no server, no network).

``slewbench site [RESULT_DIRS...] --out DIR`` reads result directories (default: the committed
``results/``: leaderboard, paper reproduction, noise, actuator and robustness studies) and
writes a self-contained site to DIR: the leaderboard with sortable columns and the Pareto
figure (``index.html``), a page per law (description, source, options, gap and terminal-error
distributions, worst cases), a page per case (case data, J* and its certification, every law's
metrics, time histories against the optimum), the paper reproduction and the studies. Plots
are matplotlib PNGs drawn from the same data as the committed figures; styles and a small
script for sorting are files of the site; every page's footer gives the provenance.

Case histories: a run's stored CSVs are used as they are; the leaderboard and the paper keep
only metrics, so their cases are re-simulated once (in parallel) and the curves cached
(:mod:`benchmark.report.site.histories`); ``--histories stored`` never simulates.

Modules: :mod:`.sources` (what a directory holds), :mod:`.histories`, :mod:`.plots`,
:mod:`.layout` and :mod:`.mdown` (HTML), :mod:`.pages_board`, :mod:`.pages_cases`,
:mod:`.pages_docs` (the pages), :mod:`.build`, :mod:`.deps` (the only imports of other
benchmark modules).
"""

from __future__ import annotations

__all__ = ["add_parser", "build_site"]


def build_site(*args, **kwargs):
    from .build import build_site as _build

    return _build(*args, **kwargs)


def _cmd_site(args):
    result = build_site(args.result_dirs, args.out, histories=args.histories,
                        workers=args.workers, cache_dir=args.history_cache)
    print(f"wrote {result['pages']} pages ({result['files']} files, "
          f"{result['bytes'] / 1e6:.1f} MB) to {result['out']} in {result['seconds']:.1f} s; "
          f"open {result['out']}/index.html")
    return 0


def add_parser(subparsers, add_common=None):
    """Register ``slewbench site`` (the convention of benchmark.cli's subcommand modules)."""
    p = subparsers.add_parser(
        "site", help="build a static web site of results (leaderboard, laws, cases, paper)",
        description="Build a self-contained static site (HTML, CSS, a little JavaScript, "
                    "PNG plots; nothing loaded from the network) from result directories: "
                    "leaderboards, runs, the paper reproduction, studies and sweeps. Default: "
                    "the committed results/.")
    p.add_argument("result_dirs", nargs="*", metavar="RESULT_DIRS",
                   help="result directories (default: every directory under results/)")
    p.add_argument("--out", default="site", help="the site's directory (replaced atomically)")
    p.add_argument("--histories", choices=("auto", "stored"), default="auto",
                   help="auto: re-simulate (once, cached) cases whose results keep no time "
                        "histories; stored: only stored or cached histories")
    p.add_argument("--workers", type=int, default=None,
                   help="processes for re-simulating histories (default: the usable cores)")
    p.add_argument("--history-cache", default=None,
                   help="cache of re-simulated histories (default: $SLEWBENCH_CACHE/"
                        "site-histories or ~/.cache/slewbench/site-histories)")
    p.set_defaults(func=_cmd_site)
    return p
