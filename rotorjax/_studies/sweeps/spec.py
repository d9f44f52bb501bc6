"""Sweep specifications: the TOML (or dict) form of a sweep, ``rotorjax bifurcation
SPEC.toml``, validated before any work with the validators of :mod:`rotorjax._specs` (every
problem of a spec reported at once, by their shared error collector)."""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import numpy as np

from ..._io import load_toml
from ..._model import PhysicalRotor
from ..._specs import (
    ANALYSIS_SECTION,
    GRID_PHYSICAL,
    INITIAL_CONDITIONS_SECTION,
    INTEGRATION_SECTION,
    NO_DEFAULT,
    PARAMS_TABLE,
    RANGE_SECTION,
    REQUIRED,
    Key,
    Section,
    SpecReference,
    check_choice,
    check_integer,
    check_number,
    check_table,
    checked,
    checking,
    names,
    parse_analysis,
    parse_initial_conditions,
    parse_integration,
    parse_model,
    parse_title,
    parse_values,
    reject_unknown,
    report,
    reports_all,
    scalar_params,
    spec_error,
    stop_if_errors,
)
from .bifurcation import MODES, Sweep, bifurcation
from .path import PATH_LAWS, SweepPath

#: The top level of a sweep spec.
SWEEP_TOP = (
    Key("model", "string", "coupled", "the model (as in atlas specs)"),
    Key("title", "string", "", "free text, stored with the results"),
    Key("sweep", "table", REQUIRED, "the swept parameter, its values and the mode"),
    Key("path", "table", NO_DEFAULT, "how the other parameters follow the swept value"),
    Key("grid", "table", NO_DEFAULT, "law `none`: the fixed parameters, scalars"),
    Key("initial_conditions", "table", NO_DEFAULT, "the named initial states (default: rest)"),
    Key("integration", "table", NO_DEFAULT, "the horizon and the engine settings"),
    Key("analysis", "table", NO_DEFAULT, "what is computed of each rotor"),
)
SWEEP_TOP_KEYS = names(SWEEP_TOP)
#: The ``[sweep]`` table.
SWEEP_TABLE = (
    Key("parameter", "string", REQUIRED, "a field of Params, or `omega` on a physical path"),
    Key("values", "list or range", REQUIRED, "the swept values, strictly increasing"),
    Key("mode", "string", "independent", f"one of {', '.join(MODES)}"),
    Key("values_per_step", "integer", NO_DEFAULT, "independent values per batched call"),
)
#: The ``[path]`` table of a sweep.
SWEEP_PATH_TABLE = (
    Key("law", "string", "none", f"one of {', '.join(PATH_LAWS)}"),
    Key("reference", "table", NO_DEFAULT, "law `fixed_rotor`: the rotor at one speed (scalars)"),
    Key("rotor", "table", NO_DEFAULT, "law `physical`: the rig, SI units (`[path.rotor]`)"),
)
#: The ``[grid]`` of law ``none``: scalar parameters, the swept one given by ``[sweep]``.
SWEEP_GRID_TABLE = tuple(
    k._replace(default=NO_DEFAULT, meaning=f"{k.meaning}; required unless swept")
    if k.default is REQUIRED
    else k
    for k in PARAMS_TABLE
)
#: The ``[path.rotor]`` table: a physical rig without its speed.
ROTOR_TABLE = tuple(k._replace(type="number") for k in GRID_PHYSICAL if k.name != "omega")


