"""The fused core: one adaptive ``while`` loop over steps for a batch of lanes, run in
compaction stages.

Every lane carries its own cycle ``k`` (its :class:`Clock`) and steps towards the end of
it, ``tau = 2 pi (k + 1)``: a lane that lands there records its Poincaré point (a masked
in-place scatter into the output :class:`Buffers`), applies the observer and goes straight
on, so lanes wait for each other only at the very end of the run (no per-cycle lockstep).
The ``S - 1`` samples inside a recorded cycle, ``tau = 2 pi (k + j / S)``, are read from
the solver's dense output of the steps that pass them (:func:`_sample_inside`), as
diffrax's ``SaveAt(ts=)`` does: the lanes never land on them, so what is recorded does not
change the steps, the sections or the exponents.

Compaction: the loop runs in stages of shrinking batch (:func:`stage_sizes`,
``Integrator.compaction`` halvings). A stage ends when its running lanes fit in the next
one; they are then gathered (with their parameters and observer state) into the smaller
batch, the finished ones stay behind, and the output buffers are addressed by each lane's
original row. So the rotors that finish early stop costing lane-steps, and the costliest
rotors run on a narrow batch.

The pieces, each one job: :class:`Loop` is the static plan of a run (its tableau, batched
field and observer, the shapes of what it records); :func:`_attempt` is one iteration's
step and the bookkeeping of who arrived where (:class:`Arrival`); :func:`_land` observes
and records the lanes that arrived; :func:`_run_stage` is the ``while`` loop of one stage,
its carry packed into one float and one integer array (:func:`_pack`: fewer loop buffers,
fewer kernels per iteration); :func:`run_fused` runs the stages and gathers the lanes
between them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from .chunks import CPU_MIN_STAGE, LANE_ALIGN, device_lane_plan
from .recording import LaneOutputs, Observer, Recording
from .settings import TWO_PI, Integrator, Status
from .step import Lane, Tableau, batched_field, dense_point, lanes_first, step_lanes, tableau

#: The narrowest compaction stage: below this a loop iteration's fixed cost dominates, and
#: every stage is one more copy of the loop to compile. (XLA compiles an 8-lane batch to code
#: whose results differ in the last bits from wider ones, seen in the tangent runs; from 16
#: lanes up they are bitwise equal for the models :mod:`rotorjax._engine.step` names, so
#: compaction changes none of their results; other fields' agree to rounding.)
MIN_STAGE = CPU_MIN_STAGE


def stage_sizes(lanes: int, levels: int, min_stage: int = MIN_STAGE) -> list[int]:
    """Batch sizes of the fused loop's stages: ``lanes``, then halved (rounded up to a
    multiple of :data:`LANE_ALIGN`) at most ``levels`` times, while that still shrinks it
    and stays at least ``min_stage`` lanes wide (:data:`MIN_STAGE` on the CPU; a GPU's
    is :func:`rotorjax._engine.chunks.device_lane_plan`'s)."""
    sizes = [lanes]
    for _ in range(levels):
        half = -(-sizes[-1] // 2)
        half = max(-(-half // LANE_ALIGN) * LANE_ALIGN, min_stage)
        if half >= sizes[-1]:
            break
        sizes.append(half)
    return sizes


def _compaction_levels(cfg: Integrator, lanes: int, n_cycles: int, plan) -> int:
    """The halvings ``cfg.compaction`` asks for (``None``: the device's ``plan.compaction``
    for runs of at least ``plan.compact_from`` lanes x cycles, none for shorter ones: below
    that the compile time of the extra loop copies outweighs what they save)."""
    if cfg.compaction is not None:
        return cfg.compaction
    return plan.compaction if lanes * n_cycles >= plan.compact_from else 0


def _where_lanes(mask, new, old):
    """``where(mask, new, old)`` leaf by leaf for lanes-first pytrees, ``mask`` ``(B,)``."""

    def pick(a, b):
        m = mask.reshape(mask.shape + (1,) * (jnp.ndim(a) - 1))
        return jnp.where(m, a, b)

    return jax.tree_util.tree_map(pick, new, old)


def _take_lanes(tree, idx):
    """Lanes ``idx`` of a lanes-first pytree (all of them when ``idx`` is ``None``)."""
    return tree if idx is None else jax.tree_util.tree_map(lambda x: x[idx], tree)


def _put_lanes(tree, idx, part):
    """``tree`` with lanes ``idx`` replaced by ``part`` (lanes-first pytrees)."""
    if idx is None:
        return part
    return jax.tree_util.tree_map(lambda x, v: x.at[idx].set(v), tree, part)


class Clock(NamedTuple):
    """Where each lane is in the run, beside its :class:`Lane` (all ``(B,)`` integers)."""

    k: Array  # the cycle it is in
    j: Array  # the next sample inside that cycle to record (1 .. S - 1), when it is recorded
    budget: Array  # the steps left to it in this cycle
    start: Array  # its steps (accepted + rejected) when this cycle began


class Batch(NamedTuple):
    """The whole batch between stages, lanes first."""

    lane: Lane
    obs: Any
    clock: Clock


class Buffers(NamedTuple):
    """The output buffers, ``(B, K, ...)``, written by each lane's original row. (Fields in
    alphabetical order: the loop carry is laid out as the dict it once was.)"""

    observed: Any = None  # what the observer returned at the end of each recorded cycle
    samples: Array | None = None  # project(state) at each landing point
    steps: Array | None = None  # the steps of each recorded cycle


class Loop(NamedTuple):
    """The static plan of one fused run."""

    cfg: Integrator
    rec: Recording
    tab: Tableau
    fb: Callable  # the vector field on lanes last: fb(t (B,), y (n, B), args) -> (n, B)
    proj: Callable  # rec.project on lanes last: (n, B) -> (B, m)
    vobs: Callable | None  # the observer on lanes last, None without one
    out_shape: Any  # the shapes of the observer's outputs for the whole batch
    S: int  # sub-intervals of a recorded cycle
    K: int  # recorded cycles
    k_end: int  # the first cycle not run
    k_rec: int  # the first cycle recorded
    itype: Any  # the integer dtype of the counters


def _plan(field, lane: Lane, k0, n_cycles, cfg, rec: Recording, observe, obs) -> Loop:
    """The :class:`Loop` of a run (traces the observer once for its output shapes)."""
    tab = tableau(cfg.solver)
    fb = batched_field(field)  # traced once per program (XLA inlines the call)
    B = lane.t.shape[0]
    itype = lane.n_acc.dtype
    proj = jax.vmap(rec.projection, in_axes=1, out_axes=0)
    vobs = out_shape = None
    if observe is not None:
        vobs = jax.vmap(observe, in_axes=(0, 1, 0), out_axes=(1, 0, 0))
        out_shape = jax.eval_shape(vobs, jnp.zeros(B, itype), lane.y, obs)[2]
    K = n_cycles - rec.record_from
    return Loop(
        cfg=cfg, rec=rec, tab=tab, fb=fb, proj=proj, vobs=vobs, out_shape=out_shape,
        S=rec.sub, K=K, k_end=k0 + n_cycles, k_rec=k0 + rec.record_from, itype=itype,
    )  # fmt: skip


def _buffers(loop: Loop, lane: Lane) -> Buffers:
    """Empty output buffers: NaN samples, zero observations and step counts."""
    if not loop.rec.save:
        return Buffers()
    B = lane.t.shape[0]
    m_shape = jax.eval_shape(loop.proj, lane.y)
    samples = jnp.full((B, loop.K, loop.S, *m_shape.shape[1:]), jnp.nan, m_shape.dtype)
    observed = steps = None
    if loop.vobs is not None:
        observed = jax.tree_util.tree_map(
            lambda s: jnp.zeros((B, loop.K, *s.shape[1:]), s.dtype), loop.out_shape
        )
    if loop.rec.count_steps:
        steps = jnp.zeros((B, loop.K), loop.itype)
    return Buffers(observed=observed, samples=samples, steps=steps)


def _slot(loop: Loop, cycle, write):
    """The buffer slot of ``cycle``, out of range (the write is dropped) unless ``write``
    and the cycle is recorded."""
    inside = write & (cycle >= loop.k_rec) & (cycle < loop.k_end)
    return jnp.where(inside, cycle - loop.k_rec, loop.K)


def _record_sample(loop: Loop, bufs: Buffers, rows, y, status, cycle, j, write) -> Buffers:
    """Record ``project(y)`` as sample ``j`` of ``cycle`` for the lanes that ``write``."""
    if loop.rec.save:
        s = _slot(loop, cycle, write & (status == Status.ok))
        bufs = bufs._replace(samples=bufs.samples.at[rows, s, j].set(loop.proj(y), mode="drop"))
    return bufs


def _running(loop: Loop, lane: Lane, k):
    """The lanes that still have steps to take."""
    return (lane.status == Status.ok) & (k < loop.k_end)


def _pack(lane: Lane, clock: Clock, it):
    """The loop carry of a stage as one float and one integer array (lanes last)."""
    floats = jnp.concatenate([lane.t[None], lane.h[None], lane.y, lane.f])
    ints = jnp.stack([lane.n_acc, lane.n_rej, lane.status, *clock, it])
    return floats, ints


def _unpack(floats, ints, n: int):
    """The inverse of :func:`_pack`, for a state of ``n`` components."""
    lane = Lane(
        t=floats[0], h=floats[1], y=floats[2 : 2 + n], f=floats[2 + n :],
        n_acc=ints[0], n_rej=ints[1], status=ints[2],
    )  # fmt: skip
    return lane, Clock(ints[3], ints[4], ints[5], ints[6]), ints[7]


class Arrival(NamedTuple):
    """Who arrived where in one iteration (all ``(B,)``)."""

    done: Array  # landed on the end of its cycle, still ok
    steps: Array  # its steps so far (accepted + rejected)
    k: Array  # the cycle it was in
    k_next: Array  # the cycle it is in now


def _attempt(loop: Loop, args, lane: Lane, clock: Clock):
    """One attempted step of the running lanes towards the end of their cycle.

    Returns the stepped lanes, the budget left, the :class:`Arrival` and the
    :class:`rotorjax._engine.step.Step` (for the samples inside the cycle).
    """
    k = clock.k
    active = _running(loop, lane, k)
    t_end = TWO_PI * (k + 1).astype(lane.t.dtype)
    new, budget, landed, step = step_lanes(
        loop.fb, args, loop.tab, loop.cfg, lane, t_end, clock.budget
    )
    lane = jax.tree_util.tree_map(lambda a, b: jnp.where(active, a, b), new, lane)
    done = active & landed & (lane.status == Status.ok)
    steps = lane.n_acc + lane.n_rej
    k_next = jnp.where(done, k + 1, k)
    return lane, budget, Arrival(done, steps, k, k_next), step


def _sample_inside(loop: Loop, rows, lane: Lane, k, j, moved, step, bufs: Buffers):
    """Record the samples inside cycle ``k`` that the step just taken passed, read from the
    solver's dense output (:func:`rotorjax._engine.step.dense_point`): samples change
    nothing in the step sequence. ``j`` ``(B,)`` is each lane's next sample (``1 ..
    S - 1``); ``moved`` the lanes whose step was accepted. Returns the next samples and the
    buffers."""
    S = loop.S
    t1 = step.t0 + step.h
    live = moved & (k >= loop.k_rec) & (k < loop.k_end) & (lane.status == Status.ok)

    def due(j):
        tj = TWO_PI * ((k * S + j) / S)
        return live & (j < S) & (tj <= t1), tj

    def body(c):
        j, bufs = c
        now, tj = due(j)
        y = dense_point(loop.tab, step, (tj - step.t0) / step.h)
        bufs = _record_sample(loop, bufs, rows, y, lane.status, k, j, now)
        return j + now, bufs

    return jax.lax.while_loop(lambda c: jnp.any(due(c[0])[0]), body, (j, bufs))


def _observe(loop: Loop, args, t, at: Arrival, y, f, obs):
    """Apply the observer to the lanes that completed a cycle (the state it changes, the
    field there, its state) and give its outputs."""
    y_o, obs_o, out = loop.vobs(at.k, y, obs)
    y_o = jnp.where(at.done, y_o, y)
    f_o = jnp.where(at.done, loop.fb(t, y_o, args), f)
    return y_o, f_o, _where_lanes(at.done, obs_o, obs), out


def _land(loop: Loop, args, rows, lane: Lane, start, at: Arrival, y, f, obs, bufs):
    """The lanes that arrived at the end of a cycle: observe, record."""
    out = None
    if loop.vobs is not None:
        y, f, obs, out = _observe(loop, args, lane.t, at, y, f, obs)
    if loop.rec.save:
        s = _slot(loop, at.k, at.done)
        if loop.vobs is not None:
            observed = jax.tree_util.tree_map(
                lambda b, o: b.at[rows, s].set(o, mode="drop"), bufs.observed, out
            )
            bufs = bufs._replace(observed=observed)
        if loop.rec.count_steps:
            steps = bufs.steps.at[rows, s].set(at.steps - start, mode="drop")
            bufs = bufs._replace(steps=steps)
        bufs = _record_sample(loop, bufs, rows, y, lane.status, at.k_next, 0, at.done)
    return y, f, obs, bufs


class _Carry(NamedTuple):
    """The ``while`` carry of a stage."""

    floats: Array
    ints: Array
    obs: Any
    bufs: Buffers
    more: Array  # whether more lanes run than fit in the next stage


def _run_stage(loop: Loop, args, rows, fits: int, part: Batch, bufs: Buffers):
    """Step the lanes of one stage's batch (lanes last) until at most ``fits`` of them still
    run. Returns the stepped :class:`Batch` (lanes last), the buffers and the iterations the
    stage ran (the same for every lane)."""
    lane, obs, clock = part
    size = lane.t.shape[0]
    n = lane.y.shape[0]

    def more(lane, k):
        return jnp.sum(_running(loop, lane, k)) > fits

    def body(c: _Carry) -> _Carry:
        before, clock, it = _unpack(c.floats, c.ints, n)
        lane, budget, at, step = _attempt(loop, args, before, clock)
        bufs, j = c.bufs, clock.j
        if loop.S > 1 and loop.rec.save:  # the samples inside a recorded cycle
            moved = lane.n_acc > before.n_acc
            j, bufs = _sample_inside(loop, rows, lane, clock.k, j, moved, step, bufs)

        def land(y, f, obs, bufs):
            return _land(loop, args, rows, lane, clock.start, at, y, f, obs, bufs)

        # Most iterations end no cycle: skip the observer and the scatters then.
        y, f, obs, bufs = jax.lax.cond(
            jnp.any(at.done), land, lambda *c: c, lane.y, lane.f, c.obs, bufs
        )
        lane = eqx.tree_at(lambda s: (s.y, s.f), lane, (y, f))
        budget = jnp.where(at.done, loop.cfg.max_steps_per_cycle, budget)
        start = jnp.where(at.done, at.steps, clock.start)
        clock = Clock(at.k_next, jnp.where(at.done, 1, j), budget, start)
        return _Carry(*_pack(lane, clock, it + 1), obs, bufs, more(lane, at.k_next))

    it = jnp.zeros(size, loop.itype)
    carry = _Carry(*_pack(lane, clock, it), obs, bufs, more(lane, clock.k))
    # c.more is computed by the body: one kernel less per iteration
    c = jax.lax.while_loop(lambda c: c.more, body, carry)
    lane, clock, it = _unpack(c.floats, c.ints, n)
    return Batch(lane, c.obs, clock), c.bufs, it


def run_fused(
    field, args, lane: Lane, k0: int, n_cycles: int, cfg: Integrator, rec: Recording,
    observe: Observer | None, obs,
) -> LaneOutputs:  # fmt: skip
    """:func:`rotorjax._engine.run_lanes` on the fused loop (same arguments, same
    :class:`LaneOutputs`), run in compaction stages (see the module's docstring)."""
    loop = _plan(field, lane, k0, n_cycles, cfg, rec, observe, obs)
    B = lane.t.shape[0]
    bufs = _buffers(loop, lane)
    clock = Clock(
        k=jnp.full(B, k0, loop.itype),
        j=jnp.ones(B, loop.itype),
        budget=jnp.full(B, cfg.max_steps_per_cycle, loop.itype),
        start=lane.n_acc + lane.n_rej,
    )
    every = jnp.arange(B)
    bufs = _record_sample(loop, bufs, every, lane.y, lane.status, clock.k, 0, jnp.ones(B, bool))
    # Between stages the whole batch is kept lanes first; a stage runs on lanes ``idx``.
    full = Batch(lanes_first(lane), obs, clock)
    executed = jnp.zeros(B, float)
    plan = device_lane_plan()
    sizes = stage_sizes(B, _compaction_levels(cfg, B, n_cycles, plan), plan.min_stage)
    for i, size in enumerate(sizes):
        fits = sizes[i + 1] if i + 1 < len(sizes) else 0
        if i == 0:
            idx, rows = None, jnp.arange(B)
        else:  # the running lanes first, in their order; finished ones fill the rest
            idx = jnp.argsort(~_running(loop, full.lane, full.clock.k), stable=True)[:size]
            rows = idx
        part = _take_lanes(full, idx)
        part = part._replace(lane=lanes_first(part.lane))
        part, bufs, iterations = _run_stage(loop, _take_lanes(args, idx), rows, fits, part, bufs)
        full = _put_lanes(full, idx, part._replace(lane=lanes_first(part.lane)))
        executed = executed.at[rows].add(iterations.astype(float))  # per lane
    lane, obs = lanes_first(full.lane), full.obs
    if not rec.save:
        return LaneOutputs(lane, obs)
    return LaneOutputs(lane, obs, bufs.samples, bufs.observed, bufs.steps, executed)
