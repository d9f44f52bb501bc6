"""The least-squares problem of a trajectory fit: the record cut into shooting segments, the
model simulated at the record's own sampling times, the residual, and the starting points.

The fit simulates the chosen model at the record's sampling times with
``diffrax.diffeqsolve(..., saveat=SaveAt(ts=...))`` (forward-mode differentiable) and
compares the simulated disk-centre motion with the measured one. The initial state
is fitted with the parameters (unless it is fixed): the record's first samples are noisy,
and a state fixed there would bias every estimate by what it misses. Multiple shooting
(``segments > 1``) gives each segment its own initial state and penalises the mismatch at the
joins, for long or sensitive records where one long shot cannot converge. Several starting
points run as one vmapped batch (the caller keeps the best).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._engine import SOLVERS
from .._io import Record
from .._model import get_model
from .fit import FitSettings
from .parameters import STATE_NAMES, initial_velocity, resolve, with_free
from .scaling import Setup, check_omega, setup, time_origin
from .scaling import initial_state as model_state
from .transforms import scale_state, transform_for

Array = jax.Array


def split_segments(n: int, segments: int):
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


def solve_segments(field, params, ts, y0, cfg: FitSettings):
    """The model's state at ``ts`` ``(S, M)`` from ``y0`` ``(S, 4)`` at ``ts[:, 0]``."""
    import diffrax  # imported where used: commands that do not fit start without it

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


class Problem(eqx.Module):
    """The least-squares problem of one trajectory fit (everything the residual needs).

    The optimiser's coordinates ``z`` are the free parameters' (through their transforms:
    the ``reported`` ones the caller named, then the components of the initial state it left
    neither free nor fixed, fitted as nuisance parameters) followed by the states ``(S - 1,
    4)`` of the segments after the first (scaled by ``state_scale``); ``theta`` is the same
    vector in natural units.
    """

    field: Callable = eqx.field(static=True)
    units: str = eqx.field(static=True)
    omega: float | None = eqx.field(static=True)
    free: tuple = eqx.field(static=True)
    reported: int = eqx.field(static=True)  # the first ``reported`` of ``free`` are the caller's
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
        """Every parameter's value, the free ones at ``theta``."""
        return with_free(self.base, self.free, theta)

    def initial_states(self, theta):
        """(the segments' initial states (S, 4) in model units, setup) at ``theta``."""
        p = len(self.free)
        v = self.values(theta)
        st = setup(v, self.units, self.omega)
        y0 = jnp.concatenate([model_state(v, st)[None], theta[p:].reshape(-1, 4)], axis=0)
        return y0, st

    def simulate(self, theta):
        """(states (S, M, 4) in model units, initial states, setup) at natural ``theta``."""
        y0, st = self.initial_states(theta)
        tau = st.tau0 + st.tau_per_t * (self.time - time_origin(self.units, self.time[0, 0]))
        return solve_segments(self.field, st.params, tau, y0, self.cfg), y0, st

    def residual_parts(self, theta):
        """(the data residual (S M 2,), the defects at the joins (4 (S - 1),)), both relative
        to the record's amplitude."""
        ys, y0, st = self.simulate(theta)
        pred = ys[..., jnp.array([0, 2])] / st.u_per_x
        res = (pred - self.data) * self.mask[..., None] / self.scale
        res = jnp.where(self.mask[..., None] > 0, res, 0.0)
        ends = ys[jnp.arange(self.segments), self.end]  # (S, 4)
        cscale = self.scale * st.u_per_x
        defect = (ends[:-1] - y0[1:]) / cscale
        return res.reshape(-1), defect.reshape(-1)

    def residual(self, theta):
        """The residual Levenberg-Marquardt minimises: the data's, then the weighted joins'."""
        res, defect = self.residual_parts(theta)
        return jnp.concatenate([res, self.weight * defect])

    def to_natural(self, z):
        """``theta`` at the optimiser's coordinates ``z``."""
        p = len(self.free)
        head = jnp.stack([t.to_natural(z[i]) for i, t in enumerate(self.transforms)])
        return jnp.concatenate([head, self.state_scale * z[p:]])


