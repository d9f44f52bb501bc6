"""Bifurcation curves in two parameters: folds, period doublings and Neimark-Sacker points of
a period-``n`` orbit continued in a :class:`ParameterPlane`, with their codimension-two points.

A curve point is a zero of the minimally augmented system of :mod:`.augmented`,
``z = (y, p1, p2)``, followed by Keller's pseudo-arclength method in the 6-dimensional
``z``-space (so the curve passes through cusps, where its projection on the parameter plane
turns back), both ways from its start, until each end reaches the edge of the parameter box
(``"bounds"``: the last point is corrected onto the edge, never beyond it), the corrector
fails at the smallest step (``"orbit_lost"``), the curve closes
(``"closed"``) or ``max_points`` is reached. Between consecutive points the codimension-two
test functions are compared and every sign change is located by regula falsi
(:func:`.bifurcations.located`) and labelled (:data:`.curve_file.CODIM2_TYPES`):

- on a fold curve: ``cusp`` where the parameter-plane direction ``(dp1, dp2)/ds`` reverses
  (the two fold branches meet), ``1:1`` where a second multiplier reaches ``+1``,
  ``fold_flip`` where another reaches ``-1``;
- on a period-doubling curve: ``fold_flip`` (another at ``+1``), ``1:2`` (another at ``-1``);
- on a Neimark-Sacker curve, with ``kappa = cos theta`` of the critical pair
  ``mu = exp(+-i theta)``: ``1:1`` (``kappa = 1``) and ``1:2`` (``kappa = -1``), where the
  pair turns real and the curve continues as a curve of neutral saddles (``neutral``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from .._engine import Integrator, require_x64
from .._model import ParameterPath, VectorField, get_model, model_name
from .augmented import (
    CURVE_KINDS,
    ParameterPlane,
    border_size,
    correct_point,
    monodromy,
    null_vectors,
)
from .bifurcations import located
from .curve_file import GENERALIZED_PD, BifurcationCurve, Codim2Point
from .floquet import FOLD, NEIMARK_SACKER, PERIOD_DOUBLING, floquet_multipliers
from .newton import NewtonStatus
from .phases import closes, collapsed, crosses_collapse, stop_closing_in, subperiod_distance
from .shooting import SHOOTING_INTEGRATOR, _check_period

#: Which test function's sign change names which codimension-two point, per curve kind.
CODIM2_LABELS = {
    FOLD: {"one": "1:1", "flip": "fold_flip"},
    PERIOD_DOUBLING: {"one": "fold_flip", "flip": "1:2"},
    NEIMARK_SACKER: {"one": "1:1", "flip": "1:2"},
}


class CurvePoint:
    """A corrected point of a curve and what is measured there (host side)."""

    def __init__(self, kind, z, DF, J, orbit, n):
        self.kind, self.n = kind, n
        self.z = np.asarray(z, float)
        self.DF = np.asarray(DF)
        self.J = np.asarray(J)
        self.orbit = np.asarray(orbit)
        self.multipliers = floquet_multipliers(self.J)
        self.tangent = None

    @property
    def p(self) -> np.ndarray:
        return self.z[4:]

    def pair(self) -> tuple[complex, complex]:
        """The two multipliers whose product is closest to 1 (the Neimark-Sacker pair)."""
        mu = self.multipliers
        i, j = min(((i, j) for i in range(4) for j in range(i + 1, 4)),
                   key=lambda ij: abs(mu[ij[0]] * mu[ij[1]] - 1.0))  # fmt: skip
        return mu[i], mu[j]

    @property
    def neutral(self) -> bool:
        """The critical pair is real (a neutral saddle), on a Neimark-Sacker curve."""
        if self.kind != NEIMARK_SACKER:
            return False
        a, b = self.pair()
        return abs(a.imag) < 1e-9 and abs(b.imag) < 1e-9

    def tests(self) -> dict[str, float]:
        """The codimension-two test functions (their zeros), see the module docstring."""
        out = {"cusp1": float(self.tangent[4]), "cusp2": float(self.tangent[5])}
        mu = self.multipliers
        if self.kind == NEIMARK_SACKER:
            a, b = self.pair()
            kappa = float(np.real(a + b)) / 2
            out.update(one=kappa - 1.0, flip=kappa + 1.0)
            return out
        crit = 1.0 if self.kind == FOLD else -1.0
        others = np.delete(mu, np.argmin(np.abs(mu - crit)))
        out.update(
            one=float(np.real(np.prod(others - 1))), flip=float(np.real(np.prod(others + 1)))
        )
        return out


class CurveSolver:
    """The corrector and the tangent of one curve (model, plane, kind, period, settings); its
    borders ``b``, ``c`` are refreshed at every accepted point (:meth:`refresh`)."""

    def __init__(self, field, plane, kind, n, cfg, tol, max_iter):
        self.field, self.plane, self.kind, self.n, self.cfg = field, plane, kind, n, cfg
        self.tol, self.max_iter = tol, max_iter
        k = border_size(kind)
        self.b = np.ones(k) / math.sqrt(k)
        self.c = np.ones(k) / math.sqrt(k)

    def refresh(self, point: CurvePoint) -> None:
        self.b, self.c = null_vectors(self.kind, point.J)

    def refresh_at(self, z) -> None:
        """The borders from the monodromy at ``z`` (a guess: no corrected point yet)."""
        J = monodromy(self.field, self.plane, self.n, self.cfg, jnp.asarray(z, float))
        if np.all(np.isfinite(np.asarray(J))):
            self.b, self.c = null_vectors(self.kind, J)

    def correct(self, z_pred, normal) -> tuple[CurvePoint | None, int]:
        """Newton on ``[G; g; normal . (z - z_pred)] = 0``: the point (``None`` when it does
        not converge) and the iterations taken."""
        res = correct_point(
            self.field,
            self.plane,
            self.kind,
            self.n,
            self.cfg,
            jnp.asarray(z_pred, float),
            jnp.asarray(normal, float),
            jnp.asarray(self.b),
            jnp.asarray(self.c),
            self.tol,
            self.max_iter,
        )
        iterations = int(res.iterations)
        if int(res.status) != NewtonStatus.converged:
            return None, iterations
        DF, J, orbit = res.evaluation.aux
        return CurvePoint(self.kind, res.value, DF, J, orbit, self.n), iterations

    @staticmethod
    def tangent(point: CurvePoint, reference) -> np.ndarray:
        """The unit null vector of ``D[G; g]`` (5 x 6), oriented along ``reference``."""
        t = np.linalg.svd(point.DF)[2][-1]
        return -t if float(t @ reference) < 0 else t


class _Control(NamedTuple):
    ds: float
    ds_min: float
    ds_max: float
    max_points: int
    box: np.ndarray  # (2, 2): [[lo1, hi1], [lo2, hi2]]
    loc_tol: float


def _inside(p, box) -> bool:
    return bool(np.all(p >= box[:, 0]) and np.all(p <= box[:, 1]))


def _accept(solver: CurveSolver, prev: CurvePoint, h: float):
    """The next point an arclength ``h`` along the tangent (``None`` when refused), and the
    corrector's iterations."""
    new, iters = solver.correct(prev.z + h * prev.tangent, prev.tangent)
    if new is None:
        return None, iters
    new.tangent = solver.tangent(new, prev.tangent)
    scale = 1 + np.abs(new.z).max()
    subperiod, _ = subperiod_distance(new.z[:4], new.orbit, new.n)
    if float(new.tangent @ prev.tangent) < 0.9 or subperiod < 1e-7 * scale:
        return None, iters
    return new, iters


