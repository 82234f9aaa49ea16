"""Finding laws: built-in names, installed plug-ins, specs, classes; and a law with its options.

A law is chosen by

* a **built-in name** (:data:`LAW_NAMES`);
* the name of an **entry point** of the group ``slewbench.laws`` (an installed package's
  ``[project.entry-points."slewbench.laws"]``), loaded only when asked for;
* a **spec** ``module:Class`` (importable module) or ``path/to/file.py:Class``;
* from Python, the **class** itself (or an instance, whose class is taken).

:func:`resolve_law` turns any of these, with the law's options, into a :class:`LawSpec`: the
law's registry name (what results, tables and file names call it), where it came from, the
class and the validated options. Every front end (``run``, ``sweep``, ``sensitivity``,
``leaderboard``, :func:`slewbench.run`) resolves its laws once with :func:`resolve_laws` and
hands the specs on; the simulators construct the law with :meth:`LawSpec.build`. How a spec is
imported and a class checked is :mod:`solvers.laws.specs`.

Registry names
    A built-in's name, an entry point's name; for a spec or a class, the class's ``name``
    attribute, or its ``__name__`` when it has none. The name is made safe as a file name
    (characters other than letters, digits, ``.``, ``_`` and ``-`` become ``-``), so a spec
    ``/abs/path/pd.py:PlainPD`` writes ``PlainPD.csv`` under the output directory, never beside
    its source. Two laws of one run that resolve to the same name are an error.

Options
    A law's options are the keyword parameters of its constructor after ``cases``
    (:func:`law_option_defaults`). An option the constructor does not take is an error naming
    the law, the option and the valid ones, before any work is done. A constructor that takes
    ``**kwargs`` is trusted to check its own.

Nothing is cached by spec: a ``module:Class`` spec reads the class from the imported module
each time (a notebook that redefines a class gets the new one), a ``file.py:Class`` spec
executes the file again when its content changed, and a class passed from Python is used as
it is. Only entry points, which cannot change within a process, are loaded once.

An unknown or broken law raises :class:`LawSpecError` (a ``ValueError``) with one line naming
the law and what is wrong.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import re
import warnings

from ..core.names import unknown_name_message
from .base import SlewLaw
from .specs import (
    LawOptionError,
    LawPluginWarning,
    LawSpecError,
    checked_law_class,
    exception_line,
    import_law_spec,
)

__all__ = ["LawSpecError", "LawOptionError", "LawSpec", "LawPluginWarning", "get_law", "resolve_law",
           "resolve_laws", "registered_laws", "available_laws", "law_option_defaults",
           "law_file_name", "BUILTIN_LAWS", "LAW_NAMES", "DEFAULT_LAWS", "ENTRY_POINT_GROUP"]

#: The built-in laws: registry name -> ``module:Class`` (imported only when asked for).
BUILTIN_LAWS = {
    "lagrange": "solvers.laws.lagrange:LagrangeLaw",
    "osculating": "solvers.laws.osculating:OsculatingLaw",
    "osculating-fd": "solvers.laws.osculating_fd:OsculatingFDLaw",
    "quaternion-feedback": "solvers.laws.quaternion_feedback:QuaternionFeedbackLaw",
    "eigen-axis-ramp": "solvers.laws.eigen_axis_ramp:EigenAxisRampLaw",
    "tvlqr": "solvers.planners.tvlqr:TVLQRLaw",
    "nmpc": "solvers.planners.nmpc:NMPCLaw",
}
#: The built-in laws' names.
LAW_NAMES = tuple(BUILTIN_LAWS)
#: The laws a run, a study or a sweep uses when none are named (the paper's two).
DEFAULT_LAWS = ("lagrange", "osculating")
#: Entry-point group under which installed packages register laws (``name = "pkg.mod:Class"``).
ENTRY_POINT_GROUP = "slewbench.laws"
def installed_entry_points():
    """The installed entry points of :data:`ENTRY_POINT_GROUP`, by name (not loaded).

    Returns
    -------
    dict
        Name -> ``importlib.metadata.EntryPoint``; empty when the metadata cannot be read.
    """
    from importlib.metadata import entry_points

    try:
        return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}
    except Exception:  # noqa: BLE001 - a broken distribution must not hide the built-ins
        return {}


def available_laws():
    """Names :func:`get_law` accepts without a spec: built-ins, then installed plug-ins.

    Returns
    -------
    tuple of str
        Built-in names (:data:`LAW_NAMES`) followed by the entry-point names (not loaded).
    """
    return LAW_NAMES + tuple(sorted(n for n in installed_entry_points() if n not in LAW_NAMES))


_ENTRY_POINTS_LOADED: dict = {}


def _load_entry_point(name, ep):
    if name not in _ENTRY_POINTS_LOADED:
        try:
            cls = ep.load()
        except Exception as exc:  # noqa: BLE001 - the plug-in's failure, one line
            raise LawSpecError(f"law {name!r}: entry point {ep.value!r} failed to load: "
                               f"{exception_line(exc)}") from None
        _ENTRY_POINTS_LOADED[name] = checked_law_class(name, cls)
    return _ENTRY_POINTS_LOADED[name]


def get_law(name: str):
    """Law class by built-in name, entry-point name or ``module:Class`` / ``file.py:Class`` spec.

    Parameters
    ----------
    name : str
        A built-in name (:data:`LAW_NAMES`), an installed entry point of the group
        ``slewbench.laws``, or a spec containing ``:``.

    Returns
    -------
    type
        The :class:`SlewLaw` subclass (never modified; its registry name is
        :attr:`LawSpec.name` of :func:`resolve_law`).

    Raises
    ------
    LawSpecError
        Unknown name (the message suggests the nearest valid one), or a plug-in that cannot
        be imported or does not implement the contract (the message says which method).
    """
    if not isinstance(name, str) or not name.strip():
        raise LawSpecError(f"law {name!r}: expected a law name or a 'module:Class' spec")
    name = name.strip()
    if name in BUILTIN_LAWS:
        module, _, attr = BUILTIN_LAWS[name].partition(":")
        return getattr(importlib.import_module(module), attr)
    if ":" in name:
        return checked_law_class(name, import_law_spec(name))
    eps = installed_entry_points()
    if name not in eps:
        raise LawSpecError(unknown_name_message(name, available_laws(), "law"))
    return _load_entry_point(name, eps[name])


def law_file_name(name: str) -> str:
    """``name`` made safe as a file name: runs of other characters than ``[A-Za-z0-9._-]`` -> ``-``.

    Parameters
    ----------
    name : str
        A law's name.

    Returns
    -------
    str
        The safe name (no path separator, no leading dot).
    """
    return re.sub(r"[^A-Za-z0-9._-]+", "-", str(name)).strip("-.")


def law_option_defaults(cls):
    """The options a law's constructor takes, with their defaults.

    Parameters
    ----------
    cls : type
        A :class:`SlewLaw` subclass.

    Returns
    -------
    dict or None
        Option name -> default (``inspect.Parameter.empty`` for a required option), in the
        constructor's order; ``None`` when the constructor takes ``**kwargs`` (the law checks
        its own options).
    """
    if cls.__init__ is SlewLaw.__init__:
        return {}
    params = list(inspect.signature(cls.__init__).parameters.values())[2:]  # self, cases
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return None
    return {p.name: p.default for p in params
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def _describe_options(defaults):
    if not defaults:
        return "it takes no options"
    return "valid options: " + ", ".join(
        k if v is inspect.Parameter.empty else f"{k} (default {v!r})" for k, v in defaults.items())


@dataclasses.dataclass(frozen=True, eq=False)
class LawSpec:
    """One law chosen for a run: its registry name, its source, its class and its options.

    Attributes
    ----------
    name : str
        Registry name (module docstring): the key of the law in results and tables and the
        stem of its files.
    source : str
        What was asked for: a built-in or entry-point name, a ``module:Class`` or
        ``file.py:Class`` spec, or ``module.QualName`` of a class given from Python.
    options : dict
        The options given (validated names; the law's own defaults are not repeated).
    law_class : type
        The :class:`SlewLaw` subclass.
    """

    name: str
    source: str
    options: dict
    law_class: type = dataclasses.field(repr=False)

    def build(self, cases):
        """The law constructed on ``cases`` with :attr:`options`, named :attr:`name`.

        Parameters
        ----------
        cases : CaseBatch, Case or sequence of Case
            The slews.

        Returns
        -------
        SlewLaw
        """
        law = self.law_class(cases, **self.options)
        if law.name != self.name:
            law.name = self.name  # an instance attribute: the class is never modified
        return law

    @property
    def class_path(self) -> str:
        """``module.QualName`` of the law class (recorded in results)."""
        return f"{self.law_class.__module__}.{self.law_class.__qualname__}"

    def as_dict(self) -> dict:
        """The spec as recorded in results files.

        Returns
        -------
        dict
            ``name``, ``source``, ``class`` and ``options``.
        """
        return {"name": self.name, "source": self.source, "class": self.class_path,
                "options": dict(self.options)}

    def __eq__(self, other):
        return (isinstance(other, LawSpec) and (self.name, self.source, self.law_class)
                == (other.name, other.source, other.law_class) and self.options == other.options)

    def __hash__(self):
        return hash((self.name, self.source))

    def __reduce__(self):
        # a spec string re-resolves in another process (a worker); a class from Python is
        # pickled by reference, which works wherever its module can be imported
        if self.source != _class_source(self.law_class):
            return (_rebuild, (self.source, self.options, self.name))
        return (LawSpec, (self.name, self.source, self.options, self.law_class))


def _rebuild(source, options, name):
    spec = resolve_law(source, options)
    return dataclasses.replace(spec, name=name) if spec.name != name else spec


def _class_source(cls):
    return f"{cls.__module__}.{cls.__qualname__}"


def resolve_law(law, options=None, argument="laws"):
    """A :class:`LawSpec` from a name, spec, class, instance or spec, with validated options.

    Parameters
    ----------
    law : str, type, SlewLaw or LawSpec
        What to run (module docstring). An instance stands for its class (its state is not
        used); a :class:`LawSpec` gets ``options`` added to its own.
    options : dict, optional
        The law's options (constructor keywords).
    argument : str
        How the caller names the argument in messages (``"--laws"`` on the command line).

    Returns
    -------
    LawSpec

    Raises
    ------
    LawSpecError
        Unknown or broken law, a name that is not a usable file name, or an option the law
        does not take (naming the valid ones).
    """
    options = dict(options or {})
    if isinstance(law, LawSpec):
        spec = law
        options = {**spec.options, **options}
        cls, name, source = spec.law_class, spec.name, spec.source
    elif isinstance(law, str):
        law = law.strip()
        cls = get_law(law)
        source = law
        if law in LAW_NAMES or ":" not in law:
            name = law
        else:
            name = law_file_name(getattr(cls, "name", "") or cls.__name__)
    else:
        if isinstance(law, SlewLaw):
            law = type(law)
        label = getattr(law, "__qualname__", repr(law))
        cls = checked_law_class(label, law)
        source = _class_source(cls)
        name = law_file_name(getattr(cls, "name", "") or cls.__name__)
    if not name:
        raise LawSpecError(f"{argument}: law {source!r} has no usable name (set the class "
                           f"attribute 'name')")
    if not all(isinstance(k, str) for k in options):
        raise LawOptionError(f"law {name!r}: option names must be strings, got "
                           f"{sorted(map(repr, options))}")
    defaults = law_option_defaults(cls)
    if defaults is not None:
        unknown = sorted(k for k in options if k not in defaults)
        if unknown:
            raise LawOptionError(f"law {name!r}: unknown option{'s' if len(unknown) > 1 else ''} "
                                 f"{', '.join(map(repr, unknown))}; "
                                 f"{_describe_options(defaults)}")
    return LawSpec(name=name, source=source, options=options, law_class=cls)


def resolve_laws(laws, options=None, argument="laws"):
    """Resolve the laws of one run: names unique, every option addressed to one of them.

    Parameters
    ----------
    laws : str, sequence or dict
        ``"lagrange,mypkg.laws:MyLaw"`` (comma-separated), a sequence of anything
        :func:`resolve_law` takes, or a dict ``{law: {option: value}}``.
    options : dict, optional
        ``{registry name: {option: value}}``, merged over the options of ``laws``.
    argument : str
        How the caller names the argument in messages (``"--laws"``, ``"laws"``).

    Returns
    -------
    tuple of LawSpec
        In the order given.

    Raises
    ------
    LawSpecError
        No law, an unknown or broken one, two that resolve to the same name, an option for a
        law that is not run, or an option a law does not take.
    """
    if isinstance(laws, str):
        items = [(s.strip(), {}) for s in laws.split(",") if s.strip()]
    elif isinstance(laws, dict):
        items = [(k, dict(v or {})) for k, v in laws.items()]
    else:
        try:
            items = [(law, {}) for law in laws]
        except TypeError:
            items = [(laws, {})]
    if not items:
        raise LawSpecError(f"{argument}: no law given")
    specs = []
    for law, opts in items:
        try:
            specs.append(resolve_law(law, opts, argument))
        except LawSpecError as exc:
            raise type(exc)(f"{argument}: {exc}") from None
    names = [s.name for s in specs]
    for name in set(names):
        if names.count(name) > 1:
            sources = [s.source for s in specs if s.name == name]
            raise LawSpecError(f"{argument}: {len(sources)} laws resolve to the name {name!r} "
                               f"({', '.join(sources)}); their results would overwrite each "
                               f"other")
    extra = dict(options or {})
    for name in extra:
        if name not in names:
            raise LawOptionError(f"options for {name!r}, which is not among the laws run: "
                                 + unknown_name_message(name, names, "law"))
    return tuple(resolve_law(s, extra.get(s.name), argument) if s.name in extra else s
                 for s in specs)


_WARNED: set = set()


def registered_laws(on_broken=None):
    """Every registered law: the built-ins and each installed plug-in that loads.

    A plug-in that cannot be loaded is reported once per process (``on_broken(message)``, by
    default a :class:`LawPluginWarning`) and left out: it must not stop a run that did not ask
    for it. Asked for by name, the same plug-in is an error (:func:`get_law`).

    Parameters
    ----------
    on_broken : callable, optional
        Called with the one-line message of each broken plug-in.

    Returns
    -------
    tuple of LawSpec
    """
    specs = []
    for name in available_laws():
        try:
            specs.append(resolve_law(name))
        except LawSpecError as exc:
            message = f"{exc} (skipped: it was not asked for by name)"
            if message not in _WARNED:
                _WARNED.add(message)
                if on_broken is None:
                    warnings.warn(message, LawPluginWarning, stacklevel=2)
                else:
                    on_broken(message)
    return tuple(specs)
