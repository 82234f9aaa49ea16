"""Closed-loop simulation of one case under one law (the adaptive reference path).

The rigid body (Eq 53, quaternion kinematics) is integrated with scipy's DOP853 separately over
each segment between a law's update times, so the integrator never steps across the
discontinuities of a sampled law. The cost J_M = int_0^T M^T M dt (Eq 52, no 1/2 factor) and
the kinematic measure Jr = int_0^T |w'| dt (Eq 64, w' the *actual* body acceleration) are
integrated as extra states, so they are as accurate as the trajectory (the default tolerances
give J_M to better than 1e-9 relative; tests/test_simulate.py shows it by tightening them).

After T the body coasts torque-free for one sample period and the attitude at T + dt is
compared with ``qT_next`` (docs/interpretation.md).

Measurements: a law sees ``q_meas = q (x) exp(n)`` with ``n ~ N(0, sigma^2 I3)`` per axis when
``noise_arcsec = sigma > 0`` (a star tracker's attitude noise, seeded by ``seed``); the rate
handed to rate-feedback laws at update times is the true one, and their continuous feedback
uses the true state.

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally. Public metrics are in degrees, as in the paper.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from scipy.integrate import solve_ivp

from ..core.attitude import eigen_angle, quat_from_rotvec, quat_multiply, quat_normalize
from ..core.dynamics import angular_acceleration, propagate_torque_free, quat_derivative
from ..laws import LawDiverged, SlewLaw, get_law

__all__ = ["SimulationOptions", "SimulationResult", "simulate", "measure_attitude"]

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


def _rhs_factory(case, law, counter):
    inertia, inertia_inv, bias = case.inertia, case.inertia_inv, case.momentum_bias

    def rhs(t, y):
        counter[0] += 1
        q, w = y[:4], y[4:7]
        torque, _, _ = law.command(t, q, w)
        w_dot = angular_acceleration(inertia, inertia_inv, bias, w, torque)
        return np.concatenate([
            # Eq 52 (J_M), Eq 64 (Jr)
            quat_derivative(q, w), w_dot, [torque @ torque, np.sqrt(w_dot @ w_dot)]
        ])

    return rhs


def simulate(case, law="lagrange", options: SimulationOptions | None = None, **law_options):
    """Run one law on one case through the slew and the coast to T + dt.

    Parameters
    ----------
    case : Case
    law : str or SlewLaw
        A law name (``"lagrange"``, ``"osculating"``) or a constructed law.
    options : SimulationOptions, optional
    **law_options
        Passed to the law's constructor when ``law`` is a name.

    Returns
    -------
    SimulationResult
    """
    options = options or SimulationOptions()
    started = time.perf_counter()
    rng = np.random.default_rng(options.seed)
    sigma = options.noise_arcsec * ARCSEC
    if isinstance(law, str):
        cls = get_law(law)
        if not cls.uses_rate and sigma > 0:
            law_options.setdefault("q_before", measure_attitude(case.q_before, sigma, rng))
        law = cls(case, **law_options)
    if not isinstance(law, SlewLaw):
        raise TypeError(f"law must be a name or a SlewLaw, got {type(law).__name__}")

    T, dt = case.duration, case.sample_period
    updates = np.asarray(law.update_times(), dtype=float)
    ends = np.append(updates[1:], T)
    y = np.concatenate([case.q0, case.w0, [0.0, 0.0]])
    counter = [0]
    rhs = _rhs_factory(case, law, counter)
    pieces = {k: [] for k in ("t", "q", "w", "M", "w_dot", "w_des", "w_dot_des")}
    has_desired = None
    result = SimulationResult(law=law.name, status="ok",
                              options={**options.as_dict(), **law.options()})

    for t_start, t_end in zip(updates, ends):
        q_meas = measure_attitude(y[:4], sigma, rng)
        try:
            law.update(t_start, q_meas, y[4:7] if law.uses_rate else None)
            sol = solve_ivp(rhs, (t_start, t_end), y, method="DOP853", rtol=options.rtol,
                            atol=options.atol, dense_output=True)
        except LawDiverged as exc:
            return _diverged(result, exc.t, exc.reason, started, counter)
        if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
            return _diverged(result, t_start, f"integration failed: {sol.message}", started,
                             counter)
        n_pts = max(2, int(np.ceil(options.samples_per_interval * (t_end - t_start) / dt)) + 1)
        t_grid = np.linspace(t_start, t_end, n_pts)[:-1]
        states = sol.sol(t_grid).T
        torque, w_des, w_dot_des = law.command(t_grid, states[:, :4], states[:, 4:7])
        torque = np.broadcast_to(torque, states[:, 4:7].shape)
        w_dot = angular_acceleration(case.inertia, case.inertia_inv, case.momentum_bias,
                                     states[:, 4:7], torque)
        pieces["t"].append(t_grid)
        pieces["q"].append(states[:, :4])
        pieces["w"].append(states[:, 4:7])
        pieces["M"].append(torque)
        pieces["w_dot"].append(w_dot)
        if has_desired is None:
            has_desired = w_des is not None
        nan3 = np.full_like(torque, np.nan)
        pieces["w_des"].append(nan3 if w_des is None else w_des)
        pieces["w_dot_des"].append(nan3 if w_dot_des is None else w_dot_des)
        y = sol.y[:, -1].copy()
        y[:4] = quat_normalize(y[:4])  # drift below rtol; keep the measurement exact-unit

    q_T, w_T = y[:4], y[4:7]
    # the command at T itself (end of the last segment), for the peak torque and histories
    torque_T, w_des_T, w_dot_des_T = law.command(np.array([T]), q_T[None], w_T[None])
    torque_T = np.broadcast_to(torque_T, (1, 3))
    pieces["t"].append(np.array([T]))
    pieces["q"].append(q_T[None])
    pieces["w"].append(w_T[None])
    pieces["M"].append(torque_T)
    pieces["w_dot"].append(angular_acceleration(case.inertia, case.inertia_inv,
                                                case.momentum_bias, w_T[None], torque_T))
    nan3 = np.full((1, 3), np.nan)
    pieces["w_des"].append(nan3 if w_des_T is None else w_des_T)
    pieces["w_dot_des"].append(nan3 if w_dot_des_T is None else w_dot_des_T)

    history = {k: np.concatenate(v) for k, v in pieces.items()}
    if not has_desired:
        del history["w_des"], history["w_dot_des"]
    q_next, _ = propagate_torque_free(q_T, w_T, case.inertia, case.momentum_bias, dt)

    result.J_M = float(y[7])
    result.Jr = float(y[8])
    result.peak_torque = float(np.max(np.linalg.norm(history["M"], axis=1)))
    result.err_T_deg = float(np.degrees(eigen_angle(q_T, case.qT)))
    result.err_T_next_deg = float(np.degrees(eigen_angle(q_next, case.qT_next)))
    result.rate_err_T_deg_s = float(np.degrees(np.linalg.norm(w_T - case.wT)))
    result.q_T, result.w_T = q_T.copy(), w_T.copy()
    result.history = history
    result.seconds = time.perf_counter() - started
    result.rhs_evaluations = counter[0]
    return result


def _diverged(result, t, reason, started, counter):
    result.status = "diverged"
    result.diverged_at = float(t)
    result.message = f"diverged at t = {t:.6g} s: {reason}"
    result.seconds = time.perf_counter() - started
    result.rhs_evaluations = counter[0]
    return result
