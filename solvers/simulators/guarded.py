"""The law contract's checks, written once for both simulators: :class:`GuardedLaw`.

Everything a law returns is checked where it enters the loop (the contract is
:mod:`solvers.laws.base`); a violation is a :class:`~solvers.laws.base.LawContractError`
naming the law and the method, a non-finite torque a divergence of its case.

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally. Public metrics are in degrees, as in the paper.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from ..laws.base import LawContractError

__all__ = ["GuardedLaw"]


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
