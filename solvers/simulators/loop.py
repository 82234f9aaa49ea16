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
* the **truth and the model**: the integrators integrate the cases' bodies (the truth), and a
  law given as a spec is constructed on :meth:`~solvers.core.case.CaseBatch.model_batch`, the
  cases' models (:meth:`~solvers.core.case.Case.model_case`: the ``[model]`` of a case file,
  what the law believes). A batch without models is its own model batch, the same object, so
  nothing changes for it; a law never sees the truth, only measurements of it;
* the **actuator**: when a case has a torque limit (:class:`~solvers.core.actuator.
  ActuatorLimit`) or an actuator error (:class:`~solvers.core.actuator.ActuatorError`), the
  law is driven through :class:`ActuatedLaw`, which hands every integrator the torque the
  actuator delivers instead of the law's command: first the error,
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

Saturation and the integrators. The delivered torque is a continuous but non-smooth function
of the command: where the command enters or leaves the bound, the right-hand side has a kink.
Each integrator measures the time at the bound from the **saturation margin**
``g(t) = max_c load_c(t) / (1 + SATURATION_RTOL) - 1`` (:meth:`ActuatedLaw.margins`; ``load_c``
is ``|M_i| / b_i`` for each bounded axis of a box, ``|M| / b`` for a norm bound), which is
positive exactly when :func:`~solvers.core.actuator.saturate_torque` flags the command as
saturated: the adaptive integrator stops at each zero of each ``load_c - (1 + rtol)`` (an
event), so that it never steps across a kink and the onsets are located to round-off; the
fixed-step one interpolates ``g`` quadratically through each step's stage values.

