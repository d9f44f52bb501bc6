"""Run specifications: TOML files (or plain dicts) describing grids of rotors and how to run them.

The format, shared by atlases and bifurcation sweeps::

    model = "coupled"            # coupled / exact / uncoupled / high_speed
    title = "Fig. 4a"            # optional, free text
    [grid]                       # every model parameter: a value, a list or a range
    r  = 3.5                                             # a value: fixed, not an axis
    he = [0.05, 0.0]                                     # a list: an axis
    B0 = { start = 0.02, stop = 0.08, step = 0.01 }      # a range, inclusive of stop
    B1 = { start = 0.02, stop = 0.24, num = 12 }         # num points, both ends included
    damping = { he = [0.05, 0.0], hi = [0.0, 0.05] }     # a zipped axis named "damping"
    [initial_conditions]         # named states (u, u', v, v'); the names form the axis "ic"
    S1 = [0.0, 0.0, 0.0, 0.0]
    [integration]                # transient_cycles, record_cycles, solver, rtol, atol, ...
    [analysis]                   # lyapunov, max_period, section_points_kept, ...
    [cluster]                    # optional: the Dask cluster it runs on (rotorjax._specs.cluster)

A grid is *dimensionless* (keys ``r, he, hi, zeta_e, zeta_i, B0, B1, mu``; damping as ``he``/
``hi`` or as ``zeta_e``/``zeta_i``, converted with each point's ``r``: eq. 17 of the seed
paper) or *physical* (keys ``L, d, m, E, T0, e, zeta_e, zeta_i, omega, g`` of
:class:`rotorjax.PhysicalRotor`, SI units, converted by eqs. 14 and 17). The grid axes are
the listed and ranged keys in the order written, then ``ic``. A zipped axis is a table whose
keys are parameters, each a list or range of the same length: its members move together.

Every problem of a spec is reported at once, before any work: one ``ValueError`` lists them
all, each naming its key (``grid.B0: ...``); the validators here share the error collector of
:mod:`rotorjax._specs.errors` with every other kind of spec.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from dataclasses import fields
from typing import Any

import equinox as eqx
import numpy as np

from .._analysis import ClassifierSettings, ToleranceCheck
from .._engine import Integrator
from .._io import MAX_COUNT, check_memory, load_toml
from .._model import (
    DEFAULT_MU,
    G_STANDARD,
    MODELS,
    PARAM_NAMES,
    Params,
    PhysicalRotor,
    damping_coefficient,
)
from .errors import checked, checking, report, reports_all, spec_error, stop_if_errors
from .reference import NO_DEFAULT, REQUIRED, Key, Section, SpecReference, field_keys, names

_PHYSICAL_ONLY = ("L", "d", "m", "E", "T0", "e", "omega", "g")
_POSITIVE = ("r", "mu", "L", "d", "m", "E", "T0", "omega", "g")
_NONNEGATIVE = ("he", "hi", "zeta_e", "zeta_i", "e")
_DEFAULTS = {
    "dimensionless": {"he": 0.0, "hi": 0.0, "B0": 0.0, "B1": 0.0, "mu": DEFAULT_MU},
    "physical": {"e": 0.0, "zeta_e": 0.0, "zeta_i": 0.0, "g": G_STANDARD},
}
_REQUIRED = {"dimensionless": ("r",), "physical": ("L", "d", "m", "E", "T0", "omega")}
LYAPUNOV_MODES = ("none", "largest", "spectrum")
_ENTRY = "number, list or range"


def _grid_keys(kind: str, meanings: dict[str, str]) -> tuple[Key, ...]:
    """The keys of a ``[grid]`` of ``kind``: required, defaulted (:data:`_DEFAULTS`) or not."""
    return tuple(
        Key(
            name,
            _ENTRY,
            REQUIRED if name in _REQUIRED[kind] else _DEFAULTS[kind].get(name, NO_DEFAULT),
            meaning,
        )
        for name, meaning in meanings.items()
    )


#: The keys of a dimensionless ``[grid]`` (eq. 17 of the seed paper).
GRID_DIMENSIONLESS = _grid_keys(
    "dimensionless",
    {
        "r": "speed ratio omega / omega0 (> 0)",
        "he": "external damping (>= 0)",
        "hi": "internal damping (>= 0)",
        "zeta_e": "external damping as a fraction of critical, instead of `he` "
        "(`he = 2 zeta_e / r`, with each point's `r`)",
        "zeta_i": "internal damping as a fraction of critical, instead of `hi` "
        "(`hi = 2 zeta_i / r`)",
        "B0": "the weight (gravity) term",
        "B1": "the unbalance forcing amplitude",
        "mu": "wire stiffness ratio `EA / (2 T0)`, eq. (14) (> 0; used by the exact model)",
    },
)
#: The keys of a physical ``[grid]`` (SI units; :class:`rotorjax.PhysicalRotor`, eqs. 14, 17).
GRID_PHYSICAL = _grid_keys(
    "physical",
    {
        "L": "half-span of the wire [m]",
        "d": "wire diameter [m]",
        "m": "disk mass [kg]",
        "E": "Young's modulus of the wire [Pa]",
        "T0": "reference tension [N]",
        "e": "mass eccentricity [m]",
        "zeta_e": "external damping as a fraction of critical (eq. 7)",
        "zeta_i": "internal damping as a fraction of critical (eq. 7)",
        "omega": "spin speed [rad/s]",
        "g": "gravity [m/s^2]",
    },
)
DIMENSIONLESS_KEYS = names(GRID_DIMENSIONLESS)
PHYSICAL_KEYS = names(GRID_PHYSICAL)
#: The keys of a range table (a grid entry, a sweep's values, a basin axis).
RANGE_KEYS = (
    Key("start", "number", REQUIRED, "the first value"),
    Key("stop", "number", REQUIRED, "the last value (>= start; included when on the step)"),
    Key("step", "number", NO_DEFAULT, "the spacing (> 0); give `step` or `num`"),
    Key("num", "integer", NO_DEFAULT, "the number of points, both ends included"),
)
#: The top level of an atlas spec.
ATLAS_TOP = (
    Key("model", "string", "coupled", f"the model: one of {', '.join(MODELS)}"),
    Key("title", "string", "", "free text, stored with the results (the figures' title)"),
    Key("grid", "table", REQUIRED, "the rotors: every parameter a value, a list or a range"),
    Key("initial_conditions", "table", NO_DEFAULT, "the named initial states (default: rest)"),
    Key("integration", "table", NO_DEFAULT, "the horizon and the engine settings"),
    Key("analysis", "table", NO_DEFAULT, "what is computed of each rotor"),
    Key("cluster", "table", NO_DEFAULT, "the Dask cluster it runs on (not part of its identity)"),
)
TOP_KEYS = names(ATLAS_TOP)
#: A table of scalar :class:`rotorjax.Params` (:func:`scalar_params`): its fields.
PARAMS_TABLE = tuple(
    Key(k.name, "number", REQUIRED if k.name == "r" else k.default, k.meaning)
    for k in GRID_DIMENSIONLESS
    if k.name in PARAM_NAMES
)


def check_number(where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        spec_error(where, f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        spec_error(where, f"must be finite, got {value!r}")
    return value


def check_positive(where: str, value) -> float:
    """``value`` if it is a finite number ``> 0``, else a spec error naming ``where``."""
    v = check_number(where, value)
    if v <= 0:
        spec_error(where, f"must be > 0, got {v!r}")
    return v


def check_integer(where: str, value, lo: int, hi: int | None = None) -> int:
    hi = MAX_COUNT if hi is None else hi
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        spec_error(where, f"must be an integer, got {value!r}")
    if value < lo:
        spec_error(where, f"must be >= {lo}, got {value!r}")
    if value > hi:
        spec_error(where, f"must be at most {hi:.3g}, got {value!r}")
    return int(value)


def check_choice(where: str, value, choices):
    """``value`` if it is one of ``choices``, else a ``ValueError`` naming ``where``."""
    if value not in choices:
        spec_error(where, f"must be one of {choices}, got {value!r}")
    return value


def parse_title(data: dict) -> str:
    """The spec's optional ``title`` (free text, default ``""``)."""
    title = data.get("title", "")
    if not isinstance(title, str):
        spec_error("title", f"must be a string, got {title!r}")
    return title


