"""The paper's hybrid closed loop: 4-point Lagrange guidance from attitude measurements only.

At each measurement k (time ``t_k = k dt``) a cubic of the rotation vector is fitted through
the attitudes ``q(t_k - dt)``, ``q(t_k)``, ``qT`` and ``qT_next`` at ``t_k - dt, t_k, T, T + dt``,
all expressed as rotation vectors in the frame of measurement k, ``q = q_k (x) exp(phi)``
(Eqs 56-58; ``phi_{k|k} = 0``). Between measurements k and k+1 the torque is the feedforward
of Eq 59 along that cubic, with the *desired* rate and acceleration
``w_hat = f(phi_hat, phi_hat')``, ``w_hat' = g(phi_hat, phi_hat', phi_hat'')`` (Eqs 3-4); the
measured rate is never used. At k = 0 the earlier measurement is the attitude the body had
dt before the start, coasting torque-free from (q0, w0) (docs/interpretation.md).

Branch continuity (docs/interpretation.md): ``phi_{k|N}`` is chosen at each update as the branch
``phi + 2 pi n u`` nearest to the previous update's value (principal at k = 0), and
``phi_{k|N+1}`` (the target at T + dt) as the branch nearest ``phi_{k|N}``. With the principal
branch (the option ``branch="principal"``, a reading of the paper that the Figs 9-10 study
runs) the guidance turns the other way round when the remaining angle passes 180 degrees; with
``branch="principal-all"`` (``phi_{k|N+1}`` principal too) the cubic is broken at that moment.

The functions :func:`lagrange_plan` and :func:`lagrange_command` are vectorised over a leading
case axis so that a batch of cases can share one code path with the per-case law.
"""

from __future__ import annotations

import numpy as np

from ..core.attitude import accel_from_rotvec, rate_from_rotvec, relative_rotvec
from ..core.dynamics import torque_for
from ..core.polynomials import lagrange_tilde_basis
from .base import SlewLaw

__all__ = ["LagrangeLaw", "lagrange_plan", "lagrange_command", "BRANCHES"]

# J_r (Eq 3) is singular at |phi| = 2 pi; guidance that needs a rotation vector this close to it
# is reported as diverged rather than producing enormous torques.
DIVERGENCE_ANGLE = 2 * np.pi - 0.05
#: the values of the ``branch`` option (:class:`LagrangeLaw`)
BRANCHES = ("continuous", "principal", "principal-all")


def lagrange_plan(q_k, q_prev, qT, qT_next, dt, reference=None, next_from_target=True):
    """Control values of the cubic for the segment after measurement k (Eqs 28-29, 56).

    Parameters
    ----------
    q_k, q_prev : array_like, shape (..., 4)
        Measured attitudes at t_k and t_k - dt ([x, y, z, w], inertial to body).
    qT, qT_next : array_like, shape (..., 4)
        Target attitudes at T and T + dt.
    dt : float
        Sample period (s).
    reference : array_like, shape (..., 3), optional
        ``phi_{k-1|N}`` from the previous update, for branch continuity; ``None`` at k = 0.
    next_from_target : bool
        True: ``phi_{k|N+1}`` is the branch nearest ``phi_{k|N}``; False: its principal value.

    Returns
    -------
    dphi_k, phi_N, dphi_N : ndarray, shape (..., 3)
        Backward difference ``delta phi_{k|k}`` (rad/s), target rotation vector
        ``phi_{k|N}`` (rad) and forward difference ``delta phi_{k|N}`` (rad/s), all in the
        frame of measurement k.
    """
    phi_minus = relative_rotvec(q_k, q_prev)
    phi_N = relative_rotvec(q_k, qT, reference)
    phi_plus = relative_rotvec(q_k, qT_next, phi_N if next_from_target else None)
    return -phi_minus / dt, phi_N, (phi_plus - phi_N) / dt  # Eqs 28-29


def lagrange_command(s, remaining, dt, plan, inertia, bias):
    """Desired rotation vector, rate, acceleration and torque at local time ``s`` (Eqs 56-59).

    Parameters
    ----------
    s : array_like, shape (...)
        Time since the current measurement, ``0 <= s <= dt`` (s).
    remaining : array_like, shape (...)
        ``T - t_k``, time from the current measurement to the end of the slew (s).
    dt : float
        Sample period (s).
    plan : tuple of ndarray, shape (..., 3)
        Output of :func:`lagrange_plan`.
    inertia : ndarray, shape (..., 3, 3)
        Body inertia (kg m^2, body axes).
    bias : ndarray, shape (..., 3)
        Momentum bias (N m s, body axes).

    Returns
    -------
    torque, w_hat, w_hat_dot, phi_hat : ndarray, shape (..., 3)
        Commanded torque (N m), desired body rate (rad/s) and acceleration (rad/s^2), and the
        desired rotation vector relative to measurement k (rad).
    """
    dphi_k, phi_N, dphi_N = plan
    value, first, second = lagrange_tilde_basis(s, remaining, dt)
    # phi_{k|k} = 0, so the p~0 term of Eq 56 vanishes; basis rows are [p~0, r~0, p~T, r~T]
    phi = dphi_k * value[1][..., None] + phi_N * value[2][..., None] + dphi_N * value[3][..., None]
    # Eq 57 (derivatives on the basis, see docs/errata.md)
    phi_d = dphi_k * first[1][..., None] + phi_N * first[2][..., None] + dphi_N * first[3][..., None]
    phi_dd = (  # Eq 58
        dphi_k * second[1][..., None] + phi_N * second[2][..., None] + dphi_N * second[3][..., None]
    )
    w_hat = rate_from_rotvec(phi, phi_d)  # Eq 3
    w_hat_dot = accel_from_rotvec(phi, phi_d, phi_dd)  # Eq 4 (corrected)
    return torque_for(inertia, bias, w_hat, w_hat_dot), w_hat, w_hat_dot, phi  # Eq 59


