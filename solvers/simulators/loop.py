"""The one simulation loop behind both simulators, and the result types.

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
* the **metrics**: J_M = int_0^T M^T M dt (Eq 52, no 1/2 factor) and Jr = int_0^T |w'| dt
  (Eq 64, w' the actual body acceleration), integrated by the integrator as extra states; the
  peak torque on the history grid; the terminal errors at T and, after a torque-free coast of
  one sample period, at T + dt against ``qT_next``.

The integrator is the only thing that differs between the adaptive reference
(:mod:`solvers.simulators.simulate`) and the batched fixed-step path
(:mod:`solvers.simulators.batch`). It provides ``coast(batch, q, w, duration)`` (torque-free
motion, negative duration backwards) and ``segment(batch, law, t0, t1, q, w, alive, grid)``
(the closed loop between two update times; returns a :class:`Segment`), and ``options``
(recorded in results).

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally. Public metrics are in degrees, as in the paper.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..core.attitude import eigen_angle, quat_from_rotvec, quat_multiply, quat_normalize
from ..core.case import CaseBatch
from ..core.dynamics import angular_acceleration
from ..laws import LawDiverged

__all__ = ["SimulationOptions", "SimulationResult", "Segment", "measure_attitude", "run_loop",
           "history_grid", "ARCSEC"]

ARCSEC = np.pi / (180.0 * 3600.0)


@dataclasses.dataclass(frozen=True)
class SimulationOptions:
    """Integrator and measurement options (recorded in every results file).

    Attributes
    ----------
    rtol, atol : float
        DOP853 tolerances on the state ``[q, w, J_M, Jr]``.
    samples_per_interval : int
        History samples per sample period (the CSV time grid; also the grid on which the peak
        torque is taken).
    noise_arcsec : float
        Standard deviation of the attitude measurement noise per axis (arcsec).
    seed : int
        Seed of the measurement-noise generator.
    """

    rtol: float = 1e-11
    atol: float = 1e-13
    samples_per_interval: int = 10
    noise_arcsec: float = 0.0
    seed: int = 0

    def as_dict(self) -> dict:
        """The options as a plain dict (as recorded in results files).

        Returns
        -------
        dict
            Field name -> value.
        """
        return dataclasses.asdict(self)


@dataclasses.dataclass
class SimulationResult:
    """Outcome of one closed-loop run.

    ``status`` is ``"ok"`` or ``"diverged"`` (then ``message`` and ``diverged_at`` say when and
    why, and the metrics are ``None``). ``history`` holds arrays on the sample grid:
    ``t`` (n,), ``q`` (n, 4), ``w`` (n, 3), ``M`` (n, 3), ``w_dot`` (n, 3) and, for laws that
    have them, ``w_des`` and ``w_dot_des`` (n, 3).

    Attributes
    ----------
    law : str
        Name of the law.
    status : str
        ``"ok"`` or ``"diverged"``.
    message : str
        Why the law diverged (empty when ok).
    diverged_at : float or None
        Time of divergence (s from the start of the slew).
    J_M : float or None
        ``int_0^T M^T M dt`` (N^2 m^2 s, Eq 52 without the 1/2 factor).
    Jr : float or None
        ``int_0^T |w'| dt`` (rad/s, Eq 64).
    peak_torque : float or None
        Largest ``|M|`` on the history grid (N m).
    err_T_deg : float or None
        Eigen-angle between the attitude at T and ``qT`` (deg).
    err_T_next_deg : float or None
        Eigen-angle between the attitude after a torque-free coast to T + dt and ``qT_next``
        (deg).
    rate_err_T_deg_s : float or None
        ``|w(T) - wT|`` (deg/s, body axes).
    q_T : ndarray, shape (4,), or None
        Attitude at T, ``[x, y, z, w]`` inertial to body.
    w_T : ndarray, shape (3,), or None
        Body rate at T (rad/s, body axes).
    history : dict
        Arrays on the sample grid (above).
    options : dict
        The law's and the simulation's options.
    seconds : float
        Wall time of the simulation (s).
    rhs_evaluations : int
        Right-hand-side evaluations of the integrator.
    """

    law: str
    status: str
    message: str = ""
    diverged_at: float | None = None
    J_M: float | None = None
    Jr: float | None = None
    peak_torque: float | None = None
    err_T_deg: float | None = None
    err_T_next_deg: float | None = None
    rate_err_T_deg_s: float | None = None
    q_T: np.ndarray | None = None
    w_T: np.ndarray | None = None
    history: dict = dataclasses.field(default_factory=dict)
    options: dict = dataclasses.field(default_factory=dict)
    seconds: float = 0.0
    rhs_evaluations: int = 0

    def metrics(self) -> dict:
        """JSON-safe summary (the ``laws.<name>`` entry of summary.json).

        Returns
        -------
        dict
            Status, message, J_M, Jr, peak torque, terminal errors, ``q_T``, ``w_T_deg_s`` (deg/s),
            options and seconds; ``diverged_at`` when the law diverged.
        """
        out = {
            "status": self.status,
            "message": self.message,
            "J_M": self.J_M,
            "Jr": self.Jr,
            "peak_torque": self.peak_torque,
            "err_T_deg": self.err_T_deg,
            "err_T_next_deg": self.err_T_next_deg,
            "rate_err_T_deg_s": self.rate_err_T_deg_s,
            "q_T": None if self.q_T is None else self.q_T.tolist(),
            "w_T_deg_s": None if self.w_T is None else np.degrees(self.w_T).tolist(),
            "options": self.options,
            "seconds": self.seconds,
        }
        if self.diverged_at is not None:
            out["diverged_at"] = self.diverged_at
        return out


def measure_attitude(q, sigma_rad, rng):
    """Noisy star-tracker measurement ``q (x) exp(n)``, ``n ~ N(0, sigma^2)`` per body axis.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        True attitude ``[x, y, z, w]``, inertial to body.
    sigma_rad : float
        Noise standard deviation per body axis (rad); 0 returns ``q`` unchanged.
    rng : numpy.random.Generator
        Source of the noise.

    Returns
    -------
    ndarray, shape (..., 4)
        Measured unit attitude.
    """
    if sigma_rad == 0:
        return np.asarray(q, dtype=float)
    noise = rng.normal(0.0, sigma_rad, size=np.shape(q)[:-1] + (3,))
    return quat_normalize(quat_multiply(q, quat_from_rotvec(noise)))


@dataclasses.dataclass
class Segment:
    """What an integrator returns for one segment of a batch (n cases, g grid nodes).

    Attributes
    ----------
    q, w : ndarray, shape (n, 4) and (n, 3)
        State at the end of the segment.
    J_M, Jr : ndarray, shape (n,)
        Increments of the two cost integrals over the segment.
    q_grid, w_grid, M_grid : ndarray, shape (n, g, 4), (n, g, 3), (n, g, 3)
        State and commanded torque at the history grid nodes (:func:`history_grid`).
    w_des, w_dot_des : ndarray, shape (n, g, 3), or None
        The law's desired rate and acceleration at the nodes, where it has them.
    ok : ndarray of bool, shape (n,)
        False for a case the integrator could not advance (``failure`` says why).
    failure : str
        Reason for the failed cases (``"integration failed: ..."``).
    evaluations : int
        Right-hand-side evaluations (0 when not counted).
    """

    q: np.ndarray
    w: np.ndarray
    J_M: np.ndarray
    Jr: np.ndarray
    q_grid: np.ndarray
    w_grid: np.ndarray
    M_grid: np.ndarray
    w_des: np.ndarray | None
    w_dot_des: np.ndarray | None
    ok: np.ndarray
    failure: str = ""
    evaluations: int = 0


def history_grid(t0, t1, dt, samples_per_interval):
    """History nodes of a segment: ``samples_per_interval`` per sample period, ``t1`` excluded.

    Parameters
    ----------
    t0, t1 : float
        The segment (s).
    dt : float
        Sample period (s).
    samples_per_interval : int
        Nodes per sample period.

    Returns
    -------
    ndarray, shape (g,)
        Node times (s), ``g >= 1``, the first ``t0``.
    """
    n_pts = max(2, int(np.ceil(samples_per_interval * (t1 - t0) / dt)) + 1)
    return np.linspace(t0, t1, n_pts)[:-1]


class _Noise:
    """The measurement-noise sequence: one generator for all cases, or one per case."""

    def __init__(self, sigma, seed, seeds, n):
        self.sigma = sigma
        self.n = n
        if sigma <= 0:
            self.rngs = None
        elif seeds is None:
            self.rngs = [np.random.default_rng(seed)]
        else:
            seeds = list(seeds)
            if len(seeds) != n:
                raise ValueError(f"seeds: expected {n} seeds (one per case), got {len(seeds)}")
            self.rngs = [np.random.default_rng(s) for s in seeds]

    def measure(self, q):
        if self.rngs is None:
            return q
        if len(self.rngs) == 1:
            noise = np.broadcast_to(
                quat_from_rotvec(self.rngs[0].normal(0.0, self.sigma, size=3)), (self.n, 4))
        else:
            noise = quat_from_rotvec(np.stack([r.normal(0.0, self.sigma, size=3)
                                               for r in self.rngs]))
        return quat_normalize(quat_multiply(q, noise))


def _expand(x):
    return x[:, None]


def run_loop(cases, law, integrator, options=None, seeds=None, histories=True):
    """Drive ``law`` on a batch of cases with ``integrator`` (module docstring).

    Parameters
    ----------
    cases : CaseBatch
        The cases (one duration and sample period).
    law : SlewLaw
        A law constructed on ``cases``.
    integrator : object
        ``coast``, ``segment`` and ``options`` as described in the module docstring.
    options : SimulationOptions, optional
        History grid, noise and seed.
    seeds : sequence of int, optional
        One noise seed per case (default: ``options.seed`` for all, the same sequence).
    histories : bool
        Keep the time histories in the results.

    Returns
    -------
    list of SimulationResult
        One per case, in order.
    """
    started = time.perf_counter()
    options = options or SimulationOptions()
    b = cases if isinstance(cases, CaseBatch) else CaseBatch(cases)
    n, T, dt = b.n, b.duration, b.sample_period
    noise = _Noise(options.noise_arcsec * ARCSEC, options.seed, seeds, n)
    alive = np.ones(n, dtype=bool)
    diverged_at = np.full(n, np.nan)
    reasons = [""] * n

    def kill(mask, t, why):
        for i in np.flatnonzero(np.asarray(mask) & alive):
            diverged_at[i] = t
            reasons[i] = why if isinstance(why, str) else why[i]
        alive[np.asarray(mask)] = False

    def take(report, t):
        if report is not None:
            report = list(report)
            if len(report) != n:
                raise ValueError(f"law {law.name!r}: update() returned {len(report)} reasons "
                                 f"for {n} cases")
            kill(np.array([bool(r) for r in report]), t, report)

    updates = np.asarray(law.update_times(), dtype=float)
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
        kill(~seg.ok, t_k, seg.failure)
        if has_desired is None:
            has_desired = seg.w_des is not None
        keep = alive[:, None]
        q = quat_normalize(np.where(keep, seg.q, b.q0))  # drift below tolerance; unit q
        w = np.where(keep, seg.w, 0.0)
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
                                options={**options.as_dict(), **law.options(),
                                         **integrator.options})
               for _ in range(n)]
    if alive.any():
        # the command at T itself (end of the last segment), for the peak torque and histories
        M_T, w_des_T, w_dot_des_T = law.command(T, q, w)
        M_T = np.where(alive[:, None], np.broadcast_to(M_T, (n, 3)), 0.0)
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
    for i, r in enumerate(results):
        r.seconds = seconds
        r.rhs_evaluations = evaluations
        if not alive[i]:
            r.status = "diverged"
            r.diverged_at = float(diverged_at[i])
            r.message = f"diverged at t = {diverged_at[i]:.6g} s: {reasons[i]}"
            continue
        r.J_M, r.Jr, r.peak_torque = float(J[i]), float(Jr[i]), float(peak[i])
        r.err_T_deg, r.err_T_next_deg = float(err_T[i]), float(err_next[i])
        r.rate_err_T_deg_s = float(rate_err[i])
        r.q_T, r.w_T = q[i].copy(), w[i].copy()
        if histories:
            r.history = {"t": t_hist.copy(), **{k: v[i] for k, v in arrays.items()}}
    return results
