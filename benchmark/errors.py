"""Errors in user input (case files, command-line arguments) reported without a traceback.

The command line catches :class:`InputError`, prints ``error: <str(e)>`` to stderr and exits
with status 2. Everything else that goes wrong is a bug and keeps its traceback.
"""

from __future__ import annotations

import os

from solvers.core.errors import exception_text

__all__ = ["InputError", "exception_text"]


class InputError(Exception):
    """Invalid user input, located by file and dotted field name.

    Parameters
    ----------
    message : str
        What is wrong, in the user's terms (e.g. ``"quaternion norm 0.52 is not within 1e-3
        of 1"``).
    path : str or os.PathLike, optional
        The file the input came from, as the user named it; ``None`` if not from a file.
    field : str, optional
        Dotted key of the offending value, e.g. ``"slew.q0"``; ``None`` for the whole input.

    Attributes
    ----------
    message, path, field
        As given; ``path`` is kept as passed (``str`` or ``Path``).

    Notes
    -----
    ``str(e)`` joins the parts that are present with ``": "``::

        cases/x.toml: slew.q0: quaternion norm 0.52 is not within 1e-3 of 1

    Instances pickle (they may cross process boundaries in parallel runs).

    Examples
    --------
    >>> str(InputError("missing required key", path="cases/x.toml", field="slew.q0"))
    'cases/x.toml: slew.q0: missing required key'
    """

    def __init__(self, message: str, *, path: str | os.PathLike | None = None,
                 field: str | None = None):
        super().__init__(message)
        self.message = str(message)
        self.path = path
        self.field = field

    def __str__(self) -> str:
        parts = []
        if self.path is not None:
            parts.append(os.fspath(self.path))
        if self.field:
            parts.append(self.field)
        parts.append(self.message)
        return ": ".join(parts)

    def __repr__(self) -> str:
        return (f"InputError({self.message!r}, path={self.path!r}, field={self.field!r})")

    def __reduce__(self):
        return (_rebuild, (self.message, self.path, self.field))

    def with_path(self, path) -> "InputError":
        """The same error located in ``path`` (when it has no path yet); for re-raising."""
        if self.path is not None:
            return self
        return InputError(self.message, path=path, field=self.field)


def _rebuild(message, path, field):
    return InputError(message, path=path, field=field)
