"""Differentiable parameter identification: fit a rotor model to a measured record.

The fit simulates the chosen model (``coupled``, eq. (18), or ``exact``, eq. (11) of the seed
paper; any ``f(tau, y, params)`` works) at the record's own sampling times with
``diffrax.diffeqsolve(..., saveat=SaveAt(ts=...))`` and minimises the sum of squared
differences between the simulated and the measured disk-centre motion with optimistix's
Levenberg-Marquardt, differentiating through the solver in forward mode.

**Why Levenberg-Marquardt (optimistix) and not an optax optimiser.** The problem is a small
nonlinear least-squares problem: a handful of parameters (damping, tension, unbalance, the
initial state), thousands of residuals. Levenberg-Marquardt uses that structure: its
Gauss-Newton model of the curvature converges in tens of iterations without a learning rate,
its trust region copes with the ill-scaled start, and the same Jacobian gives the Gauss-Newton
covariance, hence the standard errors. First-order optax optimisers would need thousands of
steps and tuning, and no covariance. The Jacobian is built in forward mode (``jac="fwd"``,
``diffrax.ForwardMode``): one Jacobian-vector product per parameter, cheap for a few
parameters, and free of the checkpointing of reverse mode.

**Time variable and the free decay at omega = 0.** The models are written in ``tau = omega t``
with ``r = omega / omega0``, which is singular at ``omega = 0``. A record is either

- ``"scaled"`` (columns ``tau, u, v``): simulated as it is, parameters ``r, he, hi, B0, B1, mu``;
- ``"physical"`` (columns ``t, x, y`` in s and m) of the rotor ``L, d, m, E, T0, e, zeta_e,
  zeta_i, g`` (defaults: the rig of section 7, :data:`PAPER_RIG`) spinning at ``omega`` [rad/s]:
  for ``omega > 0``, ``tau = omega (t - t_0) + phase`` (``phase`` the unbalance phase at the
  first sample) and the parameters are those of :meth:`PhysicalRotor.params`; for a free
  oscillation at ``omega = 0`` the time scale is ``omega0`` instead: ``tau = omega0 (t - t_0)``,
  ``r = 1``, ``B1 = 0`` (no unbalance force), ``B0 = sqrt(mu) g / (omega0^2 L)`` (the disk
  weight), and since the internal-damping cross terms of eq. (9) scale with the spin speed they
  vanish: ``hi = 0``, ``he = 2 (zeta_e + zeta_i)``. A free decay therefore identifies only
  ``zeta_e + zeta_i``; a forced record separates them. Motion maps by eq. (15):
  ``u = sqrt(mu) x / (r L)``.

The initial state's components are parameters named ``u0, up0, v0, vp0`` in the record's own
units (``u, u', v, v'`` of a scaled record; ``x, xdot, y, ydot`` in m, m/s of a physical one).
Unset, the positions are the first samples and the velocities a finite-difference estimate
from the first samples.

Bounds are respected by reparametrisation: positive parameters are fitted as their logarithm,
parameters given ``bounds=(lo, hi)`` through a logistic map. Several starting points run as one
vmapped batch and the best is kept. Multiple shooting (``segments > 1``) gives each segment its
own initial state and penalises the mismatch at the joins, for long or sensitive records where
one long shot cannot converge. Records that cannot be matched point by point (quasi-periodic or
chaotic steady motion) are fitted by steady-state features in :func:`identify_features`.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping, Sequence

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .._engine import SOLVERS, require_x64
from .._io import Record
from .._model import DEFAULT_MU, Params, VectorField, get_model
from ..paper import PAPER_RIG

#: The rig of section 7 of the seed paper (eqs. 29, 31): the defaults of a physical fit.
#: The defaults of a scaled fit (``r`` has none: it must be given).
SCALED_DEFAULTS = {"he": 0.0, "hi": 0.0, "B0": 0.0, "B1": 0.0, "mu": DEFAULT_MU}
STATE_NAMES = ("u0", "up0", "v0", "vp0")
SCALED_NAMES = ("r", "he", "hi", "B0", "B1", "mu")
PHYSICAL_NAMES = tuple(PAPER_RIG)
#: Fitted through their logarithm (so they stay positive).
LOG_PARAMS = frozenset({"r", "he", "hi", "mu", "L", "d", "m", "E", "T0", "e", "zeta_e", "zeta_i"})
#: How many first samples estimate the initial velocity.
VELOCITY_SAMPLES = 5


def _log(msg: str) -> None:
    if os.environ.get("ROTORJAX_DEBUG"):
        print(msg, flush=True)


def parameter_names(units: str) -> tuple[str, ...]:
    """The names a fit of a ``units`` record accepts (model parameters, then the state)."""
    if units == "scaled":
        return SCALED_NAMES + STATE_NAMES
    if units == "physical":
        return PHYSICAL_NAMES + STATE_NAMES
    raise ValueError(f"units must be 'scaled' or 'physical', got {units!r}")


class FitSettings(eqx.Module):
    """FitSettings(solver="tsit5", rtol=1e-8, atol=1e-10, max_ode_steps=100_000,
    fit_rtol=1e-6, fit_atol=1e-6, max_iterations=200)

    The ODE solve inside the fit (a diffrax solver name, its tolerances and step budget) and
    the Levenberg-Marquardt termination (relative/absolute tolerances, iteration budget).
    """

    solver: str = eqx.field(default="tsit5", static=True)
    rtol: float = eqx.field(default=1e-8, static=True)
    atol: float = eqx.field(default=1e-10, static=True)
    max_ode_steps: int = eqx.field(default=100_000, static=True)
    fit_rtol: float = eqx.field(default=1e-6, static=True)
    fit_atol: float = eqx.field(default=1e-6, static=True)
    max_iterations: int = eqx.field(default=200, static=True)

    def __check_init__(self):
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown solver {self.solver!r}: choose one of {', '.join(SOLVERS)}")
        for name in ("rtol", "atol", "fit_rtol", "fit_atol"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        for name in ("max_ode_steps", "max_iterations"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v > 0):
                raise ValueError(f"{name} must be a positive integer, got {v!r}")


class FitResult(eqx.Module):
    """The result of :func:`identify` / :func:`identify_features`.

    - ``estimates``, ``stderr``: ``{name: float}`` for the free parameters (standard errors
      from the Gauss-Newton covariance ``s^2 (J^T J)^-1``, ``s^2`` the residual variance);
    - ``values``: every parameter of the fit (free and fixed) at the estimate;
    - ``covariance``: ``(p, p)`` of the free parameters, in the order of ``names``;
    - ``residual``: RMS of the data residual in the record's units; ``cost``: half the sum of
      the squared (normalised) residuals the optimiser minimised;
    - ``iterations``, ``converged``: of the best start (``converged``: Levenberg-Marquardt met
      its tolerances, which a local minimum does too: compare ``residual`` with the noise);
      ``start_costs``: every start's cost;
    - ``segment_states``: ``(segments, 4)`` the initial state of each shooting segment in the
      model's scaled units; ``max_defect``: the largest mismatch at a join, relative to the
      record's amplitude;
    - ``identifiable``: ``{name: bool}``: whether the data determine the parameter (its
      standard error is ``inf`` where not); ``condition_number``: of the Jacobian in relative
      units (``inf`` when rank deficient); ``null_space``: the parameter directions the data
      do not see, each ``{name: weight}`` in natural units (largest weight 1);
      ``combinations``: what the data do determine among the unidentifiable parameters, each
      ``{"expression", "value", "stderr"}`` (e.g. ``zeta_e + zeta_i``); see
      :func:`gauss_newton`.
    """

    names: tuple[str, ...] = eqx.field(static=True)
    estimates: dict
    stderr: dict
    values: dict
    covariance: np.ndarray
    residual: float
    cost: float
    iterations: int
    converged: bool
    start_costs: np.ndarray
    segment_states: np.ndarray
    max_defect: float
    identifiable: dict = eqx.field(default_factory=dict)
    condition_number: float = math.nan
    null_space: tuple = ()
    combinations: tuple = ()
    adequacy: dict = eqx.field(default_factory=dict)
    model_check: dict = eqx.field(default_factory=dict)
    intervals: dict = eqx.field(default_factory=dict)

    @property
    def adequate(self) -> bool:
        """Whether the model represents the record: the residual is the record's noise on
        every channel (:func:`residual_diagnostics`) and, where the exact model was fitted
        beside it, the estimates agree with its (:func:`compare_models`). True when not
        measured."""
        ok = all(d["adequate"] for d in self.adequacy.values())
        return ok and bool(self.model_check.get("adequate", True))

    @property
    def warnings(self) -> list[str]:
        """One sentence per parameter (or combination) the data do not determine."""
        out = []
        lost = [n for n, ok in self.identifiable.items() if not ok]
        if lost:
            text = ", ".join(lost)
            out.append(f"not identifiable from this record: {text} (standard error inf)")
        for ch, d in self.adequacy.items():
            if not d["adequate"]:
                out.append(
                    f"the model does not represent the record: the {ch} residual is "
                    f"{d['ratio']:.3g}x the noise level, lag-1 autocorrelation "
                    f"{d['autocorrelation']:.2f} (structured, not noise); the estimates and "
                    "their errors are not to be trusted (another model, e.g. exact?)"
                )
        mc = self.model_check
        if mc and not mc["adequate"]:
            worst = max(mc["shifts"], key=lambda n: abs(mc["shifts"][n]))
            out.append(
                f"model error: the {mc['reference']} model (eq. 11) moves {worst} by "
                f"{mc['shifts'][worst]:+.3g} standard errors "
                f"(to {mc['reference_estimates'][worst]:.8g}): at this record's amplitude the "
                "approximate model changes the estimates by more than their errors; for a "
                f"physical rotor fit the {mc['reference']} model"
            )
        for c in self.combinations:
            out.append(
                f"only {c['expression']} is determined: {c['value']:.8g} +- {c['stderr']:.3g}"
            )
        return out

    def as_dict(self) -> dict:
        """A JSON-ready summary (the keys of ``rotorjax identify --json``)."""
        return {
            "estimates": dict(self.estimates),
            "stderr": dict(self.stderr),
            "values": dict(self.values),
            "residual": self.residual,
            "cost": self.cost,
            "iterations": self.iterations,
            "converged": self.converged,
            "start_costs": [float(c) for c in self.start_costs],
            "max_defect": self.max_defect,
            "identifiable": dict(self.identifiable),
            "condition_number": self.condition_number,
            "null_space": [dict(v) for v in self.null_space],
            "combinations": [dict(c) for c in self.combinations],
            "adequate": self.adequate,
            "adequacy": {k: dict(v) for k, v in self.adequacy.items()},
            "model_check": dict(self.model_check),
            "intervals": {k: list(v) for k, v in self.intervals.items()},
            "warnings": self.warnings,
        }


# ---------------------------------------------------------------------------------------------
# Parameters: names, defaults, transforms.
# ---------------------------------------------------------------------------------------------


class _Transform(eqx.Module):
    kind: str = eqx.field(static=True)  # "id", "log", "logistic"
    lo: float = 0.0
    hi: float = 1.0
    scale: float = 1.0  # "id": natural = scale * z

    def __post_init__(self):
        # arrays, not Python floats: jit traces them, so one compiled fit serves every record
        for name in ("lo", "hi", "scale"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), float))

    def to_natural(self, z):
        if self.kind == "log":
            return jnp.exp(z)
        if self.kind == "logistic":
            return self.lo + (self.hi - self.lo) * jax.nn.sigmoid(z)
        return self.scale * z

    def to_free(self, value: float, name: str) -> float:
        if self.kind == "log":
            if not value > 0:
                raise ValueError(
                    f"parameter {name!r}: a free positive parameter needs a starting value > 0, "
                    f"got {value!r}"
                )
            return math.log(value)
        if self.kind == "logistic":
            if not float(self.lo) < value < float(self.hi):
                raise ValueError(
                    f"parameter {name!r}: starting value {value!r} outside its bounds "
                    f"({float(self.lo)!r}, {float(self.hi)!r})"
                )
            q = (value - float(self.lo)) / float(self.hi - self.lo)
            return math.log(q / (1 - q))
        return float(value) / float(self.scale)


def _transform(name: str, bounds: Mapping) -> _Transform:
    if name in bounds:
        b = bounds[name]
        try:
            lo, hi = (float(v) for v in b)
        except (TypeError, ValueError):
            raise ValueError(f"bounds[{name!r}] must be a pair (lo, hi), got {b!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"bounds[{name!r}] must be finite with lo < hi, got {b!r}")
        if name in LOG_PARAMS and lo < 0:
            raise ValueError(f"bounds[{name!r}]: {name!r} cannot be negative, got {b!r}")
        return _Transform("logistic", lo, hi)
    return _Transform("log" if name in LOG_PARAMS else "id")


def initial_velocity(t, s, n: int = VELOCITY_SAMPLES) -> float:
    """initial_velocity(t, s, n=5)

    A finite-difference estimate of ``ds/dt`` at ``t[0]``: the slope at ``t[0]`` of the
    least-squares quadratic through the first ``n`` samples.
    """
    t = np.asarray(t[:n], float)
    s = np.asarray(s[:n], float)
    if len(t) < 3:
        return float((s[-1] - s[0]) / (t[-1] - t[0]))
    c = np.polyfit(t - t[0], s, 2)
    return float(c[1])


#: Parameters that must be > 0 (and those that must be >= 0).
POSITIVE = frozenset({"r", "mu", "L", "d", "m", "E", "T0", "g"})
NONNEGATIVE = frozenset({"he", "hi", "e", "zeta_e", "zeta_i"})


def _complete(units: str, given: Mapping[str, float]) -> dict[str, float]:
    """Every parameter of a ``units`` fit: ``given``, else its default; checked and float."""
    allowed = parameter_names(units)
    defaults = dict(SCALED_DEFAULTS if units == "scaled" else PAPER_RIG)
    values = {}
    for n in allowed:
        if n in given:
            v = given[n]
        elif n in defaults:
            v = defaults[n]
        else:
            raise ValueError(f"parameter {n!r} needs a value: give it in fixed or init")
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {n!r} must be a number, got {v!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"parameter {n!r} must be finite, got {v!r}")
        if n in POSITIVE and not v > 0:
            raise ValueError(f"parameter {n!r} must be > 0, got {v!r}")
        if n in NONNEGATIVE and not v >= 0:
            raise ValueError(f"parameter {n!r} must be >= 0, got {v!r}")
        values[n] = v
    return values


def _resolve(units, record: Record | None, free, fixed, init, bounds, state0=None):
    """Check names; return (free names, {name: start value}, {name: fixed value}, transforms)."""
    allowed = parameter_names(units)
    free = tuple(free)
    fixed = dict(fixed or {})
    init = dict(init or {})
    bounds = dict(bounds or {})
    for what, names in (("free", free), ("fixed", fixed), ("init", init), ("bounds", bounds)):
        for n in names:
            if n not in allowed:
                raise ValueError(
                    f"unknown parameter {n!r} in {what} for a {units} record: choose from "
                    f"{', '.join(allowed)}"
                )
    if len(set(free)) != len(free):
        raise ValueError(f"free parameters listed twice: {list(free)}")
    if not free:
        raise ValueError("free: at least one parameter must be free")
    both = [n for n in free if n in fixed]
    if both:
        raise ValueError(f"parameter(s) {', '.join(both)} given as both free and fixed")
    for n in init:
        if n not in free:
            raise ValueError(f"init[{n!r}]: only free parameters take a starting value")
    for n in bounds:
        if n not in free:
            raise ValueError(f"bounds[{n!r}]: only free parameters take bounds")
    defaults = {}
    if state0 is not None:
        defaults.update(zip(STATE_NAMES, state0, strict=True))
    elif record is not None:
        t, x, y = record.time, record.x, record.y
        defaults.update(
            u0=float(x[0]), up0=initial_velocity(t, x), v0=float(y[0]), vp0=initial_velocity(t, y)
        )
    values = _complete(units, {**defaults, **init, **fixed})
    transforms = {n: _transform(n, bounds) for n in free}
    return free, values, transforms


# ---------------------------------------------------------------------------------------------
# From the parameters to the simulated record.
# ---------------------------------------------------------------------------------------------


Array = jax.Array


class _Setup(eqx.Module):
    """The model's parameters and the maps between the record and the model's state."""

    params: Params
    tau_per_t: Array
    tau0: Array  # tau at the record's first sample
    u_per_x: Array  # model position per record position
    up_per_xdot: Array  # model velocity per record velocity


def _setup(values: dict, units: str, omega: float | None) -> _Setup:
    """Model parameters at the values (traceable: jnp only); see the module docstring."""
    one = jnp.asarray(1.0)
    if units == "scaled":
        p = Params(**{n: values[n] for n in SCALED_NAMES})
        return _Setup(p, one, jnp.asarray(0.0), one, one)
    v = values
    area = jnp.pi / 4 * v["d"] ** 2
    mu = v["E"] * area / (2 * v["T0"])
    omega0 = jnp.sqrt(2 * v["T0"] / (v["m"] * v["L"]))
    sqmu = jnp.sqrt(mu)
    if omega is not None and omega > 0:
        r = omega / omega0
        p = Params(
            r=r,
            he=2 * v["zeta_e"] / r,
            hi=2 * v["zeta_i"] / r,
            B0=sqmu / r * v["g"] / (omega**2 * v["L"]),
            B1=sqmu / r * v["e"] / v["L"],
            mu=mu,
        )
        tau_per_t, tau0 = jnp.asarray(float(omega)), v["phase"] + 0.0 * omega0
    else:
        r = one
        p = Params(
            r=r,
            he=2 * (v["zeta_e"] + v["zeta_i"]),
            hi=0.0 * v["zeta_i"],
            B0=sqmu * v["g"] / (omega0**2 * v["L"]),
            B1=0.0 * v["e"],
            mu=mu,
        )
        tau_per_t, tau0 = omega0, 0.0 * omega0
    u_per_x = sqmu / (r * v["L"])
    return _Setup(p, tau_per_t, tau0, u_per_x, u_per_x / tau_per_t)


def _state(v: Mapping, st: _Setup):
    """The initial state ``u0, up0, v0, vp0`` (record units) in the model's units."""
    return jnp.stack(
        [
            v["u0"] * st.u_per_x,
            v["up0"] * st.up_per_xdot,
            v["v0"] * st.u_per_x,
            v["vp0"] * st.up_per_xdot,
        ]
    )


