"""Pseudo-arclength continuation of periodic orbits, with their multipliers and bifurcations.

A period-``n`` orbit is a zero of ``G(y, lam) = P^n(y; p(lam)) - y``, ``P`` the stroboscopic
Poincare map of :mod:`rotorjax._orbits` and ``p(lam)`` a one-parameter family of rotor
parameters: one field varied with the others fixed, or the fixed-rotor law of eq. (27) of the
seed paper (:func:`rotorjax.fixed_rotor_path`). The branch is followed in arclength (Keller's
pseudo-arclength predictor-corrector), so it turns round folds and shows the unstable middle
branch of a hardening frequency response. ``DG`` (4 x 5) comes from ``jax.jacfwd`` through
the engine. Along the branch the Floquet multipliers are monitored and each bifurcation is
located by regula falsi on its test function and labelled:

- ``fold``: a turning point in ``lam`` (a multiplier at ``+1``, ``det(DP^n - I) = 0``);
- ``period_doubling``: a multiplier at ``-1`` (``det(DP^n + I) = 0``); a branch of period
  ``n`` that turns where it collapses onto an orbit of period ``n/2`` *ends* at a period
  doubling of that orbit (reported with the half-period orbit's multipliers);
- ``neimark_sacker``: a complex pair on the unit circle (the bialternate test function
  ``prod_{i<j} (mu_i mu_j - 1) = 0`` with the critical pair complex);
- ``branch_point``: ``det(DP^n - I)`` changes sign without a turn.

Branches are written to and read from HDF5 (:func:`write_branch`, :func:`read_branch`).
"""

from __future__ import annotations

import json
import math
import os

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Complex, Float

from .._engine import Integrator, Status, require_x64, simulate
from .._model import (
    MODELS,
    PARAM_NAMES,
    Params,
    VectorField,
    fixed_rotor_path,
    get_model,
    model_name,
)
from .shooting import (
    BRANCH_POINT,
    FOLD,
    NEIMARK_SACKER,
    PERIOD_DOUBLING,
    SHOOTING_INTEGRATOR,
    _check_period,
    floquet_multipliers,
    is_real,
    map_lane,
)

LAWS = ("parameter", "fixed_rotor")


class ParameterPath(eqx.Module):
    """ParameterPath(base, name="r", law="parameter")

    A one-parameter family of rotor parameters ``lam -> Params``, traceable (so ``jax.jacfwd``
    differentiates through it):

    - ``law="parameter"``: ``base`` with the field ``name`` set to ``lam``;
    - ``law="fixed_rotor"``: one physical rotor at speed ratio ``r = lam``, ``base`` its
      parameters at a reference speed: ``he, hi, B1 ~ 1/r``, ``B0 ~ 1/r^3`` (eq. 17), the law
      of :func:`rotorjax.fixed_rotor_path` and, with ``base = Params(3.5, 0.05, 0, 0.045,
      0.179)``, eq. (27) of the seed paper.

    Use :meth:`single` and :meth:`fixed_rotor` to build one.
    """

    base: Params
    name: str = eqx.field(default="r", static=True)
    law: str = eqx.field(default="parameter", static=True)

    def __check_init__(self):
        if self.law not in LAWS:
            raise ValueError(f"unknown path law {self.law!r}: choose one of {LAWS}")
        if self.name not in PARAM_NAMES:
            raise ValueError(
                f"unknown parameter {self.name!r}: choose one of {', '.join(PARAM_NAMES)}"
            )
        if self.law == "fixed_rotor" and self.name != "r":
            raise ValueError("the fixed_rotor law is continued in r: parameter must be 'r'")

    @classmethod
    def single(cls, base: Params, name: str) -> ParameterPath:
        """ParameterPath.single(base, name): vary the field ``name`` of ``base``."""
        return cls(base=_scalar_params(base, "base"), name=name, law="parameter")

    @classmethod
    def fixed_rotor(cls, reference: Params) -> ParameterPath:
        """ParameterPath.fixed_rotor(reference): the eq. (27) law through ``reference``."""
        return cls(base=_scalar_params(reference, "reference"), name="r", law="fixed_rotor")

    def __call__(self, lam) -> Params:
        b = self.base
        if self.law == "parameter":
            fields = b.as_dict()
            fields[self.name] = lam
            return Params(**fields)
        return fixed_rotor_path(lam, b)

    def describe(self) -> dict:
        """A JSON-able description (stored with a branch)."""
        return {
            "law": self.law,
            "parameter": self.name,
            "base": {k: float(v) for k, v in self.base.as_dict().items()},
        }


