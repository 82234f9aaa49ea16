"""Where a law class comes from, and the check that it is one: specs and their errors.

A ``module:Class`` spec imports the module; a ``path/to/file.py:Class`` spec executes the file
(again only when its content changed); the class found is checked against the contract of
:class:`~solvers.laws.base.SlewLaw` (:func:`checked_law_class`). A failure is a
:class:`LawSpecError`, one line naming the law and what is wrong. The registry
(:mod:`solvers.laws.registry`) resolves names, entry points and options on top of this.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import os
import re
import sys

from .base import SlewLaw

__all__ = ["LawSpecError", "LawOptionError", "LawPluginWarning", "REQUIRED_METHODS",
           "checked_law_class", "import_law_spec", "load_law_file", "exception_line"]

#: Methods a law must implement (the rest have defaults in :class:`SlewLaw`).
REQUIRED_METHODS = ("update_times", "update", "command")


class LawSpecError(ValueError):
    """A law name, spec or option that does not give a usable law (one line: which, and why)."""


class LawOptionError(LawSpecError):
    """An option that no law of the run takes (a :class:`LawSpecError`)."""


class LawPluginWarning(UserWarning):
    """An installed plug-in that cannot be loaded, skipped because no one asked for it by name."""


def exception_line(exc):
    """One line naming an exception: ``"Type: first line of its message"``.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    str
    """
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def load_law_file(path):
    """Execute the Python file ``path`` as a module, again only when its content changed.

    The module is named after the file and a digest of its path and content and registered in
    ``sys.modules`` (dataclasses and pickling look classes up there).

    Parameters
    ----------
    path : str
        Absolute path of the file.

    Returns
    -------
    module
    """
    with open(path, "rb") as fh:
        digest = hashlib.sha256(path.encode() + b"\0" + fh.read()).hexdigest()[:12]
    mod_name = ("slewbench_plugin_" + re.sub(r"\W", "_", os.path.splitext(
        os.path.basename(path))[0]) + "_" + digest)
    module = sys.modules.get(mod_name)
    if module is None:
        loader_spec = importlib.util.spec_from_file_location(mod_name, path)
        module = importlib.util.module_from_spec(loader_spec)
        sys.modules[mod_name] = module  # dataclasses and pickling look classes up here
        try:
            loader_spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[mod_name]
            raise
    return module


def import_law_spec(spec):
    """The object a ``module:Class`` or ``path/to/file.py:Class`` spec names (not checked).

    Parameters
    ----------
    spec : str
        ``module:attr`` (an importable module) or ``file.py:attr``; ``attr`` may be dotted.

    Returns
    -------
    object

    Raises
    ------
    LawSpecError
        A malformed spec, a missing file, an import that fails, a missing attribute.
    """
    module_part, _, attr = spec.rpartition(":")
    if not module_part or not attr:
        raise LawSpecError(f"law {spec!r}: expected 'module:Class' or 'path/to/file.py:Class'")
    try:
        if module_part.endswith(".py") or os.sep in module_part or "/" in module_part:
            path = os.path.abspath(module_part)
            if not os.path.isfile(path):
                raise LawSpecError(f"law {spec!r}: no such file {module_part!r}")
            module = load_law_file(path)
        else:
            module = importlib.import_module(module_part)
    except LawSpecError:
        raise
    except Exception as exc:  # noqa: BLE001 - any import failure is the plug-in's, one line
        raise LawSpecError(f"law {spec!r}: cannot import {module_part!r}: "
                           f"{exception_line(exc)}") from None
    try:
        obj = module
        for part in attr.split("."):
            obj = getattr(obj, part)
    except AttributeError:
        raise LawSpecError(f"law {spec!r}: {module_part!r} has no attribute {attr!r}") from None
    return obj


def checked_law_class(label, cls):
    """``cls`` if it is a law class: a :class:`SlewLaw` subclass implementing the contract.

    Parameters
    ----------
    label : str
        How the law was asked for (for the message).
    cls : object
        The candidate.

    Returns
    -------
    type

    Raises
    ------
    LawSpecError
        Not a subclass of :class:`SlewLaw`, a required method not implemented
        (:data:`REQUIRED_METHODS`), or a bad ``prior_samples``.
    """
    if not (inspect.isclass(cls) and issubclass(cls, SlewLaw)):
        raise LawSpecError(f"law {label!r}: {cls!r} is not a subclass of solvers.laws.SlewLaw")
    missing = [m for m in REQUIRED_METHODS
               if getattr(cls, m, None) is getattr(SlewLaw, m) or not callable(getattr(cls, m))]
    if missing:
        raise LawSpecError(f"law {label!r}: {cls.__name__} does not implement "
                           f"{', '.join(m + '()' for m in missing)} (see solvers.laws)")
    if not isinstance(cls.prior_samples, int) or cls.prior_samples < 0:
        raise LawSpecError(f"law {label!r}: prior_samples must be a non-negative int, "
                           f"got {cls.prior_samples!r}")
    return cls
