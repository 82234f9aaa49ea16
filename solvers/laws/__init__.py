"""Closed-loop slew laws behind one small interface.

Contract of a law (in the spirit of scipy's ``OdeSolver``)
----------------------------------------------------------
A law is constructed from a :class:`~solvers.core.case.Case` and keyword options. The simulator then

1. asks :meth:`SlewLaw.update_times` for the sorted times in ``[0, T)`` at which the law takes a
   measurement; the first is 0. The simulator integrates the rigid body separately over each
   segment between consecutive update times (and ``T``), so a law's command only has to be
   smooth *within* a segment;
2. at each update time calls :meth:`SlewLaw.update` with the measured attitude (and, for a law
   with ``uses_rate = True``, the measured body rate; attitude-only laws receive ``None``);
3. during the segment calls :meth:`SlewLaw.command` with the time and the true state and
   applies the returned torque. The command also returns the desired body rate and angular
   acceleration where the law has them (``None`` otherwise), for the paper's Figs 9-12.

A law raises :class:`LawDiverged` when its guidance becomes undefined (the rotation vector
reaches the 2 pi singularity of Eq 3, or non-finite values); the simulator turns that into a
result with status ``"diverged"`` and the time it happened, never a NaN in a table.

Conventions: quaternions ``[x, y, z, w]`` inertial to body, rates and torques in body axes,
SI units (see :mod:`solvers.core.attitude`).
"""

from __future__ import annotations

from ..core.names import unknown_name_message


class LawDiverged(RuntimeError):
    """The law's guidance is undefined from time ``t`` on (message says why).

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


class SlewLaw:
    """Base class of the closed-loop laws; see the module docstring for the contract.

    Parameters
    ----------
    case : Case
        The slew: boundary data, inertia, momentum bias, duration and sample period.
    **options
        Law options; the base class accepts none and raises ``TypeError`` naming any given.
    """

    name: str = ""
    uses_rate: bool = False

    def __init__(self, case, **options):
        self.case = case
        if options:
            raise TypeError(
                f"law {self.name!r} got unknown option(s) {sorted(options)}"
            )

    def update_times(self):
        """Times at which the law takes a measurement.

        Returns
        -------
        ndarray, shape (n,)
            Sorted times in ``[0, T)`` (s); the first is 0.
        """
        raise NotImplementedError

    def update(self, t, q_measured, w_measured=None):
        """Take the measurement of time ``t`` (the simulator calls it at each update time).

        Parameters
        ----------
        t : float
            Update time (s).
        q_measured : ndarray, shape (4,)
            Measured attitude ``[x, y, z, w]``, inertial to body.
        w_measured : ndarray, shape (3,), optional
            Measured body rate (rad/s, body axes), only for laws with ``uses_rate = True``.

        Raises
        ------
        LawDiverged
            The guidance is undefined from ``t`` on.
        """
        raise NotImplementedError

    def command(self, t, q, w):
        """Torque to apply at time ``t`` during the current segment.

        Parameters
        ----------
        t : float or ndarray
            Time (s) within the current segment.
        q : ndarray, shape (4,) or (..., 4)
            True attitude ``[x, y, z, w]``, inertial to body.
        w : ndarray, shape (3,) or (..., 3)
            True body rate (rad/s, body axes).

        Returns
        -------
        torque : ndarray, shape (..., 3)
            Commanded torque (N m, body axes).
        w_des : ndarray, shape (..., 3), or None
            Desired body rate (rad/s) where the law has one.
        w_dot_des : ndarray, shape (..., 3), or None
            Desired body angular acceleration (rad/s^2) where the law has one.
        """
        raise NotImplementedError

    def options(self) -> dict:
        """Options that change the law's output (recorded in results files).

        Returns
        -------
        dict
            Option name -> value (empty for a law without options).
        """
        return {}


def _registry():
    from .lagrange import LagrangeLaw
    from .osculating import OsculatingLaw

    return {cls.name: cls for cls in (LagrangeLaw, OsculatingLaw)}


LAW_NAMES = ("lagrange", "osculating")


def get_law(name: str):
    """Law class by name; an unknown name raises ``ValueError`` listing the valid ones.

    Parameters
    ----------
    name : str
        A registered law name (:data:`LAW_NAMES`).

    Returns
    -------
    type
        The :class:`SlewLaw` subclass.

    Raises
    ------
    ValueError
        Unknown name (the message suggests the nearest valid one).
    """
    table = _registry()
    if name not in table:
        raise ValueError(unknown_name_message(name, sorted(table), "law"))
    return table[name]


__all__ = ["SlewLaw", "LawDiverged", "get_law", "LAW_NAMES"]