def _scalar_params(p: Params, what: str) -> Params:
    if p.batch_shape != ():
        raise ValueError(f"{what} params must be scalars, got batch shape {p.batch_shape}")
    return Params(**{k: jnp.asarray(v, float) for k, v in p.as_dict().items()})


# ---------------------------------------------------------------------------------------------
# The compiled kernel: G and DG at one point z = (y, lam).
# ---------------------------------------------------------------------------------------------


@eqx.filter_jit
def _evaluate(field, path, z, n, cfg):
    def fn(z):
        y1, orbit, status = map_lane(field, path(z[4]), z[:4], n, cfg)
        return y1 - z[:4], (y1 - z[:4], orbit, status)

    jac, (g, orbit, status) = jax.jacfwd(fn, has_aux=True)(z)
    return g, jac, orbit, status


class _Point:
    """A corrected point of a branch and everything measured there (host side)."""

    def __init__(self, z, g, jac, orbit, n):
        self.z = np.asarray(z, float)
        self.g = np.asarray(g)
        self.jac = np.asarray(jac)
        self.orbit = np.asarray(orbit)
        self.monodromy = self.jac[:, :4] + np.eye(4)
        self.multipliers = floquet_multipliers(self.monodromy)
        self.tangent = None
        self.n = n

    @property
    def lam(self) -> float:
        return float(self.z[4])

    def tests(self) -> dict[str, float]:
        """The test functions of the bifurcations (their zeros), and the turn ``dlam/ds``."""
        mu = self.multipliers
        pairs = [mu[i] * mu[j] - 1.0 for i in range(4) for j in range(i + 1, 4)]
        return {
            "turn": float(self.tangent[4]),
            "fold": float(np.linalg.det(self.jac[:, :4])),
            "pd": float(np.linalg.det(self.jac[:, :4] + 2.0 * np.eye(4))),
            "ns": float(np.real(np.prod(pairs))),
        }

    def subperiod_distance(self) -> tuple[float, int]:
        """``min_d |P^d(y) - y|`` over the proper divisors ``d`` of ``n`` (and that ``d``)."""
        best, arg = math.inf, self.n
        for d in range(1, self.n):
            if self.n % d == 0:
                dist = float(np.max(np.abs(self.orbit[d] - self.z[:4])))
                if dist < best:
                    best, arg = dist, d
        return best, arg

    @property
    def stable(self) -> bool:
        return bool(np.all(np.abs(self.multipliers) < 1.0))


class _Solver:
    """Newton correctors and tangents around the compiled kernel."""

    def __init__(self, field, path, n, cfg, tol, max_iter):
        self.field, self.path, self.n, self.cfg = field, path, n, cfg
        self.tol, self.max_iter = tol, max_iter
        self.evaluations = 0

    def eval(self, z):
        self.evaluations += 1
        g, jac, orbit, status = _evaluate(self.field, self.path, jnp.asarray(z), self.n, self.cfg)
        if int(status) != Status.ok:
            return None
        return np.asarray(g), np.asarray(jac), np.asarray(orbit)

    def solve_fixed(self, z0):
        """Newton in ``y`` at fixed ``lam``."""
        z = np.array(z0, float)
        for _ in range(self.max_iter + 1):
            out = self.eval(z)
            if out is None:
                return None
            g, jac, orbit = out
            if np.max(np.abs(g)) <= self.tol:
                return _Point(z, g, jac, orbit, self.n)
            try:
                dy = np.linalg.solve(jac[:, :4], -g)
            except np.linalg.LinAlgError:
                return None
            size = np.max(np.abs(dy))
            z[:4] += dy * min(1.0, 0.5 / size) if size > 0 else 0.0
        return None

    def correct(self, z_pred, normal):
        """Newton on ``[G(z); normal . (z - z_pred)] = 0``; returns (point, iterations)."""
        z = np.array(z_pred, float)
        for it in range(self.max_iter + 1):
            out = self.eval(z)
            if out is None:
                return None, it
            g, jac, orbit = out
            if np.max(np.abs(g)) <= self.tol and it > 0:
                return _Point(z, g, jac, orbit, self.n), it
            A = np.vstack([jac, normal[None, :]])
            rhs = -np.concatenate([g, [normal @ (z - z_pred)]])
            try:
                dz = np.linalg.solve(A, rhs)
            except np.linalg.LinAlgError:
                return None, it
            if not np.all(np.isfinite(dz)):
                return None, it
            z = z + dz
        return None, self.max_iter

    @staticmethod
    def tangent(point: _Point, reference) -> np.ndarray:
        """The unit null vector of ``DG`` (4 x 5), oriented along ``reference``."""
        _, _, vt = np.linalg.svd(point.jac)
        t = vt[-1]
        if float(t @ reference) < 0:
            t = -t
        return t


