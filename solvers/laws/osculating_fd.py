"""``osculating-fd``: the osculating law (Eq 1) fed with body rates estimated from attitudes only.

The attitude-only peer of the Lagrange law: it uses the same information (an attitude
measurement every dt, the target (qT, wT), the body's inertia and bias) and nothing else.

At each measurement k (``t_k = k dt``) the body rate is estimated from the latest attitude
measurements by a backward difference of rotation vectors in the frame of measurement k,
``q_{k-j} = q_k (x) exp(phi_{-j})`` (``phi_0 = 0``, ``J_r(0) = I`` so the rotation-vector rate
at k *is* the body rate):

* ``order = 2`` (default), three measurements:
  ``w_hat_k = (3 phi_0 - 4 phi_{-1} + phi_{-2}) / (2 dt) = (phi_{-2} - 4 phi_{-1}) / (2 dt)``.
  The derivative at t_k of the quadratic through the three rotation vectors: error
  ``O(dt^2)`` (``-(dt^2 / 3) phi'''``), no lag.
* ``order = 1``, two measurements: ``w_hat_k = -phi_{-1} / dt``, the mean rate over the last
  sample period. It is the rate at ``t_k - dt/2`` to ``O(dt^2)``, i.e. it lags by half a sample
  and misses the rate at t_k by ``(dt / 2) w'``: first order.

The second order is the default: the Lagrange law's cubic through ``q(t_k - dt)`` and ``q(t_k)``
already knows the rate at t_k to ``O(dt)`` with its curvature from the target end; a peer with a
half-sample lag would be handicapped by the estimator, not by the guidance. Its price is noise:
with independent attitude noise sigma per axis on every measurement (the newest one enters
through the frame, ``(n_{-2} - 4 n_{-1} + 3 n_0) / (2 dt)``), the estimate has a standard
deviation ``sqrt(26) / 2 sigma / dt ~ 2.55 sigma / dt`` per axis (order 1: ``sqrt(2) sigma /
dt``). For a rigid body coasting at a constant
rate (a spherical body, or any body spinning about a principal axis) both estimators are exact,
whatever dt.

At ``k = 0`` (and ``k = 1`` for order 2) the earlier measurements are the attitudes the body
had before the start, coasting torque-free from (q0, w0): ``q(-dt)`` is the same backward coast
the Lagrange law uses, ``q(-2 dt)`` its continuation. The law never sees w0.

Guidance between measurements: the osculating cubic of Eq 1 from ``(q_k, w_hat_k)`` to
``(qT, wT)`` over ``T - t_k`` (a Hermite cubic of the rotation vector), followed open loop with
the feedforward torque of its desired rate and acceleration (Eq 59) until the next measurement
(held, like the Lagrange law's cubic). Its initial acceleration is Eq 1's command. The span is
never shorter than dt, so Eq 1's singularity at T is never reached and no freeze rule is needed.
The cubic starts from the *estimated* rate: the body keeps the estimate's error (the true rate
minus ``w_hat_k``) through the segment, so the error of the last estimate, ``O(dt^2)``, is left
as a terminal error of order ``dt^3 |w'''|`` (e.g. 0.037 deg on a 20 s, 1 rad rest-to-rest
slew at dt = 1 s; the Lagrange law has the same mechanism).

Branch continuity: the target rotation vector is taken at each update as the branch nearest
the previous update's value (principal at k = 0), as for the other laws. The estimator uses
principal rotation vectors, valid while the body turns less than pi in two sample periods.
"""

from __future__ import annotations

import numpy as np

from ..core.attitude import relative_rotvec, rotvec_rate_from_rate
from .base import SlewLaw
from .osculating import DIVERGENCE_ANGLE, frozen_cubic_command

__all__ = ["OsculatingFDLaw", "rate_from_attitudes"]


def rate_from_attitudes(q_history, dt, order=2):
    """Body rate at the newest of equally spaced attitudes, by backward differences.

    Parameters
    ----------
    q_history : array_like, shape (..., order + 1, 4)
        Attitudes ``[x, y, z, w]`` (inertial to body) at ``t_k - order dt, ..., t_k``, oldest
        first.
    dt : float
        Spacing (s).
    order : {1, 2}
        1: ``-phi_{-1} / dt`` (the rate at ``t_k - dt/2``); 2: ``(phi_{-2} - 4 phi_{-1}) /
        (2 dt)`` (the rate at ``t_k``, error ``O(dt^2)``).

    Returns
    -------
    ndarray, shape (..., 3)
        Estimated body rate at ``t_k`` (rad/s, body axes of ``t_k``).
    """
    q_history = np.asarray(q_history, dtype=float)
    q_k = q_history[..., -1, :]
    phi_1 = relative_rotvec(q_k, q_history[..., -2, :])
    if order == 1:
        return -phi_1 / dt
    if order == 2:
        phi_2 = relative_rotvec(q_k, q_history[..., -3, :])
        return (phi_2 - 4.0 * phi_1) / (2.0 * dt)
    raise ValueError(f"order must be 1 or 2, got {order!r}")


