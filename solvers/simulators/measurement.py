"""The star tracker: attitude measurements ``q_meas = q (x) exp(n)``, ``n ~ N(0, sigma^2 I3)``
per body axis, and the order in which a run draws its noise.

Conventions: quaternions ``[x, y, z, w]`` inertial to body; rates, accelerations and torques in
body axes; SI units and radians internally. Public metrics are in degrees, as in the paper.
"""

from __future__ import annotations

import numpy as np

from ..core.attitude import quat_from_rotvec, quat_multiply, quat_normalize

__all__ = ["ARCSEC", "measure_attitude", "MeasurementNoise"]

#: One arcsecond in radians (the unit of ``SimulationOptions.noise_arcsec``).
ARCSEC = np.pi / (180.0 * 3600.0)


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


class MeasurementNoise:
    """The measurement-noise sequence of a run: one generator for all cases, or one per case.

    Draw order, from each generator: one 3-vector (rad, body axes) per measurement, in the
    order the loop measures. With one generator (``seeds`` None) every case of the batch sees
    the same sequence, that of the reference simulator for ``seed``; with ``seeds`` each case
    has its own, so many noise draws of one case run as one batch.

    Parameters
    ----------
    sigma : float
        Standard deviation per body axis (rad); 0 or less: exact measurements.
    seed : int
        Seed of the one generator (used when ``seeds`` is None).
    seeds : sequence of int or None
        One seed per case.
    n : int
        Cases in the batch.

    Raises
    ------
    ValueError
        ``seeds`` of another length than ``n``.
    """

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
        """Measured attitudes ``q (x) exp(n)`` of the batch (``q`` itself without noise).

        Parameters
        ----------
        q : ndarray, shape (n, 4)
            True attitudes ``[x, y, z, w]``, inertial to body.

        Returns
        -------
        ndarray, shape (n, 4)
            Measured unit attitudes (the same array when there is no noise).
        """
        if self.rngs is None:
            return q
        if len(self.rngs) == 1:
            noise = np.broadcast_to(
                quat_from_rotvec(self.rngs[0].normal(0.0, self.sigma, size=3)), (self.n, 4))
        else:
            noise = quat_from_rotvec(np.stack([r.normal(0.0, self.sigma, size=3)
                                               for r in self.rngs]))
        return quat_normalize(quat_multiply(q, noise))

