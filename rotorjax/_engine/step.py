"""One lane of the engine: its state, the explicit Runge-Kutta step of a diffrax tableau, the
starting step and the step-size controller.

Every function here is written for the lanes-last layout (state ``(n, B)``, counters
``(B,)``), which a single lane ``(n,)`` is a special case of: the reductions run over axis 0.
The tableau is unrolled at trace time from plain Python floats, and the controller follows
diffrax's ``PIDController`` semantics (as an I controller), so that the fused loop takes
steps like ``diffrax.diffeqsolve`` (the reference backend agrees to the tolerance). The
order of the floating-point operations here is part of the engine's contract: results are
deterministic, and a resume reruns a chunk as it ran.

Whether a rotor's results are the same bits in a batch of another width (another chunk
size, device count or compaction stage) is a property of the compiled programs, not of this
code: XLA's CPU compiler contracts ``a * b + c`` into fused multiply-adds, and which ones
follows how it fuses the loop, which can depend on the width. For the built-in ``coupled``,
``exact`` and ``uncoupled`` models the programs from 16 lanes up give the same bits (8 lanes
do not for a tangent run of 4 vectors), checked under both the command line's XLA flags and
JAX's own (``tests/engine/test_widths.py``); ``high_speed`` and user fields differ in the
last bits between widths on an AVX-512 CPU, and agree to rounding.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from .settings import SOLVERS, Integrator, Status
from .tableaux import TABLEAUX, Tableau


class Lane(eqx.Module):
    """The state of one lane (or, lanes last, of a batch: ``y``, ``f`` ``(n, B)``, the rest
    ``(B,)``) between two attempted steps."""

    t: Array
    y: Array
    f: Array  # the vector field at (t, y) (first-same-as-last)
    h: Array  # proposed next step
    n_acc: Array
    n_rej: Array
    status: Array


def tableau(name: str) -> Tableau:
    """The Butcher tableau and error order of the solver ``SOLVERS[name]`` (diffrax's,
    :data:`rotorjax._engine.tableaux.TABLEAUX`)."""
    if name not in SOLVERS:
        raise ValueError(f"unknown solver {name!r}: choose one of {', '.join(SOLVERS)}")
    return TABLEAUX[name]


def _combo(y, h, coeffs, ks):
    acc = None
    for c, k in zip(coeffs, ks, strict=False):
        if c != 0.0:
            acc = c * k if acc is None else acc + c * k
    return y if acc is None else y + h * acc


def _rk_step(field, args, tab: Tableau, t, y, f0, h):
    """One explicit Runge-Kutta step: the solution, its error estimate, f at the end and
    the stages (the field at each node)."""
    ks = [f0]
    for ci, ai in zip(tab.c, tab.a, strict=True):
        ks.append(field(t + ci * h, _combo(y, h, ai, ks), args))
    y1 = _combo(y, h, tab.b, ks)
    err = _combo(jnp.zeros_like(y), h, tab.e, ks)
    f1 = ks[-1] if tab.fsal else field(t + h, y1, args)
    return y1, err, f1, tuple(ks)


class Step(NamedTuple):
    """What one attempted step leaves for the dense output (lanes last): where it started,
    its length and its stages."""

    t0: Array
    h: Array
    y0: Array
    ks: tuple


def dense_point(tab: Tableau, step: Step, theta):
    """The solver's dense output (diffrax's interpolant, :attr:`Tableau.dense`) at
    ``t0 + theta * h`` inside ``step``, ``0 <= theta <= 1`` (lanes last: ``theta`` ``(B,)``).

    The interpolant uses the stages the step computed and no new evaluation of the field, so
    a point read from it changes nothing in the step sequence (as diffrax's ``SaveAt(ts=)``).
    Tsit5's and Dopri5's are of order 4, Dopri8's of order 7.

    **Raises:** ``ValueError`` when the solver has no dense output.
    """
    if not tab.dense:
        raise ValueError("this solver has no dense output")
    acc = None
    for coeffs, k in zip(tab.dense, step.ks, strict=True):
        if not any(coeffs):
            continue
        w = coeffs[-1]
        for c in reversed(coeffs[:-1]):
            w = c + theta * w
        w = theta * w
        acc = w * k if acc is None else acc + w * k
    return step.y0 + step.h * acc


def _rms(x, m: int | None = None):
    """RMS over the state axis (axis 0: one lane ``(n,)`` or lanes last ``(n, B)``), of its
    first ``m`` components (``None``: all).

    The step-size control measures the rotor's own state only (``m =
    Integrator.bounded``): tangent vectors integrated beside it (:func:`rotorjax.lyapunov`)
    follow its steps, so a run with exponents takes the steps of the run without, and the
    largest exponent alone the steps of the whole spectrum.
    """
    if m is not None:
        x = x[:m]
    return jnp.sqrt(jnp.mean(x * x, axis=0))


def _initial_step(field, args, t0, y0, f0, order, cfg: Integrator):
    """Hairer's starting step, as diffrax's ``PIDController`` chooses it."""
    scale = cfg.atol + jnp.abs(y0) * cfg.rtol
    m = cfg.bounded
    d0 = _rms(y0 / scale, m)
    d1 = _rms(f0 / scale, m)
    small = (d0 < 1e-5) | (d1 < 1e-5)
    h0 = jnp.where(small, 1e-6, 0.01 * d0 / jnp.where(small, 1.0, d1))
    f1 = field(t0 + h0, y0 + h0 * f0, args)
    d2 = _rms((f1 - f0) / scale, m) / h0
    max_d = jnp.maximum(d1, d2)
    h1 = jnp.where(
        max_d <= 1e-15,
        jnp.maximum(1e-6, h0 * 1e-3),
        (0.01 / jnp.maximum(max_d, 1e-300)) ** (1.0 / order),
    )
    return jnp.minimum(100 * h0, h1)


def init_lane(field, args, t0, y0, cfg: Integrator) -> Lane:
    """The starting lane of one rotor (or, lanes last, of a batch): its state, the field
    there and the first step.

    **Arguments:** the vector field ``field(t, y, args)`` and its ``args``, the start time
    ``t0`` and state ``y0`` ``(n,)`` (lanes last: ``t0`` ``(B,)``, ``y0`` ``(n, B)`` and a
    field batched that way, :func:`batched_field`), the :class:`Integrator` ``cfg``.

    **Returns:** a :class:`Lane` with no steps taken, flagged ``nonfinite`` or ``unbounded``
    already when its start is.
    """
    tab = tableau(cfg.solver)
    y0 = jnp.asarray(y0, float)
    t0 = jnp.asarray(t0, float)
    f0 = field(t0, y0, args)
    finite = jnp.all(jnp.isfinite(y0), axis=0) & jnp.all(jnp.isfinite(f0), axis=0)
    h = _initial_step(field, args, t0, y0, f0, tab.order, cfg)
    zero = jnp.zeros(t0.shape, jnp.int64 if jax.config.jax_enable_x64 else jnp.int32)
    status = jnp.where(finite, Status.ok, Status.nonfinite).astype(zero.dtype)
    too_big = jnp.max(jnp.abs(y0[: cfg.bounded]), axis=0) > cfg.bound
    status = jnp.where(too_big, Status.unbounded, status)
    return Lane(
        t=t0,
        y=y0,
        f=f0,
        h=jnp.where(finite, h, 1.0),
        n_acc=zero,
        n_rej=zero,
        status=status.astype(zero.dtype),
    )


def _batch(field):
    return jax.jit(jax.vmap(field, in_axes=(0, 1, 0), out_axes=1))


_batched = functools.cache(_batch)


def batched_field(field):
    """``field(t, y, args)`` of one lane as a jitted field of a batch, lanes last:
    ``(t (B,), y (n, B), args (B, ...)) -> (n, B)``.

    One function per ``field`` (cached), so that the start of a run and every stage of its
    steps trace the field once per program (a trace of the tangent field costs about a
    tenth of a second); XLA inlines the call, so the compiled program is as without it.
    """
    try:
        return _batched(field)
    except TypeError:  # an unhashable callable: not cached
        return _batch(field)


def step_lanes(field, args, tab: Tableau, cfg: Integrator, lane: Lane, t_end, budget):
    """One attempted step of every lane towards its ``t_end`` (lanes last: ``y`` is ``(n, B)``).

    Returns the stepped lane (for every lane, active or not: the caller masks), the new
    budget, whether the step was accepted and landed on ``t_end``, and the :class:`Step`
    for the dense output (unused values cost nothing: XLA drops them).
    """
    expo = -1.0 / tab.order
    clipped = lane.t + lane.h >= t_end
    h = jnp.where(clipped, t_end - lane.t, lane.h)
    y1, err, f1, ks = _rk_step(field, args, tab, lane.t, lane.y, lane.f, h)
    scale = cfg.atol + cfg.rtol * jnp.maximum(jnp.abs(lane.y), jnp.abs(y1))
    e = _rms(err / scale, cfg.bounded)
    finite = jnp.all(jnp.isfinite(y1), axis=0) & jnp.isfinite(e)
    accept = finite & (e < 1.0)
    # exp(expo log e), not e ** expo: XLA vectorises exp and log on the CPU, not pow
    factor = cfg.safety * jnp.exp(expo * jnp.log(jnp.where(finite, e, 1.0)))
    factor = jnp.where(
        accept,
        jnp.clip(factor, 1.0, cfg.factormax),
        jnp.clip(factor, cfg.factormin, cfg.safety),
    )
    factor = jnp.where(finite, factor, cfg.factormin)
    h_next = h * factor
    landed = accept & clipped
    h_next = jnp.where(landed, jnp.maximum(h_next, lane.h), h_next)
    t_new = jnp.where(clipped, t_end, lane.t + h)
    budget = budget - 1
    status = lane.status
    too_big = jnp.max(jnp.abs(y1[: cfg.bounded]), axis=0) > cfg.bound
    status = jnp.where(accept & too_big, Status.unbounded, status)
    tiny = 1e-14 * jnp.maximum(1.0, jnp.abs(lane.t))
    status = jnp.where(~finite & (h_next < tiny), Status.nonfinite, status)
    status = jnp.where((status == Status.ok) & (budget <= 0) & ~landed, Status.max_steps, status)
    new = Lane(
        t=jnp.where(accept, t_new, lane.t),
        y=jnp.where(accept, y1, lane.y),
        f=jnp.where(accept, f1, lane.f),
        h=h_next,
        n_acc=lane.n_acc + accept,
        n_rej=lane.n_rej + (~accept),
        status=status.astype(lane.status.dtype),
    )
    return new, budget, landed, Step(lane.t, h, lane.y, ks)


def lanes_first(lane: Lane) -> Lane:
    """``lane`` with its state axes swapped: lanes last ``(n, B)`` <-> lanes first ``(B, n)``
    (the transpose is its own inverse)."""
    return eqx.tree_at(lambda s: (s.y, s.f), lane, (lane.y.T, lane.f.T))
