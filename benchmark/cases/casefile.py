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
    [actuator]                            # optional: without it the torque is unbounded
    max_torque = 0.3                      # N m: bound on |M| (Euclidean norm) ...
    # max_torque = [50.0, 50.0, 50.0]     # ... or one bound per body axis (box)
    scale_error = [0.01, -0.005, 0.0]     # optional: scale-factor error per body axis
    misalignment_deg = [0.1, 0.0, 0.0]    # optional: misalignment rotation vector, deg
    [model]                               # optional: what the laws believe (default: [body])
    inertia = [4600.0, 2450.0, 1500.0]    # kg m^2, principal moments or a 3x3 matrix
    momentum_bias = [0.0, 0.0, 0.0]       # N m s; optional, default [body]'s

``[body]`` is the truth, which the simulators integrate and the optimum is computed for;
``[model]`` is what the laws are given (:mod:`solvers.core.case`, *Truth and model*). It obeys
the rules of ``[body]`` (``body.allow_unphysical_inertia`` applies to both); without it the
laws see ``[body]`` and the case hashes as it always did. The actuator's ``scale_error`` and
``misalignment_deg`` (the delivered torque is ``diag(1 + s) R_mis`` times the command, before
saturation) are the truth's too; ``[actuator]`` needs at least one of its three keys.

Conventions: quaternions ``[x, y, z, w]``, scalar last, rotation from the inertial frame to the
body frame; rates are body rates in **deg/s in the file** and rad/s in the
:class:`~solvers.core.case.Case`. The target rate is given either as ``qT_next``, the attitude one
sample period after T reached by a torque-free coast (as in the paper), or as ``wT``; the case
derives the other (torque-free coast over one sample period).

Validation is strict and every failure is an :class:`~benchmark.errors.InputError` naming the
file and the dotted field (``slew.q0``), so the command line can report it in one line. This
module checks what belongs to the file: TOML syntax (line and column); unknown keys (with the
nearest valid key suggested); missing keys; types and shapes (integers are accepted where floats
are expected, booleans are not numbers); both or neither of ``qT_next`` and ``wT``; names that
are not ``[A-Za-z0-9_-]+``. The rules of the case itself (finite values, positive times, a whole
number of samples, a symmetric positive-definite inertia obeying the triangle inequality unless
``body.allow_unphysical_inertia = true``, the momentum-bias limit, quaternion norms, a reachable
``qT_next``) are :meth:`Case.build`'s, which every other way of making a case shares; its
:class:`~solvers.core.case.CaseError` is reported here on the file's dotted field with its message
unchanged.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from solvers.core.case import QUATERNION_NORM_TOLERANCE, Case, CaseError, canonical_unit_quaternion
from solvers.core.names import closest_name

from ..errors import InputError
from ..io import REPO_ROOT
from .toml_reader import TomlReader, read_toml, toml_kind

__all__ = [
    "load_case",
    "CASE_FIELD_IN_FILE",
    "case_from_dict",
    "resolve_case",
    "dump_case",
    "builtin_case_names",
    "canonical_unit_quaternion",
    "QUATERNION_NORM_TOLERANCE",
]

_NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")

_BUILTIN_DIR = REPO_ROOT / "cases"

# Key -> required?  Order is the order of the schema (and of dump_case).
_TOP_KEYS = {"name": True, "description": False, "source": False, "body": True, "slew": True,
             "actuator": False, "model": False}