def check_table(where: str, value) -> dict:
    if not isinstance(value, dict):
        spec_error(where, f"must be a table, got {value!r}")
    return value


def reject_unknown(where: str, table: dict, allowed) -> None:
    """Report every key of ``table`` (named ``where``) that is not in ``allowed``: each is
    a problem of the spec (:func:`rotorjax._specs.errors.report`), and the checks go on."""
    for key in table:
        if key not in allowed:
            report(
                f"{where}.{key}" if where else str(key),
                f"unknown key (allowed: {', '.join(allowed)})",
            )


def rename_key(table: dict, old: str, new: str, where: str = "") -> tuple[dict, str]:
    """Read a key of ``table`` under its old name ``old``: the table with ``old`` renamed to
    ``new`` (a ``FutureWarning`` says to rename it; both given is a problem), and the name
    the spec wrote (for its errors). ``where`` names the table (``""``: the top level)."""
    if old not in table:
        return table, new
    full = lambda key: f"{where}.{key}" if where else key  # noqa: E731
    if new in table:
        report(full(old), f"the old name of {full(new)!r}: give only {full(new)!r}")
        return {k: v for k, v in table.items() if k != old}, new
    warnings.warn(
        f"{full(old)!r} is now called {full(new)!r}: rename it in the spec (the old name "
        "is still read, for now)",
        FutureWarning,
        stacklevel=4,  # rename_key, the parser, its reports_all wrapper, the parser's caller
    )
    return {(new if k == old else k): v for k, v in table.items()}, old


@reports_all
def check_numbers(where: str, value, length: int | None = None, what: str = "") -> list[float]:
    """A list of finite numbers, each element checked and every bad one reported
    (``where[i]: must be a number, ...``).

    **Arguments:**

    - `where`: the key, in errors.
    - `value`: the value the spec gives.
    - `length`: the length it must have (``None``: any length but 0).
    - `what`: what it must be, in the error for a value that is no such list (default
      ``"a list of numbers"``, or ``"a list of <length> numbers"``).

    **Returns:**

    The numbers, as floats.

    **Raises:**

    :class:`SpecError` listing every problem.
    """
    if not what:
        what = "a list of numbers" if length is None else f"a list of {length} numbers"
    if not isinstance(value, list) or (length is not None and len(value) != length):
        spec_error(where, f"must be {what}, got {value!r}")
    if not value:
        spec_error(where, "empty list")
    out = []
    for i, v in enumerate(value):
        with checking():
            out.append(check_number(f"{where}[{i}]", v))
    return out


def _check_num(key: str, num) -> int:
    """The ``num`` of a range: the number of points."""
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        spec_error(f"{key}.num", f"must be an integer >= 1 (an empty range), got {num!r}")
    if num > 10_000_000:
        spec_error(f"{key}.num", f"{num} points (more than 10^7 on one axis)")
    return num


