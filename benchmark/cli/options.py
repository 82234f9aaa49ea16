"""What the subcommands of ``slewbench`` share: the run options, the cache path, the help style.

The subcommand modules (:mod:`benchmark.studies.reproduce`, :mod:`benchmark.studies.sensitivity`,
:mod:`benchmark.sweep`, :mod:`benchmark.perf`) import from here, never from
:mod:`benchmark.cli`, which imports them: the dependency goes one way only.
"""

from __future__ import annotations

import argparse
import os
import re

from solvers.laws import DEFAULT_LAWS, LAW_NAMES

from ..errors import InputError

__all__ = ["default_cache_dir", "parse_laws", "parse_law_options", "add_law_options",
           "add_common", "run_options", "HelpFormatter", "plain_text"]


def default_cache_dir() -> str:
    """The optimum cache: ``$SLEWBENCH_CACHE/optima``, else ``$XDG_CACHE_HOME`` or
    ``~/.cache``, then ``slewbench/optima``."""
    root = os.environ.get("SLEWBENCH_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "slewbench")
    return os.path.join(root, "optima")


def parse_law_options(items, field="--law-option"):
    """``["osculating-fd.order=1", "mylaw.gains=[1.0, 2.0]"]`` -> ``{law: {key: value}}``.

    Each item is ``LAW.KEY=VALUE``: ``LAW`` a registry name (the name in the result tables),
    ``KEY`` an option of that law, ``VALUE`` a TOML value (``1``, ``0.5``, ``true``,
    ``[1.0, 2.0]``, ``"text"`` with the quotes). A malformed item is an :class:`InputError` on
    ``field`` naming it.

    Parameters
    ----------
    items : sequence of str or None
        The repeated option's values.
    field : str
        How to name the option in messages.

    Returns
    -------
    dict
        Law name -> {option: value}, in the order given.
    """
    import tomllib

    out = {}
    for item in items or ():
        target, eq, text = item.partition("=")
        law, dot, key = target.strip().rpartition(".")
        if not eq or not dot or not law or not key.strip() or not text.strip():
            raise InputError(field=field, message=f"{item!r}: expected LAW.KEY=VALUE, e.g. "
                                                  f"osculating-fd.order=1")
        key = key.strip()
        try:
            value = tomllib.loads(f"value = {text.strip()}")["value"]
        except tomllib.TOMLDecodeError:
            raise InputError(field=field, message=f"{item!r}: {text.strip()!r} is not a TOML "
                                                  f"value (a string needs quotes: "
                                                  f"{key}='\"{text.strip()}\"')") from None
        options = out.setdefault(law, {})
        if key in options:
            raise InputError(field=field, message=f"{item!r}: {law}.{key} given twice")
        options[key] = value
    return out


def parse_laws(text, law_options=None, field="--laws", options_field="--law-option"):
    """``"lagrange,mypkg.laws:MyLaw"`` and ``--law-option`` items -> a tuple of LawSpec.

    Each law is a built-in name, an installed ``slewbench.laws`` entry point or a
    ``module:Class`` / ``path/to/file.py:Class`` spec (:func:`solvers.laws.resolve_laws`); an
    unknown or broken one, two that resolve to the same name, or an option a law does not take
    is an :class:`InputError` naming the option and what is wrong.

    Parameters
    ----------
    text : str or sequence
        The laws (comma-separated) or a sequence of names, specs, classes or LawSpecs.
    law_options : sequence of str, optional
        ``LAW.KEY=VALUE`` items (:func:`parse_law_options`).
    field, options_field : str
        How to name the laws and their options in messages.

    Returns
    -------
    tuple of LawSpec
    """
    from solvers.laws import LawOptionError, LawSpecError, resolve_laws

    if isinstance(law_options, dict):  # from Python: {law: {key: value}}
        options = law_options
    else:
        options = parse_law_options(law_options, options_field)
    try:
        return resolve_laws(text, options, argument=field)
    except LawSpecError as exc:
        message = str(exc)
        if message.startswith(f"{field}: "):
            message = message[len(field) + 2:]
        raise InputError(field=options_field if isinstance(exc, LawOptionError) else field,
                         message=message) from None


def add_law_options(parser, laws_default=None, laws_help=None):
    """Add ``--laws`` and ``--law-option`` to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    laws_default : str, optional
        Default of ``--laws`` (``None`` lets the command choose).
    laws_help : str, optional
        Help of ``--laws``.
    """
    parser.add_argument("--laws", default=laws_default,
                        help=laws_help or "comma-separated laws to run: built-in ("
                                          + ", ".join(LAW_NAMES) + "), an installed plug-in's "
                                          "entry-point name, or a plug-in spec module:Class or "
                                          "path/to/file.py:Class")
    parser.add_argument("--law-option", action="append", default=[], metavar="LAW.KEY=VALUE",
                        help="an option of one law, the value in TOML (repeatable): e.g. "
                             "osculating-fd.order=1 or mylaw.gains='[1.0, 2.0]'; recorded in "
                             "the results")


def add_common(parser):
    """Add the options shared by ``run``, ``reproduce`` and ``sensitivity`` to ``parser``."""
    add_law_options(parser, ",".join(DEFAULT_LAWS))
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


def _flag(name):
    return "--" + name.replace("_", "-")


def run_options(args, flag=_flag):
    """The :class:`benchmark.run.RunOptions` of parsed :func:`add_common` options.

    Parameters
    ----------
    args : argparse.Namespace
        ``laws``, ``law_option`` (optional), ``no_optimum``, ``max_solve_seconds``,
        ``noise_arcsec``, ``seed``, ``cache_dir``, ``no_cache``.
    flag : callable, optional
        How an option is named in messages (default the command line's ``--name``; the Python
        API names its arguments).

    Returns
    -------
    RunOptions
    """
    from solvers.simulators.simulate import SimulationOptions

    from ..run import RunOptions

    if args.noise_arcsec < 0:
        raise InputError(field=flag("noise_arcsec"), message="must be >= 0")
    optimum = None
    if not args.no_optimum:
        from solvers.optimal_control.optimum import OptimumOptions

        kwargs = {}
        if args.max_solve_seconds is not None:
            if not args.max_solve_seconds > 0:
                raise InputError(field=flag("max_solve_seconds"), message="must be > 0")
            kwargs["max_solve_seconds"] = args.max_solve_seconds
        optimum = OptimumOptions(**kwargs)
    return RunOptions(
        laws=parse_laws(args.laws, getattr(args, "law_option", None), field=flag("laws"),
                        options_field=flag("law_option")),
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
