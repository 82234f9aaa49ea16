"""Closed-loop slew laws behind one contract, driven by one simulation loop.

A law is written once, on arrays with a leading **case axis** of length ``n`` (a single case is
a batch of one). Both simulators, the adaptive reference
(:func:`solvers.simulators.simulate.simulate`, DOP853 per segment) and the batched one
(:func:`solvers.simulators.batch.simulate_batch`, fixed-step RK4), drive the same law object
through the same loop (:func:`solvers.simulators.loop.run_loop`); the integrator is the only
difference between them. Everything a law decides lives in the law: its measurement times,
its guidance, its branch bookkeeping, when it freezes, when it diverges. Everything about
measuring lives in the loop: the noise draws (and their order), the torque-free backward coast
that gives the attitudes before t = 0, the dead-case bookkeeping.

Contract of a law (in the spirit of scipy's ``OdeSolver``)
----------------------------------------------------------
Conventions: quaternions ``[x, y, z, w]`` (scalar last), inertial to body; body rates, angular
accelerations and torques in body axes; SI units (s, rad, N m, kg m^2). Shapes below: ``n`` is
the number of cases of the batch.

Construction
    ``Law(cases, **options)`` with ``cases`` a :class:`~solvers.core.case.CaseBatch` (a
    :class:`~solvers.core.case.Case` or a sequence of cases is converted by the base class).
    All cases of a batch share ``duration`` T and ``sample_period`` dt. Unknown options raise
    ``TypeError``. :meth:`SlewLaw.options` returns the options that change the law's output
    (recorded in result files).

Attributes (class attributes, or set by the constructor; read from the constructed law)
    ``name`` (str), the registry name; ``uses_rate`` (bool), whether :meth:`SlewLaw.update`
    receives the measured body rate (attitude-only laws receive ``None``); ``prior_samples``
    (int), how many attitudes before t = 0 the law needs (``q(-dt)``, ``q(-2 dt)``, ...).

What the simulator calls, in order
    0. :meth:`SlewLaw.not_applicable` once: ``None``, or ``n`` strings, ``""`` for a case the
       law applies to and the reason for one it does not (a rest-to-rest profile given a
       moving target, say). Such a case is not simulated; its result has ``status =
       "not_applicable"`` and the reason as ``message``: neither a failure nor a number.
    1. :meth:`SlewLaw.update_times` once: sorted times in ``[0, T)``, the first 0, common to
       the batch. The simulator integrates the rigid body separately over each segment between
       consecutive update times (and T), so a command only has to be smooth *within* a segment.
    2. If ``prior_samples = p > 0``, :meth:`SlewLaw.start` once with the measured attitudes at
       ``-p dt, ..., -dt`` (shape ``(n, p, 4)``, oldest first). They come from a torque-free
       coast backwards from (q0, w0) (the body coasted before the slew started), measured with
       the same noise model as every other measurement.
    3. At each update time ``t_k``, :meth:`SlewLaw.update` with the measured attitude
       ``(n, 4)`` and, when ``uses_rate``, the body rate ``(n, 3)``. It returns ``None`` when
       every case is healthy, or a sequence of ``n`` strings, empty for a healthy case and the
       reason for a case whose guidance is undefined from ``t_k`` on (**divergence**: e.g. the
       rotation vector reaching the 2 pi singularity of Eq 3, or non-finite values). The loop
       records such a case as ``status = "diverged"`` at ``t_k`` with that reason, stops
       integrating it and never puts a NaN in a table; whatever the law returns for a diverged
       row afterwards is discarded (its torque is zeroed, its state parked). Raising
       :class:`LawDiverged` diverges every case of the batch.
    4. Within the segment ``[t_k, t_{k+1})``, :meth:`SlewLaw.command` with a float time and the
       true state ``q (n, 4)``, ``w (n, 3)``: it returns ``(torque, w_des, w_dot_des)``, the
       torque ``(n, 3)`` and the desired body rate and acceleration ``(n, 3)`` where the law
       has them (``None`` otherwise; they feed the paper's Figs 9-12). A law whose command in
       the current segment depends on time only says so with ``state_feedback = False`` (a
       property, asked after each update); the simulator may then call
       :meth:`SlewLaw.feedforward` with an array of times ``(m,)`` instead, returning the same
       triple with shapes ``(n, m, 3)`` (the base class stacks :meth:`SlewLaw.command`).
    5. Before integrating a segment, :meth:`SlewLaw.time_scale` ``(t_start, t_end)``: the time
       over which the command changes by of order itself on that segment, or ``None`` for no
       constraint. A fixed-step integrator keeps its step below the scale divided by its
       resolution; an adaptive one ignores it.
    6. At T, :meth:`SlewLaw.command` once more with the final state (history and peak torque).
       After T every law coasts torque-free: the loop measures the attitude error at T + dt.

What the loop checks
--------------------
Everything a law hands the loop is checked where it enters, once, for both simulators
(:class:`solvers.simulators.loop.GuardedLaw`): ``update_times`` (finite, sorted, in ``[0, T)``,
the first 0), ``update``'s return (``None`` or ``n`` strings), the torque of ``command``
(``(n, 3)``, real, float) and of ``feedforward`` (``(n, m, 3)``). A violation raises
:class:`LawContractError`, a result with ``status = "error"`` and one line naming the law, the
method and what was wrong; a non-finite torque is a divergence of that case (``status =
"diverged"`` with the time), never a number in a table.
"""

from __future__ import annotations

import numpy as np

from ..core.case import CaseBatch

__all__ = ["SlewLaw", "LawDiverged", "LawContractError", "divergence_reasons", "CaseBatch"]