def _parse_range(key: str, value: dict) -> np.ndarray:
    """A range table ``{start, stop, step | num}`` (see :func:`parse_values`)."""
    reject_unknown(key, value, names(RANGE_KEYS))
    for k in ("start", "stop"):
        if k not in value:
            report(key, f"a range needs 'start' and 'stop' (missing {k!r})")
    if ("step" in value) == ("num" in value):
        report(key, "a range needs exactly one of 'step' or 'num'")
    ends, num, step = {}, None, None
    for k in ("start", "stop"):
        if k in value:
            with checking():
                ends[k] = check_number(f"{key}.{k}", value[k])
    with checking():
        if "num" in value:
            num = _check_num(key, value["num"])
        elif "step" in value:
            step = check_number(f"{key}.step", value["step"])
            if step <= 0:
                spec_error(f"{key}.step", f"must be > 0, got {step}")
    stop_if_errors()
    start, stop = ends["start"], ends["stop"]
    if stop < start:
        spec_error(key, f"descending range (start={start} > stop={stop})")
    if num is not None:
        if num == 1 and stop != start:
            spec_error(f"{key}.num", "num = 1 needs start == stop")
        return np.linspace(start, stop, num)
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    if count > 10_000_000:
        spec_error(key, f"range has {count} points (more than 10^7)")
    # Rounded to 12 significant decimals so 0.02 + 3 * 0.01 is stored as 0.05.
    return np.array([float(f"{start + i * step:.12g}") for i in range(count)])


@reports_all
def parse_values(key: str, value) -> np.ndarray:
    """parse_values(key, value) -> numpy array

    One grid entry: a number (returned 0-d: a fixed value), a non-empty list of numbers (1-d)
    or a range table ``{start, stop, step}`` (inclusive of ``stop`` when it falls on the
    step, to 1e-9 of a step) or ``{start, stop, num}`` (``num`` points, both ends included).
    Empty, descending and zero-step ranges are rejected. ``key`` names the entry in errors;
    every problem of the entry is reported (:class:`SpecError`).
    """
    if isinstance(value, dict):
        return _parse_range(key, value)
    if isinstance(value, list):
        return np.array(check_numbers(key, value))
    return np.asarray(check_number(key, value))


class Axis(eqx.Module):
    """Axis(name, members, values)

    One grid axis: ``members`` (parameter names; one for a plain axis, several for a zipped
    axis) and their ``values`` (one tuple of floats per member, all of the axis length).
    """

    name: str = eqx.field(static=True)
    members: tuple[str, ...] = eqx.field(static=True)
    values: tuple[tuple[float, ...], ...] = eqx.field(static=True)

    @property
    def zipped(self) -> bool:
        return len(self.members) > 1 or self.members[0] != self.name

    def __len__(self) -> int:
        return len(self.values[0])

    def labels(self) -> list[str]:
        """Labels of the points of a zipped axis, e.g. ``"he=0.05,hi=0"``."""
        return [
            ",".join(f"{m}={v[i]:g}" for m, v in zip(self.members, self.values, strict=True))
            for i in range(len(self))
        ]


#: The :class:`rotorjax.Integrator` fields an ``[integration]`` table may not set: the code
#: that runs the lanes decides them (an atlas its chunk size, :func:`rotorjax.lyapunov` the
#: bounded components), or they describe this machine, not the computation.
RUNNER_FIELDS = ("chunk_size", "devices", "bounded")
#: Every key of an ``[integration]`` table: the horizon, then the :class:`Integrator` fields.
CYCLE_KEYS = ("transient_cycles", "record_cycles")
INTEGRATOR_KEYS = tuple(f.name for f in fields(Integrator) if f.name not in RUNNER_FIELDS)
#: The ``[integration]`` table: the horizon, then the :class:`Integrator` fields (their
#: defaults and meanings read from the class).
INTEGRATION_TABLE = (
    Key("transient_cycles", "integer", 2000, "forcing cycles integrated first, not recorded"),
    Key("record_cycles", "integer", 2000, "forcing cycles recorded and analysed (>= 1)"),
    *field_keys(Integrator, skip=RUNNER_FIELDS),
)
_INTEGRATION_KEYS = names(INTEGRATION_TABLE)
#: The integrator keys every stored spec carries (atlas format 2); the other fields appear
#: in a stored spec only when they differ from the :class:`Integrator` default.
_ALWAYS_STORED = ("solver", "rtol", "atol", "max_steps_per_cycle", "bound", "backend")
#: How TOML gives the keys whose checks read as the spec's own: (kind, lower bound).
_TOML_RULES = {
    "transient_cycles": ("integer", 0),
    "record_cycles": ("integer", 1),
    "max_steps_per_cycle": ("integer", 1),
    "rtol": ("positive", None),
    "atol": ("positive", None),
    "bound": ("positive", None),
}