class BifurcationPoint(eqx.Module):
    """A located and labelled bifurcation on a branch.

    - ``kind``: ``"fold"``, ``"period_doubling"``, ``"neimark_sacker"`` or ``"branch_point"``;
    - ``value``: the continuation parameter there; ``state``: the orbit's section point;
    - ``period``: the period of the orbit that bifurcates (``n/2`` where a period-``n``
      branch ends on a period doubling of the half-period orbit);
    - ``multipliers``: that orbit's Floquet multipliers at the point (one at ``+1``, ``-1``
      or a complex pair on the unit circle);
    - ``index``: the branch point after which it lies; ``test``: the test function's
      residual at the located point;
    - ``ends_branch``: the branch stops here.
    """

    kind: str = eqx.field(static=True)
    value: float
    state: Float[Array, "4"]
    period: int = eqx.field(static=True)
    multipliers: Complex[Array, "4"]
    index: int = eqx.field(static=True)
    test: float
    ends_branch: bool = eqx.field(default=False, static=True)

    @property
    def critical(self) -> complex:
        """The multiplier closest to the unit circle."""
        mu = np.asarray(self.multipliers)
        return complex(mu[np.argmin(np.abs(np.abs(mu) - 1.0))])


class Branch(eqx.Module):
    """A continued branch of period-``n`` orbits (``N`` points).

    - ``values``: ``(N,)`` the continuation parameter; ``params``: the :class:`Params` there;
    - ``states``: ``(N, 4)`` the orbit's point on the section ``tau = 0 mod 2 pi``;
    - ``orbits``: ``(N, n, 4)`` all its section points;
    - ``multipliers``: ``(N, 4)`` complex Floquet multipliers (largest modulus first);
    - ``stable``: ``(N,)``; ``arclength``: ``(N,)`` in the ``(y, lam)`` space;
    - ``bifurcations``: the located points, in branch order;
    - ``end``: why the continuation stopped (``"stop_reached"``, ``"max_points"``,
      ``"step_failed"``, ``"period_doubling"``, ...);
    - ``model``, ``period``, ``parameter``, ``law``, ``path``: what was continued.
    """

    values: Float[Array, " N"]
    states: Float[Array, "N 4"]
    orbits: Float[Array, "N n 4"]
    multipliers: Complex[Array, "N 4"]
    stable: Bool[Array, " N"]
    arclength: Float[Array, " N"]
    params: Params
    bifurcations: tuple
    end: str = eqx.field(static=True)
    model: str = eqx.field(static=True)
    period: int = eqx.field(static=True)
    parameter: str = eqx.field(static=True)
    law: str = eqx.field(static=True)
    path: ParameterPath | None = None

    @property
    def amplitude(self) -> np.ndarray:
        """``sqrt(u^2 + v^2)`` of the section point, ``(N,)``."""
        s = np.asarray(self.states)
        return np.hypot(s[:, 0], s[:, 2])

    def bifurcations_of(self, kind: str) -> list[BifurcationPoint]:
        """The located bifurcations of one kind."""
        return [b for b in self.bifurcations if b.kind == kind]


