"""Failures recorded as results: one line that says what was raised and where to look.

A plug-in law that raises, a case of a sweep that fails: each becomes a row with a message
instead of a traceback (:func:`exception_text`), so that the other laws and cases keep their
results and the author of the failing code is told which file and line to open.
"""

from __future__ import annotations

import os
import sysconfig
import traceback

__all__ = ["exception_text"]

_LIBRARY_DIRS = tuple(os.path.normcase(os.path.realpath(p)) + os.sep for p in {
    sysconfig.get_paths()["stdlib"], sysconfig.get_paths()["platstdlib"]})
_NUMERIC_PACKAGES = ("numpy", "scipy", "casadi")


def _is_library_frame(filename):
    path = os.path.normcase(os.path.realpath(filename))
    if path.startswith(_LIBRARY_DIRS) and "site-packages" not in path:
        return True
    parts = path.split(os.sep)
    return any(p in parts for p in _NUMERIC_PACKAGES)


def exception_text(exc: BaseException) -> str:
    """``"Type: message (file, line N, in function)"``: a failure recorded as a result.

    The frame named is the innermost one outside the standard library and the numeric
    libraries (numpy, scipy, casadi): an ``IndexError`` raised inside numpy for a law's bad
    index names the law's line, not numpy's.

    Parameters
    ----------
    exc : BaseException
        The exception (with its traceback, if it was raised).

    Returns
    -------
    str
    """
    text = f"{type(exc).__name__}: {exc}"
    frames = traceback.extract_tb(exc.__traceback__)
    if frames:
        own = [f for f in frames if not _is_library_frame(f.filename)]
        last = (own or frames)[-1]
        text += f" ({os.path.basename(last.filename)}, line {last.lineno}, in {last.name})"
    return text
