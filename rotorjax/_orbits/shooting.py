"""Periodic orbits exactly: the Poincare map, Newton shooting and period confirmation.

The stroboscopic Poincare map ``P`` of the seed paper (the state at ``tau = 2 pi k``) is one
lane of the engine integrated over one forcing cycle. A period-``n`` orbit is a fixed point
of ``P^n``; it is found by Newton's method (:func:`rotorjax._orbits.newton.newton`, damped)
on ``P^n(y) - y = 0`` with the Jacobian ``DP^n`` from forward-mode differentiation through
the engine's adaptive loop (``jax.jacfwd`` through ``lax.while_loop``: the derivative of the
discrete map that is being solved, so Newton converges quadratically), vmapped over any
number of candidates. Each candidate reports its own outcome: failures are values, never
exceptions. The eigenvalues of ``DP^n`` at the orbit are its Floquet multipliers
(:mod:`rotorjax._orbits.floquet`: stability and the bifurcation their crossing names).
"""

from __future__ import annotations

import enum

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Complex, Float, Int

from .._engine import (
    Integrator,
    Status,
    flatten_batch,
    init_lane,
    map_chunks,
    require_x64,
    run_cycles,
    state_size,
    to_device,
)
from .._model import Params, VectorField, get_model
from .floquet import bifurcation_hint, floquet_multipliers
from .newton import Evaluation, NewtonStatus, newton

#: The default integrator of shooting: tight tolerances. Tsit5 (rather than the 8th-order
#: Dopri8) because differentiating through the solve compiles about four times faster with it,
#: at a negligible run-time cost for one 4-state lane.
SHOOTING_INTEGRATOR = Integrator(solver="tsit5", rtol=1e-11, atol=1e-13)


class ShootStatus(enum.IntEnum):
    """Per-candidate outcome of :func:`shoot`: the :class:`NewtonStatus` of its solve."""

    converged = NewtonStatus.converged
    max_iterations = NewtonStatus.max_iterations  # Newton did not reach the tolerance
    integration = NewtonStatus.failed  # the engine flagged the lane (max_steps, nonfinite, ...)
    singular = NewtonStatus.singular  # DP^n - I not invertible (or a non-finite Newton step)


SHOOT_STATUS_LABELS = {s.value: s.name for s in ShootStatus}


def _check_period(n) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"period must be an integer >= 1, got {n!r}")
    return int(n)


def map_lane(field, params, y, n: int, cfg: Integrator):
    """map_lane(field, params, y, n, cfg) -> (P^n(y), orbit (n, m), status)

    One lane of the Poincare map: integrate from ``tau = 0`` over ``n`` forcing cycles (the
    built-in models are ``2 pi`` periodic in ``tau``, so this is ``P^n`` at any section
    ``tau = 2 pi k``). ``orbit[k]`` is ``P^k(y)``. Traceable and differentiable in forward mode
    with respect to ``y`` and ``params``.
    """
    lane = init_lane(field, params, 0.0, y, cfg)
    out = run_cycles(field, params, lane, 0, n, cfg)
    return out.lane.y, out.samples[:, 0, :], out.lane.status


def map_and_jacobian(field, params, y, n: int, cfg: Integrator):
    """map_and_jacobian(field, params, y, n, cfg) -> (P^n(y), DP^n(y), orbit, status)

    ``DP^n`` by ``jax.jacfwd`` through the engine (one tangent direction per state component,
    one primal solve: the full Jacobian, no direction privileged).
    """

    def fn(z):
        y1, orbit, status = map_lane(field, params, z, n, cfg)
        return y1, (y1, orbit, status)

    jac, (y1, orbit, status) = jax.jacfwd(fn, has_aux=True)(y)
    return y1, jac, orbit, status


def _shoot_lane(field, params, y0, n, cfg, tol, max_iter, max_step):
    """One candidate: damped Newton on ``P^n(y) - y = 0`` with ``DP^n`` by ``jax.jacfwd``."""
    eye = jnp.eye(y0.shape[0])

    def evaluate(y):
        y1, jac, orbit, status = map_and_jacobian(field, params, y, n, cfg)
        F = y1 - y
        return Evaluation(F, jac - eye, jnp.max(jnp.abs(F)), status == Status.ok, (jac, orbit))

    res = newton(evaluate, y0, tol=tol, max_iter=max_iter, max_step=max_step)
    jac, orbit = res.evaluation.aux
    return res.value, jac, orbit, res.status, res.iterations, res.residual


