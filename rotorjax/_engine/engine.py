"""The stroboscopic integration engine: every rotor of a batch, cycle by cycle.

One forcing cycle is ``2 pi`` in ``tau``. The engine integrates a vector field
``f(tau, state, params)`` for a batch of (parameters, initial state) with an adaptive
explicit Runge-Kutta method taken from diffrax (its Butcher tableaux, its PID controller
semantics), landing exactly on every ``tau = 2 pi k`` (and on ``samples_per_cycle`` equally
spaced points inside each cycle when asked). The core is ONE ``while`` loop over steps on a
batch of lanes stored lanes last (state ``(n, B)``): each lane carries its own cycle and
sub-interval counters, records its landing points into preallocated buffers, applies the
per-cycle hook (QR re-orthonormalisation of tangent vectors) when it completes a cycle and
goes straight on, so lanes wait for each other only at the end of the run. Long runs are
compacted: as rotors finish, the running ones are gathered into batches of half the width
(the same loop, compiled for each width), so finished rotors stop costing lane-steps.

Failures are values: a lane that exhausts its step budget, produces a non-finite state or
leaves the ``bound`` is frozen and flagged in ``status``; the other lanes finish.
"""

from __future__ import annotations

import concurrent.futures
import enum
import math
from collections.abc import Callable
from typing import Any

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._model import Params, VectorField, get_model
from .devices import lane_mesh, mesh_devices, shard_lanes

TWO_PI = 2.0 * math.pi


class Status(enum.IntEnum):
    """Per-lane outcome of an integration."""

    ok = 0
    max_steps = 1
    nonfinite = 2
    unbounded = 3


STATUS_LABELS = {s.value: s.name for s in Status}

SOLVERS = {
    "tsit5": diffrax.Tsit5,
    "dopri5": diffrax.Dopri5,
    "dopri8": diffrax.Dopri8,
}

BACKENDS = ("fused", "diffeqsolve")


def require_x64() -> None:
    """Refuse to run the numerics in float32."""
    if not jax.config.jax_enable_x64:
        raise RuntimeError(
            "rotorjax needs float64: call jax.config.update('jax_enable_x64', True) "
            "(or set JAX_ENABLE_X64=1) before using it"
        )


