"""The points of a branch: ``G`` and ``DG`` at one point, the Newton correctors, the tangent.

A period-``n`` orbit on a path is a zero of ``G(z) = P^n(y; p(lam)) - y``, ``z = (y, lam)``,
``P`` the Poincare map of :mod:`rotorjax._orbits.shooting`; ``DG`` (4 x 5) is ``jax.jacfwd``
through the engine (:func:`branch_map`). A :class:`Corrector` puts a point on the branch with
the package's one Newton (:func:`rotorjax._orbits.newton.newton`), compiled once per
corrector kind:

- :meth:`Corrector.solve_fixed`: damped Newton in ``y`` at fixed ``lam`` (the first point);
- :meth:`Corrector.correct`: plain Newton on the bordered system
  ``[G(z); normal . (z - z_pred)] = 0`` (Keller's pseudo-arclength corrector), at least one
  step from the predictor, converged on ``max |G|``;

and returns a :class:`BranchPoint`, which carries what is measured there on the host (the
monodromy, its Floquet multipliers, the bifurcation test functions).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._engine import Status
from .floquet import floquet_multipliers
from .newton import Evaluation, NewtonStatus, newton
from .phases import subperiod_distance
from .shooting import map_lane

#: The largest step (max-norm) of the fixed-``lam`` Newton solve.
FIXED_MAX_STEP = 0.5


def branch_map(field, path, z, n, cfg):
    """``(G(z), DG(z) (4 x 5), orbit (n, 4), engine status)`` at ``z = (y, lam)``; traceable."""

    def fn(z):
        y1, orbit, status = map_lane(field, path(z[4]), z[:4], n, cfg)
        return y1 - z[:4], (y1 - z[:4], orbit, status)

    jac, (g, orbit, status) = jax.jacfwd(fn, has_aux=True)(z)
    return g, jac, orbit, status


@eqx.filter_jit
def _solve_fixed(field, path, y0, lam, n, cfg, tol, max_iter):
    def evaluate(y):
        g, jac, orbit, status = branch_map(field, path, jnp.concatenate([y, lam[None]]), n, cfg)
        return Evaluation(g, jac[:, :4], jnp.max(jnp.abs(g)), status == Status.ok, (jac, orbit))

    return newton(evaluate, y0, tol=tol, max_iter=max_iter, max_step=FIXED_MAX_STEP)


@eqx.filter_jit
def _correct(field, path, z_pred, normal, n, cfg, tol, max_iter):
    def evaluate(z):
        g, jac, orbit, status = branch_map(field, path, z, n, cfg)
        F = jnp.concatenate([g, (normal @ (z - z_pred))[None]])
        J = jnp.concatenate([jac, normal[None, :]])
        return Evaluation(F, J, jnp.max(jnp.abs(g)), status == Status.ok, (g, jac, orbit))

    return newton(evaluate, z_pred, tol=tol, max_iter=max_iter, min_steps=1)


class BranchPoint:
    """A corrected point of a branch and everything measured there (host side)."""

    def __init__(self, z, g, jac, orbit, n):
        self.z = np.asarray(z, float)
        self.g = np.asarray(g)
        self.jac = np.asarray(jac)
        self.orbit = np.asarray(orbit)
        self.monodromy = self.jac[:, :4] + np.eye(4)
        self.multipliers = floquet_multipliers(self.monodromy)
        self.tangent = None
        self.n = n

    @property
    def lam(self) -> float:
        return float(self.z[4])

    def tests(self) -> dict[str, float]:
        """The test functions of the bifurcations (their zeros), and the turn ``dlam/ds``."""
        mu = self.multipliers
        pairs = [mu[i] * mu[j] - 1.0 for i in range(4) for j in range(i + 1, 4)]
        return {
            "turn": float(self.tangent[4]),
            "fold": float(np.linalg.det(self.jac[:, :4])),
            "pd": float(np.linalg.det(self.jac[:, :4] + 2.0 * np.eye(4))),
            "ns": float(np.real(np.prod(pairs))),
        }

    def subperiod_distance(self) -> tuple[float, int]:
        """``min_d |P^d(y) - y|`` over the proper divisors ``d`` of ``n`` (and that ``d``)."""
        return subperiod_distance(self.z[:4], self.orbit, self.n)

    @property
    def stable(self) -> bool:
        return bool(np.all(np.abs(self.multipliers) < 1.0))


class Corrector:
    """The Newton correctors and the tangent of one branch (model, path, period, settings)."""

    def __init__(self, field, path, n, cfg, tol, max_iter):
        self.field, self.path, self.n, self.cfg = field, path, n, cfg
        self.tol, self.max_iter = tol, max_iter

    def solve_fixed(self, z0) -> BranchPoint | None:
        """The point at ``lam = z0[4]`` by damped Newton in ``y`` from ``z0[:4]`` (``None``
        when it does not converge)."""
        z0 = np.array(z0, float)
        res = _solve_fixed(
            self.field,
            self.path,
            jnp.asarray(z0[:4]),
            jnp.asarray(z0[4]),
            self.n,
            self.cfg,
            self.tol,
            self.max_iter,
        )
        if int(res.status) != NewtonStatus.converged:
            return None
        jac, orbit = res.evaluation.aux
        z = np.concatenate([np.asarray(res.value), z0[4:]])
        return BranchPoint(z, res.evaluation.value, jac, orbit, self.n)

    def correct(self, z_pred, normal) -> tuple[BranchPoint | None, int]:
        """Newton on ``[G(z); normal . (z - z_pred)] = 0`` from ``z_pred``: the point (``None``
        when it does not converge) and the iterations taken."""
        res = _correct(
            self.field,
            self.path,
            jnp.asarray(z_pred, float),
            jnp.asarray(normal, float),
            self.n,
            self.cfg,
            self.tol,
            self.max_iter,
        )
        iterations = int(res.iterations)
        if int(res.status) != NewtonStatus.converged:
            return None, iterations
        g, jac, orbit = res.evaluation.aux
        return BranchPoint(np.asarray(res.value), g, jac, orbit, self.n), iterations

    @staticmethod
    def tangent(point: BranchPoint, reference) -> np.ndarray:
        """The unit null vector of ``DG`` (4 x 5), oriented along ``reference``."""
        _, _, vt = np.linalg.svd(point.jac)
        t = vt[-1]
        if float(t @ reference) < 0:
            t = -t
        return t
