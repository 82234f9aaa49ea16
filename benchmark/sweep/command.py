"""``slewbench sweep SPEC.toml --out DIR``: the command line of the sweep."""

from __future__ import annotations

import sys
from pathlib import Path

from ..cli.options import default_cache_dir
from ..errors import InputError
from .executors import DaskExecutor, LocalExecutor
from .orchestrate import Terminated, run_sweep

__all__ = ["add_parser", "add_execution_arguments", "executor_from_args", "OUTPUT_FILES"]

OUTPUT_FILES = ("results.csv", "summary.json", "aggregate.md")


def add_parser(subparsers, add_common=None):
    """Register ``slewbench sweep`` (laws and solver options come from the spec file)."""
    p = subparsers.add_parser(
        "sweep", help="run a grid or random family of cases in parallel (resumable)",
        description="Run the cases of a sweep spec (TOML; see cases/sweeps/) and write "
                    "results.csv, summary.json and aggregate.md under --out. Rerun the same "
                    "command to resume an interrupted sweep.")
    p.add_argument("spec", help="sweep spec file (TOML)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--law-option", action="append", default=[], metavar="LAW.KEY=VALUE",
                   help="an option of one of the spec's laws, the value in TOML (repeatable; "
                        "over the spec's [laws.NAME] tables): e.g. osculating-fd.order=1")
    add_execution_arguments(p)
    p.set_defaults(func=_cmd_sweep)
    return p


def add_execution_arguments(p):
    """Add where and how a sweep runs: ``--workers``, ``--dask``, ``--retry-failed``,
    ``--no-progress``, ``--cache-dir``, ``--no-cache`` (shared with ``slewbench leaderboard``)."""
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the usable core count)")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster: tcp://host:port, or 'local' for a LocalCluster")
    p.add_argument("--retry-failed", action="store_true",
                   help="recompute cases whose stored result is a failure")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--cache-dir", default=None,
                   help="directory of the optimum cache (default: $SLEWBENCH_CACHE/optima, "
                        "else ~/.cache/slewbench/optima)")
    p.add_argument("--no-cache", action="store_true", help="always solve the optimum anew")


def executor_from_args(args):
    """``(executor, cache_dir)`` of parsed :func:`add_execution_arguments` options."""
    if args.workers is not None and args.workers < 1:
        raise InputError("must be >= 1", field="--workers")
    if args.dask:
        executor = DaskExecutor(args.dask, workers=args.workers)
    else:
        executor = LocalExecutor(args.workers)
    return executor, None if args.no_cache else (args.cache_dir or default_cache_dir())


def _cmd_sweep(args):
    from .spec import load_spec

    spec = load_spec(args.spec)
    if args.law_option:
        import dataclasses

        from ..cli.options import parse_laws

        laws = parse_laws(spec.options.laws, args.law_option)
        spec = dataclasses.replace(spec, options=dataclasses.replace(spec.options, laws=laws))
    executor, cache_dir = executor_from_args(args)
    try:
        summary = run_sweep(spec, args.out, executor=executor,
                            progress=False if args.no_progress else None,
                            retry_failed=args.retry_failed, cache_dir=cache_dir)
    except Terminated:
        print("terminated", file=sys.stderr)
        return 143
    # like `slewbench run`: the outcome and the paths of the files written go to stdout
    print(f"{summary['done']} of {summary['total']} cases, {summary['failed']} failed")
    print("wrote " + ", ".join(str(Path(args.out) / name) for name in OUTPUT_FILES))
    return 0