class SweepSpec(eqx.Module):
    """A validated sweep specification: what :func:`run_sweep` runs.

    Built by :func:`parse_sweep_spec` or :func:`load_sweep_spec`. ``path`` is the
    :class:`SweepPath` the parameters follow, ``values`` the swept values (increasing),
    ``mode`` one of :data:`MODES`; ``initial_conditions``, ``integration`` and ``analysis``
    are the parsed tables of :mod:`rotorjax._specs`; ``data`` keeps the plain dict it came
    from (stored with the results, compared on resume). :meth:`run` runs it in memory.
    """

    model: str = eqx.field(static=True)
    path: SweepPath
    values: np.ndarray
    mode: str = eqx.field(static=True)
    initial_conditions: tuple = eqx.field(static=True)
    integration: object = eqx.field(static=True)
    analysis: object = eqx.field(static=True)
    title: str = eqx.field(default="", static=True)
    values_per_step: int | None = eqx.field(default=None, static=True)
    data: dict | None = eqx.field(default=None, static=True)

    def run(self, *, store=None, progress=None) -> Sweep:
        """Run the sweep in memory (or into ``store``): :func:`bifurcation`."""
        a = self.analysis
        settings = a.kwargs().get("settings")
        return bifurcation(
            self.model,
            self.path,
            self.values,
            {n: s for n, s in self.initial_conditions},
            mode=self.mode,
            transient_cycles=self.integration.transient_cycles,
            record_cycles=self.integration.record_cycles,
            samples_per_cycle=a.samples_per_cycle,
            lyapunov=a.lyapunov != "none",
            max_period=a.max_period,
            settings=settings,
            integrator=self.integration.integrator(),
            values_per_step=self.values_per_step,
            store=store,
            progress=progress,
        )


class _SweepTable(NamedTuple):
    """The ``[sweep]`` table, validated."""

    parameter: str
    values: np.ndarray
    mode: str
    values_per_step: int | None


@reports_all
def parse_sweep_spec(data: dict) -> SweepSpec:
    """Validate a sweep specification given as a plain dict (parsed TOML), before any work.

    The format (the ``[initial_conditions]``, ``[integration]`` and ``[analysis]`` tables
    are those of atlas specs, :mod:`rotorjax._specs`)::

        model = "coupled"
        [sweep]
        parameter = "r"                  # a field of Params, or "omega" on a physical path
        values = { start = 0.5, stop = 10.0, step = 0.25 }   # or a list
        mode = "independent"             # or continuation-up / -down / -both
        values_per_step = 8              # optional: independent values per batched call
        [path]                           # optional
        law = "fixed_rotor"              # or "physical" (with rotor = {L, d, m, E, T0, ...})
        reference = { r = 3.5, he = 0.05, hi = 0.0, B0 = 0.045, B1 = 0.179 }
        [grid]                           # law "none": the fixed parameters (scalars)
        [initial_conditions]  [integration]  [analysis]

    **Arguments:**

    - `data`: the specification.

    **Returns:**

    A :class:`SweepSpec` (``data`` kept in it, stored with the results).

    **Raises:**

    A ``ValueError`` listing every problem of the spec, each naming its key
    (``sweep.values: must be strictly increasing``).
    """
    data = check_table("spec", data)
    reject_unknown("", data, SWEEP_TOP_KEYS)
    model = checked(parse_model, data)
    title = checked(parse_title, data)
    sweep = checked(_parse_sweep_table, data)
    path = None if sweep is None else checked(_parse_path, data, sweep.parameter, sweep.values)
    initial = checked(parse_initial_conditions, data.get("initial_conditions"))
    integration = checked(parse_integration, data.get("integration"))
    analysis = checked(parse_analysis, data.get("analysis"))
    stop_if_errors()
    return SweepSpec(
        model=model,
        path=path,
        values=sweep.values,
        mode=sweep.mode,
        initial_conditions=initial,
        integration=integration,
        analysis=analysis,
        title=title,
        values_per_step=sweep.values_per_step,
        data=data,
    )


@reports_all
def _parse_sweep_table(data: dict) -> _SweepTable:
    """The ``[sweep]`` table: the swept parameter, its strictly increasing values, the mode
    and the optional number of independent values per batched call."""
    if "sweep" not in data:
        spec_error("sweep", "missing table")
    sweep = check_table("sweep", data["sweep"])
    reject_unknown("sweep", sweep, names(SWEEP_TABLE))
    for key in ("parameter", "values"):
        if key not in sweep:
            report("sweep", f"missing {key!r}")
    values = None
    if "values" in sweep:
        with checking():
            values = np.atleast_1d(parse_values("sweep.values", sweep["values"]))
            if len(values) > 1 and not np.all(np.diff(values) > 0):
                spec_error("sweep.values", "must be strictly increasing")
    mode = checked(check_choice, "sweep.mode", sweep.get("mode", "independent"), MODES)
    vps = sweep.get("values_per_step")
    if vps is not None:
        vps = checked(check_integer, "sweep.values_per_step", vps, 1)
    stop_if_errors()
    return _SweepTable(sweep["parameter"], values, mode, vps)


