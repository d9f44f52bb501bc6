"""The minimally augmented systems of codimension-one bifurcations of a period-``n`` orbit,
in two parameters: what :mod:`.curves` continues.

A bifurcation point of a period-``n`` orbit is a zero ``z = (y, p1, p2)`` of

    ``G(z) = P^n(y; p(p1, p2)) - y = 0``,   ``g(z) = 0``,

``P`` the stroboscopic Poincare map (:mod:`.shooting`), ``J = DP^n`` its monodromy and ``g``
the scalar of the bordered system (Govaerts' minimal augmentation)

    ``[[A(J), b], [c^T, 0]] [v; g] = [0; 1]``,

which vanishes exactly where ``A(J)`` is singular:

- ``fold`` (a multiplier ``+1``): ``A = J - I``;
- ``period_doubling`` (``-1``): ``A = J + I``;
- ``neimark_sacker`` (a pair ``mu_i mu_j = 1``, on the unit circle): ``A = J (.) J - I``, the
  second compound ("bialternate") matrix of ``J``, whose eigenvalues are the products
  ``mu_i mu_j`` (``i < j``); its real zeros ``mu, 1/mu`` are neutral saddles.

``b`` and ``c`` (the left and right null vectors of ``A`` at the previous point) are refreshed
at every accepted point. The Jacobian of ``[G; g]`` (5 x 6) is ``jax.jacfwd`` of the whole
residual, so ``DG`` and the second derivatives in ``Dg`` are forward-over-forward
derivatives through the engine: no finite differences anywhere.
"""

from __future__ import annotations

import itertools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._engine import Status
from .._model import ParameterPath, Params
from .floquet import FOLD, NEIMARK_SACKER, PERIOD_DOUBLING
from .newton import Evaluation, newton
from .shooting import map_lane

#: The bifurcation kinds a curve follows.
CURVE_KINDS = (FOLD, PERIOD_DOUBLING, NEIMARK_SACKER)

#: The largest Newton step (max-norm) of the curve corrector (a damping for far guesses).
CURVE_MAX_STEP = 0.5

_PAIRS = np.array(list(itertools.combinations(range(4), 2)))


class ParameterPlane(eqx.Module):
    """Two parameters of a path, ``(p1, p2) -> Params``: the plane a bifurcation curve lies in.

    ``p1`` is the path's own parameter; ``p2`` is another field of its base parameters. For
    the ``"parameter"`` law that is simply a second field of :class:`Params`; for the
    ``"fixed_rotor"`` law (eq. (27) of the seed paper, ``p1 = r``) ``p2`` is a field of the
    *reference* parameters (its value at the reference speed ``reference.r``), so that the
    plane's line ``p2 = reference.p2`` is the eq. (27) path itself.

    **Arguments:**

    - `path`: a :class:`rotorjax.ParameterPath` (law ``"parameter"`` or ``"fixed_rotor"``).
    - `second`: the field ``p2`` (not the path's own parameter; not ``r`` on a fixed-rotor
      path).

    **Raises:**

    `ValueError` for a physical path or a second field that is unknown or the path's own.
    """

    path: ParameterPath
    second: str = eqx.field(static=True)

    def __check_init__(self):
        if self.path.kind == "physical":
            raise ValueError("a physical path has no second parameter: use a fixed_rotor path")
        if self.second not in Params.__dataclass_fields__:
            raise ValueError(f"unknown parameter {self.second!r} (the second of the curve)")
        if self.second == self.path.name:
            raise ValueError(
                f"the two parameters of a curve must differ, got {self.second!r} twice"
            )

    @property
    def names(self) -> tuple[str, str]:
        """``(p1, p2)``."""
        return (self.path.name, self.second)

    @property
    def start_second(self) -> float:
        """The value of ``p2`` on the path (its base's field)."""
        return float(getattr(self.path.base, self.second))

    def __call__(self, p1, p2) -> Params:
        """The parameters at ``(p1, p2)``; traceable."""
        values = self.path.base.as_dict()
        values[self.second] = p2
        moved = ParameterPath(base=Params(**values), name=self.path.name, law=self.path.law)
        return moved(p1)


