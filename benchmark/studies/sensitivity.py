"""``slewbench sensitivity``: how the laws' cost, gaps and terminal errors move with one parameter.

    slewbench sensitivity BASE_CASE --param dt --values 0.1,0.25,0.5,1,2 --out DIR

For every value the base case is modified (below), each law is simulated and, unless
``--no-optimum``, compared with the certified optimum (``gap``) and with the optimum to the
terminal state the law reached (``gap_matched``). Output: ``sensitivity_<param>.csv``,
``.md`` and ``.json`` in DIR (and ``.png`` for the actuator-limit parameters, drawn by
:func:`benchmark.report.figures.torque_limit_figure`), written atomically, with the code version,
base-case hash and options.

Parameters (the grid is data, :data:`PARAMS`):

``dt``           sample period (s), through :meth:`Case.with_sample_period`: (qT, wT) stay fixed
                 and qT_next is recomputed for each dt, so every dt aims at the same target
                 state. T must be a whole multiple of dt.
``w0_scale``     multiplies the initial body rate w0 (>= 0).
``asymmetry``    a >= 0: principal inertia ``I_c diag(1 + a, 1, 1 - a)`` with ``I_c`` the
                 base case's trace/3 (:func:`solvers.core.case.asymmetric_inertia`, the family of the
                 sweep grid). The triangle inequality limits it to a <= 0.5 unless the base case
                 allows unphysical inertia (paper-3 does); the column ``physical`` says whether
                 the body obeys it.
``duration``     slew time T (s), a whole multiple of dt; (qT, wT) kept.
``slew_angle``   eigen-angle (deg, in (0, 360)) of q0^-1 qT about the base case's eigen-axis;
                 wT kept.
``bias``         momentum-bias magnitude (N m s) along body ``[1, 1, 1]/sqrt(3)``.
``max_torque``   actuator limit as a bound on the torque norm ``|M| <= value`` (N m, > 0);
                 the laws' commands are saturated to it (:mod:`solvers.simulators.loop`) and the
                 optimum is solved under it. The rows gain ``saturated_fraction`` (share of
                 [0, T] each law spent with its command beyond the bound).
``max_torque_box`` the same as a box, ``|M_i| <= value`` on each body axis (N m, > 0; three
                 equal bounds: for unequal ones vary a base case whose ``[actuator]`` is a box
                 with a sweep grid, or write the cases).
``noise_arcsec`` star-tracker noise, 1 sigma per axis (arcsec): on the command line this is the
                 noise study of :mod:`benchmark.studies.noise` (lagrange, osculating-fd,
                 osculating; ``--draws`` seeded draws per level as one batch; median and 90th
                 percentile; ``noise_<case>.{json,csv,md,png}``). :func:`run_study` keeps the
                 per-case reference path (mean and std over the draws).

The optimum does not depend on dt or on the measurement noise, so for those two parameters it
is solved once for the base case and reused (only ``gap_matched`` needs a solve per run). For
the other parameters each value's optimum and matched optima are solved by the family path of
the sweeps (:func:`solvers.optimal_control.optimum.solve_optimum_family`: the same
certification as ``slewbench run``, with the starts screened on a coarse mesh, the previous
value's optimum as one more start and each matched optimum started from the value's own),
not through the on-disk cache. A bounded value whose certified minimum time exceeds the
duration (by more than :data:`INFEASIBLE_MARGIN`) is reported ``infeasible`` without the search
that could only fail. The study computes only what its rows report: no curvature audit and no
minimum time otherwise (``slewbench run`` on a varied case gives both).

A progress bar over values x laws x draws, with the remaining time, goes to stderr when it is
a terminal (``--no-progress``: never), as for ``slewbench sweep``.

Every varied case is made by :meth:`Case.with_changes` (or :meth:`Case.with_sample_period`)
and obeys the case's rules (:mod:`solvers.core.case`); a value that breaks one is reported with the
case's own message, the same as a case file would get.

Conventions: angles in degrees, rates deg/s, J_M in N^2 m^2 s.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from solvers.core.attitude import quat_conjugate, quat_from_rotvec, quat_multiply, rotvec_from_quat
from solvers.core.case import CaseError, asymmetric_inertia, satisfies_triangle_inequality
from solvers.core.names import unknown_name_message

from ..errors import InputError
from ..io import (atomic_write_text, provenance, provenance_comments, provenance_footer,
                  write_csv, write_json)

__all__ = ["PARAMS", "vary_case", "run_study", "write_study", "add_parser"]

PARAMS = {
    "dt": "sample period [s]",
    "w0_scale": "initial-rate scale [-]",
    "asymmetry": "inertia asymmetry a [-]",
    "duration": "slew duration T [s]",
    "slew_angle": "slew eigen-angle [deg]",
    "bias": "momentum bias |h| [N m s]",
    "noise_arcsec": "attitude noise 1-sigma [arcsec]",
    "max_torque": "torque bound |M| <= value [N m]",
    "max_torque_box": "torque bound |M_i| <= value [N m]",
}

#: The actuator-limit parameters: their studies also get a figure (``sensitivity_<param>.png``).
TORQUE_PARAMS = ("max_torque", "max_torque_box")

METRICS = ("J_M", "gap", "gap_matched", "err_T_deg", "err_T_next_deg", "rate_err_T_deg_s",
           "peak_torque", "Jr")


def vary_case(case, param, value):
    """The base ``case`` with ``param`` set to ``value`` (see the module docstring).

    Raises :class:`InputError` (field ``--values``) for a value the parameter cannot take; when
    the varied case breaks a rule of :meth:`Case.build`, the message is the case's own,
    prefixed with ``<param> = <value>: ``.
    """
    bad = lambda msg: InputError(f"{param} = {value!r}: {msg}", field="--values")  # noqa: E731
    if not math.isfinite(value):
        raise bad("values must be finite")
    try:
        return _varied(case, param, value, bad)
    except CaseError as exc:
        raise bad(exc.message) from None


def _varied(case, param, value, bad):
    if param == "dt":
        return case.with_sample_period(value)
    if param == "w0_scale":
        if value < 0:
            raise bad("must be >= 0")
        return case.with_changes(w0=np.asarray(case.w0) * value)
    if param == "asymmetry":
        return case.with_changes(inertia=asymmetric_inertia(case.inertia, value))
    if param == "duration":
        return case.with_changes(duration=value)
    if param == "slew_angle":
        if not 0 < value < 360:
            raise bad("must lie in (0, 360) deg")
        phi = rotvec_from_quat(quat_multiply(quat_conjugate(case.q0), case.qT))
        ang = float(np.linalg.norm(phi))
        axis = phi / ang if ang > 1e-12 else np.array([1.0, 0.0, 0.0])
        qT = quat_multiply(case.q0, quat_from_rotvec(np.radians(value) * axis))
        return case.with_changes(qT=qT)
    if param == "bias":
        if value < 0:
            raise bad("the bias magnitude must be >= 0")
        return case.with_changes(momentum_bias=value * np.ones(3) / np.sqrt(3.0))
    if param == "max_torque":
        return case.with_changes(max_torque=value)
    if param == "max_torque_box":
        return case.with_changes(max_torque=[value] * 3)
    if param == "noise_arcsec":
        if value < 0:
            raise bad("must be >= 0")
        return case
    raise InputError(unknown_name_message(param, PARAMS, "parameter"), field="--param")


def _mean_std(values):
    vals = [v for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return None, None
    return float(np.mean(vals)), float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0


def _value_optima(case, sims, options, neighbours):
    """The optimum of ``case`` and the matched optimum of every law that simulated ``"ok"``,
    by :func:`solvers.optimal_control.optimum.solve_optimum_family` (the certification of
    :func:`~solvers.optimal_control.optimum.solve_optimum`; the starts screened on a coarse mesh,
    the previous value's optimum among them, and each matched optimum started from the case's
    own). ``neighbours`` is the study's store of solved values: only the last one is kept, so
    each value starts from its predecessor's. A bounded case whose minimum time proves it
    infeasible is not searched (:func:`_infeasible_by_min_time`; its matched optima are then
    solved by run_case, through the cache). ``None`` if the family path raised
    (:func:`benchmark.run.run_case` then solves the case on its own)."""
    from solvers.optimal_control.optimum import solve_optimum_family

    from ..run import family_starts

    if case.actuator is not None:
        infeasible = _infeasible_by_min_time(case, options.optimum)
        if infeasible is not None:  # the matched optima: run_case solves them per law
            return {"optimum": infeasible, "matched": {}}
    laws = list(sims)
    warm, matched = family_starts({law: [sims[law]] for law in laws}, 1, laws,
                                  options.matched_gap)
    try:
        optima = solve_optimum_family([case], options.optimum, warm_starts=warm,
                                      matched=matched, neighbours=neighbours)[0]
    except Exception:  # noqa: BLE001 - run_case then solves and reports the case on its own
        return None
    del neighbours[:-1]
    return optima


#: A bounded case is taken as infeasible before its optimum is searched for when its duration is
#: below its certified minimum time by more than this share (far beyond the collocation's
#: error, so that the search could only have failed).
INFEASIBLE_MARGIN = 1e-3


def _infeasible_by_min_time(case, optimum_options):
    """The ``"infeasible"`` result the bounded search would end in, decided first.

    :func:`solvers.optimal_control.optimum.solve_optimum` declares a bounded case infeasible
    when no start converges and the duration is below the minimum time under the bound; a
    search whose every start fails costs 100-180 s on paper-1, the minimum time 10-20 s. With
    the minimum time certified and the duration below it by more than
    :data:`INFEASIBLE_MARGIN`, no torque within the bound reaches the target, so the search is
    not run. None otherwise (the search runs and decides)."""
    import time

    from solvers.optimal_control.min_time import solve_min_time
    from solvers.optimal_control.optimum import OptimumResult, minimum_time_lower_bound

    started = time.perf_counter()
    try:
        mt = solve_min_time(case)
    except Exception:  # noqa: BLE001 - undecided: the search decides
        return None
    T = case.duration
    if mt.status != "certified" or not T < mt.T * (1.0 - INFEASIBLE_MARGIN):
        return None
    message = (f"the duration {T:g} s is shorter than the minimum time {mt.T:.10g} s under the "
               f"bound {case.actuator} (minimum time certified); no torque within the bound "
               f"reaches the target in {T:g} s (decided from the minimum time, before the "
               f"search)")
    return OptimumResult("infeasible", message, float("nan"), None, 0, 0,
                         time.perf_counter() - started, [], {}, None, optimum_options.as_dict(),
                         {}, [], {"lower_bound_T": minimum_time_lower_bound(case),
                                  "min_time": mt.to_dict()})


def run_study(base, param, values, options, draws=5, progress=None):
    """Run the study; returns a JSON-ready dict with one row per (value, law).

    ``options`` is a :class:`benchmark.run.RunOptions`; its simulation seed is the first seed
    of the Monte Carlo draws for ``noise_arcsec``. ``progress``: a bar over values x laws x
    draws on stderr (:func:`benchmark.studies.noise.progress_bar`: None shows it when stderr
    is a terminal).

    Only what the rows report is computed: no curvature audit and no minimum time (run_case's
    extras of ``slewbench run``, independent of the rows). For a parameter that changes the
    optimal problem, the optima of each value are solved by the family path
    (:func:`_value_optima`; not through the on-disk cache, which holds per-case solves).
    """
    from .noise import progress_bar
    from ..run import run_case, simulate_or_error

    if param not in PARAMS:
        raise InputError(unknown_name_message(param, PARAMS, "parameter"), field="--param")
    if param == "noise_arcsec" and draws < 1:
        raise InputError("must be >= 1", field="--draws")
    cases = [(v, vary_case(base, param, v)) for v in values]  # validate every value first
    # the rows have no curvature audit (the same for every value of most parameters) and no
    # minimum time (solved by run_case only when no optima are passed in)
    options = dataclasses.replace(options, curvature_audit=False)
    shared = None
    if options.optimum is not None and param in ("dt", "noise_arcsec"):
        from ..optimum_cache import cached_optimum

        shared = cached_optimum(base, options.optimum, options.cache_dir)
    n_seeds = draws if param == "noise_arcsec" else 1
    laws = options.laws
    neighbours = []  # the study's own store: its numbers do not depend on earlier solves
    rows = []
    with progress_bar(len(cases) * len(laws) * n_seeds, base.name, progress) as bar:
        for value, case in cases:
            seeds = range(options.simulation.seed, options.simulation.seed + n_seeds)
            per_law = {}
            optimum_J = optimum_status = None
            for seed in seeds:
                sim_opts = dataclasses.replace(
                    options.simulation, seed=seed,
                    noise_arcsec=value if param == "noise_arcsec"
                    else options.simulation.noise_arcsec)
                run_opts = dataclasses.replace(options, simulation=sim_opts)
                sims = {}
                for spec in laws:
                    bar.set_postfix_str(f"{param} = {value:g}: {spec.name}", refresh=False)
                    bar.refresh()
                    sims[spec.name] = simulate_or_error(case, spec, sim_opts)
                if options.optimum is None:
                    optima = None
                elif shared is not None:
                    # dt and noise do not change the optimal problem: one optimum serves every
                    # value (the matched optima are still solved per law by run_case)
                    optima = {"optimum": shared, "matched": {}}
                else:
                    bar.set_postfix_str(f"{param} = {value:g}: optima", refresh=False)
                    bar.refresh()
                    optima = _value_optima(case, sims, options, neighbours)
                outcome = run_case(case, run_opts, simulations=sims, optima=optima)
                entry = outcome["entry"]
                if "optimum" in entry:
                    optimum_J = entry["optimum"].get("J")
                    optimum_status = entry["optimum"].get("status")
                for law, m in entry["laws"].items():
                    per_law.setdefault(law, []).append(m)
                bar.update(len(laws))
            for law, ms in per_law.items():
                row = {"param": param, "value": float(value), "law": law,
                       "status": ",".join(sorted({m["status"] for m in ms})), "draws": len(ms),
                       "J_opt": optimum_J}
                if param == "asymmetry":
                    row["physical"] = satisfies_triangle_inequality(case.inertia)
                for key in METRICS:
                    mean, std = _mean_std([m.get(key) for m in ms])
                    row[key] = mean
                    if len(ms) > 1:
                        row[key + "_std"] = std
                if case.actuator is not None:  # columns only for studies with a limit
                    row["saturated_fraction"] = _mean_std([m.get("saturated_fraction")
                                                           for m in ms])[0]
                    # a bound can make the optimum "infeasible" (shorter than the minimum
                    # time) or leave it uncertified: gaps are taken only against a certified one
                    row["optimum_status"] = (optimum_status if options.optimum is not None
                                             else "off")
                rows.append(row)
    return {**provenance(), "base_case": base.name, "base_case_sha256": base.sha256,
            "param": param, "param_label": PARAMS[param], "values": [float(v) for v in values],
            "draws": draws if param == "noise_arcsec" else 1,
            "options": options.as_dict(), "rows": rows}


_COLS = (("value", "{:g}"), ("law", "{}"), ("status", "{}"), ("J_M", "{:.6g}"),
         ("gap", "{:+.4%}"), ("gap_matched", "{:+.4%}"), ("err_T_deg", "{:.3e}"),
         ("err_T_next_deg", "{:.3e}"), ("rate_err_T_deg_s", "{:.3e}"), ("peak_torque", "{:.4g}"))


def study_markdown(study) -> str:
    cols = list(_COLS)
    if any("saturated_fraction" in r for r in study["rows"]):
        cols += [("saturated_fraction", "{:.2%}"), ("J_opt", "{:.6g}"), ("optimum_status", "{}")]
    if study["draws"] > 1:
        cols += [("J_M_std", "{:.3g}"), ("gap_std", "{:.3%}"), ("err_T_next_deg_std", "{:.3e}")]
    head = [study["param_label"] if k == "value" else k for k, _ in cols]
    out = [f"Sensitivity of {study['base_case']} to {study['param_label']}"
           + (f" ({study['draws']} draws: mean, std)" if study["draws"] > 1 else ""), "",
           "| " + " | ".join(head) + " |", "|" + "|".join("---:" for _ in cols) + "|"]
    for r in study["rows"]:
        cells = []
        for k, f in cols:
            v = r.get(k)
            cells.append("-" if v is None else f.format(v))
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def write_study(study, out_dir) -> Path:
    """Write ``sensitivity_<param>.{json,csv,md}`` atomically; returns the JSON path."""
    out_dir = Path(out_dir)
    stem = f"sensitivity_{study['param']}"
    keys = ["param", "value", "law", "status", "draws", "J_opt"] + [
        k for k in METRICS + ("saturated_fraction", "optimum_status") for k in (k, k + "_std")
        if any(k in r for r in study["rows"])]
    if study["param"] == "asymmetry":
        keys.append("physical")
    rows = [[r.get(k) for k in keys] for r in study["rows"]]
    write_csv(out_dir / f"{stem}.csv", keys, rows,
              [*provenance_comments(study),
               f"base case {study['base_case']} sha256 {study['base_case_sha256']}"])
    atomic_write_text(out_dir / f"{stem}.md", study_markdown(study) + provenance_footer(study))
    if study["param"] in TORQUE_PARAMS:
        from ..report.figures import write_torque_limit_figure

        write_torque_limit_figure(study, out_dir / f"{stem}.png")
    return write_json(out_dir / f"{stem}.json", study)


def _parse_values(text):
    values = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        try:
            values.append(float(item))
        except ValueError:
            raise InputError(f"{item!r} is not a number", field="--values") from None
    if not values:
        raise InputError("no value given", field="--values")
    return values


def _cmd(args):
    from ..cases.casefile import load_case, resolve_case
    from ..cli.options import run_options

    base = load_case(resolve_case(args.case))
    if args.param not in PARAMS:
        raise InputError(unknown_name_message(args.param, PARAMS, "parameter"),
                         field="--param")
    values = _parse_values(args.values)
    if args.draws < 1:
        raise InputError("must be >= 1", field="--draws")
    options = run_options(args)
    progress = False if args.no_progress else None  # the bar only on a terminal, as the sweep's
    if args.param == "noise_arcsec":
        # the Monte Carlo of the attitude-only laws: one batch per noise level
        from .noise import noise_markdown, run_noise_study, write_noise_study

        study = run_noise_study(base, values, options, args.draws, progress=progress)
        path = write_noise_study(study, args.out)
        print(noise_markdown(study))
        print("wrote " + ", ".join(str(path.with_suffix(e)) for e in (".json", ".csv", ".md",
                                                                        ".png")))
        return 0
    study = run_study(base, args.param, values, options, draws=args.draws, progress=progress)
    path = write_study(study, args.out)
    print(study_markdown(study))
    exts = (".json", ".csv", ".md") + ((".png",) if args.param in TORQUE_PARAMS else ())
    print("wrote " + ", ".join(str(path.with_suffix(ext)) for ext in exts))
    return 0


def add_parser(subparsers, add_common):
    p = subparsers.add_parser(
        "sensitivity", help="vary one parameter of a case and tabulate gaps and errors",
        description=__doc__.split("\n\n")[0])
    p.add_argument("case", help="base case name (cases/<name>.toml) or path")
    p.add_argument("--param", required=True, help="one of: " + ", ".join(PARAMS))
    p.add_argument("--values", required=True, help="comma-separated values")
    p.add_argument("--draws", type=int, default=5,
                   help="Monte Carlo draws per value for --param noise_arcsec (default 5)")
    p.add_argument("--out", default="results/sensitivity", help="output directory")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar (by default one on stderr when it is a terminal)")
    add_common(p)
    p.set_defaults(func=_cmd)
