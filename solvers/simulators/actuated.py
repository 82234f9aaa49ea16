"""The actuator between a law and the body: :class:`ActuatedLaw`, through which the loop
drives every law.

The case's actuator error, ``diag(1 + s) R_mis M_c`` (scale factor per axis, misalignment
rotation), then its limit (:func:`~solvers.core.actuator.saturate_torque`, the one saturation
rule: box bounds clip each body axis, a norm bound scales the torque along its direction).
The law never sees the limit or the error; it sees their consequences in its measurements.

Conventions: torques in body axes (N m); bounds ``inf`` where a case has none.
"""

from __future__ import annotations

import numpy as np

from ..core.actuator import SATURATION_RTOL, saturate_torque

__all__ = ["ActuatedLaw"]


class ActuatedLaw:
    """A law seen through the actuator: its commands, as the erring, saturating actuator
    delivers them.

    The loop drives every law through this wrapper, so that an integrator never asks whether
    there is an actuator: every attribute and method of the contract (:mod:`solvers.laws`) is
    the law's own except that :meth:`command` and :meth:`feedforward` return the torque the
    actuator delivers: the command ``M_c`` turned into ``G M_c`` by the case's actuator error
    (``G = diag(1 + s) R_mis``, :attr:`~solvers.core.case.CaseBatch.actuator_gain`; the
    identity, and no arithmetic at all, for a batch without errors), then saturated
    (:func:`~solvers.core.actuator.saturate_torque`; the bound applies to ``G M_c``, the
    torque the actuator is driven to give). :meth:`actuate` and :meth:`actuate_feedforward`
    also return the saturation loads (of ``G M_c``), for the integrators that locate the
    kinks and measure the time at the bound when :attr:`limited`.

    A batch with neither a limit nor an actuator error gets a no-op actuator: :meth:`command`
    and :meth:`feedforward` hand on the law's own output (the same arrays, no arithmetic), so
    such a batch runs exactly as if there were no wrapper.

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
    limited : bool
        Whether some case has a bound (then the integrators measure the time at the bound).
    """

    def __init__(self, law, batch):
        self.law = law
        self._norm = np.asarray(batch.max_torque_norm, dtype=float)
        self._box = np.asarray(batch.max_torque_box, dtype=float)
        self.bounds = np.concatenate([self._box, self._norm[:, None]], axis=1)
        self.constrained = np.isfinite(self.bounds)
        self._gain = (np.asarray(batch.actuator_gain, dtype=float)
                      if batch.has_actuator_error else None)
        self.limited = bool(batch.has_actuator_limit)
        # an exact, unbounded actuator delivers the command itself: skip all arithmetic
        self._exact = not self.limited and self._gain is None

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
        return delivered, (self.loads(torque) if self.limited else None)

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
        loads : ndarray, shape (n, 4), or None
            :meth:`loads` of the command (``None`` when not :attr:`limited`).
        """
        torque, w_des, w_dot_des = self.law.command(t, q, w)
        if self._exact:
            return torque, w_des, w_dot_des, None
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
        loads : ndarray, shape (n, m, 4), or None
            :meth:`loads` of the commands (``None`` when not :attr:`limited`).
        """
        torque, w_des, w_dot_des = self.law.feedforward(times)
        if self._exact:
            return torque, w_des, w_dot_des, None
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
        if self._exact:
            return self.law.command(t, q, w)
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
        if self._exact:
            return self.law.feedforward(times)
        return self.actuate_feedforward(times)[:3]
