"""The reparametrisation of the free parameters: what Levenberg-Marquardt moves is not the
parameter itself but an unconstrained coordinate ``z`` mapped onto it.

- positive parameters (:data:`LOG_PARAMS`) are fitted as their logarithm, so they stay > 0;
- a parameter given ``bounds=(lo, hi)`` goes through a logistic map onto ``(lo, hi)``;
- the rest (the initial state, ``B0``, ``B1``, ``phase``) are scaled, ``natural = scale z``,
  with ``scale`` the record's amplitude (and its frequency for a velocity) so that every
  coordinate the optimiser sees is of order one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

#: Fitted through their logarithm (so they stay positive).
LOG_PARAMS = frozenset({"r", "he", "hi", "mu", "L", "d", "m", "E", "T0", "e", "zeta_e", "zeta_i"})


class Transform(eqx.Module):
    """The map from one free coordinate ``z`` to its parameter: ``"log"`` (``exp z``),
    ``"logistic"`` (onto ``(lo, hi)``) or ``"id"`` (``scale z``)."""

    kind: str = eqx.field(static=True)  # "id", "log", "logistic"
    lo: float = 0.0
    hi: float = 1.0
    scale: float = 1.0  # "id": natural = scale * z

    def __post_init__(self):
        # arrays, not Python floats: jit traces them, so one compiled fit serves every record
        for name in ("lo", "hi", "scale"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), float))

    def to_natural(self, z):
        """The parameter at the coordinate ``z`` (traceable)."""
        if self.kind == "log":
            return jnp.exp(z)
        if self.kind == "logistic":
            return self.lo + (self.hi - self.lo) * jax.nn.sigmoid(z)
        return self.scale * z

    def to_free(self, value: float, name: str) -> float:
        """The coordinate of the starting ``value`` of parameter ``name``.

        **Raises:** ``ValueError`` for a log parameter's value ``<= 0``, or a bounded one's
        value outside its bounds.
        """
        if self.kind == "log":
            if not value > 0:
                raise ValueError(
                    f"parameter {name!r}: a free positive parameter needs a starting value > 0, "
                    f"got {value!r}: give one as init[{name!r}]"
                )
            return math.log(value)
        if self.kind == "logistic":
            if not float(self.lo) < value < float(self.hi):
                raise ValueError(
                    f"parameter {name!r}: starting value {value!r} outside its bounds "
                    f"({float(self.lo)!r}, {float(self.hi)!r}): give one inside as init[{name!r}]"
                )
            q = (value - float(self.lo)) / float(self.hi - self.lo)
            return math.log(q / (1 - q))
        return float(value) / float(self.scale)


def transform_for(name: str, bounds: Mapping) -> Transform:
    """The transform of free parameter ``name``: logistic within ``bounds[name]``, else log
    for :data:`LOG_PARAMS`, else the identity (scaled later by :func:`scale_state`).

    **Raises:** ``ValueError`` for bounds that are not a finite pair ``lo < hi``, or negative
    for a positive parameter.
    """
    if name in bounds:
        b = bounds[name]
        try:
            lo, hi = (float(v) for v in b)
        except (TypeError, ValueError):
            raise ValueError(f"bounds[{name!r}] must be a pair (lo, hi), got {b!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"bounds[{name!r}] must be finite with lo < hi, got {b!r}")
        if name in LOG_PARAMS and lo < 0:
            raise ValueError(f"bounds[{name!r}]: {name!r} cannot be negative, got {b!r}")
        return Transform("logistic", lo, hi)
    return Transform("log" if name in LOG_PARAMS else "id")


def scale_state(transforms: dict, amplitude: float, rate: float) -> None:
    """Normalise the free initial-state coordinates in place: a position by the record's
    ``amplitude``, a velocity by ``amplitude * rate`` (``rate``: the model's ``tau`` per
    record time), so Levenberg-Marquardt sees O(1) parameters."""
    for n in ("u0", "v0", "up0", "vp0"):
        if n in transforms and transforms[n].kind == "id":
            transforms[n] = Transform("id", scale=amplitude * (rate if n.endswith("p0") else 1.0))
