"""Run cases: every law, the certified optimum, gaps, and the files a researcher uses.

For each case :func:`run_case` simulates each law (:func:`solvers.simulators.simulate.simulate`), solves
the minimum-torque problem (:func:`solvers.optimal_control.optimum.solve_optimum`, through the on-disk cache)
and computes, per law,

* ``gap = (J_M - J*)/J*`` against the optimum to the case's own terminal state, and
* ``gap_matched = (J_M - J*_matched)/J*_matched`` against the optimum re-solved to the terminal
  state ``(q(T), w(T))`` the law actually reached. A law that misses the target rate can spend
  less than J* (negative ``gap``); ``gap_matched`` compares like with like and is >= 0 up to the
  solver's tolerance.

A case with an actuator limit also gets ``min_time`` (unless the optimum is skipped): the least
slew time under that limit, certified (:func:`solvers.optimal_control.min_time.solve_min_time`,
``{status, T, certification, ...}``).

Both gaps come with the absolute excess (``excess = J_M - J*``, ``excess_matched``, N^2 m^2 s). An
optimum at or below the floor ``J_floor = COST_FLOOR_REL (trace(I)/3)^2 / T^3``
(:func:`solvers.core.gap.cost_floor`, e.g. J* = 0 of a zero-angle slew) has no relative gap: the gap is
null and the excess is the figure (:func:`solvers.core.gap.relative_gap`, the one definition used by
run, tables and sweep aggregates).

With an actuator limit (``[actuator]`` of the case) each law's entry has
``saturated_fraction``, the share of [0, T] its command spent beyond the bound
(:class:`solvers.simulators.loop.SimulationResult`; ``null`` without a limit), and its J_M and
peak torque are those of the torque the actuator delivered; the case entry records the limit
under ``actuator``.

:func:`write_run` writes ``summary.json`` and one CSV of time histories per case and law (and
for the optimum), atomically, with the code version, case hash and options in each.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from solvers.core.attitude import eigen_angle
from solvers.core.gap import cost_floor, relative_gap
from solvers.laws import DEFAULT_LAWS, LawSpec, LawSpecError, resolve_laws
from solvers.simulators.loop import SimulationResult
from solvers.simulators.simulate import SimulationOptions, simulate

from .errors import exception_text
from .io import provenance, provenance_comments, write_csv, write_json

__all__ = ["RunOptions", "simulate_or_error", "run_case", "run_cases", "write_run", "case_csv_rows",
           "family_optima", "family_starts"]


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """What to run. ``optimum=None`` skips the optimal solver (``--no-optimum``).

    ``laws`` is a tuple of :class:`solvers.laws.LawSpec` (each law with its options); names,
    specs or classes given instead are resolved on construction
    (:func:`solvers.laws.resolve_laws`), so an unknown law or option fails before any work.
    """

    laws: tuple = DEFAULT_LAWS
    simulation: SimulationOptions = SimulationOptions()
    optimum: object | None = None  # solvers.optimal_control.optimum.OptimumOptions
    cache_dir: str | None = None
    matched_gap: bool = True
    curvature_audit: bool = True

    def __post_init__(self):
        laws = self.laws
        if not (isinstance(laws, tuple) and all(isinstance(s, LawSpec) for s in laws)):
            object.__setattr__(self, "laws", resolve_laws(laws))

    @property
    def law_names(self) -> tuple:
        """The laws' registry names, in order (their keys in every result)."""
        return tuple(spec.name for spec in self.laws)

    def as_dict(self) -> dict:
        return {
            "laws": list(self.law_names),
            "law_specs": [spec.as_dict() for spec in self.laws],
            "simulation": self.simulation.as_dict(),
            "optimum": None if self.optimum is None else self.optimum.as_dict(),
            "matched_gap": self.matched_gap,
            "curvature_audit": self.curvature_audit,
        }