class Integrator(eqx.Module):
    """Integrator(solver="tsit5", rtol=1e-8, atol=1e-10, max_steps_per_cycle=20000,
    bound=1e3, backend="fused", chunk_size=None, devices=None, compaction=None, bounded=None)

    Settings of the engine.

    - ``solver``: ``"tsit5"`` (default), ``"dopri5"`` or ``"dopri8"``: diffrax's tableaux.
    - ``rtol``, ``atol``: tolerances of diffrax's ``PIDController`` semantics (RMS norm of
      ``err / (atol + rtol max(|y0|, |y1|))``); the defaults resolve chaotic orbits.
    - ``max_steps_per_cycle``: step budget (accepted + rejected) of one forcing cycle; a lane
      that needs more is flagged ``max_steps``.
    - ``bound``: a lane whose state leaves ``max |y| <= bound`` is flagged ``unbounded``.
    - ``bounded``: how many leading state components the bound applies to (``None``: all).
      :func:`rotorjax.lyapunov` sets it to the model's state size, so the tangent vectors
      integrated beside the state (renormalised every cycle, and growing within a cycle by
      ``exp(2 pi lambda_1)``) never flag a bounded orbit.
    - ``backend``: ``"fused"`` drives the tableau in a lean per-cycle loop (fast);
      ``"diffeqsolve"`` calls ``diffrax.diffeqsolve`` once per cycle (the reference path).
    - ``chunk_size``: lanes per compiled call (``None``: all, up to 8192), rounded up so that
      each device gets a multiple of 8 lanes (see :func:`chunk_lanes`).
    - ``devices``: how many local devices share each chunk (``None``: all of them; ``1``: no
      sharding). The lanes are split evenly, one host thread per device (see
      :func:`map_chunks`); results are identical.
    - ``compaction``: how many times the fused loop may halve its batch as rotors finish
      (the running lanes are gathered into a batch half the size, so finished rotors stop
      costing lane-steps; ``0``: every lane runs to the end of the costliest). Each halving
      is one more copy of the loop for XLA to compile (about a second on a CPU core), so
      ``None`` (default) halves 3 times for long runs (at least
      :data:`AUTO_COMPACTION_LANE_CYCLES` lanes x cycles per device) and not at all for short
      ones. Results do not depend on it.
    - ``safety``, ``factormin``, ``factormax``: the controller's constants (diffrax defaults).
    """

    solver: str = eqx.field(default="tsit5", static=True)
    rtol: float = eqx.field(default=1e-8, static=True)
    atol: float = eqx.field(default=1e-10, static=True)
    max_steps_per_cycle: int = eqx.field(default=20000, static=True)
    bound: float = eqx.field(default=1e3, static=True)
    backend: str = eqx.field(default="fused", static=True)
    chunk_size: int | None = eqx.field(default=None, static=True)
    safety: float = eqx.field(default=0.9, static=True)
    factormin: float = eqx.field(default=0.2, static=True)
    factormax: float = eqx.field(default=10.0, static=True)
    devices: int | None = eqx.field(default=None, static=True)
    compaction: int | None = eqx.field(default=None, static=True)
    bounded: int | None = eqx.field(default=None, static=True)

    def __check_init__(self):
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown solver {self.solver!r}: choose one of {', '.join(SOLVERS)}")
        if self.backend not in BACKENDS:
            raise ValueError(f"unknown backend {self.backend!r}: choose one of {BACKENDS}")
        for name in ("rtol", "atol", "bound"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        if not (isinstance(self.max_steps_per_cycle, int) and self.max_steps_per_cycle > 0):
            raise ValueError(
                f"max_steps_per_cycle must be a positive integer, got {self.max_steps_per_cycle!r}"
            )
        if self.chunk_size is not None and not (
            isinstance(self.chunk_size, int) and self.chunk_size > 0
        ):
            raise ValueError(f"chunk_size must be a positive integer, got {self.chunk_size!r}")
        if self.compaction is not None and (
            isinstance(self.compaction, bool)
            or not (isinstance(self.compaction, int) and self.compaction >= 0)
        ):
            raise ValueError(
                f"compaction must be None or a non-negative integer, got {self.compaction!r}"
            )
        if self.devices is not None and (
            isinstance(self.devices, bool) or not isinstance(self.devices, int) or self.devices < 1
        ):
            raise ValueError(f"devices must be a positive integer or None, got {self.devices!r}")
        if self.bounded is not None and (
            isinstance(self.bounded, bool) or not isinstance(self.bounded, int) or self.bounded < 1
        ):
            raise ValueError(f"bounded must be a positive integer or None, got {self.bounded!r}")


class Trajectory(eqx.Module):
    """The result of :func:`simulate`, for a batch of shape ``batch``.

    - ``section``: ``(*batch, K, n)``, the state at ``tau = 2 pi (T + k)``, ``k = 0..K-1``,
      after ``T`` transient cycles: the stroboscopic Poincare section of the seed paper;
    - ``samples``: ``(*batch, K, S, n)`` the state at ``S`` equally spaced points of each
      recorded cycle (``samples[..., k, 0, :] == section[..., k, :]``), or ``None``;
    - ``final_state``: ``(*batch, n)`` at ``tau = 2 pi (T + K)``;
    - ``status``: ``(*batch,)`` a :class:`Status` code per lane;
    - ``num_steps``, ``num_rejected``: ``(*batch,)`` accepted and rejected steps per lane;
    - ``cycle_steps``: ``(*batch, K)`` steps (accepted + rejected) taken in each recorded
      cycle, or ``None`` (:func:`lockstep_efficiency` gives the efficiency that a per-cycle
      lockstep would have had);
    - ``lane_steps``: ``(*batch,)`` the lane-steps the fused loop executed for each rotor's
      lane (the iterations of every compaction stage it was in: a lane whose rotor is done
      waits, masked, until its stage ends), NaN for the ``diffeqsolve`` backend, or
      ``None``; ``efficiency`` is the useful share of them.

    Points after a lane failed are NaN; its ``status`` says why.
    """

    section: Float[Array, "*batch K n"]
    samples: Float[Array, "*batch K S n"] | None
    final_state: Float[Array, "*batch n"]
    status: Int[Array, "*batch"]
    num_steps: Int[Array, "*batch"]
    num_rejected: Int[Array, "*batch"]
    transient_cycles: int = eqx.field(static=True)
    samples_per_cycle: int = eqx.field(static=True)
    cycle_steps: Int[Array, "*batch K"] | None = None
    lane_steps: Float[Array, "*batch"] | None = None

    @property
    def tau(self) -> np.ndarray:
        """The ``tau`` of each section point."""
        k = np.arange(self.section.shape[-2])
        return TWO_PI * (self.transient_cycles + k)

    @property
    def sample_tau(self) -> np.ndarray:
        """The ``tau`` of each sample, ``(K, S)``."""
        s = max(self.samples_per_cycle, 1)
        return self.tau[:, None] + TWO_PI * np.arange(s)[None, :] / s

    @property
    def efficiency(self) -> float:
        """Useful / executed lane-steps of the run (1.0: no lane ever waited), from
        ``lane_steps``; NaN when unknown (the ``diffeqsolve`` backend)."""
        if self.lane_steps is None:
            return float("nan")
        useful = np.sum(np.asarray(self.num_steps) + np.asarray(self.num_rejected))
        return float(useful / np.sum(np.asarray(self.lane_steps)))

    @property
    def ok(self) -> Array:
        """Boolean mask of the lanes that finished without failure."""
        return self.status == Status.ok


# ---------------------------------------------------------------------------------------------
# One lane: adaptive stepping between fixed landing points.
# ---------------------------------------------------------------------------------------------


class _Lane(eqx.Module):
    t: Array
    y: Array
    f: Array  # the vector field at (t, y) (first-same-as-last)
    h: Array  # proposed next step
    n_acc: Array
    n_rej: Array
    status: Array


class _Tableau(eqx.Module):
    """A diffrax Butcher tableau as plain numbers, so the stages unroll at trace time."""

    c: tuple = eqx.field(static=True)
    a: tuple = eqx.field(static=True)
    b: tuple = eqx.field(static=True)
    e: tuple = eqx.field(static=True)
    fsal: bool = eqx.field(static=True)
    order: int = eqx.field(static=True)


def _tableau(name: str) -> _Tableau:
    solver = SOLVERS[name]()
    tab = solver.tableau
    order = solver.error_order(diffrax.ODETerm(lambda t, y, a: y))
    return _Tableau(
        c=tuple(float(x) for x in tab.c),
        a=tuple(tuple(float(x) for x in row) for row in tab.a_lower),
        b=tuple(float(x) for x in tab.b_sol),
        e=tuple(float(x) for x in tab.b_error),
        fsal=bool(tab.fsal),
        order=int(order),
    )


def _combo(y, h, coeffs, ks):
    acc = None
    for c, k in zip(coeffs, ks, strict=False):
        if c != 0.0:
            acc = c * k if acc is None else acc + c * k
    return y if acc is None else y + h * acc


def _rk_step(field, args, tab: _Tableau, t, y, f0, h):
    """One explicit Runge-Kutta step: the solution, its error estimate and f at the end."""
    ks = [f0]
    for ci, ai in zip(tab.c, tab.a, strict=True):
        ks.append(field(t + ci * h, _combo(y, h, ai, ks), args))
    y1 = _combo(y, h, tab.b, ks)
    err = _combo(jnp.zeros_like(y), h, tab.e, ks)
    f1 = ks[-1] if tab.fsal else field(t + h, y1, args)
    return y1, err, f1


def _rms(x):
    """RMS over the state axis (axis 0: one lane ``(n,)`` or lanes last ``(n, B)``)."""
    return jnp.sqrt(jnp.mean(x * x, axis=0))


def _initial_step(field, args, t0, y0, f0, order, cfg: Integrator):
    """Hairer's starting step, as diffrax's ``PIDController`` chooses it."""
    scale = cfg.atol + jnp.abs(y0) * cfg.rtol
    d0 = _rms(y0 / scale)
    d1 = _rms(f0 / scale)
    small = (d0 < 1e-5) | (d1 < 1e-5)
    h0 = jnp.where(small, 1e-6, 0.01 * d0 / jnp.where(small, 1.0, d1))
    f1 = field(t0 + h0, y0 + h0 * f0, args)
    d2 = _rms((f1 - f0) / scale) / h0
    max_d = jnp.maximum(d1, d2)
    h1 = jnp.where(
        max_d <= 1e-15,
        jnp.maximum(1e-6, h0 * 1e-3),
        (0.01 / jnp.maximum(max_d, 1e-300)) ** (1.0 / order),
    )
    return jnp.minimum(100 * h0, h1)


def init_lane(field, args, t0, y0, cfg: Integrator) -> _Lane:
    tab = _tableau(cfg.solver)
    y0 = jnp.asarray(y0, float)
    f0 = field(t0, y0, args)
    finite = jnp.all(jnp.isfinite(y0)) & jnp.all(jnp.isfinite(f0))
    h = _initial_step(field, args, t0, y0, f0, tab.order, cfg)
    zero = jnp.zeros((), jnp.int64 if jax.config.jax_enable_x64 else jnp.int32)
    status = jnp.where(finite, Status.ok, Status.nonfinite).astype(zero.dtype)
    status = jnp.where(jnp.max(jnp.abs(y0[: cfg.bounded])) > cfg.bound, Status.unbounded, status)
    return _Lane(
        t=jnp.asarray(t0, float),
        y=y0,
        f=f0,
        h=jnp.where(finite, h, 1.0),
        n_acc=zero,
        n_rej=zero,
        status=status.astype(zero.dtype),
    )


def _step_lanes(field, args, tab: _Tableau, cfg: Integrator, lane: _Lane, t_end, budget):
    """One attempted step of every lane towards its ``t_end`` (lanes last: ``y`` is ``(n, B)``).

    Returns the stepped lane (for every lane, active or not: the caller masks), the new
    budget and whether the step was accepted and landed on ``t_end``.
    """
    expo = -1.0 / tab.order
    clipped = lane.t + lane.h >= t_end
    h = jnp.where(clipped, t_end - lane.t, lane.h)
    y1, err, f1 = _rk_step(field, args, tab, lane.t, lane.y, lane.f, h)
    scale = cfg.atol + cfg.rtol * jnp.maximum(jnp.abs(lane.y), jnp.abs(y1))
    e = _rms(err / scale)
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
    new = _Lane(
        t=jnp.where(accept, t_new, lane.t),
        y=jnp.where(accept, y1, lane.y),
        f=jnp.where(accept, f1, lane.f),
        h=h_next,
        n_acc=lane.n_acc + accept,
        n_rej=lane.n_rej + (~accept),
        status=status.astype(lane.status.dtype),
    )
    return new, budget, landed


def _advance_diffeqsolve(field, args, lane: _Lane, t_end, budget, cfg: Integrator):
    """Reference path: ``diffrax.diffeqsolve`` from ``lane.t`` to ``t_end`` (one lane)."""
    solver = SOLVERS[cfg.solver]()
    controller = diffrax.PIDController(
        rtol=cfg.rtol,
        atol=cfg.atol,
        safety=cfg.safety,
        factormin=cfg.factormin,
        factormax=cfg.factormax,
    )
    ok = lane.status == Status.ok
    # A frozen lane integrates over a zero-length interval (diffrax handles t0 == t1).
    t1 = jnp.where(ok, t_end, lane.t)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(lambda t, y, a: field(t, y, a)),
        solver,
        t0=lane.t,
        t1=t1,
        dt0=None,
        y0=lane.y,
        args=args,
        stepsize_controller=controller,
        saveat=diffrax.SaveAt(t1=True),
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
    new = _Lane(
        t=jnp.where(good, t_end, lane.t),
        y=jnp.where(good, y1, lane.y),
        f=lane.f,
        h=lane.h,
        n_acc=lane.n_acc + jnp.where(ok, n_acc, 0),
        n_rej=lane.n_rej + jnp.where(ok, n_rej, 0),
        status=status,
    )
    return new, budget - n_acc - n_rej


#: Per-cycle hook: ``observe(k, y_end, state) -> (y_end, state, output)``, called at the end
#: of cycle ``k`` (a traced integer), e.g. to re-orthonormalise tangent vectors. It is written
#: for one lane; the engine vectorises it.
Observer = Callable[[Array, Array, Any], tuple[Array, Any, Any]]


def _where_lanes(mask, new, old):
    """``where(mask, new, old)`` leaf by leaf for lanes-first pytrees, ``mask`` ``(B,)``."""

    def pick(a, b):
        m = mask.reshape(mask.shape + (1,) * (jnp.ndim(a) - 1))
        return jnp.where(m, a, b)

    return jax.tree_util.tree_map(pick, new, old)


#: ``Integrator(compaction=None)`` compacts a run of at least this many lanes x cycles (per
#: device): below it, the compile time of the extra loop copies outweighs what they save.
AUTO_COMPACTION_LANE_CYCLES = 2**17

#: The narrowest compaction stage: below this a loop iteration's fixed cost dominates, and
#: every stage is one more copy of the loop to compile. (XLA compiles an 8-lane batch to code
#: whose results differ in the last bits from wider ones, seen in the tangent runs; from 16
#: lanes up they are bitwise equal, so compaction never changes a result.)
MIN_STAGE = 16


def _stage_sizes(lanes: int, levels: int) -> list[int]:
    """Batch sizes of the fused loop's stages: ``lanes``, then halved (rounded up to a
    multiple of :data:`LANE_ALIGN`) at most ``levels`` times, while that still shrinks it
    and stays at least :data:`MIN_STAGE` lanes wide."""
    sizes = [lanes]
    for _ in range(levels):
        half = -(-sizes[-1] // 2)
        half = max(-(-half // LANE_ALIGN) * LANE_ALIGN, MIN_STAGE)
        if half >= sizes[-1]:
            break
        sizes.append(half)
    return sizes


def _take_lanes(tree, idx):
    """Lanes ``idx`` of a lanes-first pytree (all of them when ``idx`` is ``None``)."""
    return tree if idx is None else jax.tree_util.tree_map(lambda x: x[idx], tree)


def _put_lanes(tree, idx, part):
    """``tree`` with lanes ``idx`` replaced by ``part`` (lanes-first pytrees)."""
    if idx is None:
        return part
    return jax.tree_util.tree_map(lambda x, v: x.at[idx].set(v), tree, part)


def _run_fused(
    field, args, lane, k0, n_cycles, record_from, samples_per_cycle, cfg, observe, obs, project,
    save, count_steps,
):  # fmt: skip
    """The fused core: one adaptive loop over steps for a batch of lanes (lanes last), run in
    compaction stages.

    Every lane carries its own cycle ``k`` and sub-interval ``j``: a lane that lands on its
    point ``tau = 2 pi (k + (j + 1) / S)`` records it (a masked in-place scatter into the
    output buffers), applies ``observe`` when it completes a cycle, and goes straight on, so
    lanes wait for each other only at the very end of the run (no per-cycle lockstep).

    Compaction: the loop runs in stages of shrinking batch (:func:`_stage_sizes`,
    ``cfg.compaction`` halvings). A stage ends when its running lanes fit in the next one;
    they are then gathered (with their parameters and observer state) into the smaller
    batch, the finished ones stay behind, and the output buffers are addressed by each
    lane's original row. So the rotors that finish early stop costing lane-steps, and the
    costliest rotors run on a narrow batch.
    """
    tab = _tableau(cfg.solver)
    # traced once per program, not once per stage of every step (XLA inlines the call)
    fb = jax.jit(jax.vmap(field, in_axes=(0, 1, 0), out_axes=1))
    B = lane.t.shape[0]
    S = max(samples_per_cycle, 1)
    K = n_cycles - record_from
    k_end, k_rec = k0 + n_cycles, k0 + record_from
    itype = lane.n_acc.dtype
    proj = jax.vmap(project, in_axes=1, out_axes=0)
    has_obs = observe is not None
    if has_obs:
        vobs = jax.vmap(observe, in_axes=(0, 1, 0), out_axes=(1, 0, 0))
        out_shape = jax.eval_shape(vobs, jnp.zeros(B, itype), lane.y, obs)[2]
    bufs = {}
    if save:
        m_shape = jax.eval_shape(proj, lane.y)
        bufs["samples"] = jnp.full((B, K, S, *m_shape.shape[1:]), jnp.nan, m_shape.dtype)
        if has_obs:
            bufs["observed"] = jax.tree_util.tree_map(
                lambda s: jnp.zeros((B, K, *s.shape[1:]), s.dtype), out_shape
            )
        if count_steps:
            bufs["steps"] = jnp.zeros((B, K), itype)

    def slot(cycle, write):
        inside = write & (cycle >= k_rec) & (cycle < k_end)
        return jnp.where(inside, cycle - k_rec, K)  # K is out of range: the write is dropped

    def record_sample(bufs, rows, y, status, cycle, j, write):
        if save:
            s = slot(cycle, write & (status == Status.ok))
            bufs = dict(bufs, samples=bufs["samples"].at[rows, s, j].set(proj(y), mode="drop"))
        return bufs

    def running(lane, k):
        return (lane.status == Status.ok) & (k < k_end)

    def stage(lane, obs, k, j, budget, start, bufs, args, rows, fits):
        """Step the lanes (one stage's batch) until at most ``fits`` of them still run."""
        size = lane.t.shape[0]
        if has_obs:
            zeros_out = jax.tree_util.tree_map(
                lambda s: jnp.zeros((size, *s.shape[1:]), s.dtype), out_shape
            )

        n = lane.y.shape[0]

        def pack(lane, k, j, budget, start, it):
            floats = jnp.concatenate([lane.t[None], lane.h[None], lane.y, lane.f])
            ints = jnp.stack([lane.n_acc, lane.n_rej, lane.status, k, j, budget, start, it])
            return floats, ints

        def unpack(floats, ints):
            lane = _Lane(
                t=floats[0], h=floats[1], y=floats[2 : 2 + n], f=floats[2 + n :],
                n_acc=ints[0], n_rej=ints[1], status=ints[2],
            )  # fmt: skip
            return lane, ints[3], ints[4], ints[5], ints[6], ints[7]

        def more(lane, k):
            return jnp.sum(running(lane, k)) > fits

        def cond(c):
            return c[-1]  # computed by the body: one kernel less per iteration

        def body(c):
            floats, ints, obs, bufs, _ = c
            lane, k, j, budget, start, it = unpack(floats, ints)
            active = running(lane, k)
            sub = jnp.where(k >= k_rec, S, 1)
            t_end = TWO_PI * ((k * sub + j + 1) / sub)
            new, budget, landed = _step_lanes(fb, args, tab, cfg, lane, t_end, budget)
            lane = jax.tree_util.tree_map(lambda a, b: jnp.where(active, a, b), new, lane)
            arrive = active & landed & (lane.status == Status.ok)
            last = j + 1 >= sub
            done = arrive & last
            steps = lane.n_acc + lane.n_rej
            j_next = jnp.where(arrive, jnp.where(last, 0, j + 1), j)
            k_next = jnp.where(done, k + 1, k)

            def land(y, f, obs, bufs):
                """The lanes that arrived on a landing point: observe, record."""
                out = None
                if has_obs:

                    def apply(y, f, obs):
                        y_o, obs_o, out = vobs(k, y, obs)
                        y_o = jnp.where(done, y_o, y)
                        f_o = jnp.where(done, fb(lane.t, y_o, args), f)
                        return y_o, f_o, _where_lanes(done, obs_o, obs), out

                    if S > 1:  # some arrivals are inside a cycle: observe only at its end

                        def skip(y, f, obs):
                            return y, f, obs, zeros_out

                        y, f, obs, out = jax.lax.cond(jnp.any(done), apply, skip, y, f, obs)
                    else:
                        y, f, obs, out = apply(y, f, obs)
                if save:
                    s = slot(k, done)
                    if has_obs:
                        bufs = dict(
                            bufs,
                            observed=jax.tree_util.tree_map(
                                lambda b, o: b.at[rows, s].set(o, mode="drop"),
                                bufs["observed"],
                                out,
                            ),
                        )
                    if count_steps:
                        bufs = dict(
                            bufs, steps=bufs["steps"].at[rows, s].set(steps - start, mode="drop")
                        )
                    bufs = record_sample(bufs, rows, y, lane.status, k_next, j_next, arrive)
                return y, f, obs, bufs

            # Most iterations land no lane: skip the observer and the scatters then.
            y, f, obs, bufs = jax.lax.cond(
                jnp.any(arrive), land, lambda *c: c, lane.y, lane.f, obs, bufs
            )
            lane = eqx.tree_at(lambda s: (s.y, s.f), lane, (y, f))
            j, k = j_next, k_next
            budget = jnp.where(done, cfg.max_steps_per_cycle, budget)
            start = jnp.where(done, steps, start)
            return (*pack(lane, k, j, budget, start, it + 1), obs, bufs, more(lane, k))

        it = jnp.zeros(size, itype)  # the iterations this stage ran (the same for every lane)
        carry = (*pack(lane, k, j, budget, start, it), obs, bufs, more(lane, k))
        floats, ints, obs, bufs, _ = jax.lax.while_loop(cond, body, carry)
        lane, k, j, budget, start, it = unpack(floats, ints)
        return lane, obs, k, j, budget, start, bufs, it

    k = jnp.full(B, k0, itype)
    j = jnp.zeros(B, itype)
    budget = jnp.full(B, cfg.max_steps_per_cycle, itype)
    start = lane.n_acc + lane.n_rej
    bufs = record_sample(bufs, jnp.arange(B), lane.y, lane.status, k, j, jnp.ones(B, bool))
    # Between stages the whole batch is kept lanes first; a stage runs on lanes ``idx``.
    full = (_lanes_first(lane), obs, k, j, budget, start)
    executed = jnp.zeros(B, float)
    levels = cfg.compaction
    if levels is None:
        levels = 3 if B * n_cycles >= AUTO_COMPACTION_LANE_CYCLES else 0
    sizes = _stage_sizes(B, levels)
    for i, size in enumerate(sizes):
        fits = sizes[i + 1] if i + 1 < len(sizes) else 0
        if i == 0:
            idx, rows = None, jnp.arange(B)
        else:  # the running lanes first, in their order; finished ones fill the rest
            idx = jnp.argsort(~running(full[0], full[2]), stable=True)[:size]
            rows = idx
        ln, ob, kk, jj, bb, st = _take_lanes(full, idx)
        ln, ob, kk, jj, bb, st, bufs, iterations = stage(
            _lanes_first(ln), ob, kk, jj, bb, st, bufs, _take_lanes(args, idx), rows, fits
        )
        full = _put_lanes(full, idx, (_lanes_first(ln), ob, kk, jj, bb, st))
        executed = executed.at[rows].add(iterations.astype(float))  # per lane
    lane, obs = _lanes_first(full[0]), full[1]
    if not save:
        return lane, obs, None
    return lane, obs, (bufs["samples"], bufs.get("observed"), bufs.get("steps"), executed)


def _scan_cycles(field, args, lane, k0, n_cycles, samples_per_cycle, cfg, observe, obs, project):
    """One lane, cycle by cycle through ``diffrax.diffeqsolve`` (the reference backend)."""
    sub = max(samples_per_cycle, 1)
    nan = jnp.full_like(project(lane.y), jnp.nan)

    def one_cycle(carry, i):
        lane, obs = carry
        k = k0 + i
        before = lane.n_acc + lane.n_rej

        def one_interval(inner, j):
            lane, budget = inner
            start = jnp.where(lane.status == Status.ok, project(lane.y), nan)
            t_end = TWO_PI * ((k * sub + j + 1) / sub)
            lane, budget = _advance_diffeqsolve(field, args, lane, t_end, budget, cfg)
            return (lane, budget), start

        budget0 = jnp.asarray(cfg.max_steps_per_cycle)
        (lane, _), starts = jax.lax.scan(one_interval, (lane, budget0), jnp.arange(sub))
        out = None
        if observe is not None:
            y, obs, out = observe(k, lane.y, obs)
            lane = eqx.tree_at(lambda s: (s.y, s.f), lane, (y, field(lane.t, y, args)))
        return (lane, obs), (starts, out, lane.n_acc + lane.n_rej - before)

    (lane, obs), outputs = jax.lax.scan(one_cycle, (lane, obs), jnp.arange(n_cycles))
    return lane, obs, outputs


def _lanes_first(lane: _Lane) -> _Lane:
    return eqx.tree_at(lambda s: (s.y, s.f), lane, (lane.y.T, lane.f.T))


def init_lanes(field, args, y0, cfg: Integrator) -> _Lane:
    """init_lanes(field, args, y0, cfg)

    The starting lanes of a batch, at ``tau = 0``: ``args`` lanes first, ``y0`` ``(B, n)``;
    the returned lanes are lanes last (``y``, ``f`` of shape ``(n, B)``), as
    :func:`run_lanes` takes them.
    """
    lane = jax.vmap(lambda a, y: init_lane(field, a, 0.0, y, cfg))(args, y0)
    return _lanes_first(lane)  # the transpose is its own inverse


def run_lanes(
    field,
    args,
    lane: _Lane,
    k0: int,
    n_cycles: int,
    samples_per_cycle: int,
    cfg: Integrator,
    observe: Observer | None = None,
    obs_state=None,
    *,
    record_from: int = 0,
    save: bool = True,
    project: Callable | None = None,
    count_steps: bool = False,
):
    """run_lanes(field, args, lane, k0, n_cycles, samples_per_cycle, cfg, observe=None,
    obs_state=None, *, record_from=0, save=True, project=None, count_steps=False)

    Integrate a batch of lanes over cycles ``k0 .. k0 + n_cycles - 1``, recording the last
    ``K = n_cycles - record_from`` of them. ``lane`` is lanes last (from :func:`init_lanes`);
    ``args`` and ``obs_state`` are lanes first. Returns ``(lane, obs_state, outputs)``; when
    ``save``, ``outputs = (samples, observed, steps, executed)``: ``samples``
    ``(B, K, max(S, 1), m)`` is ``project(state)`` (default: the whole state) at the start
    of each recorded cycle and at the ``S`` equally spaced points inside it
    (``S = samples_per_cycle``, which applies to the recorded cycles only); ``observed``
    ``(B, K, ...)`` what ``observe`` returned at the end of each recorded cycle (``None``
    without ``observe``); ``steps`` ``(B, K)`` the steps (accepted + rejected) of each
    recorded cycle when ``count_steps``, else ``None``; ``executed`` ``(B,)`` the lane-steps
    the fused loop ran for each lane (``None`` for the
    ``diffeqsolve`` backend). Entries after a lane failed are NaN (samples) or zero.
    """
    project = (lambda y: y) if project is None else project
    if cfg.backend == "fused":
        return _run_fused(
            field, args, lane, k0, n_cycles, record_from, samples_per_cycle, cfg, observe,
            obs_state, project, save, count_steps,
        )  # fmt: skip

    def one(a, ln, obs):
        ln, obs, _ = _scan_cycles(field, a, ln, k0, record_from, 0, cfg, observe, obs, project)
        return _scan_cycles(
            field, a, ln, k0 + record_from, n_cycles - record_from, samples_per_cycle, cfg,
            observe, obs, project,
        )  # fmt: skip

    lane, obs_state, (samples, observed, steps) = jax.vmap(one)(args, _lanes_first(lane), obs_state)
    lane = _lanes_first(lane)
    if not save:
        return lane, obs_state, None
    return lane, obs_state, (samples, observed, steps if count_steps else None, None)


def run_cycles(
    field,
    args,
    lane: _Lane,
    k0: int,
    n_cycles: int,
    samples_per_cycle: int,
    cfg: Integrator,
    observe: Observer | None = None,
    obs_state=None,
    save: bool = True,
    project: Callable | None = None,
    count_steps: bool = False,
):
    """run_cycles(field, args, lane, k0, n_cycles, samples_per_cycle, cfg, observe=None,
    obs_state=None, save=True, project=None, count_steps=False)

    Integrate one lane (from :func:`init_lane`) over cycles ``k0 .. k0 + n_cycles - 1``:
    :func:`run_lanes` on a batch of one (traceable, vmappable, forward-differentiable).
    Returns ``(lane, obs_state, outputs)``; when ``save``, ``outputs = (samples, observed)``
    stacked over cycles, with ``samples`` of shape ``(n_cycles, max(S, 1), m)``:
    ``project(state)`` (default: the whole state) at the start of each cycle and at the ``S``
    equally spaced points inside it; ``observed`` is what ``observe`` returned at the end of
    each cycle. With ``count_steps`` (and ``save``), ``outputs = (samples, observed, steps)``
    where ``steps`` ``(n_cycles,)`` counts the steps (accepted + rejected) of each cycle.
    """
    expand = lambda tree: jax.tree_util.tree_map(lambda x: jnp.asarray(x)[None], tree)
    squeeze = lambda tree: jax.tree_util.tree_map(lambda x: x[0], tree)
    lanes = _lanes_first(expand(lane))
    lanes, obs_state, outputs = run_lanes(
        field, expand(args), lanes, k0, n_cycles, samples_per_cycle, cfg, observe,
        expand(obs_state), save=save, project=project, count_steps=count_steps,
    )  # fmt: skip
    lane = squeeze(_lanes_first(lanes))
    obs_state = squeeze(obs_state)
    if not save:
        return lane, obs_state, None
    samples, observed, steps = squeeze(outputs[:3])
    return lane, obs_state, (samples, observed, steps) if count_steps else (samples, observed)


# ---------------------------------------------------------------------------------------------
# The batched entry point.
# ---------------------------------------------------------------------------------------------


def _simulate_lanes(field, params, y0, transient, record, samples_per_cycle, cfg):
    lane = init_lanes(field, params, y0, cfg)
    lane, _, (samples, _, steps, executed) = run_lanes(
        field, params, lane, 0, transient + record, samples_per_cycle, cfg,
        record_from=transient, count_steps=True,
    )  # fmt: skip
    final = jnp.where(lane.status == Status.ok, lane.y, jnp.nan).T
    executed = lane_steps(executed, y0.shape[0])
    return samples, final, lane.status, lane.n_acc, lane.n_rej, steps, executed


def lane_steps(executed, lanes: int):
    """The lane-steps the fused loop executed for each of its ``lanes`` (``executed``, from
    :func:`run_lanes`: the iterations of every stage the rotor's lane was in, masked once
    its rotor is done); NaN for the ``diffeqsolve`` backend (``executed`` is ``None``)."""
    if executed is None:
        return jnp.full(lanes, jnp.nan)
    return jnp.asarray(executed, float)


@eqx.filter_jit
def _simulate_chunk(field, params, y0, transient, record, samples_per_cycle, cfg, mesh=None):
    lanes_fn = lambda p, y: _simulate_lanes(field, p, y, transient, record, samples_per_cycle, cfg)
    return shard_lanes(lanes_fn, mesh)(params, y0)


def flatten_batch(params: Params, y0, n_state: int):
    """Broadcast params and initial states together and flatten to lanes."""
    y0 = jnp.asarray(y0, float)
    if y0.ndim == 0 or y0.shape[-1] != n_state:
        raise ValueError(
            f"y0 must have a last axis of length {n_state} (the state), got shape {tuple(y0.shape)}"
        )
    try:
        batch = jnp.broadcast_shapes(params.batch_shape, y0.shape[:-1])
    except ValueError as err:
        raise ValueError(
            f"params (batch shape {params.batch_shape}) and y0 (batch shape "
            f"{y0.shape[:-1]}) do not broadcast together"
        ) from err
    n = int(np.prod(batch)) if batch else 1
    flat_p = jax.tree_util.tree_map(lambda x: x.reshape(n), params.broadcast(batch))
    flat_y = jnp.broadcast_to(y0, (*batch, n_state)).reshape(n, n_state)
    return batch, flat_p, flat_y


def state_size(field, params: Params, y0) -> int:
    from .._model import MODELS

    y0 = jnp.asarray(y0, float)
    builtin = any(field is f for f in MODELS.values())
    n = 4 if builtin or y0.ndim == 0 else y0.shape[-1]
    if y0.ndim == 0 or y0.shape[-1] != n:
        raise ValueError(
            f"y0 must have a last axis of length {n} (the state), got shape {tuple(y0.shape)}"
        )
    p0 = jax.tree_util.tree_map(lambda x: jnp.asarray(x, float).reshape(-1)[0], params.broadcast())
    try:
        out = jax.eval_shape(field, jnp.zeros(()), jnp.zeros(n), p0)
    except Exception as err:  # a user field that cannot be traced
        raise ValueError(
            f"the vector field could not be evaluated on a state of size {n}: {err}"
        ) from err
    if getattr(out, "shape", None) != (n,):
        raise ValueError(
            f"the vector field must return a state of shape ({n},), "
            f"got {getattr(out, 'shape', out)}"
        )
    return n


#: Lanes per device are padded to a multiple of this, so that every lane runs through the
#: same vectorised machine code whatever the batch or device count (bitwise-equal results).
LANE_ALIGN = 8


def chunk_lanes(n: int, chunk_size: int | None, multiple: int = 1) -> int:
    """chunk_lanes(n, chunk_size, multiple=1)

    The lanes per compiled call for ``n`` lanes: about ``chunk_size or 8192``, the chunks
    balanced (10000 lanes run as two chunks of 5000, not 8192 + 1808 padded to 8192), split
    over ``multiple`` devices with each device's share padded to a multiple of
    :data:`LANE_ALIGN` (a single lane stays a single lane, on one device).
    """
    if n <= 1:
        return 1
    size = min(n, chunk_size or 8192)
    n_chunks = -(-n // size)
    size = -(-n // n_chunks)
    share = -(-size // multiple)
    return -(-share // LANE_ALIGN) * LANE_ALIGN * multiple


def _chunk_layout(start: int, stop: int, size: int, ndev: int):
    """Lane indices of one chunk (lanes ``start .. stop - 1`` in ``size`` slots, ``ndev``
    equal device shares) and the mask of its padding slots: the real lanes are spread evenly
    over the shares, each share padded at its end (with copies of lane ``start``)."""
    share = size // ndev
    per = -(-(stop - start) // ndev)
    idx = np.full(size, start)
    pad = np.ones(size, bool)
    for d in range(ndev):
        lo, hi = start + d * per, min(start + (d + 1) * per, stop)
        if hi > lo:
            idx[d * share : d * share + hi - lo] = np.arange(lo, hi)
            pad[d * share : d * share + hi - lo] = False
    return idx, pad


def map_chunks(
    fn,
    flat_inputs,
    n: int,
    chunk_size: int | None,
    progress=None,
    multiple: int = 1,
    devices=None,
    fill=None,
):
    """map_chunks(fn, flat_inputs, n, chunk_size, progress=None, multiple=1, devices=None,
    fill=None)

    Apply a compiled lane-batched ``fn`` to ``n`` lanes in equal chunks.

    The chunk size is :func:`chunk_lanes` (a multiple of ``multiple``, so that a chunk splits
    evenly over that many devices); the last chunk and every device's share are padded to
    it, so ``fn`` compiles once. Padding lanes are copies of lane 0, except for the inputs
    whose entry of ``fill`` (one per input, or ``None``) is a value: there they are that
    value (the engine pads initial states with NaN, so padding lanes are flagged at the start
    and cost no steps). With ``devices`` (a list of several local devices; ``multiple``
    becomes their number), each chunk is split evenly over them and every device's share runs
    in its own host thread, placed on that device: the devices (CPU cores as XLA host
    devices, or GPUs) then work concurrently, each on the same per-share program, so the
    results are identical to one device. ``progress(k)`` is called with the number of lanes
    finished after each chunk. Returns the outputs concatenated over lanes, as numpy arrays.
    """
    devices = list(devices) if devices is not None and len(devices) > 1 else None
    if devices is not None:
        multiple = len(devices)
        pool = concurrent.futures.ThreadPoolExecutor(len(devices))
    size = chunk_lanes(n, chunk_size, multiple)
    ndev = len(devices) if devices is not None else 1
    share = size // ndev
    outs = []
    for start in range(0, n, size):
        stop = min(start + size, n)
        idx, pad = _chunk_layout(start, stop, size, ndev)
        chunk = []
        for i, inputs in enumerate(flat_inputs):
            part = jax.tree_util.tree_map(lambda x, idx=idx: np.asarray(x)[idx], inputs)
            value = fill[i] if fill is not None else None
            if value is not None:
                part = np.where(pad.reshape(-1, *[1] * (part.ndim - 1)), value, part)
            chunk.append(part)
        if devices is None:
            out = jax.tree_util.tree_map(np.asarray, fn(*chunk))
        else:

            def run(d, chunk=chunk):
                part = jax.tree_util.tree_map(
                    lambda x: jax.device_put(x[d * share : (d + 1) * share], devices[d]), chunk
                )
                return jax.tree_util.tree_map(np.asarray, fn(*part))

            parts = list(pool.map(run, range(ndev)))
            out = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs, axis=0), *parts)
        outs.append(jax.tree_util.tree_map(lambda x, pad=pad: x[~pad], out))
        if progress is not None:
            progress(stop - start)
    if devices is not None:
        pool.shutdown()
    return jax.tree_util.tree_map(lambda *xs: np.concatenate(xs, axis=0), *outs)


def check_cycles(transient_cycles, record_cycles, samples_per_cycle):
    from .._io import MAX_CYCLES, check_count

    check_count("transient_cycles", transient_cycles, 0, MAX_CYCLES)
    check_count("record_cycles", record_cycles, 1, MAX_CYCLES)
    check_count("samples_per_cycle", samples_per_cycle, 0)
    if int(transient_cycles) + int(record_cycles) > MAX_CYCLES:
        raise ValueError(
            f"transient_cycles + record_cycles must be at most {MAX_CYCLES:.3g}, got "
            f"{int(transient_cycles) + int(record_cycles)}"
        )


def batch_lanes(params: Params, y0) -> int:
    """The number of lanes ``params`` and ``y0`` broadcast to (0 when they do not: the caller's
    own broadcasting then names the problem), without materialising them."""
    try:
        shape = np.broadcast_shapes(tuple(params.batch_shape), tuple(np.shape(y0)[:-1]))
    except ValueError:
        return 0
    return int(np.prod(shape, dtype=float)) if shape else 1


def check_output_memory(num_lanes: int, record_cycles: int, samples_per_cycle: int, n: int):
    """Refuse (before any work) a run whose recorded output would not fit in memory: the
    section ``(lanes, K, n)`` and the samples ``(lanes, K, S, n)`` (float64)."""
    from .._io import check_memory

    per_lane = 8 * int(record_cycles) * n * (1 + int(samples_per_cycle))
    key = "samples_per_cycle" if samples_per_cycle > 1 else "record_cycles"
    check_memory(
        key,
        f"the recorded output of {num_lanes} rotors x {record_cycles} cycles"
        + (f" x {samples_per_cycle} samples" if samples_per_cycle else ""),
        float(num_lanes) * per_lane,
    )


def simulate(
    model: str | VectorField,
    params: Params,
    y0=None,
    *,
    transient_cycles: int = 0,
    record_cycles: int = 100,
    samples_per_cycle: int = 0,
    integrator: Integrator | None = None,
    progress=None,
) -> Trajectory:
    """simulate(model, params, y0=None, *, transient_cycles=0, record_cycles=100,
    samples_per_cycle=0, integrator=Integrator(), progress=None)

    Integrate a batch of rotors and return their stroboscopic sections.

    - ``model``: a model name (``"coupled"``, ``"exact"``, ``"uncoupled"``, ``"high_speed"``)
      or any vector field ``f(tau, state, params)``;
    - ``params``: :class:`Params` whose fields broadcast to the batch shape;
    - ``y0``: initial states ``(..., n)`` broadcasting against the params (default: rest);
    - ``transient_cycles``: cycles integrated and discarded; ``record_cycles``: cycles
      recorded; ``samples_per_cycle``: also record that many equally spaced states per cycle;
    - ``progress``: optional ``callable(lanes_done)`` called after each chunk.

    Returns a :class:`Trajectory` whose leading axes are the broadcast batch shape.
    Implements the numerical experiment of section 4 of the seed paper.
    """
    require_x64()
    cfg = Integrator() if integrator is None else integrator
    field = get_model(model)
    check_cycles(transient_cycles, record_cycles, samples_per_cycle)
    if y0 is None:
        y0 = jnp.zeros(4)
    n_state = state_size(field, params, y0)
    check_output_memory(batch_lanes(params, y0), record_cycles, samples_per_cycle, n_state)
    batch, flat_p, flat_y = flatten_batch(params, y0, n_state)
    n = flat_y.shape[0]
    mesh = lane_mesh(cfg.devices, n)
    fn = lambda p, y: _simulate_chunk(
        field, p, y, int(transient_cycles), int(record_cycles), int(samples_per_cycle), cfg
    )
    samples, final, status, n_acc, n_rej, steps, executed = map_chunks(
        fn, (flat_p, flat_y), n, cfg.chunk_size, progress, devices=mesh_devices(mesh),
        fill=(None, np.nan),
    )  # fmt: skip
    section = samples[:, :, 0, :]
    return Trajectory(
        section=jnp.asarray(section.reshape(*batch, *section.shape[1:])),
        samples=(
            jnp.asarray(samples.reshape(*batch, *samples.shape[1:])) if samples_per_cycle else None
        ),
        final_state=jnp.asarray(final.reshape(*batch, n_state)),
        status=jnp.asarray(status.reshape(batch)),
        num_steps=jnp.asarray(n_acc.reshape(batch)),
        num_rejected=jnp.asarray(n_rej.reshape(batch)),
        transient_cycles=int(transient_cycles),
        samples_per_cycle=int(samples_per_cycle),
        cycle_steps=jnp.asarray(steps.reshape(*batch, steps.shape[-1])),
        lane_steps=jnp.asarray(executed.reshape(batch)),
    )


def lockstep_efficiency(cycle_steps, chunk: int | None = None) -> float:
    """lockstep_efficiency(cycle_steps, chunk=None)

    Useful / executed lane-steps of a batched run: ``cycle_steps`` ``(lanes, K)`` (e.g.
    ``Trajectory.cycle_steps`` flattened) are the steps each lane needed per cycle; lanes run
    in lockstep groups of ``chunk`` (a chunk's share on one device; ``None``: all together),
    and within a cycle every lane of a group waits for the slowest. 1.0 means no waste.
    """
    s = np.asarray(cycle_steps).reshape(-1, np.shape(cycle_steps)[-1])
    size = s.shape[0] if chunk is None else int(chunk)
    if size < 1:
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    executed = 0
    for start in range(0, s.shape[0], size):
        group = s[start : start + size]
        executed += int(group.max(axis=0).sum()) * size
    return float(s.sum() / max(executed, 1))
