"""What every benchmark of :mod:`benchmark.perf` shares: its result line and the exponent fit."""

from __future__ import annotations

import numpy as np

__all__ = ["result_line", "fit_exponent"]


def result_line(name, ratio, baseline, candidate, diff, note=""):
    """The printed line of one target: the ratio, both wall times, the largest difference.

    Parameters
    ----------
    name : str
    ratio : float
        Baseline over candidate time.
    baseline, candidate : float
        Wall times, s.
    diff : float
        Largest relative difference of their answers.
    note : str

    Returns
    -------
    str
    """
    text = (f"{name}: ratio={ratio:.1f} (baseline {baseline:.3g}s, candidate {candidate:.3g}s, "
            f"max rel diff {diff:.2e})")
    return text + (f" [{note}]" if note else "")


def fit_exponent(x, y) -> float:
    """The exponent p of a least-squares fit y ~ x**p (a line in log-log).

    Parameters
    ----------
    x, y : sequence of float

    Returns
    -------
    float
    """
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])
