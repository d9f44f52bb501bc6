"""What a run returns: the :class:`Trajectory` of a batch (sections, samples, final states,
status and step counts), and the measures of how well the batch kept its lanes busy.

A trajectory is an ``eqx.Module`` of arrays shaped like the batch, built by
:func:`rotorjax.simulate` from the engine's flat lanes; its ``tau`` axes are derived from the
static cycle counts, not stored.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np
from jaxtyping import Array, Float, Int

from .settings import TWO_PI, Status


class Trajectory(eqx.Module):
    """The result of :func:`rotorjax.simulate`, for a batch of shape ``batch``.

    **Fields:**

    - ``section``: ``(*batch, K, n)``, the state at ``tau = 2 pi (T + k)``, ``k = 0..K-1``,
      after ``T`` transient cycles: the stroboscopic Poincare section of the seed paper;
    - ``samples``: ``(*batch, K, S, n)`` the state at ``S`` equally spaced points of each
      recorded cycle (``samples[..., k, 0, :] == section[..., k, :]``), or ``None``;
    - ``final_state``: ``(*batch, n)`` at ``tau = 2 pi (T + K)``;
    - ``status``: ``(*batch,)`` a :class:`Status` code per lane;
    - ``num_steps``, ``num_rejected``: ``(*batch,)`` accepted and rejected steps per lane;
    - ``transient_cycles`` (``T``), ``samples_per_cycle`` (``S``): as asked (static);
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


def lockstep_efficiency(cycle_steps, chunk: int | None = None) -> float:
    """The useful share of the lane-steps a per-cycle lockstep would have executed.

    Lanes run in lockstep groups of ``chunk`` and, within a cycle, every lane of a group
    waits for the slowest.

    **Arguments:**

    - ``cycle_steps``: ``(lanes, K)`` the steps each lane needed per cycle (e.g.
      ``Trajectory.cycle_steps`` flattened);
    - ``chunk``: lanes per lockstep group (a chunk's share on one device; ``None``: all
      together).

    **Returns:** useful / executed lane-steps, ``1.0`` when no lane ever waited.

    **Raises:** ``ValueError`` when ``chunk`` is not positive.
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
