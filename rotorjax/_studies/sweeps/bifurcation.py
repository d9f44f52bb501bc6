"""Bifurcation sweeps and frequency responses in memory: the plan of a sweep (its steps),
one batched measurement per step, the :class:`Sweep` result.

A sweep is cut into steps (:func:`sweep_steps`): independent values in blocks, or, with
continuation, one value per step, each starting from the previous step's final states. Each
step is one batched call of :func:`rotorjax._analysis.analyse` (section, period, exponent,
motion) plus the amplitude over a few further sampled cycles (:func:`_measure`). A
``store`` (:mod:`.file`) lets a run commit each step and resume.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import numpy as np
from jaxtyping import Array, Float, Int

from ..._analysis import analyse, motion_label
from ..._engine import Integrator, Status, require_x64, simulate, to_device
from ..._model import (
    PARAM_NAMES,
    STATE_COMPONENTS,
    STATE_LABELS,
    STATE_NAMES,
    Params,
    VectorField,
    model_name,
)
from .path import SweepPath

MODES = ("independent", "continuation-up", "continuation-down", "continuation-both")


class Sweep(eqx.Module):
    """A sweep's motions: the result of :func:`bifurcation`, arrays of shape ``(D, V, I, ...)``
    for ``D`` directions (1, or 2 for ``"continuation-both"``: up then down), ``V`` swept values and
    ``I`` initial-condition sets.

    - ``section``: ``(D, V, I, K, 4)`` the section points after the transient;
    - ``final_state``: ``(D, V, I, 4)``; ``status``: ``(D, V, I)`` engine :class:`Status`;
    - ``amplitude``: ``(D, V, I)`` ``max sqrt(u^2 + v^2)`` over the recorded orbit (NaN when
      the orbit was not sampled, ``samples_per_cycle = 0``);
    - ``period``: ``(D, V, I)`` the minimal period in forcing cycles (0: none found up to
      ``max_period``); ``lyapunov``: ``(D, V, I)`` the largest exponent (NaN if not asked);
    - ``motion``: ``(D, V, I)`` a :class:`rotorjax.Motion` code.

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
        names = {**STATE_COMPONENTS, **{n: i for i, n in enumerate(STATE_NAMES)}}
        if isinstance(component, str):
            if component not in names:
                raise ValueError(
                    f"component {component!r} unknown: choose one of {', '.join(STATE_LABELS)}"
                )
            component = names[component]
        return np.asarray(self.section)[..., component]

    def motion_label(self, d: int, v: int, i: int) -> str:
        """A readable label, e.g. ``"period-4"``, ``"chaotic"`` (:func:`rotorjax.motion_label`)."""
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
    """Sweep one parameter (along a path) against the motion: a bifurcation diagram.

    ``path.parameter`` runs over ``values`` for every named initial state, and
    ``record_cycles`` section points are kept after ``transient_cycles``; each
    classification is that of :func:`rotorjax._analysis.analyse`. The bifurcation diagrams
    of section 5 (Fig. 6) of the seed paper.

    **Arguments:**

    - `model`: a model name or vector field.
    - `path`: the :class:`SweepPath` the parameters follow.
    - `values`: the swept values (non-empty 1-d, finite, strictly increasing).
    - `initial_conditions`: ``{name: (u, u', v, v')}`` or an ``(I, 4)`` array.
    - `mode`: ``"independent"`` (values x ICs in one batched call, or in blocks of
      ``values_per_step`` values) or ``"continuation-up"``, ``"continuation-down"``,
      ``"continuation-both"`` (each value starts from the previous value's final state, IC
      by IC, one batched call over the ICs per value; the first value from the given
      states; a lane that failed restarts the next value from its initial state).
    - `transient_cycles`, `record_cycles`: the horizon.
    - `samples_per_cycle`: samples per cycle for the amplitude (0: no amplitude).
    - `lyapunov`: compute the largest exponent (tells chaos from quasi-periodicity).
    - `max_period`, `settings`: the period search and the classifier thresholds
      (:class:`rotorjax.ClassifierSettings`).
    - `integrator`: the engine settings (default :class:`rotorjax.Integrator`).
    - `values_per_step`: independent values per batched call (default all).
    - `store`: optional object with ``done(i) -> bool``, ``load(i) -> dict`` and
      ``commit(i, step, out)`` for each step ``i`` of :func:`sweep_steps` (how a
      file-backed run resumes: done steps are loaded, not recomputed).
    - `progress`: ``callable(n)`` called with the number of lanes finished.

    **Returns:**

    A :class:`Sweep`.

    **Raises:**

    ``ValueError`` for an unknown mode, values that are not non-empty, finite and strictly
    increasing, or initial conditions that are not named states of four finite numbers.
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
        values=to_device(values),
        params=params,
        ic_names=names,
        initial_states=to_device(states),
        directions=directions,
        mode=mode,
        model=model_name(model),
        transient_cycles=int(transient_cycles),
        **{k: to_device(v) for k, v in out_arrays.items()},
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
    """The steady amplitude against the swept value, swept up then down: a frequency response.

    The run-up / coast-down of a hardening rotor, with its jumps: :func:`bifurcation` with
    ``mode="continuation-both"`` from one initial state named ``"start"``, no exponent.
    ``Sweep.amplitude[0]`` is the up sweep, ``amplitude[1]`` the down sweep. Compare with
    :func:`whirl_branches` when ``B0 = 0``.

    **Arguments:**

    - `model`, `path`, `values`: as for :func:`bifurcation`.
    - `initial_state`: the state ``(u, u', v, v')`` the up sweep starts from.
    - `transient_cycles`, `record_cycles`, `samples_per_cycle`: the horizon and the samples
      per cycle the amplitude is measured on.
    - `integrator`: the engine settings (default :class:`rotorjax.Integrator`).
    - `progress`: ``callable(n)`` called with the number of lanes finished.

    **Returns:**

    A :class:`Sweep` with two directions, ``("up", "down")``.

    **Raises:**

    As :func:`bifurcation`.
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
