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

The package's modules, one job each: :mod:`~benchmark.cases.library.definition` (what the
library is), :mod:`~benchmark.cases.library.generate` (its members, case files and reference
table), :mod:`~benchmark.cases.library.check` (the generator still reproduces the files),
:mod:`~benchmark.cases.library.load` (the files, verified, for the leaderboards) and
:mod:`~benchmark.cases.library.command` (``python -m benchmark.cases.library``).
"""

from .check import CHECK_RTOL, MISSING, FieldChange, check_library, compare_case_files
from .command import main
from .definition import (CATEGORIES, GENERATOR_SEED, LIBRARY_DIR, LIBRARY_NAME,
                         REFERENCE_COLUMNS, LibraryCase, closed_form_J, reference_options)
from .generate import case_files, library_cases, optimum_winding, reference_row, write_library
from .load import LibraryEntry, load_library

__all__ = ["LIBRARY_NAME", "LIBRARY_DIR", "GENERATOR_SEED", "CATEGORIES", "REFERENCE_COLUMNS",
           "reference_options", "LibraryCase", "LibraryEntry", "library_cases", "case_files",
           "optimum_winding", "reference_row", "write_library", "check_library",
           "compare_case_files", "FieldChange", "CHECK_RTOL", "MISSING",
           "load_library", "closed_form_J", "main"]
