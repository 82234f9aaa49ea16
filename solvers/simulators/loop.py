"""The one simulation loop behind both simulators.

:func:`run_loop` drives a law (the contract of :mod:`solvers.laws`) on a
:class:`~solvers.core.case.CaseBatch` through the slew and the coast to T + dt. It owns what
is common to every law and every integrator:

* the **measurements**: ``q_meas = q (x) exp(n)``, ``n ~ N(0, sigma^2 I3)`` per body axis when
  ``noise_arcsec = sigma > 0`` (a star tracker's attitude noise). Draw order, from one
  generator seeded with ``options.seed``: first the attitudes before t = 0 the law asks for
  (oldest first), then one 3-vector per update time. By default every case of a batch sees the
  same sequence (the reference simulator's sequence for that seed); with ``seeds`` each case
  has its own generator, so many noise draws of one case run as one batch. Rate-feedback laws
  get the true body rate at update times (and their continuous feedback the true state);
* the **attitudes before t = 0** (``q(-dt)``, ``q(-2 dt)``, ...): torque-free coasts backwards
  from (q0, w0), one sample period at a time, measured like any other attitude;
* the **divergence bookkeeping**: a case the law reports at an update (or whose state the
  integrator could not advance) is recorded as diverged at that time with the reason, its
  torque is zeroed and its state parked at (q0, 0) so that it cannot disturb its neighbours;
* the **truth and the model**: the integrators integrate the cases' bodies (the truth), and a
  law given as a spec is constructed on :meth:`~solvers.core.case.CaseBatch.model_batch`, the
  cases' models (:meth:`~solvers.core.case.Case.model_case`: the ``[model]`` of a case file,
  what the law believes). A batch without models is its own model batch, the same object, so
  nothing changes for it; a law never sees the truth, only measurements of it;
* the **actuator**: every law is driven through :class:`~solvers.simulators.actuated.
  ActuatedLaw`, which hands every integrator the torque the actuator delivers instead of the
  law's command (a no-op for a batch without a torque limit,
  :class:`~solvers.core.actuator.ActuatorLimit`, and without an actuator error,
  :class:`~solvers.core.actuator.ActuatorError`): first the error,
  ``diag(1 + s) R_mis M_c`` (scale factor per axis, misalignment rotation), then saturation
  (:func:`~solvers.core.actuator.saturate_torque`, the one saturation rule: box bounds clip
  each body axis, a norm bound scales the torque along its direction). The law itself never
  sees the limit or the error (a plug-in law saturates without any change); it sees the
  consequences in its measurements. The error is recorded in each result
  (``actuator_error``);
* the **metrics**: J_M = int_0^T M^T M dt (Eq 52, no 1/2 factor) and Jr = int_0^T |w'| dt
  (Eq 64, w' the actual body acceleration), integrated by the integrator as extra states; the
  peak torque on the history grid; the terminal errors at T and, after a torque-free coast of
  one sample period, at T + dt against ``qT_next``. With a limit, ``M`` is the *delivered*
  torque everywhere (J_M is what the actuator spends, the peak is that of the applied torque,
  the history's ``M`` is what acted on the body), and ``saturated_fraction`` is the share of
  [0, T] during which the command exceeded the bound (:class:`SimulationResult`).

The integrator is the only thing that differs between the simulators; what it is asked to do
(``coast``, ``segment``, how it measures the time at a bound) is the contract of
:class:`~solvers.simulators.integrator.Integrator`. The loop's parts have a module each:
:mod:`~solvers.simulators.results` (options and results), :mod:`~solvers.simulators.measurement`
(the star tracker's noise), :mod:`~solvers.simulators.guarded` (the contract's checks) and
:mod:`~solvers.simulators.actuated` (the actuator); their public names are importable from
here too.

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally. Public metrics are in degrees, as in the paper.
"""

from __future__ import annotations

import time

import numpy as np

from ..core.attitude import eigen_angle, quat_normalize
from ..core.case import CaseBatch
from ..core.dynamics import angular_acceleration
from ..core.errors import exception_text
from ..laws.base import LawContractError, LawDiverged
from ..laws.registry import LawSpec
from .actuated import ActuatedLaw
from .guarded import GuardedLaw
from .integrator import Segment, history_grid
from .measurement import ARCSEC, MeasurementNoise, measure_attitude
from .results import SimulationOptions, SimulationResult

# GuardedLaw is looked up here at run time (benchmark/perf.py swaps it for an unchecked one)
__all__ = ["SimulationOptions", "SimulationResult", "Segment", "GuardedLaw", "ActuatedLaw",
           "measure_attitude", "run_loop", "history_grid", "ARCSEC"]


