"""What slewbench library v1 is: its name, directory, seed, categories, reference columns and
optimum options, a member (:class:`LibraryCase`) and the closed-form optima."""

from __future__ import annotations

import dataclasses

import numpy as np

from solvers.core.case import Case

from ...io import REPO_ROOT
from ..stress_cases import eigen_axis_cost

__all__ = ["LIBRARY_NAME", "LIBRARY_DIR", "GENERATOR_SEED", "CASES_PER_CATEGORY", "CATEGORIES",
           "REFERENCE_COLUMNS", "reference_options", "reference_text", "LibraryCase",
           "closed_form_J"]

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


def reference_text(value):
    """A value of the reference table as its text in ``reference.csv`` (None empty, booleans
    ``true``/``false``, floats by ``repr``; the rule ``reference.json`` is compared by).

    Parameters
    ----------
    value : object

    Returns
    -------
    str or object
        The text, or ``value`` itself when it is already written as is (str, int).
    """
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return value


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
