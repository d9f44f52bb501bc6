"""The continuation spec: a TOML file describing one branch to follow with
:func:`rotorjax.continue_orbit`, validated with the validators of this layer.

The format::

    model = "coupled"
    [params]                    # the fixed parameters (or a [path] table)
    r = 1.0
    he = 0.1
    B1 = 0.05
    [continuation]
    parameter = "r"             # the field varied
    start = 0.8
    stop = 2.0
    period = 1
    guess = [0.0, 0.0, 0.0, 0.0]
    settle_cycles = 0           # integrate from guess first
    ds = 0.02                   # ds_min, ds_max, max_points, tol, bounds = [lo, hi]
    [path]                      # instead of [params]: eq. (27), continued in r
    law = "fixed_rotor"
    reference = { r = 3.5, he = 0.05, hi = 0.0, B0 = 0.045, B1 = 0.179 }
    [integration]               # solver, rtol, atol, max_steps_per_cycle (shooting's defaults)

The ``[integration]`` table is named as in every other kind of spec; its old name here,
``[integrator]``, is still read, with a ``FutureWarning`` to rename it. Every problem of a
spec is reported at once, before any work: one ``ValueError`` lists them all, each naming its
key (``continuation.period: ...``); :func:`load_continuation_spec` adds the file name.
"""

from __future__ import annotations

import equinox as eqx

from .._engine import Integrator
from .._io import load_toml
from .._model import PARAM_NAMES, ParameterPath
from .._orbits import SHOOTING_INTEGRATOR, Branch, continue_orbit
from .errors import checked, checking, report, reports_all, spec_error, stop_if_errors
from .reference import NO_DEFAULT, REQUIRED, Key, Section, SpecReference, field_keys, names
from .spec import (
    PARAMS_TABLE,
    check_integer,
    check_integrator_field,
    check_number,
    check_numbers,
    check_positive,
    check_table,
    parse_model,
    reject_unknown,
    rename_key,
    scalar_params,
)

#: The top level of a continuation spec.
CONTINUATION_TOP = (
    Key("model", "string", "coupled", "the model (as in atlas specs)"),
    Key("params", "table", NO_DEFAULT, "the fixed parameters, scalars (or give `[path]`)"),
    Key("continuation", "table", REQUIRED, "the branch: the parameter, its range, the guess"),
    Key("path", "table", NO_DEFAULT, "instead of `[params]`: eq. (27)'s law, continued in r"),
    Key("integration", "table", NO_DEFAULT, "the engine settings of the shooting"),
)
SPEC_KEYS = names(CONTINUATION_TOP)
#: The optional positive numbers of ``[continuation]`` and their defaults.
STEP_DEFAULTS = (("ds", 0.02), ("ds_min", 1e-6), ("ds_max", 0.1), ("tol", 1e-10))
_STEP = dict(STEP_DEFAULTS)
#: The ``[continuation]`` table.
CONTINUATION_TABLE = (
    Key("parameter", "string", NO_DEFAULT, "the field of `[params]` varied (`r` on a path)"),
    Key("start", "number", REQUIRED, "where the branch starts"),
    Key("stop", "number", REQUIRED, "where it should end (!= start)"),
    Key("period", "integer", 1, "the period of the orbit, in forcing cycles (>= 1)"),
    Key("guess", "list of 4 numbers", [0.0, 0.0, 0.0, 0.0], "the first guess of the state"),
    Key("settle_cycles", "integer", 0, "cycles integrated from the guess before shooting"),
    Key("ds", "number", _STEP["ds"], "the first pseudo-arclength step (> 0)"),
    Key("ds_min", "number", _STEP["ds_min"], "the smallest step before giving up (> 0)"),
    Key("ds_max", "number", _STEP["ds_max"], "the largest step (> 0)"),
    Key("max_points", "integer", 500, "the most points on the branch (>= 1)"),
    Key("tol", "number", _STEP["tol"], "the Newton tolerance of each point (> 0)"),
    Key("bounds", "[low, high]", NO_DEFAULT, "stop when the parameter leaves these bounds"),
)
CONTINUATION_KEYS = names(CONTINUATION_TABLE)
INTEGRATOR_KEYS = ("solver", "rtol", "atol", "max_steps_per_cycle")
#: The ``[integration]`` table of the shooting specs (continuation, curve): those
#: :class:`Integrator` fields, shooting's defaults.
INTEGRATOR_TABLE = tuple(
    k._replace(default=getattr(SHOOTING_INTEGRATOR, k.name))
    for k in field_keys(Integrator)
    if k.name in INTEGRATOR_KEYS
)
#: The ``[path]`` table.
PATH_TABLE = (
    Key("law", "string", REQUIRED, "`fixed_rotor`: the fixed rotor run at other speeds, eq. (27)"),
    Key("reference", "table", REQUIRED, "the rotor at one speed: scalar parameters, `r` given"),
)


