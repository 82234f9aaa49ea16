"""``slewbench robustness``: its options and what it prints."""

from __future__ import annotations

import sys
from pathlib import Path

from ...errors import InputError
from ...sweep.orchestrate import Terminated
from .report import OUTPUT_FILES, summary_text
from .study import DEFAULT_LAWS, run_robustness

__all__ = ["add_parser", "levels_from_args"]


def _float_list(text, field):
    try:
        values = [float(v) for v in str(text).split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{text!r}: expected comma-separated numbers", field=field) from None
    if not values:
        raise InputError("no value given", field=field)
    return values


def add_parser(subparsers, add_common=None):
    """Register ``slewbench robustness``."""
    from ...cli.options import add_law_options
    from ...sweep.command import add_execution_arguments

    p = subparsers.add_parser(
        "robustness", help="seeded draws of model errors (inertia, bias, actuator, noise): "
                           "the laws' gap, completion and terminal errors",
        description="Give the laws a model of each case's body drawn with the given 1-sigma "
                    "errors (the body stays the truth the simulators integrate and the "
                    "optimum is solved for) and write robustness.md, .csv, .json and a figure "
                    "per case under --out: per law and error level the completion and the "
                    "median, p90, p99 and worst gap, gap_matched, terminal errors and peak "
                    "torque. Rerun the same command to resume.")
    p.add_argument("cases", nargs="+", help="case names (cases/<name>.toml) or case files")
    add_law_options(p, DEFAULT_LAWS)
    p.add_argument("--draws", type=int, default=64, help="seeded draws per case and level")
    p.add_argument("--seed", type=int, default=0,
                   help="the study's seed (draw d: generator [seed, d], noise seed seed + d)")
    p.add_argument("--out", default="results/robustness-run", help="output directory")
    p.add_argument("--inertia-error", default="0.05", metavar="F[,F...]",
                   help="relative inertia error, 1 sigma: the rms relative error of the "
                        "principal moments (drawn through the mass distribution, so every "
                        "draw is a body) and, in rad, per axis of the principal axes' "
                        "rotation; a comma-separated list gives one level each")
    p.add_argument("--bias-error", type=float, default=0.0,
                   help="momentum-bias error, N m s per body axis (1 sigma)")
    p.add_argument("--actuator-scale", type=float, default=0.0,
                   help="actuator scale-factor error per axis, relative (1 sigma)")
    p.add_argument("--actuator-misalignment-deg", type=float, default=0.0,
                   help="actuator misalignment, deg per axis of its rotation vector (1 sigma)")
    p.add_argument("--noise-arcsec", type=float, default=0.0,
                   help="star-tracker attitude noise per axis, arcsec (1 sigma)")
    p.add_argument("--no-optimum", action="store_true",
                   help="no certified optimum: no gaps (completion and terminal errors only)")
    p.add_argument("--no-matched-gap", action="store_true",
                   help="skip the matched optimum per draw (gap_matched)")
    p.add_argument("--max-solve-seconds", type=float, default=None,
                   help="wall-time limit of each IPOPT solve of the optimum, s")
    add_execution_arguments(p)
    p.set_defaults(func=_cmd_robustness)
    return p


def levels_from_args(args):
    """The error levels of parsed options: one per ``--inertia-error`` value.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    list of Uncertainty
    """
    from ..uncertainty import Uncertainty

    return [Uncertainty(inertia_error=f, bias_error=args.bias_error,
                        actuator_scale=args.actuator_scale,
                        actuator_misalignment_deg=args.actuator_misalignment_deg,
                        noise_arcsec=args.noise_arcsec)
            for f in _float_list(args.inertia_error, "--inertia-error")]


def _cmd_robustness(args):
    from ...cases.casefile import load_case, resolve_case
    from ...cli.options import parse_laws
    from ...sweep.command import executor_from_args

    cases = [load_case(resolve_case(arg)) for arg in args.cases]
    laws = parse_laws(args.laws, args.law_option)
    levels = levels_from_args(args)
    optimum = None
    if not args.no_optimum:
        from solvers.optimal_control.optimum import OptimumOptions

        kwargs = {}
        if args.max_solve_seconds is not None:
            if not args.max_solve_seconds > 0:
                raise InputError("must be > 0", field="--max-solve-seconds")
            kwargs["max_solve_seconds"] = args.max_solve_seconds
        optimum = OptimumOptions(**kwargs)
    executor, cache_dir = executor_from_args(args)
    try:
        study = run_robustness(cases, laws, args.out, levels=levels, draws=args.draws,
                               seed=args.seed, optimum_options=optimum,
                               matched_gap=not args.no_matched_gap, cache_dir=cache_dir,
                               executor=executor,
                               progress=False if args.no_progress else None,
                               retry_failed=args.retry_failed)
    except Terminated:
        print("terminated", file=sys.stderr)
        return 143
    print(summary_text(study))
    names = list(OUTPUT_FILES) + list(study["figures"].values())
    print("wrote " + ", ".join(str(Path(args.out) / n) for n in names))
    return 0