def _locate(solver: _Solver, a: _Point, b: _Point, test: str, loc_tol: float, max_eval: int):
    """Regula falsi (Illinois) on a test function along the chord between ``a`` and ``b``.

    Points between are corrected on the hyperplane through ``a + theta (b - a)`` normal to the
    chord. Returns the located point (with tangent) or ``None``.
    """
    chord = b.z - a.z
    length = float(np.linalg.norm(chord))
    normal = chord / length
    fa, fb = a.tests()[test], b.tests()[test]
    ta, tb = 0.0, 1.0
    best = None
    side = 0
    for _ in range(max_eval):
        theta = (ta * fb - tb * fa) / (fb - fa) if fb != fa else 0.5 * (ta + tb)
        if not (ta < theta < tb):
            theta = 0.5 * (ta + tb)
        p, _ = solver.correct(a.z + theta * chord, normal)
        if p is None:
            return best
        p.tangent = solver.tangent(p, chord)
        f = p.tests()[test]
        best = p
        if (tb - ta) * length < loc_tol or f == 0.0:
            break
        if np.sign(f) == np.sign(fa):
            ta, fa = theta, f
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            tb, fb = theta, f
            if side == 1:
                fa *= 0.5
            side = 1
        if abs(theta - ta) * length < loc_tol and abs(tb - theta) * length < loc_tol:
            break
    return best


def _sub_orbit_multipliers(field, path, state, lam, d, cfg, tol, max_iter):
    """Multipliers of the period-``d`` orbit at ``lam`` (shooting from ``state``)."""
    sub = _Solver(field, path, d, cfg, tol, max_iter)
    p = sub.solve_fixed(np.concatenate([state, [lam]]))
    return None if p is None else p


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
    """continue_orbit(model, path, guess, start, stop, period=1, *, ds=0.02, ds_min=1e-6,
    ds_max=0.1, max_points=500, settle_cycles=0, tol=1e-10, max_iter=8, loc_tol=1e-7,
    bounds=None, detect=True, integrator=SHOOTING_INTEGRATOR, progress=None) -> Branch

    Follow a period-``period`` orbit of ``model`` along ``path`` from ``lam = start`` towards
    ``stop`` by pseudo-arclength continuation.

    - ``guess``: a section point near the orbit at ``start`` (``settle_cycles`` > 0: first
      integrate that many cycles from it with :func:`rotorjax.simulate` and start from there);
    - ``ds``, ``ds_min``, ``ds_max``: initial, smallest and largest arclength step (adapted to
      the corrector's iteration count; halved on failure);
    - ``tol``: Newton tolerance ``max |P^n(y) - y|``; ``loc_tol``: location accuracy (in
      arclength) of bifurcation points;
    - ``bounds``: the ``lam`` interval outside which the branch stops (default: between
      ``start`` and ``stop``); it also stops after ``max_points`` points, when a step fails
      below ``ds_min`` and where it ends on a period doubling of the half-period orbit;
    - ``detect``: locate and label bifurcations (see the module docstring);
    - ``progress``: optional ``callable(point_index, lam)``.

    Implements Keller's pseudo-arclength method with the Jacobian of the Poincare map from
    forward-mode differentiation through the engine.
    """
    require_x64()
    n = _check_period(period)
    cfg = SHOOTING_INTEGRATOR if integrator is None else integrator
    field = get_model(model)
    if not isinstance(path, ParameterPath):
        raise ValueError(f"path must be a ParameterPath, got {type(path).__name__}")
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
    lo, hi = (min(start, stop), max(start, stop)) if bounds is None else bounds
    if settle_cycles:
        traj = simulate(
            field,
            path(jnp.asarray(float(start))),
            guess,
            transient_cycles=0,
            record_cycles=int(settle_cycles),
        )
        if int(traj.status) != Status.ok:
            raise ValueError(f"the settling run from guess failed ({int(traj.status)})")
        guess = np.asarray(traj.final_state)
    solver = _Solver(field, path, n, cfg, tol, max_iter)
    first = solver.solve_fixed(np.concatenate([guess, [float(start)]]))
    if first is None:
        raise ValueError(
            f"no period-{n} orbit found from the guess at {path.name} = {start} "
            "(Newton did not converge)"
        )
    direction = np.zeros(5)
    direction[4] = 1.0 if stop > start else -1.0
    first.tangent = solver.tangent(first, direction)
    points = [first]
    arclength = [0.0]
    bifs: list[BifurcationPoint] = []
    end = "max_points"
    h = float(ds)
    while len(points) < max_points:
        prev = points[-1]
        pred = prev.z + h * prev.tangent
        new, iters = solver.correct(pred, prev.tangent)
        if new is not None:
            new.tangent = solver.tangent(new, prev.tangent)
            angle_ok = float(new.tangent @ prev.tangent) > 0.9
            jumped = n > 1 and new.subperiod_distance()[0] < 1e-7 * (1 + np.abs(new.z).max())
            if not angle_ok or jumped:
                new = None
        if new is None:
            h *= 0.5
            if h < ds_min:
                end = "step_failed"
                break
            continue
        points.append(new)
        arclength.append(arclength[-1] + float(np.linalg.norm(new.z - prev.z)))
        if progress is not None:
            progress(len(points) - 1, new.lam)
        stop_here = None
        if detect:
            found = _detect(solver, prev, new, len(points) - 2, loc_tol, tol, max_iter)
            bifs.extend(found)
            ends = [b for b in found if b.ends_branch]
            if ends:
                stop_here = ends[0].kind
        if stop_here is not None:
            end = stop_here
            break
        if not (lo <= new.lam <= hi):
            end = "stop_reached"
            break
        h = min(h * 1.3, ds_max) if iters <= 3 else (h * 0.7 if iters > 5 else h)
        h = max(h, ds_min)
    values = np.array([p.lam for p in points])
    branch_params = jax.tree_util.tree_map(np.asarray, jax.vmap(path)(jnp.asarray(values)))
    return Branch(
        values=values,
        states=np.array([p.z[:4] for p in points]),
        orbits=np.array([p.orbit for p in points]),
        multipliers=np.array([p.multipliers for p in points]),
        stable=np.array([p.stable for p in points]),
        arclength=np.array(arclength),
        params=branch_params,
        bifurcations=tuple(bifs),
        end=end,
        model=model_name(model),
        period=n,
        parameter=path.name,
        law=path.law,
        path=path,
    )