def _time_origin(units: str, first_time):
    """The record time at which ``tau = tau0``: a scaled record's ``tau`` is absolute (the
    forcing is ``cos tau``); a physical record's time starts at its first sample."""
    return 0.0 * first_time if units == "scaled" else first_time


def _check_omega(units: str, omega) -> float | None:
    if units == "scaled":
        if omega is not None:
            raise ValueError("omega: a scaled (tau, u, v) record carries its own time; omit omega")
        return None
    if omega is None:
        raise ValueError(
            "omega: a physical (t, x, y) record needs the spin speed omega [rad/s] "
            "(0 for a free oscillation)"
        )
    omega = float(omega)
    if not (math.isfinite(omega) and omega >= 0):
        raise ValueError(f"omega must be finite and >= 0, got {omega!r}")
    return omega


def _segments(n: int, segments: int):
    """Split samples 0..n-1 into shooting segments sharing their boundary samples.

    Returns (index (S, M) padded with each segment's last index, data mask (S, M), end (S,)):
    segment ``s`` saves samples ``b_s .. b_{s+1}``; its data are ``b_s .. b_{s+1} - 1`` (all
    for the last segment) and its end state at ``b_{s+1}`` meets the next segment's start.
    """
    if not (isinstance(segments, int) and segments >= 1):
        raise ValueError(f"segments must be a positive integer, got {segments!r}")
    if n < 3 * segments:
        raise ValueError(f"segments={segments}: the record ({n} samples) is too short")
    b = np.round(np.linspace(0, n - 1, segments + 1)).astype(int)
    m = int(np.max(np.diff(b))) + 1
    index = np.zeros((segments, m), int)
    mask = np.zeros((segments, m), float)
    end = np.zeros(segments, int)
    for s in range(segments):
        idx = np.arange(b[s], b[s + 1] + 1)
        index[s, : len(idx)] = idx
        index[s, len(idx) :] = idx[-1]
        last = s == segments - 1
        mask[s, : len(idx) - (0 if last else 1)] = 1.0
        end[s] = len(idx) - 1
    return index, mask, end


