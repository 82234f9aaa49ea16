"""The ``slewbench`` command (also ``python -m benchmark``).

Exit status: 0 on success (solver failures and diverged laws are results, not errors), 2 for
bad input (a clear message naming the file and field on stderr, no traceback), 130 when
interrupted.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from solvers.core.case import CaseError
from solvers.laws import LawSpecError

from .options import HelpFormatter, add_common, run_options
from ..errors import InputError

__all__ = ["main"]


def _cmd_run(args):
    from ..cases.casefile import load_case, resolve_case
    from ..run import run_case, write_run
    from ..report.tables import format_text

    cases = [load_case(resolve_case(arg)) for arg in args.cases]
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise InputError(field="cases", message=f"case names must be unique, got {names}")
    options = run_options(args)
    outcomes = []
    for case in cases:
        print(f"running {case.name} ...", file=sys.stderr, flush=True)
        outcomes.append(run_case(case, options))
    path = write_run(outcomes, args.out, options)
    import json

    print(format_text(json.loads(Path(path).read_text())))
    print(f"\nwrote {path}")
    return 0


def build_parser():
    parser = argparse.ArgumentParser(
        prog="slewbench", formatter_class=HelpFormatter,
        description="Near-optimal attitude slew benchmark: Tanygin's Lagrange law, the "
                    "osculating law and the certified minimum-torque optimum.")
    from solvers import __version__

    parser.add_argument("--version", action="version", version=f"slewbench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    run = sub.add_parser("run", help="run cases and write summary.json and time histories",
                         description="Run the laws (and, unless --no-optimum, the certified "
                                     "optimum) on each case; print the result table and write "
                                     "summary.json and the time histories under --out.")
    run.add_argument("cases", nargs="+",
                     help="case names (cases/<name>.toml) or paths to case files")
    run.add_argument("--out", default="results/run", help="output directory")
    add_common(run)
    run.set_defaults(func=_cmd_run)
    # Further subcommands live in their own modules, each with add_parser(subparsers, common)
    # that registers itself and sets ``func``; ``common`` adds the shared options. They take
    # what they share from benchmark.cli.options, never from this module (no import cycle).
    import importlib

    for module in _SUBCOMMAND_MODULES:
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            continue
        mod.add_parser(sub, add_common)
    for subparser in sub.choices.values():  # one help style, whoever built the parser
        subparser.formatter_class = HelpFormatter
    return parser


_SUBCOMMAND_MODULES = ("benchmark.studies.reproduce", "benchmark.studies.sensitivity",
                       "benchmark.sweep", "benchmark.studies.leaderboard", "benchmark.perf",
                       "benchmark.studies.robustness", "benchmark.report.site")


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except LawSpecError as exc:
        # an unknown or broken law that reached the command line without a field to name
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except CaseError as exc:
        # Front ends translate a CaseError into the file and key it came from; this catches a
        # case made by a path that has no file to name, so it is still one line, not a traceback.
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