def _detect(solver, a: _Point, b: _Point, index, loc_tol, tol, max_iter):
    """Locate and label the bifurcations between two consecutive branch points."""
    ta, tb = a.tests(), b.tests()
    changed = {k for k in ta if np.sign(ta[k]) != np.sign(tb[k])}
    out = []
    scale = 1.0 + float(np.abs(b.z).max())
    if "turn" in changed:
        p = _locate(solver, a, b, "turn", loc_tol, 40)
        if p is not None:
            dist, d = p.subperiod_distance()
            if solver.n > 1 and dist < 1e-3 * scale and solver.n == 2 * d:
                sub = _sub_orbit_multipliers(
                    solver.field, solver.path, p.z[:4], p.lam, d, solver.cfg, tol, max_iter
                )
                mult = sub.multipliers if sub is not None else p.multipliers
                state = sub.z[:4] if sub is not None else p.z[:4]
                out.append(
                    BifurcationPoint(
                        kind=PERIOD_DOUBLING,
                        value=p.lam,
                        state=state,
                        period=d,
                        multipliers=mult,
                        index=index,
                        test=p.tests()["turn"],
                        ends_branch=True,
                    )
                )
                return out
            kind = FOLD if "fold" in changed or dist >= 1e-3 * scale else BRANCH_POINT
            out.append(_bif(kind, p, solver.n, index, "turn"))
    elif "fold" in changed:
        p = _locate(solver, a, b, "fold", loc_tol, 40)
        if p is not None:
            out.append(_bif(BRANCH_POINT, p, solver.n, index, "fold"))
    if "pd" in changed:
        p = _locate(solver, a, b, "pd", loc_tol, 40)
        if p is not None:
            out.append(_bif(PERIOD_DOUBLING, p, solver.n, index, "pd"))
    if "ns" in changed:
        p = _locate(solver, a, b, "ns", loc_tol, 40)
        if p is not None:
            mu = p.multipliers
            crit = mu[np.argsort(np.abs(np.abs(mu) - 1.0))[:2]]
            if not np.any(is_real(crit, 1e-6)) and abs(abs(crit[0]) - 1.0) < 1e-3:
                out.append(_bif(NEIMARK_SACKER, p, solver.n, index, "ns"))
    return sorted(out, key=lambda bp: bp.index)


