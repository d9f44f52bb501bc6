"""Differentiable parameter identification: fit a rotor model to a measured record, point by
point (:func:`identify`).

The fit simulates the chosen model (``coupled``, eq. (18), or ``exact``, eq. (11) of the seed
paper; any ``f(tau, y, params)`` works) at the record's own sampling times and minimises the
sum of squared differences between the simulated and the measured disk-centre motion with
optimistix's Levenberg-Marquardt, differentiating through the diffrax solve in forward mode.
This module is the entry point: it builds the problem (:mod:`.problem`), runs every start
(:mod:`.fit`), keeps the best, and adds the checks of :mod:`.diagnostics` (the exact model
fitted beside an approximate one, the parametric bootstrap), which refit through
:func:`identify` itself.
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._engine import require_x64
from .._io import Record, check_count
from .._model import VectorField
from .diagnostics import bootstrap_intervals, compare_models, residual_diagnostics
from .fit import FitSettings, gauss_newton, identifiability, levenberg_marquardt
from .noise import fit_noise
from .parameters import STATE_NAMES
from .problem import Problem, make_problem, starting_points
from .result import APPROXIMATE_MODELS, FitResult


def _log(msg: str) -> None:
    if os.environ.get("ROTORJAX_DEBUG"):
        print(msg, flush=True)


def _fit(problem: Problem, z0s, cfg: FitSettings):
    """Levenberg-Marquardt from every start (vmapped); each one's Jacobians at its optimum."""

    def one(z0):
        sol = levenberg_marquardt(problem.residual, problem.to_natural, z0, cfg)
        res, defect = problem.residual_parts(sol.theta)
        r = jnp.concatenate([res, problem.weight * defect])
        cost = 0.5 * jnp.sum(r * r)
        return sol.theta, cost, sol.steps, sol.converged, sol.jac, sol.dmap, res, defect

    return jax.vmap(one)(z0s)


class _Best(NamedTuple):
    """The best start of a trajectory fit (numpy), and every start's cost and outcome."""

    index: int
    theta: np.ndarray  # the free parameters, then the segment states (natural units)
    jac: np.ndarray
    dmap: np.ndarray
    res: np.ndarray  # the data residual, relative to the record's amplitude
    defect: np.ndarray  # the mismatch at the joins
    costs: np.ndarray
    steps: np.ndarray
    converged: np.ndarray


def _run_starts(problem: Problem, z0s, settings: FitSettings) -> _Best:
    tic = time.perf_counter()
    out = eqx.filter_jit(_fit)(problem, jnp.asarray(z0s), settings)
    theta, cost, steps, result, jac, dmap, res, defect = (np.asarray(a) for a in out)
    _log(f"fit: {time.perf_counter() - tic:.1f} s")
    best = int(np.nanargmin(np.where(np.isfinite(cost), cost, np.inf)))
    return _Best(
        best, theta[best], jac[best], dmap[best], res[best], defect[best], cost, steps, result
    )


def _noise_groups(problem: Problem, b: _Best):
    """Each channel's data rows of the Jacobian (in time order) and its noise model fitted to
    the residual (:mod:`.noise`), its variance relative to the residual's mean square."""
    keep = np.flatnonzero(np.asarray(problem.mask).reshape(-1) > 0)
    res = np.asarray(b.res)
    mean_sq = float(res @ res) / (2 * keep.shape[0])
    groups = []
    for c in range(2):
        rows = 2 * keep + c
        e = res[rows]
        rel = float(e @ e) / e.shape[0] / mean_sq if mean_sq > 0 else 1.0
        groups.append((rows, fit_noise(e, rel)))
    return groups


def _result(problem: Problem, b: _Best, exempt, held, model: str) -> FitResult:
    """The :class:`FitResult` of the best start (``exempt``: the names exempt from the
    practical-identifiability flag; ``held``: the components of the initial state held at
    the record's first samples; ``model`` the model's name)."""
    mask = np.asarray(problem.mask)
    keep = mask > 0
    groups = _noise_groups(problem, b)
    # s^2 from the data residual; the joins of the multiple shooting are observations too
    # (each removes one of the segment states' parameters)
    n_obs = int(mask.sum()) * 2 + b.defect.shape[0]
    gn = gauss_newton(b.jac, b.dmap, b.theta, b.res, n_obs, noise=groups)
    resid = np.asarray(b.res).reshape(*keep.shape, 2)[keep] * float(problem.scale)
    data = np.asarray(problem.data)[keep]
    names = ("x", "y") if problem.units == "physical" else ("u", "v")
    diag = residual_diagnostics(resid, data)
    n_data = 2 * mask.sum()
    seg = np.asarray(problem.initial_states(jnp.asarray(b.theta))[0])
    free = problem.free[: problem.reported]
    return FitResult(
        names=free,
        estimates={n: float(b.theta[i]) for i, n in enumerate(free)},
        values={n: float(v) for n, v in problem.values(b.theta).items()},
        **identifiability(gn, b.theta, free, exempt),
        residual=float(np.sqrt(np.sum(b.res**2) / n_data) * float(problem.scale)),
        cost=float(b.costs[b.index]),
        iterations=int(b.steps[b.index]),
        converged=bool(b.converged[b.index]),
        start_costs=b.costs,
        segment_states=seg,
        max_defect=float(np.max(np.abs(b.defect))) if b.defect.size else 0.0,
        adequacy={names[c]: d for c, d in diag.items()},
        noise={names[c]: m.as_dict() for c, (_, m) in enumerate(groups)},
        model=model,
        state_from_record=held,
    )


