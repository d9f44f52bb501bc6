"""Floquet multipliers and what they say: the eigenvalues of the monodromy ``DP^n`` of a
period-``n`` orbit, and the bifurcation their crossing of the unit circle names.

The orbit is stable when all multipliers lie inside the unit circle; the way they leave it
names the bifurcation: ``+1`` a fold (saddle-node), ``-1`` a period doubling, a complex pair a
Neimark-Sacker bifurcation (the birth of a torus: the quasi-periodic motions of section 5 of
the seed paper). Their product is ``det DP^n = exp(-2 (he + hi) 2 pi n)`` for the built-in
models (Liouville). Computed on the host (numpy), from the Jacobians that shooting and the
continuation return.
"""

from __future__ import annotations

import numpy as np

#: A multiplier whose imaginary part is below this (relative to its modulus) counts as real.
REAL_TOL = 1e-7

#: Bifurcation kinds, as labelled by :func:`bifurcation_hint` and the continuation.
FOLD = "fold"
PERIOD_DOUBLING = "period_doubling"
NEIMARK_SACKER = "neimark_sacker"
BRANCH_POINT = "branch_point"
NO_HINT = "none"


def sort_multipliers(mult) -> np.ndarray:
    """Multipliers ``(..., k)`` sorted by decreasing modulus (then by increasing phase)."""
    mult = np.asarray(mult, complex)
    key = np.lexsort((np.angle(mult), -np.abs(mult)), axis=-1)
    return np.take_along_axis(mult, key, axis=-1)


def floquet_multipliers(jacobian) -> np.ndarray:
    """The Floquet multipliers of periodic orbits: the eigenvalues of their monodromy
    matrices ``DP^n``, computed on the host (numpy).

    **Arguments:**

    - `jacobian`: ``(..., k, k)`` monodromy matrices (e.g. :attr:`ShootingResult.jacobian`).

    **Returns:**

    ``(..., k)`` complex, largest modulus first (then increasing phase); NaN where the
    matrix is not finite.
    """
    jac = np.asarray(jacobian, float)
    out = np.full(jac.shape[:-1], np.nan + 0j, complex)
    good = np.all(np.isfinite(jac), axis=(-1, -2))
    if np.any(good):
        out[good] = sort_multipliers(np.linalg.eigvals(jac[good]))
    return out


def is_real(mu, tol: float = REAL_TOL):
    """A multiplier is real when ``|Im mu| <= tol max(1, |mu|)``."""
    mu = np.asarray(mu)
    return np.abs(mu.imag) <= tol * np.maximum(1.0, np.abs(mu))


def multiplier_kind(mu, tol: float = REAL_TOL) -> str:
    """The bifurcation a multiplier ``mu`` signals when it crosses the unit circle: real
    positive (``+1``) ``"fold"``, real negative (``-1``) ``"period_doubling"``, complex (a
    pair) ``"neimark_sacker"``."""
    if not is_real(mu, tol):
        return NEIMARK_SACKER
    return FOLD if np.real(mu) > 0 else PERIOD_DOUBLING


def bifurcation_hint(multipliers, near: float = 0.05) -> str:
    """The bifurcation an orbit's multipliers point to: the kind of the leading multiplier
    (largest modulus) when it lies outside the unit circle or within ``near`` of it:
    ``"fold"`` (real, near ``+1``), ``"period_doubling"`` (real, near ``-1``) or
    ``"neimark_sacker"`` (a complex pair); ``"none"`` when every multiplier is inside
    ``|mu| < 1 - near`` (or the multipliers are not finite). For an unstable orbit it is the
    kind of crossing that made it unstable; for a stable one the bifurcation it is close to.
    """
    mult = sort_multipliers(multipliers)
    if mult.size == 0 or not np.all(np.isfinite(mult)):
        return NO_HINT
    lead = mult[0]
    if abs(lead) < 1.0 - near:
        return NO_HINT
    return multiplier_kind(lead)