class IntegrationSettings(eqx.Module):
    """The ``[integration]`` table: the horizon and the engine's settings.

    - ``transient_cycles``, ``record_cycles``: the horizon (section 4 of the seed paper:
      2000 transient and 2000 recorded cycles);
    - ``engine``: the :class:`rotorjax.Integrator` the table describes (every key other than
      the horizon is one of its fields, with its default; ``spec.integration.rtol`` reads
      the engine's).

    Build it with :func:`parse_integration`.
    """

    transient_cycles: int = eqx.field(default=2000, static=True)
    record_cycles: int = eqx.field(default=2000, static=True)
    engine: Integrator = eqx.field(default_factory=Integrator, static=True)

    def __getattr__(self, name: str):
        if name in INTEGRATOR_KEYS:  # spec.integration.solver: the engine's setting
            return getattr(object.__getattribute__(self, "engine"), name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def integrator(self, chunk_size: int | None = None) -> Integrator:
        """The engine settings, with an optional ``chunk_size``."""
        return dataclasses.replace(self.engine, chunk_size=chunk_size)

    def to_dict(self) -> dict:
        """The canonical plain-data form (stored with an atlas, compared on resume)."""
        default = Integrator()
        out = {k: getattr(self, k) for k in CYCLE_KEYS}
        for k in INTEGRATOR_KEYS:
            v = getattr(self.engine, k)
            if k in _ALWAYS_STORED or v != getattr(default, k):
                out[k] = v
        return out


def _check_integration_key(where: str, key: str, value):
    """One ``[integration]`` value checked as TOML gives it (its type, and the bounds whose
    messages the spec states itself); the :class:`Integrator` checks the rest."""
    kind, lo = _TOML_RULES.get(key, (None, None))
    default = getattr(Integrator(), key, None)
    if kind == "integer" or (kind is None and isinstance(default, int)):
        return check_integer(f"{where}.{key}", value, 0 if lo is None else lo)
    if kind == "positive" or isinstance(default, float):
        v = check_number(f"{where}.{key}", value)
        if kind == "positive" and v <= 0:
            spec_error(f"{where}.{key}", f"must be > 0, got {v}")
        return v
    if isinstance(default, str) and not isinstance(value, str):
        spec_error(f"{where}.{key}", f"must be a string, got {value!r}")
    if default is None:  # an optional count (e.g. compaction)
        return check_integer(f"{where}.{key}", value, 0)
    return value


@reports_all
def parse_integration(table: dict | None, where: str = "integration") -> IntegrationSettings:
    """Validate an ``[integration]`` table.

    **Arguments:**

    - `table`: the table (``None``: every default). Its keys: ``transient_cycles``,
      ``record_cycles`` and the :class:`rotorjax.Integrator` fields (``solver``, ``rtol``,
      ``atol``, ``max_steps_per_cycle``, ``bound``, ``backend``, ``safety``, ...) but
      those the runner decides (:data:`RUNNER_FIELDS`); every key is optional.
    - `where`: the table's name in errors.

    **Returns:**

    An :class:`IntegrationSettings`.

    **Raises:**

    A ``ValueError`` (:class:`SpecError`) listing every problem, each naming ``where.key``:
    an unknown key, a value of the wrong type or out of range (the :class:`Integrator`'s own
    check, e.g. an unknown solver).
    """
    table = check_table(where, {} if table is None else table)
    reject_unknown(where, table, _INTEGRATION_KEYS)
    checked = {}
    for key, value in table.items():
        if key in _INTEGRATION_KEYS:
            with checking():
                checked[key] = _check_integration_key(where, key, value)
    engine = {k: v for k, v in checked.items() if k in INTEGRATOR_KEYS}
    for key, value in engine.items():  # one field at a time: the error is that field's
        with checking():
            check_integrator_field(f"{where}.{key}", key, value)
    stop_if_errors()
    cycles = {k: v for k, v in checked.items() if k in CYCLE_KEYS}
    return IntegrationSettings(**cycles, engine=Integrator(**engine))


def check_integrator_field(where: str, key: str, value) -> None:
    """One :class:`rotorjax.Integrator` field checked by the class itself, its error
    named ``where`` (the class's message without its own leading field name)."""
    try:
        Integrator(**{key: value})
    except ValueError as err:
        message = str(err)
        message = message[len(key) :].lstrip() if message.startswith(key) else message
        spec_error(where, message)


class AnalysisSettings(eqx.Module):
    """AnalysisSettings(lyapunov="largest", max_period=32, section_points_kept=64,
    spectrum=False, samples_per_cycle=32, num_peaks=5, tolerance_check=0.1, classifier=())

    The ``[analysis]`` table: the keyword arguments of ``rotorjax.analyse`` (the optional
    ``[analysis.classifier]`` sub-table gives ``ClassifierSettings`` fields;
    ``tolerance_check`` is the ``factor`` of ``rotorjax.ToleranceCheck``, ``0`` for none).
    """

    lyapunov: str = eqx.field(default="largest", static=True)
    max_period: int = eqx.field(default=32, static=True)
    section_points_kept: int = eqx.field(default=64, static=True)
    spectrum: bool = eqx.field(default=False, static=True)
    samples_per_cycle: int = eqx.field(default=32, static=True)
    num_peaks: int = eqx.field(default=5, static=True)
    tolerance_check: float = eqx.field(default=0.1, static=True)
    classifier: tuple[tuple[str, Any], ...] = eqx.field(default=(), static=True)

    def _plain(self) -> dict:
        """The settings that are plain values, as ``analyse`` and the stored spec name them."""
        names = ("lyapunov", "max_period", "section_points_kept", "spectrum")
        return {
            n: getattr(self, n)
            for n in (*names, "samples_per_cycle", "num_peaks", "tolerance_check")
        }

    def kwargs(self) -> dict:
        """Keyword arguments for ``analyse`` (``settings`` built from ``classifier``,
        ``tolerance_check`` as a ``ToleranceCheck``)."""
        out = self._plain()
        factor = out.pop("tolerance_check")
        out["tolerance_check"] = ToleranceCheck(factor=factor) if factor > 0 else None
        if self.classifier:
            out["settings"] = ClassifierSettings(**dict(self.classifier))
        return out

    @property
    def num_exponents(self) -> int:
        return {"none": 1, "largest": 1, "spectrum": 4}[self.lyapunov]

    def to_dict(self) -> dict:
        out = self._plain()
        if self.classifier:
            out["classifier"] = dict(self.classifier)
        return out


#: The ``[analysis.classifier]`` keys: the fields of :class:`rotorjax.ClassifierSettings`.
_CLASSIFIER_DEFAULTS = {f.name: f.default for f in fields(ClassifierSettings)}


_ANALYSIS_DEFAULTS = {f.name: f.default for f in fields(AnalysisSettings)}
#: The ``[analysis]`` table: the keyword arguments of ``rotorjax.analyse`` (defaults those of
#: :class:`AnalysisSettings`).
ANALYSIS_TABLE = tuple(
    Key(name, kind, _ANALYSIS_DEFAULTS[name], meaning)
    for name, kind, meaning in (
        (
            "lyapunov",
            "string",
            "the Lyapunov exponents: `none`, `largest` (one tangent vector, the Fig. 4 colour "
            "maps) or `spectrum` (all of them, with the sum rule)",
        ),
        ("max_period", "integer", "the largest period searched, in forcing cycles (>= 1)"),
        ("section_points_kept", "integer", "the last Poincaré section points stored (>= 1)"),
        ("spectrum", "boolean", "also find the dominant lines of the RMS spectra of u and v"),
        ("samples_per_cycle", "integer", "samples per forcing cycle of the spectra (>= 2)"),
        ("num_peaks", "integer", "the spectral lines kept per rotor (>= 1)"),
        (
            "tolerance_check",
            "number",
            "the verdicts near a threshold, through a chaotic transient, unsettled or "
            "inconsistent are rerun at this factor of `rtol` and `atol` (and its square where "
            "the label moved), and keep the label the tighter runs agree on or are flagged "
            "`tolerance`; `0`: no check (`rotorjax.ToleranceCheck`)",
        ),
        ("classifier", "table", "thresholds of the classification (`[analysis.classifier]`)"),
    )
)


def classifier_table() -> tuple[Key, ...]:
    """The ``[analysis.classifier]`` table: the :class:`rotorjax.ClassifierSettings` fields."""
    return field_keys(ClassifierSettings)


@reports_all
def parse_analysis(table: dict | None, where: str = "analysis") -> AnalysisSettings:
    """parse_analysis(table, where="analysis") -> AnalysisSettings

    Validate an ``[analysis]`` table: ``lyapunov`` (``"none"``, ``"largest"``, ``"spectrum"``),
    ``max_period`` (>= 1), ``section_points_kept`` (>= 1), ``spectrum`` (bool),
    ``samples_per_cycle`` (>= 2), ``num_peaks`` (>= 1) and an optional ``classifier`` table.
    Every problem is reported (:class:`SpecError`), each naming its key.
    """
    table = check_table(where, {} if table is None else table)
    reject_unknown(where, table, names(ANALYSIS_TABLE))
    out: dict[str, Any] = {}
    with checking():
        if "lyapunov" in table:
            out["lyapunov"] = check_choice(f"{where}.lyapunov", table["lyapunov"], LYAPUNOV_MODES)
    for key, lo in (("max_period", 1), ("section_points_kept", 1), ("num_peaks", 1),
                    ("samples_per_cycle", 2)):  # fmt: skip
        if key in table:
            with checking():
                out[key] = check_integer(f"{where}.{key}", table[key], lo)
    with checking():
        if "spectrum" in table:
            out["spectrum"] = check_bool(f"{where}.spectrum", table["spectrum"])
    with checking():
        if "tolerance_check" in table:
            factor = check_number(f"{where}.tolerance_check", table["tolerance_check"])
            if not 0 <= factor < 1:
                spec_error(f"{where}.tolerance_check", f"must be in [0, 1), got {factor!r}")
            out["tolerance_check"] = float(factor)
    if "classifier" in table:
        with checking():
            out["classifier"] = _parse_classifier(table["classifier"], f"{where}.classifier")
    stop_if_errors()
    return AnalysisSettings(**out)


def check_bool(where: str, value) -> bool:
    """``value`` if it is ``true`` or ``false``, else a ``ValueError`` naming ``where``."""
    if not isinstance(value, bool):
        spec_error(where, f"must be true or false, got {value!r}")
    return value


@reports_all
def _parse_classifier(table, where: str) -> tuple[tuple[str, Any], ...]:
    """The ``[analysis.classifier]`` table: :class:`rotorjax.ClassifierSettings` fields."""
    sub = check_table(where, table)
    reject_unknown(where, sub, tuple(_CLASSIFIER_DEFAULTS))
    for k, v in sub.items():
        default = _CLASSIFIER_DEFAULTS.get(k)
        with checking():
            if isinstance(default, bool):
                check_bool(f"{where}.{k}", v)
            elif isinstance(default, int | float):
                check_number(f"{where}.{k}", v)
    return tuple(sorted(sub.items()))


@reports_all
def parse_initial_conditions(
    table: dict | None, where: str = "initial_conditions"
) -> tuple[tuple[str, tuple[float, ...]], ...]:
    """parse_initial_conditions(table, where="initial_conditions") -> ((name, state), ...)

    Named initial states ``(u, u', v, v')``, four finite numbers each, in the order written.
    No table (or an empty one) means the rotor starts at rest: ``(("rest", (0, 0, 0, 0)),)``.
    """
    table = check_table(where, {} if table is None else table)
    if not table:
        return (("rest", (0.0, 0.0, 0.0, 0.0)),)
    out = []
    for name, state in table.items():
        with checking():
            what = "a list of 4 numbers (u, u', v, v')"
            out.append((str(name), tuple(check_numbers(f"{where}.{name}", state, 4, what))))
    return tuple(out)


class AtlasSpec(eqx.Module):
    """A validated atlas specification: the grid of rotors :func:`rotorjax.run_atlas` runs.

    Build it with :func:`parse_spec`, :func:`load_spec` or :meth:`AtlasSpec.from_dict` (the
    format is in the module docstring).

    - ``model``: the model name; ``title``: free text;
    - ``kind``: ``"dimensionless"`` or ``"physical"`` (the keys of the grid);
    - ``axes``: the grid :class:`Axis` in order; ``fixed``: the ``(name, value)`` of the
      fixed parameters (defaults filled in);
    - ``initial_conditions``: the named states, the last axis ``ic``;
    - ``integration``, ``analysis``: the :class:`IntegrationSettings` and
      :class:`AnalysisSettings` of the run.
    """

    model: str = eqx.field(static=True)
    kind: str = eqx.field(static=True)
    axes: tuple[Axis, ...] = eqx.field(static=True)
    fixed: tuple[tuple[str, float], ...] = eqx.field(static=True)
    initial_conditions: tuple[tuple[str, tuple[float, ...]], ...] = eqx.field(static=True)
    integration: IntegrationSettings = eqx.field(static=True)
    analysis: AnalysisSettings = eqx.field(static=True)
    title: str = eqx.field(default="", static=True)

    @property
    def dims(self) -> tuple[str, ...]:
        """The names of the dimensions: the grid axes, then ``"ic"``."""
        return (*(a.name for a in self.axes), "ic")

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid shape, ``ic`` last."""
        return (*(len(a) for a in self.axes), len(self.initial_conditions))

    @property
    def num_lanes(self) -> int:
        return int(np.prod(self.shape))

    def grid_values(self) -> dict[str, np.ndarray]:
        """Every grid key (given or defaulted) as an array of the grid shape without ``ic``."""
        shape = self.shape[:-1]
        out = {k: np.full(shape, v) for k, v in self.fixed}
        for i, axis in enumerate(self.axes):
            view = [1] * len(shape)
            view[i] = len(axis)
            for m, v in zip(axis.members, axis.values, strict=True):
                out[m] = np.broadcast_to(np.reshape(np.array(v), view), shape).copy()
        return out

    def params(self) -> Params:
        """The dimensionless parameters of the grid (shape without ``ic``), eqs. (14), (17)."""
        return params_from_table(self.kind, self.grid_values())

    def initial_states(self) -> np.ndarray:
        """The initial states, ``(num_ic, 4)``."""
        return np.array([s for _, s in self.initial_conditions], float)

    def to_dict(self) -> dict:
        """The canonical plain-data form (ranges expanded): JSON/TOML-able, and
        ``AtlasSpec.from_dict(spec.to_dict()) == spec``."""
        grid: dict[str, Any] = {k: v for k, v in self.fixed}
        for a in self.axes:
            if a.zipped:
                grid[a.name] = {m: list(v) for m, v in zip(a.members, a.values, strict=True)}
            else:
                grid[a.name] = list(a.values[0])
        out = {
            "model": self.model,
            "grid": grid,
            "initial_conditions": {n: list(s) for n, s in self.initial_conditions},
            "integration": self.integration.to_dict(),
            "analysis": self.analysis.to_dict(),
        }
        if self.title:
            out["title"] = self.title
        return out

    @classmethod
    def from_dict(cls, data: dict) -> AtlasSpec:
        return parse_spec(data)


@reports_all
def scalar_params(where: str, table, required=("r",)) -> Params:
    """Scalar :class:`rotorjax.Params` from a table of numbers (keys: its fields), the
    `required` ones present; every problem is reported, named `where` (:class:`SpecError`)."""
    table = check_table(where, table)
    reject_unknown(where, table, PARAM_NAMES)
    for key in required:
        if key not in table:
            report(where, f"missing {key!r}")
    values = {}
    for k, v in table.items():
        if k in PARAM_NAMES:
            with checking():
                values[k] = check_number(f"{where}.{k}", v)
    stop_if_errors()
    try:
        return Params(**values)
    except ValueError as err:
        spec_error(where, str(err))


def params_from_table(kind: str, values: dict[str, np.ndarray]) -> Params:
    if kind == "physical":
        rotor = PhysicalRotor(**{k: values[k] for k in PHYSICAL_KEYS if k != "omega"})
        return rotor.params(values["omega"])
    if "zeta_e" in values or "zeta_i" in values:
        r = values["r"]
        he = damping_coefficient(values["zeta_e"], r) if "zeta_e" in values else values["he"]
        hi = damping_coefficient(values["zeta_i"], r) if "zeta_i" in values else values["hi"]
    else:
        he, hi = values["he"], values["hi"]
    return Params(r=values["r"], he=he, hi=hi, B0=values["B0"], B1=values["B1"], mu=values["mu"])


def _check_value(where: str, name: str, values: np.ndarray) -> None:
    if name in _POSITIVE and not np.all(values > 0):
        spec_error(where, f"must be > 0, got {values.min():g}")
    if name in _NONNEGATIVE and not np.all(values >= 0):
        spec_error(where, f"must be >= 0, got {values.min():g}")


def _check_distinct(key: str, members, columns) -> None:
    """Refuse an axis that repeats a point: the atlas is indexed by its values, and a
    repeated one would make two cells of one coordinate."""
    seen: dict[tuple, int] = {}
    for i, point in enumerate(zip(*(map(float, c) for c in columns), strict=True)):
        if point in seen:
            shown = point[0] if len(point) == 1 else dict(zip(members, point, strict=True))
            spec_error(
                key,
                f"repeats the point {shown} (positions {seen[point]} and {i}): an axis's points "
                "must differ, since the atlas is indexed by them",
            )
        seen[point] = i


def _is_zipped(value) -> bool:
    """Whether a grid entry is a zipped axis (a table that is not a range)."""
    return isinstance(value, dict) and not ({"start", "stop", "step", "num"} & set(value))


def _grid_members(table: dict, where: str) -> dict[str, str]:
    """Every parameter a grid gives, and the key it came from (one given twice reported)."""
    members: dict[str, str] = {}
    for key, value in table.items():
        for m in value if _is_zipped(value) else (key,):
            name = f"{where}.{key}.{m}" if _is_zipped(value) else f"{where}.{key}"
            if m in members:
                report(name, f"parameter {m!r} given twice")
            members[m] = name
    return members


def _check_members(members: dict[str, str], kind: str, where: str) -> None:
    """Report the parameters a ``kind`` grid does not know, and the missing or clashing ones."""
    allowed = PHYSICAL_KEYS if kind == "physical" else DIMENSIONLESS_KEYS
    other = DIMENSIONLESS_KEYS if kind == "physical" else PHYSICAL_KEYS
    for m, where_m in members.items():
        if m not in allowed:
            hint = f" (not allowed in a {kind} grid)" if m in other else ""
            report(where_m, f"unknown parameter{hint}; allowed: {', '.join(allowed)}")
    for m in _REQUIRED[kind]:
        if m not in members:
            report(where, f"missing required parameter {m!r} for a {kind} grid")
    if kind == "dimensionless":
        for a, b in (("he", "zeta_e"), ("hi", "zeta_i")):
            if a in members and b in members:
                report(members[b], f"give either {a!r} or {b!r}, not both")


@reports_all
def _zipped_axis(key: str, value: dict, allowed, where: str) -> Axis:
    """A zipped axis: its members' values, each a list or range, all of one length."""
    if key in allowed:
        spec_error(f"{where}.{key}", "a zipped axis may not be named after a parameter")
    if not value:
        spec_error(f"{where}.{key}", "empty zipped axis")
    vals = []
    for m, v in value.items():
        name = f"{where}.{key}.{m}"
        with checking():
            arr = parse_values(name, v)
            if arr.ndim == 0:
                spec_error(name, "a zipped axis member must be a list or a range")
            _check_value(name, m, arr)
            vals.append(arr)
    stop_if_errors()
    if len({len(v) for v in vals}) != 1:
        spec_error(
            f"{where}.{key}", f"zipped members have different lengths {[len(v) for v in vals]}"
        )
    _check_distinct(f"{where}.{key}", tuple(value), vals)
    return Axis(key, tuple(value), tuple(tuple(map(float, v)) for v in vals))


@reports_all
def parse_grid(table: dict, where: str = "grid"):
    """parse_grid(table, where="grid") -> (kind, axes, fixed)

    Validate a ``[grid]`` table: decide dimensionless or physical, parse every entry with
    :func:`parse_values`, check each parameter's range and fill in the defaults. Every
    problem of the table is reported (:class:`SpecError`), each naming its key.
    """
    table = check_table(where, table)
    if not table:
        spec_error(where, "empty grid")
    if "ic" in table:
        report(f"{where}.ic", "'ic' is reserved for the initial conditions axis")
    members = _grid_members(table, where)
    physical = any(m in _PHYSICAL_ONLY for m in members)
    kind = "physical" if physical else "dimensionless"
    allowed = PHYSICAL_KEYS if physical else DIMENSIONLESS_KEYS
    _check_members(members, kind, where)
    axes: list[Axis] = []
    fixed: dict[str, float] = {}
    for key, value in table.items():
        with checking():
            if _is_zipped(value):
                axes.append(_zipped_axis(key, value, allowed, where))
            elif key in allowed:
                arr = parse_values(f"{where}.{key}", value)
                _check_value(f"{where}.{key}", key, arr)
                if arr.ndim == 0:
                    fixed[key] = float(arr)
                else:
                    _check_distinct(f"{where}.{key}", (key,), [arr])
                    axes.append(Axis(key, (key,), (tuple(map(float, arr)),)))
    stop_if_errors()
    for m, v in _DEFAULTS[kind].items():
        if m not in members:
            if not physical and m in ("he", "hi") and f"zeta_{m[1]}" in members:
                continue
            fixed[m] = v
    return kind, tuple(axes), tuple(fixed.items())


@reports_all
def parse_spec(data: dict) -> AtlasSpec:
    """Validate an atlas specification given as a plain dict (the parsed TOML).

    Every check (keys, types, ranges, parameter values after conversion) runs here, before
    any work.

    **Arguments:**

    - `data`: the specification (the format is in the module docstring).

    **Returns:**

    An :class:`AtlasSpec`.

    **Raises:**

    A ``ValueError`` (:class:`SpecError`) listing every problem of the spec, each naming
    its key (``grid.B0: must be a number, got '0.05'``); a grid too large for the memory is
    refused by name too (``ROTORJAX_ALLOW_LARGE=1`` lifts it).
    """
    data = check_table("spec", data)
    reject_unknown("", data, TOP_KEYS)
    model = checked(parse_model, data)
    title = checked(parse_title, data)
    if "grid" not in data:
        report("grid", "missing table")
    grid = checked(parse_grid, data["grid"]) if "grid" in data else None
    initial = checked(parse_initial_conditions, data.get("initial_conditions"))
    integration = checked(parse_integration, data.get("integration"))
    analysis = checked(parse_analysis, data.get("analysis"))
    if "cluster" in data:  # where it runs: checked here, not part of the atlas's identity
        from .cluster import parse_cluster

        checked(parse_cluster, data["cluster"])
    stop_if_errors()
    kind, axes, fixed = grid
    spec = AtlasSpec(
        model=model,
        kind=kind,
        axes=axes,
        fixed=fixed,
        initial_conditions=initial,
        integration=integration,
        analysis=analysis,
        title=title,
    )
    # the parameter check below materialises the grid: refuse one that cannot fit first
    size = float(np.prod(spec.shape[:-1], dtype=float))
    check_memory("grid", f"a grid of {size:.3g} points", size * 8 * 2 * (len(spec.fixed) + 8))
    try:
        spec.params()
    except ValueError as err:  # a converted value out of range (e.g. he from zeta_e)
        spec_error("grid", f"invalid parameters after conversion: {err}")
    return spec


def parse_model(data: dict) -> str:
    """The spec's ``model`` key (default ``"coupled"``), checked against the built-in models."""
    model = data.get("model", "coupled")
    if model not in MODELS:
        spec_error("model", f"unknown model {model!r} (one of {', '.join(MODELS)})")
    return model


def load_spec(path: str) -> AtlasSpec:
    """Read and validate a TOML atlas specification file (:func:`parse_spec`).

    **Arguments:**

    - `path`: the TOML file.

    **Returns:**

    An :class:`AtlasSpec`.

    **Raises:**

    ``FileNotFoundError`` for a missing file; ``ValueError`` naming the file for one that
    is not valid TOML, or naming the key for an invalid specification.
    """
    return load_toml(path, parse_spec)


def spec_difference(stored: dict, new: dict, prefix: str = "") -> str | None:
    """The first key (dotted path) whose value differs between two spec dicts, or None."""
    for key in sorted(set(stored) | set(new)):
        name = f"{prefix}{key}"
        if key not in stored:
            return f"{name} (not in the stored spec)"
        if key not in new:
            return f"{name} (only in the stored spec)"
        a, b = stored[key], new[key]
        if isinstance(a, dict) and isinstance(b, dict):
            inner = spec_difference(a, b, f"{name}.")
            if inner:
                return inner
        elif a != b:
            return f"{name} (stored {json.dumps(a)[:60]}, now {json.dumps(b)[:60]})"
    return None


# ---------------------------------------------------------------------------------------------
# The reference of the atlas spec (docs/guides/spec-reference.md), from the tables above.
# ---------------------------------------------------------------------------------------------

#: The tables an atlas spec shares with the sweep and basin specs.
INITIAL_CONDITIONS_SECTION = Section(
    "initial_conditions",
    "Named initial states, in the order written; their names form the last grid axis, `ic`. "
    "No table (or an empty one): one state at rest, named `rest`.",
    (Key("NAME", "list of 4 numbers", NO_DEFAULT, "a state (u, u', v, v') at tau = 0"),),
)
INTEGRATION_SECTION = Section(
    "integration",
    "The horizon (section 4 of the seed paper: 2000 + 2000 cycles) and the engine's "
    "settings, the fields of `rotorjax.Integrator` but those the runner decides "
    f"({', '.join(RUNNER_FIELDS)}). Every key is optional.",
    INTEGRATION_TABLE,
)
ANALYSIS_SECTION = Section(
    "analysis",
    "What `rotorjax.analyse` computes of each rotor. Every key is optional.",
    ANALYSIS_TABLE,
)
CLASSIFIER_SECTION = Section(
    "analysis.classifier",
    "The thresholds of the classification of Fig. 4, the fields of "
    "`rotorjax.ClassifierSettings` (exponents and rates in units of 1/tau). Every key is "
    "optional.",
    classifier_table(),
)
RANGE_SECTION = Section(
    "",
    "A grid entry (and a sweep's values, a basin axis) is a number (a fixed value), a list "
    "of numbers, or a range table such as `{ start = 0.02, stop = 0.08, step = 0.01 }`: "
    "ascending, `stop` included when it falls on the step.",
    RANGE_KEYS,
    title="Ranges `{ start, stop, step | num }`",
)
GRID_SECTION = Section(
    "grid",
    "A dimensionless grid: the coefficients of eq. (17). A table whose keys are parameters, "
    "each a list or range of one length, is a zipped axis named by its key (e.g. "
    "`damping = { he = [0.05, 0.0], hi = [0.0, 0.05] }`).",
    GRID_DIMENSIONLESS,
)
GRID_PHYSICAL_SECTION = Section(
    "grid",
    "A physical grid (any of `L, d, m, E, T0, e, omega, g` makes it one), in SI units, "
    "converted per point by eqs. (14) and (17).",
    GRID_PHYSICAL,
    title="`[grid]`, physical",
)
ATLAS_REFERENCE = SpecReference(
    "Atlas specs",
    "rotorjax atlas run SPEC --out A.h5",
    "A grid of rotors (section 5 and Fig. 4 of the seed paper), each integrated, analysed "
    "and classified ([atlases guide](atlases.md)). The grid axes are the listed and ranged "
    "keys of `[grid]` in the order written, then `ic`.",
    (
        Section("", "The keys outside any table.", ATLAS_TOP),
        GRID_SECTION,
        GRID_PHYSICAL_SECTION,
        INITIAL_CONDITIONS_SECTION,
        INTEGRATION_SECTION,
        ANALYSIS_SECTION,
        CLASSIFIER_SECTION,
        RANGE_SECTION,
    ),
)
