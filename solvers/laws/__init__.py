"""Closed-loop slew laws: the contract (:mod:`solvers.laws.base`) and the registry
(:mod:`solvers.laws.registry`).

A law is written once, on arrays with a leading case axis, against :class:`SlewLaw`; both
simulators drive it through the same loop. The contract, what the loop checks and when each
method is called are in :mod:`solvers.laws.base`; how laws are found (built-in names, entry
points of the group ``slewbench.laws``, ``module:Class`` and ``file.py:Class`` specs, classes
from Python) and how their options are validated are in :mod:`solvers.laws.registry`
(importing a spec and checking its class: :mod:`solvers.laws.specs`).
The built-in laws (:data:`BUILTIN_LAWS`): the paper's :mod:`solvers.laws.lagrange`, the
osculating law :mod:`solvers.laws.osculating` and its attitude-only peer
:mod:`solvers.laws.osculating_fd`; the field's standard contenders
:mod:`solvers.laws.quaternion_feedback` and :mod:`solvers.laws.eigen_axis_ramp`; and the
planning contenders :mod:`solvers.planners.tvlqr` and :mod:`solvers.planners.nmpc` (they live in
the planners layer because they use the optimal-control layer).
"""

from .base import CaseBatch, LawContractError, LawDiverged, SlewLaw, divergence_reasons
from .registry import (
    BUILTIN_LAWS,
    DEFAULT_LAWS,
    ENTRY_POINT_GROUP,
    LAW_NAMES,
    LawOptionError,
    LawPluginWarning,
    LawSpec,
    LawSpecError,
    available_laws,
    get_law,
    installed_entry_points,
    law_file_name,
    law_option_defaults,
    registered_laws,
    resolve_law,
    resolve_laws,
)

__all__ = ["SlewLaw", "LawDiverged", "LawContractError", "LawSpecError", "LawOptionError", "LawSpec",
           "LawPluginWarning", "get_law", "resolve_law", "resolve_laws", "registered_laws",
           "available_laws", "installed_entry_points", "law_option_defaults", "law_file_name",
           "BUILTIN_LAWS", "LAW_NAMES", "DEFAULT_LAWS", "ENTRY_POINT_GROUP", "CaseBatch", "divergence_reasons"]
