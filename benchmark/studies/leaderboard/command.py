"""``slewbench leaderboard``: its options, and which leaderboard runs (nominal or robust)."""

from __future__ import annotations

import sys
from pathlib import Path

from ...errors import InputError
from .nominal import OUTPUT_FILES, ranking_markdown, run_leaderboard

__all__ = ["add_parser"]


def add_parser(subparsers, add_common=None):
    """Register ``slewbench leaderboard``."""
    from ...sweep.command import add_execution_arguments

    p = subparsers.add_parser(
        "leaderboard", help="rank laws over the case library by their gap to the certified J*",
        description="Run every law over slewbench library v1 (cases/library) or another "
                    "library directory, take J* from its reference.csv and write "
                    "leaderboard.md, leaderboard.json and leaderboard.csv under --out: per "
                    "law the median, 90th percentile and worst gap and gap_matched and the "
                    "failures, over all cases and per category. Rerun the same command to "
                    "resume.")
    from ...cli.options import add_law_options

    add_law_options(p, None, "comma-separated laws (built-in names, entry-point names, "
                             "module:Class or path/to/file.py:Class); default every registered "
                             "law: the built-ins and the installed slewbench.laws plug-ins that "
                             "load (one that does not is skipped with a warning)")
    p.add_argument("--cases", default="library",
                   help="'library' (cases/library, the default) or a directory holding case "
                        "files and a reference.csv of the same columns")
    p.add_argument("--only", default=None, metavar="NAMES",
                   help="comma-separated case names: run only these cases of the library")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--resolve-optimum", action="store_true",
                   help="solve J* again and each law's matched optimum (gives gap_matched; "
                        "several certified solves per case)")
    p.add_argument("--uncertainty", default=None, choices=("standard",),
                   help="the robust view: every law over the library under the standard "
                        "uncertainty (seeded draws of model, actuator and noise errors; "
                        "benchmark.studies.leaderboard.robust, docs/robustness.md), ranked by "
                        "completion, then p90 gap")
    add_execution_arguments(p)  # --workers, --dask, --retry-failed, --no-progress, caches
    p.set_defaults(func=_cmd_leaderboard)
    return p


def _cmd_leaderboard(args):
    from solvers.laws import registered_laws

    from ...cli.options import parse_laws
    from ...cases.library import LIBRARY_DIR, load_library
    from ...sweep.command import executor_from_args
    from ...sweep.orchestrate import Terminated

    laws = args.laws
    if laws is None:  # every law that loads; a broken plug-in nobody named is only a warning
        laws = registered_laws(on_broken=lambda m: print(f"warning: {m}", file=sys.stderr))
    laws = parse_laws(laws, args.law_option)
    directory = LIBRARY_DIR if args.cases == "library" else Path(args.cases)
    if not directory.exists():
        raise InputError(f"no such directory {args.cases!r} (give 'library' or a directory of "
                         f"case files with a reference.csv)", field="--cases")
    if not directory.is_dir():
        raise InputError(f"{args.cases!r} is not a directory (give 'library' or a directory of "
                         f"case files with a reference.csv)", field="--cases")
    names = None if args.only is None else [n.strip() for n in args.only.split(",") if n.strip()]
    entries = load_library(directory, names)
    executor, cache_dir = executor_from_args(args)
    if args.uncertainty is not None:  # the robust view lives in benchmark.studies.leaderboard.robust
        from .robust import robust_leaderboard_command

        return robust_leaderboard_command(args, entries, laws, executor, directory)
    try:
        board = run_leaderboard(entries, laws, args.out, executor=executor,
                                progress=False if args.no_progress else None,
                                retry_failed=args.retry_failed,
                                resolve_optimum=args.resolve_optimum, cache_dir=cache_dir,
                                library_dir=directory)
    except Terminated:
        print("terminated", file=sys.stderr)
        return 143
    print(ranking_markdown(board))
    print(f"\n{board['done']} of {board['total']} cases, {board['failed']} failed")
    print("wrote " + ", ".join(str(Path(args.out) / name) for name in OUTPUT_FILES))
    return 0
