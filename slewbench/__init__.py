"""slewbench from Python: load a case, run the laws and the optimum, get records and histories.

The same computation as ``slewbench run`` (:func:`benchmark.run.run_case`, with the options
of the command line built by the command line's own code), returned as Python objects
instead of files::

    import slewbench
    result = slewbench.run("paper-1", laws="lagrange,osculating")
    print(result.table_markdown())
    h = result.history("lagrange")            # t [s], q, w [rad/s], M [N m], ...
    print(h["t"][-1], result.records[0]["laws"]["lagrange"]["J_M"])
    fig = slewbench.plot(result)              # torque, angle and rate error against time

A law of your own enters as a class (or a spec string), with options as a dict::

    result = slewbench.run("paper-1", laws=[MyLaw, "lagrange"],
                           law_options={"my-law": {"gain": 12.0}})
    result = slewbench.run("paper-1", laws={MyLaw: {"gain": 12.0}, "lagrange": {}})

Conventions (``docs/conventions.md``): quaternions ``[x, y, z, w]`` scalar last, inertial to
body; body rates in body axes. Histories are in SI units and radians (rad/s, N m); the records
follow ``summary.json`` (degrees and deg/s where the key says so, J_M in N^2 m^2 s).
Bad input raises :class:`benchmark.errors.InputError` naming the argument (``laws``,
``law_options``, ``noise_arcsec``...), as the command line names its flags.
"""

from benchmark.errors import InputError
from solvers import __version__

__all__ = ["load_case", "run", "plot", "Result", "InputError", "__version__"]


def load_case(case=None, **parameters):
    """A :class:`solvers.core.case.Case` from a built-in name, a case file, or parameters.

    Parameters
    ----------
    case : str, os.PathLike, dict or Case, optional
        ``"paper-1"`` (a shipped case, ``cases/paper-1.toml``), a path to a TOML case file, a
        dict with the case-file schema (``name``, ``body``, ``slew`` tables; rates in deg/s),
        or a Case (returned as is).
    **parameters
        Instead of ``case``: the case-file tables as keywords, e.g.
        ``load_case(name="mine", body={"inertia": [1, 2, 3]}, slew={...})``.

    Returns
    -------
    Case
    """
    from benchmark.cases.casefile import case_from_dict, load_case as _load, resolve_case
    from solvers.core.case import Case

    if case is None:
        if not parameters:
            raise InputError("give a case name, a path, a dict or the case-file tables")
        return case_from_dict(parameters)
    if parameters:
        raise InputError("give either a case or keyword parameters, not both")
    if isinstance(case, Case):
        return case
    if isinstance(case, dict):
        return case_from_dict(case)
    return _load(resolve_case(case))


class Result:
    """What :func:`run` returns.

    Attributes
    ----------
    summary : dict
        The content of ``summary.json`` (``version``, ``git_commit``, ``options``, ``cases``).
    records : list of dict
        ``summary["cases"]``: one record per case, with ``laws.<law>`` metrics and gaps and the
        ``optimum`` entry.
    outcomes : list of dict
        The raw outcomes of :func:`benchmark.run.run_case` (simulation and optimum objects).
    """

    def __init__(self, summary, outcomes):
        self.summary = summary
        self.records = summary["cases"]
        self.outcomes = outcomes

    def table(self):
        """One dict per case and law (and optimum): the rows ``slewbench run`` prints."""
        from benchmark.report.tables import summary_rows

        return summary_rows(self.summary)

    def table_markdown(self):
        """The result table as Markdown (as in ``results/paper/table.md``)."""
        from benchmark.report.tables import format_markdown

        return format_markdown(self.summary)

    def outcome(self, case=None):
        """The raw outcome of ``case`` (a name; the first case by default)."""
        names = [o["case"].name for o in self.outcomes]
        name = names[0] if case is None else case
        if name not in names:
            raise KeyError(f"no case {name!r}; run had {names}")
        return self.outcomes[names.index(name)]

    def history(self, law, case=None):
        """Time history of ``law`` (or ``"optimum"``) on ``case`` (the first one by default).

        ``law`` is the law's name in the results (its registry name), or the class or spec
        given to :func:`run`. Returns a dict of numpy arrays: ``t`` (n,) s, ``q`` (n, 4),
        ``w`` (n, 3) rad/s, ``M`` (n, 3) N m and, for the laws, ``w_dot`` and (lagrange)
        ``w_des``, ``w_dot_des``.
        """
        import numpy as np

        outcome = self.outcome(case)
        law = _law_name(law)
        if law == "optimum":
            opt = outcome.get("optimum")
            if opt is None or not getattr(opt, "trajectory", None):
                raise KeyError("the optimum was not solved (optimum=False) or failed")
            return {k: np.asarray(v, float) for k, v in opt.trajectory.items()}
        if law not in outcome["laws"]:
            raise KeyError(f"law {law!r} was not run; ran {list(outcome['laws'])}")
        return dict(outcome["laws"][law].history)