@eqx.filter_jit
def _shoot_chunk(field, params, y0, n, cfg, tol, max_iter, max_step):
    fn = lambda p, y: _shoot_lane(field, p, y, n, cfg, tol, max_iter, max_step)
    return jax.vmap(fn)(params, y0)


class ShootingResult(eqx.Module):
    """The result of :func:`shoot` for a batch of shape ``batch`` of candidates.

    ``m`` is the state size (4 for the built-in models).

    - ``state``: ``(*batch, m)`` the orbit's point on the section ``tau = 0 mod 2 pi`` (the
      last Newton iterate when not converged);
    - ``orbit``: ``(*batch, n, m)`` its ``n`` section points ``P^k(state)``;
    - ``jacobian``: ``(*batch, m, m)`` the monodromy ``DP^n(state)``;
    - ``multipliers``: ``(*batch, m)`` complex, the Floquet multipliers (eigenvalues of the
      monodromy), largest modulus first; NaN where the candidate did not converge (a point
      that is not an orbit has no Floquet multipliers: ``jacobian`` still holds ``DP^n`` at
      its last iterate);
    - ``status``: ``(*batch,)`` a :class:`ShootStatus` code; ``converged`` its boolean view;
    - ``iterations``: Newton iterations; ``residual``: ``max |P^n(state) - state|``;
    - ``minimal_period``: ``(*batch,)`` the least ``d`` dividing ``n`` with
      ``P^d(state) = state`` (to ``period_tol``): a converged period-``n`` solve may land on
      an orbit of a divisor period; 0 where the candidate did not converge;
    - ``period``: ``n``.
    """

    state: Float[Array, "*batch m"]
    orbit: Float[Array, "*batch n m"]
    jacobian: Float[Array, "*batch m m"]
    multipliers: Complex[Array, "*batch m"]
    status: Int[Array, "*batch"]
    iterations: Int[Array, "*batch"]
    residual: Float[Array, "*batch"]
    minimal_period: Int[Array, "*batch"]
    period: int = eqx.field(static=True)

    @property
    def converged(self) -> Bool[Array, "*batch"]:
        """``status == converged``."""
        return self.status == ShootStatus.converged

    @property
    def stable(self) -> Bool[Array, "*batch"]:
        """Converged, and all multipliers strictly inside the unit circle (False where the
        candidate did not converge: it is no orbit, stable or not)."""
        return self.converged & np.all(np.abs(np.asarray(self.multipliers)) < 1.0, axis=-1)

    @property
    def bifurcation_hint(self) -> np.ndarray:
        """:func:`bifurcation_hint` of each candidate's multipliers (a string array)."""
        mult = np.asarray(self.multipliers)
        flat = mult.reshape(-1, mult.shape[-1])
        hints = np.array([bifurcation_hint(m) for m in flat], dtype=object)
        return hints.reshape(mult.shape[:-1])


def _minimal_period(orbit, state, n: int, period_tol: float) -> np.ndarray:
    """The least ``d | n`` with ``|P^d(y) - y| <= period_tol (1 + |y|)`` (``orbit[d] = P^d``)."""
    orbit = np.asarray(orbit)
    state = np.asarray(state)
    out = np.full(state.shape[:-1], n, int)
    scale = period_tol * (1.0 + np.max(np.abs(state), axis=-1))
    for d in sorted((d for d in range(1, n) if n % d == 0), reverse=True):
        close = np.max(np.abs(orbit[..., d, :] - state), axis=-1) <= scale
        out = np.where(close, d, out)
    return out


