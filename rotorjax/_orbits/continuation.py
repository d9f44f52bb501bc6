"""Pseudo-arclength continuation of periodic orbits, with their multipliers and bifurcations.

A period-``n`` orbit is a zero of ``G(y, lam) = P^n(y; p(lam)) - y``, ``P`` the stroboscopic
Poincare map of :mod:`rotorjax._orbits` and ``p(lam)`` a :class:`rotorjax.ParameterPath`: one
field varied with the others fixed, or the fixed-rotor law of eq. (27) of the seed paper
(:func:`rotorjax.fixed_rotor_path`). The branch is followed in arclength (Keller's
pseudo-arclength predictor-corrector), so it turns round folds and shows the unstable middle
branch of a hardening frequency response:

- the first point is solved at ``lam = start`` (:mod:`.corrector`), its tangent the null
  vector of ``DG`` (4 x 5, ``jax.jacfwd`` through the engine) pointing towards ``stop``;
- each step predicts along the tangent, corrects on the hyperplane normal to it, and is
  refused (the step halved) when the corrector fails, the tangent turns by more than about
  25 degrees, or a period-``n`` branch jumps onto an orbit of a divisor period; the step
  grows after quick corrections and shrinks after slow ones;
- between consecutive points the Floquet multipliers are monitored and each bifurcation is
  located and labelled (:mod:`.bifurcations`: ``fold``, ``period_doubling``,
  ``neimark_sacker``, ``branch_point``); a branch of period ``n`` that collapses onto an
  orbit of period ``n/2`` ends there, at a period doubling of that orbit; a branch that comes
  back to its first point (on any phase of a period-``n`` orbit, :mod:`.phases`) is closed and
  ends there, after one loop.

The result is a :class:`rotorjax.Branch` (:mod:`.branch`, which also reads and writes it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .._engine import Integrator, Status, require_x64, simulate
from .._model import ParameterPath, VectorField, get_model, model_name
from .bifurcations import collapse_point, locate_collapse
from .bifurcations import detect as detect_bifurcations
from .branch import BifurcationPoint, Branch
from .corrector import BranchPoint, Corrector
from .phases import closes, crosses_collapse, stop_closing_in
from .shooting import SHOOTING_INTEGRATOR, _check_period


class _Control(NamedTuple):
    """How the branch is walked: the step sizes, where it stops, what is detected."""

    ds: float
    ds_min: float
    ds_max: float
    max_points: int
    lo: float
    hi: float
    detect: bool
    loc_tol: float


class _Walk(NamedTuple):
    """The branch as walked: its points, their arclength, the bifurcations, why it ended."""

    points: list[BranchPoint]
    arclength: list[float]
    bifurcations: list[BifurcationPoint]
    end: str


def continue_orbit(
    model: str | VectorField,
    path: ParameterPath,
    guess,
    start: float,
    stop: float,
    period: int = 1,
    *,
    ds: float = 0.02,
    ds_min: float = 1e-6,
    ds_max: float = 0.1,
    max_points: int = 500,
    settle_cycles: int = 0,
    tol: float = 1e-10,
    max_iter: int = 8,
    loc_tol: float = 1e-7,
    bounds: tuple[float, float] | None = None,
    detect: bool = True,
    integrator: Integrator | None = None,
    progress=None,
) -> Branch:
    """Follow a branch of period-``period`` orbits of `model` along `path` from
    ``lam = start`` towards `stop` by pseudo-arclength continuation (Keller's method, the
    Jacobian of the Poincare map by forward-mode differentiation through the engine), with
    its stability and bifurcations.

    **Arguments:**

    - `model`: a built-in model name or a vector field.
    - `path`: the :class:`rotorjax.ParameterPath` ``lam -> Params`` (law ``"parameter"`` or
      ``"fixed_rotor"``: it is differentiated through).
    - `guess`: a section point near the orbit at `start` (4 numbers).
    - `start`, `stop`: where the branch starts and the direction it is followed in.
    - `period`: ``n``, the orbit's period in forcing cycles.
    - `ds`, `ds_min`, `ds_max`: initial, smallest and largest arclength step (adapted to the
      corrector's iteration count; halved on failure).
    - `max_points`: the most points of the branch.
    - `settle_cycles`: first integrate this many cycles from `guess` with
      :func:`rotorjax.simulate` and start from there (0: start from `guess`).
    - `tol`: Newton tolerance ``max |P^n(y) - y|``; `max_iter`: Newton iterations per solve.
    - `loc_tol`: location accuracy (in arclength) of bifurcation points.
    - `bounds`: the ``lam`` interval at whose ends the branch stops (default: between
      `start` and `stop`; the last point lies on the bound, never beyond it).
    - `detect`: locate and label bifurcations (see :mod:`rotorjax._orbits.bifurcations`).
    - `integrator`: the engine settings (default :data:`SHOOTING_INTEGRATOR`).
    - `progress`: optional ``callable(point_index, lam)``, called at each new point.

    **Returns:**

    A :class:`rotorjax.Branch`. It stops on a bound of `bounds` (``end = "stop_reached"``), after
    `max_points` points (``"max_points"``), when a step fails below `ds_min`
    (``"step_failed"``), where it ends on a period doubling of the half-period orbit
    (``"period_doubling"``), and when it is back at its first point after one loop, on any
    phase of a period-`period` orbit (``"closed"``: an isola).

    **Raises:**

    `ValueError` for invalid arguments, a failed settling run, or when no orbit is found from
    the guess at `start`. `RuntimeError` when JAX is not in float64.
    """
    require_x64()
    n = _check_period(period)
    cfg = SHOOTING_INTEGRATOR if integrator is None else integrator
    field = get_model(model)
    guess = _check_arguments(path, guess, start, stop, ds, ds_min, ds_max, max_points)
    lo, hi = (min(start, stop), max(start, stop)) if bounds is None else bounds
    control = _Control(ds, ds_min, ds_max, max_points, lo, hi, detect, loc_tol)
    if settle_cycles:
        guess = _settle(field, path, guess, start, settle_cycles)
    solver = Corrector(field, path, n, cfg, tol, max_iter)
    first = _first_point(solver, guess, start, stop)
    walk = _walk(solver, first, control, progress)
    return _branch(model, path, n, walk)


def _check_arguments(path, guess, start, stop, ds, ds_min, ds_max, max_points) -> np.ndarray:
    """The checks of :func:`continue_orbit` (``ValueError``); returns the guess as floats."""
    if not isinstance(path, ParameterPath):
        raise ValueError(f"path must be a ParameterPath, got {type(path).__name__}")
    if path.kind == "physical":
        raise ValueError(
            "a physical path cannot be continued: continue in r along a fixed_rotor path"
        )
    for name, v in (("start", start), ("stop", stop)):
        if not (isinstance(v, int | float) and math.isfinite(v)):
            raise ValueError(f"{name} must be a finite number, got {v!r}")
    if start == stop:
        raise ValueError("start and stop must differ")
    if not (0 < ds_min <= ds <= ds_max):
        raise ValueError(f"need 0 < ds_min <= ds <= ds_max, got {ds_min}, {ds}, {ds_max}")
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 1:
        raise ValueError(f"max_points must be an integer >= 1, got {max_points!r}")
    guess = np.asarray(guess, float)
    if guess.shape != (4,) or not np.all(np.isfinite(guess)):
        raise ValueError(f"guess must be 4 finite numbers, got {guess.tolist()}")
    return guess


def _settle(field, path, guess, start, cycles) -> np.ndarray:
    """The state after integrating ``cycles`` forcing cycles from ``guess`` at ``start``."""
    traj = simulate(
        field,
        path(jnp.asarray(float(start))),
        guess,
        transient_cycles=0,
        record_cycles=int(cycles),
    )
    if int(traj.status) != Status.ok:
        raise ValueError(f"the settling run from guess failed ({int(traj.status)})")
    return np.asarray(traj.final_state)


def _first_point(solver: Corrector, guess, start, stop) -> BranchPoint:
    """The orbit at ``lam = start``, its tangent pointing towards ``stop``."""
    first = solver.solve_fixed(np.concatenate([guess, [float(start)]]))
    if first is None:
        raise ValueError(
            f"no period-{solver.n} orbit found from the guess at {solver.path.name} = {start} "
            "(Newton did not converge)"
        )
    direction = np.zeros(5)
    direction[4] = 1.0 if stop > start else -1.0
    first.tangent = solver.tangent(first, direction)
    return first


def _walk(solver: Corrector, first: BranchPoint, control: _Control, progress) -> _Walk:
    """Step along the branch from ``first`` until one of the ends of :func:`continue_orbit`."""
    points, arclength, bifs = [first], [0.0], []
    h = float(control.ds)
    while len(points) < control.max_points:
        prev = points[-1]
        new, iters = _predict_and_correct(solver, prev, h)
        if new is not None and crosses_collapse(prev.z[:4], prev.orbit, new.z[:4], solver.n):
            end = locate_collapse(solver, prev, new, len(points) - 1, control.loc_tol)
            if end is None and stop_closing_in(prev, h, control.ds_min):
                end = collapse_point(solver, prev, len(points) - 1)
            if end is not None:
                return _Walk(points, arclength, [*bifs, end], end.kind)
            new = None  # not located: close in on the collapse with a shorter step
        if new is None:
            h *= 0.5
            if h < control.ds_min:
                return _Walk(points, arclength, bifs, "step_failed")
            continue
        outside = not (control.lo <= new.lam <= control.hi)
        if outside:  # the last point lies on the bound, not beyond it
            new = _onto_bound(solver, prev, new, control)
            if new is None:
                return _Walk(points, arclength, bifs, "stop_reached")
        points.append(new)
        arclength.append(arclength[-1] + float(np.linalg.norm(new.z - prev.z)))
        if progress is not None:
            progress(len(points) - 1, new.lam)
        if control.detect:
            found = detect_bifurcations(solver, prev, new, len(points) - 2, control.loc_tol)
            bifs.extend(found)
            ends = [b for b in found if b.ends_branch]
            if ends:
                return _Walk(points, arclength, bifs, ends[0].kind)
        if outside:
            return _Walk(points, arclength, bifs, "stop_reached")
        if len(points) > 4 and closes(new.z, first.z, first.orbit, solver.n, 0.5 * h):
            return _Walk(points, arclength, bifs, "closed")
        h = _next_step(h, iters, control)
    return _Walk(points, arclength, bifs, "max_points")


def _onto_bound(solver: Corrector, prev: BranchPoint, new: BranchPoint, control: _Control):
    """The branch's point on the bound that the step from ``prev`` (inside) to ``new``
    (outside) crossed: Newton in ``y`` at ``lam`` = that bound, from the chord's point there
    (``None`` when it does not converge or ``prev`` is on the bound already: the branch then
    ends at ``prev``)."""
    bound = control.lo if new.lam < control.lo else control.hi
    if prev.lam == bound:
        return None
    t = (bound - prev.lam) / (new.lam - prev.lam)
    guess = prev.z + t * (new.z - prev.z)
    guess[4] = bound
    edge = solver.solve_fixed(guess)
    if edge is None:
        return None
    edge.tangent = solver.tangent(edge, prev.tangent)
    return edge


def _predict_and_correct(solver: Corrector, prev: BranchPoint, h: float):
    """The next point an arclength ``h`` along the tangent (``None`` when refused), and the
    corrector's iterations."""
    pred = prev.z + h * prev.tangent
    new, iters = solver.correct(pred, prev.tangent)
    if new is not None:
        new.tangent = solver.tangent(new, prev.tangent)
        angle_ok = float(new.tangent @ prev.tangent) > 0.9
        scale = 1 + np.abs(new.z).max()
        jumped = solver.n > 1 and new.subperiod_distance()[0] < 1e-7 * scale
        if not angle_ok or jumped:
            new = None
    return new, iters


def _next_step(h: float, iters: int, control: _Control) -> float:
    """Grow the step after a quick correction (<= 3 iterations), shrink it after a slow one."""
    h = min(h * 1.3, control.ds_max) if iters <= 3 else (h * 0.7 if iters > 5 else h)
    return max(h, control.ds_min)


def _branch(model, path: ParameterPath, n: int, walk: _Walk) -> Branch:
    points = walk.points
    values = np.array([p.lam for p in points])
    branch_params = jax.tree_util.tree_map(np.asarray, jax.vmap(path)(jnp.asarray(values)))
    return Branch(
        values=values,
        states=np.array([p.z[:4] for p in points]),
        orbits=np.array([p.orbit for p in points]),
        multipliers=np.array([p.multipliers for p in points]),
        stable=np.array([p.stable for p in points]),
        arclength=np.array(walk.arclength),
        params=branch_params,
        bifurcations=tuple(walk.bifurcations),
        end=walk.end,
        model=model_name(model),
        period=n,
        parameter=path.name,
        law=path.law,
        path=path,
    )
