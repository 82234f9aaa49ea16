"""Analytic scaled sensitivities of the interpolated rotation-vector acceleration (Eqs 60-62).

At measurement k the lagrange law interpolates the rotation vector (relative to measurement k,
so phi_{k|k} = 0) with the 4-point cubic of Eq 56,

    phi^(t) = dphi_{k|k} r~0(t) + phi_{k|N} p~T(t) + dphi_{k|N} r~T(t),

whose basis is built on the *remaining* span ``T_k = T - k dt`` (the paper writes it T). Only the
first sample period is flown, ``t = tau dt``, ``tau`` in [0, 1], and ``lambda = dt / T_k`` grows
from ``dt / T`` at k = 0 to 1 at the last measurement before the end. The acceleration is linear
in the control values, so its partial derivatives are the second derivatives of the basis
(Eqs 46-48), and the paper's scaled sensitivities are

* Eq 60  ``S_r(k|k) = max_tau |r~0''| T_k``       (initial slope, backward difference),
* Eq 61  ``S_p(k|N) = max_tau |p~T''| T_k^2 / 2`` (overall displacement to the target),
* Eq 62  ``S_r(k|N) = max_tau |r~T''| T_k``       (final slope, forward difference).

In closed form, with ``D = (1 + lambda)(1 + 2 lambda)`` and every basis second derivative affine
in tau (so the maximum of its modulus is at tau = 0 or tau = 1)::

    S_r(k|k) = 2 max(|2 + lambda|, |2 - 2 lambda|) / D = 2 (2 + lambda) / D
    S_p(k|N) = 3 max(1, |1 - 2 lambda|) / D          = 3 / D
    S_r(k|N) = 2 max(|1 - lambda|, |1 - 4 lambda|) / D

Interpretation of the scaling ("constant acceleration trajectory", the paper's reference). The
factors T_k and T_k^2/2 are exactly the sensitivities of a trajectory of *constant*
acceleration ``a`` over the remaining span that is required to pass through one control point:
reaching a displacement Phi in T_k from rest needs ``a = 2 Phi / T_k^2`` (so
``da/dPhi * T_k^2/2 = 1``); changing the slope by delta over T_k needs ``a = delta / T_k`` (so
``da/ddelta * T_k = 1``). A scaled sensitivity S is therefore "S times that of a constant
acceleration trajectory", and the paper's claim "no more than four times larger" reads
``max_lambda S <= 4``. It holds: the supremum is ``S_r(k|k) -> 4`` as ``lambda -> 0`` (the
osculating limit), S_p <= 3 and S_r(k|N) <= 2.

The claim that every sensitivity decreases "as the maneuver progresses" (lambda grows) holds for
S_r(k|k) and S_p(k|N) but *not* for S_r(k|N): it falls to 10/21 at lambda = 2/5 (where the
maximum switches from tau = 0 to tau = 1) and rises again to 1 at lambda = 1.

numpy only; the formulas are checked against finite differences of a cubic fitted through the
four points in tests/test_sensitivity.py, independently of Eqs 45-48.
"""

from __future__ import annotations

import numpy as np

from .polynomials import lagrange_tilde_basis

__all__ = ["scaled_sensitivities", "scaled_sensitivities_numeric", "sensitivity_table",
           "SENSITIVITY_NAMES"]

SENSITIVITY_NAMES = ("S_r_kk", "S_p_kN", "S_r_kN")


def scaled_sensitivities(lam):
    """Closed-form scaled sensitivities (Eqs 60-62) at ``lambda = dt / T_k``.

    Parameters
    ----------
    lam : array_like
        Ratio of the sample period to the remaining span, ``0 <= lambda <= 1``.

    Returns
    -------
    dict of ndarray
        ``S_r_kk``, ``S_p_kN``, ``S_r_kN`` with the shape of ``lam`` (dimensionless; 1 is the
        sensitivity of a constant-acceleration trajectory through the same control point).
    """
    lam = np.asarray(lam, dtype=float)
    if np.any(lam < 0) or np.any(lam > 1) or not np.all(np.isfinite(lam)):
        raise ValueError("lambda = dt / T_k must lie in [0, 1]")
    den = (1 + lam) * (1 + 2 * lam)
    return {
        "S_r_kk": 2 * np.maximum(np.abs(2 + lam), np.abs(2 - 2 * lam)) / den,  # Eq 60
        "S_p_kN": 3 * np.maximum(1.0, np.abs(1 - 2 * lam)) / den,  # Eq 61
        "S_r_kN": 2 * np.maximum(np.abs(1 - lam), np.abs(1 - 4 * lam)) / den,  # Eq 62
    }


def scaled_sensitivities_numeric(lam, T=1.0, n_tau=2001):
    """The same maxima taken numerically over a tau grid from :func:`lagrange_tilde_basis`.

    ``lam = 0`` uses the osculating limit of the basis. Returns a dict like
    :func:`scaled_sensitivities` (scalar ``lam`` only).

    Parameters
    ----------
    lam : float
        ``lambda = dt / T_k`` in [0, 1].
    T : float
        Remaining span ``T_k`` (s); the scaled values do not depend on it.
    n_tau : int
        Points of the tau grid on [0, 1].

    Returns
    -------
    dict
        ``{"S_r_kk", "S_p_kN", "S_r_kN"}`` as floats.
    """
    lam = float(lam)
    dt = lam * T
    tau = np.linspace(0.0, 1.0, n_tau)
    t = tau * dt if dt > 0 else np.zeros(1)
    _, _, second = lagrange_tilde_basis(t, T, dt)
    return {
        "S_r_kk": float(np.max(np.abs(second[1]))) * T,
        "S_p_kN": float(np.max(np.abs(second[2]))) * T**2 / 2,
        "S_r_kN": float(np.max(np.abs(second[3]))) * T,
    }


def sensitivity_table(lams=None):
    """Rows ``{lambda, S_r_kk, S_p_kN, S_r_kN}`` on a lambda grid (default 0, 0.05, ..., 1).

    Parameters
    ----------
    lams : array_like, optional
        Values of lambda in [0, 1].

    Returns
    -------
    list of dict
        One row per lambda, keys ``lambda`` and :data:`SENSITIVITY_NAMES`.
    """
    lams = np.linspace(0.0, 1.0, 21) if lams is None else np.asarray(lams, dtype=float)
    s = scaled_sensitivities(lams)
    return [{"lambda": float(l), **{k: float(s[k][i]) for k in SENSITIVITY_NAMES}}
            for i, l in enumerate(lams)]
