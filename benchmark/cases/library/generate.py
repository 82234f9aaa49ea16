"""Generating the library: its members (seeded, then frozen), their case files, and the
reference table of certified optima (``python -m benchmark.cases.library generate``)."""

from __future__ import annotations

import csv
import hashlib
import io
import sys
from pathlib import Path

import numpy as np

from solvers.core.attitude import (nearest_branch, quat_conjugate, quat_from_rotvec,
                                   quat_multiply, relative_rotvec, rotvec_from_quat)

from ..casefile import dump_case, load_case
from ..random_cases import random_case
from ..stress_cases import SHAPES
from .definition import (CASES_PER_CATEGORY, CATEGORIES, GENERATOR_SEED, LIBRARY_DIR,
                         LIBRARY_NAME, REFERENCE_COLUMNS, LibraryCase, reference_options,
                         reference_text)

__all__ = ["library_cases", "case_files", "optimum_winding", "reference_row", "write_library"]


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
    # frozen with library v1's case files (check compares every value): the generator's
    # module name then, benchmark.library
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
        writer.writerow([reference_text(row[c]) for c in REFERENCE_COLUMNS])
    return buffer.getvalue()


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

    from ...io import atomic_write_bytes, atomic_write_text, provenance, write_json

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
        # the generator as reference.json records it for library v1 (now benchmark.cases.library)
        "library": LIBRARY_NAME, **prov, "generator": "python -m benchmark.library generate",
        "generator_seed": GENERATOR_SEED, "categories": CATEGORIES,
        "optimum_options": options.as_dict(),
        "columns": REFERENCE_COLUMNS,
        "cases": [{**row, "local_optima": json_safe(local[row["name"]])} for row in rows],
    })
    return rows