def _solve_segments(field, params, ts, y0, cfg: FitSettings):
    """The model's state at ``ts`` ``(S, M)`` from ``y0`` ``(S, 4)`` at ``ts[:, 0]``."""
    term = diffrax.ODETerm(lambda t, y, args: field(t, y, args))
    solver = SOLVERS[cfg.solver]()
    controller = diffrax.PIDController(rtol=cfg.rtol, atol=cfg.atol)

    def one(ts_s, y0_s):
        sol = diffrax.diffeqsolve(
            term,
            solver,
            ts_s[0],
            ts_s[-1],
            None,
            y0_s,
            args=params,
            saveat=diffrax.SaveAt(ts=ts_s),
            stepsize_controller=controller,
            adjoint=diffrax.ForwardMode(),
            max_steps=cfg.max_ode_steps,
            throw=False,
        )
        return sol.ys

    return jax.vmap(one)(ts, y0)


class _Problem(eqx.Module):
    """The least-squares problem of one fit (everything the residual needs)."""

    field: Callable = eqx.field(static=True)
    units: str = eqx.field(static=True)
    omega: float | None = eqx.field(static=True)
    free: tuple = eqx.field(static=True)
    transforms: tuple
    base: dict  # every parameter's value (the free ones overwritten)
    time: Array  # (S, M) record times
    data: Array  # (S, M, 2)
    mask: Array  # (S, M)
    end: Array  # (S,)
    scale: Array  # the record's amplitude: residuals are relative to it
    weight: Array
    state_scale: Array  # segment states: natural = state_scale * z
    cfg: FitSettings = eqx.field(static=True)

    @property
    def segments(self) -> int:
        return self.time.shape[0]

    def values(self, theta):
        v = dict(self.base)
        for i, n in enumerate(self.free):
            v[n] = theta[i]
        return v

    def initial_states(self, theta):
        """(the segments' initial states (S, 4) in model units, setup) at ``theta``."""
        p = len(self.free)
        v = self.values(theta)
        st = _setup(v, self.units, self.omega)
        y0 = jnp.concatenate([_state(v, st)[None], theta[p:].reshape(-1, 4)], axis=0)
        return y0, st

    def simulate(self, theta):
        """(states (S, M, 4) in model units, initial states, setup) at natural ``theta``."""
        y0, st = self.initial_states(theta)
        tau = st.tau0 + st.tau_per_t * (self.time - _time_origin(self.units, self.time[0, 0]))
        return _solve_segments(self.field, st.params, tau, y0, self.cfg), y0, st

    def residual_parts(self, theta):
        ys, y0, st = self.simulate(theta)
        pred = ys[..., jnp.array([0, 2])] / st.u_per_x
        res = (pred - self.data) * self.mask[..., None] / self.scale
        res = jnp.where(self.mask[..., None] > 0, res, 0.0)
        ends = ys[jnp.arange(self.segments), self.end]  # (S, 4)
        cscale = self.scale * st.u_per_x
        defect = (ends[:-1] - y0[1:]) / cscale
        return res.reshape(-1), defect.reshape(-1)

    def residual(self, theta):
        res, defect = self.residual_parts(theta)
        return jnp.concatenate([res, self.weight * defect])

    def to_natural(self, z):
        p = len(self.free)
        head = jnp.stack([t.to_natural(z[i]) for i, t in enumerate(self.transforms)])
        return jnp.concatenate([head, self.state_scale * z[p:]])


