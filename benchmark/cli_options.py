"""What the subcommands of ``slewbench`` share: the run options, the cache path, the help style.

The subcommand modules (:mod:`benchmark.reproduce`, :mod:`benchmark.sensitivity`,
:mod:`benchmark.sweep`, :mod:`benchmark.perf`) import from here, never from
:mod:`benchmark.cli`, which imports them: the dependency goes one way only.
"""

from __future__ import annotations

import argparse
import os
import re

from solvers.laws import DEFAULT_LAWS

from .errors import InputError

__all__ = ["default_cache_dir", "parse_laws", "add_common", "run_options", "HelpFormatter",
           "plain_text"]


def default_cache_dir() -> str:
    """The optimum cache: ``$SLEWBENCH_CACHE/optima``, else ``$XDG_CACHE_HOME`` or
    ``~/.cache``, then ``slewbench/optima``."""
    root = os.environ.get("SLEWBENCH_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "slewbench")
    return os.path.join(root, "optima")


def parse_laws(text):
    """``"lagrange,mypkg.laws:MyLaw"`` -> a tuple of law names or plug-in specs.

    Each item is a built-in name, an installed ``slewbench.laws`` entry point or a
    ``module:Class`` / ``path/to/file.py:Class`` spec (:func:`solvers.laws.get_law`); an unknown
    or broken one is an :class:`InputError` on ``--laws`` naming it and what is wrong.
    """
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


def add_common(parser):
    """Add the options shared by ``run``, ``reproduce`` and ``sensitivity`` to ``parser``."""
    parser.add_argument("--laws", default=",".join(DEFAULT_LAWS),
                        help="comma-separated laws to run: built-in (lagrange, osculating, "
                             "osculating-fd), an installed plug-in's entry-point name, or a "
                             "plug-in spec module:Class or path/to/file.py:Class")
    parser.add_argument("--no-optimum", action="store_true",
                        help="skip the CasADi/IPOPT optimum and the gaps")
    parser.add_argument("--max-solve-seconds", type=float, default=None,
                        help="wall-time limit of each IPOPT solve, s (default: "
                             "solvers.optimal_control.optimum.OptimumOptions.max_solve_seconds)")
    parser.add_argument("--noise-arcsec", type=float, default=0.0,
                        help="star-tracker attitude noise per axis, 1 sigma (arcsec)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the measurement noise")
    parser.add_argument("--cache-dir", default=None,
                        help="directory of the optimum cache (default: $SLEWBENCH_CACHE/optima, "
                             "else ~/.cache/slewbench/optima)")
    parser.add_argument("--no-cache", action="store_true", help="always solve the optimum anew")


def run_options(args):
    """The :class:`benchmark.run.RunOptions` of parsed :func:`add_common` options."""
    from solvers.simulators.simulate import SimulationOptions

    from .run import RunOptions

    if args.noise_arcsec < 0:
        raise InputError(field="--noise-arcsec", message="must be >= 0")
    optimum = None
    if not args.no_optimum:
        from solvers.optimal_control.optimum import OptimumOptions

        kwargs = {}
        if args.max_solve_seconds is not None:
            if not args.max_solve_seconds > 0:
                raise InputError(field="--max-solve-seconds", message="must be > 0")
            kwargs["max_solve_seconds"] = args.max_solve_seconds
        optimum = OptimumOptions(**kwargs)
    return RunOptions(
        laws=parse_laws(args.laws),
        simulation=SimulationOptions(noise_arcsec=args.noise_arcsec, seed=args.seed),
        optimum=optimum,
        cache_dir=None if args.no_cache else (args.cache_dir or default_cache_dir()),
    )


_REST = [
    (re.compile(r":[a-z]+:`~?([^`]+)`"), r"\1"),  # :func:`x`, :mod:`~a.b` -> x, a.b
    (re.compile(r"``([^`]+)``"), r"\1"),  # ``literal`` -> literal
]


def plain_text(text):
    """``text`` without reST roles and literal markup, as a terminal should show it."""
    if not text:
        return text
    for pattern, repl in _REST:
        text = pattern.sub(repl, text)
    return text


class HelpFormatter(argparse.HelpFormatter):
    """Help text in plain words, with each option's default shown.

    A default is appended as ``(default: X)`` unless the help already states one or the
    default says nothing (``None``, a false switch, a required argument).
    """

    def _format_text(self, text):
        return super()._format_text(plain_text(text))

    def _get_help_string(self, action):
        text = plain_text(action.help or "")
        default = action.default
        if ("default" in text.lower() or "%(default)" in text or default is None
                or default is False or default is argparse.SUPPRESS or action.required
                or not action.option_strings):
            return text
        return f"{text} (default: %(default)s)"
