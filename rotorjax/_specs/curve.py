"""The curve spec: a TOML file describing one two-parameter bifurcation curve to follow with
:func:`rotorjax.continue_curve`, validated with the validators of this layer.

The format::

    model = "coupled"
    [params]                    # the fixed parameters (or a [path] table, as for continuation)
    r = 1.0
    he = 0.1
    B1 = 0.05
    [curve]
    kind = "fold"               # "fold", "period_doubling" or "neimark_sacker"
    parameters = ["r", "B1"]    # p1 (the path's parameter) and p2
    period = 1
    start = { r = 1.16, B1 = 0.05 }          # a guess, refined first at fixed p2 ...
    guess = [-0.1, 0.48, -0.48, -0.1]        # ... with the orbit's section point
                                # (the shipped example orbits_curve_whirl)
    # branch = "branch.h5"      # ... or a branch file (rotorjax orbits continue) and
    # index = 0                 #     the position of a bifurcation in it
    bounds = { r = [0.9, 1.6], B1 = [0.0, 0.08] }
    ds = 0.01                   # ds_min, ds_max, max_points, tol, max_iter
    [path]                      # instead of [params]: eq. (27) in r, p2 a reference field
    law = "fixed_rotor"
    reference = { r = 3.5, he = 0.05, hi = 0.0, B0 = 0.045, B1 = 0.179 }
    [integration]               # solver, rtol, atol, max_steps_per_cycle (shooting's defaults)

With ``branch`` the model and the path are those of the branch file (``[params]`` and
``[path]`` are not given; a ``model`` must agree), and a relative ``branch`` is read from the
spec file's folder. The ``[integration]`` table's old name, ``[integrator]``, is still read,
with a ``FutureWarning``. Every problem of a spec is reported at once, before any work: one
``ValueError`` lists them all, each naming its key (``curve.kind: ...``);
:func:`load_curve_spec` adds the file name.
"""

from __future__ import annotations

import dataclasses
import os

import equinox as eqx

from .._engine import Integrator
from .._io import load_toml
from .._model import PARAM_NAMES, ParameterPath
from .._orbits import (
    CURVE_KINDS,
    BifurcationCurve,
    continue_curve,
    curve_from_branch,
    read_branch,
)
from .continuation import (
    PARAMS_SECTION,
    PATH_REFERENCE_SECTION,
    PATH_SECTION,
    SHOOTING_INTEGRATION_SECTION,
    parse_path,
    parse_shooting_integration,
)
from .errors import checked, checking, report, reports_all, spec_error, stop_if_errors
from .reference import NO_DEFAULT, REQUIRED, Key, Section, SpecReference, names
from .spec import (
    check_choice,
    check_integer,
    check_number,
    check_numbers,
    check_positive,
    check_table,
    parse_model,
    reject_unknown,
    rename_key,
)

