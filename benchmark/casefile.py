"""Case files: TOML in, validated :class:`solvers.core.case.Case` out, and back.

A case file holds one slew. The schema (every key below, nothing else)::

    name = "paper-3"                      # letters, digits, '-', '_'
    description = "Agile slew, asymmetric body"   # optional, default ""
    source = "Tanygin, Examples, case 3"  # optional, default "": where the numbers come from
    [body]
    inertia = [4500.0, 2500.0, 1500.0]    # kg m^2: principal moments, or a 3x3 matrix
    momentum_bias = [0.0, 0.0, 0.0]       # N m s, body axes; optional, default zero
    allow_unphysical_inertia = false      # optional: accept moments violating the triangle
                                          # inequality (paper case 3 has them)
    [slew]
    duration = 180.0                      # s
    sample_period = 1.0                   # s; duration must be a whole multiple
    q0 = [0.0, 0.0, 1.0, 0.0]             # [x, y, z, w], inertial to body
    w0 = [5.55, 0.0, 0.055]               # deg/s, body axes
    qT = [-0.3829, -0.6621, 0.4139, 0.4936]
    qT_next = [-0.3923, -0.7095, 0.3784, 0.4468]  # attitude at T + sample_period ...
    # wT = [0.0, 0.0, 0.0]                # ... or the target rate in deg/s: exactly one of two

Conventions: quaternions ``[x, y, z, w]``, scalar last, rotation from the inertial frame to the
body frame (NOTES section 2); rates are body rates in **deg/s in the file** and rad/s in the
:class:`~solvers.core.case.Case`. The target rate is given either as ``qT_next``, the attitude one
sample period after T reached by a torque-free coast (as in the paper), or as ``wT``; the case
derives the other (NOTES section 4).

Validation is strict and every failure is an :class:`~benchmark.errors.InputError` naming the
file and the dotted field (``slew.q0``), so the command line can report it in one line. Checks:
TOML syntax (line and column); unknown keys (with the nearest valid key suggested); missing
keys; types and shapes (integers are accepted where floats are expected, booleans are not
numbers); NaN and infinity; quaternions zero or with norm not within 1e-3 of 1 (those within are
normalised); inertia not symmetric, not positive definite, or with principal moments violating
the triangle inequality (unless ``body.allow_unphysical_inertia = true``); non-positive duration or sample period; duration not a whole multiple
of the sample period; both or neither of ``qT_next`` and ``wT``; names that are not
``[A-Za-z0-9_-]+``; and boundary data for which no torque-free motion reaches ``qT_next``.
"""

from __future__ import annotations

import difflib
import itertools
import math
import os
import re
from pathlib import Path

import numpy as np

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from solvers.core.attitude import quat_normalize
from solvers.core.case import Case

from .errors import InputError

__all__ = [
    "load_case",
    "read_toml",
    "case_from_dict",
    "resolve_case",
    "dump_case",
    "builtin_case_names",
    "canonical_unit_quaternion",
    "QUATERNION_NORM_TOLERANCE",
]

#: A quaternion in a case file must have ``|norm - 1| <= QUATERNION_NORM_TOLERANCE``.
QUATERNION_NORM_TOLERANCE = 1e-3
_SYMMETRY_RTOL = 1e-9  # |I - I^T| <= rtol * max|I|; within it the matrix is symmetrised
_TRIANGLE_RTOL = 1e-9  # I_i <= I_j + I_k + rtol * (I_1 + I_2 + I_3)
_MULTIPLE_RTOL = 1e-9  # |T - N dt| <= rtol * T
_NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")

_REPO = Path(__file__).resolve().parent.parent
_BUILTIN_DIR = _REPO / "cases"

# Key -> required?  Order is the order of the schema (and of dump_case).
_TOP_KEYS = {"name": True, "description": False, "source": False, "body": True, "slew": True}
# largest momentum bias per unit of the smallest principal moment (rad/s) accepted
_MAX_BIAS_RATE = 1.0
_BODY_KEYS = {"inertia": True, "momentum_bias": False, "allow_unphysical_inertia": False}
_SLEW_KEYS = {
    "duration": True,
    "sample_period": True,
    "q0": True,
    "w0": True,
    "qT": True,
    "qT_next": False,
    "wT": False,
}