The integrator is the only thing that differs between the adaptive reference
(:mod:`solvers.simulators.simulate`) and the batched fixed-step path
(:mod:`solvers.simulators.batch`). It provides ``coast(batch, q, w, duration)`` (torque-free
motion, negative duration backwards) and ``segment(batch, law, t0, t1, q, w, alive, grid)``
(the closed loop between two update times; returns a :class:`Segment`, whose
``saturated_time`` it fills when the law is an :class:`ActuatedLaw`), and ``options``
(recorded in results).

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally. Public metrics are in degrees, as in the paper.
"""

from __future__ import annotations

import dataclasses
import statistics
import time

import numpy as np

from ..core.actuator import SATURATION_RTOL, saturate_torque
from ..core.attitude import eigen_angle, quat_from_rotvec, quat_multiply, quat_normalize
from ..core.case import CaseBatch
from ..core.dynamics import angular_acceleration
from ..core.errors import exception_text
from ..laws.base import LawContractError, LawDiverged
from ..laws.registry import LawSpec

__all__ = ["SimulationOptions", "SimulationResult", "Segment", "GuardedLaw", "ActuatedLaw",
           "measure_attitude",
           "run_loop", "history_grid", "time_above_zero", "ARCSEC"]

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

    ``status`` is ``"ok"``, ``"diverged"`` (then ``message`` and ``diverged_at`` say when and
    why, and the metrics are ``None``), ``"error"`` (the law raised or broke the contract;
    ``message`` names the law and the method) or ``"not_applicable"`` (the law declared the
    case outside its scope, :meth:`~solvers.laws.base.SlewLaw.not_applicable`; ``message``
    says why). ``history`` holds arrays on the sample grid:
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
        ``int_0^T M^T M dt`` (N^2 m^2 s, Eq 52 without the 1/2 factor), ``M`` the torque that
        acted on the body (with an actuator limit: the delivered, saturated torque).
    Jr : float or None
        ``int_0^T |w'| dt`` (rad/s, Eq 64).
    peak_torque : float or None
        Largest ``|M|`` of the applied torque on the history grid (N m); with a limit it never
        exceeds the bound (a box bound ``b``: ``|M| <= |b|``).
    saturated_fraction : float or None
        ``None`` for a case without an actuator limit. Otherwise ``|S| / T``, where
        ``S = {t in [0, T] : the law's command at t exceeds the bound}`` (exceeds: by more than
        :data:`~solvers.core.actuator.SATURATION_RTOL` relative, on any axis of a box or in norm;
        a command exactly on the bound, as a bang-bang optimum's, is not saturated) and ``|S|``
        its total length: the share of the slew during which the actuator was at its limit and
        the body did not get what the law asked for. 0 when the limit was never reached, 1
        when the command exceeded it throughout. The adaptive path locates the ends of ``S`` by
        event detection (to round-off, for arcs longer than one integrator step), the batched
        path by quadratic interpolation within each RK4 step (error ``O(h^3)`` per end);
        tests/test_saturation.py checks that the two agree to 1e-6.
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
    cpu_per_update_s : float or None
        CPU time (s, ``time.process_time``) of one control cycle, per case: the median of the
        law's updates plus the median of its commands (one measurement taken, one torque
        computed). The number of command calls per segment is the integrator's business (an
        adaptive integrator asks hundreds of times), so a cycle counts one; the integrator's
        own work is not included. Measured where one call serves one case: by the reference
        simulator, and by the batched one on a batch of one (``None`` from a larger batch).
    cpu_setup_s : float or None
        CPU time (s) of the law's one-off work per case: its construction (a planning law's
        optimum, say) and ``start``. Measured as ``cpu_per_update_s`` is, when the law is
        given as a spec or class (``None`` for a law constructed beforehand).
    actuator_error : dict or None
        The case's actuator error as applied (``scale_error``, ``misalignment_deg``:
        :meth:`~solvers.core.actuator.ActuatorError.as_dict`); ``None`` for an exact actuator.
    """

    law: str
    status: str
    message: str = ""
    diverged_at: float | None = None
    J_M: float | None = None
    Jr: float | None = None
    peak_torque: float | None = None
    saturated_fraction: float | None = None
    err_T_deg: float | None = None
    err_T_next_deg: float | None = None
    rate_err_T_deg_s: float | None = None
    q_T: np.ndarray | None = None
    w_T: np.ndarray | None = None
    history: dict = dataclasses.field(default_factory=dict)
    options: dict = dataclasses.field(default_factory=dict)
    seconds: float = 0.0
    rhs_evaluations: int = 0
    cpu_per_update_s: float | None = None
    cpu_setup_s: float | None = None
    actuator_error: dict | None = None

    def metrics(self) -> dict:
        """JSON-safe summary (the ``laws.<name>`` entry of summary.json).

        Returns
        -------
        dict
            Status, message, J_M, Jr, peak torque, saturated fraction (``None`` without a
            limit), terminal errors, ``q_T``, ``w_T_deg_s`` (deg/s), options and seconds;
            ``diverged_at`` when the law diverged; ``actuator_error`` when the actuator
            erred.
        """
        out = {
            "status": self.status,
            "message": self.message,
            "J_M": self.J_M,
            "Jr": self.Jr,
            "peak_torque": self.peak_torque,
            "saturated_fraction": self.saturated_fraction,
            "err_T_deg": self.err_T_deg,
            "err_T_next_deg": self.err_T_next_deg,
            "rate_err_T_deg_s": self.rate_err_T_deg_s,
            "q_T": None if self.q_T is None else self.q_T.tolist(),
            "w_T_deg_s": None if self.w_T is None else np.degrees(self.w_T).tolist(),
            "options": self.options,
            "seconds": self.seconds,
            "cpu_per_update_s": self.cpu_per_update_s,
            "cpu_setup_s": self.cpu_setup_s,
        }
        if self.diverged_at is not None:
            out["diverged_at"] = self.diverged_at
        if self.actuator_error is not None:
            out["actuator_error"] = self.actuator_error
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
    saturated_time : ndarray, shape (n,), or None
        Time (s) within the segment during which the command exceeded the actuator's bound
        (the measure of ``{t : g(t) > 0}``, :meth:`ActuatedLaw.margins`); ``None`` when the
        law is not an :class:`ActuatedLaw` (no limit).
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
    saturated_time: np.ndarray | None = None


def _what(value):
    """How a returned value is described in a contract message."""
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape}"
    return f"a {type(value).__name__}"


