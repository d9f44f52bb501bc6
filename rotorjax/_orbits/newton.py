"""Newton's method, once: the root finder of shooting and of the continuation's correctors.

One traceable, vmappable solver of ``F(x) = 0`` (in the spirit of optimistix's
``root_find``): the caller hands in ``evaluate(x) -> Evaluation`` (the residual, its Jacobian,
usually from ``jax.jacfwd`` through the engine, the scalar compared with the tolerance, and
whether the evaluation succeeded) and gets back the last iterate with its own outcome, as a
value, never an exception:

- ``converged``: ``evaluation.norm <= tol`` (after at least ``min_steps`` steps);
- ``max_iterations``: still above ``tol`` after ``max_iter`` steps;
- ``failed``: the evaluation reported failure (for the Poincare map: the engine flagged the
  lane);
- ``singular``: the Newton step ``J dx = -F`` is not finite (``J`` not invertible).

Each pass of the loop evaluates the current iterate, decides, and (still running) takes the
step ``dx``, damped to ``max |dx| <= max_step`` when a ``max_step`` is given (a plain Newton
step otherwise). So the evaluation (the engine) is compiled once per solver, inside the loop,
and the evaluation at the returned iterate (its Jacobian, the monodromy) comes back with it.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int


class NewtonStatus(enum.IntEnum):
    """The outcome of :func:`newton` (``running`` only inside the loop)."""

    running = -1
    converged = 0
    max_iterations = 1
    failed = 2
    singular = 3


class Evaluation(NamedTuple):
    """What :func:`newton` needs at one iterate ``x``.

    - ``value``: ``F(x)``, the residual; the step solves ``jacobian @ dx = -value``;
    - ``jacobian``: ``dF/dx`` (square);
    - ``norm``: the scalar compared with the tolerance (usually ``max |F(x)|``; a bordered
      system may measure only part of its residual);
    - ``ok``: the evaluation succeeded (a ``False`` ends the solve as ``failed``);
    - ``aux``: anything else the caller wants back at the returned iterate.
    """

    value: Float[Array, " k"]
    jacobian: Float[Array, "k k"]
    norm: Float[Array, ""]
    ok: Bool[Array, ""]
    aux: Any = None


class NewtonResult(NamedTuple):
    """The result of :func:`newton` (per lane when vmapped).

    - ``value``: the last iterate (the root when ``status == converged``);
    - ``status``: a :class:`NewtonStatus` code;
    - ``iterations``: the Newton steps taken (a singular step counts);
    - ``residual``: ``evaluation.norm`` at ``value``;
    - ``evaluation``: the :class:`Evaluation` at ``value`` (its Jacobian and ``aux``).
    """

    value: Float[Array, " k"]
    status: Int[Array, ""]
    iterations: Int[Array, ""]
    residual: Float[Array, ""]
    evaluation: Evaluation


class _Carry(NamedTuple):
    x: Array
    evaluation: Evaluation
    steps: Array
    status: Array


def _step(ev: Evaluation, max_step: float | None) -> Array:
    """The Newton step at an evaluation, damped to ``max |dx| <= max_step`` when given."""
    dx = jnp.linalg.solve(ev.jacobian, -ev.value)
    if max_step is not None:
        size = jnp.max(jnp.abs(dx))
        dx = dx * jnp.minimum(1.0, max_step / jnp.where(size > 0, size, 1.0))
    return dx


def _decide(ev: Evaluation, steps, tol, max_iter, min_steps):
    """The status after evaluating the iterate reached in ``steps`` steps."""
    return jnp.where(
        ~ev.ok,
        NewtonStatus.failed,
        jnp.where(
            (ev.norm <= tol) & (steps >= min_steps),
            NewtonStatus.converged,
            jnp.where(steps >= max_iter, NewtonStatus.max_iterations, NewtonStatus.running),
        ),
    )


def newton(
    evaluate: Callable[[Array], Evaluation],
    x0,
    *,
    tol: float,
    max_iter: int,
    max_step: float | None = None,
    min_steps: int = 0,
) -> NewtonResult:
    """Solve ``F(x) = 0`` by Newton's method from ``x0``: traceable, differentiable in its
    evaluation, vmappable (each lane has its own status and iteration count).

    **Arguments:**

    - `evaluate`: `x -> Evaluation`: the residual ``F(x)``, its Jacobian, the scalar measured
      against `tol`, a success flag and any auxiliary output, at one iterate.
    - `x0`: the starting point, shape ``(k,)``.
    - `tol`: convergence when ``evaluation.norm <= tol``.
    - `max_iter`: the most Newton steps (``max_iter + 1`` evaluations).
    - `max_step`: when given, each step is scaled down to ``max |dx| <= max_step`` (a
      damping that keeps far starts from being thrown out); `None`: plain Newton steps.
    - `min_steps`: convergence is accepted only after at least this many steps (a corrector
      that must move off its predictor).

    **Returns:**

    A :class:`NewtonResult`: the last iterate, its :class:`NewtonStatus`, the steps taken,
    the residual there and the whole :class:`Evaluation` there.
    """
    x0 = jnp.asarray(x0, float)
    blank = jax.tree_util.tree_map(
        lambda s: jnp.zeros(s.shape, s.dtype), jax.eval_shape(evaluate, x0)
    )

    def cond(c: _Carry):
        return c.status == NewtonStatus.running

    def body(c: _Carry):
        ev = evaluate(c.x)
        status = _decide(ev, c.steps, tol, max_iter, min_steps)
        running = status == NewtonStatus.running
        dx = _step(ev, max_step)
        bad = ~jnp.all(jnp.isfinite(dx))
        status = jnp.where(running & bad, NewtonStatus.singular, status)
        x = jnp.where(running & ~bad, c.x + dx, c.x)
        return _Carry(x, ev, c.steps + running.astype(c.steps.dtype), status.astype(c.status.dtype))

    running = jnp.asarray(NewtonStatus.running, int)  # int64 under x64, like the engine's
    c0 = _Carry(x0, blank, jnp.zeros((), int), running)
    c = jax.lax.while_loop(cond, body, c0)
    return NewtonResult(c.x, c.status, c.steps, c.evaluation.norm, c.evaluation)