def _fit(problem: _Problem, z0s, cfg: FitSettings):
    """Levenberg-Marquardt from every start (vmapped); each one's Jacobians at its optimum."""
    solver = optx.LevenbergMarquardt(rtol=cfg.fit_rtol, atol=cfg.fit_atol)

    def fn(z, _):
        r = problem.residual(problem.to_natural(z))
        return jnp.where(jnp.isfinite(r), r, 1e6)

    def one(z0):
        sol = optx.least_squares(
            fn,
            solver,
            z0,
            options={"jac": "fwd"},
            max_steps=cfg.max_iterations,
            throw=False,
        )
        theta = problem.to_natural(sol.value)
        res, defect = problem.residual_parts(theta)
        jac = jax.jacfwd(lambda zz: problem.residual(problem.to_natural(zz)))(sol.value)
        dmap = jax.jacfwd(problem.to_natural)(sol.value)
        r = jnp.concatenate([res, problem.weight * defect])
        cost = 0.5 * jnp.sum(r * r)
        ok = sol.result == optx.RESULTS.successful
        return theta, cost, sol.stats["num_steps"], ok, jac, dmap, res, defect

    return jax.vmap(one)(z0s)


def _starts(z0, transforms, starts, free, rng_seed: int):
    """Starting points (n, P) in the free coordinates."""
    if starts is None or starts == 1:
        return z0[None]
    if isinstance(starts, int):
        if starts < 1:
            raise ValueError(f"starts must be >= 1, got {starts}")
        rng = np.random.default_rng(rng_seed)
        out = np.repeat(z0[None], starts, axis=0)
        for i, t in enumerate(transforms):
            spread = 0.5 if t.kind != "id" else 0.5 * max(abs(z0[i]), 1e-3)
            out[1:, i] += spread * rng.standard_normal(starts - 1)
        return out
    if isinstance(starts, Mapping):
        lens = {len(np.atleast_1d(v)) for v in starts.values()}
        if len(lens) != 1:
            raise ValueError("starts: every parameter needs the same number of starting values")
        n = lens.pop()
        out = np.repeat(z0[None], n, axis=0)
        for name, vals in starts.items():
            if name not in free:
                raise ValueError(f"starts[{name!r}]: only free parameters take starting values")
            i = free.index(name)
            out[:, i] = [transforms[i].to_free(float(v), name) for v in np.atleast_1d(vals)]
        return out
    raise ValueError(f"starts must be None, an int or a dict of arrays, got {starts!r}")


#: A fit's residual is structured (the model cannot represent the data) when, on a channel,
#: its RMS exceeds the record's noise level by this factor ...
ADEQUACY_RATIO = 1.3
#: ... or its lag-1 autocorrelation exceeds this many of white noise's standard deviations
#: ``1/sqrt(N)`` while the RMS is above the noise level (a smooth model error reads close to 1).
ADEQUACY_AUTOCORRELATION = 5.0


