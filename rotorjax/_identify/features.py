"""Feature fits: for records that cannot be matched point by point (steady quasi-periodic or
chaotic motion, or a record whose start is unknown), match steady-state features instead:
harmonic amplitudes, or the statistics of the stroboscopic section.

The model is run from the initial state through a transient, its features over a number of
forcing cycles are compared with the record's, and the comparison is minimised by the same
Levenberg-Marquardt solve and Gauss-Newton covariance as the trajectory fit
(:mod:`rotorjax._identify.fit`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._engine import require_x64
from .._io import Record
from .._model import VectorField, get_model
from .fit import FitSettings, gauss_newton, identifiability, levenberg_marquardt
from .parameters import STATE_NAMES, resolve, with_free
from .problem import solve_segments
from .result import FitResult
from .scaling import check_omega, initial_state, setup, time_origin
from .transforms import scale_state

TWO_PI = 2 * math.pi


class Features(eqx.Module):
    """What a feature fit (:func:`rotorjax.identify_features`) matches: the steady-state
    features of a record that cannot be matched point by point (steady quasi-periodic or
    chaotic motion, or a record whose start is unknown).

    **Arguments:**

    - ``kind``: ``"harmonics"`` (the default): for each channel its mean and the amplitudes
      ``sqrt(a_n^2 + b_n^2)`` at the forcing orders ``orders`` (least-squares fit of ``c + sum
      a_n cos(n tau) + b_n sin(n tau)``; phase-free, so neither the initial state nor the
      unbalance phase matter); ``"section"``: the mean and the standard deviation of each
      channel over the points of the stroboscopic section ``tau = 2 pi k`` (interpolated in
      the record);
    - ``orders``: the forcing orders of ``"harmonics"`` (positive integers; ``(1, 2, 3)``).

    **Raises:** ``ValueError`` for another ``kind``, or orders that are not positive
    integers.
    """

    kind: str = eqx.field(default="harmonics", static=True)
    orders: tuple = eqx.field(default=(1, 2, 3), static=True)

    def __check_init__(self):
        if self.kind not in ("harmonics", "section"):
            raise ValueError(f"features kind must be 'harmonics' or 'section', got {self.kind!r}")
        if self.kind == "harmonics" and not (
            self.orders and all(isinstance(n, int) and n >= 1 for n in self.orders)
        ):
            raise ValueError(f"features orders must be positive integers, got {self.orders!r}")

    def __call__(self, tau, xy, section=None):
        """The feature vector of samples ``xy`` ``(N, 2)`` at ``tau`` ``(N,)`` (traceable);
        ``section``: the (static) integers ``k`` of the section points ``tau = 2 pi k``."""
        if self.kind == "harmonics":
            cols = [jnp.ones_like(tau)]
            for n in self.orders:
                cols += [jnp.cos(n * tau), jnp.sin(n * tau)]
            basis = jnp.stack(cols, axis=-1)
            coef = jnp.linalg.lstsq(basis, xy)[0]  # (1 + 2 n_orders, 2)
            amp = jnp.sqrt(coef[1::2] ** 2 + coef[2::2] ** 2)
            return jnp.concatenate([coef[:1], amp], axis=0).T.reshape(-1)
        k = jnp.asarray(section, float)
        pts = jnp.stack([jnp.interp(TWO_PI * k, tau, xy[:, c]) for c in range(2)], axis=-1)
        return jnp.concatenate([pts.mean(axis=0), pts.std(axis=0)])


class FeatureProblem(eqx.Module):
    """The least-squares problem of one feature fit (everything its residual needs). Its
    arrays are closed over by the compiled fit, as constants."""

    field: Callable
    features: Features
    units: str
    omega: float | None
    free: tuple
    transforms: tuple
    base: dict  # every parameter's value (the free ones overwritten)
    time0: float  # the record time at which tau = tau0
    data_time: jax.Array
    data_xy: jax.Array
    grid: np.ndarray  # the model's sampling times after the transient, tau - tau0
    sim_k: np.ndarray  # the section points k of the simulation ...
    data_k: np.ndarray  # ... and of the record
    scale: float  # the record's amplitude: residuals are relative to it
    cfg: FitSettings

    def values(self, theta):
        """Every parameter's value, the free ones at ``theta``."""
        return with_free(self.base, self.free, theta)

    def residual(self, theta):
        """The model's features minus the record's, relative to the record's amplitude."""
        v = self.values(theta)
        s = setup(v, self.units, self.omega)
        tau = s.tau0 + s.tau_per_t * (self.data_time - self.time0)
        target = self.features(tau, self.data_xy, self.data_k)
        tau0 = s.tau0
        ts = jnp.concatenate([tau0[None], tau0 + jnp.asarray(self.grid)])
        y0 = initial_state(v, s)[None]
        ys = solve_segments(self.field, s.params, ts[None], y0, self.cfg)[0, 1:]
        sim = self.features(ts[1:], ys[:, jnp.array([0, 2])] / s.u_per_x, self.sim_k)
        return (sim - target) / self.scale

    def to_natural(self, z):
        """``theta`` at the optimiser's coordinates ``z``."""
        return jnp.stack([t.to_natural(z[i]) for i, t in enumerate(self.transforms)])


def _check_cycles(transient_cycles, record_cycles, samples_per_cycle) -> None:
    for name, v in (
        ("transient_cycles", transient_cycles),
        ("record_cycles", record_cycles),
        ("samples_per_cycle", samples_per_cycle),
    ):
        if not (isinstance(v, int) and v >= (0 if name == "transient_cycles" else 1)):
            raise ValueError(f"{name} must be a {'non-negative' if v == 0 else 'positive'} int")