class ContinuationSpec(eqx.Module):
    """A validated continuation spec (:func:`parse_continuation_spec`).

    **Fields:**

    - `model`: the model name.
    - `path`: the :class:`rotorjax.ParameterPath` continued along.
    - `options`: the keyword arguments of :func:`rotorjax.continue_orbit` (``start``,
      ``stop``, ``period``, ``guess``, ``settle_cycles``, ``ds``, ``ds_min``, ``ds_max``,
      ``tol``, ``max_points`` and, when given, ``bounds``).
    - `integrator`: the engine settings.
    """

    model: str = eqx.field(static=True)
    path: ParameterPath
    options: dict = eqx.field(static=True)
    integrator: Integrator = eqx.field(static=True)


@reports_all
def parse_path(data: dict, parameter) -> ParameterPath:
    """The path of a shooting spec: ``[params]`` with the varied ``parameter`` (``None``:
    not given), or a ``[path]`` table (eq. (27), continued in r).

    **Arguments:**

    - `data`: the spec.
    - `parameter`: the parameter varied, as the spec gives it.

    **Returns:**

    The :class:`rotorjax.ParameterPath`.

    **Raises:**

    A ``ValueError`` (:class:`SpecError`) listing every problem, each naming its key.
    """
    if "path" not in data:
        if "params" not in data:
            spec_error("params", "missing table (or give a [path] table)")
        base = checked(scalar_params, "params", data["params"])
        if parameter not in PARAM_NAMES:
            report("continuation.parameter", f"must be one of {PARAM_NAMES}, got {parameter!r}")
        stop_if_errors()
        return ParameterPath.single(base, parameter)
    path_t = check_table("path", data["path"])
    if path_t.get("law") != "fixed_rotor":
        report("path.law", f"must be 'fixed_rotor', got {path_t.get('law')!r}")
    reject_unknown("path", path_t, names(PATH_TABLE))
    if "params" in data:
        report("path", "give either [params] or [path], not both")
    reference = checked(scalar_params, "path.reference", path_t.get("reference"))
    if (parameter or "r") != "r":
        report("continuation.parameter", "must be 'r' along a fixed_rotor path")
    stop_if_errors()
    return ParameterPath.fixed_rotor(reference)


def _parse_bounds(value) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        spec_error("continuation.bounds", f"must be [low, high], got {value!r}")
    lo, hi = check_numbers("continuation.bounds", value, 2, "[low, high]")
    if not lo < hi:
        spec_error("continuation.bounds", f"must have low < high, got {value!r}")
    return lo, hi


@reports_all
def _parse_options(cont: dict) -> dict:
    """The keyword arguments of :func:`rotorjax.continue_orbit` from ``[continuation]``."""
    where = "continuation"
    opts: dict = {}
    for key in ("start", "stop"):
        if key not in cont:
            report(where, f"missing {key!r}")
        else:
            with checking():
                opts[key] = check_number(f"{where}.{key}", cont[key])
    with checking():
        opts["period"] = check_integer(f"{where}.period", cont.get("period", 1), 1)
    with checking():
        opts["guess"] = check_numbers(f"{where}.guess", cont.get("guess", [0.0] * 4), 4)
    with checking():
        settle = cont.get("settle_cycles", 0)
        opts["settle_cycles"] = check_integer(f"{where}.settle_cycles", settle, 0)
    for key, default in STEP_DEFAULTS:
        with checking():
            opts[key] = check_positive(f"{where}.{key}", cont.get(key, default))
    default = CONTINUATION_TABLE[CONTINUATION_KEYS.index("max_points")].default
    with checking():
        points = cont.get("max_points", default)
        opts["max_points"] = check_integer(f"{where}.max_points", points, 1)
    if "bounds" in cont:
        with checking():
            opts["bounds"] = _parse_bounds(cont["bounds"])
    if opts.get("start", 0) == opts.get("stop", 1):
        report(where, "start and stop must differ")
    return opts


@reports_all
def parse_shooting_integration(table, where: str = "integration") -> Integrator:
    """The ``[integration]`` table of a shooting spec (continuation, curve): the
    :class:`rotorjax.Integrator` fields of :data:`INTEGRATOR_KEYS`, with the defaults of
    shooting (:data:`SHOOTING_INTEGRATOR`, tighter than an atlas's).

    **Arguments:**

    - `table`: the table (``None``: every default).
    - `where`: its name in errors (the old name ``"integrator"`` for a spec that uses it:
      the parsers read it with :func:`rename_key`).

    **Returns:**

    The :class:`rotorjax.Integrator`.

    **Raises:**

    A ``ValueError`` (:class:`SpecError`) listing every problem, each naming its key.
    """
    table = check_table(where, {} if table is None else table)
    reject_unknown(where, table, INTEGRATOR_KEYS)
    given = {k: v for k, v in table.items() if k in INTEGRATOR_KEYS}
    for key, value in given.items():
        with checking():
            check_integrator_field(f"{where}.{key}", key, value)
    stop_if_errors()
    defaults = {key: getattr(SHOOTING_INTEGRATOR, key) for key in INTEGRATOR_KEYS}
    try:
        return Integrator(**{**defaults, **given})
    except ValueError as err:
        spec_error(where, str(err))