def noise_level(x) -> float:
    """noise_level(x) -> float

    The standard deviation of white noise on a smooth, densely sampled signal, from its fourth
    differences: ``sqrt(mean(d4^2) / 70)`` (``70 = C(8, 4)``, the variance of the fourth
    difference of unit white noise). A motion sampled at ``n`` points per period contributes
    ``(2 pi / n)^4`` of its amplitude, below 1e-4 for ``n >= 60``: the estimate is the
    noise's wherever the noise is at least that."""
    x = np.asarray(x, float)
    if x.shape[0] < 10:
        return math.nan
    d4 = np.diff(x, n=4)
    return float(np.sqrt(np.mean(d4 * d4) / 70.0))


def residual_diagnostics(residual, data) -> dict:
    """residual_diagnostics(residual, data) -> {channel index: {...}}

    Is the fit's residual the record's noise? Per channel (``residual``, ``data``: ``(N, C)``
    in record units): ``rms`` of the residual, ``noise`` (:func:`noise_level` of the data),
    ``ratio = rms / noise``, ``autocorrelation`` (lag 1) and ``adequate``: ``ratio <=
    ADEQUACY_RATIO`` and not (``autocorrelation > ADEQUACY_AUTOCORRELATION / sqrt(N)`` with
    ``ratio > 1.05``). A model that can represent the data leaves white noise: ratio ~1, correlation
    ~0; a structured residual says the model cannot (another model, a missing parameter)."""
    r = np.asarray(residual, float)
    d = np.asarray(data, float)
    out = {}
    for c in range(r.shape[1]):
        rc = r[:, c] - np.mean(r[:, c])
        rms = float(np.sqrt(np.mean(r[:, c] ** 2)))
        noise = noise_level(d[:, c])
        den = float(rc @ rc)
        rho = float(rc[1:] @ rc[:-1] / den) if den > 0 else math.nan
        ratio = rms / noise if noise > 0 else math.inf
        limit = ADEQUACY_AUTOCORRELATION / math.sqrt(max(r.shape[0], 1))
        bad = ratio > ADEQUACY_RATIO or (rho > limit and ratio > 1.05)
        out[c] = dict(rms=rms, noise=noise, ratio=ratio, autocorrelation=rho, adequate=not bad)
    return out


#: A direction of the scaled Jacobian whose singular value is below this fraction of the
#: largest is one the data do not determine (forward-mode Jacobians of an exact degeneracy,
#: such as zeta_e and zeta_i at omega = 0, read ~1e-15; the weakest identifiable directions
#: of the rig's fits ~1e-5).
NULL_TOL = 1e-8


class GaussNewton(eqx.Module):
    """The result of :func:`gauss_newton`."""

    covariance: np.ndarray
    stderr: np.ndarray
    identifiable: np.ndarray
    condition_number: float
    null_space: np.ndarray  # (k, P) rows in natural units (largest weight 1)
    pinv_covariance: np.ndarray  # finite: valid for combinations the null space does not touch


def gauss_newton(jac, dmap, theta, residual, dof: int, tol: float = NULL_TOL) -> GaussNewton:
    """gauss_newton(jac, dmap, theta, residual, dof, tol=NULL_TOL) -> GaussNewton

    The Gauss-Newton covariance of a least-squares fit, honest about rank.

    **Arguments:** ``jac`` ``(N, P)`` the residual's Jacobian in the optimiser's coordinates
    ``z``; ``dmap`` ``(P, P)`` the Jacobian of the map ``z -> theta`` (diagonal: each
    parameter its own transform); ``theta`` ``(P,)`` the estimate; ``residual`` ``(N,)``;
    ``dof`` the residual's degrees of freedom (``s^2 = |r|^2 / dof``).

    The Jacobian is taken to relative units, ``J_s = J_z diag(|theta| / dtheta/dz)``, and
    decomposed, ``J_s = U S V^T``. Directions with ``S_i < tol S_max`` are the null space:
    the data do not determine them, and every parameter with a component along one gets an
    infinite standard error (not the truncated or negative variance a plain inverse gives).
    The covariance ``s^2 V S^-2 V^T`` is taken over the other directions, so combinations
    orthogonal to the null space keep finite errors. **Returns** the covariance in natural
    units (``inf`` rows and columns for the unidentifiable parameters), standard errors,
    the per-parameter mask, the condition number ``S_max / S_min`` and the null directions.
    """
    jac, dmap, theta = (np.asarray(a, float) for a in (jac, dmap, theta))
    r = np.asarray(residual, float)
    P = theta.shape[0]
    s2 = float(r @ r) / max(int(dof), 1) if dof > 0 else math.nan
    d = np.diag(dmap).copy()
    scale = np.where(np.abs(theta) > 1e-12, np.abs(theta), 1.0)
    with np.errstate(all="ignore"):
        col = scale / np.where(d != 0, d, np.nan)
        Js = jac * col[None, :]
    if not np.all(np.isfinite(Js)):
        nan = np.full((P, P), np.nan)
        return GaussNewton(
            nan, np.full(P, np.nan), np.zeros(P, bool), math.nan, np.zeros((0, P)), nan
        )
    _, S, Vt = np.linalg.svd(Js, full_matrices=True)
    S = np.concatenate([S, np.zeros(max(0, P - S.shape[0]))])
    keep = S > tol * S[0] if S[0] > 0 else np.zeros(P, bool)
    cond = float(S[0] / S[keep][-1]) if keep.all() else math.inf
    V = Vt.T
    cov_s = (V[:, keep] / S[keep] ** 2) @ V[:, keep].T * s2
    null = V[:, ~keep].T  # rows: null directions in scaled units
    in_null = np.any(np.abs(null) > 1e-6, axis=0) if null.size else np.zeros(P, bool)
    pinv = cov_s * scale[:, None] * scale[None, :]
    cov = pinv.copy()
    cov[in_null, :] = np.inf
    cov[:, in_null] = np.inf
    err = np.sqrt(np.clip(np.diag(cov), 0, None))
    err[in_null] = np.inf
    null_nat = null * scale[None, :]
    if null_nat.size:
        null_nat = null_nat / np.max(np.abs(null_nat), axis=1, keepdims=True)
    return GaussNewton(cov, err, ~in_null, cond, null_nat, pinv)


def determined_combinations(gn: GaussNewton, theta, names) -> tuple:
    """What the data determine among the parameters of one null direction of two: for a null
    direction ``(a, b)`` of parameters ``i, j`` (natural units) the combination
    ``b theta_i - a theta_j`` up to scale, printed ``zeta_e + zeta_i`` when ``a = -b``, with
    its value and standard error (from the pseudo-inverse covariance)."""
    out = []
    theta = np.asarray(theta, float)
    for v in np.asarray(gn.null_space):
        idx = np.flatnonzero(np.abs(v) > 1e-6)
        if len(idx) != 2 or max(idx) >= len(names):
            continue
        i, j = idx
        w = np.zeros_like(v)
        w[i], w[j] = -v[j], v[i]
        w = w / np.max(np.abs(w))
        if w[i] < 0:
            w = -w
        terms = []
        for k in (i, j):
            c = w[k]
            coef = "" if abs(abs(c) - 1) < 1e-6 else f"{abs(c):.4g} "
            terms.append(("- " if c < 0 else "+ ") + coef + names[k])
        expr = " ".join(terms).removeprefix("+ ")
        value = float(w @ theta)
        var = float(w @ gn.pinv_covariance @ w)
        err = math.sqrt(var) if var >= 0 else math.nan
        out.append({"expression": expr, "value": value, "stderr": err})
    return tuple(out)