def simulate_or_error(case, law, options: SimulationOptions) -> SimulationResult:
    """Simulate one law; a law that raises gives a result with status ``"error"``.

    A plug-in law with a bug must not take the other laws' results down with it, and a
    researcher needs to know where it failed. The loop already turns what a law raises or
    returns wrongly into ``status = "error"`` (:func:`solvers.simulators.loop.run_loop`); this
    catches what fails around it, with the same wording: the law's name, the exception and
    the innermost frame of the law's code, e.g. ``"my-law raised RuntimeError: bad gain
    (mylaw.py, line 42, in update)"``. The metrics of an errored law are ``None``, as for a
    diverged one.

    Parameters
    ----------
    case : Case
        The slew.
    law : LawSpec
        The law and its options (:func:`solvers.laws.resolve_law`).
    options : SimulationOptions
        Integrator and noise options.

    Returns
    -------
    SimulationResult
    """
    started = time.perf_counter()
    try:
        return simulate(case, law, options)
    except LawSpecError:
        raise  # input, not a result: the front end reports it as such
    except Exception as exc:  # noqa: BLE001 - a law's failure is a result of that law
        return SimulationResult(law=law.name, status="error",
                                message=f"{law.name} raised {exception_text(exc)}",
                                options={"simulation": options.as_dict()},
                                seconds=time.perf_counter() - started)


def _gap(value, reference, floor):
    """``(gap, excess)`` of a law's cost against an optimum (:func:`solvers.core.gap.relative_gap`)."""
    return relative_gap(value, reference, floor)


def _trajectory_measures(case, optimum) -> dict:
    """Peak torque and Jr (Eq 64) of the optimum, on its dense trajectory grid.

    Jr = int |w'| dt with w' from Eq 53 along the trajectory, by the trapezoidal rule on the
    solver's dense output (accurate to the plotting grid, not to the 1e-9 of J*)."""
    traj = optimum.trajectory or {}
    if optimum.status not in ("certified", "unconverged") or "M" not in traj:
        return {"peak_torque": None, "Jr": None}
    from solvers.core.dynamics import angular_acceleration

    t, w, M = (np.asarray(traj[k], dtype=float) for k in ("t", "w", "M"))
    w_dot = angular_acceleration(case.inertia, case.inertia_inv, case.momentum_bias, w, M)
    return {"peak_torque": float(np.max(np.linalg.norm(M, axis=1))),
            "Jr": float(np.trapezoid(np.linalg.norm(w_dot, axis=1), t))}


def _curvature_audit(case) -> dict:
    """Eq 51 audit (cvxpy QP): min of int phi''^2 through the four control points at k = 0
    over [-dt, T + dt], against the single 4-point cubic's value."""
    from solvers.optimal_control.convex import curvature_audit

    try:
        audit = curvature_audit(case)
    except Exception as exc:  # a QP failure is a result, not a crash
        return {"status": "failed", "message": str(exc)}
    out = {"status": audit["status"], "ratio": audit["ratio_total"],
           "ratio_per_axis": list(audit["ratio"]), "J_min": audit["J_min_total"],
           "J_cubic": audit["J_cubic_total"], "J_natural_spline": audit["J_spline_total"]}
    if not audit["J_cubic_total"] > 0:
        out["message"] = ("every component of the cubic is a straight line (zero curvature): "
                          "the ratio is undefined, the cubic is trivially least-curved")
    return out


def _min_time(case, optimum_entry) -> dict:
    """The certified minimum slew time under the case's actuator limit
    (:func:`solvers.optimal_control.min_time.solve_min_time`; a failure is a status).

    A bounded search in which no start converged has already solved it for the case's own
    target, to decide whether the case is infeasible (``certification.min_time`` of the
    optimum): that result is taken instead of solving it again."""
    known = ((optimum_entry or {}).get("certification") or {}).get("min_time")
    if isinstance(known, dict) and "T" in known:
        return known
    from solvers.optimal_control.min_time import solve_min_time

    return solve_min_time(case).to_dict()


