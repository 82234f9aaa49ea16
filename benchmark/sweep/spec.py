"""Sweep specifications: TOML in, a validated :class:`SweepSpec` (cases + run options) out.

A sweep spec names a family of cases, the laws and the solver options. Schema (every key below,
nothing else; ``[grid]`` and ``[random]`` are mutually exclusive, exactly one is required)::

    name = "paper-1-sample-period"   # optional, default the file's stem
    description = "..."              # optional
    laws = ["lagrange", "osculating"]   # optional, default these two; also "osculating-fd",
                                     # plug-in entry-point names and "module:Class" specs
    # or, with options, one table per law instead of the array (in this order):
    # [laws.lagrange]
    # [laws.osculating-fd]
    # order = 1                      # an option of the law (its constructor's keyword)

    [options]                        # optional table
    optimum = true                   # solve the certified optimum and the gaps (default true)
    max_solve_seconds = 120.0        # IPOPT wall-time limit per solve (s), > 0
    noise_arcsec = 0.0               # star-tracker noise per axis, 1 sigma (arcsec), >= 0
    seed = 0                         # seed of the measurement noise, integer >= 0
    matched_gap = true               # also the gap to the optimum to the reached state
    [options.optimum_options]        # optional: any field of solvers.optimal_control.optimum.OptimumOptions
    search = false                   #   (type-checked against the field's default)

    # either a grid: a base case and parameters with lists of values (cartesian product)
    [grid]
    base = "paper-1"                 # built-in case name, or a path (relative to this file)
    [grid.parameters]
    sample_period = [1.0, 0.5]       # s; (qT, wT) kept, qT_next recomputed
    duration = [60.0, 180.0]         # s; every duration a whole multiple of every period
    w0_scale = [0.0, 1.0, 2.0]       # w0 := scale * base w0
    wT_scale = [1.0]                 # wT := scale * base wT
    inertia_scale = [1.0, 10.0]      # inertia := scale * base inertia
    inertia_asymmetry = [0.0, 0.3]   # a >= 0: inertia := tr(I)/3 diag(1 + a, 1, 1 - a)
    max_torque = [1.0, 0.5, 0.3]     # N m, > 0: actuator limit |M| <= value (norm bound)
    # max_torque_box = [0.3, 0.2]    # N m, > 0: |M_i| <= value on each axis (not with max_torque)

    # or a seeded random family (the arguments of benchmark.cases.random_cases.random_cases)
    [random]
    n = 20                           # required, integer >= 1
    seed = 7                         # required, integer >= 0
    duration = 180.0                 # the rest optional, defaults as random_cases
    sample_period = 1.0
    max_rate_deg_s = 1.0
    inertia_range = [1000.0, 5000.0]
    slew_angle_range_deg = [0.0, 180.0]   # or "uniform" (qT uniform on SO(3), independent)
    spherical = false
    momentum_bias_max = 0.0

    [aggregate]                      # optional: bin edges of aggregate.md's tables
    bins = { slew_angle_deg = [0.0, 45.0, 90.0, 135.0, 180.0] }

Grid semantics: parameters are applied in a fixed order (inertia, rates, then duration, sample
period and actuator limit together), whatever their order in the file; the spec order only orders the
cases (the last parameter varies fastest) and the CSV columns. A grid case keeps the base's
(q0, qT, wT) and derives ``qT_next`` for its own sample period (``Case.with_changes``), so its
``target_given`` is ``"wT"`` even at the base's own parameter values; its name is
``<base>@<param>=<value>+...`` (no comma, so no CSV quoting). Random case ``i`` is
``random-<seed>-<i>`` as in :func:`~benchmark.cases.random_cases.random_cases` and does not depend
on ``n``. Parts are keyed by the case hash, which includes the name.

Command-line flags do not override the spec (the spec is the record of what was run); the
command adds only where and how: ``--out``, ``--workers``, ``--dask``, ``--cache-dir``,
``--no-cache``, ``--retry-failed``, ``--no-progress``.

``max_torque`` / ``max_torque_box`` replace the base case's ``[actuator]`` limit (a base case
with a box and a ``max_torque`` grid gets norm bounds); the laws' commands are saturated to it
and the optimum is solved under it.

Every grid case is made by :meth:`Case.with_changes` and obeys the case's rules
(:mod:`solvers.core.case`): each duration a whole number of each sample period, an inertia that
obeys the triangle inequality (so ``inertia_asymmetry <= 0.5``, unless the base case allows
unphysical inertia), the momentum-bias limit. A grid point that breaks one is reported with the
case's message on the value that made it (``grid.parameters.sample_period[1]``).

Aggregate bins: for a grid each parameter's values are its bins; ``slew_angle_deg`` (every case)
is binned by ``aggregate.bins`` or by default edges 0, 45, 90, 135, 180 deg.

Every error is an :class:`~benchmark.errors.InputError` naming the spec file and the dotted
field, unknown names with the nearest valid one suggested and the valid ones listed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
from pathlib import Path

import numpy as np

from solvers.core.case import CaseError, asymmetric_inertia
from solvers.laws import DEFAULT_LAWS

from ..cases.casefile import load_case, resolve_case
from ..cases.toml_reader import TomlReader, read_toml, toml_kind
from ..errors import InputError

__all__ = ["SweepSpec", "SweepCase", "load_spec", "spec_from_dict", "GRID_PARAMETERS",
           "DEFAULT_SLEW_ANGLE_EDGES"]

#: Grid parameters, in the order they are applied to the base case, with their checks.
GRID_PARAMETERS = {
    "inertia_scale": "positive",
    "inertia_asymmetry": "nonnegative",
    "w0_scale": "finite",
    "wT_scale": "finite",
    "duration": "positive",
    "sample_period": "positive",
    "max_torque": "positive",
    "max_torque_box": "positive",
}
DEFAULT_SLEW_ANGLE_EDGES = (0.0, 45.0, 90.0, 135.0, 180.0)
_TOP_KEYS = ("name", "description", "laws", "options", "grid", "random", "aggregate")
_OPTION_KEYS = ("optimum", "max_solve_seconds", "noise_arcsec", "seed", "matched_gap",
                "optimum_options")
_GRID_KEYS = ("base", "parameters")
_RANDOM_KEYS = ("n", "seed", "duration", "sample_period", "max_rate_deg_s", "inertia_range",
                "slew_angle_range_deg", "spherical", "momentum_bias_max")
_AGGREGATE_KEYS = ("bins",)


@dataclasses.dataclass(frozen=True)
class SweepCase:
    """One case of a sweep: its position, the parameter values that made it, and the case."""

    index: int
    params: dict
    case: object  # solvers.core.case.Case


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: ``cases`` (list of :class:`SweepCase`), ``options`` (RunOptions)."""

    name: str
    description: str
    kind: str  # "grid" or "random"
    parameters: tuple  # names of the parameter columns, in CSV order
    cases: list
    options: object  # benchmark.run.RunOptions (cache_dir filled in by the caller)
    bins: dict  # column -> bin edges (numeric) or None (each value is a bin)
    source: dict  # the parsed TOML
    path: str | None = None

    @property
    def sha256(self) -> str:
        return hashlib.sha256(json.dumps(self.source, sort_keys=True, default=str)
                              .encode()).hexdigest()