class GuardedLaw:
    """A law as the loop sees it: everything it returns is checked where it enters the loop.

    The checks of the contract (:mod:`solvers.laws.base`), written once for both simulators:

    * :meth:`update_times`: a 1-d array of finite, strictly increasing times in ``[0, T)``,
      the first 0 (once per run);
    * :meth:`update`: ``None`` or ``n`` strings;
    * :meth:`command`: a triple whose torque is a real float array of shape ``(n, 3)`` and
      whose ``w_des``, ``w_dot_des`` are ``None`` or of the same shape; :meth:`feedforward`
      the same with shape ``(n, m, 3)``.

    A violation raises :class:`~solvers.laws.base.LawContractError` naming the law and the
    method (the run's result is ``status = "error"``). A torque that is not finite is not an
    error of the contract but a divergence of its case: its rows are replaced by zero (no NaN
    reaches an integrator) and :attr:`nonfinite_at` keeps the first time at which each case
    got one; the loop records the case as diverged at that time.

    What the checks cost: one shape and dtype comparison per call and one sum over the
    torque array to detect a non-finite value; the per-row test runs only when that sum is
    not finite.

    Parameters
    ----------
    law : SlewLaw
        The law, constructed on the batch.
    n : int
        Cases in the batch.
    duration : float
        T (s).

    timed : bool, optional
        Also measure the CPU time (``time.process_time``) of each update, each command (a
        feed-forward call counts as one command per time it evaluates) and ``start`` (the
        reference simulator does; the batched one does not, where a call serves a batch).

    Attributes
    ----------
    law : SlewLaw
        The wrapped law.
    nonfinite_at : ndarray, shape (n,)
        First time (s) at which each case's torque was not finite, ``inf`` if never.
    cpu_updates, cpu_commands : list of float
        With ``timed``: CPU seconds of each update and of each command.
    cpu_start : float
        With ``timed``: CPU seconds of ``start``.
    """

    def __init__(self, law, n, duration, timed=False):
        self.law = law
        self.n = n
        self.duration = duration
        self.nonfinite_at = np.full(n, np.inf)
        self.timed = timed
        self.cpu_updates = []  # CPU s of each update
        self.cpu_commands = []  # CPU s of each command (a feed-forward call: per time)
        self.cpu_start = 0.0

    def _clocked(self, fn, *args, calls=1):
        if not self.timed:
            return fn(*args)
        started = time.process_time()
        try:
            return fn(*args)
        finally:
            spent = time.process_time() - started
            if fn.__name__ == "update":
                self.cpu_updates.append(spent)
            elif fn.__name__ == "start":
                self.cpu_start += spent
            else:  # command, or feedforward of ``calls`` times: the cost of one command
                self.cpu_commands.append(spent / calls)

    @property
    def cpu_per_cycle(self):
        """Median CPU s of one update plus median CPU s of one command (``None`` untimed)."""
        if not (self.timed and self.cpu_updates and self.cpu_commands):
            return None
        return statistics.median(self.cpu_updates) + statistics.median(self.cpu_commands)

    def start(self, q_prior):
        """The law's start (the attitudes before t = 0), timed with the set-up.

        Parameters
        ----------
        q_prior : ndarray, shape (n, p, 4)
        """
        self._clocked(self.law.start, q_prior)

    def __getattr__(self, name):
        # name, uses_rate, prior_samples, start, state_feedback, time_scale, options: the law's
        return getattr(self.law, name)

    def _fail(self, method, problem):
        raise LawContractError(self.law.name, method, problem)

    def update_times(self):
        """The law's update times, checked (see the class docstring).

        Returns
        -------
        ndarray, shape (m,)
        """
        times = self.law.update_times()
        try:
            arr = np.asarray(times, dtype=float)
        except (TypeError, ValueError):
            self._fail("update_times", f"returned {_what(times)}, expected an array of times")
        if arr.ndim != 1 or arr.size == 0:
            self._fail("update_times", f"returned shape {arr.shape}, expected (m,) with m >= 1")
        if not np.all(np.isfinite(arr)):
            self._fail("update_times", "returned non-finite times")
        if arr[0] != 0.0:
            self._fail("update_times", f"must start at 0, starts at {arr[0]:.6g}")
        steps = np.diff(arr)
        if np.any(steps <= 0):
            k = int(np.argmax(steps <= 0))
            self._fail("update_times", f"must be strictly increasing, got {arr[k]:.6g} then "
                                       f"{arr[k + 1]:.6g} at index {k + 1}")
        if arr[-1] >= self.duration:
            self._fail("update_times", f"returned {arr[-1]:.6g}, expected times in [0, T) with "
                                       f"T = {self.duration:.6g}")
        return arr

    def _reasons(self, method, report):
        if report is None:
            return None
        if isinstance(report, (str, bytes)) or not hasattr(report, "__len__"):
            self._fail(method, f"returned {_what(report)}, expected None or {self.n} strings")
        report = list(report)
        if len(report) != self.n or not all(isinstance(r, str) for r in report):
            kinds = sorted({type(r).__name__ for r in report})
            self._fail(method, f"returned {len(report)} reasons of type {', '.join(kinds)}, "
                               f"expected None or {self.n} strings (one per case)")
        return report

    def not_applicable(self):
        """The law's :meth:`~solvers.laws.base.SlewLaw.not_applicable`, checked.

        Returns
        -------
        None or list of str
        """
        return self._reasons("not_applicable", self.law.not_applicable())

    def update(self, t, q_measured, w_measured=None):
        """The law's update, its return checked: ``None`` or ``n`` strings.

        Parameters
        ----------
        t : float
            Update time (s).
        q_measured : ndarray, shape (n, 4)
            Measured attitudes, inertial to body.
        w_measured : ndarray, shape (n, 3), optional
            Measured body rates (rad/s) for laws with ``uses_rate``.

        Returns
        -------
        None or list of str
        """
        return self._reasons("update", self._clocked(self.law.update, t, q_measured,
                                                     w_measured))

    def _array(self, method, label, value, shape):
        if not isinstance(value, np.ndarray):
            try:
                value = np.asarray(value)
            except Exception:  # noqa: BLE001 - anything that is not an array is the law's error
                self._fail(method, f"returned {label} of type {type(value).__name__}, "
                                   f"expected a float array of shape {shape}")
        if value.shape != shape:
            self._fail(method, f"returned {label} of shape {value.shape}, expected {shape}")
        if value.dtype.kind != "f":
            self._fail(method, f"returned {label} of dtype {value.dtype}, expected float")
        return value

    def _checked(self, method, out, shape, times):
        if not isinstance(out, (tuple, list)) or len(out) != 3:
            self._fail(method, f"returned {_what(out)}, expected (torque, w_des, w_dot_des)")
        torque, w_des, w_dot_des = out
        torque = self._array(method, "torque", torque, shape)
        if w_des is not None:
            w_des = self._array(method, "w_des", w_des, shape)
        if w_dot_des is not None:
            w_dot_des = self._array(method, "w_dot_des", w_dot_des, shape)
        if not np.isfinite(np.sum(torque)):  # one reduction; rows only when it is not finite
            finite = np.all(np.isfinite(torque), axis=-1)
            if not finite.all():
                first = (np.where(finite, np.inf, times) if finite.ndim == 1 else
                         np.min(np.where(finite, np.inf, times[None, :]), axis=1))
                self.nonfinite_at = np.minimum(self.nonfinite_at, first)
                torque = np.where(finite[..., None], torque, 0.0)
        return torque, w_des, w_dot_des

    def command(self, t, q, w):
        """The law's command, checked (torque ``(n, 3)``, float; non-finite rows zeroed).

        Parameters
        ----------
        t : float
            Time (s) within the current segment.
        q, w : ndarray, shape (n, 4) and (n, 3), or None
            True attitudes (inertial to body) and body rates (rad/s).

        Returns
        -------
        torque, w_des, w_dot_des : ndarray, shape (n, 3)
        """
        return self._checked("command", self._clocked(self.law.command, t, q, w),
                             (self.n, 3), t)

    def feedforward(self, times):
        """The law's feed-forward, checked (torque ``(n, m, 3)``, float).

        Parameters
        ----------
        times : ndarray, shape (m,)
            Times (s) within the current segment.

        Returns
        -------
        torque, w_des, w_dot_des : ndarray, shape (n, m, 3)
        """
        times = np.asarray(times, dtype=float)
        return self._checked("feedforward", self._clocked(self.law.feedforward, times,
                                                          calls=max(1, len(times))),
                             (self.n, len(times), 3), times)