_ACTUATOR_KEYS = {"max_torque": False, "scale_error": False, "misalignment_deg": False}
_MODEL_KEYS = {"inertia": True, "momentum_bias": False}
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
#: Where each :class:`~solvers.core.case.CaseError` field sits in a case file.
CASE_FIELD_IN_FILE = {
    "inertia": "body.inertia",
    "momentum_bias": "body.momentum_bias",
    "allow_unphysical_inertia": "body.allow_unphysical_inertia",
    "target": "slew",
    "max_torque": "actuator.max_torque",
    "actuator_scale_error": "actuator.scale_error",
    "actuator_misalignment": "actuator.misalignment_deg",
    "model_inertia": "model.inertia",
    "model_momentum_bias": "model.momentum_bias",
    **{key: f"slew.{key}" for key in _SLEW_KEYS},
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


class _Reader(TomlReader):
    """Reads one case file's data into :meth:`Case.build`'s arguments."""

    def vector(self, value, field, n, what) -> np.ndarray:
        if not isinstance(value, list):
            raise self.error(field, f"expected {what} (an array of {n} numbers), got "
                                    f"{toml_kind(value)}")
        if len(value) != n:
            raise self.error(field, f"expected {what} (an array of {n} numbers), got an array "
                                    f"of {len(value)}")
        out = np.empty(n)
        for i, item in enumerate(value):
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                raise self.error(field, f"element {i} must be a number, got {toml_kind(item)}")
            try:
                out[i] = float(item)
            except OverflowError:
                raise self.error(field, f"element {i} ({item}) is too large for a float") from None
        return out

    def max_torque(self, value, field):
        """One number or three (N m); positivity and finiteness are :meth:`Case.build`'s."""
        if isinstance(value, list):
            return self.vector(value, field, 3, "one bound per body axis [M1, M2, M3] (N m)")
        return self.number(value, field, what="a torque bound in N m (or a list of three)")

    def inertia(self, value, field):
        """Three moments or a 3x3 matrix of numbers; its physics is :meth:`Case.build`'s."""
        shape_msg = "expected 3 principal moments or a 3x3 matrix (kg m^2)"
        if not isinstance(value, list):
            raise self.error(field, f"{shape_msg}, got {toml_kind(value)}")
        if len(value) == 3 and all(isinstance(row, list) for row in value):
            rows = []
            for i, row in enumerate(value):
                if len(row) != 3:
                    raise self.error(field, f"{shape_msg}; row {i} has {len(row)} elements")
                rows.append(self.vector(row, field, 3, f"row {i} of the inertia matrix"))
            return np.array(rows)
        if any(isinstance(row, list) for row in value):
            raise self.error(field, shape_msg)
        return self.vector(value, field, 3, "3 principal moments")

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
        allow = self.boolean(body.get("allow_unphysical_inertia", False),
                             "body.allow_unphysical_inertia")
        inertia = self.inertia(body["inertia"], "body.inertia")
        bias = None
        if "momentum_bias" in body:
            bias = self.vector(body["momentum_bias"], "body.momentum_bias", 3,
                               "a momentum bias [hx, hy, hz] (N m s)")

        slew = self.table(data["slew"], "slew", _SLEW_KEYS)
        duration = self.number(slew["duration"], "slew.duration")
        sample_period = self.number(slew["sample_period"], "slew.sample_period")
        q0 = self.vector(slew["q0"], "slew.q0", 4, "a quaternion [x, y, z, w]")
        w0 = np.radians(self.vector(slew["w0"], "slew.w0", 3, "a body rate (deg/s)"))
        qT = self.vector(slew["qT"], "slew.qT", 4, "a quaternion [x, y, z, w]")
        has_next, has_rate = "qT_next" in slew, "wT" in slew
        if has_next and has_rate:
            raise self.error("slew", "give exactly one of 'qT_next' and 'wT', not both")
        if not (has_next or has_rate):
            raise self.error("slew", "missing target rate: give 'qT_next' (the attitude at "
                                     "T + sample_period) or 'wT' (deg/s)")
        target = {}
        if has_next:
            target["qT_next"] = self.vector(slew["qT_next"], "slew.qT_next", 4,
                                            "a quaternion [x, y, z, w]")
        else:
            target["wT"] = np.radians(self.vector(slew["wT"], "slew.wT", 3,
                                                  "a body rate (deg/s)"))
        max_torque = None
        errors = {}
        if "actuator" in data:
            actuator = self.table(data["actuator"], "actuator", _ACTUATOR_KEYS)
            if not actuator:
                raise self.error("actuator", "an [actuator] table needs max_torque, "
                                             "scale_error or misalignment_deg")
            if "max_torque" in actuator:
                max_torque = self.max_torque(actuator["max_torque"], "actuator.max_torque")
            if "scale_error" in actuator:
                errors["actuator_scale_error"] = self.vector(
                    actuator["scale_error"], "actuator.scale_error", 3,
                    "a scale-factor error per body axis [s1, s2, s3]")
            if "misalignment_deg" in actuator:
                errors["actuator_misalignment"] = np.radians(self.vector(
                    actuator["misalignment_deg"], "actuator.misalignment_deg", 3,
                    "a misalignment rotation vector (deg)"))
        model = {}
        if "model" in data:
            table = self.table(data["model"], "model", _MODEL_KEYS)
            model["model_inertia"] = self.inertia(table["inertia"], "model.inertia")
            if "momentum_bias" in table:
                model["model_momentum_bias"] = self.vector(
                    table["momentum_bias"], "model.momentum_bias", 3,
                    "a momentum bias [hx, hy, hz] (N m s)")
        try:
            return Case.build(
                name, inertia, duration, sample_period, q0, w0, qT, momentum_bias=bias,
                description=description, source=source, allow_unphysical_inertia=allow,
                max_torque=max_torque, **target, **model, **errors,
            )
        except CaseError as exc:
            raise self.error(CASE_FIELD_IN_FILE.get(exc.field, exc.field), exc.message) from None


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
    close = closest_name(text, names + local)
    hint = f"; did you mean {close!r}?" if close is not None else ""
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
    by :mod:`benchmark.cases.random_cases` round-trip exactly: their quaternions are fixed points of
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
    inertia_text, inertia_comment = _inertia_text(case.inertia)
    lines = [
        f"name = {_toml_string(case.name)}",
        f"description = {_toml_string(case.description)}",
        f"source = {_toml_string(case.source)}",
        "",
        "[body]",
        f"inertia = {inertia_text}  # {inertia_comment}",
        f"momentum_bias = {_toml_array(case.momentum_bias)}  # N m s, body axes",
        *(["allow_unphysical_inertia = true  # accept principal moments that violate the "
           "triangle inequality"] if case.allow_unphysical_inertia else []),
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
    if case.actuator is not None or case.actuator_error is not None:
        lines += ["", "[actuator]"]
    if case.actuator is not None:
        limit = case.actuator
        if limit.kind == "norm":
            text, comment = _toml_float(limit.norm_bound), "N m, bound on |M| (Euclidean norm)"
        else:
            text, comment = _toml_array(limit.box_bound), "N m, one bound per body axis"
        lines += [f"max_torque = {text}  # {comment}"]
    if case.actuator_error is not None:
        error = case.actuator_error
        lines += [f"scale_error = {_toml_array(error.scale)}  # relative, per body axis",
                  f"misalignment_deg = {_toml_array(_deg_for_file(error.misalignment))}"
                  "  # rotation vector, deg"]
    if case.model is not None:
        lines += ["", "[model]  # what the laws believe; [body] is the truth",
                  f"inertia = {_inertia_text(case.model.inertia)[0]}  # "
                  f"{_inertia_text(case.model.inertia)[1]}",
                  f"momentum_bias = {_toml_array(case.model.momentum_bias)}  # N m s, body axes"]
    return "\n".join(lines) + "\n"


def _inertia_text(inertia):
    """``(TOML text, comment)`` of an inertia: its diagonal if it is diagonal, else the matrix."""
    inertia = np.asarray(inertia, dtype=float)
    if np.all(inertia[~np.eye(3, dtype=bool)] == 0.0):
        return _toml_array(np.diag(inertia)), "kg m^2, principal moments"
    return "[" + ", ".join(_toml_array(row) for row in inertia) + "]", "kg m^2, body axes"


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
