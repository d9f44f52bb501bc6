"""Basins of attraction: a grid of initial states, each labelled by the attractor it reaches.

Two state components span the grid (the others fixed); every grid point is integrated in one
batched engine call and its stroboscopic section after the transient identifies its
attractor. Attractors are told apart by *where* their section points are, not only by their
kind: two synchronous whirls of different radius are two attractors. A periodic attractor is
its cycle of ``n`` section points (compared up to a cyclic shift); a non-periodic one
(quasi-periodic or chaotic) by the bounding box of its points.

The coexisting attractors of a hardening rotor (the two stable circular whirls between the
folds of the backbone, and the coexisting motions of the seed paper's Fig. 6) are what a
basin map shows.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np
from jaxtyping import Array, Float, Int

from ._engine import Integrator, Status, require_x64, simulate
from ._models import VectorField, model_name
from ._params import Params
from ._sections import find_period

COMPONENTS = {"u": 0, "u'": 1, "v": 2, "v'": 3}


class Attractor(eqx.Module):
    """Attractor(period, points, count, kind)

    One attractor found on a basin grid: ``period`` (0: not periodic), ``points``
    (``(n, 4)``: its cycle of section points for a periodic one, the bounding-box corners
    ``(min, max)`` for a non-periodic one), ``count`` grid points reach it, ``kind`` a label.
    """

    period: int = eqx.field(static=True)
    points: np.ndarray
    count: int = eqx.field(static=True)
    kind: str = eqx.field(static=True)


class Basins(eqx.Module):
    """The result of :func:`basins`.

    - ``x``, ``y``: the grid values of the two components named ``components``;
    - ``label``: ``(Ny, Nx)`` the index of the attractor each grid point reaches (-1: the
      integration failed); ``attractors``: the :class:`Attractor` list, largest basin first;
    - ``fractions``: ``(A,)`` the fraction of the grid each attractor holds (with the failed
      fraction ``failed_fraction``, they sum to 1);
    - ``final_section``: ``(Ny, Nx, 4)`` the last section point of each grid point.
    """

    components: tuple[str, str] = eqx.field(static=True)
    x: Float[Array, " Nx"]
    y: Float[Array, " Ny"]
    label: Int[Array, "Ny Nx"]
    attractors: tuple[Attractor, ...]
    fractions: Float[Array, " A"]
    failed_fraction: float
    final_section: Float[Array, "Ny Nx 4"]
    params: Params
    model: str = eqx.field(static=True)

    def to_dataset(self):
        """The basin map as an ``xarray.Dataset`` (dims ``y_value``, ``x_value``, ``attractor``)."""
        import xarray as xr

        cx, cy = self.components
        ds = xr.Dataset(
            {
                "label": (("y_value", "x_value"), np.asarray(self.label)),
                "fraction": (("attractor",), np.asarray(self.fractions)),
                "period": (("attractor",), np.array([a.period for a in self.attractors], int)),
                "kind": (("attractor",), np.array([a.kind for a in self.attractors], dtype=str)),
                "final_section": (
                    ("y_value", "x_value", "component"),
                    np.asarray(self.final_section),
                ),
            },
            coords={
                "x_value": np.asarray(self.x),
                "y_value": np.asarray(self.y),
                "attractor": np.arange(len(self.attractors)),
                "component": list(COMPONENTS),
            },
        )
        ds.attrs.update(kind="basins", x_component=cx, y_component=cy, model=self.model)
        ds.attrs["failed_fraction"] = float(self.failed_fraction)
        return ds


def _component(name) -> int:
    if isinstance(name, int) and 0 <= name < 4:
        return name
    if name not in COMPONENTS:
        raise ValueError(f"component {name!r} unknown: choose one of {', '.join(COMPONENTS)}")
    return COMPONENTS[name]


def _cycle_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest max-norm distance between two cycles of points over cyclic shifts."""
    return min(float(np.max(np.abs(np.roll(b, s, axis=0) - a))) for s in range(len(a)))