# ------------------------------------------------------------------------------------------
# Reading
# ------------------------------------------------------------------------------------------
def load_case(path) -> Case:
    """Read and validate a case file.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file. Bare case names are not accepted here; see :func:`resolve_case`.

    Returns
    -------
    Case
        Rates converted from deg/s to rad/s, quaternions normalised; the missing target datum
        (``wT`` or ``qT_next``) derived by :meth:`Case.build`.

    Raises
    ------
    InputError
        If the file cannot be read, is not TOML, or violates the schema (see the module
        docstring); ``path`` is ``path`` as given and ``field`` the dotted key.
    """
    return case_from_dict(read_toml(path, "case file"), path=path)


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


def case_from_dict(data, path=None) -> Case:
    """Validate parsed case-file data (the dict ``tomllib`` returns) and build the case.

    Parameters
    ----------
    data : dict
        Keys and units as in a case file (module docstring): rates in deg/s.
    path : str or os.PathLike, optional
        Where the data came from, used only in error messages.

    Returns
    -------
    Case

    Raises
    ------
    InputError
        On the first violation found, with ``field`` the dotted key.
    """
    return _Reader(path).case(data)


class _Reader:
    """Validates one case's data; every error carries the reader's path."""

    def __init__(self, path):
        self.path = path

    def error(self, field, message) -> InputError:
        return InputError(message, path=self.path, field=field)

    # -------------------------------------------------------------- structure
    def table(self, data, field, allowed) -> dict:
        if not isinstance(data, dict):
            where = field or "case file"
            raise self.error(field or None, f"{where} must be a table, got {_kind(data)}")
        prefix = f"{field}." if field else ""
        for key in data:
            if key not in allowed:
                raise self.error(prefix + str(key), "unknown key" + _suggest(str(key), allowed))
        for key, required in allowed.items():
            if required and key not in data:
                what = "table" if key in ("body", "slew") and not field else "key"
                raise self.error(prefix + key, f"missing required {what}")
        return data

    # -------------------------------------------------------------- values
    def string(self, value, field) -> str:
        if not isinstance(value, str):
            raise self.error(field, f"expected a string, got {_kind(value)}")
        return value

    def number(self, value, field, what="a number") -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(field, f"expected {what}, got {_kind(value)}")
        try:
            x = float(value)
        except OverflowError:
            raise self.error(field, f"{value} is too large for a float") from None
        if not math.isfinite(x):
            raise self.error(field, f"{_fmt_bad(x)} is not allowed; values must be finite")
        return x

    def vector(self, value, field, n, what) -> np.ndarray:
        if not isinstance(value, list):
            raise self.error(field, f"expected {what} (an array of {n} numbers), got "
                                    f"{_kind(value)}")
        if len(value) != n:
            raise self.error(field, f"expected {what} (an array of {n} numbers), got an array "
                                    f"of {len(value)}")
        out = np.empty(n)
        for i, item in enumerate(value):
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                raise self.error(field, f"element {i} must be a number, got {_kind(item)}")
            try:
                out[i] = float(item)
            except OverflowError:
                raise self.error(field, f"element {i} ({item}) is too large for a float") from None
            if not math.isfinite(out[i]):
                raise self.error(field, f"element {i} is {_fmt_bad(out[i])}; values must be "
                                        "finite")
        return out

    def quaternion(self, value, field) -> np.ndarray:
        q = self.vector(value, field, 4, "a quaternion [x, y, z, w]")
        norm = float(np.linalg.norm(q))
        if norm == 0.0:
            raise self.error(field, "quaternion is all zeros")
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            raise self.error(field, f"quaternion norm {norm:.3g} is not within "
                                    f"{QUATERNION_NORM_TOLERANCE:g} of 1")
        return canonical_unit_quaternion(q)

    def positive(self, value, field, unit="s") -> float:
        x = self.number(value, field)
        if x <= 0.0:
            raise self.error(field, f"must be positive, got {x:g} {unit}")
        return x

    def inertia(self, value, field, allow_unphysical=False) -> np.ndarray:
        shape_msg = "expected 3 principal moments or a 3x3 matrix (kg m^2)"
        if not isinstance(value, list):
            raise self.error(field, f"{shape_msg}, got {_kind(value)}")
        if len(value) == 3 and all(isinstance(row, list) for row in value):
            rows = []
            for i, row in enumerate(value):
                if len(row) != 3:
                    raise self.error(field, f"{shape_msg}; row {i} has {len(row)} elements")
                rows.append(self.vector(row, field, 3, f"row {i} of the inertia matrix"))
            matrix = np.array(rows)
            scale = float(np.max(np.abs(matrix)))
            asym = np.abs(matrix - matrix.T)
            if float(np.max(asym)) > _SYMMETRY_RTOL * scale:
                i, j = np.unravel_index(int(np.argmax(asym)), asym.shape)
                raise self.error(field, f"inertia matrix is not symmetric: [{i}][{j}] = "
                                        f"{matrix[i, j]:g} but [{j}][{i}] = {matrix[j, i]:g}")
            matrix = 0.5 * (matrix + matrix.T)
            moments = np.linalg.eigvalsh(matrix)
            if np.min(moments) <= 0.0:
                raise self.error(field, "inertia matrix is not positive definite (principal "
                                        f"moments {_fmt_list(moments)})")
            result = matrix
        elif any(isinstance(row, list) for row in value):
            raise self.error(field, shape_msg)
        else:
            moments = self.vector(value, field, 3, "3 principal moments")
            if np.min(moments) <= 0.0:
                raise self.error(field, "inertia is not positive definite: principal moments "
                                        f"must be positive, got {_fmt_list(moments)}")
            result = moments
        total = float(np.sum(moments))
        for k in range(3):
            others = total - moments[k]
            if moments[k] > others + _TRIANGLE_RTOL * total and not allow_unphysical:
                a, b = (moments[j] for j in range(3) if j != k)
                raise self.error(
                    field,
                    f"principal moments {_fmt_list(moments)} violate the triangle inequality "
                    f"({moments[k]:g} > {a:g} + {b:g}); no rigid body has them (set "
                    "body.allow_unphysical_inertia = true to run it anyway, as paper-3 does)",
                )
        return result

    # -------------------------------------------------------------- the case
    def case(self, data) -> Case:
        self.table(data, "", _TOP_KEYS)
        name = self.string(data["name"], "name")
        if not _NAME_RE.match(name):
            raise self.error("name", f"invalid case name {name!r}: use letters, digits, '-' "
                                     "and '_' only")
        description = self.string(data.get("description", ""), "description")
        source = self.string(data.get("source", ""), "source")

        body = self.table(data["body"], "body", _BODY_KEYS)
        allow = body.get("allow_unphysical_inertia", False)
        if not isinstance(allow, bool):
            raise self.error("body.allow_unphysical_inertia",
                             f"expected true or false, got {_kind(allow)}")
        inertia = self.inertia(body["inertia"], "body.inertia", allow_unphysical=allow)
        bias = None
        if "momentum_bias" in body:
            bias = self.vector(body["momentum_bias"], "body.momentum_bias", 3,
                               "a momentum bias [hx, hy, hz] (N m s)")
            moments = np.linalg.eigvalsh(np.diag(inertia) if inertia.ndim == 1 else inertia)
            nutation = float(np.linalg.norm(bias) / np.min(moments))
            if nutation > _MAX_BIAS_RATE:
                # the torque-free coasts that define q(-dt) and qT_next would need millions of
                # steps; no spacecraft has a wheel bias this large for its inertia
                raise self.error("body.momentum_bias",
                                 f"|h|/I_min = {nutation:.3g} rad/s exceeds {_MAX_BIAS_RATE:g} "
                                 "rad/s: the bias would spin the body faster than any slew "
                                 "(check the units: N m s)")

        slew = self.table(data["slew"], "slew", _SLEW_KEYS)
        duration = self.positive(slew["duration"], "slew.duration")
        sample_period = self.positive(slew["sample_period"], "slew.sample_period")
        n = round(duration / sample_period)
        if n < 1 or abs(duration - n * sample_period) > _MULTIPLE_RTOL * duration:
            raise self.error("slew.duration", f"duration {duration:g} s is not a whole multiple "
                                              f"of sample_period {sample_period:g} s")
        q0 = self.quaternion(slew["q0"], "slew.q0")
        w0 = np.radians(self.vector(slew["w0"], "slew.w0", 3, "a body rate (deg/s)"))
        qT = self.quaternion(slew["qT"], "slew.qT")
        has_next, has_rate = "qT_next" in slew, "wT" in slew
        if has_next and has_rate:
            raise self.error("slew", "give exactly one of 'qT_next' and 'wT', not both")
        if not (has_next or has_rate):
            raise self.error("slew", "missing target rate: give 'qT_next' (the attitude at "
                                     "T + sample_period) or 'wT' (deg/s)")
        target = {}
        if has_next:
            target["qT_next"] = self.quaternion(slew["qT_next"], "slew.qT_next")
        else:
            target["wT"] = np.radians(self.vector(slew["wT"], "slew.wT", 3,
                                                  "a body rate (deg/s)"))
        try:
            return Case.build(
                name, inertia, duration, sample_period, q0, w0, qT, momentum_bias=bias,
                description=description, source=source, **target,
            )
        except ValueError as exc:
            raise self.error("slew.qT_next" if has_next else "slew", str(exc)) from None