def _bootstrap(problem: Problem, b: _Best, record: Record, n, seed: int, refit: Callable):
    """The parametric bootstrap of the best start: the fitted motion plus noise drawn from
    each channel's noise model (:mod:`.noise`: white, or the autoregressive model of the
    residual, at the residual's variance), refitted ``n`` times by ``refit(record)``."""
    n_boot = check_count("bootstrap", n, 0, 10_000)
    ys, _, st = problem.simulate(jnp.asarray(b.theta))
    keep = np.asarray(problem.mask) > 0
    pred = np.asarray(ys[..., jnp.array([0, 2])] / st.u_per_x)[keep]
    res = np.asarray(b.res).reshape(*keep.shape, 2)[keep] * float(problem.scale)
    models = [fit_noise(res[:, c], float(np.mean(res[:, c] ** 2))) for c in range(2)]

    def draw(rng, shape):
        return np.stack([m.draw(rng, shape[0]) for m in models], axis=-1)

    def estimates(x, y):
        return refit(Record(record.time, x, y, units=record.units)).estimates

    return bootstrap_intervals(
        pred, draw, n_boot, seed, estimates, problem.free[: problem.reported]
    )


def _reporting(fit: Callable, report: Callable) -> Callable:
    """``fit`` that calls ``report()`` after each of its fits."""

    def reported(*args, **kwargs):
        out = fit(*args, **kwargs)
        report()
        return out

    return reported