def identify_attractors(section, max_period: int = 32, tol: float = 1e-3, box_tol: float = 0.1):
    """identify_attractors(section, max_period=32, tol=1e-3, box_tol=0.1) -> (label, attractors)

    Group the lanes of ``section (N, K, 4)`` by the attractor their section points lie on.
    Two periodic lanes share an attractor when their periods agree and their cycles of
    points coincide to ``tol`` (max-norm, up to a cyclic shift); two non-periodic lanes when
    their bounding boxes agree to ``box_tol`` times the box size (plus ``tol``). Lanes with a
    NaN point get label -1. Returns ``label (N,)`` and the list of :class:`Attractor`,
    ordered by decreasing count (labels follow that order).
    """
    sec = np.asarray(section, float)
    if sec.ndim != 3:
        raise ValueError(f"section must have shape (N, K, n), got {sec.shape}")
    period, _ = find_period(sec, max_period=max_period)
    finite = np.all(np.isfinite(sec), axis=(-2, -1))
    label = np.full(len(sec), -1)
    reps: list[tuple[int, np.ndarray]] = []
    counts: list[int] = []
    for i in range(len(sec)):
        if not finite[i]:
            continue
        p = int(period[i])
        if p > 0:
            sig = sec[i, -p:]
        else:
            sig = np.stack([sec[i].min(0), sec[i].max(0)])
        found = -1
        for j, (q, rep) in enumerate(reps):
            if q != p:
                continue
            if p > 0:
                close = _cycle_distance(rep, sig) <= tol
            else:
                size = np.max(rep[1] - rep[0])
                close = np.max(np.abs(rep - sig)) <= box_tol * size + tol
            if close:
                found = j
                break
        if found < 0:
            reps.append((p, sig))
            counts.append(0)
            found = len(reps) - 1
        label[i] = found
        counts[found] += 1
    order = np.argsort(-np.array(counts, int), kind="stable")
    remap = np.full(len(reps) + 1, -1)
    remap[order] = np.arange(len(reps))
    label = np.where(label >= 0, remap[label], -1)
    attractors = []
    for j in order:
        p, rep = reps[j]
        kind = "synchronous" if p == 1 else (f"period-{p}" if p > 1 else "non-periodic")
        attractors.append(Attractor(period=p, points=rep, count=int(counts[j]), kind=kind))
    return label, attractors


def basins(
    model: str | VectorField,
    params: Params,
    x,
    y,
    *,
    components: tuple[str, str] = ("u", "v"),
    base_state=(0.0, 0.0, 0.0, 0.0),
    transient_cycles: int = 500,
    record_cycles: int = 64,
    max_period: int = 16,
    tol: float = 1e-3,
    integrator: Integrator | None = None,
    progress=None,
) -> Basins:
    """basins(model, params, x, y, *, components=("u", "v"), base_state=(0, 0, 0, 0),
    transient_cycles=500, record_cycles=64, max_period=16, tol=1e-3,
    integrator=Integrator(), progress=None) -> Basins

    Integrate the initial states ``base_state`` with component ``components[0]`` set to each
    of ``x`` and ``components[1]`` to each of ``y`` (one batched call over the whole grid),
    and label each by the attractor its section reaches (:func:`identify_attractors`).
    ``params`` must be one rotor (scalar fields).
    """
    require_x64()
    if params.batch_shape != ():
        raise ValueError("params of a basin map must be one rotor (scalar fields)")
    ix, iy = _component(components[0]), _component(components[1])
    if ix == iy:
        raise ValueError(f"components must differ, got {components!r}")
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    for name, v in (("x", x), ("y", y)):
        if v.ndim != 1 or len(v) == 0 or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be a non-empty 1-d array of finite numbers")
    base = np.asarray(base_state, float)
    if base.shape != (4,):
        raise ValueError(f"base_state must be 4 numbers (u, u', v, v'), got shape {base.shape}")
    grid = np.broadcast_to(base, (len(y), len(x), 4)).copy()
    grid[..., ix] = x[None, :]
    grid[..., iy] = y[:, None]
    traj = simulate(
        model,
        params,
        grid,
        transient_cycles=transient_cycles,
        record_cycles=record_cycles,
        integrator=integrator,
        progress=progress,
    )
    sec = np.asarray(traj.section)
    status = np.asarray(traj.status)
    flat = sec.reshape(-1, *sec.shape[-2:])
    flat = np.where((status.reshape(-1) == Status.ok)[:, None, None], flat, np.nan)
    label, attractors = identify_attractors(flat, max_period=max_period, tol=tol)
    n = label.size
    fractions = np.array([a.count / n for a in attractors])
    return Basins(
        components=(list(COMPONENTS)[ix], list(COMPONENTS)[iy]),
        x=x,
        y=y,
        label=label.reshape(len(y), len(x)),
        attractors=tuple(attractors),
        fractions=fractions,
        failed_fraction=float(np.mean(label < 0)),
        final_section=sec[..., -1, :],
        params=params,
        model=model_name(model),
    )
