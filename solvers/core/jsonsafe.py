"""JSON-safe conversion of result data (numpy scalars and arrays, non-finite floats)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["json_safe"]


def json_safe(value):
    """Recursively convert numpy types to Python ones and non-finite floats to ``None``
    (results files never contain NaN or Infinity).

    Parameters
    ----------
    value : object
        Nested dicts, lists, tuples, numpy arrays and scalars, Python scalars.

    Returns
    -------
    object
        The same structure with dict keys as str, arrays and tuples as lists, numpy scalars as
        Python ones and NaN or infinite floats as ``None``; other objects unchanged.
    """
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value
