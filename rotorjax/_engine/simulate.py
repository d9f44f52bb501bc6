"""The batched entry point :func:`rotorjax.simulate`: a batch of rotors broadcast to lanes,
run chunk by chunk (and device by device) through one compiled program, and laid back out
as a :class:`Trajectory` of the batch shape.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from .._model import Params, VectorField, get_model
from .batch import batch_lanes, flatten_batch, state_size
from .chunks import check_output_memory, map_chunks
from .devices import lane_mesh, mesh_devices, shard_lanes, to_device
from .lanes import init_lanes, lane_steps, run_lanes
from .recording import Recording
from .segments import run_segments, segmentable
from .settings import Integrator, Status, check_cycles, require_x64
from .trajectory import Trajectory


class _ChunkOutputs(NamedTuple):
    """What one chunk of :func:`simulate` gives, lanes first."""

    samples: Array  # (B, K, max(S, 1), n)
    final: Array  # (B, n), NaN for a failed lane
    status: Array
    n_acc: Array
    n_rej: Array
    steps: Array  # (B, K)
    executed: Array  # (B,) lane-steps, NaN for the diffeqsolve backend


def _chunk_outputs(out, lane, lanes: int) -> _ChunkOutputs:
    """The :class:`_ChunkOutputs` of a run's :class:`LaneOutputs` and final ``lane``."""
    final = jnp.where(lane.status == Status.ok, lane.y, jnp.nan).T
    executed = lane_steps(out.executed, lanes)
    return _ChunkOutputs(
        out.samples, final, lane.status, lane.n_acc, lane.n_rej, out.steps, executed
    )


def _recording(samples_per_cycle: int, record_from: int) -> Recording:
    return Recording(samples_per_cycle=samples_per_cycle, record_from=record_from, count_steps=True)


def _simulate_lanes(field, params, y0, transient, record, samples_per_cycle, cfg):
    lane = init_lanes(field, params, y0, cfg)
    rec = _recording(samples_per_cycle, transient)
    out = run_lanes(field, params, lane, 0, transient + record, cfg, recording=rec)
    return _chunk_outputs(out, out.lane, y0.shape[0])


@eqx.filter_jit
def _simulate_chunk(field, params, y0, transient, record, samples_per_cycle, cfg, mesh=None):
    lanes_fn = lambda p, y: _simulate_lanes(field, p, y, transient, record, samples_per_cycle, cfg)
    return shard_lanes(lanes_fn, mesh)(params, y0)


_init_chunk = eqx.filter_jit(init_lanes)


@eqx.filter_jit
def _simulate_segment(field, params, lane, k0, n_cycles, record_from, samples_per_cycle, cfg):
    rec = _recording(samples_per_cycle, record_from)
    return run_lanes(field, params, lane, k0, n_cycles, cfg, recording=rec)


def _simulate_segments(field, params, y0, transient, record, samples_per_cycle, cfg, report):
    """A chunk of one rotor run as :func:`rotorjax._engine.segments.run_segments`:
    :func:`_simulate_chunk`'s outputs, the same bits, ``report(cycles)`` after each
    segment."""
    lane = _init_chunk(field, params, jnp.asarray(y0), cfg)
    seg = lambda ln, _, k0, n, rf: _simulate_segment(
        field, params, ln, k0, n, rf, samples_per_cycle, cfg
    )
    out = run_segments(seg, lane, None, transient, record, samples_per_cycle == 0, report)
    return _chunk_outputs(out, out.lane, y0.shape[0])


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
    cycle_progress=None,
) -> Trajectory:
    """Integrate a batch of rotors and return their stroboscopic sections: the numerical
    experiment of section 4 of the seed paper.

    **Arguments:**

    - ``model``: a model name (``"coupled"``, ``"exact"``, ``"uncoupled"``, ``"high_speed"``)
      or any vector field ``f(tau, state, params)``;
    - ``params``: :class:`rotorjax.Params` whose fields broadcast to the batch shape;
    - ``y0``: initial states ``(..., n)`` broadcasting against the params (default: rest);
    - ``transient_cycles``: cycles integrated and discarded;
    - ``record_cycles``: cycles recorded;
    - ``samples_per_cycle``: also record that many equally spaced states per recorded cycle;
    - ``integrator``: the :class:`Integrator` (default: ``Integrator()``);
    - ``progress``: optional ``callable(lanes_done)`` called after each chunk;
    - ``cycle_progress``: optional ``callable(cycles)``: a batch of one rotor then runs in
      segments of cycles, and it is called after each with the cycles the segment ran
      (:mod:`rotorjax._engine.segments`: the same bits as without it). Larger batches report
      by chunk only (``progress``).

    **Returns:** a :class:`Trajectory` whose leading axes are the broadcast batch shape.

    **Raises:** ``RuntimeError`` in float32; ``ValueError`` for cycle counts out of range,
    a ``y0`` that does not fit the model or the params, or an output too large for memory.
    """
    require_x64()
    cfg = Integrator() if integrator is None else integrator
    field = get_model(model)
    check_cycles(transient_cycles, record_cycles, samples_per_cycle)
    if y0 is None:
        y0 = np.zeros(4)
    n_state = state_size(field, params, y0)
    check_output_memory(batch_lanes(params, y0), record_cycles, samples_per_cycle, n_state)
    batch, flat_p, flat_y = flatten_batch(params, y0, n_state)
    n = flat_y.shape[0]
    mesh = lane_mesh(cfg.devices, n)
    T, K, S = int(transient_cycles), int(record_cycles), int(samples_per_cycle)
    fn = lambda p, y: _simulate_chunk(field, p, y, T, K, S, cfg)
    if cycle_progress is not None and _cut(cfg, mesh, n, T + K):
        fn = lambda p, y: _simulate_segments(field, p, y, T, K, S, cfg, cycle_progress)
    out = map_chunks(
        fn, (flat_p, flat_y), n, cfg.chunk_size, progress, devices=mesh_devices(mesh),
        fill=(None, np.nan), bucket=True,
    )  # fmt: skip
    return _trajectory(out, batch, n_state, T, S)


def _cut(cfg: Integrator, mesh, rotors: int, n_cycles: int) -> bool:
    """Whether a run of ``rotors`` rotors runs in segments of cycles (on one device, and
    :func:`rotorjax._engine.segments.segmentable`)."""
    if len(mesh_devices(mesh) or ()) > 1:
        return False
    return segmentable(cfg, rotors, n_cycles)


def _trajectory(out: _ChunkOutputs, batch, n_state, transient_cycles, samples_per_cycle):
    """The :class:`Trajectory` of batch shape ``batch`` from the flat chunk outputs."""
    samples, steps = out.samples, out.steps
    section = samples[:, :, 0, :]
    return Trajectory(
        section=to_device(section.reshape(*batch, *section.shape[1:])),
        samples=(
            to_device(samples.reshape(*batch, *samples.shape[1:])) if samples_per_cycle else None
        ),
        final_state=to_device(out.final.reshape(*batch, n_state)),
        status=to_device(out.status.reshape(batch)),
        num_steps=to_device(out.n_acc.reshape(batch)),
        num_rejected=to_device(out.n_rej.reshape(batch)),
        transient_cycles=transient_cycles,
        samples_per_cycle=samples_per_cycle,
        cycle_steps=to_device(steps.reshape(*batch, steps.shape[-1])),
        lane_steps=to_device(out.executed.reshape(batch)),
    )