def _expand(x, extra):
    """``x`` of shape (n, ...) with ``extra`` axes inserted after the case axis."""
    return x.reshape(x.shape[:1] + (1,) * extra + x.shape[1:])


class LagrangeLaw(SlewLaw):
    """Hybrid closed loop of Eqs 56-59: attitude measurements every dt, feedforward torque.

    Parameters
    ----------
    cases : CaseBatch, Case or sequence of Case
        The slews. Uses ``qT``, ``qT_next``, ``sample_period``, ``duration``, inertia and bias;
        never ``w0`` or ``wT``. The measurement at t = -dt comes from :meth:`start` (the
        simulators hand over the torque-free backward coast, measured); before it is called,
        the noise-free coast of each case (``Case.q_before``).
    branch : {"continuous", "principal", "principal-all"}
        How the target's rotation vectors are chosen at each update: ``"continuous"`` (the
        default) ``phi_{k|N}`` is the branch nearest the previous update's value and
        ``phi_{k|N+1}`` the branch nearest ``phi_{k|N}``; ``"principal"`` ``phi_{k|N}`` is the
        principal rotation vector (angle at most 180 degrees) at every update, so the guidance
        turns round when the remaining angle passes 180 degrees; ``"principal-all"`` both are
        principal.
    """

    name = "lagrange"
    uses_rate = False
    prior_samples = 1

    def __init__(self, cases, branch="continuous"):
        super().__init__(cases)
        if branch not in BRANCHES:
            raise ValueError(f"branch must be one of {', '.join(map(repr, BRANCHES))}, "
                             f"got {branch!r}")
        self.branch = branch
        self._q_prev = None
        self._reference = None
        self._plan = None
        self._t_k = 0.0

    def update_times(self):
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def start(self, q_prior):
        self._q_prev = np.asarray(q_prior, dtype=float)[:, -1]

    def update(self, t, q_measured, w_measured=None):
        b = self.cases
        if self._q_prev is None:  # not started by a simulator: the noise-free coast
            self._q_prev = np.array([c.q_before for c in b.cases])
        reference = self._reference if self.branch == "continuous" else None
        plan = lagrange_plan(q_measured, self._q_prev, b.qT, b.qT_next, b.sample_period,
                             reference, next_from_target=self.branch != "principal-all")
        angle = np.linalg.norm(plan[1], axis=-1)
        finite = np.all(np.isfinite(np.concatenate(plan, axis=-1)), axis=-1)
        singular = finite & (angle > DIVERGENCE_ANGLE)
        reasons = [
            "" if ok and not sing else
            ("non-finite rotation vector" if not ok else
             f"target rotation vector reached {np.degrees(a):.1f} deg (near 360 deg)")
            for ok, sing, a in zip(finite, singular, angle)
        ]
        healthy = (finite & ~singular)[:, None]
        plan = tuple(np.where(healthy, x, 0.0) for x in plan)  # finite rows for diverged cases
        self._plan = plan
        self._reference = plan[1]
        self._q_prev = np.asarray(q_measured, dtype=float)
        self._t_k = float(t)
        return reasons if any(reasons) else None

    @property
    def state_feedback(self):
        """False: between measurements the torque follows the cubic (time only)."""
        return False

    def _at(self, s):
        b = self.cases
        extra = np.ndim(s)
        torque, w_hat, w_hat_dot, _ = lagrange_command(
            np.asarray(s, dtype=float)[None], b.duration - self._t_k, b.sample_period,
            tuple(_expand(x, extra) for x in self._plan), _expand(b.inertia, extra),
            _expand(b.momentum_bias, extra))
        return torque, w_hat, w_hat_dot

    def command(self, t, q, w):
        return self._at(float(t) - self._t_k)

    def feedforward(self, times):
        return self._at(np.asarray(times, dtype=float) - self._t_k)

    @property
    def target_rotvec(self):
        """``phi_{k|N}`` of the latest update, shape (n, 3) (rad, frame of that measurement)."""
        return self._reference