def _onto_edge(solver: CurveSolver, prev: CurvePoint, new: CurvePoint, box) -> CurvePoint | None:
    """The curve point where the step from ``prev`` (inside the box) to ``new`` (outside)
    crosses the box's edge: the first bound crossed along the chord, ``p_k`` held there and
    the curve corrected onto it (``None`` when that fails, or lands outside the box in the
    other parameter: the curve then ends at ``prev``)."""
    p0, p1 = prev.p, new.p
    crossings = [
        ((bound - p0[k]) / (p1[k] - p0[k]), k, bound)
        for k in range(2)
        for bound, beyond in ((box[k, 0], p1[k] < box[k, 0]), (box[k, 1], p1[k] > box[k, 1]))
        if beyond and p0[k] != bound
    ]
    if not crossings:  # prev is on the edge already
        return None
    t, k, bound = min(crossings)
    z_pred = prev.z + t * (new.z - prev.z)
    z_pred[4 + k] = bound
    normal = np.zeros(6)
    normal[4 + k] = 1.0  # the constraint p_k = bound
    edge, _ = solver.correct(z_pred, normal)
    if edge is None:
        return None
    edge.z = np.array(edge.z)
    edge.z[4 + k] = bound  # exact, not to the corrector's tolerance
    tol = 1e-9 * (1.0 + np.abs(box).max())
    if not np.all((edge.p >= box[:, 0] - tol) & (edge.p <= box[:, 1] + tol)):
        return None
    edge.tangent = solver.tangent(edge, prev.tangent)
    return edge