# ------------------------------------------------------------------------------------------
def load_spec(path) -> SweepSpec:
    """Read and validate a sweep spec file (see the module docstring)."""
    return spec_from_dict(read_toml(path, "sweep spec"), path=path)


def spec_from_dict(data, path=None) -> SweepSpec:
    """Validate parsed spec data (``tomllib`` output) and build the cases."""
    return _SpecReader(path).spec(data)


class _SpecReader(TomlReader):
    """Reads one sweep spec; the value checks are the case-file reader's (one TOML reader)."""

    def __init__(self, path):
        super().__init__(path, "sweep spec")

    def table(self, value, field, allowed, what=None):
        what = what or ("parameter" if field == "grid.parameters" else "key")
        return super().table(value, field, allowed, what)

    def number(self, value, field, check="finite", what="a number"):
        return super().number(value, field, check, what)

    # ------------------------------------------------------------------ top level
    def spec(self, data):
        self.table(data, "", _TOP_KEYS)
        default_name = Path(self.path).stem if self.path is not None else "sweep"
        name = self.string(data.get("name", default_name), "name")
        description = self.string(data.get("description", ""), "description")
        laws = self.laws(data.get("laws", list(DEFAULT_LAWS)))
        options = self.options(data.get("options", {}), laws)
        has_grid, has_random = "grid" in data, "random" in data
        if has_grid == has_random:
            raise self.error(None, "give exactly one of the tables [grid] and [random]"
                             + (", not both" if has_grid else ""))
        if has_grid:
            kind = "grid"
            parameters, cases = self.grid(data["grid"])
        else:
            kind = "random"
            parameters, cases = self.random(data["random"])
        bins = {p: None for p in parameters if kind == "grid"}
        bins["slew_angle_deg"] = list(DEFAULT_SLEW_ANGLE_EDGES)
        bins.update(self.aggregate(data.get("aggregate", {}), parameters))
        return SweepSpec(name=name, description=description, kind=kind,
                         parameters=tuple(parameters), cases=cases, options=options,
                         bins=bins, source=data,
                         path=None if self.path is None else str(self.path))

    def laws(self, value):
        """``laws = [...]`` (names or specs) or ``[laws.NAME]`` tables of options."""
        from solvers.laws import LawSpecError, resolve_law

        if isinstance(value, dict) and value:
            items = []
            for name, opts in value.items():
                if not isinstance(opts, dict):
                    raise self.error(f"laws.{name}", f"expected a table of the law's options "
                                                     f"([laws.{name}]), got {toml_kind(opts)}")
                items.append((name, opts, f"laws.{name}"))
        elif isinstance(value, list) and value:
            items = [(self.string(name, f"laws[{i}]"), {}, f"laws[{i}]")
                     for i, name in enumerate(value)]
        else:
            raise self.error("laws", f"expected a non-empty array of law names or [laws.NAME] "
                                     f"tables, got {toml_kind(value)}")
        specs, fields = [], {}
        for law, opts, field in items:
            try:
                spec = resolve_law(law, opts)
            except LawSpecError as exc:
                raise self.error(field, str(exc)) from None
            if spec.name in fields:
                raise self.error(field, f"resolves to the law name {spec.name!r}, as "
                                        f"{fields[spec.name]} does")
            fields[spec.name] = field
            specs.append(spec)
        return tuple(specs)

    def options(self, value, laws):
        from solvers.simulators.simulate import SimulationOptions

        from ..run import RunOptions

        self.table(value, "options", _OPTION_KEYS)
        f = "options."
        optimum = self.boolean(value.get("optimum", True), f + "optimum")
        noise = self.number(value.get("noise_arcsec", 0.0), f + "noise_arcsec", "nonnegative")
        seed = self.integer(value.get("seed", 0), f + "seed")
        matched = self.boolean(value.get("matched_gap", True), f + "matched_gap")
        extra = {}
        if "max_solve_seconds" in value:
            extra["max_solve_seconds"] = self.number(value["max_solve_seconds"],
                                                     f + "max_solve_seconds", "positive")
        if "optimum_options" in value:
            extra.update(self.optimum_options(value["optimum_options"]))
        if extra and not optimum:
            key = "max_solve_seconds" if "max_solve_seconds" in extra else "optimum_options"
            raise self.error(f + key, "given but options.optimum is false")
        opt = None
        if optimum:
            from solvers.optimal_control.optimum import OptimumOptions

            opt = OptimumOptions(**extra)
        return RunOptions(laws=laws,
                          simulation=SimulationOptions(noise_arcsec=noise, seed=seed),
                          optimum=opt, matched_gap=matched)

    def optimum_options(self, value):
        from solvers.optimal_control.optimum import OptimumOptions

        fields = {fl.name: fl.default for fl in dataclasses.fields(OptimumOptions)}
        field = "options.optimum_options"
        self.table(value, field, tuple(fields))
        out = {}
        for key, given in value.items():
            default, where = fields[key], f"{field}.{key}"
            if isinstance(default, bool):
                out[key] = self.boolean(given, where)
            elif isinstance(default, int):
                out[key] = self.integer(given, where, minimum=1)
            elif isinstance(default, float):
                out[key] = self.number(given, where, "positive")
            elif isinstance(default, tuple):
                if not isinstance(given, list) or not given:
                    raise self.error(where, f"expected a non-empty array, got {toml_kind(given)}")
                out[key] = tuple(self.integer(v, f"{where}[{i}]", minimum=-10**6)
                                 for i, v in enumerate(given))
        return out

    # ------------------------------------------------------------------ families
    def base_case(self, value):
        text = self.string(value, "grid.base")
        path = resolve_case(text) if not (text.endswith(".toml") or "/" in text) else Path(text)
        if not path.is_absolute() and self.path is not None and (text.endswith(".toml")
                                                                 or "/" in text):
            beside = Path(self.path).parent / path
            if beside.exists():
                path = beside
        try:
            return load_case(path)
        except InputError as exc:
            raise self.error("grid.base", f"base case: {exc}") from None

    def grid(self, value):
        self.table(value, "grid", _GRID_KEYS)
        if "base" not in value:
            raise self.error("grid.base", "missing required key")
        if "parameters" not in value:
            raise self.error("grid.parameters", "missing required table (empty grid)")
        try:
            base = self.base_case(value["base"])
        except InputError as exc:
            if exc.path == self.path:
                raise
            raise self.error("grid.base", str(exc)) from None
        params = self.table(value["parameters"], "grid.parameters", tuple(GRID_PARAMETERS))
        if not params:
            raise self.error("grid.parameters", "empty grid: give at least one parameter "
                             f"(valid: {', '.join(GRID_PARAMETERS)})")
        values = {}
        for key, items in params.items():
            field = f"grid.parameters.{key}"
            if not isinstance(items, list):
                raise self.error(field, f"expected an array of values, got {toml_kind(items)}")
            if not items:
                raise self.error(field, "empty list of values (empty grid)")
            vals = [self.number(v, f"{field}[{i}]", GRID_PARAMETERS[key])
                    for i, v in enumerate(items)]
            if len(set(vals)) != len(vals):
                dup = next(v for v in vals if vals.count(v) > 1)
                raise self.error(field, f"duplicate value {dup:g}")
            values[key] = vals
        if "max_torque" in values and "max_torque_box" in values:
            raise self.error("grid.parameters.max_torque_box",
                             "give max_torque (a norm bound) or max_torque_box (a box), "
                             "not both")
        names = list(values)
        combos = list(itertools.product(*(values[k] for k in names)))
        cases = []
        for index, combo in enumerate(combos):
            setting = dict(zip(names, combo))
            try:
                case = apply_parameters(base, setting)
            except CaseError as exc:  # the case's own rules, reported on the value that broke it
                raise self.error(_grid_field(exc.field, setting, values), exc.message) from None
            cases.append(SweepCase(index, setting, case))
        return names, cases

    def random(self, value):
        from ..cases.random_cases import random_case

        self.table(value, "random", _RANDOM_KEYS)
        f = "random."
        for key in ("n", "seed"):
            if key not in value:
                raise self.error(f + key, "missing required key")
        n = self.integer(value["n"], f + "n", minimum=1)
        seed = self.integer(value["seed"], f + "seed")
        kwargs = {}
        for key in ("duration", "sample_period"):  # their rules are Case.build's
            if key in value:
                kwargs[key] = self.number(value[key], f + key, check=None)
        for key in ("max_rate_deg_s", "momentum_bias_max"):
            if key in value:
                kwargs[key] = self.number(value[key], f + key, "nonnegative")
        if "inertia_range" in value:
            kwargs["inertia_range"] = self.pair(value["inertia_range"], f + "inertia_range")
        if "slew_angle_range_deg" in value:
            raw = value["slew_angle_range_deg"]
            if raw == "uniform":
                kwargs["slew_angle_range_deg"] = None
            elif isinstance(raw, str):
                raise self.error(f + "slew_angle_range_deg",
                                 f"expected [lo, hi] or \"uniform\", got {toml_kind(raw)}")
            else:
                kwargs["slew_angle_range_deg"] = self.pair(raw, f + "slew_angle_range_deg")
        if "spherical" in value:
            kwargs["spherical"] = self.boolean(value["spherical"], f + "spherical")
        cases = []
        for i in range(n):
            try:
                case = random_case(seed, i, **kwargs)
            except CaseError as exc:  # the case's own rules: the same message as a case file
                field = f + exc.field if exc.field in value else "random"
                raise self.error(field, exc.message) from None
            except ValueError as exc:  # the generator's arguments
                raise self.error("random", str(exc)) from None
            cases.append(SweepCase(i, {"seed": seed, "index": i}, case))
        return ["seed", "index"], cases

    def aggregate(self, value, parameters):
        self.table(value, "aggregate", _AGGREGATE_KEYS)
        bins = value.get("bins", {})
        allowed = tuple(["slew_angle_deg", *parameters])
        self.table(bins, "aggregate.bins", allowed)
        out = {}
        for key, edges in bins.items():
            field = f"aggregate.bins.{key}"
            if not isinstance(edges, list) or len(edges) < 2:
                raise self.error(field, f"expected an array of >= 2 bin edges, got "
                                        f"{toml_kind(edges)}")
            vals = [self.number(v, f"{field}[{i}]") for i, v in enumerate(edges)]
            if any(b <= a for a, b in zip(vals, vals[1:])):
                raise self.error(field, "bin edges must increase strictly")
            out[key] = vals
        return out