def family_starts(simulations, n_cases, laws, matched_gap=True):
    """Warm starts and matched terminal states of a family from its law simulations.

    Parameters
    ----------
    simulations : dict
        ``{law: [SimulationResult or exception, ...]}``, one per case, with histories.
    n_cases : int
        Number of cases.
    laws : sequence of str
        Laws to use.
    matched_gap : bool, optional
        Also the matched terminal states (else empty dicts).

    Returns
    -------
    warm : list of dict
        Per case ``{law: history}`` of the laws that simulated ``"ok"``.
    matched : list of dict
        Per case ``{law: (q_T, w_T, history)}``: the state the law reached at T (quaternion
        ``[x, y, z, w]`` inertial to body, body rate rad/s).
    """
    warm, matched = [], []
    for j in range(n_cases):
        ok = {law: simulations[law][j] for law in laws
              if not isinstance(simulations[law][j], BaseException)
              and simulations[law][j].status == "ok"}
        warm.append({law: sim.history for law, sim in ok.items()})
        matched.append({law: (sim.q_T, sim.w_T, sim.history) for law, sim in ok.items()}
                       if matched_gap else {})
    return warm, matched


def family_optima(cases, simulations, options: RunOptions) -> list:
    """Optima of a whole family for :func:`run_case` (``optima=``), by the family path.

    Parameters
    ----------
    cases : sequence of Case
        The family.
    simulations : dict
        ``{law: [SimulationResult or exception, ...]}``, one per case, with histories.
    options : RunOptions
        ``options.optimum`` must be set.

    Returns
    -------
    list of dict
        Per case ``{"optimum": OptimumResult, "matched": {law: OptimumResult}}``
        (:func:`solvers.optimal_control.optimum.solve_optimum_family`; the on-disk cache is not used), or
        ``None`` for every case if the family path raised (:func:`run_case` then solves each
        case on its own, where the error is reported per case).
    """
    from solvers.optimal_control.optimum import solve_optimum_family

    warm, matched = family_starts(simulations, len(cases), options.law_names,
                                  options.matched_gap)
    try:
        return solve_optimum_family(cases, options.optimum, warm_starts=warm, matched=matched)
    except Exception:  # noqa: BLE001 - run_case then solves each case on its own and reports
        return [None] * len(cases)


def run_case(case, options: RunOptions, simulations=None, optima=None) -> dict:
    """Simulate every law on ``case`` and, unless disabled, solve the optimum and the gaps.

    Parameters
    ----------
    case : Case
        The slew.
    options : RunOptions
        What to run.
    simulations : dict, optional
        ``{law: SimulationResult}`` with histories, replacing the per-case simulations (e.g.
        results of the batched simulator in a sweep).
    optima : dict, optional
        ``{"optimum": OptimumResult, "matched": {law: OptimumResult}}`` already solved for this
        case (an element of :func:`family_optima`), replacing the per-case optimum solves. The
        minimum time of a case with an actuator limit is solved only without ``optima`` (the
        per-case path of ``slewbench run``; a sweep row has no place for it).

    Returns
    -------
    dict

    Returns a dict with the JSON entry (``"entry"``), the simulation results (``"laws"``) and
    the optimum result objects (``"optimum"``, ``"matched"``) for the CSV writers.
    """
    started = time.perf_counter()
    if simulations is None:
        sims = {spec.name: simulate_or_error(case, spec, options.simulation)
                for spec in options.laws}
    else:
        sims = {name: simulations[name] for name in options.law_names}
    entry = {
        "name": case.name,
        "case_sha256": case.sha256,
        "description": case.description,
        "source": case.source,
        "slew_angle_deg": float(np.degrees(case.slew_angle)),
        "duration": case.duration,
        "sample_period": case.sample_period,
        "wT_deg_s": np.degrees(case.wT).tolist(),
        "laws": {name: sim.metrics() for name, sim in sims.items()},
    }
    if case.actuator is not None:
        # the limit the laws' torque was saturated to (each law's saturated_fraction, J_M and
        # peak_torque are of the delivered torque); absent for a case without a limit
        entry["actuator"] = {"kind": case.actuator.kind, "max_torque": case.actuator.value}
    optimum = None
    matched = {}
    if options.optimum is not None:
        from .optimum_cache import cached_optimum

        warm = {name: sim.history for name, sim in sims.items() if sim.status == "ok"}
        optimum = (optima["optimum"] if optima is not None else
                   cached_optimum(case, options.optimum, options.cache_dir, warm_starts=warm))
        floor = cost_floor(case.inertia, case.duration)
        entry["optimum"] = {**optimum.to_dict(), **_trajectory_measures(case, optimum),
                            "J_floor": floor}
        certified = optimum.status == "certified"
        for name, sim in sims.items():
            law_entry = entry["laws"][name]
            law_entry["gap"], law_entry["excess"] = (
                _gap(sim.J_M, optimum.J, floor) if certified else (None, None))
            law_entry["gap_matched"] = law_entry["excess_matched"] = None
            if sim.status != "ok" or not options.matched_gap:
                continue
            # the optimum to the terminal state this law reached, warm-started from its own path
            match = (optima["matched"].get(name) if optima is not None else None) or \
                cached_optimum(case, options.optimum, options.cache_dir,
                               warm_starts={name: sim.history}, terminal=(sim.q_T, sim.w_T))
            matched[name] = match
            law_entry["optimum_matched"] = {
                k: match.to_dict().get(k) for k in ("status", "message", "J", "rel_error")
            }
            if match.status == "certified":
                law_entry["gap_matched"], law_entry["excess_matched"] = _gap(sim.J_M, match.J,
                                                                             floor)
    if options.optimum is not None and case.actuator is not None and optima is None:
        # the family path (a sweep, which passes ``optima``) keeps no min_time in its rows
        entry["min_time"] = _min_time(case, entry.get("optimum"))
    if options.curvature_audit:
        entry["curvature_audit"] = _curvature_audit(case)
    entry["seconds"] = time.perf_counter() - started
    return {"entry": entry, "laws": sims, "optimum": optimum, "matched": matched, "case": case}