class LawDiverged(RuntimeError):
    """The guidance of every case of the batch is undefined from time ``t`` on.

    Parameters
    ----------
    t : float
        Time (s from the start of the slew) from which the guidance is undefined.
    message : str
        Why (kept as ``reason``).
    """

    def __init__(self, t: float, message: str):
        super().__init__(f"t = {t:.6g} s: {message}")
        self.t = float(t)
        self.reason = message


class LawContractError(RuntimeError):
    """A law broke the contract (wrong shape, dtype or type of what a method returned).

    The message is one line that names the law and the method, e.g. ``"nc3-pd.command returned
    shape (3,), expected (4, 3)"``; the loop turns it into ``status = "error"``.

    Parameters
    ----------
    law : str
        The law's registry name.
    method : str
        The contract method that returned the bad value.
    problem : str
        What was wrong.
    """

    def __init__(self, law: str, method: str, problem: str):
        super().__init__(f"{law}.{method} {problem}")
        self.law, self.method, self.problem = law, method, problem


def divergence_reasons(bad, reason):
    """Reasons for :meth:`SlewLaw.update`: ``reason`` where ``bad``, ``""`` elsewhere.

    Parameters
    ----------
    bad : array_like of bool, shape (n,)
        Cases whose guidance is undefined.
    reason : str or sequence of str
        One reason for all, or one per case.

    Returns
    -------
    list of str or None
        ``None`` when no case is bad (what :meth:`SlewLaw.update` returns when healthy).
    """
    bad = np.asarray(bad, dtype=bool)
    if not bad.any():
        return None
    per_case = [reason] * bad.size if isinstance(reason, str) else list(reason)
    return [r if b else "" for b, r in zip(bad, per_case)]


class SlewLaw:
    """Base class of the closed-loop laws; see the module docstring for the contract.

    Parameters
    ----------
    cases : CaseBatch, Case or sequence of Case
        The slews (one duration and sample period).
    **options
        Law options; the base class accepts none and raises ``TypeError`` naming any given.
    """

    name: str = ""
    uses_rate: bool = False
    prior_samples: int = 0

    def __init__(self, cases, **options):
        self.cases = cases if isinstance(cases, CaseBatch) else CaseBatch(cases)
        if options:
            raise TypeError(f"law {self.name!r} got unknown option(s) {sorted(options)}")

    def update_times(self):
        """Times at which the law takes a measurement.

        Returns
        -------
        ndarray, shape (m,)
            Sorted times in ``[0, T)`` (s); the first is 0.
        """
        raise NotImplementedError

    def start(self, q_prior):
        """Take the attitudes before t = 0 (called once, only when ``prior_samples > 0``).

        Parameters
        ----------
        q_prior : ndarray, shape (n, prior_samples, 4)
            Measured attitudes at ``-p dt, ..., -dt`` (oldest first), inertial to body.
        """

    def update(self, t, q_measured, w_measured=None):
        """Take the measurement of time ``t`` (called at each update time).

        Parameters
        ----------
        t : float
            Update time (s).
        q_measured : ndarray, shape (n, 4)
            Measured attitudes ``[x, y, z, w]``, inertial to body.
        w_measured : ndarray, shape (n, 3), optional
            Measured body rates (rad/s, body axes), only for laws with ``uses_rate = True``.

        Returns
        -------
        None or sequence of str
            ``None`` when every case is healthy, else ``n`` reasons (``""`` for healthy cases).
        """
        raise NotImplementedError

    @property
    def state_feedback(self) -> bool:
        """Whether the command of the current segment reads the state (else time only)."""
        return True

    def command(self, t, q, w):
        """Torque to apply at time ``t`` during the current segment.

        Parameters
        ----------
        t : float
            Time (s) within the current segment.
        q : ndarray, shape (n, 4), or None
            True attitudes ``[x, y, z, w]``, inertial to body (``None`` is allowed only when
            :attr:`state_feedback` is false).
        w : ndarray, shape (n, 3), or None
            True body rates (rad/s, body axes).

        Returns
        -------
        torque : ndarray, shape (n, 3)
            Commanded torque (N m, body axes).
        w_des : ndarray, shape (n, 3), or None
            Desired body rate (rad/s) where the law has one.
        w_dot_des : ndarray, shape (n, 3), or None
            Desired body angular acceleration (rad/s^2) where the law has one.
        """
        raise NotImplementedError

    def feedforward(self, times):
        """The command at many times of the current segment (only if not :attr:`state_feedback`).

        Parameters
        ----------
        times : ndarray, shape (m,)
            Times (s) within the current segment.

        Returns
        -------
        torque, w_des, w_dot_des : ndarray, shape (n, m, 3)
            As :meth:`command`, with a time axis; ``w_des`` and ``w_dot_des`` may be ``None``.
        """
        parts = [self.command(float(t), None, None) for t in np.asarray(times, dtype=float)]
        return tuple(None if parts[0][i] is None else np.stack([p[i] for p in parts], axis=1)
                     for i in range(3))

    def time_scale(self, t_start, t_end):
        """Time over which the command changes by of order itself on a segment (s).

        Parameters
        ----------
        t_start, t_end : float
            The segment (s).

        Returns
        -------
        float or None
            The scale, or ``None`` for no constraint on a fixed-step integrator.
        """
        return None

    def not_applicable(self):
        """Cases this law does not apply to (asked once, before anything else is called).

        Returns
        -------
        None or sequence of str
            ``None`` when it applies to every case, else ``n`` strings: ``""`` where it
            applies, the reason where it does not (those cases get ``status =
            "not_applicable"``).
        """
        return None

    def options(self) -> dict:
        """Options that change the law's output (recorded in results files).

        Returns
        -------
        dict
            Option name -> value (empty for a law without options).
        """
        return {}