def _codim2(solver: CurveSolver, a: CurvePoint, b: CurvePoint, index: int, loc_tol: float):
    """Locate and label the codimension-two points between two consecutive curve points;
    returns them and the located collapse point (``None`` when the orbit has not collapsed
    between them, see :func:`_turn`)."""
    ta, tb = a.tests(), b.tests()
    found = [
        (test, label)
        for test, label in CODIM2_LABELS[solver.kind].items()
        if np.sign(ta[test]) != np.sign(tb[test])
    ]
    collapse = None
    if float(a.tangent[4:] @ b.tangent[4:]) < 0:
        turn, collapse = _turn(solver, a, b, loc_tol)
        found = [] if collapse is not None else found  # past it is the phase-shifted copy
        if turn is not None:
            found.append(turn)
    out = []
    for test, label in found:
        p = collapse if label == GENERALIZED_PD else located(solver, a, b, test, loc_tol)
        out.append(Codim2Point(label, float(p.z[4]), float(p.z[5]), p.z[:4], p.multipliers, index))
    return out, collapse


def _collapse(solver: CurveSolver, point: CurvePoint, index: int) -> list[Codim2Point]:
    """The codimension-two point where the curve ends on its collapsed orbit: on a fold curve
    a generalized period doubling (see :func:`_turn`), on the others no label."""
    if solver.kind != FOLD:
        return []
    p1, p2 = (float(v) for v in point.p)
    return [Codim2Point(GENERALIZED_PD, p1, p2, point.z[:4], point.multipliers, index)]


def _turn(solver: CurveSolver, a: CurvePoint, b: CurvePoint, loc_tol: float):
    """The parameter direction ``(dp1, dp2)/ds`` reverses between ``a`` and ``b``: locate
    the turn. Where the period-``n`` orbit has collapsed there onto a period-``n/2`` one
    (:func:`.phases.subperiod_distance`), the curve has reached the point where it is born
    from the half-period orbit, and beyond it retraces itself on the phase-shifted copy: on
    a fold curve that is a generalized period doubling of the half-period orbit. Otherwise,
    on a fold curve, it is a cusp. Returns ``((test, label) or None, collapse point or
    None)``."""
    ta, tb = a.tests(), b.tests()
    comp = max(("cusp1", "cusp2"), key=lambda k: abs(ta[k]) + abs(tb[k]))
    if np.sign(ta[comp]) == np.sign(tb[comp]):
        return None, None
    p = located(solver, a, b, comp, loc_tol)
    if collapsed(p.z[:4], p.orbit, p.n, 1 + np.abs(p.z).max()):
        return ((comp, GENERALIZED_PD) if solver.kind == FOLD else None), p
    return ((comp, "cusp") if solver.kind == FOLD else None), None


