"""A run cut into segments of cycles: a few compiled calls in a row instead of one, so that
a long run of one rotor can say how far it is (cycles done, rate, ETA) while it runs, with
the same bits as the run in one call.

A lane's arithmetic does not depend on where the run is cut: across a cut it carries its
state, step size, last derivative (FSAL), counters and status exactly as the loop carries
them across a cycle boundary, and the loop starts every cycle's step budget afresh at its
boundary either way. Three things could still differ, and each is ruled out:

- the compaction stages are planned per call, so only runs of one stage are cut
  (:func:`segmentable`);
- a stage counts its iterations for every lane alike (the lane-steps of the slowest), so a
  cut batch of several rotors would report more lane-steps: only a batch of one rotor is
  cut;
- the ``diffeqsolve`` reference backend integrates each cycle by a call of its own: it is
  left whole.

The first cycle of a segment is traced (not a constant of the program), so all segments of
one length run through one compiled program. Without samples inside the cycles the
transient is recorded like the record (and its records dropped), so that a run cut into
equal segments compiles one loop program, as the run in one call does; with samples, the
transient and the record are cut apart (two programs).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .chunks import chunk_lanes, device_lane_plan
from .loop import _compaction_levels, stage_sizes
from .recording import LaneOutputs
from .settings import Integrator

#: The segments of each phase (transient, record) of a cut run.
SEGMENTS = 10


def segmentable(cfg: Integrator, rotors: int, n_cycles: int) -> bool:
    """Whether a run of ``rotors`` rotors over ``n_cycles`` cycles can be cut into segments
    with the same bits: one rotor, the fused loop, one compaction stage.

    **Arguments:** ``cfg`` the :class:`Integrator`, ``rotors`` the rotors of the batch,
    ``n_cycles`` the cycles run.

    **Returns:** a ``bool``.
    """
    if rotors != 1 or cfg.backend != "fused":
        return False
    lanes = chunk_lanes(rotors, cfg.chunk_size, bucket=True)
    plan = device_lane_plan()
    levels = _compaction_levels(cfg, lanes, n_cycles, plan)
    return len(stage_sizes(lanes, levels, plan.min_stage)) == 1


def _pieces(cycles: int, count: int) -> int:
    """How many equal segments ``cycles`` cycles are cut into: the divisor of ``cycles``
    nearest ``count`` between ``count / 2`` and ``2 count`` (one program for them all), else
    ``count`` (the last segment shorter: a second program)."""
    if cycles <= count:
        return max(cycles, 1)
    near = [m for m in range(count // 2, 2 * count + 1) if m and cycles % m == 0]
    return min(near, key=lambda m: abs(m - count)) if near else count


def plan_segments(
    transient: int, record: int, together: bool, count: int = SEGMENTS
) -> list[tuple[int, int, bool]]:
    """The segments of a run of ``transient`` then ``record`` cycles: ``(first cycle,
    cycles, recorded)`` in order, about ``count`` of them, of one length but the last.

    ``together``: the two phases are cut as one run and every segment records (the
    transient's records are dropped after: :func:`run_segments`); this changes no step
    where a recorded cycle is stepped as a transient one is (no samples inside the
    cycles), and all segments then run through one program. Otherwise each phase is cut on
    its own (about ``count`` segments each), the transient's recording nothing."""
    phases = [(transient + record, True)] if together else [(transient, False), (record, True)]
    out = []
    start = 0
    for cycles, recorded in phases:
        if cycles <= 0:
            continue
        size = -(-cycles // _pieces(cycles, count))
        for k0 in range(0, cycles, size):
            out.append((start + k0, min(size, cycles - k0), recorded))
        start += cycles
    return out


def _join(parts: list[LaneOutputs], drop: int) -> LaneOutputs:
    """The outputs of the segments of a run as those of the run in one call: the recorded
    arrays joined along the cycles (less their first ``drop``), the lane-steps summed, the
    last lanes and state."""
    last = parts[-1]

    def cat(*xs):
        return np.concatenate([np.asarray(x) for x in xs], axis=1)[:, drop:]

    joined = lambda name: (
        None
        if getattr(last, name) is None
        else jax.tree_util.tree_map(cat, *[getattr(p, name) for p in parts])
    )
    executed = None
    if last.executed is not None:
        executed = np.sum([np.asarray(p.executed) for p in parts], axis=0)
    return LaneOutputs(
        last.lane, last.obs_state, joined("samples"), joined("observed"), joined("steps"),
        executed,
    )  # fmt: skip


def run_segments(
    segment, lane, obs_state, transient: int, record: int, together: bool, report=None,
    start: int = 0,
):  # fmt: skip
    """Run ``transient`` then ``record`` cycles as the segments of :func:`plan_segments`.

    **Arguments:**

    - ``segment``: ``segment(lane, obs_state, k0, n_cycles, record_from)``, a compiled
      :func:`rotorjax._engine.run_lanes` over cycles ``k0 .. k0 + n_cycles - 1`` (``k0`` a
      traced integer) recording from its cycle ``record_from`` on (``n_cycles``: none);
    - ``lane``, ``obs_state``: the starting lanes and observer state (``None``: none);
    - ``transient``, ``record``: the cycles of the run, not recorded then recorded;
    - ``together``: cut them as one run (:func:`plan_segments`): only for runs without
      samples inside the cycles;
    - ``report``: ``report(cycles)`` after each segment, with the cycles it ran;
    - ``start``: the first cycle of the run (a run that goes on from an earlier one).

    **Returns:** the :class:`LaneOutputs` of the whole run (recorded arrays as NumPy
    arrays), the same bits as :func:`rotorjax._engine.run_lanes` in one call.
    """
    parts = []
    for k0, n, recorded in plan_segments(transient, record, together):
        k0 = jnp.asarray(start + k0, lane.n_acc.dtype)
        out = segment(lane, obs_state, k0, n, 0 if recorded else n)
        lane, obs_state = out.lane, out.obs_state
        parts.append(out)
        if report is not None:
            jax.block_until_ready(lane.y)
            report(n)
    return _join(parts, transient if together else 0)
