"""What a fit is about: the names of the parameters a record's fit accepts, their defaults
and ranges, and the checked resolution of ``free`` / ``fixed`` / ``init`` / ``bounds`` into
one value per parameter.

A scaled record (``tau, u, v``) is fitted in the model's own parameters ``r, he, hi, B0, B1,
mu``; a physical one (``t, x, y``) in those of the rotor, ``L, d, m, E, T0, e, zeta_e,
zeta_i, g, phase`` (defaults: the rig of section 7 of the seed paper, :data:`PAPER_RIG`).
Both add the initial state ``u0, up0, v0, vp0`` in the record's own units (``u, u', v, v'``
of a scaled record; ``x, xdot, y, ydot`` in m, m/s of a physical one). The trajectory fit
fits the initial state with the parameters unless it is fixed (:data:`STATE_NAMES` not in
``fixed``); it *starts* from the first samples and a finite-difference estimate of the
velocities (:func:`initial_velocity`), which are only a start: fixed there, the noise of the
first samples biases every estimate.

A free parameter that is ``>= 0`` and whose default is 0 (the damping, ``he, hi, zeta_e,
zeta_i``) is fitted through its logarithm and cannot start at 0: unless ``init`` gives it a
value it starts at :data:`FREE_STARTS` (a bounded one at the middle of its bounds).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .._io import Record
from .._model import DEFAULT_MU
from ..paper import PAPER_RIG
from .transforms import transform_for

#: The defaults of a scaled fit (``r`` has none: it must be given).
SCALED_DEFAULTS = {"he": 0.0, "hi": 0.0, "B0": 0.0, "B1": 0.0, "mu": DEFAULT_MU}
STATE_NAMES = ("u0", "up0", "v0", "vp0")
SCALED_NAMES = ("r", "he", "hi", "B0", "B1", "mu")
#: The physical rotor's parameters; their defaults are the rig's, :data:`PAPER_RIG`.
PHYSICAL_NAMES = tuple(PAPER_RIG)
#: How many first samples estimate the initial velocity.
VELOCITY_SAMPLES = 5
#: Parameters that must be > 0 (and those that must be >= 0).
POSITIVE = frozenset({"r", "mu", "L", "d", "m", "E", "T0", "g"})
NONNEGATIVE = frozenset({"he", "hi", "e", "zeta_e", "zeta_i"})
#: Where a free damping parameter whose default is 0 starts, unless ``init`` gives a value:
#: a light damping of the rig's order (section 7 of the seed paper: zeta ~ 2e-3; the paper's
#: cases he, hi ~ 0.002-0.05). Levenberg-Marquardt moves it through its logarithm, so a start
#: within a factor of ten or so converges.
FREE_STARTS = {"he": 0.01, "hi": 0.01, "zeta_e": 1e-3, "zeta_i": 1e-3}


def parameter_names(units: str) -> tuple[str, ...]:
    """The names a fit of a ``units`` record accepts (model parameters, then the state).

    **Raises:** ``ValueError`` unless ``units`` is ``"scaled"`` or ``"physical"``.
    """
    if units == "scaled":
        return SCALED_NAMES + STATE_NAMES
    if units == "physical":
        return PHYSICAL_NAMES + STATE_NAMES
    raise ValueError(f"units must be 'scaled' or 'physical', got {units!r}")


def initial_velocity(t, s, n: int = VELOCITY_SAMPLES) -> float:
    """A finite-difference estimate of ``ds/dt`` at ``t[0]``: the slope at ``t[0]`` of the
    least-squares quadratic through the first ``n`` samples (a straight line for fewer than
    3)."""
    t = np.asarray(t[:n], float)
    s = np.asarray(s[:n], float)
    if len(t) < 3:
        return float((s[-1] - s[0]) / (t[-1] - t[0]))
    c = np.polyfit(t - t[0], s, 2)
    return float(c[1])


def complete_values(units: str, given: Mapping[str, float]) -> dict[str, float]:
    """Every parameter of a ``units`` fit: ``given``, else its default; checked and float.

    **Raises:** ``ValueError`` for a parameter with no value, or one that is not a finite
    number in its range (:data:`POSITIVE`, :data:`NONNEGATIVE`).
    """
    allowed = parameter_names(units)
    defaults = dict(SCALED_DEFAULTS if units == "scaled" else PAPER_RIG)
    values = {}
    for n in allowed:
        if n in given:
            v = given[n]
        elif n in defaults:
            v = defaults[n]
        else:
            raise ValueError(
                f"parameter {n!r} needs a value: give it as fixed[{n!r}] or init[{n!r}]"
            )
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {n!r} must be a number, got {v!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"parameter {n!r} must be finite, got {v!r}")
        if n in POSITIVE and not v > 0:
            raise ValueError(f"parameter {n!r} must be > 0, got {v!r}")
        if n in NONNEGATIVE and not v >= 0:
            raise ValueError(f"parameter {n!r} must be >= 0, got {v!r}")
        values[n] = v
    return values


def with_free(base: Mapping, free, theta) -> dict:
    """Every parameter's value: ``base``, the ``free`` ones at ``theta`` (traceable)."""
    v = dict(base)
    for i, n in enumerate(free):
        v[n] = theta[i]
    return v


