"""The phases of a period-``n`` orbit: its ``n`` section points are the same orbit.

A period-``n`` orbit of the stroboscopic map ``P`` is found by shooting from one of its
section points ``y``; ``P(y), ..., P^{n-1}(y)`` are the same orbit started a forcing cycle
later. A continuation walk (one parameter, :mod:`.continuation`, or two, :mod:`.curves`)
therefore has ``n`` copies of its branch in ``(y, p)``-space, and two facts follow, used by
both walks:

- a walk is back where it started when it reaches its first point's parameters on *any*
  copy of its orbit (:func:`closes`): it has covered the branch's parameters already;
- a walk whose orbit collapses onto an orbit of a divisor period ``d`` (the distance of
  :func:`subperiod_distance` going to 0) reaches the point where the period-``n`` orbit is
  born from the period-``d`` one; past it the walk would retrace its own parameters on the
  phase-shifted copy, so a step that crosses it (:func:`crosses_collapse`) is refused and
  the walk closes in on it with shorter steps, and ends there (:func:`collapsed`).
"""

from __future__ import annotations

import math

import numpy as np

#: A collapse onto a divisor period is recognised below this distance (max-norm of the
#: state), relative to ``1 + max |z|``.
COLLAPSE_TOL = 1e-3


def subperiod_distance(state, orbit, n: int) -> tuple[float, int]:
    """``min_d max |P^d(y) - y|`` over the proper divisors ``d`` of ``n``, and that ``d``
    (``(inf, n)`` for ``n = 1``); ``orbit[k]`` is ``P^k(y)``."""
    best, arg = math.inf, n
    for d in range(1, n):
        if n % d == 0:
            dist = float(np.max(np.abs(np.asarray(orbit[d]) - np.asarray(state))))
            if dist < best:
                best, arg = dist, d
    return best, arg


def collapsed(state, orbit, n: int, scale: float) -> bool:
    """Whether a period-``n`` orbit has collapsed onto one of half its period (within
    :data:`COLLAPSE_TOL` relative to ``scale``, ``1 + max |z|``)."""
    dist, d = subperiod_distance(state, orbit, n)
    return n > 1 and n == 2 * d and dist < COLLAPSE_TOL * scale


def stop_closing_in(point, h: float, ds_min: float) -> bool:
    """Whether a walk closing in on a collapse stops at ``point`` (a branch or curve point:
    ``z``, ``orbit``, ``n``): it has collapsed itself, or the step ``h`` cannot be halved
    again above ``ds_min``."""
    scale = 1 + float(np.abs(point.z).max())
    return collapsed(point.z[:4], point.orbit, point.n, scale) or 0.5 * h < ds_min


def crosses_collapse(prev_state, prev_orbit, new_state, n: int) -> bool:
    """Whether a step from ``prev_state`` to ``new_state`` passed the point where the orbit
    collapses onto a divisor period: past it the walk is on a phase-shifted copy of its own
    branch, so ``new_state`` lies nearer a copy ``P^k(prev)`` than ``prev`` itself (with the
    state moving at a steady rate through the collapse, exactly when the step is longer than
    the distance to it). It needs no corrected point at the collapse, where the shooting
    system of the period-``n`` orbit is singular (the half-period branch crosses it there)."""
    new_state, prev_state = np.asarray(new_state, float), np.asarray(prev_state, float)
    own = float(np.linalg.norm(new_state - prev_state))
    return any(
        float(np.linalg.norm(new_state - np.asarray(prev_orbit[k]))) < own for k in range(1, n)
    )


def closes(z, first_z, first_orbit, n: int, radius: float) -> bool:
    """Whether the walk's point ``z = (y, p...)`` is back at its first point ``first_z``:
    the same parameters and the same orbit, which for a period-``n`` orbit means any of its
    ``n`` section points ``first_orbit[:n]`` (Euclidean distance in ``z`` below `radius`)."""
    z, first_z = np.asarray(z, float), np.asarray(first_z, float)
    copies = [first_z[:4], *np.asarray(first_orbit)[:n]]
    state = min(float(np.linalg.norm(z[:4] - y)) for y in copies)
    return float(np.hypot(np.linalg.norm(z[4:] - first_z[4:]), state)) < radius