def starting_points(z0, transforms, starts, free, rng_seed: int):
    """Starting points ``(n, P)`` in the free coordinates: ``z0`` alone (``starts`` None or
    1), ``z0`` and ``starts - 1`` random perturbations of it in the parameters ``free`` (the
    first of ``z0``; an int; ``rng_seed`` fixes them), or one start per value of ``{name:
    values}`` (the other parameters at ``z0``).

    **Raises:** ``ValueError`` for ``starts < 1``, a dict whose lists differ in length or name
    a parameter that is not free, or any other type.
    """
    if starts is None or starts == 1:
        return z0[None]
    if isinstance(starts, int):
        if starts < 1:
            raise ValueError(f"starts must be >= 1, got {starts}")
        rng = np.random.default_rng(rng_seed)
        out = np.repeat(z0[None], starts, axis=0)
        for i, t in enumerate(transforms[: len(free)]):  # the nuisance state keeps its start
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


def make_problem(
    model, record, free, fixed, init, bounds, omega, segments, continuity_weight, settings,
    initial_state="fit",
):  # fmt: skip
    """The least-squares problem of a trajectory fit and its start.

    **Arguments:** as :func:`rotorjax.identify` takes them (``settings`` a
    :class:`FitSettings`; ``initial_state``: ``"fit"``, the components of the initial state
    neither free nor fixed are fitted as nuisance parameters, or ``"record"``, they are held
    at the record's first samples and finite-difference velocities).

    **Returns:** ``(problem, zp, tail)``: the :class:`Problem`, the free parameters' start
    ``(P,)`` and the segment states' start ``(4 (S - 1),)``, in the problem's normalised
    coordinates.

    **Raises:** ``ValueError`` for a record that is not a :class:`rotorjax.Record` or is
    constant, a ``continuity_weight`` that is not positive, too many segments, an
    ``initial_state`` other than ``"fit"`` or ``"record"``, and whatever
    :func:`~rotorjax._identify.parameters.resolve` refuses.
    """
    if initial_state not in ("fit", "record"):
        raise ValueError(f"initial_state must be 'fit' or 'record', got {initial_state!r}")
    if not isinstance(record, Record):
        raise ValueError(f"record must be a Record (see read_record), got {type(record).__name__}")
    if not (math.isfinite(continuity_weight) and continuity_weight > 0):
        raise ValueError(f"continuity_weight must be > 0, got {continuity_weight!r}")
    field = get_model(model)
    units = record.units
    omega = check_omega(units, omega)
    reported, values, transforms = resolve(units, record, free, fixed, init, bounds)
    nuisance = ()
    if initial_state == "fit":
        nuisance = tuple(n for n in STATE_NAMES if n not in reported and n not in (fixed or {}))
        transforms.update({n: transform_for(n, {}) for n in nuisance})
    free = reported + nuisance
    index, mask, end = split_segments(len(record), segments)
    data = record.data
    scale = float(np.max(np.std(data, axis=0)))
    if not scale > 0:
        raise ValueError(f"{record.source}: the record's motion is constant")
    # the free coordinates of the initial state and of the segment states are normalised by
    # the record's amplitude (and its frequency), so Levenberg-Marquardt sees O(1) parameters
    st = setup({n: jnp.asarray(v) for n, v in values.items()}, units, omega)
    scale_state(transforms, scale, float(st.tau_per_t))
    state_scale = scale * float(st.u_per_x)
    problem = Problem(
        field=field,
        units=units,
        omega=omega,
        free=free,
        reported=len(reported),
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
    zp = np.array([transforms[n].to_free(values[n], n) for n in free])
    tail = _segment_starts(record, index, st).reshape(-1) / state_scale
    return problem, zp, tail


def _segment_starts(record: Record, index, st: Setup) -> np.ndarray:
    """The initial states ``(S - 1, 4)`` of the segments after the first, from the data (model
    units at the starting values): each segment's first sample and the finite-difference
    velocity there."""
    seg0 = []
    for s in range(1, index.shape[0]):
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
    return np.asarray(seg0, float)