def _bif(kind, p: _Point, n, index, test) -> BifurcationPoint:
    return BifurcationPoint(
        kind=kind,
        value=p.lam,
        state=p.z[:4],
        period=n,
        multipliers=p.multipliers,
        index=index,
        test=p.tests()[test],
    )


# ---------------------------------------------------------------------------------------------
# Specs (TOML) and HDF5 files of branches.
# ---------------------------------------------------------------------------------------------

SPEC_KEYS = {"model", "params", "continuation", "path", "integrator"}
CONTINUATION_KEYS = {
    "parameter",
    "start",
    "stop",
    "period",
    "guess",
    "settle_cycles",
    "ds",
    "ds_min",
    "ds_max",
    "max_points",
    "tol",
    "bounds",
}
INTEGRATOR_KEYS = {"solver", "rtol", "atol", "max_steps_per_cycle"}


class ContinuationSpec(eqx.Module):
    """A parsed continuation spec (see :func:`load_spec`)."""

    model: str = eqx.field(static=True)
    path: ParameterPath
    options: dict = eqx.field(static=True)
    integrator: Integrator = eqx.field(static=True)


def _number(table, key, where, default=None, *, positive=False):
    v = table.get(key, default)
    if v is None:
        raise ValueError(f"{where}: missing key {key!r}")
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ValueError(f"{where}.{key} must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise ValueError(f"{where}.{key} must be > 0, got {v!r}")
    return float(v)


def _params_table(table, where) -> Params:
    if not isinstance(table, dict):
        raise ValueError(f"{where} must be a table of rotor parameters")
    unknown = set(table) - set(PARAM_NAMES)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {PARAM_NAMES}")
    if "r" not in table:
        raise ValueError(f"{where}: missing key 'r'")
    values = {k: _number(table, k, where) for k in table}
    try:
        return Params(**values)
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None


def parse_spec(spec: dict, where: str = "spec") -> ContinuationSpec:
    """parse_spec(spec, where="spec") -> ContinuationSpec

    Validate a continuation spec given as a dictionary (the parsed TOML of
    :func:`load_spec`); every problem is a ``ValueError`` naming the key.
    """
    unknown = set(spec) - SPEC_KEYS
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(SPEC_KEYS)}")
    model = spec.get("model", "coupled")
    if model not in MODELS:
        raise ValueError(f"{where}.model: unknown model {model!r}, choose one of {list(MODELS)}")
    cont = spec.get("continuation")
    if not isinstance(cont, dict):
        raise ValueError(f"{where}: missing table [continuation]")
    where_c = f"{where}.continuation"
    unknown = set(cont) - CONTINUATION_KEYS
    if unknown:
        raise ValueError(f"{where_c}: unknown key(s) {sorted(unknown)}")
    path_t = spec.get("path")
    if path_t is not None:
        if not isinstance(path_t, dict):
            raise ValueError(f"{where}.path must be a table")
        law = path_t.get("law")
        if law != "fixed_rotor":
            raise ValueError(f"{where}.path.law must be 'fixed_rotor', got {law!r}")
        unknown = set(path_t) - {"law", "reference"}
        if unknown:
            raise ValueError(f"{where}.path: unknown key(s) {sorted(unknown)}")
        if "params" in spec:
            raise ValueError(f"{where}: give either [params] or [path], not both")
        ref = _params_table(path_t.get("reference"), f"{where}.path.reference")
        parameter = cont.get("parameter", "r")
        if parameter != "r":
            raise ValueError(f"{where_c}.parameter must be 'r' along a fixed_rotor path")
        path = ParameterPath.fixed_rotor(ref)
    else:
        if "params" not in spec:
            raise ValueError(f"{where}: missing table [params] (or [path])")
        base = _params_table(spec["params"], f"{where}.params")
        parameter = cont.get("parameter")
        if parameter not in PARAM_NAMES:
            raise ValueError(f"{where_c}.parameter must be one of {PARAM_NAMES}, got {parameter!r}")
        path = ParameterPath.single(base, parameter)
    opts = {
        "start": _number(cont, "start", where_c),
        "stop": _number(cont, "stop", where_c),
    }
    period = cont.get("period", 1)
    if isinstance(period, bool) or not isinstance(period, int) or period < 1:
        raise ValueError(f"{where_c}.period must be an integer >= 1, got {period!r}")
    opts["period"] = period
    guess = cont.get("guess", [0.0, 0.0, 0.0, 0.0])
    if (
        not isinstance(guess, list)
        or len(guess) != 4
        or not all(isinstance(g, int | float) and not isinstance(g, bool) for g in guess)
    ):
        raise ValueError(f"{where_c}.guess must be a list of 4 numbers, got {guess!r}")
    opts["guess"] = [float(g) for g in guess]
    settle = cont.get("settle_cycles", 0)
    if isinstance(settle, bool) or not isinstance(settle, int) or settle < 0:
        raise ValueError(f"{where_c}.settle_cycles must be an integer >= 0, got {settle!r}")
    opts["settle_cycles"] = settle
    for key, default in (("ds", 0.02), ("ds_min", 1e-6), ("ds_max", 0.1), ("tol", 1e-10)):
        opts[key] = _number(cont, key, where_c, default, positive=True)
    mp = cont.get("max_points", 500)
    if isinstance(mp, bool) or not isinstance(mp, int) or mp < 1:
        raise ValueError(f"{where_c}.max_points must be an integer >= 1, got {mp!r}")
    opts["max_points"] = mp
    if "bounds" in cont:
        b = cont["bounds"]
        if not isinstance(b, list) or len(b) != 2:
            raise ValueError(f"{where_c}.bounds must be [low, high], got {b!r}")
        lo = _number({"low": b[0]}, "low", f"{where_c}.bounds")
        hi = _number({"high": b[1]}, "high", f"{where_c}.bounds")
        if not lo < hi:
            raise ValueError(f"{where_c}.bounds must have low < high, got {b!r}")
        opts["bounds"] = (lo, hi)
    if opts["start"] == opts["stop"]:
        raise ValueError(f"{where_c}: start and stop must differ")
    integ = spec.get("integrator", {})
    if not isinstance(integ, dict):
        raise ValueError(f"{where}.integrator must be a table")
    unknown = set(integ) - INTEGRATOR_KEYS
    if unknown:
        raise ValueError(f"{where}.integrator: unknown key(s) {sorted(unknown)}")
    try:
        integrator = Integrator(
            solver=integ.get("solver", SHOOTING_INTEGRATOR.solver),
            rtol=integ.get("rtol", SHOOTING_INTEGRATOR.rtol),
            atol=integ.get("atol", SHOOTING_INTEGRATOR.atol),
            max_steps_per_cycle=integ.get(
                "max_steps_per_cycle", SHOOTING_INTEGRATOR.max_steps_per_cycle
            ),
        )
    except ValueError as err:
        raise ValueError(f"{where}.integrator: {err}") from None
    return ContinuationSpec(model=model, path=path, options=opts, integrator=integrator)


