"""Bifurcation sweeps and frequency responses: one parameter (or a path) against the motion.

A sweep runs a model at each value of one parameter, for several named initial-condition
sets, and keeps the stroboscopic section points after the transient: projected on one state
component against the swept value they form a bifurcation diagram (Fig. 6 of the seed
paper). Along a *path* the other parameters follow the swept one: eq. (27) of the paper is
the path of a fixed physical rotor whose speed ratio ``r`` changes (``he, hi, B1 ~ 1/r``,
``B0 ~ 1/r^3``, :func:`rotorjax.fixed_rotor_path`); a :class:`rotorjax.PhysicalRotor` swept
in ``omega`` is another.

Two modes:

- ``"independent"``: every value starts from the given initial states; all values x IC sets
  run as one batched engine call;
- ``"continuation-up"`` / ``"continuation-down"`` / ``"continuation-both"``: each value
  starts from the previous value's final state (one batched call over the IC sets per
  value), swept up, down or both, so that hysteresis and coexisting attractors show.

The amplitude of the steady motion, ``max sqrt(u^2 + v^2)`` over the recorded orbit, against
``r`` is the frequency response; with ``B0 = 0`` the coupled model (18) has the exact
synchronous circular whirl of :func:`whirl_branches` (the backbone) to compare it with.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._analysis import motion_label
from .._engine import Integrator, Status, require_x64, simulate
from .._model import (
    PARAM_NAMES,
    Params,
    PhysicalRotor,
    SweepPath,
    VectorField,
    model_name,
)

MODES = ("independent", "continuation-up", "continuation-down", "continuation-both")
PATH_LAWS = ("none", "fixed_rotor", "physical")

# ---------------------------------------------------------------------------------------------
# The backbone: the exact synchronous circular whirl of eq. (18) with B0 = 0.
# ---------------------------------------------------------------------------------------------


class WhirlBranches(eqx.Module):
    """The synchronous circular whirls at each point of a batch (``(*batch, 3)`` arrays,
    branches sorted by radius, NaN where a branch does not exist).

    - ``radius``: ``a``, the roots of ``a^2 [(1/r^2 + a^2 - 1)^2 + he^2] = B1^2``;
    - ``phase``: ``phi``, the lag of the whirl ``u = a cos(tau - phi)``, ``v = a sin(tau - phi)``;
    - ``stable``: whether the whirl is asymptotically stable (all eigenvalues of the
      linearisation in the frame rotating with the forcing in the open left half-plane);
    - ``growth``: the largest real part of those eigenvalues (``1/tau``).
    """

    radius: Float[Array, "*batch 3"]
    phase: Float[Array, "*batch 3"]
    stable: Array
    growth: Float[Array, "*batch 3"]

    def state(self) -> np.ndarray:
        """The state ``(u, u', v, v')`` of each whirl at ``tau = 0``, ``(*batch, 3, 4)``."""
        a, phi = np.asarray(self.radius), np.asarray(self.phase)
        return np.stack(
            [a * np.cos(phi), a * np.sin(phi), -a * np.sin(phi), a * np.cos(phi)], axis=-1
        )


def _whirl_jacobian(p, q, c, he, h):
    """Jacobian of eq. (18) (B0 = 0) in the frame rotating with the forcing, at the whirl.

    With ``z = u + i v = w e^{i tau}``, ``w = p + i q``, eq. (18) reads
    ``w'' + (2i + h) w' + (1/r^2 + |w|^2 - 1 + i he) w = B1``: autonomous, and the whirl is
    its fixed point. State order ``(p, p', q, q')``; ``c = 1/r^2 + |w|^2 - 1``.
    """
    zero, one = np.zeros_like(p), np.ones_like(p)
    rows = [
        [zero, one, zero, zero],
        [-c - 2 * p * p, -h, he - 2 * p * q, 2 * one],
        [zero, zero, zero, one],
        [-he - 2 * p * q, -2 * one, -c - 2 * q * q, -h],
    ]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


def whirl_branches(r, he, B1, hi=0.0) -> WhirlBranches:
    """whirl_branches(r, he, B1, hi=0.0) -> WhirlBranches

    Every synchronous circular whirl ``u = a cos(tau - phi)``, ``v = a sin(tau - phi)`` of the
    coupled model, eq. (18) of the seed paper, with ``B0 = 0``: substituting gives
    ``a [(1/r^2 + a^2 - 1) + i he] = B1 e^{i phi}``, so ``a^2`` solves the cubic
    ``s [(1/r^2 + s - 1)^2 + he^2] = B1^2`` (up to three branches; internal damping drops
    out of the radius) and ``tan phi = he / (1/r^2 + a^2 - 1)``. Stability does depend on
    ``hi``: it is read from the eigenvalues of the linearisation in the rotating frame.
    ``r, he, B1, hi`` broadcast; the result has shape ``(*batch, 3)``.
    """
    r, he, B1, hi = np.broadcast_arrays(*(np.asarray(x, float) for x in (r, he, B1, hi)))
    shape = r.shape
    radius = np.full((*shape, 3), np.nan)
    for idx in np.ndindex(shape):
        k = 1.0 / r[idx] ** 2 - 1.0
        roots = np.roots([1.0, 2.0 * k, k * k + he[idx] ** 2, -(B1[idx] ** 2)])
        real = roots[np.abs(roots.imag) <= 1e-9 * max(1.0, np.max(np.abs(roots)))].real
        s = np.sort(real[real > 0])
        # polish each root of the cubic with two Newton steps
        for _ in range(2):
            g = s * ((k + s) ** 2 + he[idx] ** 2) - B1[idx] ** 2
            dg = (k + s) ** 2 + he[idx] ** 2 + 2 * s * (k + s)
            s = np.where(dg != 0, s - g / np.where(dg != 0, dg, 1.0), s)
        radius[idx][: len(s)] = np.sqrt(s)
    c = 1.0 / r[..., None] ** 2 + radius**2 - 1.0
    phase = np.arctan2(he[..., None] * radius, radius * c)
    p, q = radius * np.cos(phase), -radius * np.sin(phase)
    h = (he + hi)[..., None]
    jac = _whirl_jacobian(
        np.nan_to_num(p),
        np.nan_to_num(q),
        np.nan_to_num(c),
        np.broadcast_to(he[..., None], p.shape),
        np.broadcast_to(h, p.shape),
    )
    growth = np.max(np.linalg.eigvals(jac).real, axis=-1)
    missing = np.isnan(radius)
    growth = np.where(missing, np.nan, growth)
    return WhirlBranches(radius=radius, phase=phase, stable=(growth < 0) & ~missing, growth=growth)


def backbone_folds(r, he, B1) -> np.ndarray:
    """backbone_folds(r, he, B1) -> r values

    The speed ratios in the sorted, finely spaced ``r`` where the number of circular-whirl
    branches changes (the saddle-node folds where an up or down sweep jumps), located by
    linear interpolation of the branch count.
    """
    r = np.asarray(r, float)
    count = np.sum(np.isfinite(whirl_branches(r, he, B1).radius), axis=-1)
    change = np.nonzero(np.diff(count))[0]
    return 0.5 * (r[change] + r[change + 1])


# ---------------------------------------------------------------------------------------------
# Paths through parameter space.
# ---------------------------------------------------------------------------------------------


# ``SweepPath``, how the parameters follow the swept value, is the one parameter-path
# concept of ``_model`` (:class:`rotorjax.ParameterPath`) built the sweeps' way.


# ---------------------------------------------------------------------------------------------
# The sweep.
# ---------------------------------------------------------------------------------------------


class Sweep(eqx.Module):
    """The result of :func:`bifurcation`: arrays of shape ``(D, V, I, ...)`` for ``D``
    directions (1, or 2 for ``"continuation-both"``: up then down), ``V`` swept values and
    ``I`` initial-condition sets.

    - ``section``: ``(D, V, I, K, 4)`` the section points after the transient;
    - ``final_state``: ``(D, V, I, 4)``; ``status``: ``(D, V, I)`` engine :class:`Status`;
    - ``amplitude``: ``(D, V, I)`` ``max sqrt(u^2 + v^2)`` over the recorded orbit (NaN when
      the orbit was not sampled, ``samples_per_cycle = 0``);
    - ``period``: ``(D, V, I)`` the minimal period in forcing cycles (0: none found up to
      ``max_period``); ``lyapunov``: ``(D, V, I)`` the largest exponent (NaN if not asked);
    - ``motion``: ``(D, V, I)`` a :class:`rotorjax._classify.Motion` code.

    ``values`` holds the swept values in increasing order for every direction (the down
    sweep is stored reversed back); ``params`` the parameters at each value, ``(V,)``.
    """

    parameter: str = eqx.field(static=True)
    values: Float[Array, " V"]
    params: Params
    ic_names: tuple[str, ...] = eqx.field(static=True)
    initial_states: Float[Array, "I 4"]
    directions: tuple[str, ...] = eqx.field(static=True)
    section: Float[Array, "D V I K 4"]
    final_state: Float[Array, "D V I 4"]
    status: Int[Array, "D V I"]
    amplitude: Float[Array, "D V I"]
    period: Int[Array, "D V I"]
    lyapunov: Float[Array, "D V I"]
    motion: Int[Array, "D V I"]
    mode: str = eqx.field(static=True)
    model: str = eqx.field(static=True)
    transient_cycles: int = eqx.field(static=True)

    def projection(self, component: int | str = 0):
        """The section points on one state component: ``(D, V, I, K)``.

        ``component``: an index or one of ``"u", "u'", "v", "v'"``.
        """
        names = {"u": 0, "u'": 1, "up": 1, "v": 2, "v'": 3, "vp": 3}
        if isinstance(component, str):
            if component not in names:
                raise ValueError(f"component {component!r} unknown: choose one of u, u', v, v'")
            component = names[component]
        return np.asarray(self.section)[..., component]

    def motion_label(self, d: int, v: int, i: int) -> str:
        """A readable label, e.g. ``"period-4"``, ``"chaotic"`` (``rotorjax._classify``)."""
        return motion_label(int(self.motion[d, v, i]), int(self.period[d, v, i]))

    def to_dataset(self):
        """The sweep as an ``xarray.Dataset`` with dims ``(direction, <parameter>, ic, k,
        component)``: variables ``section``, ``final_state``, ``status``, ``amplitude``,
        ``period``, ``lyapunov``, ``motion`` and the parameters along the path."""
        import xarray as xr

        p = self.parameter
        dims3 = ("direction", p, "ic")
        comps = ["u", "u'", "v", "v'"]
        data = {
            "section": (dims3 + ("k", "component"), np.asarray(self.section)),
            "final_state": (dims3 + ("component",), np.asarray(self.final_state)),
            "status": (dims3, np.asarray(self.status)),
            "amplitude": (dims3, np.asarray(self.amplitude)),
            "period": (dims3, np.asarray(self.period)),
            "lyapunov": (dims3, np.asarray(self.lyapunov)),
            "motion": (dims3, np.asarray(self.motion)),
            "initial_state": (("ic", "component"), np.asarray(self.initial_states)),
        }
        for name in PARAM_NAMES:
            if name != p:
                data[name] = (
                    (p,),
                    np.broadcast_to(np.asarray(getattr(self.params, name)), (len(self.values),)),
                )
        ds = xr.Dataset(
            data,
            coords={
                "direction": list(self.directions),
                p: np.asarray(self.values),
                "ic": list(self.ic_names),
                "component": comps,
            },
        )
        ds.attrs.update(
            kind="sweep",
            parameter=p,
            mode=self.mode,
            model=self.model,
            transient_cycles=self.transient_cycles,
        )
        return ds


def _named_states(initial_conditions) -> tuple[tuple[str, ...], np.ndarray]:
    if isinstance(initial_conditions, dict):
        names = tuple(str(k) for k in initial_conditions)
        states = np.array([np.asarray(v, float) for v in initial_conditions.values()])
    else:
        states = np.asarray(initial_conditions, float)
        if states.ndim == 1:
            states = states[None]
        names = tuple(f"ic{i}" for i in range(len(states)))
    if states.ndim != 2 or states.shape[-1] != 4 or len(states) == 0:
        raise ValueError(
            "initial_conditions must be a {name: (u, u', v, v')} dict or an (I, 4) array, "
            f"got shape {states.shape}"
        )
    if not np.all(np.isfinite(states)):
        raise ValueError("initial_conditions must be finite")
    return names, states


def _measure(field, params, y0, *, transient, record, samples, lyapunov, max_period, settings, cfg):
    """One batched engine call through :func:`rotorjax._analysis.analyse` (section, period,
    exponent, motion), then the amplitude ``max sqrt(u^2 + v^2)`` over ``min(record, 32)``
    further sampled cycles from the final state (the same steady orbit, continued)."""
    from .._analysis import analyse

    res = analyse(
        field,
        params,
        y0,
        transient_cycles=transient,
        record_cycles=record,
        lyapunov="largest" if lyapunov else "none",
        max_period=max_period,
        section_points_kept=record,
        integrator=cfg,
        settings=settings,
    )
    final = np.asarray(res.final_state)
    status = np.asarray(res.status)
    if samples:
        start = np.where(np.isfinite(final), final, 0.0)
        more = simulate(
            field,
            params,
            start,
            record_cycles=min(record, 32),
            samples_per_cycle=samples,
            integrator=cfg,
        )
        s = np.asarray(more.samples)
        amp = np.max(np.hypot(s[..., 0], s[..., 2]), axis=(-2, -1))
        amp = np.where(status == Status.ok, amp, np.nan)
    else:
        amp = np.full(status.shape, np.nan)
    lam = np.asarray(res.lyapunov)
    lam = lam[..., 0] if lam.shape[-1] else np.full(status.shape, np.nan)
    return dict(
        section=np.asarray(res.section),
        final_state=final,
        status=status,
        amplitude=amp,
        period=np.asarray(res.period),
        lyapunov=lam,
        motion=np.asarray(res.motion),
    )


class SweepStep(eqx.Module):
    """One block of a sweep: direction index ``d``, the value indices ``values`` run in one
    batched call, and ``after`` (the step whose final states it starts from, or -1)."""

    d: int = eqx.field(static=True)
    values: tuple[int, ...] = eqx.field(static=True)
    after: int = eqx.field(static=True)


def directions_of(mode: str) -> tuple[str, ...]:
    """The directions stored by a sweep mode (``("independent",)``, ``("up",)``, ...)."""
    if mode not in MODES:
        raise ValueError(f"mode {mode!r} unknown: choose one of {MODES}")
    return {
        "independent": ("independent",),
        "continuation-up": ("up",),
        "continuation-down": ("down",),
        "continuation-both": ("up", "down"),
    }[mode]


def sweep_steps(mode: str, num_values: int, values_per_step: int | None = None):
    """sweep_steps(mode, num_values, values_per_step=None) -> list of SweepStep

    The plan of a sweep: independent values in blocks of ``values_per_step`` (default all
    in one batched call); continuation one value per step, each after the previous one (the
    down sweep of ``"continuation-both"`` starts from the last up step).
    """
    steps: list[SweepStep] = []
    if mode == "independent":
        size = num_values if values_per_step is None else max(1, int(values_per_step))
        for start in range(0, num_values, size):
            steps.append(SweepStep(0, tuple(range(start, min(start + size, num_values))), -1))
        return steps
    for d, direction in enumerate(directions_of(mode)):
        order = range(num_values) if direction == "up" else range(num_values - 1, -1, -1)
        for v in order:
            steps.append(SweepStep(d, (v,), len(steps) - 1))
    return steps


FIELDS = ("section", "final_state", "status", "amplitude", "period", "lyapunov", "motion")


def bifurcation(
    model: str | VectorField,
    path: SweepPath,
    values,
    initial_conditions,
    *,
    mode: str = "independent",
    transient_cycles: int = 2000,
    record_cycles: int = 200,
    samples_per_cycle: int = 16,
    lyapunov: bool = True,
    max_period: int = 16,
    settings=None,
    integrator: Integrator | None = None,
    values_per_step: int | None = None,
    store=None,
    progress: Callable[[int], None] | None = None,
) -> Sweep:
    """bifurcation(model, path, values, initial_conditions, *, mode="independent",
    transient_cycles=2000, record_cycles=200, samples_per_cycle=16, lyapunov=True,
    max_period=16, settings=ClassifierSettings(), integrator=Integrator(),
    values_per_step=None, store=None, progress=None) -> Sweep

    Sweep ``path.parameter`` over ``values`` (1-d, strictly increasing) for every named
    initial state and keep ``record_cycles`` section points after ``transient_cycles``.

    - ``initial_conditions``: ``{name: (u, u', v, v')}`` or an ``(I, 4)`` array;
    - ``mode``: ``"independent"`` (values x ICs in one batched call, or in blocks of
      ``values_per_step`` values) or ``"continuation-up"``, ``"continuation-down"``,
      ``"continuation-both"`` (each value starts from the previous value's final state, IC
      by IC, one batched call over the ICs per value; the first value from the given
      states; a lane that failed restarts the next value from its initial state);
    - ``samples_per_cycle``: samples per cycle for the amplitude (0: no amplitude);
    - ``lyapunov``: compute the largest exponent (tells chaos from quasi-periodicity);
      ``max_period``, ``settings``: the period search and classifier thresholds of
      :func:`rotorjax._analysis.analyse`;
    - ``store``: optional object with ``done(i) -> bool``, ``load(i) -> dict`` and
      ``commit(i, step, out)`` for each step ``i`` of :func:`sweep_steps` (how a file-backed
      run resumes: done steps are loaded, not recomputed);
    - ``progress``: ``callable(n)`` called with the number of lanes finished.

    Each classification is that of :func:`rotorjax._analysis.analyse`. The bifurcation
    diagrams of section 5 (Fig. 6) of the seed paper.
    """
    require_x64()
    directions = directions_of(mode)
    values = np.asarray(values, float)
    if values.ndim != 1 or len(values) == 0 or not np.all(np.isfinite(values)):
        raise ValueError("values must be a non-empty 1-d array of finite numbers")
    if len(values) > 1 and not np.all(np.diff(values) > 0):
        raise ValueError("values must be strictly increasing")
    names, states = _named_states(initial_conditions)
    cfg = Integrator() if integrator is None else integrator
    params = path.params(values).broadcast((len(values),))
    kw = dict(
        transient=int(transient_cycles),
        record=int(record_cycles),
        samples=int(samples_per_cycle),
        lyapunov=bool(lyapunov),
        max_period=int(max_period),
        settings=settings,
        cfg=cfg,
    )
    V, n_ic = len(values), len(states)
    out_arrays: dict[str, np.ndarray] = {}
    finals: dict[int, np.ndarray] = {}
    for i, step in enumerate(sweep_steps(mode, V, values_per_step)):
        idx = np.array(step.values)
        if store is not None and store.done(i):
            out = store.load(i)
        else:
            if step.after >= 0:
                prev = finals[step.after]
                y = np.where(np.all(np.isfinite(prev), axis=-1, keepdims=True), prev, states)
            else:
                y = states
            p = jax.tree_util.tree_map(lambda x, idx=idx: np.asarray(x)[idx][:, None], params)
            p = p.broadcast((len(idx), n_ic))
            y = np.broadcast_to(y, (len(idx), n_ic, 4))
            out = _measure(model, p, y, **kw)
            if store is not None:
                store.commit(i, step, out)
        if progress is not None:
            progress(len(idx) * n_ic)
        finals[i] = np.asarray(out["final_state"])[-1]
        for k in FIELDS:
            a = np.asarray(out[k])
            if k not in out_arrays:
                out_arrays[k] = np.zeros((len(directions), V, *a.shape[1:]), a.dtype)
                if a.dtype.kind == "f":
                    out_arrays[k][...] = np.nan
            out_arrays[k][step.d, idx] = a
    return Sweep(
        parameter=path.parameter,
        values=jnp.asarray(values),
        params=params,
        ic_names=names,
        initial_states=jnp.asarray(states),
        directions=directions,
        mode=mode,
        model=model_name(model),
        transient_cycles=int(transient_cycles),
        **{k: jnp.asarray(v) for k, v in out_arrays.items()},
    )


def frequency_response(
    model: str | VectorField,
    path: SweepPath,
    values,
    initial_state=(0.0, 0.0, 0.0, 0.0),
    *,
    transient_cycles: int = 300,
    record_cycles: int = 20,
    samples_per_cycle: int = 16,
    integrator: Integrator | None = None,
    progress=None,
) -> Sweep:
    """frequency_response(model, path, values, initial_state=(0, 0, 0, 0), *,
    transient_cycles=300, record_cycles=20, samples_per_cycle=16, integrator=Integrator(),
    progress=None) -> Sweep

    The steady amplitude against the swept value, swept up then down with continuation
    (``mode="continuation-both"``, one IC set named ``"start"``): the run-up / coast-down of
    a hardening rotor, with its jumps. ``Sweep.amplitude[0]`` is the up sweep,
    ``amplitude[1]`` the down sweep. Compare with :func:`whirl_branches` when ``B0 = 0``.
    """
    return bifurcation(
        model,
        path,
        values,
        {"start": np.asarray(initial_state, float)},
        mode="continuation-both",
        transient_cycles=transient_cycles,
        record_cycles=record_cycles,
        samples_per_cycle=samples_per_cycle,
        lyapunov=False,
        integrator=integrator,
        progress=progress,
    )


# ---------------------------------------------------------------------------------------------
# Specs and files: ``rotorjax bifurcation SPEC.toml --out B.h5``.
# ---------------------------------------------------------------------------------------------

SWEEP_TOP_KEYS = (
    "model",
    "title",
    "sweep",
    "path",
    "grid",
    "initial_conditions",
    "integration",
    "analysis",
)
SWEEP_FORMAT = "rotorjax-sweep"
SWEEP_FORMAT_VERSION = 1


class SweepSpec(eqx.Module):
    """SweepSpec(model, path, values, mode, initial_conditions, integration, analysis,
    title="", values_per_step=None, data=None)

    A validated sweep specification (:func:`parse_sweep_spec`). ``data`` keeps the plain
    dict it came from (stored with the results, compared on resume).
    """

    model: str = eqx.field(static=True)
    path: SweepPath
    values: np.ndarray
    mode: str = eqx.field(static=True)
    initial_conditions: tuple = eqx.field(static=True)
    integration: object = eqx.field(static=True)
    analysis: object = eqx.field(static=True)
    title: str = eqx.field(default="", static=True)
    values_per_step: int | None = eqx.field(default=None, static=True)
    data: dict | None = eqx.field(default=None, static=True)

    def run(self, *, store=None, progress=None) -> Sweep:
        """Run the sweep in memory (or into ``store``): :func:`bifurcation`."""
        a = self.analysis
        settings = a.kwargs().get("settings")
        return bifurcation(
            self.model,
            self.path,
            self.values,
            {n: s for n, s in self.initial_conditions},
            mode=self.mode,
            transient_cycles=self.integration.transient_cycles,
            record_cycles=self.integration.record_cycles,
            samples_per_cycle=a.samples_per_cycle,
            lyapunov=a.lyapunov != "none",
            max_period=a.max_period,
            settings=settings,
            integrator=self.integration.integrator(),
            values_per_step=self.values_per_step,
            store=store,
            progress=progress,
        )


def _params_table(where: str, table, required=("r",)) -> Params:
    from .._specs import check_number, check_table, reject_unknown, spec_error

    table = check_table(where, table)
    reject_unknown(where, table, PARAM_NAMES)
    for key in required:
        if key not in table:
            spec_error(where, f"missing {key!r}")
    try:
        return Params(**{k: check_number(f"{where}.{k}", v) for k, v in table.items()})
    except ValueError as err:
        spec_error(where, str(err))


def parse_sweep_spec(data: dict) -> SweepSpec:
    """parse_sweep_spec(data) -> SweepSpec

    Validate a sweep specification given as a plain dict (parsed TOML)::

        model = "coupled"
        [sweep]
        parameter = "r"                  # a field of Params, or "omega" on a physical path
        values = { start = 0.5, stop = 10.0, step = 0.25 }   # or a list
        mode = "independent"             # or continuation-up / -down / -both
        values_per_step = 8              # optional: independent values per batched call
        [path]                           # optional
        law = "fixed_rotor"              # or "physical" (with rotor = {L, d, m, E, T0, ...})
        reference = { r = 3.5, he = 0.05, hi = 0.0, B0 = 0.045, B1 = 0.179 }
        [grid]                           # law "none": the fixed parameters (scalars)
        [initial_conditions]  [integration]  [analysis]   # as in atlas specs

    Errors are ``ValueError`` naming the key, raised before any work.
    """
    from .._specs import (
        check_integer,
        check_table,
        parse_analysis,
        parse_initial_conditions,
        parse_integration,
        parse_model,
        parse_values,
        reject_unknown,
        spec_error,
    )

    data = check_table("spec", data)
    reject_unknown("", data, SWEEP_TOP_KEYS)
    model = parse_model(data)
    title = data.get("title", "")
    if not isinstance(title, str):
        spec_error("title", f"must be a string, got {title!r}")
    if "sweep" not in data:
        spec_error("sweep", "missing table")
    sweep = check_table("sweep", data["sweep"])
    reject_unknown("sweep", sweep, ("parameter", "values", "mode", "values_per_step"))
    for key in ("parameter", "values"):
        if key not in sweep:
            spec_error("sweep", f"missing {key!r}")
    parameter = sweep["parameter"]
    values = parse_values("sweep.values", sweep["values"])
    values = np.atleast_1d(values)
    if len(values) > 1 and not np.all(np.diff(values) > 0):
        spec_error("sweep.values", "must be strictly increasing")
    mode = sweep.get("mode", "independent")
    if mode not in MODES:
        spec_error("sweep.mode", f"must be one of {MODES}, got {mode!r}")
    vps = sweep.get("values_per_step")
    if vps is not None:
        vps = check_integer("sweep.values_per_step", vps, 1)
    path_t = check_table("path", data.get("path", {"law": "none"}))
    reject_unknown("path", path_t, ("law", "reference", "rotor"))
    law = path_t.get("law", "none")
    if law not in PATH_LAWS:
        spec_error("path.law", f"must be one of {PATH_LAWS}, got {law!r}")
    if law == "fixed_rotor":
        if "reference" not in path_t:
            spec_error("path.reference", "the fixed_rotor law needs a reference point")
        if "grid" in data:
            spec_error("grid", "not used with the fixed_rotor law (give path.reference)")
        base = _params_table("path.reference", path_t["reference"])
        rotor = None
    elif law == "physical":
        from .._specs import check_number

        rt = check_table("path.rotor", path_t.get("rotor"))
        allowed = ("L", "d", "m", "E", "T0", "e", "zeta_e", "zeta_i", "g")
        reject_unknown("path.rotor", rt, allowed)
        try:
            rotor = PhysicalRotor(**{k: check_number(f"path.rotor.{k}", v) for k, v in rt.items()})
        except TypeError as err:
            spec_error("path.rotor", f"incomplete rotor ({err})")
        except ValueError as err:
            spec_error("path.rotor", str(err))
        base = None
    else:
        grid = check_table("grid", data.get("grid", {}))
        fixed = {k: v for k, v in grid.items()}
        fixed.setdefault(parameter, float(values[0]))
        base = _params_table("grid", fixed, required=())
        rotor = None
    try:
        path = SweepPath(parameter, law, base, rotor)
        path.params(values)
    except ValueError as err:
        spec_error("sweep.parameter" if "parameter" in str(err) else "sweep.values", str(err))
    return SweepSpec(
        model=model,
        path=path,
        values=values,
        mode=mode,
        initial_conditions=parse_initial_conditions(data.get("initial_conditions")),
        integration=parse_integration(data.get("integration")),
        analysis=parse_analysis(data.get("analysis")),
        title=title,
        values_per_step=vps,
        data=data,
    )


def load_sweep_spec(path: str) -> SweepSpec:
    """load_sweep_spec(path) -> SweepSpec: read and validate a TOML sweep specification."""
    from .._io import load_toml

    return load_toml(path, parse_sweep_spec)


class _SweepFile:
    """The durable store of a sweep (:class:`rotorjax._io.PieceStore`): a layout, then one
    piece per step of :func:`sweep_steps` as it finishes; the final file has datasets
    ``(D, V, I, ...)`` and a ``done`` flag per step. A killed run resumes at the first step
    not committed."""

    def __init__(self, path: str, spec: SweepSpec, steps):
        from .._io import PieceStore

        self.path, self.spec, self.steps = path, spec, steps
        self.store = PieceStore(path)
        self._done = self.store.done(len(steps))

    def _layout(self, first_shapes: dict):
        import json
        import uuid

        from .._io import environment_attrs

        spec = self.spec
        V = len(spec.values)

        def write(f):
            f.attrs["format"] = SWEEP_FORMAT
            f.attrs["format_version"] = SWEEP_FORMAT_VERSION
            f.attrs["spec"] = json.dumps(_jsonable(spec.data))
            f.attrs["title"] = spec.title
            f.attrs["model"] = spec.model
            f.attrs["parameter"] = spec.path.parameter
            f.attrs["mode"] = spec.mode
            f.attrs["complete"] = False
            f.attrs["result_fields"] = json.dumps(
                {
                    k: [list(shape), np.dtype(dtype).str]
                    for k, (shape, dtype) in first_shapes.items()
                }
            )
            f.attrs["steps"] = json.dumps([[st.d, list(st.values)] for st in self.steps])
            f.attrs["run_id"] = uuid.uuid4().hex  # tells this run's pieces from a later run's
            for k, v in environment_attrs().items():
                f.attrs[k] = v
            f.create_dataset("values", data=spec.values)
            f.create_dataset(
                "ic", data=np.array([n for n, _ in spec.initial_conditions], dtype="S")
            )
            f.create_dataset("y0", data=np.array([s for _, s in spec.initial_conditions]))
            f.create_dataset("directions", data=np.array(directions_of(spec.mode), dtype="S"))
            g = f.create_group("params")
            params = spec.path.params(spec.values).broadcast((V,))
            for k in PARAM_NAMES:
                g.create_dataset(k, data=np.asarray(getattr(params, k)))

        return write

    def done(self, i: int) -> bool:
        return bool(self._done[i])

    def load(self, i: int) -> dict:
        return self.store.load(i)

    def commit(self, i: int, step, out: dict):
        if not self.store.started:
            shapes = {k: (np.asarray(out[k]).shape[2:], np.asarray(out[k]).dtype) for k in FIELDS}
            self.store.start(self._layout(shapes))
        self.store.commit(i, {k: np.asarray(out[k]) for k in FIELDS})
        self._done[i] = True

    def finish(self):
        if bool(np.all(self._done)):
            self.store.finish(assemble_sweep)


class _FinishedSweep:
    """A finished sweep file as a store whose every step is done (a resume of a complete
    file reads it back)."""

    def __init__(self, path: str, steps):
        self.path, self.steps = path, steps

    def done(self, i: int) -> bool:
        return True

    def load(self, i: int) -> dict:
        step = self.steps[i]
        with open_sweep_file(self.path) as f:
            return {k: np.asarray(f["results"][k][step.d, list(step.values)]) for k in FIELDS}


def assemble_sweep(f, store) -> None:
    """Write a sweep file from its layout and the steps committed so far (steps not done hold
    NaN / 0): the final file, or the in-memory view of an unfinished run."""
    import json

    from .._io import copy_layout

    with store.layout() as layout:
        copy_layout(layout, f)
    D, V, n_ic = len(f["directions"]), len(f["values"]), len(f["ic"])
    steps = json.loads(f.attrs["steps"])
    r = f.create_group("results")
    for k, (shape, dtype) in json.loads(f.attrs["result_fields"]).items():
        fill = np.nan if np.dtype(dtype).kind == "f" else 0
        r.create_dataset(k, shape=(D, V, n_ic, *shape), dtype=dtype, fillvalue=fill)
    done = store.done(len(steps))
    for i in np.flatnonzero(done):
        d, idx = steps[int(i)]
        for k, arr in store.load(int(i)).items():
            r[k][d, idx] = arr  # a step's values are increasing (sweep_steps)
    f.create_dataset("done", data=done.astype(np.uint8))
    f.attrs["complete"] = bool(done.all())


def _jsonable(obj):
    """Plain JSON data (numpy values as lists) of a spec dict."""
    import json

    return json.loads(json.dumps(obj, default=lambda o: np.asarray(o).tolist()))


def run_sweep(
    spec: SweepSpec | dict | str,
    out: str,
    *,
    resume: bool = False,
    force: bool = False,
    progress=None,
) -> Sweep:
    """run_sweep(spec, out, *, resume=False, force=False, progress=None) -> Sweep

    Run a sweep spec (a :class:`SweepSpec`, a dict or a TOML path) into the HDF5 file
    ``out`` (format ``rotorjax-sweep``), step by step; ``resume`` finishes an unfinished
    file made from the same spec (its done steps are read back, not recomputed); ``force``
    overwrites. Without either an existing ``out`` is refused (``FileExistsError``).
    """
    import json
    import os

    from .._io import PieceStore, WriterLock, check_input_file, check_output
    from .._specs import spec_difference

    spec_path = None
    if isinstance(spec, str | os.PathLike):
        spec_path = check_input_file(spec, "spec file")
        spec = load_sweep_spec(spec_path)
    elif isinstance(spec, dict):
        spec = parse_sweep_spec(spec)

    out = check_output(out, inputs=[spec_path] if spec_path else [])
    steps = sweep_steps(spec.mode, len(spec.values), spec.values_per_step)
    with WriterLock(out):
        if PieceStore(out).leftover():
            PieceStore(out).discard()
        store = _SweepFile(out, spec, steps)
        new = json.loads(json.dumps(_jsonable(spec.data)))
        if store.store.started:
            if force:
                store.store.discard()
                store = _SweepFile(out, spec, steps)
            elif resume:
                with store.store.layout() as f:
                    stored = json.loads(f.attrs["spec"])
                diff = spec_difference(stored, new)
                if diff:
                    raise ValueError(
                        f"{out}: the unfinished run was made from another spec ({diff}); "
                        "use --force to start again"
                    )
            else:
                raise FileExistsError(
                    f"{out}: an unfinished run exists ({store.store.dir}); use --resume to "
                    "finish it or --force to start again"
                )
        elif os.path.exists(out):
            if resume:
                with open_sweep_file(out) as f:
                    stored = json.loads(f.attrs["spec"])
                diff = spec_difference(stored, new)
                if diff:
                    raise ValueError(
                        f"{out}: made from another spec ({diff}); use --force to overwrite"
                    )
                return spec.run(store=_FinishedSweep(out, steps), progress=progress)
            if not force:
                raise FileExistsError(f"{out}: exists (use --resume to finish it, --force to redo)")
            # --force: the previous file stays until the new one is complete
        sweep = spec.run(store=store, progress=progress)
        store.finish()
    return sweep


def open_sweep_file(path: str):
    """The sweep file at ``path`` (finished, or an unfinished run's pieces), checked."""
    from .._io import open_result

    f = open_result(path, {SWEEP_FORMAT: assemble_sweep})
    try:
        _check_sweep_file(path, f)
    except BaseException:
        f.close()
        raise
    return f


def _check_sweep_file(path: str, f) -> None:
    if f.attrs.get("format") != SWEEP_FORMAT:
        raise ValueError(f"{path}: not a rotorjax sweep file")
    if int(f.attrs.get("format_version", -1)) != SWEEP_FORMAT_VERSION:
        raise ValueError(f"{path}: sweep format version {f.attrs.get('format_version')}")
    for key in ("values", "ic", "results", "done", "params"):
        if key not in f:
            raise ValueError(f"{path}: damaged sweep file ({key!r} missing)")


def open_sweep(path: str):
    """open_sweep(path) -> xarray.Dataset

    Read a sweep file: dims ``(direction, <parameter>, ic, k, component)``; variables
    ``section``, ``final_state``, ``status``, ``amplitude``, ``period``, ``lyapunov``,
    ``motion``, ``motion_label`` and the parameters along the path (``r, he, hi, B0, B1,
    mu``). Steps not yet computed are NaN / motion 0; ``attrs["complete"]`` tells.
    """
    import xarray as xr

    with open_sweep_file(path) as f:
        p = str(f.attrs["parameter"])
        dirs = [d.decode() for d in f["directions"][:]]
        ics = [d.decode() for d in f["ic"][:]]
        values = np.asarray(f["values"][:])
        dims3 = ("direction", p, "ic")
        tails = {"section": ("k", "component"), "final_state": ("component",)}
        data = {
            k: (dims3 + tails.get(k, ()), np.asarray(f["results"][k][...])) for k in f["results"]
        }
        for k in f["params"]:
            if k != p:
                data[k] = ((p,), np.asarray(f["params"][k][:]))
        data["initial_state"] = (("ic", "component"), np.asarray(f["y0"][:]))
        attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}
    motion, period = data["motion"][1], data["period"][1]
    labels = np.array(
        [
            "not computed" if c == 0 else motion_label(c, pp)
            for c, pp in zip(motion.ravel().tolist(), period.ravel().tolist(), strict=True)
        ],
        dtype=object,
    ).reshape(motion.shape)
    data["motion_label"] = (dims3, labels)
    attrs["complete"] = bool(attrs.get("complete", False))
    attrs["kind"] = "sweep"
    attrs["source_file"] = path
    return xr.Dataset(
        data,
        coords={"direction": dirs, p: values, "ic": ics, "component": ["u", "u'", "v", "v'"]},
        attrs=attrs,
    )