def _make_problem(
    model, record, free, fixed, init, bounds, omega, segments, continuity_weight, settings
):
    """The least-squares problem of a fit and its start: (problem, free start z (P,),
    segment states' start (4 (S-1),) in the problem's normalised coordinates)."""
    if not isinstance(record, Record):
        raise ValueError(f"record must be a Record (see read_record), got {type(record).__name__}")
    if not (math.isfinite(continuity_weight) and continuity_weight > 0):
        raise ValueError(f"continuity_weight must be > 0, got {continuity_weight!r}")
    field = get_model(model)
    units = record.units
    omega = _check_omega(units, omega)
    free, values, transforms = _resolve(units, record, free, fixed, init, bounds)
    index, mask, end = _segments(len(record), segments)
    data = record.data
    scale = float(np.max(np.std(data, axis=0)))
    if not scale > 0:
        raise ValueError(f"{record.source}: the record's motion is constant")
    # the free coordinates of the initial state and of the segment states are normalised by
    # the record's amplitude (and its frequency), so Levenberg-Marquardt sees O(1) parameters
    st = _setup({n: jnp.asarray(v) for n, v in values.items()}, units, omega)
    rate = float(st.tau_per_t)
    for n in ("u0", "v0", "up0", "vp0"):
        if n in transforms and transforms[n].kind == "id":
            transforms[n] = _Transform("id", scale=scale * (rate if n.endswith("p0") else 1.0))
    state_scale = scale * float(st.u_per_x)
    problem = _Problem(
        field=field,
        units=units,
        omega=omega,
        free=free,
        transforms=tuple(transforms[n] for n in free),
        base={n: jnp.asarray(v) for n, v in values.items()},
        time=jnp.asarray(record.time[index]),
        data=jnp.asarray(data[index]),
        mask=jnp.asarray(mask),
        end=jnp.asarray(end),
        scale=jnp.asarray(scale),
        weight=jnp.asarray(float(continuity_weight)),
        state_scale=jnp.asarray(state_scale),
        cfg=settings,
    )
    # the segments' initial states from the data (model units at the starting values)
    seg0 = []
    for s in range(1, segments):
        i = index[s, 0]
        t, x, y = record.time[i:], record.x[i:], record.y[i:]
        seg0.append(
            [
                float(x[0] * st.u_per_x),
                initial_velocity(t, x) * float(st.up_per_xdot),
                float(y[0] * st.u_per_x),
                initial_velocity(t, y) * float(st.up_per_xdot),
            ]
        )
    zp = np.array([transforms[n].to_free(values[n], n) for n in free])
    tail = np.asarray(seg0, float).reshape(-1) / state_scale
    return problem, zp, tail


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
) -> FitResult:
    """identify(model, record, free, *, fixed=None, init=None, bounds=None, omega=None,
    segments=1, continuity_weight=10.0, starts=None, seed=0, settings=None,
    check_model=None, bootstrap=0)

    Fit ``model`` to ``record`` by least squares, point by point, with gradients through the
    diffrax solve (see the module docstring for the time variable, the units and the choice of
    Levenberg-Marquardt).

    - ``free``: the names of the parameters to fit (:func:`parameter_names`): for a scaled
      record ``r, he, hi, B0, B1, mu``, for a physical one ``L, d, m, E, T0, e, zeta_e, zeta_i,
      g, phase``, and the initial state ``u0, up0, v0, vp0`` (record units);
    - ``fixed``: values of parameters held fixed; ``init``: starting values of free ones (the
      rest start from the defaults: :data:`PAPER_RIG`, :data:`SCALED_DEFAULTS`, the record's
      first samples);
    - ``bounds``: ``{name: (lo, hi)}`` for free parameters (logistic reparametrisation);
      positive parameters are otherwise fitted through their logarithm;
    - ``omega``: the spin speed [rad/s] of a physical record (0: free oscillation);
    - ``segments``, ``continuity_weight``: multiple shooting, each segment starting from its own
      fitted state, the joins penalised with this weight (relative to a data point);
    - ``starts``: ``None`` (one start), an int ``n`` (the start plus ``n-1`` random perturbations,
      fixed ``seed``) or ``{name: values}``; all run as one vmapped batch, the best is kept;
    - ``check_model``: also fit the exact model (eq. 11) from this fit's estimates and compare
      (``FitResult.model_check``): where a free parameter moves by more than
      ``MODEL_SHIFT_SIGMA`` of its standard error, this model cannot represent the record (a
      model error the free parameters absorb, which the residual alone does not show).
      Default: on for a physical record fitted with an approximate built-in model
      (``coupled``, ``uncoupled``, ``high_speed``), off otherwise;
    - ``bootstrap``: ``n > 0`` adds 95% intervals that do not lean on the Gauss-Newton
      linearisation (``FitResult.intervals``): a parametric bootstrap, ``n`` refits of the
      fitted motion plus fresh Gaussian noise of the residual's standard deviation (seeds
      ``seed + 1 ...``), the 2.5 and 97.5 percentiles of each parameter's estimates.

    Returns a :class:`FitResult`. Section 7 of the seed paper (free oscillations, eq. (30),
    forced runs on the rig of eqs. (29), (31)); models eqs. (11), (18).
    """
    require_x64()
    settings = FitSettings() if settings is None else settings
    if isinstance(starts, Mapping):  # the first of each parameter's starts is its init
        init = {**dict(init or {}), **{k: np.atleast_1d(v)[0] for k, v in starts.items()}}
    problem, zp, tail = _make_problem(
        model, record, free, fixed, init, bounds, omega, segments, continuity_weight, settings
    )
    free, mask = problem.free, np.asarray(problem.mask)
    z0s = _starts(zp, problem.transforms, starts, free, seed)
    z0s = np.concatenate([z0s, np.repeat(tail[None], len(z0s), axis=0)], axis=1)
    tic = time.perf_counter()
    out = eqx.filter_jit(_fit)(problem, jnp.asarray(z0s), settings)
    theta, cost, steps, result, jac, dmap, res, defect = (np.asarray(a) for a in out)
    _log(f"fit: {time.perf_counter() - tic:.1f} s")
    best = int(np.nanargmin(np.where(np.isfinite(cost), cost, np.inf)))
    theta, jac, dmap = theta[best], jac[best], dmap[best]
    res, defect = res[best], defect[best]
    # s^2 from the data residual, with n_data - P + n_joins degrees of freedom: every join of
    # the multiple shooting removes one state's worth of parameters
    dof = int(mask.sum()) * 2 - theta.shape[0] + defect.shape[0]
    gn = gauss_newton(jac, dmap, theta, res, dof)
    fit = _result(problem, theta, gn, res, defect, cost, best, steps, result, mask)
    approximate = isinstance(model, str) and model in ("coupled", "uncoupled", "high_speed")
    if check_model is None:
        check_model = approximate and record.units == "physical"
    if check_model:
        reference = identify(
            "exact", record, free, fixed=fixed, bounds=bounds, omega=omega, segments=segments,
            continuity_weight=continuity_weight, settings=settings, check_model=False,
            init={**dict(init or {}), **fit.estimates},
        )  # fmt: skip
        fit = eqx.tree_at(lambda f: f.model_check, fit, compare_models(fit, reference))
    if bootstrap:
        from .._io import check_count

        n_boot = check_count("bootstrap", bootstrap, 0, 10_000)
        ys, _, st = problem.simulate(jnp.asarray(theta))
        keep = mask > 0
        pred = np.asarray(ys[..., jnp.array([0, 2])] / st.u_per_x)[keep]
        sigma = float(np.sqrt(np.mean((np.asarray(res).reshape(*keep.shape, 2)[keep]) ** 2)))
        sigma *= float(problem.scale)
        runs = {n: [] for n in free}
        for b in range(n_boot):
            noisy = pred + sigma * np.random.default_rng(seed + 1 + b).standard_normal(pred.shape)
            rec_b = Record(record.time, noisy[:, 0], noisy[:, 1], units=record.units)
            fb = identify(
                model, rec_b, free, fixed=fixed, bounds=bounds, omega=omega,
                segments=segments, continuity_weight=continuity_weight, settings=settings,
                check_model=False, init={**dict(init or {}), **fit.estimates},
            )  # fmt: skip
            for n in free:
                runs[n].append(fb.estimates[n])
        intervals = {
            n: tuple(float(q) for q in np.percentile(v, [2.5, 97.5])) for n, v in runs.items()
        }
        fit = eqx.tree_at(lambda f: f.intervals, fit, intervals)
    return fit


