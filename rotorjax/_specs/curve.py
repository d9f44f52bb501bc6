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
    [integrator]                # solver, rtol, atol, max_steps_per_cycle

With ``branch`` the model and the path are those of the branch file (``[params]`` and
``[path]`` are not given; a ``model`` must agree), and a relative ``branch`` is read from the
spec file's folder. Every error is a ``ValueError`` naming the key (``curve.kind: ...``),
raised before any work; :func:`load_curve_spec` adds the file name.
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
from .continuation import _parse_integrator, _parse_path
from .spec import (
    check_choice,
    check_integer,
    check_number,
    check_table,
    parse_model,
    reject_unknown,
    spec_error,
)

SPEC_KEYS = ("model", "params", "path", "curve", "integrator")
CURVE_KEYS = (
    "kind",
    "parameters",
    "period",
    "start",
    "guess",
    "branch",
    "index",
    "bounds",
    "ds",
    "ds_min",
    "ds_max",
    "max_points",
    "tol",
    "max_iter",
)
#: The optional positive numbers of ``[curve]`` and their defaults.
STEP_DEFAULTS = (("ds", 0.01), ("ds_min", 1e-6), ("ds_max", 0.05), ("tol", 1e-10))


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


def _parse_bounds(value, names) -> tuple:
    table = check_table("curve.bounds", value)
    reject_unknown("curve.bounds", table, names)
    out = []
    for name in names:
        where = f"curve.bounds.{name}"
        pair = table.get(name)
        if not isinstance(pair, list) or len(pair) != 2:
            spec_error(where, f"must be [low, high], got {pair!r}")
        lo, hi = check_number(f"{where}.low", pair[0]), check_number(f"{where}.high", pair[1])
        if not lo < hi:
            spec_error(where, f"must have low < high, got {pair!r}")
        out.append((lo, hi))
    return tuple(out)


def _parse_start(curve: dict, names) -> tuple[tuple, tuple]:
    """``(start, guess)`` of a spec without a branch file."""
    for key in ("start", "guess"):
        if key not in curve:
            spec_error("curve", f"missing {key!r} (or give a branch file and index)")
    table = check_table("curve.start", curve["start"])
    reject_unknown("curve.start", table, names)
    for name in names:
        if name not in table:
            spec_error("curve.start", f"missing {name!r}")
    start = tuple(check_number(f"curve.start.{n}", table[n]) for n in names)
    guess = curve["guess"]
    if not isinstance(guess, list) or len(guess) != 4:
        spec_error("curve.guess", f"must be a list of 4 numbers, got {guess!r}")
    return start, tuple(check_number(f"curve.guess[{i}]", g) for i, g in enumerate(guess))


def _parse_options(curve: dict, names) -> dict:
    if "bounds" not in curve:
        spec_error("curve", "missing 'bounds'")
    opts = {"bounds": _parse_bounds(curve["bounds"], names)}
    opts["period"] = check_integer("curve.period", curve.get("period", 1), 1)
    for key, default in STEP_DEFAULTS:
        opts[key] = check_number(f"curve.{key}", curve.get(key, default))
        if opts[key] <= 0:
            spec_error(f"curve.{key}", f"must be > 0, got {opts[key]!r}")
    if not opts["ds_min"] <= opts["ds"] <= opts["ds_max"]:
        spec_error("curve.ds", "need ds_min <= ds <= ds_max")
    opts["max_points"] = check_integer("curve.max_points", curve.get("max_points", 200), 1)
    opts["max_iter"] = check_integer("curve.max_iter", curve.get("max_iter", 10), 1)
    return opts


def _parse_source(data: dict, curve: dict, names):
    """``(model, path, kind, branch, index, start, guess)`` from the spec's start."""
    if "branch" in curve:
        branch = curve["branch"]
        if not isinstance(branch, str) or not branch:
            spec_error("curve.branch", f"must be a file name, got {branch!r}")
        for key in ("params", "path"):
            if key in data:
                spec_error(key, "not with curve.branch (the branch file has the parameters)")
        for key in ("start", "guess", "kind", "period"):
            if key in curve:
                spec_error(f"curve.{key}", "not with curve.branch (the branch file has it)")
        index = check_integer("curve.index", curve.get("index", 0), 0)
        model = parse_model(data) if "model" in data else None
        return model, None, None, branch, index, None, None
    if "index" in curve:
        spec_error("curve.index", "needs curve.branch")
    if "kind" not in curve:
        spec_error("curve", "missing 'kind'")
    kind = check_choice("curve.kind", curve["kind"], CURVE_KINDS)
    if "path" in data and names[0] != "r":
        spec_error("curve.parameters", "p1 must be 'r' along a fixed_rotor path")
    path = _parse_path(data, {"parameter": names[0]})
    start, guess = _parse_start(curve, names)
    return parse_model(data), path, kind, None, None, start, guess


def parse_curve_spec(data: dict) -> CurveSpec:
    """Validate a curve spec given as a plain dict (the parsed TOML; the format is in the
    module docstring).

    **Arguments:**

    - `data`: the spec.

    **Returns:**

    A :class:`CurveSpec`.

    **Raises:**

    `ValueError` naming the key, for an unknown or missing key or a value of the wrong type
    or range.
    """
    data = check_table("spec", data)
    reject_unknown("", data, SPEC_KEYS)
    if "curve" not in data:
        spec_error("curve", "missing table")
    curve = check_table("curve", data["curve"])
    reject_unknown("curve", curve, CURVE_KEYS)
    if "parameters" not in curve:
        spec_error("curve", "missing 'parameters'")
    names = _parse_parameters(curve["parameters"])
    model, path, kind, branch, index, start, guess = _parse_source(data, curve, names)
    return CurveSpec(
        model=model,
        path=path,
        kind=kind,
        parameters=names,
        branch=branch,
        index=index,
        start=start,
        guess=guess,
        options=_parse_options(curve, names),
        integrator=_parse_integrator(data.get("integrator")),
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


def curve_spec(spec: CurveSpec) -> BifurcationCurve:
    """Follow the curve a spec describes, with :func:`rotorjax.continue_curve` (or
    :func:`rotorjax.curve_from_branch` for a branch-file start).

    **Arguments:**

    - `spec`: a :class:`CurveSpec`.

    **Returns:**

    The :class:`rotorjax.BifurcationCurve`.

    **Raises:**

    `FileNotFoundError` for a missing branch file; `ValueError` naming the key for a branch
    that does not fit the spec (model, parameters, index), and as
    :func:`rotorjax.continue_curve`.
    """
    o = dict(spec.options)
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
