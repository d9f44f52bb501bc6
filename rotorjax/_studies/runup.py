"""Transient run-up and coast-down of a physical rotor: eqs. (9) with the speed ramped.

At a fixed speed the dimensionless models (11) and (18) of the seed paper describe the rotor;
a test bench instead ramps the speed ``omega(t)`` through the critical speed in one run. The
forcing phase is then ``theta(t) = int omega dt`` and the unbalance force of the disk (mass
centre at ``(x + e cos theta, y + e sin theta)``) gains the angular-acceleration term::

    m e (omega^2 cos theta + omegadot sin theta),   m e (omega^2 sin theta - omegadot cos theta)

This is a different system from the dimensionless models (its time is not ``omega t``), so its
vector field is written here, once. With ``u_bar = x/L``, ``v_bar = y/L`` (eq. 8) and the time
``s = omega0 t`` (one forcing "cycle" of the engine is one natural period), eq. (9) reads::

    u'' + 2 (ze + zi) u' + 2 zi r v + k(rho^2) u = eps (r^2 cos theta + r' sin theta)
    v'' + 2 (ze + zi) v' - 2 zi r u + k(rho^2) v = eps (r^2 sin theta - r' cos theta) - gamma

with ``r = omega/omega0``, ``r' = omegadot/omega0^2``, ``eps = e/L``, ``gamma = g/(L omega0^2)``,
``rho^2 = u^2 + v^2`` and the wire stiffness ``k = (1 - 2 mu)/sqrt(1 + rho^2) + 2 mu``
(``force="exact"``, eq. 9) or ``k = 1 + mu rho^2`` (``force="cubic"``, the approximation
behind eq. 18). At constant speed they are eqs. (11) and (18) in other units.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._engine import (
    TWO_PI,
    Integrator,
    Recording,
    init_lane,
    map_chunks,
    require_x64,
    run_cycles,
    to_device,
)
from .._model import PhysicalRotor, sincos

FORCES = ("exact", "cubic")


def wire_stiffness(rho2, mu, force: str = "exact"):
    """wire_stiffness(rho2, mu, force="exact")

    The restoring force of the wire per unit ``omega0^2 u_bar``, eq. (9) of the seed paper:
    ``{1 + (EA/T0)[sqrt(1 + rho^2) - 1]} / sqrt(1 + rho^2) = (1 - 2mu)/sqrt(1 + rho^2) + 2mu``
    (``"exact"``) or its small-amplitude form ``1 + mu rho^2`` with ``1 - EA/T0 ~ -EA/T0``
    (``"cubic"``, the wire of eq. 18).
    """
    if force == "exact":
        return (1.0 - 2.0 * mu) / jnp.sqrt(1.0 + rho2) + 2.0 * mu
    if force == "cubic":
        return 1.0 + mu * rho2
    raise ValueError(f"force {force!r} unknown: choose one of {FORCES}")


def static_sag(rotor: PhysicalRotor, force: str = "exact") -> np.ndarray:
    """The disk centre at rest under its own weight: the static equilibrium of eq. (9) of the
    seed paper at zero speed, a start for :func:`run_up` with no drop transient.

    The wire sags until its restoring force balances the weight, ``k(rho^2) rho = gamma`` with
    ``rho = delta / L`` and ``gamma = g / (L omega0^2)`` (``k``: :func:`wire_stiffness`),
    solved by bisection on ``0 <= rho <= gamma`` (``k >= 1`` there, as ``EA >= T0``).

    **Arguments:**

    - `rotor`: the :class:`rotorjax.PhysicalRotor` (a batch gives a batch).
    - `force`: ``"exact"`` (the wire force of eq. 9) or ``"cubic"`` (that of eq. 18).

    **Returns:**

    ``(*batch, 4)``: the state ``(x, xdot, y, ydot) = (0, 0, -delta, 0)`` [m, m/s].

    **Raises:**

    ``ValueError`` for an unknown ``force``, or a rotor with ``EA < T0`` (``mu < 1/2``: the
    bisection's bracket does not hold).
    """
    mu = np.asarray(rotor.mu, float)
    if np.any(mu < 0.5):
        raise ValueError(f"rotor: static_sag needs EA >= T0 (mu >= 1/2), got mu = {mu}")
    L = np.asarray(rotor.L, float)
    gamma = np.asarray(rotor.g, float) / (L * np.asarray(rotor.omega0, float) ** 2)
    lo, hi = np.zeros_like(gamma * mu), gamma * np.ones_like(mu)
    for _ in range(100):  # the force k(rho^2) rho grows with rho: bisection to rounding
        mid = 0.5 * (lo + hi)
        over = np.asarray(wire_stiffness(mid * mid, mu, force)) * mid > gamma
        lo, hi = np.where(over, lo, mid), np.where(over, mid, hi)
    delta = L * 0.5 * (lo + hi)
    zero = np.zeros_like(delta)
    return np.stack([zero, zero, -delta, zero], axis=-1)


class SpeedProfile(eqx.Module):
    """A speed schedule for :func:`run_up`: piecewise linear in time.

    ``omega(t)`` [rad/s] runs through the knots
    ``(times[i], speeds[i])`` (``times`` in s, strictly increasing, starting at 0), held at
    the last speed after the last knot. ``theta = int_0^t omega`` is exact (quadratic per
    segment) and ``omegadot`` is the slope of the segment. Use :meth:`ramp` for the common
    cases. Arrays of knots with a leading batch axis describe a batch of schedules.

    **Arguments:**

    - `times`: ``(*batch, n)`` knot times [s], strictly increasing, starting at 0.
    - `speeds`: ``(*batch, n)`` the speeds there [rad/s], ``>= 0``.

    **Raises:**

    ``ValueError`` for knots of different shapes, not finite, not starting at 0, not
    increasing, or a negative speed.
    """

    times: Float[Array, "*batch n"]
    speeds: Float[Array, "*batch n"]

    def __check_init__(self):
        t, w = np.asarray(self.times, float), np.asarray(self.speeds, float)
        if t.shape != w.shape or t.ndim < 1 or t.shape[-1] < 1:
            raise ValueError(
                f"times and speeds must have the same shape (..., n), got {t.shape}, {w.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(w))):
            raise ValueError("times and speeds must be finite")
        if np.any(t[..., 0] != 0):
            raise ValueError("times must start at 0")
        if np.any(np.diff(t, axis=-1) <= 0):
            raise ValueError("times must be strictly increasing")
        if np.any(w < 0):
            raise ValueError("speeds must be >= 0")

    @classmethod
    def ramp(cls, omega_start, omega_end, duration, *, back: bool = False) -> SpeedProfile:
        """A constant-acceleration ramp (run-up, or run-up then coast-down).

        **Arguments:**

        - `omega_start`, `omega_end`: the speeds at both ends [rad/s] (broadcast).
        - `duration`: the time of the ramp [s], ``> 0``.
        - `back`: follow it with the mirror ramp back to ``omega_start`` (run-up then
          coast-down in one integration).

        **Returns:**

        A :class:`SpeedProfile`.

        **Raises:**

        ``ValueError`` for a duration that is not ``> 0`` (or knots :class:`SpeedProfile`
        refuses).
        """
        if not (np.all(np.asarray(duration) > 0)):
            raise ValueError(f"duration must be > 0, got {duration!r}")
        a, b, d = np.broadcast_arrays(
            *(np.asarray(x, float) for x in (omega_start, omega_end, duration))
        )
        if back:
            times = np.stack([0 * d, d, 2 * d], axis=-1)
            speeds = np.stack([a, b, a], axis=-1)
        else:
            times = np.stack([0 * d, d], axis=-1)
            speeds = np.stack([a, b], axis=-1)
        return cls(times=times, speeds=speeds)

    @property
    def duration(self) -> np.ndarray:
        """The time of the last knot [s]."""
        return np.asarray(self.times)[..., -1]

    def evaluate(self, t):
        """``(omega, omegadot, theta)`` at time ``t`` [s] (one schedule, traced or not)."""
        return _evaluate(jnp.asarray(self.times), jnp.asarray(self.speeds), t)


def _evaluate(times, speeds, t):
    """``(omega, omegadot, theta)`` of the piecewise-linear schedule at ``t``."""
    dt = jnp.diff(times)
    slope = jnp.diff(speeds) / jnp.where(dt > 0, dt, 1.0)
    theta_knots = jnp.concatenate([jnp.zeros(1), jnp.cumsum(0.5 * (speeds[1:] + speeds[:-1]) * dt)])
    n = times.shape[-1]
    i = jnp.clip(jnp.searchsorted(times, t, side="right") - 1, 0, n - 1)
    slope = jnp.concatenate([slope, jnp.zeros(1)])  # held after the last knot
    a = slope[i]
    dtau = t - times[i]
    omega = speeds[i] + a * dtau
    theta = theta_knots[i] + speeds[i] * dtau + 0.5 * a * dtau * dtau
    return omega, a, theta


class _RunUpArgs(eqx.Module):
    """The constants of the scaled eq. (9) for one lane."""

    zeta_e: Array
    zeta_i: Array
    eps: Array
    gamma: Array
    mu: Array
    omega0: Array
    times: Array  # knots in s = omega0 t
    ratios: Array  # knots of r = omega/omega0


def make_field(force: str = "exact"):
    """make_field(force="exact") -> f(s, y, args)

    The scaled vector field of eq. (9) of the seed paper with a time-varying speed (see the
    module docstring), in the time ``s = omega0 t`` and the state ``(x/L, dx/ds/L, y/L,
    dy/ds/L)``; ``args`` carries the rotor constants and the speed schedule in ``s``.
    """
    if force not in FORCES:
        raise ValueError(f"force {force!r} unknown: choose one of {FORCES}")

    def field(s, y, a: _RunUpArgs):
        u, up, v, vp = y[0], y[1], y[2], y[3]
        r, rdot, theta = _evaluate(a.times, a.ratios, s)
        k = wire_stiffness(u * u + v * v, a.mu, force)
        c = 2.0 * (a.zeta_e + a.zeta_i)
        sin, cos = sincos(theta)
        upp = a.eps * (r * r * cos + rdot * sin)
        upp = upp - c * up - 2.0 * a.zeta_i * r * v - k * u
        vpp = a.eps * (r * r * sin - rdot * cos) - a.gamma
        vpp = vpp - c * vp + 2.0 * a.zeta_i * r * u - k * v
        return jnp.stack([up, upp, vp, vpp])

    return field


class RunUp(eqx.Module):
    """A run-up's motion: the result of :func:`run_up`, for a batch of shape ``batch`` and
    ``N`` samples.

    - ``t``: ``(*batch, N)`` sample times [s]; ``omega``, ``omega_dot``: the speed [rad/s]
      and its rate [rad/s^2] there;
    - ``state``: ``(*batch, N, 4)`` the disk centre ``(x, xdot, y, ydot)`` [m, m/s];
    - ``status``: ``(*batch,)`` engine :class:`rotorjax.Status` codes.
    """

    t: Float[Array, "*batch N"]
    omega: Float[Array, "*batch N"]
    omega_dot: Float[Array, "*batch N"]
    state: Float[Array, "*batch N 4"]
    status: Int[Array, "*batch"]
    omega0: Float[Array, "*batch"]
    force: str = eqx.field(static=True)

    @property
    def radius(self) -> np.ndarray:
        """The whirl radius ``sqrt(x^2 + y^2)`` [m] at each sample."""
        s = np.asarray(self.state)
        return np.hypot(s[..., 0], s[..., 2])

    def envelope(self, window: int):
        """``(omega, amplitude, omega_dot)``: per window of ``window`` samples, the mean speed,
        the largest radius and the mean acceleration, ``(*batch, N // window)`` each."""
        n = (np.shape(self.t)[-1] // window) * window
        shape = (*np.shape(self.t)[:-1], n // window, window)
        rad = self.radius[..., :n].reshape(shape)
        om = np.asarray(self.omega)[..., :n].reshape(shape)
        od = np.asarray(self.omega_dot)[..., :n].reshape(shape)
        return om.mean(-1), rad.max(-1), od.mean(-1)


def _run_lane(field, args, y0, n_cycles, samples, cfg):
    lane = init_lane(field, args, 0.0, y0, cfg)
    out = run_cycles(field, args, lane, 0, n_cycles, cfg, recording=Recording(samples))
    return out.samples, out.lane.status


def run_up(
    rotor: PhysicalRotor,
    profile: SpeedProfile,
    y0=(0.0, 0.0, 0.0, 0.0),
    *,
    force: str = "exact",
    samples_per_period: int = 16,
    integrator: Integrator | None = None,
) -> RunUp:
    """Integrate a physical rotor through a speed schedule: a bench run-up or coast-down.

    The dimensional equations (9) of the seed paper with the speed following ``profile``
    (one integration through the whole schedule; the module docstring gives the equations).
    The rotor and the schedule may be batches (their leading axes broadcast); every lane is
    integrated for the longest schedule (shorter ones hold their last speed). The engine's
    tolerances apply to the state scaled by ``L`` (``x/L``).

    **Arguments:**

    - `rotor`: the :class:`rotorjax.PhysicalRotor`.
    - `profile`: the :class:`SpeedProfile`.
    - `y0`: the disk-centre state ``(x, xdot, y, ydot)`` [m, m/s] at ``t = 0``.
    - `force`: ``"exact"`` (the wire force of eq. 9) or ``"cubic"`` (that of eq. 18).
    - `samples_per_period`: samples per natural period ``2 pi / omega0`` of the output.
    - `integrator`: the engine settings (default :class:`rotorjax.Integrator`).

    **Returns:**

    A :class:`RunUp`.

    **Raises:**

    ``ValueError`` for an unknown ``force``, a ``samples_per_period`` that is not a
    positive integer or a ``y0`` that is not four components.
    """
    require_x64()
    cfg = Integrator() if integrator is None else integrator
    field = make_field(force)
    if not (isinstance(samples_per_period, int) and samples_per_period >= 1):
        raise ValueError(f"samples_per_period must be an integer >= 1, got {samples_per_period!r}")
    omega0 = np.asarray(rotor.omega0, float)
    L = np.asarray(rotor.L, float)
    times, speeds = np.asarray(profile.times, float), np.asarray(profile.speeds, float)
    y0 = np.asarray(y0, float)
    if y0.shape[-1:] != (4,):
        raise ValueError(f"y0 must be (x, xdot, y, ydot), got shape {y0.shape}")
    consts = {
        "zeta_e": np.asarray(rotor.zeta_e, float),
        "zeta_i": np.asarray(rotor.zeta_i, float),
        "eps": np.asarray(rotor.e, float) / L,
        "gamma": np.asarray(rotor.g, float) / (L * omega0**2),
        "mu": np.asarray(rotor.mu, float),
        "omega0": omega0,
        "L": L,
    }
    batch = np.broadcast_shapes(
        *(np.shape(v) for v in consts.values()), times.shape[:-1], y0.shape[:-1]
    )
    n = int(np.prod(batch)) if batch else 1
    flat = {k: np.broadcast_to(v, batch).reshape(n) for k, v in consts.items()}
    nk = times.shape[-1]
    ftimes = np.broadcast_to(times, (*batch, nk)).reshape(n, nk)
    fspeeds = np.broadcast_to(speeds, (*batch, nk)).reshape(n, nk)
    scale = np.stack([1 / flat["L"], 1 / (flat["L"] * flat["omega0"])] * 2, axis=-1)
    fy0 = np.broadcast_to(y0, (*batch, 4)).reshape(n, 4) * scale
    args = _RunUpArgs(
        zeta_e=flat["zeta_e"],
        zeta_i=flat["zeta_i"],
        eps=flat["eps"],
        gamma=flat["gamma"],
        mu=flat["mu"],
        omega0=flat["omega0"],
        times=ftimes * flat["omega0"][:, None],
        ratios=fspeeds / flat["omega0"][:, None],
    )
    s_end = float(np.max(args.times[:, -1]))
    n_cycles = max(1, math.ceil(s_end / TWO_PI - 1e-9))

    @eqx.filter_jit
    def chunk(a, y):
        return jax.vmap(lambda ai, yi: _run_lane(field, ai, yi, n_cycles, samples_per_period, cfg))(
            a, y
        )

    out, status = map_chunks(lambda a, y: chunk(a, y), (args, jnp.asarray(fy0)), n, cfg.chunk_size)
    out = np.asarray(out).reshape(n, n_cycles * samples_per_period, 4)
    s = TWO_PI * np.arange(n_cycles * samples_per_period) / samples_per_period
    t = s[None, :] / flat["omega0"][:, None]
    omega, omega_dot, _ = jax.vmap(
        lambda tk, wk, tt: jax.vmap(lambda ti: _evaluate(tk, wk, ti))(tt)
    )(jnp.asarray(ftimes), jnp.asarray(fspeeds), jnp.asarray(t))
    state = out / scale[:, None, :]
    N = t.shape[-1]
    return RunUp(
        t=to_device(t.reshape(*batch, N)),
        omega=to_device(np.asarray(omega).reshape(*batch, N)),
        omega_dot=to_device(np.asarray(omega_dot).reshape(*batch, N)),
        state=to_device(state.reshape(*batch, N, 4)),
        status=to_device(np.asarray(status).reshape(batch)),
        omega0=to_device(flat["omega0"].reshape(batch)),
        force=force,
    )
