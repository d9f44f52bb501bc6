"""The reference backend: every lane integrated by ``diffrax.diffeqsolve``, one call per
cycle.

``Integrator(backend="diffeqsolve")`` runs this path: a ``lax.scan`` over cycles of one
lane, vectorised over the batch by ``jax.vmap``; the samples inside a recorded cycle come
from ``SaveAt(ts=)`` (diffrax's dense output), as the fused loop's do, so neither backend's
steps depend on what is recorded. It is slow (every cycle starts afresh with Hairer's step)
but it is diffrax itself, the
check of the fused loop (:mod:`rotorjax._engine.loop`), which agrees with it to the
tolerance. It shares the lane (:class:`rotorjax._engine.step.Lane`), the status codes and
the :class:`~rotorjax._engine.recording.Recording` of the fused loop.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .recording import LaneOutputs, Observer, Recording
from .settings import SOLVERS, TWO_PI, Integrator, Status
from .step import Lane, lanes_first


def _rms_norm(m: int):
    """The controller's norm for a tangent run: the RMS of the state's ``m`` components, as
    the fused loop's (:func:`rotorjax._engine.step._rms`)."""
    return lambda y: jnp.sqrt(jnp.mean(jnp.square(y[:m])))


def _advance_diffeqsolve(field, args, lane: Lane, t_end, budget, cfg: Integrator, ts=None):
    """Reference path: ``diffrax.diffeqsolve`` from ``lane.t`` to ``t_end`` (one lane).

    Returns the lane at ``t_end``, the budget left and the states at the times ``ts`` inside
    the interval (diffrax's dense output; ``None`` without ``ts``)."""
    import diffrax  # only this backend needs it (the fused loop starts without it)

    solver = SOLVERS[cfg.solver]()
    controller = diffrax.PIDController(
        rtol=cfg.rtol,
        atol=cfg.atol,
        safety=cfg.safety,
        factormin=cfg.factormin,
        factormax=cfg.factormax,
        **({} if cfg.bounded is None else {"norm": _rms_norm(cfg.bounded)}),
    )
    ok = lane.status == Status.ok
    # A frozen lane integrates over a zero-length interval (diffrax handles t0 == t1).
    t1 = jnp.where(ok, t_end, lane.t)
    if ts is not None:  # a frozen lane's times are its own (diffrax checks their order)
        ts = jnp.where(ok, ts, lane.t)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(lambda t, y, a: field(t, y, a)),
        solver,
        t0=lane.t,
        t1=t1,
        dt0=None,
        y0=lane.y,
        args=args,
        stepsize_controller=controller,
        saveat=diffrax.SaveAt(t1=True, ts=ts),
        max_steps=cfg.max_steps_per_cycle,
        throw=False,
    )
    y1 = sol.ys[-1]
    n_acc = sol.stats["num_accepted_steps"]
    n_rej = sol.stats["num_rejected_steps"]
    status = jnp.where(
        sol.result == diffrax.RESULTS.successful,
        Status.ok,
        jnp.where(
            sol.result == diffrax.RESULTS.max_steps_reached, Status.max_steps, Status.nonfinite
        ),
    )
    status = jnp.where(jnp.all(jnp.isfinite(y1)), status, Status.nonfinite)
    status = jnp.where(
        (status == Status.ok) & (jnp.max(jnp.abs(y1[: cfg.bounded])) > cfg.bound),
        Status.unbounded,
        status,
    )
    status = jnp.where(ok, status, lane.status).astype(lane.status.dtype)
    good = status == Status.ok
    new = Lane(
        t=jnp.where(good, t_end, lane.t),
        y=jnp.where(good, y1, lane.y),
        f=lane.f,
        h=lane.h,
        n_acc=lane.n_acc + jnp.where(ok, n_acc, 0),
        n_rej=lane.n_rej + jnp.where(ok, n_rej, 0),
        status=status,
    )
    inside = None if ts is None else sol.ys[:-1]
    return new, budget - n_acc - n_rej, inside


def _scan_cycles(field, args, lane, k0, n_cycles, samples_per_cycle, cfg, observe, obs, project):
    """One lane over cycles ``k0 .. k0 + n_cycles - 1``, cycle by cycle: returns the lane,
    the observer state and, stacked over cycles, ``(samples, observed, steps)``."""
    sub = max(samples_per_cycle, 1)
    nan = jnp.full_like(project(lane.y), jnp.nan)

    def one_cycle(carry, i):
        lane, obs = carry
        k = k0 + i
        before = lane.n_acc + lane.n_rej
        start = jnp.where(lane.status == Status.ok, project(lane.y), nan)
        t_end = TWO_PI * (k + 1.0)
        ts = None
        if sub > 1:  # the samples inside the cycle, from diffrax's dense output
            ts = TWO_PI * ((k * sub + jnp.arange(1, sub)) / sub)
        budget = jnp.asarray(cfg.max_steps_per_cycle)
        ok = lane.status == Status.ok
        lane, _, inside = _advance_diffeqsolve(field, args, lane, t_end, budget, cfg, ts)
        samples = start[None]
        if ts is not None:
            good = ok & (lane.status == Status.ok)
            inside = jnp.where(good, jax.vmap(project)(inside), nan)
            samples = jnp.concatenate([samples, inside])
        out = None
        if observe is not None:
            y, obs, out = observe(k, lane.y, obs)
            lane = eqx.tree_at(lambda s: (s.y, s.f), lane, (y, field(lane.t, y, args)))
        return (lane, obs), (samples, out, lane.n_acc + lane.n_rej - before)

    (lane, obs), outputs = jax.lax.scan(one_cycle, (lane, obs), jnp.arange(n_cycles))
    return lane, obs, outputs


def run_reference(
    field,
    args,
    lane: Lane,
    k0: int,
    n_cycles: int,
    cfg: Integrator,
    rec: Recording,
    observe: Observer | None,
    obs_state,
) -> LaneOutputs:
    """:func:`rotorjax._engine.run_lanes` through ``diffrax.diffeqsolve`` (same arguments,
    same :class:`LaneOutputs`, ``executed`` ``None``)."""
    project, record_from = rec.projection, rec.record_from

    def one(a, ln, obs):
        ln, obs, _ = _scan_cycles(field, a, ln, k0, record_from, 0, cfg, observe, obs, project)
        return _scan_cycles(
            field, a, ln, k0 + record_from, n_cycles - record_from, rec.samples_per_cycle, cfg,
            observe, obs, project,
        )  # fmt: skip

    lane, obs_state, (samples, observed, steps) = jax.vmap(one)(args, lanes_first(lane), obs_state)
    lane = lanes_first(lane)
    if not rec.save:
        return LaneOutputs(lane, obs_state)
    steps = steps if rec.count_steps else None
    return LaneOutputs(lane, obs_state, samples, observed, steps)
