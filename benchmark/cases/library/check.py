"""Checking the library: the generator still reproduces every value of the committed case files
(``python -m benchmark.cases.library check``; no solve)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from .definition import LIBRARY_DIR
from .generate import case_files

__all__ = ["CHECK_RTOL", "FieldChange", "MISSING", "compare_case_files", "check_library",
           "count_byte_identical"]

#: Relative tolerance of :func:`check_library` on every float of a case file, against the
#: largest magnitude in the float's own field (see :func:`compare_case_files`).
CHECK_RTOL = 1e-12


@dataclasses.dataclass(frozen=True)
class FieldChange:
    """A value of a committed case file that the generator no longer reproduces.

    Attributes
    ----------
    file : str
        Case file name (``lib-agile-01.toml``).
    field : str
        Dotted path in the TOML document, with the index of an array element
        (``slew.qT[2]``); ``""`` for the whole file (missing).
    committed, regenerated
        The parsed values (``MISSING`` where one side has no such field or file).
    """

    file: str
    field: str
    committed: object
    regenerated: object

    def __str__(self):
        where = f"{self.file}: {self.field}" if self.field else self.file
        return (f"{where}: committed {_value_text(self.committed)}, regenerated "
                f"{_value_text(self.regenerated)}")


class _Missing:
    def __repr__(self):
        return "(missing)"


#: Stands for the absent side of a :class:`FieldChange`.
MISSING = _Missing()


def _value_text(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


def _max_abs(value):
    """Largest magnitude among the floats (and ints) of a value, lists searched through."""
    if isinstance(value, list):
        return max((_max_abs(v) for v in value), default=0.0)
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return abs(float(value)) if math.isfinite(value) else 0.0
    return 0.0


def compare_case_files(committed, regenerated, rtol=CHECK_RTOL, file="") -> list[FieldChange]:
    """The fields whose values differ between two case-file documents.

    Strings, booleans and integers must be equal, and both documents must hold the same keys
    with the same types (an integer where the other side has a float is a change). Floats must
    agree to ``rtol`` times the largest magnitude of their *field* (``slew.qT[k]`` against
    ``max |qT|``; a scalar against itself): ``|a - b| <= rtol * max(|a|, |b|, max|field|)``,
    NaN equal to NaN, infinities only to themselves. Only a field whose every element is zero
    is held to exact zeros (0.0 and -0.0 are equal).

    Why this tolerance: every float of a library case file is a short chain of numpy/scipy
    arithmetic on the seeded draws (normalisations, quaternion products, sin/cos of the slew
    angle, degrees). Each step may round differently from one numpy/scipy build to the next
    (SIMD or FMA kernels, libm): a few ulps of the operands, and the operands of a vector
    component are the whole vector (a quaternion product mixes all four components), so the
    error scales with the field's magnitude, not the component's (a measured example: a unit
    quaternion's component 0.0063 moved by 5.6e-17, 9e-15 of itself, a quarter ulp of 1).
    With machine epsilon 2.2e-16 and a few dozen such steps the spread is ~1e-14 at most
    (measured between the build that wrote the library and numpy 2.4.6 / scipy 1.17.1: 39
    floats of 15 files moved, the largest by 4.5e-16 of its field, two ulps); 1e-12, some
    4500 ulps, leaves a wide margin and is also the resolution at which :attr:`Case.sha256`
    rounds values (12 significant digits). A real change of the generator (another draw,
    another formula, a moment rounded to 0.1 kg m^2 differently) moves a value by far more.

    Parameters
    ----------
    committed, regenerated : dict
        Parsed TOML documents (or the TOML texts).
    rtol : float
        Relative tolerance on floats (default :data:`CHECK_RTOL`).
    file : str
        Name carried into the returned changes.

    Returns
    -------
    list of FieldChange
        One per moved field (array elements separately), in document order; empty when the
        documents agree.
    """
    from ..toml_reader import tomllib

    if isinstance(committed, str):
        committed = tomllib.loads(committed)
    if isinstance(regenerated, str):
        regenerated = tomllib.loads(regenerated)
    out = []

    def kind(v):
        return bool if isinstance(v, bool) else type(v)

    def walk(path, a, b, scale):
        if kind(a) is not kind(b):
            out.append(FieldChange(file, path, a, b))
        elif isinstance(a, dict):
            for key in list(a) + [k for k in b if k not in a]:
                sub = f"{path}.{key}" if path else key
                if key not in b or key not in a:
                    out.append(FieldChange(file, sub, a.get(key, MISSING), b.get(key, MISSING)))
                else:
                    walk(sub, a[key], b[key], None)
        elif isinstance(a, list):
            if len(a) != len(b):
                out.append(FieldChange(file, path, a, b))
                return
            scale = _max_abs(a) if scale is None else scale
            for i, (x, y) in enumerate(zip(a, b)):
                walk(f"{path}[{i}]", x, y, scale)
        elif isinstance(a, float):
            if math.isnan(a) or math.isnan(b):
                same = math.isnan(a) and math.isnan(b)
            elif math.isinf(a) or math.isinf(b):
                same = a == b
            else:
                same = abs(a - b) <= rtol * max(abs(a), abs(b), scale or 0.0)
            if not same:
                out.append(FieldChange(file, path, a, b))
        elif a != b:  # str, int, bool, dates: exactly
            out.append(FieldChange(file, path, a, b))

    walk("", committed, regenerated, None)
    return out


def check_library(directory=None, rtol=CHECK_RTOL) -> dict:
    """Case files whose values the generator no longer reproduces (no solve).

    Each committed case file is parsed and compared field by field with the generator's
    (:func:`compare_case_files`): strings and integers exactly, floats to ``rtol`` relative.
    Bytes are not compared: the last digit of a float written with ``repr`` depends on the
    rounding of the numpy/scipy build that generated it, and the committed files (whose hashes
    the reference table and the leaderboard record) are never rewritten to follow a build.

    Parameters
    ----------
    directory : path, optional
        Default :data:`LIBRARY_DIR`.
    rtol : float
        Relative tolerance on floats (default :data:`CHECK_RTOL`).

    Returns
    -------
    dict
        File name -> list of :class:`FieldChange` (a missing or unreadable file: one change
        with field ``""``), only for the files that moved; empty when the library is
        reproduced.
    """
    from ..toml_reader import tomllib

    directory = Path(directory or LIBRARY_DIR)
    bad = {}
    for name, data in case_files().items():
        path = directory / name
        regenerated = tomllib.loads(data.decode("utf-8"))
        if not path.is_file():
            bad[name] = [FieldChange(name, "", MISSING, "(the generator writes it)")]
            continue
        try:
            committed = tomllib.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            bad[name] = [FieldChange(name, "", f"unreadable: {exc}", "(a case file)")]
            continue
        changes = compare_case_files(committed, regenerated, rtol, file=name)
        if changes:
            bad[name] = changes
    return bad


def count_byte_identical(directory=None) -> int:
    """How many of the generated case files equal the committed bytes (for the report)."""
    directory = Path(directory or LIBRARY_DIR)
    return sum((directory / name).is_file() and (directory / name).read_bytes() == data
               for name, data in case_files().items())