def _expand(x):
    return x[:, None]


def run_loop(cases, law, integrator, options=None, seeds=None, histories=True):
    """Drive ``law`` on a batch of cases with ``integrator`` (module docstring).

    Parameters
    ----------
    cases : CaseBatch
        The cases (one duration and sample period): the truth, which the integrator
        integrates.
    law : SlewLaw or LawSpec
        A law constructed on ``cases.model_batch()`` (the models; ``cases`` itself when no
        case has one), or its spec (constructed here on the models, so that a constructor
        that raises is a result too).
    integrator : Integrator
        ``coast``, ``segment``, ``options`` and ``times_law``
        (:class:`~solvers.simulators.integrator.Integrator`).
    options : SimulationOptions, optional
        History grid, noise and seed.
    seeds : sequence of int, optional
        One noise seed per case (default: ``options.seed`` for all, the same sequence).
    histories : bool
        Keep the time histories in the results.

    Returns
    -------
    list of SimulationResult
        One per case, in order. A law that raises (other than
        :class:`~solvers.laws.base.LawDiverged`) or breaks the contract
        (:class:`GuardedLaw`) gives every case of the batch ``status = "error"`` with one line
        naming the law and what went wrong; a non-finite torque or state diverges its case.
    """
    started = time.perf_counter()
    options = options or SimulationOptions()
    b = cases if isinstance(cases, CaseBatch) else CaseBatch(cases)
    name = law.name
    # the options given with a spec are recorded even when the law's options() omits them
    given = dict(law.options) if isinstance(law, LawSpec) else {}
    try:
        setup = None
        if isinstance(law, LawSpec):
            clock = time.process_time()
            law = law.build(b.model_batch())  # the law believes the model, never the truth
            setup = time.process_time() - clock
        return _run(b, law, integrator, options, seeds, histories, started, given, setup)
    except Exception as exc:  # noqa: BLE001 - a law's failure is a result of that law
        if isinstance(exc, LawContractError):
            message = str(exc)
        else:
            message = f"{name} raised {exception_text(exc)}"
        seconds = (time.perf_counter() - started) / b.n
        return [SimulationResult(law=name, status="error", message=message,
                                 options={**options.as_dict(), **given,
                                          **integrator.options},
                                 seconds=seconds) for _ in range(b.n)]