def identify(
    model: str | VectorField,
    record: Record,
    free: Sequence[str],
    *,
    fixed: Mapping[str, float] | None = None,
    init: Mapping[str, float] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    omega: float | None = None,
    segments: int = 1,
    continuity_weight: float = 10.0,
    starts: int | Mapping | None = None,
    seed: int = 0,
    settings: FitSettings | None = None,
    check_model: bool | None = None,
    bootstrap: int = 0,
    initial_state: str = "fit",
    progress: Callable | None = None,
) -> FitResult:
    """Identify a rotor's parameters from a measured record: fit ``model`` to ``record`` by
    least squares, point by point, with gradients through the diffrax solve (section 7 of the
    seed paper: free oscillations, eq. (30), forced runs on the rig of eqs. (29), (31);
    models eqs. (11), (18)).

    **Arguments:**

    - ``model``: a model name (``"coupled"``, ``"exact"``, ...) or any ``f(tau, y, params)``;
    - ``record``: a :class:`rotorjax.Record`, scaled (``tau, u, v``) or physical (``t, x, y``
      in s and m);
    - ``free``: the names of the parameters to fit and report: for a scaled record ``r, he,
      hi, B0, B1, mu``, for a physical one ``L, d, m, E, T0, e, zeta_e, zeta_i, g, phase``,
      and the initial state ``u0, up0, v0, vp0`` (record units);
    - ``fixed``: values of parameters held fixed; ``init``: starting values of free ones and
      of the initial state (the rest start from the defaults: :data:`rotorjax.PAPER_RIG` for
      a physical record, ``B0 = B1 = 0`` and the rig's ``mu`` for a scaled one, a free
      damping ``he, hi, zeta_e, zeta_i`` from
      :data:`~rotorjax._identify.parameters.FREE_STARTS`, the state from the record's first
      samples and finite-difference velocities);
    - ``initial_state``: ``"fit"`` (default): the components of the initial state that are
      neither free nor fixed are fitted too, as nuisance parameters (their values in
      ``FitResult.values``; the errors of the others account for them); ``"record"``: they
      are held at the record's first samples and finite-difference velocities, whose noise
      biases every estimate (many standard errors for a densely sampled record; kept for
      comparison, and flagged in ``FitResult.warnings``);
    - ``bounds``: ``{name: (lo, hi)}`` for free parameters (logistic reparametrisation);
      positive parameters are otherwise fitted through their logarithm;
    - ``omega``: the spin speed [rad/s] of a physical record (0: a free oscillation, which
      determines only ``zeta_e + zeta_i``); omitted for a scaled record;
    - ``segments``, ``continuity_weight``: multiple shooting, each segment starting from its own
      fitted state, the joins penalised with this weight (relative to a data point);
    - ``starts``: ``None`` (one start), an int ``n`` (the start plus ``n-1`` random perturbations,
      fixed ``seed``) or ``{name: values}``; all run as one vmapped batch, the best is kept;
    - ``settings``: the ODE solve and the optimiser's termination
      (:class:`rotorjax.FitSettings`);
    - ``check_model``: also fit the exact model (eq. 11) from this fit's estimates and compare
      (``FitResult.model_check``): where a free parameter moves by more than 2 of its standard
      errors, this model cannot represent the record (a model error the free parameters
      absorb, which the residual alone does not show). Default: on for a physical record
      fitted with an approximate built-in model (``coupled``, ``uncoupled``, ``high_speed``),
      off otherwise;
    - ``bootstrap``: ``n > 0`` adds 95% intervals that do not lean on the Gauss-Newton
      linearisation (``FitResult.intervals``): a parametric bootstrap, ``n`` refits of the
      fitted motion plus fresh noise of the fit's noise model (``FitResult.noise``: white,
      or the residual's autoregressive model, at its variance; seeds ``seed + 1 ...``), the
      2.5 and 97.5 percentiles of each parameter's estimates.
    - ``progress``: optional ``callable(n, total)``, called after each fit with ``n = 1`` and
      the fits in all (the starts' fit, the exact model's of ``check_model``, the
      ``bootstrap`` refits).

    **Returns:** a :class:`rotorjax.FitResult`.

    **Raises:** ``ValueError`` for a record that is not a :class:`rotorjax.Record` or is
    constant; an unknown model or parameter name; a parameter both free and fixed, without a
    value, or out of range (``> 0``, ``>= 0``); a starting value outside its bounds (or not
    ``> 0`` for a positive parameter); ``omega`` missing for a physical record or given for a
    scaled one; too many segments for the record; bad ``starts``, ``continuity_weight``,
    ``bootstrap`` or ``initial_state``.
    """
    require_x64()
    settings = FitSettings() if settings is None else settings
    if isinstance(starts, Mapping):  # the first of each parameter's starts is its init
        init = {**dict(init or {}), **{k: np.atleast_1d(v)[0] for k, v in starts.items()}}
    problem, zp, tail = make_problem(
        model, record, free, fixed, init, bounds, omega, segments, continuity_weight, settings,
        initial_state,
    )  # fmt: skip
    reported = problem.free[: problem.reported]
    z0s = starting_points(zp, problem.transforms, starts, reported, seed)
    z0s = np.concatenate([z0s, np.repeat(tail[None], len(z0s), axis=0)], axis=1)
    best = _run_starts(problem, z0s, settings)
    held = tuple(n for n in STATE_NAMES if n not in problem.free and n not in (fixed or {}))
    name = model if isinstance(model, str) else getattr(model, "__name__", "user model")
    fit = _result(problem, best, (*STATE_NAMES, "phase"), held, name)
    state = {n: fit.values[n] for n in problem.free[problem.reported :]}
    refit = functools.partial(
        identify, free=reported, fixed=fixed, bounds=bounds, omega=omega, segments=segments,
        continuity_weight=continuity_weight, settings=settings, check_model=False,
        init={**dict(init or {}), **fit.estimates, **state}, initial_state=initial_state,
    )  # fmt: skip
    if check_model is None:
        approximate = isinstance(model, str) and model in APPROXIMATE_MODELS
        check_model = approximate and record.units == "physical"
    if check_model and model == "exact":
        check_model = False  # the fit already uses the exact model
    fits = 1 + bool(check_model) + int(bootstrap)
    report = (lambda: None) if progress is None else (lambda: progress(1, fits))
    report()  # the starts' fit
    if check_model:
        check = compare_models(fit, _reporting(refit, report)("exact", record))
        fit = eqx.tree_at(lambda f: f.model_check, fit, check)
    if bootstrap:
        again = _reporting(functools.partial(refit, model), report)
        intervals = _bootstrap(problem, best, record, bootstrap, seed, again)
        fit = eqx.tree_at(lambda f: f.intervals, fit, intervals)
    return fit