def compound(J):
    """The second compound matrix of a 4 x 4 ``J`` (6 x 6): eigenvalues ``mu_i mu_j``."""
    P, Q = _PAIRS[:, 0], _PAIRS[:, 1]
    return (
        J[P[:, None], P[None, :]] * J[Q[:, None], Q[None, :]]
        - J[P[:, None], Q[None, :]] * J[Q[:, None], P[None, :]]
    )


def singular_matrix(kind: str, J):
    """``A(J)``, singular at a bifurcation of `kind` (see the module docstring)."""
    if kind == FOLD:
        return J - jnp.eye(J.shape[0])
    if kind == PERIOD_DOUBLING:
        return J + jnp.eye(J.shape[0])
    return compound(J) - jnp.eye(6)


def border_size(kind: str) -> int:
    """The size of ``A`` (4, or 6 for the compound matrix of a Neimark-Sacker curve)."""
    return 6 if kind == NEIMARK_SACKER else 4


def _bordered_g(A, b, c):
    k = A.shape[0]
    M = jnp.block([[A, b[:, None]], [c[None, :], jnp.zeros((1, 1))]])
    rhs = jnp.zeros(k + 1).at[k].set(1.0)
    return jnp.linalg.solve(M, rhs)[k]


def _residual(field, plane, kind, n, cfg, z, b, c):
    """``([G; g], (J, orbit, status))`` at ``z = (y, p1, p2)``."""
    params = plane(z[4], z[5])

    def fn(y):
        y1, orbit, status = map_lane(field, params, y, n, cfg)
        return y1, (y1, orbit, status)

    J, (y1, orbit, status) = jax.jacfwd(fn, has_aux=True)(z[:4])
    g = _bordered_g(singular_matrix(kind, J), b, c)
    return jnp.concatenate([y1 - z[:4], g[None]]), (J, orbit, status)


@eqx.filter_jit
def correct_point(field, plane, kind, n, cfg, z_pred, normal, b, c, tol, max_iter):
    """Newton on ``[G; g; normal . (z - z_pred)] = 0`` from ``z_pred`` (6 unknowns).

    With ``normal = e_6`` it refines a guess at fixed ``p2``; with the curve's tangent it is
    Keller's pseudo-arclength corrector. Converged on ``max |[G; g]|``, after at least one
    step. Returns the :class:`NewtonResult`, ``aux = (DF (5 x 6), J, orbit)``.
    """

    def evaluate(z):
        def fn(w):
            F, aux = _residual(field, plane, kind, n, cfg, w, b, c)
            return F, (F, aux)

        DF, (F, (J, orbit, status)) = jax.jacfwd(fn, has_aux=True)(z)
        full = jnp.concatenate([F, (normal @ (z - z_pred))[None]])
        jac = jnp.concatenate([DF, normal[None, :]])
        ok = (status == Status.ok) & jnp.all(jnp.isfinite(F))
        return Evaluation(full, jac, jnp.max(jnp.abs(F)), ok, (DF, J, orbit))

    return newton(
        evaluate, z_pred, tol=tol, max_iter=max_iter, max_step=CURVE_MAX_STEP, min_steps=1
    )


@eqx.filter_jit
def monodromy(field, plane, n, cfg, z):
    """``J = DP^n`` at ``z = (y, p1, p2)`` (``jax.jacfwd`` through the engine)."""
    params = plane(z[4], z[5])
    return jax.jacfwd(lambda y: map_lane(field, params, y, n, cfg)[0])(z[:4])


def null_vectors(kind: str, J) -> tuple[np.ndarray, np.ndarray]:
    """The left and right singular vectors of ``A(J)`` of its smallest singular value
    (host side): the borders ``b``, ``c`` of the next solve."""
    A = np.asarray(singular_matrix(kind, jnp.asarray(J)))
    u, _, vt = np.linalg.svd(A)
    return u[:, -1], vt[-1]
