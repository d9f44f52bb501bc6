"""What a run of lanes records, and what it hands back.

:class:`Recording` plays the part of diffrax's ``SaveAt``: which cycles are recorded, how
many samples inside each, whether to keep them, what to keep of the state and whether to
count the steps of each cycle. It is immutable and every field is static (a mode switch or
a shape), so both backends decide their program from it at trace time. The per-cycle hook
(:data:`Observer`) is not part of it: an observer may change the state (re-orthonormalise
tangent vectors), so it belongs to the dynamics, and its outputs are recorded when
``save`` is on. :class:`LaneOutputs` names what :func:`rotorjax._engine.run_lanes` returns.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import equinox as eqx
from jaxtyping import Array

from .step import Lane

#: Per-cycle hook: ``observe(k, y_end, state) -> (y_end, state, output)``, called at the end
#: of cycle ``k`` (a traced integer), e.g. to re-orthonormalise tangent vectors. It is written
#: for one lane; the engine vectorises it.
Observer = Callable[[Array, Array, Any], tuple[Array, Any, Any]]


def _identity(y):
    return y


class Recording(eqx.Module):
    """What a run of ``n_cycles`` cycles records.

    **Arguments:**

    - ``samples_per_cycle``: ``S``, the equally spaced points of each recorded cycle to
      record (``0``: the start of each cycle only). The lanes land only on the ends of the
      cycles (the Poincaré section); the points inside a cycle are read from the solver's
      dense output, so ``S`` changes what is recorded, never the steps, the sections or
      what an observer sees (``tests/engine/test_engine.py`` holds a chaotic orbit's
      sections over 300 cycles equal at ``S`` = 0, 1 and 32).
    - ``record_from``: the first recorded cycle, counted from the run's first; the cycles
      before it are integrated (and observed) but not recorded: ``K = n_cycles -
      record_from`` are.
    - ``save``: keep the samples and the observer's outputs (``False``: the run hands back
      only its final lanes and observer state).
    - ``project``: ``project(y)`` of one lane's state, what is kept of it in the samples
      (``None``: the whole state).
    - ``count_steps``: also count the steps (accepted + rejected) of each recorded cycle.
    """

    samples_per_cycle: int = eqx.field(default=0, static=True)
    record_from: int = eqx.field(default=0, static=True)
    save: bool = eqx.field(default=True, static=True)
    project: Callable | None = eqx.field(default=None, static=True)
    count_steps: bool = eqx.field(default=False, static=True)

    @property
    def sub(self) -> int:
        """Sub-intervals of a recorded cycle, ``max(S, 1)``."""
        return max(self.samples_per_cycle, 1)

    @property
    def projection(self) -> Callable:
        """``project``, or the identity."""
        return _identity if self.project is None else self.project


class LaneOutputs(eqx.Module):
    """What a run of lanes hands back (:func:`rotorjax._engine.run_lanes`).

    **Fields:**

    - ``lane``: the final lanes (lanes last, as they came in);
    - ``obs_state``: the observer's final state (lanes first), ``None`` without observer;
    - ``samples``: ``(B, K, max(S, 1), m)``, ``project(state)`` at the start of each recorded
      cycle and at the ``S`` equally spaced points inside it (NaN after a lane failed);
    - ``observed``: ``(B, K, ...)`` what ``observe`` returned at the end of each recorded
      cycle (zero after a lane failed), ``None`` without observer;
    - ``steps``: ``(B, K)`` the steps (accepted + rejected) of each recorded cycle, when
      ``count_steps``;
    - ``executed``: ``(B,)`` the lane-steps the fused loop ran for each lane (the iterations
      of every compaction stage it was in), ``None`` for the ``diffeqsolve`` backend.

    Without ``save`` only ``lane`` and ``obs_state`` are set.
    """

    lane: Lane
    obs_state: Any = None
    samples: Array | None = None
    observed: Any = None
    steps: Array | None = None
    executed: Array | None = None