def _feature_problem(model, record, free, features, fixed, init, bounds, omega, cycles, settings):
    """The :class:`FeatureProblem` of a fit and its start ``z0`` (checked; ``cycles``:
    ``(transient_cycles, record_cycles, samples_per_cycle)``)."""
    if not isinstance(record, Record):
        raise ValueError(f"record must be a Record (see read_record), got {type(record).__name__}")
    field = get_model(model)
    omega = check_omega(record.units, omega)
    if record.units == "physical" and not omega > 0:
        raise ValueError("identify_features needs a forced record (omega > 0)")
    _check_cycles(*cycles)
    transient_cycles, record_cycles, samples_per_cycle = cycles
    free, values, transforms = resolve(record.units, record, free, fixed, init, bounds)
    scale = float(np.max(np.std(record.data, axis=0)))
    st = setup({n: jnp.asarray(v) for n, v in values.items()}, record.units, omega)
    scale_state(transforms, scale, float(st.tau_per_t))
    time0 = time_origin(record.units, float(record.time[0]))
    n_sim = record_cycles * samples_per_cycle
    tau_start = float(st.tau0) + float(st.tau_per_t) * (record.time - time0)
    data_k = np.arange(np.ceil(tau_start[0] / TWO_PI), np.floor(tau_start[-1] / TWO_PI) + 1)
    if features.kind == "section" and len(data_k) < 2:
        raise ValueError(f"{record.source}: the record spans fewer than 2 forcing cycles")
    problem = FeatureProblem(
        field=field,
        features=features,
        units=record.units,
        omega=omega,
        free=free,
        transforms=tuple(transforms[n] for n in free),
        base={n: jnp.asarray(v) for n, v in values.items()},
        time0=time0,
        data_time=jnp.asarray(record.time),
        data_xy=jnp.asarray(record.data),
        grid=TWO_PI * (transient_cycles + np.arange(n_sim) / samples_per_cycle),
        sim_k=transient_cycles + np.arange(record_cycles),
        data_k=data_k,
        scale=scale,
        cfg=settings,
    )
    z0 = jnp.asarray([transforms[n].to_free(values[n], n) for n in free])
    return problem, z0


def _fit_features(problem: FeatureProblem, z0):
    """Levenberg-Marquardt from ``z0``: ``(solution, residual at the optimum)`` as numpy."""

    @jax.jit
    def run(z):
        sol = levenberg_marquardt(problem.residual, problem.to_natural, z, problem.cfg)
        return sol, problem.residual(sol.theta)

    sol, r = run(z0)
    return type(sol)(*(np.asarray(a) for a in sol)), np.asarray(r)


def _feature_result(problem: FeatureProblem, sol, r, name: str) -> FitResult:
    theta, free = sol.theta, problem.free
    gn = gauss_newton(sol.jac, sol.dmap, theta, r, r.shape[0])
    v = problem.values(theta)
    cost = 0.5 * float(np.sum(r * r))
    return FitResult(
        names=free,
        estimates={n: float(theta[i]) for i, n in enumerate(free)},
        values={n: float(x) for n, x in v.items()},
        **identifiability(gn, theta, free, (*STATE_NAMES, "phase")),
        residual=float(np.sqrt(np.mean(r * r)) * problem.scale),
        cost=cost,
        iterations=int(sol.steps),
        converged=bool(sol.converged),
        start_costs=np.asarray([cost]),
        segment_states=np.asarray(initial_state(v, setup(v, problem.units, problem.omega)))[None],
        max_defect=0.0,
        model=name,
    )


def identify_features(
    model: str | VectorField,
    record: Record,
    free: Sequence[str],
    *,
    features: Features | None = None,
    fixed: Mapping[str, float] | None = None,
    init: Mapping[str, float] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    omega: float | None = None,
    transient_cycles: int = 200,
    record_cycles: int = 50,
    samples_per_cycle: int = 32,
    settings: FitSettings | None = None,
) -> FitResult:
    """Fit a model to a steady forced record by its features instead of its samples, for
    motion that cannot be matched point by point (quasi-periodic or chaotic, or whose start
    is unknown).

    The model is run from the initial state ``u0, up0, v0, vp0`` (default: the record's first
    samples) through ``transient_cycles`` forcing cycles; its :class:`rotorjax.Features` over
    ``record_cycles`` cycles (``samples_per_cycle`` points each) are matched to the record's
    by Levenberg-Marquardt.

    **Arguments:**

    - ``model``, ``record``, ``free``, ``fixed``, ``init``, ``bounds``, ``omega``,
      ``settings``: as :func:`rotorjax.identify` takes them; the record must be forced (a
      scaled record, or a physical one with ``omega > 0``);
    - ``features``: what is matched (:class:`rotorjax.Features`; harmonics of orders 1-3);
    - ``transient_cycles`` (``>= 0``), ``record_cycles``, ``samples_per_cycle`` (``>= 1``):
      the simulated transient and the simulated stretch whose features are compared.

    **Returns:** a :class:`rotorjax.FitResult`: standard errors from the feature residual's
    variance (``NaN`` when there are no more features than determined parameters), one
    start, one segment, no adequacy check.

    **Raises:** ``ValueError`` for a record that is not a :class:`rotorjax.Record`, a free
    oscillation (``omega = 0``), cycle counts out of range, a section fit of a record shorter
    than 2 forcing cycles, and what :func:`rotorjax.identify` refuses about the parameters.
    """
    require_x64()
    settings = FitSettings() if settings is None else settings
    features = Features() if features is None else features
    cycles = (transient_cycles, record_cycles, samples_per_cycle)
    problem, z0 = _feature_problem(
        model, record, free, features, fixed, init, bounds, omega, cycles, settings
    )
    sol, r = _fit_features(problem, z0)
    name = model if isinstance(model, str) else getattr(model, "__name__", "user model")
    return _feature_result(problem, sol, r, name)