def _law_name(law):
    if isinstance(law, str) and (law == "optimum" or ":" not in law):
        return law
    from solvers.laws import resolve_law

    return resolve_law(law).name


def run(cases, laws="lagrange,osculating", optimum=True, max_solve_seconds=None,
        noise_arcsec=0.0, seed=0, cache_dir=None, no_cache=False, law_options=None):
    """Run laws (and the certified optimum) on one or more cases, as ``slewbench run`` does.

    Parameters
    ----------
    cases : case or list of cases
        Anything :func:`load_case` accepts, or a list of them.
    laws : str, sequence or dict
        ``"lagrange,osculating"``; a sequence of names, specs (``"mypkg.laws:MyLaw"``) and law
        classes (``[MyLaw, "lagrange"]``, used as given: a class redefined in a notebook is the
        new one); or ``{law: {option: value}}``.
    optimum : bool
        Solve the optimum and the gaps (``--no-optimum`` when False).
    max_solve_seconds, noise_arcsec, seed, cache_dir, no_cache
        As the command-line options of the same names; the cache defaults to the command
        line's (``$SLEWBENCH_CACHE`` or ``~/.cache/slewbench/optima``).
    law_options : dict, optional
        ``{law name: {option: value}}`` (the law's registry name, e.g. ``"osculating-fd"``),
        as ``--law-option``; recorded in the results.

    Returns
    -------
    Result

    Raises
    ------
    InputError
        Naming the argument: an unknown law or option, two laws of one name, a bad value.
    """
    from argparse import Namespace
    from pathlib import Path

    from benchmark.cli.options import run_options
    from benchmark.io import json_safe, provenance
    from benchmark.run import run_case

    if isinstance(cases, (str, Path, dict)) or not hasattr(cases, "__iter__"):
        cases = [cases]
    loaded = [load_case(c) for c in cases]
    if law_options is not None and not (isinstance(law_options, dict) and all(
            isinstance(v, dict) for v in law_options.values())):
        raise InputError("expected {law name: {option: value}}", field="law_options")
    args = Namespace(laws=laws, law_option=law_options or {}, no_optimum=not optimum,
                     max_solve_seconds=max_solve_seconds, noise_arcsec=noise_arcsec,
                     seed=seed, cache_dir=cache_dir, no_cache=no_cache)
    options = run_options(args, flag=lambda name: name + "s" if name == "law_option" else name)
    outcomes = [run_case(case, options) for case in loaded]
    summary = {**provenance(), "options": options.as_dict(),
               "cases": json_safe([o["entry"] for o in outcomes])}
    return Result(summary, outcomes)


def plot(result, case=None, laws=None, path=None):
    """Time histories of one case of a :func:`run` result: torque, angle and rate error.

    Parameters
    ----------
    result : Result
        What :func:`run` returned.
    case : str, optional
        The case's name (default the first case).
    laws : sequence, optional
        Names (or classes) of the laws to draw, ``"optimum"`` included; default every law that
        ran ``"ok"`` and the optimum when it was solved.
    path : str or os.PathLike, optional
        Also save the figure there (the format from the suffix: ``.png``, ``.pdf``, ``.svg``).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels against t (s): ``|M|`` (N m), the eigen-angle between q(t) and qT (deg)
        and ``|w(t) - wT|`` (deg/s, body axes).
    """
    from benchmark.report.figures import history_figure

    names = None if laws is None else [_law_name(law) for law in laws]
    fig = history_figure(result.outcome(case), names)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