def _walk(solver: CurveSolver, first: CurvePoint, control: _Control, progress=None):
    """Step along the curve from ``first`` (its tangent set) until an end, calling
    ``progress(index, p)`` at each new point; returns the points (``first`` excluded), the
    codimension-two points and the end's reason."""
    points, codim2 = [first], []
    h = control.ds
    while len(points) <= control.max_points:
        prev = points[-1]
        new, iters = _accept(solver, prev, h)
        if new is not None and crosses_collapse(prev.z[:4], prev.orbit, new.z[:4], prev.n):
            _, at = _turn(solver, prev, new, control.loc_tol)  # located where dp/ds reverses
            if at is None and stop_closing_in(prev, h, control.ds_min):
                at = prev
            if at is not None:
                end = [] if at is prev else [at]
                return (
                    points[1:] + end,
                    codim2 + _collapse(solver, at, len(points) - 1),
                    "collapsed",
                )
            new = None  # not located: close in on the collapse with a shorter step
        if new is None:
            h *= 0.5
            if h < control.ds_min:
                return points[1:], codim2, "orbit_lost"
            continue
        outside = not _inside(new.p, control.box)
        if outside:  # the last point lies on the box's edge, not beyond it
            new = _onto_edge(solver, prev, new, control.box)
            if new is None:
                return points[1:], codim2, "bounds"
        found, collapse = _codim2(solver, prev, new, len(points) - 1, control.loc_tol)
        codim2 += found
        if collapse is not None:  # the curve ends where its orbit is born (see _turn)
            return points[1:] + [collapse], codim2, "collapsed"
        points.append(new)
        solver.refresh(new)
        if progress is not None:
            progress(len(points) - 1, new.p)
        if outside:
            return points[1:], codim2, "bounds"
        if len(points) > 4 and closes(new.z, first.z, first.orbit, first.n, 0.5 * h):
            return points[1:], codim2, "closed"
        h = min(h * 1.3, control.ds_max) if iters <= 3 else (h * 0.7 if iters > 5 else h)
        h = max(h, control.ds_min)
    return points[1:], codim2, "max_points"


def _first_point(solver: CurveSolver, guess, start) -> CurvePoint:
    """Refine ``(guess, start)`` at fixed ``p2``: the borders from the monodromy at the
    guess, then twice (the borders from the first pass)."""
    z0 = np.concatenate([np.asarray(guess, float), np.asarray(start, float)])
    normal = np.zeros(6)
    normal[5] = 1.0
    solver.refresh_at(z0)  # borders near the guess's null vectors: a wider basin for Newton
    point = None
    for _ in range(2):
        point, _ = solver.correct(z0 if point is None else point.z, normal)
        if point is None:
            raise ValueError(
                f"no {solver.kind} point of a period-{solver.n} orbit found from the guess at "
                f"{solver.plane.names[0]} = {start[0]}, {solver.plane.names[1]} = {start[1]} "
                "(Newton did not converge)"
            )
        solver.refresh(point)
    t = solver.tangent(point, np.zeros(6))
    ref = t[4] if abs(t[4]) > 1e-8 else t[5]
    point.tangent = t if ref >= 0 else -t
    return point


