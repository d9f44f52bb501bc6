"""Verdicts checked against the integration tolerance.

Coexisting attractors and long chaotic transients make the attractor a rotor reaches, and so
its label, depend on the rounding of its steps: at the seed paper's case r = 3.5, he = 0.05,
B0 = 0.08, B1 = 0.20, ``rtol = 1e-8`` reaches a synchronous orbit after a chaotic transient
and every tolerance from ``1e-9`` to ``1e-13`` reaches period 4. A label is a property of the
rotor only where it does not move with the tolerance, so :func:`check_tolerance` reruns the
lanes whose evidence is weakest (:class:`ToleranceCheck`: near a deciding threshold, through a
chaotic transient, unsettled, or inconsistent) at a tighter tolerance, and keeps

- the first verdict where the tighter run agrees (the label is converged);
- the tighter run's verdict where it differs and a second, tighter still, agrees with it:
  the label of the tighter pair, converged there (``Flag.tolerance_tightened``, information);
- the tightest verdict with ``Flag.tolerance`` where the three disagree: the label is not
  converged within the checked tolerances, and ``Analysis.consistent`` is False.

The rerun is :func:`rotorjax.analyse` itself on the selected lanes only (a batch of their
own), so every field of the result (section, exponents, flags) comes from the run that gave
the label.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import equinox as eqx
import jax
import numpy as np

from .._engine import Integrator
from .classify import INCONSISTENT, Flag, Motion


class ToleranceCheck(eqx.Module):
    """Which verdicts :func:`rotorjax.analyse` checks against a tighter integration, and how.

    **Arguments:**

    - ``factor``: the tighter run's ``rtol`` and ``atol`` are the integrator's times
      ``factor`` (``0 < factor < 1``; default ``0.1``: from the default ``rtol = 1e-8``,
      ``1e-9``), the second check's times ``factor**2`` (``1e-10``). Each rerun integrates
      the whole horizon again, ``factor**(-1/5)`` times the steps for Tsit5: on the main
      job (72 rotors, two chunks) the default check makes the run 2-4 times as long;
      ``tolerance_check=None`` (``[analysis] tolerance_check = 0``) turns it off;
    - ``margin``: verdicts whose margin is below this are checked (default ``0.25``: the
      classifier's margins are relative distances to the deciding threshold, see
      :func:`rotorjax.classify`, so a quarter of the way to it; on the main job's 72 rotors
      this and the other rules select 12, where ``1.0`` selected 45);
    - ``transients``: also check every lane labelled synchronous after a chaotic transient
      or ``unsettled``, whatever its margin (default ``True``): which attractor a chaotic
      transient ends on is what the tolerance decides;
    - ``inconsistent``: also check every inconsistent verdict (default ``True``).

    **Raises:** ``ValueError`` for a ``factor`` outside ``(0, 1)`` or a negative ``margin``.
    """

    factor: float = eqx.field(default=0.1, static=True)
    margin: float = eqx.field(default=0.25, static=True)
    transients: bool = eqx.field(default=True, static=True)
    inconsistent: bool = eqx.field(default=True, static=True)

    def __check_init__(self):
        if not (isinstance(self.factor, int | float) and 0 < self.factor < 1):
            raise ValueError(f"ToleranceCheck.factor must be in (0, 1), got {self.factor!r}")
        if not (
            isinstance(self.margin, int | float) and math.isfinite(self.margin) and self.margin >= 0
        ):
            raise ValueError(f"ToleranceCheck.margin must be >= 0, got {self.margin!r}")

    def selects(self, motion, margin, flags) -> np.ndarray:
        """``(*batch,)`` bool: the verdicts this check reruns (failed lanes never)."""
        motion, margin, flags = (np.asarray(x) for x in (motion, margin, flags))
        ran = ~np.isin(motion, (Motion.unbounded, Motion.failed))
        weak = np.nan_to_num(margin, nan=-np.inf) < self.margin
        if self.transients:
            weak |= np.isin(motion, (Motion.synchronous_after_chaotic_transient, Motion.unsettled))
        if self.inconsistent:
            weak |= (flags & int(INCONSISTENT)) != 0
        return ran & weak


def tightened(integrator: Integrator | None, factor: float) -> Integrator:
    """``integrator`` (``None``: the default) with ``rtol`` and ``atol`` times ``factor``
    (and its own chunking: a rerun is a batch of its own)."""
    cfg = Integrator() if integrator is None else integrator
    return dataclasses.replace(cfg, rtol=cfg.rtol * factor, atol=cfg.atol * factor, chunk_size=None)


def _flat(x, batch: tuple[int, ...]):
    """A result leaf as ``(lanes, ...)``, or ``None`` when it is not per lane."""
    if x is None or isinstance(x, str | bool):
        return None
    shape = np.shape(x)
    if len(shape) < len(batch) or tuple(shape[: len(batch)]) != batch:
        return None
    return np.asarray(x).reshape(math.prod(batch), *shape[len(batch) :])


def merge_lanes(result, batch: tuple[int, ...], lanes: np.ndarray, part):
    """``result`` (a pytree of per-lane arrays of batch shape ``batch``) with the flat lanes
    ``lanes`` replaced by the lanes of ``part`` (the same pytree for ``len(lanes)`` lanes).
    Leaves that are not per lane (counters of the whole run) are kept from ``result``."""
    if lanes.size == 0:
        return result

    def put(a, b):
        fa = _flat(a, batch)
        if fa is None or b is None:
            return a
        fb = np.asarray(b).reshape(lanes.size, *fa.shape[1:])
        out = np.array(fa, dtype=np.result_type(fa, fb))
        out[lanes] = fb
        return jax.numpy.asarray(out.reshape(np.shape(a)))

    return jax.tree_util.tree_map(put, result, part, is_leaf=lambda x: x is None)


def _same(a, b) -> np.ndarray:
    """Lane by lane: the same motion and period."""
    return (np.asarray(a.motion) == np.asarray(b.motion)) & (
        np.asarray(a.period) == np.asarray(b.period)
    )


def _set_flag(result, lanes: np.ndarray, flag: Flag, batch):
    """``result`` with ``flag`` set on the flat ``lanes``."""
    flags = np.asarray(result.flags).reshape(-1).copy()
    flags[lanes] |= int(flag)
    return eqx.tree_at(lambda r: r.flags, result, jax.numpy.asarray(flags.reshape(batch)))


#: The narrowest batch of a rerun: from 16 lanes up the built-in models' programs give the
#: same bits at every width (:mod:`rotorjax._engine.step`).
MIN_RERUN = 16


def _padded_rerun(rerun: Callable, lanes: np.ndarray, integrator):
    """``rerun`` of ``lanes`` padded (with copies of the last) to a power of two of at
    least :data:`MIN_RERUN` lanes, so that the reruns of an atlas's chunks share a few
    compiled programs; the padding is cut off again."""
    width = max(MIN_RERUN, 1 << (int(lanes.size) - 1).bit_length())
    full = np.concatenate([lanes, np.full(width - lanes.size, lanes[-1])])
    return _take(rerun(full, integrator), (width,), np.arange(lanes.size))


def check_tolerance(result, rerun: Callable, integrator, check: ToleranceCheck):
    """The verdicts of ``result`` checked against the tolerance (see the module docstring).

    **Arguments:**

    - ``result``: an :class:`~rotorjax.Analysis` of batch shape ``B``;
    - ``rerun``: ``rerun(lanes, integrator) -> Analysis``, the same analysis of the flat
      lanes ``lanes`` (an index array) at ``integrator``;
    - ``integrator``: the integrator ``result`` ran at (``None``: the default);
    - ``check``: the :class:`ToleranceCheck`.

    **Returns:** the :class:`~rotorjax.Analysis` with the checked verdicts as above.
    """
    batch = tuple(np.shape(result.motion))
    picked = np.flatnonzero(check.selects(result.motion, result.margin, result.flags))
    if picked.size == 0:
        return result
    first = _padded_rerun(rerun, picked, tightened(integrator, check.factor))
    moved = ~_same(_take(result, batch, picked), first)
    if not np.any(moved):
        return result
    lanes = picked[moved]
    part = _take(first, (picked.size,), np.flatnonzero(moved))
    second = _padded_rerun(rerun, lanes, tightened(integrator, check.factor**2))
    settled = _same(part, second)
    kept = _take(part, (lanes.size,), np.flatnonzero(settled))
    result = merge_lanes(result, batch, lanes[settled], kept)
    result = _set_flag(result, lanes[settled], Flag.tolerance_tightened, batch)
    loose = np.flatnonzero(~settled)
    result = merge_lanes(result, batch, lanes[loose], _take(second, (lanes.size,), loose))
    return _set_flag(result, lanes[loose], Flag.tolerance, batch)


def _take(result, batch: tuple[int, ...], lanes: np.ndarray):
    """The flat ``lanes`` of ``result`` (batch shape ``batch``) as a batch of their own."""

    def take(a):
        fa = _flat(a, batch)
        return a if fa is None else jax.numpy.asarray(fa[lanes])

    return jax.tree_util.tree_map(take, result)