#: The top level of a curve spec.
CURVE_TOP = (
    Key("model", "string", "coupled", "the model (as in atlas specs; with `branch`: the branch's)"),
    Key("params", "table", NO_DEFAULT, "the fixed parameters, scalars (or give `[path]`)"),
    Key("path", "table", NO_DEFAULT, "instead of `[params]`: eq. (27)'s law, continued in r"),
    Key("curve", "table", REQUIRED, "the curve: its kind, its two parameters, its start"),
    Key("integration", "table", NO_DEFAULT, "the engine settings of the shooting"),
)
SPEC_KEYS = names(CURVE_TOP)
#: The optional positive numbers of ``[curve]`` and their defaults.
STEP_DEFAULTS = (("ds", 0.01), ("ds_min", 1e-6), ("ds_max", 0.05), ("tol", 1e-10))
_STEP = dict(STEP_DEFAULTS)
#: The ``[curve]`` table.
CURVE_TABLE = (
    Key("kind", "string", NO_DEFAULT, f"one of {', '.join(CURVE_KINDS)} (not with `branch`)"),
    Key("parameters", "[p1, p2]", REQUIRED,
        "the two parameters: p1 the path's (`r` on a path), p2 a field of Params"),
    Key("period", "integer", 1, "the period of the orbit, in forcing cycles (not with `branch`)"),
    Key("start", "table", NO_DEFAULT,
        "a guess of the first point, `{ p1 = ..., p2 = ... }`, refined at fixed p2 first"),
    Key("guess", "list of 4 numbers", NO_DEFAULT, "the section point of the orbit at `start`"),
    Key("branch", "string", NO_DEFAULT,
        "instead of `start` and `guess`: a branch file (`rotorjax orbits continue`), relative "
        "to the spec's folder"),
    Key("index", "integer", 0, "with `branch`: the position of the bifurcation in it"),
    Key("bounds", "table", REQUIRED, "`{ p1 = [low, high], p2 = [low, high] }`: where it stops"),
    Key("ds", "number", _STEP["ds"], "the first step along the curve (> 0)"),
    Key("ds_min", "number", _STEP["ds_min"], "the smallest step before giving up (> 0)"),
    Key("ds_max", "number", _STEP["ds_max"], "the largest step (> 0, >= ds)"),
    Key("max_points", "integer", 200, "the most points on the curve (>= 1)"),
    Key("tol", "number", _STEP["tol"], "the Newton tolerance of each point (> 0)"),
    Key("max_iter", "integer", 10, "the most Newton iterations of each point (>= 1)"),
)  # fmt: skip
CURVE_KEYS = names(CURVE_TABLE)
_DEFAULT = {k.name: k.default for k in CURVE_TABLE}


class CurveSpec(eqx.Module):
    """A validated curve spec (:func:`parse_curve_spec`).

    **Fields:**

    - `model`: the model name (``None`` with a branch file: the branch's).
    - `path`: the :class:`rotorjax.ParameterPath` of ``p1`` (``None`` with a branch file).
    - `kind`: the curve's kind (``None`` with a branch file: the bifurcation's).
    - `parameters`: ``(p1, p2)``.
    - `branch`, `index`: the branch file and the bifurcation's position in it (or ``None``).
    - `start`, `guess`: ``(p1, p2)`` and the section point (or ``None`` with a branch).
    - `options`: the keyword arguments of :func:`rotorjax.continue_curve` (``bounds``,
      ``period`` and the step controls).
    - `integrator`: the engine settings.
    """

    model: str | None = eqx.field(static=True)
    path: ParameterPath | None
    kind: str | None = eqx.field(static=True)
    parameters: tuple[str, str] = eqx.field(static=True)
    branch: str | None = eqx.field(static=True)
    index: int | None = eqx.field(static=True)
    start: tuple | None = eqx.field(static=True)
    guess: tuple | None = eqx.field(static=True)
    options: dict = eqx.field(static=True)
    integrator: Integrator = eqx.field(static=True)


def _parse_parameters(value) -> tuple[str, str]:
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, str) for v in value)):
        spec_error("curve.parameters", f"must be two parameter names, got {value!r}")
    for v in value:
        if v not in PARAM_NAMES:
            spec_error("curve.parameters", f"{v!r} is not one of {PARAM_NAMES}")
    if value[0] == value[1]:
        spec_error("curve.parameters", f"the two parameters must differ, got {value!r}")
    return value[0], value[1]


def _low_high(where: str, pair) -> tuple[float, float]:
    """A ``[low, high]`` pair of numbers, ``low < high``."""
    lo, hi = check_numbers(where, pair, 2, "[low, high]")
    if not lo < hi:
        spec_error(where, f"must have low < high, got {pair!r}")
    return lo, hi


@reports_all
def _parse_bounds(value, pair) -> tuple:
    table = check_table("curve.bounds", value)
    reject_unknown("curve.bounds", table, pair)
    out = []
    for name in pair:
        with checking():
            out.append(_low_high(f"curve.bounds.{name}", table.get(name)))
    return tuple(out)


