"""Closed-loop slew laws behind one contract, driven by one simulation loop.

A law is written once, on arrays with a leading **case axis** of length ``n`` (a single case is
a batch of one). Both simulators, the adaptive reference
(:func:`solvers.simulators.simulate.simulate`, DOP853 per segment) and the batched one
(:func:`solvers.simulators.batch.simulate_batch`, fixed-step RK4), drive the same law object
through the same loop (:func:`solvers.simulators.loop.run_loop`); the integrator is the only
difference between them. Everything a law decides lives in the law: its measurement times,
its guidance, its branch bookkeeping, when it freezes, when it diverges. Everything about
measuring lives in the loop: the noise draws (and their order), the torque-free backward coast
that gives the attitudes before t = 0, the dead-case bookkeeping.

Contract of a law (in the spirit of scipy's ``OdeSolver``)
----------------------------------------------------------
Conventions: quaternions ``[x, y, z, w]`` (scalar last), inertial to body; body rates, angular
accelerations and torques in body axes; SI units (s, rad, N m, kg m^2). Shapes below: ``n`` is
the number of cases of the batch.

Construction
    ``Law(cases, **options)`` with ``cases`` a :class:`~solvers.core.case.CaseBatch` (a
    :class:`~solvers.core.case.Case` or a sequence of cases is converted by the base class).
    All cases of a batch share ``duration`` T and ``sample_period`` dt. Unknown options raise
    ``TypeError``. :meth:`SlewLaw.options` returns the options that change the law's output
    (recorded in result files).

Attributes (class attributes, or set by the constructor; read from the constructed law)
    ``name`` (str), the registry name; ``uses_rate`` (bool), whether :meth:`SlewLaw.update`
    receives the measured body rate (attitude-only laws receive ``None``); ``prior_samples``
    (int), how many attitudes before t = 0 the law needs (``q(-dt)``, ``q(-2 dt)``, ...).

What the simulator calls, in order
    1. :meth:`SlewLaw.update_times` once: sorted times in ``[0, T)``, the first 0, common to
       the batch. The simulator integrates the rigid body separately over each segment between
       consecutive update times (and T), so a command only has to be smooth *within* a segment.
    2. If ``prior_samples = p > 0``, :meth:`SlewLaw.start` once with the measured attitudes at
       ``-p dt, ..., -dt`` (shape ``(n, p, 4)``, oldest first). They come from a torque-free
       coast backwards from (q0, w0) (the body coasted before the slew started), measured with
       the same noise model as every other measurement.
    3. At each update time ``t_k``, :meth:`SlewLaw.update` with the measured attitude
       ``(n, 4)`` and, when ``uses_rate``, the body rate ``(n, 3)``. It returns ``None`` when
       every case is healthy, or a sequence of ``n`` strings, empty for a healthy case and the
       reason for a case whose guidance is undefined from ``t_k`` on (**divergence**: e.g. the
       rotation vector reaching the 2 pi singularity of Eq 3, or non-finite values). The loop
       records such a case as ``status = "diverged"`` at ``t_k`` with that reason, stops
       integrating it and never puts a NaN in a table; whatever the law returns for a diverged
       row afterwards is discarded (its torque is zeroed, its state parked). Raising
       :class:`LawDiverged` diverges every case of the batch.
    4. Within the segment ``[t_k, t_{k+1})``, :meth:`SlewLaw.command` with a float time and the
       true state ``q (n, 4)``, ``w (n, 3)``: it returns ``(torque, w_des, w_dot_des)``, the
       torque ``(n, 3)`` and the desired body rate and acceleration ``(n, 3)`` where the law
       has them (``None`` otherwise; they feed the paper's Figs 9-12). A law whose command in
       the current segment depends on time only says so with ``state_feedback = False`` (a
       property, asked after each update); the simulator may then call
       :meth:`SlewLaw.feedforward` with an array of times ``(m,)`` instead, returning the same
       triple with shapes ``(n, m, 3)`` (the base class stacks :meth:`SlewLaw.command`).
    5. Before integrating a segment, :meth:`SlewLaw.time_scale` ``(t_start, t_end)``: the time
       over which the command changes by of order itself on that segment, or ``None`` for no
       constraint. A fixed-step integrator keeps its step below the scale divided by its
       resolution; an adaptive one ignores it.
    6. At T, :meth:`SlewLaw.command` once more with the final state (history and peak torque).
       After T every law coasts torque-free: the loop measures the attitude error at T + dt.

Finding a law
-------------
:func:`get_law` accepts a built-in name (:data:`LAW_NAMES`), the name of an entry point in the
group ``slewbench.laws`` (importlib.metadata, loaded only when asked for), or a spec
``module:Class`` / ``path/to/file.py:Class``. An unknown or broken law raises
:class:`LawSpecError` (a ``ValueError``) with one line naming the spec and what is wrong.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import os
import sys

import numpy as np

from ..core.case import CaseBatch
from ..core.names import unknown_name_message

__all__ = ["SlewLaw", "LawDiverged", "LawSpecError", "get_law", "available_laws",
           "LAW_NAMES", "DEFAULT_LAWS", "ENTRY_POINT_GROUP", "CaseBatch", "divergence_reasons"]

#: The built-in laws.
LAW_NAMES = ("lagrange", "osculating", "osculating-fd")
#: The laws a run, a study or a sweep uses when none are named (the paper's two).
DEFAULT_LAWS = ("lagrange", "osculating")
#: Entry-point group under which installed packages register laws (``name = "pkg.mod:Class"``).
ENTRY_POINT_GROUP = "slewbench.laws"
#: Methods a law must implement (the rest have defaults in :class:`SlewLaw`).
REQUIRED_METHODS = ("update_times", "update", "command")


class LawDiverged(RuntimeError):
    """The guidance of every case of the batch is undefined from time ``t`` on.

    Parameters
    ----------
    t : float
        Time (s from the start of the slew) from which the guidance is undefined.
    message : str
        Why (kept as ``reason``).
    """

    def __init__(self, t: float, message: str):
        super().__init__(f"t = {t:.6g} s: {message}")
        self.t = float(t)
        self.reason = message


class LawSpecError(ValueError):
    """A law name or spec that does not give a usable law (one line: the spec, what is wrong)."""


def divergence_reasons(bad, reason):
    """Reasons for :meth:`SlewLaw.update`: ``reason`` where ``bad``, ``""`` elsewhere.

    Parameters
    ----------
    bad : array_like of bool, shape (n,)
        Cases whose guidance is undefined.
    reason : str or sequence of str
        One reason for all, or one per case.

    Returns
    -------
    list of str or None
        ``None`` when no case is bad (what :meth:`SlewLaw.update` returns when healthy).
    """
    bad = np.asarray(bad, dtype=bool)
    if not bad.any():
        return None
    per_case = [reason] * bad.size if isinstance(reason, str) else list(reason)
    return [r if b else "" for b, r in zip(bad, per_case)]


class SlewLaw:
    """Base class of the closed-loop laws; see the module docstring for the contract.

    Parameters
    ----------
    cases : CaseBatch, Case or sequence of Case
        The slews (one duration and sample period).
    **options
        Law options; the base class accepts none and raises ``TypeError`` naming any given.
    """

    name: str = ""
    uses_rate: bool = False
    prior_samples: int = 0

    def __init__(self, cases, **options):
        self.cases = cases if isinstance(cases, CaseBatch) else CaseBatch(cases)
        if options:
            raise TypeError(f"law {self.name!r} got unknown option(s) {sorted(options)}")

    def update_times(self):
        """Times at which the law takes a measurement.

        Returns
        -------
        ndarray, shape (m,)
            Sorted times in ``[0, T)`` (s); the first is 0.
        """
        raise NotImplementedError

    def start(self, q_prior):
        """Take the attitudes before t = 0 (called once, only when ``prior_samples > 0``).

        Parameters
        ----------
        q_prior : ndarray, shape (n, prior_samples, 4)
            Measured attitudes at ``-p dt, ..., -dt`` (oldest first), inertial to body.
        """

    def update(self, t, q_measured, w_measured=None):
        """Take the measurement of time ``t`` (called at each update time).

        Parameters
        ----------
        t : float
            Update time (s).
        q_measured : ndarray, shape (n, 4)
            Measured attitudes ``[x, y, z, w]``, inertial to body.
        w_measured : ndarray, shape (n, 3), optional
            Measured body rates (rad/s, body axes), only for laws with ``uses_rate = True``.

        Returns
        -------
        None or sequence of str
            ``None`` when every case is healthy, else ``n`` reasons (``""`` for healthy cases).
        """
        raise NotImplementedError

    @property
    def state_feedback(self) -> bool:
        """Whether the command of the current segment reads the state (else time only)."""
        return True

    def command(self, t, q, w):
        """Torque to apply at time ``t`` during the current segment.

        Parameters
        ----------
        t : float
            Time (s) within the current segment.
        q : ndarray, shape (n, 4), or None
            True attitudes ``[x, y, z, w]``, inertial to body (``None`` is allowed only when
            :attr:`state_feedback` is false).
        w : ndarray, shape (n, 3), or None
            True body rates (rad/s, body axes).

        Returns
        -------
        torque : ndarray, shape (n, 3)
            Commanded torque (N m, body axes).
        w_des : ndarray, shape (n, 3), or None
            Desired body rate (rad/s) where the law has one.
        w_dot_des : ndarray, shape (n, 3), or None
            Desired body angular acceleration (rad/s^2) where the law has one.
        """
        raise NotImplementedError

    def feedforward(self, times):
        """The command at many times of the current segment (only if not :attr:`state_feedback`).

        Parameters
        ----------
        times : ndarray, shape (m,)
            Times (s) within the current segment.

        Returns
        -------
        torque, w_des, w_dot_des : ndarray, shape (n, m, 3)
            As :meth:`command`, with a time axis; ``w_des`` and ``w_dot_des`` may be ``None``.
        """
        parts = [self.command(float(t), None, None) for t in np.asarray(times, dtype=float)]
        return tuple(None if parts[0][i] is None else np.stack([p[i] for p in parts], axis=1)
                     for i in range(3))

    def time_scale(self, t_start, t_end):
        """Time over which the command changes by of order itself on a segment (s).

        Parameters
        ----------
        t_start, t_end : float
            The segment (s).

        Returns
        -------
        float or None
            The scale, or ``None`` for no constraint on a fixed-step integrator.
        """
        return None

    def options(self) -> dict:
        """Options that change the law's output (recorded in results files).

        Returns
        -------
        dict
            Option name -> value (empty for a law without options).
        """
        return {}


def _builtins():
    from .lagrange import LagrangeLaw
    from .osculating import OsculatingLaw
    from .osculating_fd import OsculatingFDLaw

    return {cls.name: cls for cls in (LagrangeLaw, OsculatingLaw, OsculatingFDLaw)}


def _entry_points():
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
    return LAW_NAMES + tuple(sorted(n for n in _entry_points() if n not in LAW_NAMES))


def _import_spec(spec, target):
    module_part, _, attr = target.rpartition(":")
    if not module_part or not attr:
        raise LawSpecError(f"law {spec!r}: expected 'module:Class' or 'path/to/file.py:Class'")
    try:
        if module_part.endswith(".py") or os.sep in module_part or "/" in module_part:
            path = os.path.abspath(module_part)
            if not os.path.isfile(path):
                raise LawSpecError(f"law {spec!r}: no such file {module_part!r}")
            mod_name = ("slewbench_plugin_" + os.path.splitext(os.path.basename(path))[0] + "_"
                        + hashlib.sha256(path.encode()).hexdigest()[:8])
            module = sys.modules.get(mod_name)
            if module is None:
                loader_spec = importlib.util.spec_from_file_location(mod_name, path)
                module = importlib.util.module_from_spec(loader_spec)
                sys.modules[mod_name] = module
                try:
                    loader_spec.loader.exec_module(module)
                except BaseException:
                    del sys.modules[mod_name]
                    raise
        else:
            module = importlib.import_module(module_part)
    except LawSpecError:
        raise
    except Exception as exc:  # noqa: BLE001 - any import failure is the plug-in's, one line
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise LawSpecError(f"law {spec!r}: cannot import {module_part!r}: "
                           f"{type(exc).__name__}: {first}") from None
    try:
        obj = module
        for part in attr.split("."):
            obj = getattr(obj, part)
    except AttributeError:
        raise LawSpecError(f"law {spec!r}: {module_part!r} has no attribute {attr!r}") from None
    return obj


def _checked(spec, cls):
    if not (inspect.isclass(cls) and issubclass(cls, SlewLaw)):
        raise LawSpecError(f"law {spec!r}: {cls!r} is not a subclass of solvers.laws.SlewLaw")
    missing = [m for m in REQUIRED_METHODS
               if getattr(cls, m, None) is getattr(SlewLaw, m) or not callable(getattr(cls, m))]
    if missing:
        raise LawSpecError(f"law {spec!r}: {cls.__name__} does not implement "
                           f"{', '.join(m + '()' for m in missing)} (see solvers.laws)")
    if not isinstance(cls.prior_samples, int) or cls.prior_samples < 0:
        raise LawSpecError(f"law {spec!r}: prior_samples must be a non-negative int, "
                           f"got {cls.prior_samples!r}")
    return cls


_LOADED: dict = {}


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
        The :class:`SlewLaw` subclass (its ``name`` is set to ``name`` when it has none).

    Raises
    ------
    LawSpecError
        Unknown name (the message suggests the nearest valid one), or a plug-in that cannot
        be imported or does not implement the contract (the message says which method).
    """
    if not isinstance(name, str) or not name.strip():
        raise LawSpecError(f"law {name!r}: expected a law name or a 'module:Class' spec")
    table = _builtins()
    if name in table:
        return table[name]
    if name in _LOADED:
        return _LOADED[name]
    if ":" in name:
        cls = _checked(name, _import_spec(name, name))
    else:
        eps = _entry_points()
        if name not in eps:
            raise LawSpecError(unknown_name_message(name, available_laws(), "law"))
        try:
            cls = eps[name].load()
        except Exception as exc:  # noqa: BLE001 - the plug-in's failure, one line
            first = str(exc).splitlines()[0] if str(exc) else ""
            raise LawSpecError(f"law {name!r}: entry point {eps[name].value!r} failed to load: "
                               f"{type(exc).__name__}: {first}") from None
        cls = _checked(name, cls)
    if not cls.name:
        cls.name = name
    _LOADED[name] = cls
    return cls