class OsculatingFDLaw(SlewLaw):
    """Eq 1 with the body rate from backward differences of the attitude measurements.

    Parameters
    ----------
    cases : CaseBatch, Case or sequence of Case
        Uses ``qT``, ``wT``, ``duration``, ``sample_period``, inertia and bias; never ``w0``.
    order : {1, 2}, optional
        Order of the rate estimator (module docstring). Default 2.
    """

    name = "osculating-fd"
    uses_rate = False
    prior_samples = 2

    def __init__(self, cases, order=2):
        super().__init__(cases)
        if order not in (1, 2):
            raise ValueError(f"order must be 1 or 2, got {order!r}")
        self.order = int(order)
        self.prior_samples = self.order
        self._history = None  # the last `order` measurements, oldest first
        self._reference = None
        self._plan = None
        self._t_k = 0.0
        self.rate_estimate = None

    def options(self):
        return {"order": self.order}

    def update_times(self):
        return np.arange(self.cases.n_samples) * self.cases.sample_period

    def start(self, q_prior):
        self._history = np.asarray(q_prior, dtype=float)[:, -self.order:]

    def update(self, t, q_measured, w_measured=None):
        b = self.cases
        q_measured = np.asarray(q_measured, dtype=float)
        if self._history is None:  # not started by a simulator: the noise-free coasts
            self._history = _coasted_history(b, self.order)
        window = np.concatenate([self._history, q_measured[:, None]], axis=1)
        w_hat = rate_from_attitudes(window, b.sample_period, self.order)
        phi_T = relative_rotvec(q_measured, b.qT, self._reference)
        finite = np.all(np.isfinite(w_hat), axis=-1) & np.all(np.isfinite(phi_T), axis=-1)
        angle = np.linalg.norm(np.where(finite[:, None], phi_T, 0.0), axis=-1)
        singular = finite & (angle > DIVERGENCE_ANGLE)
        reasons = ["" if ok and not sing else
                   ("non-finite rotation vector or rate estimate" if not ok else
                    f"target rotation vector reached {np.degrees(a):.1f} deg (near 360 deg)")
                   for ok, sing, a in zip(finite, singular, angle)]
        healthy = (finite & ~singular)[:, None]
        w_hat = np.where(healthy, w_hat, 0.0)
        phi_T = np.where(healthy, phi_T, 0.0)
        self._plan = (w_hat, phi_T, rotvec_rate_from_rate(phi_T, b.wT))
        self._reference = phi_T
        self._history = window[:, 1:]
        self._t_k = float(t)
        self.rate_estimate = w_hat
        return reasons if any(reasons) else None

    def time_scale(self, t_start, t_end):
        # the held cubic's acceleration and jerk grow as span^-2 and span^-3 (span = T - t_k):
        # a fixed step must resolve the span, or its error shows under noisy estimates
        return self.cases.duration - t_start

    @property
    def state_feedback(self):
        """False: between measurements the torque follows the held cubic (time only)."""
        return False

    def command(self, t, q, w):
        return self.feedforward(t)

    def feedforward(self, times):
        b = self.cases
        s = np.asarray(times, dtype=float) - self._t_k
        extra = np.ndim(s)

        def expand(x):
            return x.reshape(x.shape[:1] + (1,) * extra + x.shape[1:])

        return frozen_cubic_command(s[None], b.duration - self._t_k,
                                    *(expand(x) for x in self._plan), expand(b.inertia),
                                    expand(b.momentum_bias))


def _coasted_history(cases, order):
    """q(-order dt), ..., q(-dt) of every case by torque-free backward coasts, (n, order, 4)."""
    from ..core.dynamics import propagate_torque_free

    out = []
    for c in cases.cases:
        q, w, rows = c.q0, c.w0, []
        for _ in range(order):
            q, w = propagate_torque_free(q, w, c.inertia, c.momentum_bias, -c.sample_period)
            rows.append(q)
        out.append(rows[::-1])
    return np.array(out)