def _kind(value) -> str:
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


def _suggest(key: str, allowed) -> str:
    """``"; did you mean 'qT'?"`` for the nearest valid key (case-insensitive), else the list."""
    by_lower = {k.lower(): k for k in allowed}
    close = difflib.get_close_matches(key.lower(), list(by_lower), n=1, cutoff=0.6)
    if close:
        return f"; did you mean {by_lower[close[0]]!r}?"
    return "; valid keys: " + ", ".join(allowed)


def _fmt_bad(x: float) -> str:
    return "NaN" if math.isnan(x) else ("infinity" if x > 0 else "-infinity")


def _fmt_list(values) -> str:
    return ", ".join(f"{float(v):g}" for v in values)


# ------------------------------------------------------------------------------------------
# Names
# ------------------------------------------------------------------------------------------
def builtin_case_names() -> list[str]:
    """Names of the built-in cases, the ``*.toml`` files in ``<repo>/cases`` (sorted)."""
    if not _BUILTIN_DIR.is_dir():
        return []
    return sorted(p.stem for p in _BUILTIN_DIR.glob("*.toml") if p.is_file())


def resolve_case(arg) -> Path:
    """The case file meant by a command-line argument.

    Parameters
    ----------
    arg : str or os.PathLike
        A path (a ``Path`` object, or a string ending in ``.toml`` or containing a path
        separator), returned as given; or a bare name such as ``paper-1``, meaning
        ``<repo>/cases/paper-1.toml`` (``<repo>`` is the parent of the ``benchmark`` package
        directory) or, failing that, ``./cases/paper-1.toml``.

    Returns
    -------
    Path
        Paths are returned unchecked; :func:`load_case` reports a missing file.

    Raises
    ------
    InputError
        For a bare name that matches no case file; the message lists the built-in names.
    """
    if isinstance(arg, os.PathLike):
        return Path(arg)
    text = str(arg)
    if text.endswith(".toml") or "/" in text or os.sep in text or (
            os.altsep and os.altsep in text):
        return Path(text)
    for directory in (_BUILTIN_DIR, Path("cases")):
        candidate = directory / f"{text}.toml"
        if candidate.is_file():
            return candidate
    names = builtin_case_names()
    local = sorted(p.stem for p in Path("cases").glob("*.toml")) if Path("cases").is_dir() else []
    local = [n for n in local if n not in names]
    hint = ""
    close = difflib.get_close_matches(text, names + local, n=1)
    if close:
        hint = f"; did you mean {close[0]!r}?"
    listing = ("built-in cases: " + ", ".join(names)) if names else "no built-in cases installed"
    if local:
        listing += "; in ./cases: " + ", ".join(local)
    raise InputError(f"unknown case {text!r}{hint} ({listing}; or give the path of a .toml "
                     "file)")


