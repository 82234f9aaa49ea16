"""Interpolation polynomials of the rotation vector: 4-point Lagrange and 2-point osculating.

All bases are scalar cubics; a vector trajectory is a linear combination of vector control
values with these scalar weights (Eqs 8-10 and 34-36). Every function is vectorised: time
arguments may be arrays and the returned arrays have the broadcast shape.

Two forms of the 4-point Lagrange basis are provided:

* :func:`lagrange_basis` -- the "hat" form, Eqs 11-22, in absolute time t on the grid
  -dt, 0, T, T + dt. Eq 20 is misprinted in the paper: the correct second derivative of
  p0 is ``2 (3t - 2T)/(T dt (T + dt))`` (docs/errata.md).
* :func:`lagrange_tilde_basis` -- the "tilde" form, Eqs 30-48 (backward/forward differences as
  pseudo-derivatives). The paper writes it in tau = t/dt and lambda = dt/T; here it is written
  in s = t/T = tau lambda and lambda, which is algebraically identical but stays finite as
  dt -> 0 at fixed s, where it becomes the 2-point osculating (Hermite) basis. Eq 44 is
  misprinted: ``r~T' = -lambda (1 + 2 tau - 2 tau lambda - 3 tau^2 lambda)/((1+lambda)(1+2 lambda))``.

Both errata were found by differentiating Eqs 11-14 symbolically (tests/test_polynomials.py
checks every formula against sympy and finite differences).
"""

from __future__ import annotations

import numpy as np

__all__ = ["lagrange_basis", "lagrange_tilde_basis", "hermite_basis"]


def lagrange_basis(t, T, dt):
    """4-point Lagrange basis through t = -dt, 0, T, T + dt (Eqs 11-22, Eq 20 corrected).

    Parameters
    ----------
    t : array_like
        Time since the current measurement (s).
    T : float
        Remaining time to the end of the slew (s), ``T > 0``.
    dt : float
        Sample period (s), ``dt > 0``.

    Returns
    -------
    value, first, second : ndarray, shape (4,) + shape(t)
        The basis ``[p_minus, p_0, p_T, p_plus]`` and its first and second time derivatives.
    """
    t = np.asarray(t, dtype=float)
    d_minus = dt * (T + dt) * (T + 2 * dt)
    d_0 = T * dt * (T + dt)
    value = np.stack([
        -t * (t - T) * (t - T - dt) / d_minus,  # Eq 11
        (t - T) * (t - T - dt) * (t + dt) / d_0,  # Eq 12
        -t * (t + dt) * (t - T - dt) / d_0,  # Eq 13
        t * (t - T) * (t + dt) / d_minus,  # Eq 14
    ])
    first = np.stack([
        -(3 * t**2 - 4 * T * t + T**2 - dt * (2 * t - T)) / d_minus,  # Eq 15
        (3 * t**2 + T**2 - dt**2 - T * (4 * t + dt)) / d_0,  # Eq 16
        -(3 * t**2 - T * (2 * t + dt) - dt**2) / d_0,  # Eq 17
        (t * (3 * t + 2 * dt) - T * (2 * t + dt)) / d_minus,  # Eq 18
    ])
    second = np.stack([
        -2 * (3 * t - 2 * T - dt) / d_minus,  # Eq 19
        2 * (3 * t - 2 * T) / d_0,  # Eq 20 corrected (paper: 3t - T)
        -2 * (3 * t - T) / d_0,  # Eq 21
        2 * (3 * t - T + dt) / d_minus,  # Eq 22
    ])
    return value, first, second


def lagrange_tilde_basis(t, T, dt):
    """4-point Lagrange basis in pseudo-derivative form (Eqs 30-48, Eq 44 corrected).

    The interpolant is ``phi0 p~0 + dphi0 r~0 + phiT p~T + dphiT r~T`` with the backward and
    forward differences ``dphi0 = (phi0 - phi_minus)/dt`` and ``dphiT = (phi_plus - phiT)/dt``
    (Eqs 28-29, 34).

    Parameters
    ----------
    t : array_like
        Time since the current measurement (s).
    T : float
        Remaining time to the end of the slew (s), ``T > 0``.
    dt : float
        Sample period (s), ``dt >= 0``; ``dt = 0`` gives the osculating (Hermite) basis.

    Returns
    -------
    value, first, second : ndarray, shape (4,) + shape(t)
        ``[p~0, r~0, p~T, r~T]`` and their first and second time derivatives.
    """
    s = np.asarray(t, dtype=float) / T
    lam = dt / T
    den = (1 + lam) * (1 + 2 * lam)
    value = np.stack([
        (1 - s) * (1 + lam - s) * (1 + 2 * lam + 2 * s) / den,  # Eq 37
        s * (1 - s) * (1 + lam - s) / den * T,  # Eq 38
        s * (s + lam) * (3 + 2 * lam - 2 * s) / den,  # Eq 39
        -s * (s + lam) * (1 - s) / den * T,  # Eq 40
    ])
    dp = (3 * lam + 6 * s + 2 * lam**2 - 6 * s**2) / den / T  # Eqs 41, 43
    first = np.stack([
        -dp,
        (1 + lam - 4 * s - 2 * s * lam + 3 * s**2) / den,  # Eq 42
        dp,
        -(lam + 2 * s - 2 * s * lam - 3 * s**2) / den,  # Eq 44 corrected
    ])
    ddp = 6 * (1 - 2 * s) / den / T**2  # Eqs 45, 47
    second = np.stack([
        -ddp,
        -2 * (2 + lam - 3 * s) / den / T,  # Eq 46
        ddp,
        -2 * (1 - lam - 3 * s) / den / T,  # Eq 48
    ])
    return value, first, second


def hermite_basis(t, T):
    """2-point osculating (cubic Hermite) basis on [0, T].

    The interpolant is ``phi0 h00 + phidot0 h10 + phiT h01 + phidotT h11``.

    Parameters
    ----------
    t : float or array_like
        Time(s) from the start of the interval (s).
    T : float
        Interval length (s).

    Returns
    -------
    value, first, second : ndarray, shape (4,) + shape(t)
        ``[h00, h10, h01, h11]`` and their first and second time derivatives.
    """
    s = np.asarray(t, dtype=float) / T
    value = np.stack([
        (1 - s) ** 2 * (1 + 2 * s),
        s * (1 - s) ** 2 * T,
        s**2 * (3 - 2 * s),
        -(s**2) * (1 - s) * T,
    ])
    first = np.stack([
        -6 * s * (1 - s) / T,
        (1 - s) * (1 - 3 * s),
        6 * s * (1 - s) / T,
        s * (3 * s - 2),
    ])
    second = np.stack([
        (12 * s - 6) / T**2,
        (6 * s - 4) / T,
        (6 - 12 * s) / T**2,
        (6 * s - 2) / T,
    ])
    return value, first, second
