"""slewbench library v1: a frozen library of named slews with certified optima.

Conventions: quaternions ``[x, y, z, w]`` scalar last, inertial to body; body rates in body axes
(deg/s in the case files, rad/s in a :class:`~solvers.core.case.Case`); inertia in kg m^2,
momentum bias in N m s, times in s, costs J = integral M.M dt in N^2 m^2 s.

What is in ``cases/library/``
-----------------------------
``<name>.toml``
    One case file per slew (the schema of :mod:`benchmark.cases.casefile`, written by
    :func:`benchmark.cases.casefile.dump_case`). The description starts with the case's category in
    brackets.
``reference.csv`` and ``reference.json``
    One row per case (columns in :data:`REFERENCE_COLUMNS`): its category and features, the
    case hash, the certified optimum J* of :func:`solvers.optimal_control.optimum.solve_optimum`
    with :func:`reference_options`, the target sign and winding of that optimum, the number of
    distinct local optima the global search found, the closed-form cost where one exists, and
    the code version that produced the row. ``reference.json`` also holds the generator seed,
    the optimum options, the meaning of every column and each case's list of local optima.

The cases are drawn once by :func:`library_cases` (seeded; :mod:`benchmark.cases.random_cases`
draws the attitudes, rates, biases and asymmetric bodies; the body shapes are those of
:data:`benchmark.cases.stress_cases.SHAPES`) and then frozen: ``python -m benchmark.cases.library
generate`` rewrites the files, ``python -m benchmark.cases.library check`` verifies that the
generator still reproduces every value of them (no solve): strings and integers exactly, floats
to :data:`CHECK_RTOL` relative, since their last digits depend on the numpy/scipy build
(:func:`compare_case_files`). The library changes only with a new version number.

Categories (:data:`CATEGORIES`, 8 cases each): ``analytic-spherical`` and
``analytic-principal`` (rest to rest where the eigen-axis cubic is the optimum, J* =
12 I^2 Phi^2 / T^3), ``rest-to-rest`` (general axis), ``moving-target`` (nonzero start and end
rates), ``momentum-bias``, ``near-flat`` (I3 = 0.99 (I1 + I2), including rest-to-rest slews
about the major axis, where the eigen-axis cubic is a saddle and only an upper bound),
``agile`` (short slews or large rates, several local optima) and ``large-angle`` (150 to 180
degrees).

The winding of an optimum (:func:`optimum_winding`) is the integer ``m`` for which the rotation
vector of ``q0^-1 q(t)``, followed continuously from 0 along the optimal trajectory, ends at
``(theta + 2 pi m) u``, where ``theta`` in [0, pi] and ``u`` are the principal eigen-angle and
axis from q0 to the target: ``m = 0`` is the short way round, ``m = -1`` the long way, and odd
``m`` end on the opposite quaternion sign (``sign = base sign * (-1)^m``).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import io
import json
import math
import sys
from pathlib import Path

import numpy as np

from solvers.core.attitude import (nearest_branch, quat_conjugate, quat_from_rotvec,
                                   quat_multiply, relative_rotvec, rotvec_from_quat)
from solvers.core.case import Case

from .casefile import dump_case, load_case
from ..errors import InputError
from ..io import REPO_ROOT
from .random_cases import random_case
from .stress_cases import SHAPES, eigen_axis_cost

__all__ = ["LIBRARY_NAME", "LIBRARY_DIR", "GENERATOR_SEED", "CATEGORIES", "REFERENCE_COLUMNS",
           "reference_options", "LibraryCase", "LibraryEntry", "library_cases", "case_files",
           "optimum_winding", "reference_row", "write_library", "check_library",
           "compare_case_files", "FieldChange", "CHECK_RTOL",
           "load_library", "closed_form_J", "main"]

LIBRARY_NAME = "slewbench library v1"
LIBRARY_DIR = REPO_ROOT / "cases" / "library"
#: Seed of :func:`library_cases`; category k, member i draws from SeedSequence(seed + k, (i,)).
GENERATOR_SEED = 20261213
CASES_PER_CATEGORY = 8

#: Category -> what its cases have in common (the leaderboard groups by it).
CATEGORIES = {
    "analytic-spherical": "rest to rest, spherical body, any axis: the eigen-axis cubic is the "
                          "optimum, J* = 12 I^2 Phi^2 / T^3",
    "analytic-principal": "rest to rest about the minor axis of an axisymmetric body, or the "
                          "minor or intermediate axis of an asymmetric one: J* = "
                          "12 I_k^2 Phi^2 / T^3",
    "rest-to-rest": "rest to rest about a general axis, axisymmetric and asymmetric bodies",
    "moving-target": "start and end rates up to 0.5 deg/s, every body shape",
    "momentum-bias": "stored momentum up to 50 N m s, rest and moving targets",
    "near-flat": "I3 = 0.99 (I1 + I2), near the triangle-inequality limit; rest to rest about "
                 "the major axis (eigen-axis cubic a saddle), general axes, moving targets",
    "agile": "short slews (20 to 40 s) or start and end rates up to 6 deg/s",
    "large-angle": "slews of 150 to 180 degrees (exactly 180 included)",
}

#: Columns of reference.csv, in order, with their meaning (also written to reference.json).
REFERENCE_COLUMNS = {
    "name": "case name; the case file is <name>.toml beside the table",
    "category": "library category (the leaderboard's groups)",
    "body": "spherical, axisymmetric, asymmetric or near-flat",
    "target": "rest (w0 = wT = 0) or moving",
    "momentum_bias_Nms": "|h|, stored momentum (N m s); 0 for none",
    "slew_angle_deg": "principal eigen-angle from q0 to qT (deg)",
    "duration_s": "slew duration T (s)",
    "sample_period_s": "measurement period dt (s)",
    "case_sha256": "Case.sha256 of the case file (what the leaderboard checks)",
    "file_sha256": "SHA-256 of the case file's bytes",
    "status": "status of the optimum (always certified in a released library)",
    "J_star": "certified minimum of J = integral M.M dt over [0, T] (N^2 m^2 s)",
    "J_star_rel_error": "estimated relative mesh error of J_star",
    "sign": "+1 if the optimum ends on +qT as written in the case file, -1 for -qT",
    "winding": "turns of the optimum beyond the short way round (0 short, -1 long way, ...)",
    "n_local_optima": "distinct local optima the global search found (signs and windings)",
    "eigen_axis_J": "12 I_k^2 Phi^2 / T^3 of the rest-to-rest eigen-axis cubic about the "
                    "principal-axis (or spherical) slew axis; empty for other cases",
    "analytic": "true if eigen_axis_J is the optimum (the analytic-* categories)",
    "code_version": "slewbench version and git commit that solved the row",
}


def reference_options():
    """The optimum options of the reference J*: the solver's defaults (global search, mesh
    refined to 1e-9, re-integration and Hermite-Simpson checks)."""
    from solvers.optimal_control.optimum import OptimumOptions

    return OptimumOptions()


@dataclasses.dataclass(frozen=True)
class LibraryCase:
    """A generated library member: the case and the features the table records.

    Attributes
    ----------
    case : Case
    category : str
        Key of :data:`CATEGORIES`.
    body : str
        ``"spherical"``, ``"axisymmetric"``, ``"asymmetric"`` or ``"near-flat"``.
    axis : int or None
        Principal axis (0, 1, 2) of a rest-to-rest principal-axis slew; None otherwise.
    """

    case: Case
    category: str
    body: str
    axis: int | None

    @property
    def target(self) -> str:
        """``"rest"`` if both end rates are zero, else ``"moving"``."""
        rest = not np.any(self.case.w0) and not np.any(self.case.wT)
        return "rest" if rest else "moving"

    @property
    def eigen_axis_J(self) -> float | None:
        """Closed-form cost of the rest-to-rest eigen-axis cubic, if the case is one."""
        return closed_form_J(self.case, self.axis)

    @property
    def analytic(self) -> bool:
        """True when the closed form is the optimum (the ``analytic-*`` categories)."""
        return self.category.startswith("analytic-")


def closed_form_J(case, axis=None) -> float | None:
    """``12 I^2 Phi^2 / T^3`` for a rest-to-rest slew about principal axis ``axis`` or of a
    spherical body (``axis`` None); None for other cases or with a momentum bias.

    Parameters
    ----------
    case : Case
    axis : int, optional
        Principal axis (body frame) of the slew.

    Returns
    -------
    float or None
        N^2 m^2 s.
    """
    if np.any(case.w0) or np.any(case.wT) or np.any(case.momentum_bias):
        return None
    inertia = np.asarray(case.inertia, float)
    if axis is not None:
        moment = inertia[axis, axis]
    elif case.is_spherical():
        moment = inertia[0, 0]
    else:
        return None
    return eigen_axis_cost(moment, case.slew_angle, case.duration)


# ---------------------------------------------------------------------------------------------
# The generator
# ---------------------------------------------------------------------------------------------
def _rng(k, i):
    return np.random.default_rng(np.random.SeedSequence(GENERATOR_SEED, spawn_key=(k, i)))


def _shape_moments(shape, scale, rng=None):
    """Principal moments (kg m^2, to 0.1) of a :data:`SHAPES` shape, or near-flat drawn."""
    if shape == "near-flat":
        r = rng.uniform(1.2, 2.5)
        i1, i2 = scale, round(scale * r, 1)
        return np.array([round(i1, 1), i2, round(0.99 * (round(i1, 1) + i2), 1)])
    return np.round(scale * np.asarray(SHAPES[shape], float), 1)


def _body_kind(shape):
    return {"spherical": "spherical", "prolate": "axisymmetric", "oblate": "axisymmetric",
            "near-flat": "near-flat", "asymmetric": "asymmetric"}[shape]


def _member(k, i, category, *, shape, duration, angle_deg, max_rate=0.0, bias_max=0.0,
            sample_period=1.0, axis=None, summary=""):
    """One member: random_case draws q0, the target, the rates and the bias; the body's
    shape (and a principal slew axis) are then imposed."""
    rng = _rng(k, i)
    scale = round(float(rng.uniform(500.0, 5000.0)), 1)
    base = random_case(GENERATOR_SEED + k, i, duration=duration, sample_period=sample_period,
                       max_rate_deg_s=max_rate, inertia_range=(1000.0, 5000.0),
                       slew_angle_range_deg=angle_deg, spherical=shape == "spherical",
                       momentum_bias_max=bias_max)
    changes = {}
    if shape == "asymmetric":
        moments = np.round(np.diag(base.inertia), 1)
    elif shape == "spherical":
        moments = np.full(3, round(float(base.inertia[0, 0]), 1))
    else:
        moments = _shape_moments(shape, scale, rng)
    changes["inertia"] = moments
    if axis in ("minor", "intermediate"):
        axis = int(np.argsort(moments)[0 if axis == "minor" else 1])
    if max_rate == 0.0:  # exact zeros (random_case's 0 * unit vector may hold -0.0)
        changes["w0"] = changes["wT"] = np.zeros(3)
    if bias_max == 0.0:
        changes["momentum_bias"] = np.zeros(3)
    if axis is not None:  # same eigen-angle, about the principal axis instead
        angle = base.slew_angle
        changes["qT"] = quat_multiply(base.q0, quat_from_rotvec(angle * np.eye(3)[axis]))
    name = f"lib-{category}-{i + 1:02d}"
    case = base.with_changes(name=name, **changes)
    body = _body_kind(shape)
    angle_text = f"{np.degrees(case.slew_angle):.1f} deg"
    about = f" about principal axis {'xyz'[axis]}" if axis is not None else ""
    motion = ("rest to rest" if max_rate == 0.0 else
              f"|w0| {np.degrees(np.linalg.norm(case.w0)):.2f}, "
              f"|wT| {np.degrees(np.linalg.norm(case.wT)):.2f} deg/s")
    bias = (f", |h| {np.linalg.norm(case.momentum_bias):.1f} N m s" if bias_max else "")
    description = (f"[{category}] {summary + ': ' if summary else ''}{body} body "
                   f"{_moments_text(moments)} kg m^2, {angle_text}{about} in "
                   f"{case.duration:g} s, {motion}{bias}")
    source = (f"{LIBRARY_NAME}: benchmark.library.library_cases() category {k} "
              f"({category}) member {i}; attitudes, rates and bias from {base.source}")
    case = case.with_changes(description=description, source=source)
    return LibraryCase(case, category, body, axis)


def _moments_text(moments):
    return "[" + ", ".join(f"{m:g}" for m in moments) + "]"


def library_cases() -> list[LibraryCase]:
    """Every member of slewbench library v1, in table order (deterministic, seeded).

    Category ``k`` (the position in :data:`CATEGORIES`), member ``i`` draws its attitudes,
    rates and bias with :func:`benchmark.cases.random_cases.random_case` of seed
    ``GENERATOR_SEED + k`` and index ``i``, and its body scale (and near-flat ratio) from
    ``default_rng(SeedSequence(GENERATOR_SEED, spawn_key=(k, i)))``. Moments are rounded to
    0.1 kg m^2.

    Returns
    -------
    list of LibraryCase
        ``8 * len(CATEGORIES)`` members named ``lib-<category>-<nn>``.
    """
    out = []
    durations = (60.0, 120.0, 180.0, 300.0, 600.0, 90.0, 240.0, 150.0)
    axisym = ("prolate", "oblate")
    for k, category in enumerate(CATEGORIES):
        for i in range(CASES_PER_CATEGORY):
            T = durations[(i + k) % len(durations)]
            general = (10.0, 180.0)
            if category == "analytic-spherical":
                angle = (180.0, 180.0) if i == 0 else general
                member = dict(shape="spherical", duration=T, angle_deg=angle)
            elif category == "analytic-principal":
                # about a minor or intermediate axis only (see _principal_axis)
                shape = axisym[i % 2] if i < 4 else "asymmetric"
                member = dict(shape=shape, duration=T, angle_deg=general,
                              axis=_principal_axis(shape, i))
            elif category == "rest-to-rest":
                shape = ("asymmetric", "prolate", "asymmetric", "oblate")[i % 4]
                member = dict(shape=shape, duration=T, angle_deg=general)
            elif category == "moving-target":
                shape = ("spherical", "prolate", "asymmetric", "oblate", "asymmetric",
                         "near-flat", "asymmetric", "spherical")[i]
                member = dict(shape=shape, duration=(180.0, 300.0)[i % 2], angle_deg=(0.0, 180.0),
                              max_rate=0.5)
            elif category == "momentum-bias":
                shape = ("spherical", "asymmetric", "oblate", "asymmetric")[i % 4]
                member = dict(shape=shape, duration=(180.0, 300.0)[i % 2], angle_deg=general,
                              bias_max=50.0, max_rate=0.0 if i < 4 else 0.5)
            elif category == "near-flat":
                member = dict(shape="near-flat", duration=T,
                              angle_deg=(120.0, 180.0) if i < 3 else general,
                              max_rate=0.5 if i >= 6 else 0.0,
                              axis=2 if i < 3 else None, summary="" if i >= 3 else
                              "about the major axis")
            elif category == "agile":
                shape = ("asymmetric", "spherical", "oblate", "near-flat")[i % 4]
                if i < 4:
                    member = dict(shape=shape, duration=(20.0, 30.0, 40.0, 20.0)[i],
                                  sample_period=0.5, angle_deg=(60.0, 180.0),
                                  max_rate=(0.0, 2.0)[i % 2], summary="short slew")
                else:
                    member = dict(shape=shape, duration=(120.0, 180.0)[i % 2],
                                  angle_deg=(0.0, 180.0), max_rate=6.0,
                                  summary="large rates")
            else:  # large-angle
                shape = ("asymmetric", "prolate", "near-flat", "oblate")[i % 4]
                member = dict(shape=shape, duration=T,
                              angle_deg=(180.0, 180.0) if i == 0 else (150.0, 180.0),
                              max_rate=0.0 if i < 5 else 0.3)
            out.append(_member(k, i, category, **member))
    return out


def _principal_axis(shape, i):
    """The slew axis of analytic-principal member ``i``: the minor axis of an axisymmetric body
    (z of a prolate one, a transverse axis x of an oblate one); the minor or intermediate axis of
    an asymmetric one (resolved against the drawn moments by :func:`_member`).

    Not the major axis: near 180 degrees the optimum leaves the eigen-axis about it even for an
    oblate body of ratio 1.6 (176.4 degrees in 180 s, [1647.4, 1647.4, 2635.8] kg m^2: J* is
    0.09% below the closed form), and by 16% for a near-flat one (the near-flat category).
    """
    if shape == "prolate":
        return 2
    if shape == "oblate":
        return 0
    return ("minor", "intermediate")[i % 2]


def case_files(members=None) -> dict:
    """The case files the generator writes, as bytes (no solve).

    Parameters
    ----------
    members : list of LibraryCase, optional
        Default :func:`library_cases`.

    Returns
    -------
    dict
        ``{"<name>.toml": bytes}`` (UTF-8 text of :func:`benchmark.cases.casefile.dump_case`).
    """
    members = library_cases() if members is None else members
    return {f"{m.case.name}.toml": dump_case(m.case).encode("utf-8") for m in members}


# ---------------------------------------------------------------------------------------------
# Reference optima
# ---------------------------------------------------------------------------------------------
def optimum_winding(case, trajectory, qT=None) -> tuple[int, int]:
    """Winding and target sign of an optimal trajectory (see the module docstring).

    Parameters
    ----------
    case : Case
        Supplies q0 and (unless ``qT`` is given) the target.
    trajectory : dict
        ``"q"``: (n, 4) attitudes ``[x, y, z, w]`` inertial to body on a dense time grid from
        q0 to +-qT (e.g. :attr:`OptimumResult.trajectory`).
    qT : array_like, optional
        Target quaternion, default ``case.qT``.

    Returns
    -------
    winding : int
        ``m`` with the continuous rotation vector of ``q0^-1 q(T)`` equal to
        ``(theta + 2 pi m) u`` (for ``theta = 0`` the number of whole turns).
    sign : int
        +1 if the trajectory ends on ``+qT``, -1 on ``-qT``, implied by the winding.
    """
    q0 = np.asarray(case.q0, float)
    qT = np.asarray(case.qT if qT is None else qT, float)
    rel = quat_multiply(quat_conjugate(q0), qT)
    base_sign = 1
    if rel[3] < 0:
        rel, base_sign = -rel, -1
    principal = rotvec_from_quat(rel)  # reaches base_sign * qT the short way
    theta = float(np.linalg.norm(principal))
    phi = np.zeros(3)
    for q in np.asarray(trajectory["q"], float):
        phi = nearest_branch(relative_rotvec(q0, q), phi)
    if theta > 1e-9:
        m = int(round((float(phi @ principal) / theta - theta) / (2.0 * np.pi)))
    else:
        m = int(round(float(np.linalg.norm(phi)) / (2.0 * np.pi)))
    return m, base_sign * (-1) ** (m % 2)


def reference_row(member: LibraryCase, optimum, code_version: str) -> dict:
    """The reference.csv row of ``member`` (columns of :data:`REFERENCE_COLUMNS`).

    Parameters
    ----------
    member : LibraryCase
    optimum : solvers.optimal_control.optimum.OptimumResult
        Its optimum; the winding is measured on ``optimum.trajectory`` and must imply
        ``optimum.sign``.
    code_version : str
        ``"slewbench <version> git <commit>"`` of the code that solved it.

    Returns
    -------
    dict
        Column -> value (floats, ints, bools, None for an empty cell).
    """
    case = member.case
    winding, sign = optimum_winding(case, optimum.trajectory) if optimum.trajectory else (0, 0)
    if optimum.trajectory and sign != optimum.sign:
        raise RuntimeError(f"{case.name}: winding {winding} implies sign {sign}, the optimum "
                           f"reports {optimum.sign}")
    text = dump_case(case).encode("utf-8")
    return {
        "name": case.name, "category": member.category, "body": member.body,
        "target": member.target,
        "momentum_bias_Nms": float(np.linalg.norm(case.momentum_bias)),
        "slew_angle_deg": float(np.degrees(case.slew_angle)),
        "duration_s": case.duration, "sample_period_s": case.sample_period,
        "case_sha256": case.sha256, "file_sha256": hashlib.sha256(text).hexdigest(),
        "status": optimum.status, "J_star": float(optimum.J),
        "J_star_rel_error": optimum.rel_error, "sign": int(optimum.sign),
        "winding": winding, "n_local_optima": len(optimum.local_optima),
        "eigen_axis_J": member.eigen_axis_J, "analytic": member.analytic,
        "code_version": code_version,
    }


def _csv_text(rows) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(list(REFERENCE_COLUMNS))
    for row in rows:
        writer.writerow([_csv_value(row[c]) for c in REFERENCE_COLUMNS])
    return buffer.getvalue()


def _csv_value(value):
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return value


def write_library(directory=None, progress=True) -> list[dict]:
    """Write the case files, solve every optimum and write reference.csv and reference.json.

    Every optimum must be certified, and every analytic case's J* must equal its closed form
    to 1e-9 relative; otherwise nothing but the case files is written and RuntimeError says
    which case failed.

    Parameters
    ----------
    directory : path, optional
        Default :data:`LIBRARY_DIR`.
    progress : bool
        One line per solved case on stderr.

    Returns
    -------
    list of dict
        The rows.
    """
    from solvers.optimal_control.optimum import solve_optimum

    from ..io import atomic_write_bytes, atomic_write_text, provenance, write_json

    directory = Path(directory or LIBRARY_DIR)
    members = library_cases()
    for name, data in case_files(members).items():
        atomic_write_bytes(directory / name, data)
    for m in members:  # the files must give back the very cases that are solved
        if load_case(directory / f"{m.case.name}.toml").sha256 != m.case.sha256:
            raise RuntimeError(f"{m.case.name}: the case file does not round-trip")
    prov = provenance()
    code_version = f"slewbench {prov['version']} git {prov['git_commit']}"
    options = reference_options()
    rows, local = [], {}
    for j, m in enumerate(members):
        optimum = solve_optimum(m.case, options)
        row = reference_row(m, optimum, code_version)
        if row["status"] != "certified":
            raise RuntimeError(f"{m.case.name}: optimum {optimum.status}: {optimum.message}")
        if m.analytic and abs(row["J_star"] / row["eigen_axis_J"] - 1.0) > 1e-9:
            raise RuntimeError(f"{m.case.name}: J* {row['J_star']!r} is not the closed form "
                               f"{row['eigen_axis_J']!r}")
        rows.append(row)
        local[m.case.name] = [{k: o[k] for k in ("J", "sign", "guess")}
                              for o in optimum.local_optima]
        if progress:
            print(f"[{j + 1}/{len(members)}] {m.case.name}: J* {optimum.J:.10g} "
                  f"({optimum.solve_seconds:.1f} s)", file=sys.stderr, flush=True)
    atomic_write_text(directory / "reference.csv", _csv_text(rows))
    from solvers.core.jsonsafe import json_safe

    write_json(directory / "reference.json", {
        "library": LIBRARY_NAME, **prov, "generator": "python -m benchmark.library generate",
        "generator_seed": GENERATOR_SEED, "categories": CATEGORIES,
        "optimum_options": options.as_dict(),
        "columns": REFERENCE_COLUMNS,
        "cases": [{**row, "local_optima": json_safe(local[row["name"]])} for row in rows],
    })
    return rows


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
    from .casefile import tomllib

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
    from .casefile import tomllib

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


def _byte_identical(directory=None) -> int:
    """How many of the generated case files equal the committed bytes (for the report)."""
    directory = Path(directory or LIBRARY_DIR)
    return sum((directory / name).is_file() and (directory / name).read_bytes() == data
               for name, data in case_files().items())


# ---------------------------------------------------------------------------------------------
# Reading the library (the leaderboard's input)
# ---------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class LibraryEntry:
    """A case of a library with its reference row (typed: floats, ints, bools, None)."""

    case: Case
    path: Path
    row: dict

    @property
    def category(self) -> str:
        return self.row["category"]

    @property
    def J_star(self) -> float:
        return self.row["J_star"]


_FLOAT_COLUMNS = ("momentum_bias_Nms", "slew_angle_deg", "duration_s", "sample_period_s",
                  "J_star", "J_star_rel_error", "eigen_axis_J")
_INT_COLUMNS = ("sign", "winding", "n_local_optima")


def _typed(row, where, name):
    out = dict(row)
    for column in _FLOAT_COLUMNS:
        text = row[column]
        try:
            out[column] = None if text == "" else float(text)
        except ValueError:
            raise InputError(f"expected a number, got {text!r}", path=where,
                             field=f"{name}.{column}") from None
    for column in _INT_COLUMNS:
        try:
            out[column] = int(row[column])
        except ValueError:
            raise InputError(f"expected an integer, got {row[column]!r}", path=where,
                             field=f"{name}.{column}") from None
    if row["analytic"] not in ("true", "false"):
        raise InputError(f"expected true or false, got {row['analytic']!r}", path=where,
                         field=f"{name}.analytic")
    out["analytic"] = row["analytic"] == "true"
    return out


def load_library(directory=None, names=None) -> list[LibraryEntry]:
    """Read a library (case files and reference table) and verify it.

    Checks, each failure an :class:`InputError` naming reference.csv (or the case file) and
    the row's field: the table has the columns of :data:`REFERENCE_COLUMNS`; every case file
    exists and its :attr:`Case.sha256` is the row's ``case_sha256``; the row's status is
    certified and J* finite and positive or zero; reference.json, if present, holds the same
    rows (a value edited in one table and not the other is refused).

    Parameters
    ----------
    directory : path, optional
        Default :data:`LIBRARY_DIR`.
    names : sequence of str, optional
        Only these cases (in table order); an unknown name is an error.

    Returns
    -------
    list of LibraryEntry
    """
    directory = Path(directory or LIBRARY_DIR)
    table = directory / "reference.csv"
    if not table.is_file():
        raise InputError("no reference.csv: not a case library", path=directory)
    with open(table, newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in REFERENCE_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise InputError(f"missing column(s) {', '.join(missing)}", path=table)
        raw = list(reader)
    json_rows = None
    if (directory / "reference.json").is_file():
        try:
            data = json.loads((directory / "reference.json").read_text())
            json_rows = {r["name"]: r for r in data["cases"]}
        except (ValueError, KeyError, TypeError) as exc:
            raise InputError(f"unreadable: {exc}", path=directory / "reference.json") from None
    by_name = {r["name"]: r for r in raw}
    if names is not None:
        unknown = [n for n in names if n not in by_name]
        if unknown:
            raise InputError(f"unknown case(s) {', '.join(unknown)} (the library has "
                             f"{len(by_name)} cases, e.g. {next(iter(by_name), '')})",
                             field="--only")
        raw = [r for r in raw if r["name"] in set(names)]
    entries = []
    for r in raw:
        name = r["name"]
        row = _typed(r, table, name)
        path = directory / f"{name}.toml"
        if not path.is_file():
            raise InputError(f"no case file {path.name} beside the table", path=table,
                             field=f"{name}")
        case = load_case(path)
        if case.sha256 != row["case_sha256"]:
            raise InputError(f"case file {path.name} has sha256 {case.sha256[:16]}..., the "
                             f"table records {row['case_sha256'][:16]}...: the case or its "
                             "reference row was changed", path=table,
                             field=f"{name}.case_sha256")
        if row["status"] != "certified":
            raise InputError(f"status {row['status']!r}: only certified optima are references",
                             path=table, field=f"{name}.status")
        if row["J_star"] is None or not math.isfinite(row["J_star"]) or row["J_star"] < 0:
            raise InputError(f"J_star {row['J_star']!r} is not a cost", path=table,
                             field=f"{name}.J_star")
        if json_rows is not None:
            other = json_rows.get(name)
            if other is None:
                raise InputError("row missing from reference.json", path=table, field=name)
            for column in REFERENCE_COLUMNS:
                in_json = str(_csv_value(other.get(column)))
                if in_json != r[column]:
                    raise InputError(f"{r[column]!r} here, {in_json!r} in reference.json: the "
                                     "tables disagree (one was edited)", path=table,
                                     field=f"{name}.{column}")
        entries.append(LibraryEntry(case, path, row))
    return entries


# ---------------------------------------------------------------------------------------------
def main(argv=None) -> int:
    """``python -m benchmark.cases.library generate|check [--dir DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m benchmark.cases.library",
                                     description=f"Generate or check {LIBRARY_NAME}.")
    parser.add_argument("action", choices=("generate", "check"),
                        help="generate: write the case files and solve the reference table; "
                             "check: verify the generator reproduces the case files (no solve)")
    parser.add_argument("--dir", default=None, help=f"library directory (default {LIBRARY_DIR})")
    args = parser.parse_args(argv)
    if args.action == "check":
        bad = check_library(args.dir)
        for changes in bad.values():
            for change in changes:
                print(f"differs: {change}", file=sys.stderr)
        total = len(library_cases())
        print(f"{total - len(bad)} of {total} case files reproduced (every value; floats to "
              f"{CHECK_RTOL:g} relative); {_byte_identical(args.dir)} of {total} byte for byte")
        return 1 if bad else 0
    rows = write_library(args.dir)
    print(f"wrote {len(rows)} cases and reference.csv, reference.json under "
          f"{args.dir or LIBRARY_DIR}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