class ActuatedLaw:
    """A law seen through the actuator: its commands, as the erring, saturating actuator
    delivers them.

    The loop drives a law through this wrapper when some case of the batch has a limit or an
    actuator error; every attribute and method of the contract (:mod:`solvers.laws`) is the
    law's own except that :meth:`command` and :meth:`feedforward` return the torque the
    actuator delivers: the command ``M_c`` turned into ``G M_c`` by the case's actuator error
    (``G = diag(1 + s) R_mis``, :attr:`~solvers.core.case.CaseBatch.actuator_gain`; the
    identity, and no arithmetic at all, for a batch without errors), then saturated
    (:func:`~solvers.core.actuator.saturate_torque`; the bound applies to ``G M_c``, the
    torque the actuator is driven to give). :meth:`actuate` and :meth:`actuate_feedforward`
    also return the saturation margins (of ``G M_c``), for the integrators that locate the
    kinks and measure the time at the bound.

    Parameters
    ----------
    law : SlewLaw
        The law, constructed on the model of ``batch``.
    batch : CaseBatch
        Its cases (the truth): ``max_torque_norm`` (n,) and ``max_torque_box`` (n, 3), ``inf``
        where none; ``actuator_gain`` (n, 3, 3).

    Attributes
    ----------
    law : SlewLaw
        The wrapped law.
    bounds : ndarray, shape (n, 4)
        ``[b_1, b_2, b_3, b_norm]`` per case (N m, body axes; ``inf`` where unbounded).
    constrained : ndarray of bool, shape (n, 4)
        Which of the four bounds each case has.
    """

    def __init__(self, law, batch):
        self.law = law
        self._norm = np.asarray(batch.max_torque_norm, dtype=float)
        self._box = np.asarray(batch.max_torque_box, dtype=float)
        self.bounds = np.concatenate([self._box, self._norm[:, None]], axis=1)
        self.constrained = np.isfinite(self.bounds)
        self._gain = (np.asarray(batch.actuator_gain, dtype=float)
                      if batch.has_actuator_error else None)

    def __getattr__(self, name):
        # everything but the torque is the law's (name, update, state_feedback, time_scale...)
        return getattr(self.law, name)

    def _saturate(self, torque):
        torque = np.asarray(torque, dtype=float)
        extra = torque.ndim - 2  # a time axis from feedforward: (n, m, 3)
        if self._gain is not None:  # the actuator's error first, then its limit
            torque = (np.einsum("nij,nj->ni", self._gain, torque) if extra == 0 else
                      np.einsum("nij,nmj->nmi", self._gain, torque))
        norm = self._norm.reshape(self._norm.shape + (1,) * extra)
        box = self._box.reshape(self._box.shape[:1] + (1,) * extra + (3,))
        delivered, _ = saturate_torque(torque, norm, box)
        return delivered, self.loads(torque)

    def loads(self, torque):
        """``load_c / (1 + SATURATION_RTOL)`` of each bound: above 1 exactly when saturated.

        Parameters
        ----------
        torque : ndarray, shape (n, 3) or (n, m, 3)
            Commanded torques (N m, body axes).

        Returns
        -------
        ndarray, shape (n, 4) or (n, m, 4)
            ``|M_1| / b_1, |M_2| / b_2, |M_3| / b_3, |M| / b_norm``, each divided by
            ``1 + SATURATION_RTOL``; 0 for a bound the case does not have.
        """
        torque = np.asarray(torque, dtype=float)
        extra = torque.ndim - 2
        bounds = self.bounds.reshape(self.bounds.shape[:1] + (1,) * extra + (4,))
        size = np.concatenate([np.abs(torque), np.linalg.norm(torque, axis=-1)[..., None]],
                              axis=-1)
        return size / (bounds * (1.0 + SATURATION_RTOL))

    @staticmethod
    def margins(loads):
        """The saturation margin ``g = max_c load_c - 1`` (> 0 exactly when saturated).

        Parameters
        ----------
        loads : ndarray, shape (..., 4)
            Output of :meth:`loads`.

        Returns
        -------
        ndarray, shape (...)
        """
        return np.max(loads, axis=-1) - 1.0

    def actuate(self, t, q, w):
        """The law's command at ``t`` as delivered, with the loads of the command.

        Parameters
        ----------
        t : float
            Time (s) within the current segment.
        q : ndarray, shape (n, 4), or None
            True attitudes ``[x, y, z, w]``, inertial to body.
        w : ndarray, shape (n, 3), or None
            True body rates (rad/s, body axes).

        Returns
        -------
        delivered, w_des, w_dot_des : ndarray, shape (n, 3)
            As :meth:`SlewLaw.command`, with the delivered torque (N m, body axes).
        loads : ndarray, shape (n, 4)
            :meth:`loads` of the command.
        """
        torque, w_des, w_dot_des = self.law.command(t, q, w)
        delivered, loads = self._saturate(torque)
        return delivered, w_des, w_dot_des, loads

    def actuate_feedforward(self, times):
        """:meth:`SlewLaw.feedforward` as delivered, with the loads.

        Parameters
        ----------
        times : ndarray, shape (m,)
            Times (s) within the current segment.

        Returns
        -------
        delivered, w_des, w_dot_des : ndarray, shape (n, m, 3)
            As :meth:`SlewLaw.feedforward` (the last two may be None), with the delivered
            torque.
        loads : ndarray, shape (n, m, 4)
            :meth:`loads` of the commands.
        """
        torque, w_des, w_dot_des = self.law.feedforward(times)
        delivered, loads = self._saturate(torque)
        return delivered, w_des, w_dot_des, loads

    def command(self, t, q, w):
        """:meth:`SlewLaw.command` with the delivered torque.

        Parameters
        ----------
        t : float
            Time (s) within the current segment.
        q, w : ndarray, shape (n, 4) and (n, 3), or None
            True attitudes (inertial to body) and body rates (rad/s).

        Returns
        -------
        torque, w_des, w_dot_des : ndarray, shape (n, 3)
            The delivered torque (N m, body axes) and the law's desired rate and acceleration.
        """
        return self.actuate(t, q, w)[:3]

    def feedforward(self, times):
        """:meth:`SlewLaw.feedforward` with the delivered torque.

        Parameters
        ----------
        times : ndarray, shape (m,)
            Times (s) within the current segment.

        Returns
        -------
        torque, w_des, w_dot_des : ndarray, shape (n, m, 3)
            The delivered torque (N m, body axes) and the law's desired rate and acceleration.
        """
        return self.actuate_feedforward(times)[:3]