def run_cases(cases, options: RunOptions, progress=None):
    """Run several cases; ``progress`` is an optional callable(case_name) for feedback."""
    outcomes = []
    for case in cases:
        if progress is not None:
            progress(case.name)
        outcomes.append(run_case(case, options))
    return outcomes


def case_csv_rows(case, history, desired=True):
    """Header and rows of a time-history CSV (angles in deg, rates in deg/s)."""
    header = ["t_s", "q_x", "q_y", "q_z", "q_w", "w_x_deg_s", "w_y_deg_s", "w_z_deg_s",
              "M_x_Nm", "M_y_Nm", "M_z_Nm", "err_qT_deg"]
    t, q, w, M = history["t"], history["q"], history["w"], history["M"]
    columns = [t[:, None], q, np.degrees(w), M,
               np.degrees(eigen_angle(q, case.qT))[:, None]]
    if desired and "w_des" in history:
        header += ["w_err_x_deg_s", "w_err_y_deg_s", "w_err_z_deg_s",
                   "wdot_err_x_deg_s2", "wdot_err_y_deg_s2", "wdot_err_z_deg_s2"]
        columns += [np.degrees(history["w_des"] - w),
                    np.degrees(history["w_dot_des"] - history["w_dot"])]
    return header, np.hstack(columns)


def write_run(outcomes, out_dir, options: RunOptions) -> Path:
    """Write ``summary.json`` and the per-case CSVs under ``out_dir``; returns the summary path."""
    out_dir = Path(out_dir)
    prov = provenance()
    summary = {**prov, "options": options.as_dict(),
               "cases": [o["entry"] for o in outcomes]}
    for outcome in outcomes:
        case = outcome["case"]
        written = set()
        comments = [*provenance_comments(prov),
                    f"case {case.name} sha256 {case.sha256}"]
        for name, sim in outcome["laws"].items():
            if sim.status != "ok":
                continue
            header, rows = case_csv_rows(case, sim.history)
            written.add(write_csv(out_dir / case.name / f"{name}.csv", header, rows,
                                  comments + [f"law {name} options {sim.options}"]))
        optimum = outcome["optimum"]
        if optimum is not None and optimum.trajectory:
            header, rows = case_csv_rows(case, optimum.trajectory, desired=False)
            written.add(write_csv(
                out_dir / case.name / "optimum.csv", header, rows,
                comments + [f"optimum status {optimum.status} options {optimum.options}"]))
        # a history left by an earlier run into the same directory (a law that now diverged or
        # was not run) would carry stale provenance: remove it
        case_dir = out_dir / case.name
        if case_dir.is_dir():
            for stale in case_dir.glob("*.csv"):
                if stale not in written:
                    stale.unlink()
    return write_json(out_dir / "summary.json", summary)
