"""The backbone of a hardening rotor: the exact synchronous circular whirls of eq. (18) of
the seed paper with ``B0 = 0``, their stability, and the folds where a sweep jumps.

Substituting ``u = a cos(tau - phi)``, ``v = a sin(tau - phi)`` into the coupled model gives
a cubic in ``a^2`` (up to three branches); the stability of each whirl is read from the
eigenvalues of the linearisation in the frame rotating with the forcing. A frequency
response (:func:`rotorjax.frequency_response`) is compared with these branches.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np
from jaxtyping import Array, Float


class WhirlBranches(eqx.Module):
    """The synchronous circular whirls at each point of a batch (``(*batch, 3)`` arrays,
    branches sorted by radius, NaN where a branch does not exist).

    - ``radius``: ``a``, the roots of ``a^2 [(1/r^2 + a^2 - 1)^2 + he^2] = B1^2``;
    - ``phase``: ``phi``, the lag of the whirl ``u = a cos(tau - phi)``, ``v = a sin(tau - phi)``;
    - ``stable``: whether the whirl is asymptotically stable (all eigenvalues of the
      linearisation in the frame rotating with the forcing in the open left half-plane);
    - ``growth``: the largest real part of those eigenvalues (``1/tau``).
    """

    radius: Float[Array, "*batch 3"]
    phase: Float[Array, "*batch 3"]
    stable: Array
    growth: Float[Array, "*batch 3"]

    def state(self) -> np.ndarray:
        """The state ``(u, u', v, v')`` of each whirl at ``tau = 0``, ``(*batch, 3, 4)``."""
        a, phi = np.asarray(self.radius), np.asarray(self.phase)
        return np.stack(
            [a * np.cos(phi), a * np.sin(phi), -a * np.sin(phi), a * np.cos(phi)], axis=-1
        )


def _whirl_jacobian(p, q, c, he, h):
    """Jacobian of eq. (18) (B0 = 0) in the frame rotating with the forcing, at the whirl.

    With ``z = u + i v = w e^{i tau}``, ``w = p + i q``, eq. (18) reads
    ``w'' + (2i + h) w' + (1/r^2 + |w|^2 - 1 + i he) w = B1``: autonomous, and the whirl is
    its fixed point. State order ``(p, p', q, q')``; ``c = 1/r^2 + |w|^2 - 1``.
    """
    zero, one = np.zeros_like(p), np.ones_like(p)
    rows = [
        [zero, one, zero, zero],
        [-c - 2 * p * p, -h, he - 2 * p * q, 2 * one],
        [zero, zero, zero, one],
        [-he - 2 * p * q, -2 * one, -c - 2 * q * q, -h],
    ]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


def whirl_branches(r, he, B1, hi=0.0) -> WhirlBranches:
    """The exact synchronous circular whirls of the coupled model and their stability.

    Every whirl ``u = a cos(tau - phi)``, ``v = a sin(tau - phi)`` of the coupled model,
    eq. (18) of the seed paper, with ``B0 = 0``: substituting gives
    ``a [(1/r^2 + a^2 - 1) + i he] = B1 e^{i phi}``, so ``a^2`` solves the cubic
    ``s [(1/r^2 + s - 1)^2 + he^2] = B1^2`` (up to three branches; internal damping drops
    out of the radius) and ``tan phi = he / (1/r^2 + a^2 - 1)``. Stability does depend on
    ``hi``: it is read from the eigenvalues of the linearisation in the rotating frame.

    **Arguments:**

    - `r`, `he`, `B1`, `hi`: the speed ratio, damping and forcing (broadcast to ``batch``).

    **Returns:**

    A :class:`WhirlBranches` of ``(*batch, 3)`` arrays (branches sorted by radius, NaN
    where a branch does not exist).
    """
    r, he, B1, hi = np.broadcast_arrays(*(np.asarray(x, float) for x in (r, he, B1, hi)))
    shape = r.shape
    radius = np.full((*shape, 3), np.nan)
    for idx in np.ndindex(shape):
        k = 1.0 / r[idx] ** 2 - 1.0
        roots = np.roots([1.0, 2.0 * k, k * k + he[idx] ** 2, -(B1[idx] ** 2)])
        real = roots[np.abs(roots.imag) <= 1e-9 * max(1.0, np.max(np.abs(roots)))].real
        s = np.sort(real[real > 0])
        # polish each root of the cubic with two Newton steps
        for _ in range(2):
            g = s * ((k + s) ** 2 + he[idx] ** 2) - B1[idx] ** 2
            dg = (k + s) ** 2 + he[idx] ** 2 + 2 * s * (k + s)
            s = np.where(dg != 0, s - g / np.where(dg != 0, dg, 1.0), s)
        radius[idx][: len(s)] = np.sqrt(s)
    c = 1.0 / r[..., None] ** 2 + radius**2 - 1.0
    phase = np.arctan2(he[..., None] * radius, radius * c)
    p, q = radius * np.cos(phase), -radius * np.sin(phase)
    h = (he + hi)[..., None]
    jac = _whirl_jacobian(
        np.nan_to_num(p),
        np.nan_to_num(q),
        np.nan_to_num(c),
        np.broadcast_to(he[..., None], p.shape),
        np.broadcast_to(h, p.shape),
    )
    growth = np.max(np.linalg.eigvals(jac).real, axis=-1)
    missing = np.isnan(radius)
    growth = np.where(missing, np.nan, growth)
    return WhirlBranches(radius=radius, phase=phase, stable=(growth < 0) & ~missing, growth=growth)


def backbone_folds(r, he, B1) -> np.ndarray:
    """Locate the folds of the backbone: where an up or down sweep jumps.

    The saddle-node folds are where the number of circular-whirl branches
    (:func:`whirl_branches`) changes along ``r``; each is placed half-way between the two
    neighbouring values of ``r`` whose counts differ.

    **Arguments:**

    - `r`: the speed ratios, sorted and finely spaced (the resolution of the result).
    - `he`, `B1`: the damping and forcing (scalars, or broadcast with ``r``).

    **Returns:**

    A 1-d array of the speed ratios of the folds.
    """
    r = np.asarray(r, float)
    count = np.sum(np.isfinite(whirl_branches(r, he, B1).radius), axis=-1)
    change = np.nonzero(np.diff(count))[0]
    return 0.5 * (r[change] + r[change + 1])
