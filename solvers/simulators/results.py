"""What a simulation is asked for and what it returns: :class:`SimulationOptions` (recorded
in every results file) and :class:`SimulationResult` (one case under one law).

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally. Public metrics are in degrees, as in the paper.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["SimulationOptions", "SimulationResult"]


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
