"""Dimensionless rotor parameters: the coefficients of eqs. (11) and (18) of the seed paper.

:class:`Params` holds them as a pytree of broadcasting arrays, validated on construction.
The damping of eq. (17), ``h = 2 zeta / r``, is converted in one place
(:func:`damping_coefficient`, :func:`damping_ratio`), for every unit that takes damping
ratios (the physical rotor, specs, fits, the command line).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

#: The wire stiffness ratio mu = EA/(2 T0) of the paper's experimental rotor (eqs. 29, 31:
#: L = 0.3 m, d = 1.2 mm, E = 206 GPa, T0 = 170 N). Only the ``exact`` model uses mu.
DEFAULT_MU = 685.24

PARAM_NAMES = ("r", "he", "hi", "B0", "B1", "mu")


def _is_concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


def damping_coefficient(zeta, r):
    """The damping coefficient ``h = 2 zeta / r`` of eq. (17) of the seed paper.

    **Arguments:**

    - ``zeta``: a damping ratio (a fraction of critical damping, ``zeta_e`` or ``zeta_i``);
    - ``r``: the speed ratio ``omega / omega0``.

    **Returns:** ``he`` (or ``hi``), broadcast over ``zeta`` and ``r``; traceable. A concrete
    ``zeta`` goes through ``numpy.asarray`` first (lists and tuples work).
    """
    z = np.asarray(zeta) if _is_concrete(zeta) else zeta
    return 2 * z / r


def damping_ratio(h, r):
    """The damping ratio ``zeta = h r / 2``: the inverse of :func:`damping_coefficient`.

    **Arguments:**

    - ``h``: a damping coefficient of eq. (17) (``he`` or ``hi``);
    - ``r``: the speed ratio.

    **Returns:** ``zeta``, broadcast over ``h`` and ``r``.
    """
    return h * r / 2


def _check(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> None:
    """Raise a ValueError naming ``name`` when a concrete value breaks its constraint."""
    if not _is_concrete(value):
        return
    arr = np.asarray(value)
    if not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise ValueError(f"parameter {name!r} must be real, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"parameter {name!r} must be finite, got {value!r}")
    if positive and not np.all(arr > 0):
        raise ValueError(f"parameter {name!r} must be > 0, got {value!r}")
    if nonnegative and not np.all(arr >= 0):
        raise ValueError(f"parameter {name!r} must be >= 0, got {value!r}")


class Params(eqx.Module):
    """The dimensionless coefficients of one rotor (or a batch), what every model integrates.

    The coefficients of eq. (17) of the seed paper:

    - ``r = omega / omega0``: speed ratio (> 0);
    - ``he = 2 zeta_e / r``, ``hi = 2 zeta_i / r``: external and internal damping (>= 0);
    - ``B0``: the disk weight (gravity) term; ``B1``: the unbalance forcing amplitude;
    - ``mu = EA / (2 T0)``: wire stiffness ratio, eq. (14) (> 0; used by the exact model).

    Every field may be an array: fields broadcast against each other (and against the initial
    states) to form a batch, so one ``Params`` can describe a whole grid of rotors. It is a
    pytree, so it passes through ``jax.jit`` and ``jax.vmap``.

    **Raises:** ``ValueError`` naming the field when a concrete value is out of range (not
    real, not finite, or breaking the bounds above). Traced values are not checked.
    """

    r: Float[ArrayLike, "..."]
    he: Float[ArrayLike, "..."] = 0.0
    hi: Float[ArrayLike, "..."] = 0.0
    B0: Float[ArrayLike, "..."] = 0.0
    B1: Float[ArrayLike, "..."] = 0.0
    mu: Float[ArrayLike, "..."] = DEFAULT_MU

    def __check_init__(self):
        _check("r", self.r, positive=True)
        _check("he", self.he, nonnegative=True)
        _check("hi", self.hi, nonnegative=True)
        _check("B0", self.B0)
        _check("B1", self.B1)
        _check("mu", self.mu, positive=True)

    @classmethod
    def from_zeta(cls, r, zeta_e=0.0, zeta_i=0.0, B0=0.0, B1=0.0, mu=DEFAULT_MU) -> Params:
        """Build parameters with the damping given as fractions of critical damping.

        **Arguments:** ``r``, ``B0``, ``B1``, ``mu`` as in :class:`Params`; ``zeta_e``,
        ``zeta_i``: the external and internal damping ratios, converted by eq. (17),
        ``he = 2 zeta_e / r`` and ``hi = 2 zeta_i / r`` (:func:`damping_coefficient`).

        **Returns:** the :class:`Params`.

        **Raises:** ``ValueError`` naming ``r``, ``zeta_e`` or ``zeta_i`` (or another field)
        when a value is out of range.
        """
        _check("r", r, positive=True)
        _check("zeta_e", zeta_e, nonnegative=True)
        _check("zeta_i", zeta_i, nonnegative=True)
        return cls(
            r=r,
            he=damping_coefficient(zeta_e, r),
            hi=damping_coefficient(zeta_i, r),
            B0=B0,
            B1=B1,
            mu=mu,
        )

    @property
    def zeta_e(self):
        """External damping as a fraction of critical, ``he r / 2``."""
        return damping_ratio(self.he, self.r)

    @property
    def zeta_i(self):
        """Internal damping as a fraction of critical, ``hi r / 2``."""
        return damping_ratio(self.hi, self.r)

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The broadcast shape of all fields."""
        return jnp.broadcast_shapes(*(jnp.shape(getattr(self, n)) for n in PARAM_NAMES))

    def broadcast(self, shape: tuple[int, ...] | None = None) -> Params:
        """Every field as a float64 array of the common (or the given) batch shape."""
        shape = self.batch_shape if shape is None else shape
        return Params(
            **{
                n: jnp.broadcast_to(jnp.asarray(getattr(self, n), float), shape)
                for n in PARAM_NAMES
            }
        )

    def as_dict(self) -> dict[str, Array]:
        """The fields as a plain ``{name: value}`` dictionary."""
        return {n: getattr(self, n) for n in PARAM_NAMES}

    def contraction_rate(self):
        """The phase-space contraction rate ``-2 (he + hi)`` of models (18)-(22): a JAX
        array when a field is one (or traced), else NumPy's (the same bits; no program to
        compile for host values)."""
        xp = jnp if any(isinstance(v, jax.Array) for v in (self.he, self.hi)) else np
        return -2 * (xp.asarray(self.he) + xp.asarray(self.hi))