def shoot(
    model: str | VectorField,
    params: Params,
    guess,
    period: int = 1,
    *,
    tol: float = 1e-10,
    max_iter: int = 30,
    max_step: float = 0.5,
    period_tol: float = 1e-6,
    integrator: Integrator | None = None,
) -> ShootingResult:
    """Find period-``n`` orbits ``P^n(y) = y`` of the stroboscopic Poincare map by Newton
    shooting, batched over candidates, with their Floquet multipliers.

    The Jacobian of ``P^n`` comes from ``jax.jacfwd`` through the engine's solve; the
    multipliers are its eigenvalues at the converged orbit (NaN, and the minimal period 0,
    for a candidate that did not converge: its last iterate is not an orbit). Each candidate
    has its own status.

    **Arguments:**

    - `model`: a built-in model name or a vector field.
    - `params`: :class:`rotorjax.Params` broadcasting against `guess`.
    - `guess`: ``(..., m)`` points on the section ``tau = 0 mod 2 pi`` (a section recurrence
      of a simulation, or user guesses).
    - `period`: ``n``, the number of forcing cycles of the orbit.
    - `tol`: convergence when ``max |P^n(y) - y| <= tol`` (absolute, in the state).
    - `max_iter`: Newton iterations.
    - `max_step`: the largest Newton step (max-norm), a damping that keeps far guesses from
      being thrown out.
    - `period_tol`: relative tolerance of the minimal-period check.
    - `integrator`: the engine settings (default :data:`SHOOTING_INTEGRATOR`).

    **Returns:**

    A :class:`ShootingResult` of the batch shape (per-candidate :class:`ShootStatus`).

    **Raises:**

    `ValueError` for a bad period, tolerance, step or iteration count, or shapes that do
    not broadcast; `RuntimeError` when JAX is not in float64.
    """
    require_x64()
    n = _check_period(period)
    cfg = SHOOTING_INTEGRATOR if integrator is None else integrator
    for name, v in (("tol", tol), ("max_step", max_step), ("period_tol", period_tol)):
        if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive finite number, got {v!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int | np.integer) or max_iter < 0:
        raise ValueError(f"max_iter must be an integer >= 0, got {max_iter!r}")
    field = get_model(model)
    m = state_size(field, params, guess)
    batch, flat_p, flat_y = flatten_batch(params, guess, m)
    count = flat_y.shape[0]
    fn = lambda p, y: _shoot_chunk(field, p, y, n, cfg, float(tol), int(max_iter), float(max_step))
    y, jac, orbit, flag, it, res = map_chunks(fn, (flat_p, flat_y), count, cfg.chunk_size)
    ok = np.asarray(flag) == ShootStatus.converged  # only an orbit has multipliers
    mult = np.where(ok[:, None], floquet_multipliers(jac), np.nan)
    minimal = np.where(ok, _minimal_period(orbit, y, n, period_tol), 0)
    shape = lambda x, *tail: to_device(np.asarray(x).reshape((*batch, *tail)))
    return ShootingResult(
        state=shape(y, m),
        orbit=shape(orbit, n, m),
        jacobian=shape(jac, m, m),
        multipliers=shape(mult, m),
        status=shape(flag),
        iterations=shape(it),
        residual=shape(res),
        minimal_period=shape(minimal),
        period=n,
    )


@eqx.filter_jit
def _map_chunk(field, params, y, n, cfg):
    return jax.vmap(lambda p, z: map_lane(field, p, z, n, cfg))(params, y)


def poincare_map(
    model: str | VectorField,
    params: Params,
    y,
    period: int = 1,
    *,
    integrator: Integrator | None = None,
):
    """Iterate the stroboscopic Poincare map: ``P^n(y)``, one engine lane per state.

    **Arguments:**

    - `model`: a built-in model name or a vector field.
    - `params`: :class:`rotorjax.Params` broadcasting against `y`.
    - `y`: ``(..., m)`` states on the section ``tau = 0 mod 2 pi``.
    - `period`: ``n``, the number of forcing cycles.
    - `integrator`: the engine settings (default :data:`SHOOTING_INTEGRATOR`).

    **Returns:**

    ``(P^n(y), status)``: the states ``(*batch, m)`` and the engine's :class:`Status` per
    lane ``(*batch,)``.

    **Raises:**

    `ValueError` for a bad period or shapes that do not broadcast; `RuntimeError` when JAX
    is not in float64.
    """
    require_x64()
    n = _check_period(period)
    cfg = SHOOTING_INTEGRATOR if integrator is None else integrator
    field = get_model(model)
    m = state_size(field, params, y)
    batch, flat_p, flat_y = flatten_batch(params, y, m)
    fn = lambda p, z: _map_chunk(field, p, z, n, cfg)
    y1, _, status = map_chunks(fn, (flat_p, flat_y), flat_y.shape[0], cfg.chunk_size)
    return to_device(y1.reshape((*batch, m))), to_device(status.reshape(batch))


class ConfirmedPeriods(eqx.Module):
    """The result of :func:`confirm_periods`, for a batch of shape ``batch``.

    - ``period``: ``(*batch,)`` the label that was checked (``<= 0``: not periodic, skipped);
    - ``attempted``: a period-``n`` solve was run; ``converged``: it met the tolerance;
    - ``confirmed``: converged to an orbit whose minimal period is the label;
    - ``minimal_period``: the minimal period of the converged orbit (0 when not attempted);
    - ``state``: ``(*batch, m)`` the converged section point (NaN when not attempted);
    - ``multipliers``: ``(*batch, m)`` complex Floquet multipliers (NaN when not attempted);
    - ``stable``: all multipliers inside the unit circle; ``residual``: ``max |P^n(y) - y|``.
    """

    period: Int[Array, "*batch"]
    attempted: Bool[Array, "*batch"]
    converged: Bool[Array, "*batch"]
    confirmed: Bool[Array, "*batch"]
    minimal_period: Int[Array, "*batch"]
    state: Float[Array, "*batch m"]
    multipliers: Complex[Array, "*batch m"]
    stable: Bool[Array, "*batch"]
    residual: Float[Array, "*batch"]