def _assemble(model, solver, first, back, fwd) -> BifurcationCurve:
    """One curve from the backward walk (reversed), the first point and the forward walk."""
    b_points, b_codim, b_end = back
    f_points, f_codim, f_end = fwd
    pts = list(reversed(b_points)) + [first] + f_points
    nb = len(b_points)
    codim = [_shift(c, nb - 1 - c.index) for c in reversed(b_codim)]
    codim += [_shift(c, c.index + nb) for c in f_codim]
    return BifurcationCurve(
        kind=solver.kind,
        parameters=solver.plane.names,
        points=np.array([p.z[4:] for p in pts]),
        states=np.array([p.z[:4] for p in pts]),
        multipliers=np.array([p.multipliers for p in pts]),
        neutral=np.array([p.neutral for p in pts]),
        codim2=tuple(codim),
        ends=(b_end, f_end),
        model=model_name(model),
        period=solver.n,
        path=solver.plane.path,
    )


def _shift(c: Codim2Point, index: int) -> Codim2Point:
    return Codim2Point(c.type, c.p1, c.p2, c.state, c.multipliers, index)


def _check(kind, path, second, guess, start, bounds, ds, ds_min, ds_max, max_points):
    """The checks of :func:`continue_curve`; returns the plane, guess, start and box."""
    if kind not in CURVE_KINDS:
        raise ValueError(f"kind must be one of {CURVE_KINDS}, got {kind!r}")
    if not isinstance(path, ParameterPath):
        raise ValueError(f"path must be a ParameterPath, got {type(path).__name__}")
    plane = ParameterPlane(path, second)
    guess = np.asarray(guess, float)
    if guess.shape != (4,) or not np.all(np.isfinite(guess)):
        raise ValueError(f"guess must be 4 finite numbers, got {guess.tolist()}")
    start = np.asarray(start, float)
    if start.shape != (2,) or not np.all(np.isfinite(start)):
        raise ValueError(f"start must be two finite numbers (p1, p2), got {start.tolist()}")
    box = np.asarray(bounds, float)
    if box.shape != (2, 2) or not np.all(box[:, 0] < box[:, 1]):
        raise ValueError(f"bounds must be [[lo1, hi1], [lo2, hi2]] with lo < hi, got {bounds!r}")
    if not _inside(start, box):
        raise ValueError(f"start {start.tolist()} lies outside bounds {box.tolist()}")
    if not (0 < ds_min <= ds <= ds_max):
        raise ValueError(f"need 0 < ds_min <= ds <= ds_max, got {ds_min}, {ds}, {ds_max}")
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 1:
        raise ValueError(f"max_points must be an integer >= 1, got {max_points!r}")
    return plane, guess, start, box


