"""The ``slewbench`` command (also ``python -m benchmark``).

Exit status: 0 on success (solver failures and diverged laws are results, not errors), 2 for
bad input (a clear message naming the file and field on stderr, no traceback), 130 when
interrupted.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .errors import InputError

__all__ = ["main"]


def _default_cache_dir() -> str:
    root = os.environ.get("SLEWBENCH_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "slewbench")
    return os.path.join(root, "optima")


def _parse_laws(text):
    from solvers.laws import get_law

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise InputError(field="--laws", message="no law given")
    for name in names:
        try:
            get_law(name)
        except ValueError as exc:
            raise InputError(field="--laws", message=str(exc)) from None
    return names


def _add_common(parser):
    parser.add_argument("--laws", default="lagrange,osculating",
                        help="comma-separated laws to run (default: lagrange,osculating)")
    parser.add_argument("--no-optimum", action="store_true",
                        help="skip the CasADi/IPOPT optimum and the gaps")
    parser.add_argument("--max-solve-seconds", type=float, default=None,
                        help="wall-time limit of each IPOPT solve")
    parser.add_argument("--noise-arcsec", type=float, default=0.0,
                        help="star-tracker attitude noise per axis, 1 sigma (arcsec)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the measurement noise")
    parser.add_argument("--cache-dir", default=None,
                        help="directory of the optimum cache (default ~/.cache/slewbench/optima)")
    parser.add_argument("--no-cache", action="store_true", help="always solve the optimum anew")


def _run_options(args):
    from solvers.simulate import SimulationOptions

    from .run import RunOptions

    if args.noise_arcsec < 0:
        raise InputError(field="--noise-arcsec", message="must be >= 0")
    optimum = None
    if not args.no_optimum:
        from solvers.optimum import OptimumOptions

        kwargs = {}
        if args.max_solve_seconds is not None:
            if not args.max_solve_seconds > 0:
                raise InputError(field="--max-solve-seconds", message="must be > 0")
            kwargs["max_solve_seconds"] = args.max_solve_seconds
        optimum = OptimumOptions(**kwargs)
    return RunOptions(
        laws=_parse_laws(args.laws),
        simulation=SimulationOptions(noise_arcsec=args.noise_arcsec, seed=args.seed),
        optimum=optimum,
        cache_dir=None if args.no_cache else (args.cache_dir or _default_cache_dir()),
    )


def _cmd_run(args):
    from .casefile import load_case, resolve_case
    from .run import run_case, write_run
    from .tables import format_text

    cases = [load_case(resolve_case(arg)) for arg in args.cases]
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise InputError(field="cases", message=f"case names must be unique, got {names}")
    options = _run_options(args)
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
        prog="slewbench",
        description="Near-optimal attitude slew benchmark: Tanygin's Lagrange law, the "
                    "osculating law and the certified minimum-torque optimum.")
    from solvers import __version__

    parser.add_argument("--version", action="version", version=f"slewbench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    run = sub.add_parser("run", help="run cases and write summary.json and time histories")
    run.add_argument("cases", nargs="+",
                     help="case names (cases/<name>.toml) or paths to case files")
    run.add_argument("--out", default="results/run", help="output directory")
    _add_common(run)
    run.set_defaults(func=_cmd_run)
    # Further subcommands live in their own modules, each with add_parser(subparsers, common)
    # that registers itself and sets ``func``; ``common`` adds the shared options above.
    import importlib

    for module in _SUBCOMMAND_MODULES:
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            continue
        mod.add_parser(sub, _add_common)
    return parser


_SUBCOMMAND_MODULES = ("benchmark.reproduce", "benchmark.sensitivity", "benchmark.sweep",
                       "benchmark.perf")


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
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