@reports_all
def _parse_start(curve: dict, pair) -> tuple[tuple, tuple]:
    """``(start, guess)`` of a spec without a branch file."""
    for key in ("start", "guess"):
        if key not in curve:
            report("curve", f"missing {key!r} (or give a branch file and index)")
    start = guess = None
    if "start" in curve:
        with checking():
            table = check_table("curve.start", curve["start"])
            reject_unknown("curve.start", table, pair)
            for name in pair:
                if name not in table:
                    report("curve.start", f"missing {name!r}")
            given = [n for n in pair if n in table]
            start = [checked(check_number, f"curve.start.{n}", table[n]) for n in given]
    if "guess" in curve:
        guess = checked(check_numbers, "curve.guess", curve["guess"], 4)
    stop_if_errors()
    return tuple(start), tuple(guess)


@reports_all
def _parse_options(curve: dict, pair) -> dict:
    """The keyword arguments of :func:`rotorjax.continue_curve` from ``[curve]``."""
    opts = {}
    if "bounds" not in curve:
        report("curve", "missing 'bounds'")
    else:
        opts["bounds"] = checked(_parse_bounds, curve["bounds"], pair)
    for key, lo in (("period", 1), ("max_points", 1), ("max_iter", 1)):
        with checking():
            opts[key] = check_integer(f"curve.{key}", curve.get(key, _DEFAULT[key]), lo)
    for key, default in STEP_DEFAULTS:
        with checking():
            opts[key] = check_positive(f"curve.{key}", curve.get(key, default))
    stop_if_errors()
    if not opts["ds_min"] <= opts["ds"] <= opts["ds_max"]:
        spec_error("curve.ds", "need ds_min <= ds <= ds_max")
    return opts


def _branch_source(data: dict, curve: dict):
    """``(model, None, None, branch, index, None, None)`` of a branch-file start."""
    branch = curve["branch"]
    if not isinstance(branch, str) or not branch:
        report("curve.branch", f"must be a file name, got {branch!r}")
    for key in ("params", "path"):
        if key in data:
            report(key, "not with curve.branch (the branch file has the parameters)")
    for key in ("start", "guess", "kind", "period"):
        if key in curve:
            report(f"curve.{key}", "not with curve.branch (the branch file has it)")
    index = checked(check_integer, "curve.index", curve.get("index", 0), 0)
    model = checked(parse_model, data) if "model" in data else None
    return model, None, None, branch, index, None, None


@reports_all
def _parse_source(data: dict, curve: dict, pair):
    """``(model, path, kind, branch, index, start, guess)`` from the spec's start."""
    if "branch" in curve:
        return _branch_source(data, curve)
    if "index" in curve:
        report("curve.index", "needs curve.branch")
    kind = None
    if "kind" not in curve:
        report("curve", "missing 'kind'")
    else:
        kind = checked(check_choice, "curve.kind", curve["kind"], CURVE_KINDS)
    path = None
    if "path" in data and pair[0] != "r":
        report("curve.parameters", "p1 must be 'r' along a fixed_rotor path")
    else:
        path = checked(parse_path, data, pair[0])
    start_guess = checked(_parse_start, curve, pair)
    model = checked(parse_model, data)
    stop_if_errors()
    return model, path, kind, None, None, *start_guess


@reports_all
def parse_curve_spec(data: dict) -> CurveSpec:
    """Validate a curve spec given as a plain dict (the parsed TOML; the format is in the
    module docstring).

    **Arguments:**

    - `data`: the spec.

    **Returns:**

    A :class:`CurveSpec`.

    **Raises:**

    A `ValueError` (:class:`SpecError`) listing every problem of the spec, each naming its
    key: an unknown or missing key, a value of the wrong type or range.
    """
    data = check_table("spec", data)
    data, integration = rename_key(data, "integrator", "integration")
    reject_unknown("", data, SPEC_KEYS)
    integrator = checked(parse_shooting_integration, data.get("integration"), integration)
    if "curve" not in data:
        spec_error("curve", "missing table")
    curve = check_table("curve", data["curve"])
    reject_unknown("curve", curve, CURVE_KEYS)
    if "parameters" not in curve:
        spec_error("curve", "missing 'parameters'")
    pair = _parse_parameters(curve["parameters"])
    source = checked(_parse_source, data, curve, pair)
    options = checked(_parse_options, curve, pair)
    stop_if_errors()
    model, path, kind, branch, index, start, guess = source
    return CurveSpec(
        model=model,
        path=path,
        kind=kind,
        parameters=pair,
        branch=branch,
        index=index,
        start=start,
        guess=guess,
        options=options,
        integrator=integrator,
    )