@reports_all
def parse_continuation_spec(data: dict) -> ContinuationSpec:
    """Validate a continuation spec given as a plain dict (the parsed TOML; the format is in
    the module docstring).

    **Arguments:**

    - `data`: the spec.

    **Returns:**

    A :class:`ContinuationSpec`.

    **Raises:**

    A `ValueError` (:class:`SpecError`) listing every problem of the spec, each naming its
    key: an unknown or missing key, a value of the wrong type or range.
    """
    data = check_table("spec", data)
    data, integration = rename_key(data, "integrator", "integration")
    reject_unknown("", data, SPEC_KEYS)
    model = checked(parse_model, data)
    cont = None
    if "continuation" not in data:
        report("continuation", "missing table")
    else:
        cont = checked(check_table, "continuation", data["continuation"])
    if cont is not None:
        reject_unknown("continuation", cont, CONTINUATION_KEYS)
    # without a [continuation] table (reported) the path is checked as if in r
    path = checked(parse_path, data, "r" if cont is None else cont.get("parameter"))
    options = None if cont is None else checked(_parse_options, cont)
    integrator = checked(parse_shooting_integration, data.get("integration"), integration)
    stop_if_errors()
    return ContinuationSpec(model=model, path=path, options=options, integrator=integrator)


def load_continuation_spec(filename: str) -> ContinuationSpec:
    """Read and validate a continuation spec file (TOML; the format is in the module
    docstring).

    **Arguments:**

    - `filename`: the TOML file.

    **Returns:**

    A :class:`ContinuationSpec`.

    **Raises:**

    `FileNotFoundError` for a missing file; `ValueError` naming the file (and the key) for
    invalid TOML or an invalid spec.
    """
    return load_toml(filename, parse_continuation_spec)


def continue_spec(spec: ContinuationSpec, progress=None) -> Branch:
    """Follow the branch a spec describes, with :func:`rotorjax.continue_orbit`.

    **Arguments:**

    - `spec`: a :class:`ContinuationSpec`.
    - `progress`: optional ``callable(point_index, lam)``.

    **Returns:**

    The :class:`rotorjax.Branch`.

    **Raises:**

    `ValueError` as :func:`rotorjax.continue_orbit` (no orbit found from the guess, a failed
    settling run).
    """
    o = dict(spec.options)
    return continue_orbit(
        spec.model,
        spec.path,
        o.pop("guess"),
        o.pop("start"),
        o.pop("stop"),
        o.pop("period"),
        integrator=spec.integrator,
        progress=progress,
        **o,
    )


#: The tables a continuation spec shares with the curve spec.
PARAMS_SECTION = Section(
    "params", "The fixed parameters of the rotor (eq. (17)), scalars.", PARAMS_TABLE
)
PATH_SECTION = Section(
    "path", "Instead of `[params]`: a path of parameters, continued in r.", PATH_TABLE
)
PATH_REFERENCE_SECTION = Section(
    "path.reference",
    "The reference rotor of the path (case (26) for eq. (27)), scalars.",
    PARAMS_TABLE,
)
SHOOTING_INTEGRATION_SECTION = Section(
    "integration",
    "The engine settings of the shooting (the `[integration]` of an atlas, less the "
    "horizon and the engine's other fields); the defaults are shooting's, tighter than an "
    "atlas's. The table's old name, `[integrator]`, is still read, with a warning to "
    "rename it.",
    INTEGRATOR_TABLE,
)
#: The reference of the continuation spec (docs/guides/spec-reference.md).
CONTINUATION_REFERENCE = SpecReference(
    "Continuation specs",
    "rotorjax orbits continue SPEC --out B.h5",
    "One branch of periodic orbits followed by pseudo-arclength continuation, with its "
    "Floquet multipliers and bifurcations ([orbits guide](orbits.md)).",
    (
        Section("", "The keys outside any table.", CONTINUATION_TOP),
        PARAMS_SECTION,
        Section("continuation", "The branch to follow.", CONTINUATION_TABLE),
        PATH_SECTION,
        PATH_REFERENCE_SECTION,
        SHOOTING_INTEGRATION_SECTION,
    ),
)
