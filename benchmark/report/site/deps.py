"""Everything the site takes from the rest of slewbench, in one place.

The site is a reader of result files; the few functions it needs from the other benchmark
modules (atomic writes and provenance, the case-file reader, the library, the simulators, the
optimum cache and the committed figures' code) are imported here and nowhere else in
``benchmark.report.site``, so a move of those modules needs an edit of this file only.
"""

from __future__ import annotations

from solvers import __version__  # noqa: F401

from ...io import atomic_write_bytes, atomic_write_text, provenance  # noqa: F401


def load_case(path):
    """A case file (:func:`benchmark.cases.casefile.load_case`)."""
    from ...cases.casefile import load_case as _load

    return _load(path)


def resolve_case(arg):
    """The case file a name or path means (:func:`benchmark.cases.casefile.resolve_case`)."""
    from ...cases.casefile import resolve_case as _resolve

    return _resolve(arg)


def library_dir():
    """The library shipped with this tree (``cases/library``)."""
    from ...cases.library import LIBRARY_DIR

    return LIBRARY_DIR


def reference_options():
    """The optimum options of the library's J* (:func:`benchmark.cases.library.reference_options`)."""
    from ...cases.library import reference_options as _ref

    return _ref()


def cached_optimum(case, options, cache_dir):
    """The optimum through the on-disk cache (:func:`benchmark.optimum_cache.cached_optimum`)."""
    from ...optimum_cache import cached_optimum as _cached

    return _cached(case, options, cache_dir)


def default_cache_dir():
    """The optimum cache directory (``$SLEWBENCH_CACHE/optima`` or the user cache)."""
    from ...cli.options import default_cache_dir as _default

    return _default()


def pareto_figure(board):
    """The leaderboard's gap-against-cost figure, as committed (:func:`benchmark.report.figures.pareto_figure`)."""
    from ..figures import pareto_figure as _pareto

    return _pareto(board)


def law_styles():
    """The committed figures' line style per law (a default one for any other law)."""
    from ..figures.common import STYLE

    return STYLE


def input_error(message, field=None):
    """The error the command line reports as one line with exit 2."""
    from ...errors import InputError

    return InputError(field=field, message=message)