def confirm_periods(
    model: str | VectorField,
    params: Params,
    points,
    periods,
    *,
    max_period: int = 16,
    tol: float = 1e-10,
    max_iter: int = 30,
    integrator: Integrator | None = None,
) -> ConfirmedPeriods:
    """Confirm the period-``n`` labels of a classifier by shooting (issue 7, section 4): for
    each lane with ``1 <= periods <= max_period``, Newton on ``P^n(y) = y`` from its section
    point, returning the converged state and its Floquet multipliers.

    Lanes are grouped by period (one compiled solve per period); other lanes are left
    unattempted (NaN). `params`, `points` and `periods` broadcast.

    **Arguments:**

    - `model`: a built-in model name or a vector field.
    - `params`: :class:`rotorjax.Params`.
    - `points`: ``(..., m)`` a point of each lane's recorded section.
    - `periods`: integer labels (``<= 0``: not periodic, skipped).
    - `max_period`: labels above it are not attempted.
    - `tol`, `max_iter`, `integrator`: as :func:`shoot`.

    **Returns:**

    A :class:`ConfirmedPeriods` of the broadcast batch shape.

    **Raises:**

    `ValueError` for points without a state axis of the model's size, non-integer periods
    or shapes that do not broadcast; `RuntimeError` when JAX is not in float64.
    """
    require_x64()
    points = np.asarray(points, float)
    periods = np.asarray(periods)
    if points.ndim == 0 or points.shape[-1] < 1:
        raise ValueError(f"points must have a last axis (the state), got shape {points.shape}")
    m = points.shape[-1]
    try:
        state_size(get_model(model), params, points)
    except ValueError as err:
        raise ValueError(f"points: {err}".replace("y0 must", "must")) from None
    if not np.issubdtype(periods.dtype, np.integer):
        raise ValueError(f"periods must be integers, got dtype {periods.dtype}")
    try:
        batch = np.broadcast_shapes(params.batch_shape, points.shape[:-1], periods.shape)
    except ValueError as err:
        raise ValueError(
            f"params {params.batch_shape}, points {points.shape[:-1]} and periods "
            f"{periods.shape} do not broadcast together"
        ) from err
    size = int(np.prod(batch)) if batch else 1
    flat_p = jax.tree_util.tree_map(lambda x: np.asarray(x).reshape(size), params.broadcast(batch))
    flat_y = np.broadcast_to(points, (*batch, m)).reshape(size, m)
    flat_n = np.broadcast_to(periods, batch).reshape(size)
    state = np.full((size, m), np.nan)
    mult = np.full((size, m), np.nan + 0j)
    converged = np.zeros(size, bool)
    minimal = np.zeros(size, int)
    residual = np.full(size, np.nan)
    attempted = (flat_n >= 1) & (flat_n <= max_period) & np.all(np.isfinite(flat_y), axis=-1)
    for n in np.unique(flat_n[attempted]):
        idx = np.nonzero(attempted & (flat_n == n))[0]
        sub = jax.tree_util.tree_map(lambda x, idx=idx: x[idx], flat_p)
        res = shoot(
            model, sub, flat_y[idx], int(n), tol=tol, max_iter=max_iter, integrator=integrator
        )
        ok = np.asarray(res.converged)
        converged[idx] = ok
        state[idx] = np.where(ok[:, None], np.asarray(res.state), np.nan)
        mult[idx] = np.where(ok[:, None], np.asarray(res.multipliers), np.nan)
        minimal[idx] = np.where(ok, np.asarray(res.minimal_period), 0)
        residual[idx] = np.asarray(res.residual)
    stable = converged & np.all(np.abs(np.nan_to_num(mult, nan=np.inf)) < 1.0, axis=-1)
    shape = lambda x, *tail: to_device(x.reshape((*batch, *tail)))
    return ConfirmedPeriods(
        period=shape(flat_n.astype(int)),
        attempted=shape(attempted),
        converged=shape(converged),
        confirmed=shape(converged & (minimal == flat_n)),
        minimal_period=shape(minimal),
        state=shape(state, m),
        multipliers=shape(mult, m),
        stable=shape(stable),
        residual=shape(residual),
    )