def load_spec(filename: str) -> ContinuationSpec:
    """load_spec(filename) -> ContinuationSpec

    Read a continuation spec (TOML)::

        model = "coupled"
        [params]                    # the fixed parameters (or a [path] table)
        r = 1.0
        he = 0.1
        B1 = 0.05
        [continuation]
        parameter = "r"             # the field varied
        start = 0.8
        stop = 2.0
        period = 1
        guess = [0.0, 0.0, 0.0, 0.0]
        settle_cycles = 0           # integrate from guess first
        ds = 0.02                   # ds_min, ds_max, max_points, tol, bounds = [lo, hi]
        [path]                      # instead of [params]: eq. (27), continued in r
        law = "fixed_rotor"
        reference = { r = 3.5, he = 0.05, hi = 0.0, B0 = 0.045, B1 = 0.179 }
        [integrator]                # solver, rtol, atol, max_steps_per_cycle
    """
    from .._io import load_toml

    return load_toml(filename, lambda data: parse_spec(data, where=os.path.basename(filename)))


def continue_spec(spec: ContinuationSpec, progress=None) -> Branch:
    """continue_spec(spec, progress=None) -> Branch: run :func:`continue_orbit` on a spec."""
    o = dict(spec.options)
    return continue_orbit(
        spec.model,
        spec.path,
        o.pop("guess"),
        o.pop("start"),
        o.pop("stop"),
        o.pop("period"),
        integrator=spec.integrator,
        progress=progress,
        **o,
    )