def _check_names(units, free, fixed, init, bounds) -> None:
    allowed = parameter_names(units)
    for what, names in (("free", free), ("fixed", fixed), ("init", init), ("bounds", bounds)):
        for n in names:
            if n not in allowed:
                raise ValueError(
                    f"unknown parameter {n!r} in {what} for a {units} record: choose from "
                    f"{', '.join(allowed)}"
                )
    if len(set(free)) != len(free):
        raise ValueError(f"free parameters listed twice: {list(free)}")
    if not free:
        raise ValueError("free: at least one parameter must be free")
    both = [n for n in free if n in fixed]
    if both:
        raise ValueError(f"parameter(s) {', '.join(both)} given as both free and fixed")
    for n in init:
        if n not in free and n not in STATE_NAMES:
            raise ValueError(
                f"init[{n!r}]: only free parameters (and the initial state) take a starting value"
            )
    for n in bounds:
        if n not in free:
            raise ValueError(f"bounds[{n!r}]: only free parameters take bounds")


def resolve(units, record: Record | None, free, fixed, init, bounds, state0=None):
    """The parameters of a fit, checked.

    **Arguments:** ``units`` of the record; ``record`` (its first samples give the initial
    state's defaults) or ``state0`` (``u0, up0, v0, vp0`` instead); ``free``, ``fixed``,
    ``init``, ``bounds`` as :func:`rotorjax.identify` takes them.

    **Returns:** ``(free names, {name: value}, {free name: Transform})``: every parameter's
    value (fixed, else the starting value, else the default).

    **Raises:** ``ValueError`` for an unknown name, a parameter both free and fixed (or
    listed twice), ``init`` or ``bounds`` of a parameter that is not free, no free parameter,
    or a value out of range.
    """
    free = tuple(free)
    fixed = dict(fixed or {})
    init = dict(init or {})
    bounds = dict(bounds or {})
    _check_names(units, free, fixed, init, bounds)
    defaults = {}
    if state0 is not None:
        defaults.update(zip(STATE_NAMES, state0, strict=True))
    elif record is not None:
        t, x, y = record.time, record.x, record.y
        defaults.update(
            u0=float(x[0]), up0=initial_velocity(t, x), v0=float(y[0]), vp0=initial_velocity(t, y)
        )
    transforms = {n: transform_for(n, bounds) for n in free}
    for n in free:  # a free damping whose default is 0 cannot start there (its logarithm)
        if n not in init and n in FREE_STARTS:
            tr, start = transforms[n], FREE_STARTS[n]
            if tr.kind == "logistic" and not float(tr.lo) < start < float(tr.hi):
                start = 0.5 * (float(tr.lo) + float(tr.hi))
            defaults[n] = start
    values = complete_values(units, {**defaults, **init, **fixed})
    return free, values, transforms