# ------------------------------------------------------------------------------------------
# Writing
# ------------------------------------------------------------------------------------------
def dump_case(case: Case) -> str:
    """The case as case-file TOML text (the schema of the module docstring).

    ``load_case`` of the text gives a case with the same :attr:`Case.sha256`. Floats are written
    with ``repr`` (shortest round-tripping decimal); rates in deg/s, each the decimal (within a
    few ulp of ``degrees(w)``) that converts back to exactly ``w``. Cases read from files or made
    by :mod:`benchmark.random_cases` round-trip exactly: their quaternions are fixed points of
    normalisation (:func:`canonical_unit_quaternion`) and their rates come from degrees. A case
    built in code from raw quaternions or rad/s values may come back an ulp different, with
    another sha256; pass quaternions through :func:`canonical_unit_quaternion` and rates through
    ``np.radians`` of degrees to avoid that.

    Parameters
    ----------
    case : Case

    Returns
    -------
    str
        TOML text ending in a newline.

    Raises
    ------
    ValueError
        If ``case.name`` is not a valid case-file name.
    """
    if not _NAME_RE.match(case.name):
        raise ValueError(f"case name {case.name!r} cannot be written to a case file: use "
                         "letters, digits, '-' and '_' only")
    inertia = np.asarray(case.inertia, dtype=float)
    off_diagonal = inertia[~np.eye(3, dtype=bool)]
    if np.all(off_diagonal == 0.0):
        inertia_text = _toml_array(np.diag(inertia))
        inertia_comment = "kg m^2, principal moments"
    else:
        inertia_text = "[" + ", ".join(_toml_array(row) for row in inertia) + "]"
        inertia_comment = "kg m^2, body axes"
    lines = [
        f"name = {_toml_string(case.name)}",
        f"description = {_toml_string(case.description)}",
        f"source = {_toml_string(case.source)}",
        "",
        "[body]",
        f"inertia = {inertia_text}  # {inertia_comment}",
        f"momentum_bias = {_toml_array(case.momentum_bias)}  # N m s, body axes",
        *(["allow_unphysical_inertia = true  # principal moments violate the triangle "
           "inequality"] if _violates_triangle(inertia) else []),
        "",
        "[slew]",
        f"duration = {_toml_float(case.duration)}  # s",
        f"sample_period = {_toml_float(case.sample_period)}  # s",
        f"q0 = {_toml_array(case.q0)}  # [x, y, z, w], inertial to body",
        f"w0 = {_toml_array(_deg_for_file(case.w0))}  # deg/s, body axes",
        f"qT = {_toml_array(case.qT)}",
    ]
    if case.target_given == "qT_next":
        lines.append(f"qT_next = {_toml_array(case.qT_next)}"
                     "  # attitude at T + sample_period")
    else:
        lines.append(f"wT = {_toml_array(_deg_for_file(case.wT))}  # deg/s, body axes")
    return "\n".join(lines) + "\n"