#: A free parameter that moves by more than this many of its standard errors when the exact
#: model is fitted instead shows a model error (:func:`compare_models`).
MODEL_SHIFT_SIGMA = 2.0


def compare_models(fit: FitResult, reference: FitResult, name: str = "exact") -> dict:
    """compare_models(fit, reference, name="exact") -> dict

    How far ``fit``'s estimates are from the ``reference`` fit of the same record, in the
    reference's standard errors: ``{"reference", "shifts": {param: sigma}, "max_shift",
    "adequate"}`` (``adequate``: every shift within ``MODEL_SHIFT_SIGMA``; parameters the
    reference cannot determine are left out)."""
    shifts = {}
    for n in fit.names:
        err = reference.stderr.get(n, math.nan)
        if n in reference.estimates and math.isfinite(err) and err > 0:
            shifts[n] = (fit.estimates[n] - reference.estimates[n]) / err
    worst = max((abs(v) for v in shifts.values()), default=0.0)
    return {
        "reference": name,
        "shifts": shifts,
        "max_shift": worst,
        "reference_estimates": dict(reference.estimates),
        "adequate": bool(worst <= MODEL_SHIFT_SIGMA),
    }


def _identifiability(gn: GaussNewton, theta, names) -> dict:
    """The FitResult fields of a Gauss-Newton analysis, for the free parameters ``names``."""
    p = len(names)
    null = [
        {n: float(v[i]) for i, n in enumerate(names) if abs(v[i]) > 1e-6}
        for v in np.asarray(gn.null_space)
    ]
    return dict(
        stderr={n: float(gn.stderr[i]) for i, n in enumerate(names)},
        covariance=np.asarray(gn.covariance)[:p, :p],
        identifiable={n: bool(gn.identifiable[i]) for i, n in enumerate(names)},
        condition_number=float(gn.condition_number),
        null_space=tuple(v for v in null if v),
        combinations=determined_combinations(gn, theta, list(names)),
    )


def _result(problem, theta, gn, res, defect, cost, best, steps, result, mask) -> FitResult:
    theta = np.asarray(theta)
    keep = np.asarray(mask) > 0
    resid = np.asarray(res).reshape(*keep.shape, 2)[keep] * float(problem.scale)
    data = np.asarray(problem.data)[keep]
    names = ("x", "y") if problem.units == "physical" else ("u", "v")
    diag = residual_diagnostics(resid, data)
    adequacy = {names[c]: d for c, d in diag.items()}
    values = {n: float(v) for n, v in problem.values(theta).items()}
    n_data = 2 * mask.sum()
    seg = np.asarray(problem.initial_states(jnp.asarray(theta))[0])
    return FitResult(
        names=problem.free,
        estimates={n: float(theta[i]) for i, n in enumerate(problem.free)},
        values=values,
        **_identifiability(gn, theta, problem.free),
        residual=float(np.sqrt(np.sum(res**2) / n_data) * float(problem.scale)),
        cost=float(cost[best]),
        iterations=int(np.asarray(steps)[best]),
        converged=bool(np.asarray(result)[best]),
        start_costs=cost,
        segment_states=seg,
        max_defect=float(np.max(np.abs(defect))) if defect.size else 0.0,
        adequacy=adequacy,
    )


# ---------------------------------------------------------------------------------------------
# Synthetic records (the forward map of the fit, for tests and notebooks).
# ---------------------------------------------------------------------------------------------


def synthesize(
    model: str | VectorField,
    time,
    values: Mapping[str, float],
    *,
    units: str = "physical",
    omega: float | None = None,
    noise: float = 0.0,
    seed: int = 0,
    settings: FitSettings | None = None,
) -> Record:
    """synthesize(model, time, values, *, units="physical", omega=None, noise=0.0, seed=0,
    settings=None)

    The record the fit would predict: ``model`` simulated at the sampling times ``time`` with
    the parameters ``values`` (the names of :func:`parameter_names`, unset ones at their
    defaults; the initial state ``u0, up0, v0, vp0`` defaults to rest), plus Gaussian noise of
    standard deviation ``noise`` (record units) from a fixed ``seed``. The exact forward map of
    :func:`identify`, so a fit of a noise-free synthetic record returns ``values``.
    """
    require_x64()
    settings = FitSettings() if settings is None else settings
    field = get_model(model)
    omega = _check_omega(units, omega)
    time = np.asarray(time, float)
    for n in values:
        if n not in parameter_names(units):
            raise ValueError(
                f"unknown parameter {n!r} for a {units} record: choose from "
                f"{', '.join(parameter_names(units))}"
            )
    vals = _complete(units, {**dict.fromkeys(STATE_NAMES, 0.0), **values})
    st = _setup({n: jnp.asarray(v) for n, v in vals.items()}, units, omega)
    y0 = _state(vals, st)
    tau = st.tau0 + st.tau_per_t * (jnp.asarray(time) - _time_origin(units, time[0]))
    ys = eqx.filter_jit(_solve_segments)(field, st.params, tau[None], y0[None], settings)[0]
    xy = np.asarray(ys[:, jnp.array([0, 2])] / st.u_per_x)
    if not np.all(np.isfinite(xy)):
        raise ValueError("synthesize: the simulation failed (non-finite states)")
    if noise:
        xy = xy + noise * np.random.default_rng(seed).standard_normal(xy.shape)
    return Record(time, xy[:, 0], xy[:, 1], units=units, source="<synthetic>")