def load_curve_spec(filename: str) -> CurveSpec:
    """Read and validate a curve spec file (TOML; the format is in the module docstring); a
    relative ``curve.branch`` is taken from the spec file's folder.

    **Arguments:**

    - `filename`: the TOML file.

    **Returns:**

    A :class:`CurveSpec`.

    **Raises:**

    `FileNotFoundError` for a missing file; `ValueError` naming the file (and the key) for
    invalid TOML or an invalid spec.
    """
    spec = load_toml(filename, parse_curve_spec)
    if spec.branch is not None and not os.path.isabs(spec.branch):
        folder = os.path.dirname(os.path.abspath(filename))
        spec = dataclasses.replace(spec, branch=os.path.join(folder, spec.branch))
    return spec


def curve_spec(spec: CurveSpec, progress=None) -> BifurcationCurve:
    """Follow the curve a spec describes, with :func:`rotorjax.continue_curve` (or
    :func:`rotorjax.curve_from_branch` for a branch-file start).

    **Arguments:**

    - `spec`: a :class:`CurveSpec`.
    - `progress`: optional ``callable(point_index, p)``, at each new point (see
      :func:`rotorjax.continue_curve`).

    **Returns:**

    The :class:`rotorjax.BifurcationCurve`.

    **Raises:**

    `FileNotFoundError` for a missing branch file; `ValueError` naming the key for a branch
    that does not fit the spec (model, parameters, index), and as
    :func:`rotorjax.continue_curve`.
    """
    o = dict(spec.options, progress=progress)
    if spec.branch is None:
        return continue_curve(
            spec.model, spec.kind, spec.path, spec.parameters[1], spec.guess, spec.start,
            integrator=spec.integrator, **o,
        )  # fmt: skip
    branch = read_branch(spec.branch)
    if spec.model is not None and spec.model != branch.model:
        spec_error("model", f"{spec.model!r} but the branch file is of {branch.model!r}")
    if branch.parameter != spec.parameters[0]:
        spec_error("curve.parameters", f"p1 must be the branch's parameter {branch.parameter!r}")
    count = len(branch.bifurcations)
    if spec.index >= count:
        spec_error("curve.index", f"the branch has {count} bifurcations, got {spec.index}")
    o.pop("period")
    return curve_from_branch(
        branch, spec.index, spec.parameters[1], integrator=spec.integrator, **o
    )


#: The reference of the curve spec (docs/guides/spec-reference.md).
CURVE_REFERENCE = SpecReference(
    "Curve specs",
    "rotorjax orbits curve SPEC --out C.h5",
    "One two-parameter curve of fold, period-doubling or Neimark-Sacker bifurcations, "
    "followed from a guess or from a bifurcation located on a branch file, with the "
    "codimension-2 points on it ([orbits guide](orbits.md)). With `branch`, the model and "
    "the path are the branch file's: `[params]` and `[path]` are not given.",
    (
        Section("", "The keys outside any table.", CURVE_TOP),
        PARAMS_SECTION,
        Section("curve", "The curve to follow and where it starts.", CURVE_TABLE),
        Section(
            "curve.start",
            "The guess of the first point: a value of each of the two parameters.",
            (Key("P1, P2", "number", REQUIRED, "the value of each of `parameters`"),),
        ),
        Section(
            "curve.bounds",
            "Where the curve ends: a range of each of the two parameters.",
            (Key("P1, P2", "[low, high]", REQUIRED, "the range of each of `parameters`"),),
        ),
        PATH_SECTION,
        PATH_REFERENCE_SECTION,
        SHOOTING_INTEGRATION_SECTION,
    ),
)