def _run(b, law, integrator, options, seeds, histories, started, given, setup):
    n, T, dt = b.n, b.duration, b.sample_period
    # CPU per case is measured where one call serves one case: always in the reference
    # simulator, and in the batched one on a batch of one
    guarded = GuardedLaw(law, n, T, timed=integrator.times_law or n == 1)
    # the integrators get the delivered torque; an exact, unbounded actuator changes nothing
    law = ActuatedLaw(guarded, b)
    limited = law.limited
    saturated_time = np.zeros(n)
    noise = MeasurementNoise(options.noise_arcsec * ARCSEC, options.seed, seeds, n)
    alive = np.ones(n, dtype=bool)
    diverged_at = np.full(n, np.nan)
    reasons = [""] * n

    def kill(mask, t, why):
        for i in np.flatnonzero(np.asarray(mask) & alive):
            diverged_at[i] = t if np.ndim(t) == 0 else t[i]
            reasons[i] = why if isinstance(why, str) else why[i]
        alive[np.asarray(mask)] = False

    def take(report, t):
        if report is not None:
            kill(np.array([bool(r) for r in report]), t, report)

    def nonfinite_torque():
        kill(np.isfinite(guarded.nonfinite_at), guarded.nonfinite_at,
             f"{law.name}.command returned a non-finite torque")

    inapplicable = law.not_applicable() or [""] * n
    alive[[bool(r) for r in inapplicable]] = False
    if not alive.any():
        return [SimulationResult(law=law.name, status="not_applicable", message=why,
                                 options={**options.as_dict(), **given, **law.options(),
                                          **integrator.options})
                for why in inapplicable]
    updates = law.update_times()
    ends = np.append(updates[1:], T)
    prior = int(getattr(law, "prior_samples", 0))
    if prior:
        q, w, back = b.q0, b.w0, []
        for _ in range(prior):
            q, w = integrator.coast(b, q, w, -dt)
            back.append(q)
        law.start(np.stack([noise.measure(qj) for qj in back[::-1]], axis=1))

    q, w = b.q0.copy(), b.w0.copy()
    J, Jr = np.zeros(n), np.zeros(n)
    evaluations = 0
    parts = {k: [] for k in ("t", "q", "w", "M", "w_des", "w_dot_des")}
    has_desired = None
    for t_k, t_end in zip(updates, ends):
        q_meas = noise.measure(q)
        try:
            take(law.update(t_k, q_meas, w.copy() if law.uses_rate else None), t_k)
        except LawDiverged as exc:
            kill(np.ones(n, dtype=bool), exc.t, exc.reason)
        if not alive.any():
            break
        grid = history_grid(t_k, t_end, dt, options.samples_per_interval)
        seg = integrator.segment(b, law, t_k, t_end, q, w, alive.copy(), grid)
        evaluations += seg.evaluations
        nonfinite_torque()
        kill(~seg.ok, t_k, seg.failure)
        if has_desired is None:
            has_desired = seg.w_des is not None
        keep = alive[:, None]
        q = quat_normalize(np.where(keep, seg.q, b.q0))  # drift below tolerance; unit q
        w = np.where(keep, seg.w, 0.0)
        if limited:
            saturated_time += np.where(alive, seg.saturated_time, 0.0)
        J += np.where(alive, seg.J_M, 0.0)
        Jr += np.where(alive, seg.Jr, 0.0)
        parts["t"].append(grid)
        parts["q"].append(seg.q_grid)
        parts["w"].append(seg.w_grid)
        parts["M"].append(np.where(keep[:, None], seg.M_grid, 0.0))
        nan = np.full(seg.M_grid.shape, np.nan)
        parts["w_des"].append(nan if seg.w_des is None else seg.w_des)
        parts["w_dot_des"].append(nan if seg.w_dot_des is None else seg.w_dot_des)

    results = [SimulationResult(law=law.name, status="ok",
                                options={**options.as_dict(), **given, **law.options(),
                                         **integrator.options})
               for _ in range(n)]
    if alive.any():
        # the command at T itself (end of the last segment), for the peak torque and histories
        M_T, w_des_T, w_dot_des_T = law.command(T, q, w)
        nonfinite_torque()
        M_T = np.where(alive[:, None], M_T, 0.0)
        parts["t"].append(np.array([T]))
        parts["q"].append(q[:, None])
        parts["w"].append(w[:, None])
        parts["M"].append(M_T[:, None])
        nan = np.full((n, 1, 3), np.nan)
        parts["w_des"].append(nan if w_des_T is None else _expand(w_des_T))
        parts["w_dot_des"].append(nan if w_dot_des_T is None else _expand(w_dot_des_T))
        M_all = np.concatenate(parts["M"], axis=1)
        peak = np.max(np.linalg.norm(M_all, axis=-1), axis=1)
        q_next, _ = integrator.coast(b, q, w, dt)
        err_T = np.degrees(eigen_angle(q, b.qT))
        err_next = np.degrees(eigen_angle(q_next, b.qT_next))
        rate_err = np.degrees(np.linalg.norm(w - b.wT, axis=-1))
        if histories:
            t_hist = np.concatenate(parts["t"])
            arrays = {k: np.concatenate(v, axis=1) for k, v in parts.items() if k != "t"}
            arrays["w_dot"] = angular_acceleration(b.inertia[:, None], b.inertia_inv[:, None],
                                                   b.momentum_bias[:, None], arrays["w"],
                                                   arrays["M"])
            if not has_desired:
                del arrays["w_des"], arrays["w_dot_des"]
    seconds = (time.perf_counter() - started) / n
    cpu_update = None if guarded.cpu_per_cycle is None else guarded.cpu_per_cycle / n
    cpu_setup = (None if setup is None or not guarded.timed
                 else (setup + guarded.cpu_start) / n)
    for i, r in enumerate(results):
        r.seconds = seconds
        r.rhs_evaluations = evaluations
        r.cpu_per_update_s, r.cpu_setup_s = cpu_update, cpu_setup
        if b.cases[i].actuator_error is not None:
            r.actuator_error = b.cases[i].actuator_error.as_dict()
        if inapplicable[i]:
            r.status, r.message = "not_applicable", inapplicable[i]
            continue
        if not alive[i]:
            r.status = "diverged"
            r.diverged_at = float(diverged_at[i])
            r.message = f"diverged at t = {diverged_at[i]:.6g} s: {reasons[i]}"
            continue
        r.J_M, r.Jr, r.peak_torque = float(J[i]), float(Jr[i]), float(peak[i])
        r.err_T_deg, r.err_T_next_deg = float(err_T[i]), float(err_next[i])
        r.rate_err_T_deg_s = float(rate_err[i])
        if b.cases[i].actuator is not None:
            r.saturated_fraction = float(saturated_time[i] / T)
        r.q_T, r.w_T = q[i].copy(), w[i].copy()
        if histories:
            r.history = {"t": t_hist.copy(), **{k: v[i] for k, v in arrays.items()}}
    return results