# ---------------------------------------------------------------------------------------------
# Feature fits: steady-state harmonic amplitudes or section statistics.
# ---------------------------------------------------------------------------------------------


class Features(eqx.Module):
    """Features(kind="harmonics", orders=(1, 2, 3))

    What a feature fit matches, for records that cannot be matched point by point (steady
    quasi-periodic or chaotic motion, or a record whose start is unknown):

    - ``"harmonics"``: for each channel its mean and the amplitudes ``sqrt(a_n^2 + b_n^2)`` at
      the forcing orders ``orders`` (least-squares fit of ``c + sum a_n cos(n tau) + b_n sin(n
      tau)``; phase-free, so neither the initial state nor the unbalance phase matter);
    - ``"section"``: the mean and the standard deviation of each channel over the points of
      the stroboscopic section ``tau = 2 pi k`` (interpolated in the record).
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


TWO_PI = 2 * math.pi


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
    """identify_features(model, record, free, *, features=Features(), fixed=None, init=None,
    bounds=None, omega=None, transient_cycles=200, record_cycles=50, samples_per_cycle=32,
    settings=None)

    Fit steady-state features instead of the samples: the model is run from the initial state
    ``u0, up0, v0, vp0`` (default: the record's first samples) through ``transient_cycles``
    forcing cycles, its features over ``record_cycles`` cycles (``samples_per_cycle`` points
    each) are matched to the record's by Levenberg-Marquardt. Standard errors use the feature
    residual's variance (``NaN`` when there are no more features than parameters). For forced
    records (a scaled record, or a physical one with ``omega > 0``).
    """
    require_x64()
    settings = FitSettings() if settings is None else settings
    features = Features() if features is None else features
    if not isinstance(record, Record):
        raise ValueError(f"record must be a Record (see read_record), got {type(record).__name__}")
    field = get_model(model)
    omega = _check_omega(record.units, omega)
    if record.units == "physical" and not omega > 0:
        raise ValueError("identify_features needs a forced record (omega > 0)")
    for name, v in (
        ("transient_cycles", transient_cycles),
        ("record_cycles", record_cycles),
        ("samples_per_cycle", samples_per_cycle),
    ):
        if not (isinstance(v, int) and v >= (0 if name == "transient_cycles" else 1)):
            raise ValueError(f"{name} must be a {'non-negative' if v == 0 else 'positive'} int")
    free, values, transforms = _resolve(record.units, record, free, fixed, init, bounds)
    scale = float(np.max(np.std(record.data, axis=0)))
    st = _setup({n: jnp.asarray(v) for n, v in values.items()}, record.units, omega)
    for n in ("u0", "v0", "up0", "vp0"):
        if n in transforms and transforms[n].kind == "id":
            rate = float(st.tau_per_t) if n.endswith("p0") else 1.0
            transforms[n] = _Transform("id", scale=scale * rate)
    tr = tuple(transforms[n] for n in free)
    base = {n: jnp.asarray(v) for n, v in values.items()}
    time0 = _time_origin(record.units, float(record.time[0]))
    data_time = jnp.asarray(record.time)
    data_xy = jnp.asarray(record.data)
    units = record.units
    n_sim = record_cycles * samples_per_cycle
    grid = TWO_PI * (transient_cycles + np.arange(n_sim) / samples_per_cycle)
    sim_k = transient_cycles + np.arange(record_cycles)
    tau_start = float(st.tau0) + float(st.tau_per_t) * (record.time - time0)
    data_k = np.arange(np.ceil(tau_start[0] / TWO_PI), np.floor(tau_start[-1] / TWO_PI) + 1)
    if features.kind == "section" and len(data_k) < 2:
        raise ValueError(f"{record.source}: the record spans fewer than 2 forcing cycles")

    def vals(theta):
        v = dict(base)
        for i, n in enumerate(free):
            v[n] = theta[i]
        return v

    def residual(theta):
        v = vals(theta)
        s = _setup(v, units, omega)
        target = features(s.tau0 + s.tau_per_t * (data_time - time0), data_xy, data_k)
        tau0 = s.tau0
        ts = jnp.concatenate([tau0[None], tau0 + jnp.asarray(grid)])
        ys = _solve_segments(field, s.params, ts[None], _state(v, s)[None], settings)[0, 1:]
        sim = features(ts[1:], ys[:, jnp.array([0, 2])] / s.u_per_x, sim_k)
        return (sim - target) / scale

    def to_natural(z):
        return jnp.stack([t.to_natural(z[i]) for i, t in enumerate(tr)])

    solver = optx.LevenbergMarquardt(rtol=settings.fit_rtol, atol=settings.fit_atol)

    @jax.jit
    def run(z0):
        def fn(z, _):
            r = residual(to_natural(z))
            return jnp.where(jnp.isfinite(r), r, 1e6)

        sol = optx.least_squares(
            fn, solver, z0, options={"jac": "fwd"}, max_steps=settings.max_iterations, throw=False
        )
        theta = to_natural(sol.value)
        r = residual(theta)
        jac = jax.jacfwd(lambda z: residual(to_natural(z)))(sol.value)
        dmap = jax.jacfwd(to_natural)(sol.value)
        ok = sol.result == optx.RESULTS.successful
        return theta, r, jac, dmap, sol.stats["num_steps"], ok

    z0 = jnp.asarray([transforms[n].to_free(values[n], n) for n in free])
    theta, r, jac, dmap, steps, ok = (np.asarray(a) for a in run(z0))
    gn = gauss_newton(jac, dmap, theta, r, r.shape[0] - len(free))
    v = vals(theta)
    cost = 0.5 * float(np.sum(r * r))
    return FitResult(
        names=free,
        estimates={n: float(theta[i]) for i, n in enumerate(free)},
        values={n: float(x) for n, x in v.items()},
        **_identifiability(gn, theta, free),
        residual=float(np.sqrt(np.mean(r * r)) * scale),
        cost=cost,
        iterations=int(steps),
        converged=bool(ok),
        start_costs=np.asarray([cost]),
        segment_states=np.asarray(_state(v, _setup(v, units, omega)))[None],
        max_defect=0.0,
    )