BRANCH_FORMAT = "rotorjax-branch"
BRANCH_FORMAT_VERSION = 1


def write_branch(path: str, branch: Branch, *, extra: dict | None = None) -> None:
    """write_branch(path, branch, *, extra=None)

    Write a :class:`Branch` to HDF5, whole or not at all (:func:`rotorjax._io.atomic_h5`).
    """
    from .._io import atomic_h5, environment_attrs

    with atomic_h5(path) as f:
        f.attrs["format"] = BRANCH_FORMAT
        f.attrs["format_version"] = BRANCH_FORMAT_VERSION
        for key in ("model", "period", "parameter", "law", "end"):
            f.attrs[key] = getattr(branch, key)
        f.attrs["path"] = json.dumps(branch.path.describe() if branch.path is not None else None)
        f.attrs["extra"] = json.dumps(extra or {})
        for k, v in environment_attrs().items():
            f.attrs[k] = v
        for name in ("values", "states", "orbits", "stable", "arclength"):
            f.create_dataset(name, data=np.asarray(getattr(branch, name)))
        mult = np.asarray(branch.multipliers)
        f.create_dataset("multipliers_re", data=mult.real)
        f.create_dataset("multipliers_im", data=mult.imag)
        g = f.create_group("params")
        for k, v in branch.params.as_dict().items():
            g.create_dataset(k, data=np.broadcast_to(np.asarray(v), branch.values.shape))
        b = f.create_group("bifurcations")
        bifs = branch.bifurcations
        b.create_dataset("kind", data=np.array([x.kind for x in bifs], dtype=h5py.string_dtype()))
        b.create_dataset("value", data=np.array([float(x.value) for x in bifs], float))
        b.create_dataset(
            "state", data=np.array([np.asarray(x.state) for x in bifs], float).reshape(-1, 4)
        )
        bm = np.array([np.asarray(x.multipliers) for x in bifs], complex).reshape(-1, 4)
        b.create_dataset("multipliers_re", data=bm.real)
        b.create_dataset("multipliers_im", data=bm.imag)
        for name in ("period", "index"):
            b.create_dataset(name, data=np.array([getattr(x, name) for x in bifs], int))
        b.create_dataset("test", data=np.array([float(x.test) for x in bifs], float))
        b.create_dataset("ends_branch", data=np.array([x.ends_branch for x in bifs], bool))


def read_branch(path: str) -> Branch:
    """read_branch(path) -> Branch: the inverse of :func:`write_branch`."""
    from .._io import open_checked

    with open_checked(path, BRANCH_FORMAT, BRANCH_FORMAT_VERSION, "branch") as f:
        desc = json.loads(f.attrs["path"])
        ppath = None
        if desc is not None:
            base = Params(**desc["base"])
            ppath = ParameterPath(
                base=_scalar_params(base, "base"), name=desc["parameter"], law=desc["law"]
            )
        b = f["bifurcations"]
        bm = b["multipliers_re"][()] + 1j * b["multipliers_im"][()]
        bifs = tuple(
            BifurcationPoint(
                kind=str(
                    b["kind"][i].decode() if isinstance(b["kind"][i], bytes) else b["kind"][i]
                ),
                value=float(b["value"][i]),
                state=np.asarray(b["state"][i]),
                period=int(b["period"][i]),
                multipliers=bm[i],
                index=int(b["index"][i]),
                test=float(b["test"][i]),
                ends_branch=bool(b["ends_branch"][i]),
            )
            for i in range(len(b["value"]))
        )
        return Branch(
            values=f["values"][()],
            states=f["states"][()],
            orbits=f["orbits"][()],
            multipliers=f["multipliers_re"][()] + 1j * f["multipliers_im"][()],
            stable=f["stable"][()],
            arclength=f["arclength"][()],
            params=Params(**{k: f["params"][k][()] for k in f["params"]}),
            bifurcations=bifs,
            end=str(f.attrs["end"]),
            model=str(f.attrs["model"]),
            period=int(f.attrs["period"]),
            parameter=str(f.attrs["parameter"]),
            law=str(f.attrs["law"]),
            path=ppath,
        )