@reports_all
def _parse_path(data: dict, parameter, values: np.ndarray) -> SweepPath:
    """The ``[path]`` table (with ``[grid]`` for the law ``"none"``): how the parameters
    follow the swept value, checked on every value."""
    path_t = check_table("path", data.get("path", {"law": "none"}))
    reject_unknown("path", path_t, names(SWEEP_PATH_TABLE))
    law = check_choice("path.law", path_t.get("law", "none"), PATH_LAWS)
    base = rotor = None
    if law == "fixed_rotor":
        if "reference" not in path_t:
            report("path.reference", "the fixed_rotor law needs a reference point")
        if "grid" in data:
            report("grid", "not used with the fixed_rotor law (give path.reference)")
        if "reference" in path_t:
            base = checked(scalar_params, "path.reference", path_t["reference"])
    elif law == "physical":
        rotor = checked(_parse_rotor, path_t.get("rotor"))
    else:
        grid = check_table("grid", data.get("grid", {}))
        fixed = {k: v for k, v in grid.items()}
        fixed.setdefault(parameter, float(values[0]))
        base = checked(scalar_params, "grid", fixed, required=())
    stop_if_errors()
    try:
        path = SweepPath(parameter, law, base, rotor)
        path.params(values)
    except ValueError as err:
        spec_error("sweep.parameter" if "parameter" in str(err) else "sweep.values", str(err))
    return path


@reports_all
def _parse_rotor(table) -> PhysicalRotor:
    """The ``path.rotor`` table of a physical path: a :class:`rotorjax.PhysicalRotor`."""
    rt = check_table("path.rotor", table)
    reject_unknown("path.rotor", rt, names(ROTOR_TABLE))
    given = {}
    for k, v in rt.items():
        if k in names(ROTOR_TABLE):
            with checking():
                given[k] = check_number(f"path.rotor.{k}", v)
    stop_if_errors()
    try:
        return PhysicalRotor(**given)
    except TypeError as err:
        spec_error("path.rotor", f"incomplete rotor ({err})")
    except ValueError as err:
        spec_error("path.rotor", str(err))


def load_sweep_spec(path: str) -> SweepSpec:
    """Read and validate a TOML sweep specification file (:func:`parse_sweep_spec`).

    **Arguments:**

    - `path`: the TOML file.

    **Returns:**

    A :class:`SweepSpec`.

    **Raises:**

    ``FileNotFoundError`` for a missing file; ``ValueError`` naming the file for one that
    is not valid TOML, or naming the key for an invalid specification.
    """
    return load_toml(path, parse_sweep_spec)


#: The reference of the sweep spec (docs/guides/spec-reference.md).
SWEEP_REFERENCE = SpecReference(
    "Sweep specs",
    "rotorjax bifurcation SPEC --out S.h5",
    "One parameter swept (or a path of parameters, eq. (27)) for named sets of initial "
    "conditions: bifurcation diagrams (Fig. 6) and frequency responses "
    "([sweeps guide](sweeps.md)).",
    (
        Section("", "The keys outside any table.", SWEEP_TOP),
        Section("sweep", "The swept parameter and how each value starts.", SWEEP_TABLE),
        Section("path", "How the parameters follow the swept value.", SWEEP_PATH_TABLE),
        Section(
            "path.reference", "The reference rotor of a `fixed_rotor` path, scalars.", PARAMS_TABLE
        ),
        Section("path.rotor", "The rig of a `physical` path, SI units.", ROTOR_TABLE),
        Section(
            "grid",
            "Law `none`: the fixed parameters, scalars (the swept one defaults to its first "
            "value).",
            SWEEP_GRID_TABLE,
        ),
        INITIAL_CONDITIONS_SECTION,
        INTEGRATION_SECTION,
        ANALYSIS_SECTION,
        RANGE_SECTION,
    ),
)
