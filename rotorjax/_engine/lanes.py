"""Runs of lanes: the batch of lanes at ``tau = 0``, and the run of a batch (or of one lane)
over a range of cycles on the backend the integrator names.

These are the engine's inner entry points, for the analyses that drive the loop themselves
(Lyapunov exponents with their per-cycle QR observer, shooting through ``jax.jacfwd``, the
run-up): a run takes its lanes, the cycles to run, the :class:`Integrator`, a
:class:`Recording` (what to record) and optionally an :data:`Observer` with its state, and
gives :class:`LaneOutputs`. They are traceable: call them inside ``jax.jit``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .loop import run_fused
from .recording import LaneOutputs, Observer, Recording
from .reference import run_reference
from .settings import Integrator
from .step import Lane, batched_field, init_lane, lanes_first


def init_lanes(field, args, y0, cfg: Integrator) -> Lane:
    """The starting lanes of a batch, at ``tau = 0``.

    **Arguments:** the vector field ``field(tau, y, args)``, its ``args`` (lanes first),
    the initial states ``y0`` ``(B, n)`` and the :class:`Integrator` ``cfg``.

    **Returns:** the lanes, lanes last (``y``, ``f`` of shape ``(n, B)``), as
    :func:`run_lanes` takes them.
    """
    y0 = jnp.asarray(y0, float)
    return init_lane(batched_field(field), args, jnp.zeros(y0.shape[0]), y0.T, cfg)


def run_lanes(
    field,
    args,
    lane: Lane,
    k0: int,
    n_cycles: int,
    cfg: Integrator,
    *,
    recording: Recording | None = None,
    observe: Observer | None = None,
    obs_state=None,
) -> LaneOutputs:
    """Integrate a batch of lanes over cycles ``k0 .. k0 + n_cycles - 1``.

    **Arguments:**

    - ``field``, ``args``: the vector field ``field(tau, y, args)`` of one lane and its
      arguments, lanes first;
    - ``lane``: the lanes, lanes last (from :func:`init_lanes` or a previous run);
    - ``k0``, ``n_cycles``: the first cycle and how many to run;
    - ``cfg``: the :class:`Integrator` (its ``backend`` picks the fused loop or the
      ``diffeqsolve`` reference);
    - ``recording``: what to record, a :class:`Recording` (default: the start of each
      cycle, the whole state);
    - ``observe``, ``obs_state``: the per-cycle :data:`Observer` of one lane and its state,
      lanes first.

    **Returns:** :class:`LaneOutputs` (its arrays ``(B, K, ...)``, ``K = n_cycles -
    recording.record_from``).
    """
    rec = Recording() if recording is None else recording
    if cfg.backend == "fused":
        return run_fused(field, args, lane, k0, n_cycles, cfg, rec, observe, obs_state)
    return run_reference(field, args, lane, k0, n_cycles, cfg, rec, observe, obs_state)


def run_cycles(
    field,
    args,
    lane: Lane,
    k0: int,
    n_cycles: int,
    cfg: Integrator,
    *,
    recording: Recording | None = None,
    observe: Observer | None = None,
    obs_state=None,
) -> LaneOutputs:
    """Integrate one lane over cycles ``k0 .. k0 + n_cycles - 1``: :func:`run_lanes` on a
    batch of one (traceable, vmappable, forward-differentiable).

    **Arguments:** those of :func:`run_lanes`, for one lane: ``lane`` from
    :func:`rotorjax._engine.init_lane`, ``args`` and ``obs_state`` of that lane.

    **Returns:** :class:`LaneOutputs` of the lane, without its batch axis (``samples``
    ``(K, max(S, 1), m)``, ``observed`` ``(K, ...)``, ``steps`` ``(K,)``, ``executed``
    ``()``).
    """
    expand = lambda tree: jax.tree_util.tree_map(lambda x: jnp.asarray(x)[None], tree)
    squeeze = lambda tree: jax.tree_util.tree_map(lambda x: x[0], tree)
    lanes = lanes_first(expand(lane))
    out = run_lanes(
        field, expand(args), lanes, k0, n_cycles, cfg,
        recording=recording, observe=observe, obs_state=expand(obs_state),
    )  # fmt: skip
    lane = squeeze(lanes_first(out.lane))
    obs_state = squeeze(out.obs_state)
    samples, observed, steps = squeeze((out.samples, out.observed, out.steps))
    return LaneOutputs(lane, obs_state, samples, observed, steps, squeeze(out.executed))


def lane_steps(executed, lanes: int):
    """The lane-steps the fused loop executed for each of its ``lanes`` (``executed``, from
    :class:`LaneOutputs`: the iterations of every stage the rotor's lane was in, masked once
    its rotor is done); NaN for the ``diffeqsolve`` backend (``executed`` is ``None``)."""
    if executed is None:
        return jnp.full(lanes, jnp.nan)
    return jnp.asarray(executed, float)