def time_above_zero(g_start, g_mid, g_end, h):
    """Time during which a sampled function is positive, interpolated quadratically per step.

    On each step of length ``h`` the function is replaced by the parabola through its values
    at the start, the middle and the end; the measure of the set where the parabola is
    positive is computed exactly (roots in closed form).

    Parameters
    ----------
    g_start, g_mid, g_end : ndarray, shape (..., s)
        Values at the start, middle and end of each of ``s`` steps.
    h : float
        Step length (s).

    Returns
    -------
    ndarray, shape (...)
        Time (s) during which the interpolant is positive, summed over the steps.
    """
    c, gm, g1 = (np.asarray(x, dtype=float) for x in (g_start, g_mid, g_end))
    a = 2.0 * (c + g1 - 2.0 * gm)  # p(s) = a s^2 + b s + c on s in [0, 1]
    b = g1 - c - a
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = b * b - 4.0 * a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        quadratic = np.abs(a) > 1e-12 * (np.abs(b) + np.abs(c))
        r1 = np.where(quadratic, (-b - sq) / (2.0 * a), -c / b)
        r2 = np.where(quadratic, (-b + sq) / (2.0 * a), -c / b)
    ok = np.isfinite(r1) & np.isfinite(r2) & (~quadratic | (disc >= 0))
    r1 = np.clip(np.where(ok, r1, 0.0), 0.0, 1.0)
    r2 = np.clip(np.where(ok, r2, 0.0), 0.0, 1.0)
    points = np.sort(np.stack([np.zeros_like(c), r1, r2, np.ones_like(c)], axis=-1), axis=-1)
    mids = 0.5 * (points[..., 1:] + points[..., :-1])
    positive = (a[..., None] * mids + b[..., None]) * mids + c[..., None] > 0
    return h * np.sum(np.where(positive, np.diff(points, axis=-1), 0.0), axis=(-2, -1))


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
        The cases (one duration and sample period): the truth, which the integrator
        integrates.
    law : SlewLaw or LawSpec
        A law constructed on ``cases.model_batch()`` (the models; ``cases`` itself when no
        case has one), or its spec (constructed here on the models, so that a constructor
        that raises is a result too).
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
    guarded = law = GuardedLaw(law, n, T, timed=getattr(integrator, "times_law", False) or n == 1)
    limited = b.has_actuator_limit
    if limited or b.has_actuator_error:
        # the integrators get the delivered torque; an exact, unbounded actuator changes nothing
        law = ActuatedLaw(law, b)
    saturated_time = np.zeros(n)
    noise = _Noise(options.noise_arcsec * ARCSEC, options.seed, seeds, n)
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
