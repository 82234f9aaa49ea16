"""When a law has done the slew: the completion rule of every ranking.

A gap alone can be won by doing nothing: a law that misses the target spends less torque than
the optimum (a negative gap), and a law that applies no torque at all has the best gap there
is, -100 %. A ranking therefore counts a law's cost only where the law **completed** the case:
it arrived at the target attitude with the target rate, to the same stated tolerances for
every law.

The tolerances (:data:`ATTITUDE_TOLERANCE_DEG`, :data:`RATE_TOLERANCE_DEG_S`) are those of a
slew that hands over to fine pointing: the attitude within 0.1 deg of qT at T (360 arcsec,
inside the capture range of a star-tracker-based fine-pointing loop and two orders of
magnitude above the attitude-only laws' discretisation error), and the body rate within
0.1 deg/s of wT at T (the drift that keeps the attitude within 0.1 deg over one second,
the sample period of the library's cases). Both are absolute and the same for every case:
a relative tolerance would let a law miss large slews by more.
"""

from __future__ import annotations

import math

__all__ = ["ATTITUDE_TOLERANCE_DEG", "RATE_TOLERANCE_DEG_S", "completed", "completion_rule"]

#: Largest eigen-angle between q(T) and qT of a completed slew (deg).
ATTITUDE_TOLERANCE_DEG = 0.1
#: Largest |w(T) - wT| of a completed slew (deg/s, body axes).
RATE_TOLERANCE_DEG_S = 0.1


def completed(status, err_T_deg, rate_err_T_deg_s):
    """Whether a run completed its slew (status ok and both terminal errors within tolerance).

    Parameters
    ----------
    status : str
        The run's status (only ``"ok"`` can complete).
    err_T_deg : float or None
        Eigen-angle between q(T) and qT (deg).
    rate_err_T_deg_s : float or None
        ``|w(T) - wT|`` (deg/s).

    Returns
    -------
    bool
    """
    if status != "ok":
        return False
    values = (err_T_deg, rate_err_T_deg_s)
    if any(v is None or not math.isfinite(v) for v in values):
        return False
    return err_T_deg <= ATTITUDE_TOLERANCE_DEG and rate_err_T_deg_s <= RATE_TOLERANCE_DEG_S


def completion_rule() -> dict:
    """The rule as recorded in result files.

    Returns
    -------
    dict
        ``attitude_tolerance_deg`` and ``rate_tolerance_deg_s``.
    """
    return {"attitude_tolerance_deg": ATTITUDE_TOLERANCE_DEG,
            "rate_tolerance_deg_s": RATE_TOLERANCE_DEG_S}