def _violates_triangle(inertia) -> bool:
    moments = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    return bool(np.any(moments > moments.sum() - moments + _TRIANGLE_RTOL * moments.sum()))


def _toml_float(x) -> str:
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)  # always has '.', 'e' or both: a TOML float


def _toml_array(values) -> str:
    return "[" + ", ".join(_toml_float(v) for v in np.asarray(values, dtype=float)) + "]"


_TOML_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
                 "\r": "\\r"}


def _toml_string(text: str) -> str:
    """A TOML basic string (double quotes, escapes for quotes, backslash, control chars)."""
    out = []
    for ch in str(text):
        if ch in _TOML_ESCAPES:
            out.append(_TOML_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def canonical_unit_quaternion(q) -> np.ndarray:
    """``q`` normalised to a float vector that normalisation leaves exactly unchanged.

    ``q / |q|`` in floating point is not idempotent: normalising a normalised quaternion moves
    it by an ulp about a third of the time, so a case written to a file and read back (and
    normalised again by ``Case.build``) would change its :attr:`Case.sha256`, and so would
    ``Case.build(..., case.q0, ...)``. This returns ``q / |q|`` if that is a fixed point of
    normalisation, else the first fixed point among its neighbours within 2 ulp per component
    (nearest first; one practically always exists). The case-file loader and
    :mod:`benchmark.random_cases` pass every quaternion through it before ``Case.build``, which
    then leaves it unchanged.

    Parameters
    ----------
    q : array_like, shape (4,)
        Non-zero quaternion ``[x, y, z, w]``.

    Returns
    -------
    ndarray, shape (4,)
        Within a few ulp of ``q / |q|``; ``quat_normalize`` of it is itself.
    """
    unit = quat_normalize(np.asarray(q, dtype=float))
    candidates = unit + _ULP_STEPS * np.spacing(np.abs(unit))
    fixed = np.all(quat_normalize(candidates) == candidates, axis=1)
    return candidates[int(np.argmax(fixed))].copy() if fixed.any() else unit


# Neighbours of a unit quaternion, +-2 ulp per component, nearest first (the first is zero).
_ULP_STEPS = np.array(sorted(itertools.product(range(-2, 3), repeat=4),
                             key=lambda s: sum(map(abs, s))), dtype=float)


def _deg_for_file(w_rad) -> np.ndarray:
    """Degrees to write for ``w_rad`` such that ``np.radians`` gives ``w_rad`` back exactly.

    Failing that, such that the case's :meth:`~Case.defining_data` (which holds
    ``np.degrees(w)``) is unchanged; failing that, ``np.degrees(w_rad)``.
    """
    out = []
    for w in np.asarray(w_rad, dtype=float):
        a = float(np.degrees(w))
        step = float(np.spacing(abs(a)))
        candidates = [a + k * step for k in (0, 1, -1, 2, -2, 3, -3)]
        chosen = next((c for c in candidates if float(np.radians(c)) == w), None)
        if chosen is None:
            chosen = next((c for c in candidates if float(np.degrees(np.radians(c))) == a), a)
        out.append(chosen)
    return np.array(out)
