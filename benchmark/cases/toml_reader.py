"""Strict reading of the project's TOML inputs (case files and sweep specs): parse a file, check
its values' types and keys, and say what is wrong as an :class:`~benchmark.errors.InputError`
naming the file and the dotted key."""

from __future__ import annotations

import math
import re

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from solvers.core.names import unknown_name_message

from ..errors import InputError

__all__ = ["tomllib", "read_toml", "TomlReader", "toml_kind"]


def read_toml(path, what="case file") -> dict:
    """Parse a TOML file; unreadable, non-UTF-8 or malformed input is an :class:`InputError`
    naming ``path`` (with line and column for a syntax error). ``what`` names the kind of file
    in the message ("case file", "sweep spec")."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror or exc}", path=path) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", path=path) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(_toml_message(exc), path=path) from None


def _toml_message(exc: Exception) -> str:
    """``'invalid TOML at line 3, column 9: Invalid value'`` from tomllib's message."""
    text = str(exc)
    m = re.match(r"^(.*?)\s*\(at line (\d+), column (\d+)\)\s*$", text, re.S)
    if m:
        return f"invalid TOML at line {m.group(2)}, column {m.group(3)}: {m.group(1)}"
    m = re.match(r"^(.*?)\s*\(at end of document\)\s*$", text, re.S)
    if m:
        return f"invalid TOML at end of document: {m.group(1)}"
    return f"invalid TOML: {text}"


class TomlReader:
    """Checks parsed TOML values (``tomllib`` output) for one file; errors carry the file.

    The one reader of the project's TOML inputs: case files (:func:`case_from_dict`) and sweep
    specs (:mod:`benchmark.sweep.spec`) subclass it, so a wrong type, an unknown key or a
    missing one reads the same in both.

    Parameters
    ----------
    path : str or os.PathLike or None
        The file, for the messages.
    what : str
        The kind of file ("case file", "sweep spec"), for a top level that is not a table.
    """

    def __init__(self, path, what="case file"):
        self.path = path
        self.what = what

    def error(self, field, message) -> InputError:
        return InputError(message, path=self.path, field=field)

    # -------------------------------------------------------------- structure
    def table(self, data, field, allowed, what="key") -> dict:
        """``data`` if it is a table with keys from ``allowed`` (a dict key -> required, or a
        sequence of optional keys); unknown keys get the nearest valid one suggested."""
        if not isinstance(data, dict):
            raise self.error(field or None, f"{field or self.what} must be a table, got "
                                            f"{toml_kind(data)}")
        prefix = f"{field}." if field else ""
        for key in data:
            if key not in allowed:
                raise self.error(prefix + str(key), unknown_name_message(str(key), allowed, what))
        required = allowed.items() if isinstance(allowed, dict) else ()
        for key, needed in required:
            if needed and key not in data:
                kind = "table" if key in ("body", "slew") and not field else "key"
                raise self.error(prefix + key, f"missing required {kind}")
        return data

    # -------------------------------------------------------------- values
    def string(self, value, field) -> str:
        if not isinstance(value, str):
            raise self.error(field, f"expected a string, got {toml_kind(value)}")
        return value

    def boolean(self, value, field) -> bool:
        if not isinstance(value, bool):
            raise self.error(field, f"expected true or false, got {toml_kind(value)}")
        return value

    def integer(self, value, field, minimum=0) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(field, f"expected an integer, got {toml_kind(value)}")
        if value < minimum:
            raise self.error(field, f"must be >= {minimum}, got {value}")
        return value

    def number(self, value, field, check=None, what="a number") -> float:
        """A float from a TOML integer or float (booleans are not numbers).

        ``check``: ``None`` (anything, for case data whose rules are :meth:`Case.build`'s),
        ``"finite"``, ``"positive"`` or ``"nonnegative"`` (both finite too).
        """
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(field, f"expected {what}, got {toml_kind(value)}")
        try:
            x = float(value)
        except OverflowError:
            raise self.error(field, f"{value} is too large for a float") from None
        if check is None:
            return x
        if not math.isfinite(x):
            bad = "NaN" if math.isnan(x) else ("infinity" if x > 0 else "-infinity")
            raise self.error(field, f"{bad} is not allowed; values must be finite")
        if check == "positive" and not x > 0:
            raise self.error(field, f"must be positive, got {x:g}")
        if check == "nonnegative" and not x >= 0:
            raise self.error(field, f"must be >= 0, got {x:g}")
        return x

    def pair(self, value, field, check="finite"):
        if not isinstance(value, list) or len(value) != 2:
            raise self.error(field, f"expected [lo, hi] (an array of 2 numbers), got "
                                    f"{toml_kind(value)}")
        return tuple(self.number(v, f"{field}[{i}]", check) for i, v in enumerate(value))


def toml_kind(value) -> str:
    """The TOML name of a parsed value's type, for messages."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a float"
    if isinstance(value, str):
        return f"a string ({value!r})" if len(value) <= 40 else "a string"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return f"a {type(value).__name__.replace('_', '-')}"  # date, time, datetime