# The grid parameters that can set each Case field, most specific first.
_PARAMETERS_OF_FIELD = {
    "inertia": ("inertia_asymmetry", "inertia_scale"),
    "momentum_bias": ("inertia_scale", "inertia_asymmetry"),
    "duration": ("sample_period", "duration"),
    "sample_period": ("sample_period", "duration"),
    "w0": ("w0_scale",),
    "wT": ("wT_scale",),
    "qT_next": ("wT_scale", "sample_period", "inertia_asymmetry", "inertia_scale"),
    "max_torque": ("max_torque", "max_torque_box"),
}


def _grid_field(case_field, setting, values):
    """``grid.parameters.<param>[i]``: the value, in the spec, of the grid point whose case
    broke a rule of :meth:`Case.build` on ``case_field``; ``grid.base`` if no parameter sets
    that field."""
    for param in _PARAMETERS_OF_FIELD.get(case_field, ()):
        if param in setting:
            return f"grid.parameters.{param}[{values[param].index(setting[param])}]"
    return "grid.base"


def apply_parameters(base, setting):
    """The base case with grid parameter values applied (see the module docstring)."""
    inertia = np.array(base.inertia)
    w0, wT = np.array(base.w0), np.array(base.wT)
    changes = {}
    if "inertia_scale" in setting:
        inertia = inertia * setting["inertia_scale"]
    if "inertia_asymmetry" in setting:
        inertia = asymmetric_inertia(inertia, setting["inertia_asymmetry"])
    if "w0_scale" in setting:
        w0 = w0 * setting["w0_scale"]
    if "wT_scale" in setting:
        wT = wT * setting["wT_scale"]
    for key in ("duration", "sample_period"):
        if key in setting:
            changes[key] = setting[key]
    if "max_torque" in setting:
        changes["max_torque"] = setting["max_torque"]
    if "max_torque_box" in setting:
        changes["max_torque"] = [setting["max_torque_box"]] * 3
    label = "+".join(f"{k}={v!r}" for k, v in setting.items())
    return base.with_changes(name=f"{base.name}@{label}", inertia=inertia, w0=w0, wT=wT,
                             description=f"{base.name} with {label}",
                             source=f"sweep grid on {base.name} ({base.sha256[:12]})",
                             **changes)