def continue_curve(
    model: str | VectorField,
    kind: str,
    path: ParameterPath,
    second: str,
    guess,
    start,
    period: int = 1,
    *,
    bounds,
    ds: float = 0.01,
    ds_min: float = 1e-6,
    ds_max: float = 0.05,
    max_points: int = 200,
    tol: float = 1e-10,
    max_iter: int = 10,
    loc_tol: float = 1e-8,
    integrator: Integrator | None = None,
    progress=None,
) -> BifurcationCurve:
    """Continue a fold, period-doubling or Neimark-Sacker bifurcation of a period-`period`
    orbit in two parameters, both ways from its start, and label the codimension-two points
    on it (cusps, 1:1 and 1:2 resonances, fold-flips, neutral saddles).

    The curve is the zero set of a minimally augmented system on the shooting map (see
    :mod:`rotorjax._orbits.augmented`), its Jacobian by ``jax.jacfwd`` through the engine,
    followed by pseudo-arclength continuation in ``(y, p1, p2)``. The start is refined first
    at fixed ``p2``. The parameters are those of `path` with its own parameter ``p1`` and the
    field `second` of its base as ``p2`` (for the eq. (27) law, the reference's field, see
    :class:`rotorjax.ParameterPlane`).

    **Arguments:**

    - `model`: a built-in model name or a vector field.
    - `kind`: ``"fold"``, ``"period_doubling"`` or ``"neimark_sacker"``.
    - `path`: the :class:`rotorjax.ParameterPath` of ``p1`` (law ``"parameter"`` or
      ``"fixed_rotor"``); `second`: the field ``p2``.
    - `guess`: the orbit's section point near the bifurcation (4 numbers).
    - `start`: ``(p1, p2)`` near the bifurcation.
    - `period`: ``n``, the orbit's period in forcing cycles.
    - `bounds`: the parameter box ``[[lo1, hi1], [lo2, hi2]]``; the curve stops at its edge
      (a step that leaves the box is replaced by the curve's point on the edge it crossed).
    - `ds`, `ds_min`, `ds_max`: initial, smallest and largest arclength step (in ``z``).
    - `max_points`: the most points on each side of the start.
    - `tol`: Newton tolerance on ``max |[G; g]|``; `max_iter`: Newton iterations per solve.
    - `loc_tol`: location accuracy (in arclength) of the codimension-two points.
    - `integrator`: the engine settings (default :data:`SHOOTING_INTEGRATOR`).
    - `progress`: optional ``callable(point_index, p)``, called at each new point with its
      ``(p1, p2)`` (the index counts each side's points from 1).

    **Returns:**

    A :class:`rotorjax.BifurcationCurve`, its `ends` saying why each side stopped.

    **Raises:**

    `ValueError` for invalid arguments or when the start does not refine onto a bifurcation
    point; `RuntimeError` when JAX is not in float64.
    """
    require_x64()
    n = _check_period(period)
    plane, guess, start, box = _check(
        kind, path, second, guess, start, bounds, ds, ds_min, ds_max, max_points
    )
    cfg = SHOOTING_INTEGRATOR if integrator is None else integrator
    solver = CurveSolver(get_model(model), plane, kind, n, cfg, tol, max_iter)
    first = _first_point(solver, guess, start)
    control = _Control(ds, ds_min, ds_max, max_points, box, loc_tol)
    borders = (solver.b, solver.c)
    fwd = _walk(solver, first, control, progress)
    if fwd[2] == "closed":  # the forward walk went round the whole loop: nothing is behind
        return _assemble(model, solver, first, ([], [], "closed"), fwd)
    solver.b, solver.c = borders
    back_first = CurvePoint(kind, first.z, first.DF, first.J, first.orbit, n)
    back_first.tangent = -first.tangent
    b_points, b_codim, b_end = _walk(solver, back_first, control, progress)
    return _assemble(model, solver, first, (b_points, b_codim, b_end), fwd)


def curve_from_branch(branch, index: int, second: str, *, bounds, **options) -> BifurcationCurve:
    """Continue a bifurcation located on a one-parameter branch in two parameters:
    :func:`continue_curve` from ``branch.bifurcations[index]`` (its kind, period, state and
    value), ``p2`` starting at the value of `second` on the branch's path.

    **Arguments:**

    - `branch`: a :class:`rotorjax.Branch` (from :func:`rotorjax.continue_orbit` or
      :func:`rotorjax.read_branch`).
    - `index`: the position of the bifurcation in ``branch.bifurcations``.
    - `second`: the field ``p2``.
    - `bounds`, `options`: as :func:`continue_curve`.

    **Returns:**

    The :class:`rotorjax.BifurcationCurve`.

    **Raises:**

    `ValueError` for an index out of range, a bifurcation of a kind no curve follows (a
    ``branch_point``), a branch without its path, and as :func:`continue_curve`.
    """
    bifs = branch.bifurcations
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(bifs):
        raise ValueError(
            f"index must be 0..{len(bifs) - 1} (the branch's bifurcations), got {index!r}"
        )
    bif = bifs[index]
    if bif.kind not in CURVE_KINDS:
        raise ValueError(f"bifurcation {index} is a {bif.kind}: no curve follows it")
    if branch.path is None:
        raise ValueError("the branch has no parameter path")
    plane = ParameterPlane(branch.path, second)
    start = (float(bif.value), plane.start_second)
    return continue_curve(
        branch.model, bif.kind, branch.path, second, np.asarray(bif.state), start,
        bif.period, bounds=bounds, **options,
    )  # fmt: skip
