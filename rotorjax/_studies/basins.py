"""Basins of attraction: a grid of initial states, each labelled by the attractor it reaches.

Two state components span the grid (the others fixed); every grid point is integrated in one
batched engine call and its stroboscopic section after the transient identifies its
attractor. Attractors are told apart by *where* their section points are, not only by their
kind: two synchronous whirls of different radius are two attractors. A periodic attractor is
its cycle of ``n`` section points (compared up to a cyclic shift); a non-periodic one
(quasi-periodic or chaotic) by its cloud of section points, compared point by point (each
point's Euclidean distance to the nearest point of the other cloud): unlike a bounding box
along the coordinate axes, this tells apart sets that share a box (two tilted ellipses, a
curve and the cloud around it) and does not change when the coordinates are rotated.

The coexisting attractors of a hardening rotor (the two stable circular whirls between the
folds of the backbone, and the coexisting motions of the seed paper's Fig. 6) are what a
basin map shows.
"""

from __future__ import annotations

import json

import equinox as eqx
import numpy as np
from jaxtyping import Array, Float, Int

from .._analysis import find_period
from .._engine import Integrator, Status, require_x64, simulate
from .._io import atomic_h5, environment_attrs, open_checked
from .._model import STATE_COMPONENTS, Params, VectorField, model_name
from .._specs import (
    ANALYSIS_SECTION,
    GRID_PHYSICAL_SECTION,
    GRID_SECTION,
    INTEGRATION_SECTION,
    NO_DEFAULT,
    RANGE_SECTION,
    REQUIRED,
    Key,
    Section,
    SpecReference,
    check_choice,
    check_number,
    check_numbers,
    check_table,
    checked,
    checking,
    names,
    params_from_table,
    parse_analysis,
    parse_grid,
    parse_integration,
    parse_model,
    parse_title,
    parse_values,
    reject_unknown,
    report,
    reports_all,
    spec_difference,
    spec_error,
    stop_if_errors,
)

COMPONENTS = STATE_COMPONENTS


class Attractor(eqx.Module):
    """Attractor(period, points, count, kind)

    One attractor found on a basin grid: ``period`` (0: not periodic), ``points``
    (``(n, 4)``: its cycle of section points for a periodic one, the recorded section points
    of its first lane for a non-periodic one), ``count`` grid points reach it, ``kind`` a
    label.
    """

    period: int = eqx.field(static=True)
    points: np.ndarray
    count: int = eqx.field(static=True)
    kind: str = eqx.field(static=True)


class Basins(eqx.Module):
    """A basin map: which attractor each initial state of a grid reaches (the result of
    :func:`basins`, or of :func:`read_basins`).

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


def _cloud_distance(a: np.ndarray, b: np.ndarray) -> float:
    """How far two clouds of section points are from being samples of one set: the larger of
    the two medians of each point's Euclidean distance to the nearest point of the other
    cloud (medians: two finite samples of one set interleave, so most of their points are
    close, while a sparse stretch does not decide)."""
    d = np.sqrt(np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1))
    return float(max(np.median(d.min(axis=1)), np.median(d.min(axis=0))))


def _cloud_size(a: np.ndarray) -> float:
    """The largest Euclidean distance of a point from the cloud's centroid."""
    return float(np.max(np.sqrt(np.sum((a - a.mean(axis=0)) ** 2, axis=-1))))


def identify_attractors(section, max_period: int = 32, tol: float = 1e-3, set_tol: float = 0.1):
    """Group lanes by the attractor their stroboscopic section points lie on.

    Two periodic lanes share an attractor when their periods agree and their cycles of
    points coincide to ``tol`` (max-norm, up to a cyclic shift); two non-periodic lanes when
    their clouds of points are samples of one set: every point of each cloud lies, in the
    median, within ``set_tol`` times the cloud's radius (plus ``tol``) of the other cloud
    (Euclidean: the test does not depend on the coordinates' orientation). Lanes with a NaN
    point get label -1.

    **Arguments:**

    - `section`: ``(N, K, n)`` the section points of ``N`` lanes.
    - `max_period`: the longest period looked for (:func:`rotorjax.find_period`).
    - `tol`: the distance within which two cycles are one (max-norm).
    - `set_tol`: for non-periodic lanes, the share of the clouds' radius within which
      two clouds are samples of one set.

    **Returns:**

    ``(label, attractors)``: ``label (N,)`` the attractor index of each lane, and the list
    of :class:`Attractor`, ordered by decreasing count (labels follow that order).

    **Raises:**

    ``ValueError`` for a ``section`` that is not 3-d.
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
        sig = sec[i, -p:] if p > 0 else sec[i]
        found = -1
        for j, (q, rep) in enumerate(reps):
            if q != p:
                continue
            if p > 0:
                close = _cycle_distance(rep, sig) <= tol
            else:
                size = max(_cloud_size(rep), _cloud_size(sig))
                close = _cloud_distance(rep, sig) <= set_tol * size + tol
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
    """Map the basins of attraction of one rotor over a grid of two state components.

    The initial states ``base_state`` with component ``components[0]`` set to each of ``x``
    and ``components[1]`` to each of ``y`` are integrated in one batched call over the
    whole grid, and each is labelled by the attractor its section reaches
    (:func:`identify_attractors`): the coexisting attractors of a hardening rotor.

    **Arguments:**

    - `model`: a model name or vector field.
    - `params`: one rotor (scalar fields).
    - `x`, `y`: the values of the two components (non-empty 1-d, finite).
    - `components`: the two components spanned, of ``"u", "u'", "v", "v'"``.
    - `base_state`: the other components of every initial state.
    - `transient_cycles`, `record_cycles`: the horizon.
    - `max_period`, `tol`: the period search and the distance within which two attractors
      are one.
    - `integrator`: the engine settings (default :class:`rotorjax.Integrator`).
    - `progress`: the engine's progress callback.

    **Returns:**

    A :class:`Basins`.

    **Raises:**

    ``ValueError`` for batched ``params``, unknown or equal components, grid values that are
    not a non-empty 1-d finite array, or a ``base_state`` that is not four numbers.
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


# ---------------------------------------------------------------------------------------------
# Specs and files: ``rotorjax basins SPEC.toml --out C.h5``.
# ---------------------------------------------------------------------------------------------

BASINS_FORMAT = "rotorjax-basins"
BASINS_FORMAT_VERSION = 1
#: The top level of a basins spec.
BASINS_TOP = (
    Key("model", "string", "coupled", "the model (as in atlas specs)"),
    Key("title", "string", "", "free text, stored with the map"),
    Key("grid", "table", REQUIRED, "one rotor: the keys of an atlas grid, scalars"),
    Key("basins", "table", REQUIRED, "the grid of initial states"),
    Key("integration", "table", NO_DEFAULT, "the horizon and the engine settings"),
    Key("analysis", "table", NO_DEFAULT, "`max_period`: the longest attractor period sought"),
)
BASINS_TOP_KEYS = names(BASINS_TOP)
#: The ``[basins]`` table.
BASINS_TABLE = (
    Key("x", "table", REQUIRED, "the state component along x and its values"),
    Key("y", "table", REQUIRED, "the state component along y (another one) and its values"),
    Key("base_state", "list of 4 numbers", [0.0, 0.0, 0.0, 0.0], "the components not gridded"),
    Key("tol", "number", 1e-3, "the distance within which two attractors are one (> 0)"),
)
#: The ``[basins.x]`` and ``[basins.y]`` tables.
BASINS_AXIS_TABLE = (
    Key("component", "string", REQUIRED, f"one of {', '.join(COMPONENTS)}"),
    Key("values", "list or range", REQUIRED, "the initial values of that component"),
)


@reports_all
def parse_basins_spec(data: dict) -> dict:
    """parse_basins_spec(data) -> dict of :func:`basins` arguments (plus ``title``)

    A basin specification (parsed TOML)::

        model = "coupled"
        [grid]                 # one rotor: scalar parameters (dimensionless or physical)
        r = 1.3
        he = 0.1
        B1 = 0.07
        [basins]
        x = { component = "u", values = { start = -0.9, stop = 0.9, num = 41 } }
        y = { component = "v", values = { start = -0.9, stop = 0.9, num = 41 } }
        base_state = [0.0, 0.0, 0.0, 0.0]    # the components not on the grid
        tol = 1e-3
        [integration]          # transient_cycles, record_cycles, solver, rtol, ...
        [analysis]             # max_period

    Every problem of the spec is reported at once, in one ``ValueError`` listing them, each
    naming its key.
    """
    data = check_table("spec", data)
    reject_unknown("", data, BASINS_TOP_KEYS)
    model = checked(parse_model, data)
    title = checked(parse_title, data)
    params = checked(_one_rotor, data)
    if "basins" not in data:
        report("basins", "missing table")
    grid = checked(_parse_basins_table, data["basins"]) if "basins" in data else None
    integ = checked(parse_integration, data.get("integration"))
    ana = checked(parse_analysis, data.get("analysis"))
    stop_if_errors()
    return dict(
        model=model,
        params=params,
        transient_cycles=integ.transient_cycles,
        record_cycles=integ.record_cycles,
        max_period=ana.max_period,
        integrator=integ.integrator(),
        title=title,
        **grid,
    )


@reports_all
def _one_rotor(data: dict) -> Params:
    """The ``[grid]`` of a basins spec: one rotor, scalars (:func:`rotorjax._specs.parse_grid`)."""
    if "grid" not in data:
        spec_error("grid", "missing table")
    kind, axes, fixed = parse_grid(data["grid"])
    for axis in axes:
        report(f"grid.{axis.name}", "a basin map is for one rotor: give scalar values")
    stop_if_errors()
    return params_from_table(kind, {k: np.asarray(v) for k, v in fixed})


@reports_all
def _parse_basins_table(table) -> dict:
    """The ``[basins]`` table: the two axes (``x``, ``y``, ``components``), ``base_state``
    and ``tol``."""
    b = check_table("basins", table)
    reject_unknown("basins", b, names(BASINS_TABLE))
    out: dict = {}
    comps = {}
    for axis in ("x", "y"):
        with checking():
            t = check_table(f"basins.{axis}", b.get(axis))
            reject_unknown(f"basins.{axis}", t, names(BASINS_AXIS_TABLE))
            comps[axis] = checked(
                check_choice, f"basins.{axis}.component", t.get("component"), list(COMPONENTS)
            )
            if "values" not in t:
                spec_error(f"basins.{axis}.values", "missing")
            out[axis] = np.atleast_1d(parse_values(f"basins.{axis}.values", t["values"]))
    if comps.get("x") is not None and comps.get("x") == comps.get("y"):
        report("basins.y.component", "must differ from basins.x.component")
    base = b.get("base_state", BASINS_TABLE[2].default)
    out["base_state"] = checked(check_numbers, "basins.base_state", base, 4, "4 numbers")
    with checking():
        out["tol"] = check_number("basins.tol", b.get("tol", BASINS_TABLE[3].default))
        if out["tol"] <= 0:
            spec_error("basins.tol", f"must be > 0, got {out['tol']}")
    stop_if_errors()
    out["base_state"] = tuple(out["base_state"])
    return dict(components=(comps["x"], comps["y"]), **out)


#: The reference of the basins spec (docs/guides/spec-reference.md).
BASINS_REFERENCE = SpecReference(
    "Basin specs",
    "rotorjax basins SPEC --out C.h5",
    "A grid of initial states in two state components of one rotor, each labelled by the "
    "attractor it reaches ([sweeps guide](sweeps.md)).",
    (
        Section("", "The keys outside any table.", BASINS_TOP),
        Section("basins", "The grid of initial states.", BASINS_TABLE),
        Section("basins.x", "One axis of the map (`[basins.y]` alike).", BASINS_AXIS_TABLE),
        GRID_SECTION,
        GRID_PHYSICAL_SECTION,
        INTEGRATION_SECTION,
        ANALYSIS_SECTION,
        RANGE_SECTION,
    ),
)


def write_basins(path: str, b: Basins, *, title: str = "", spec_json: str = "") -> None:
    """write_basins(path, basins, *, title="", spec_json="")

    Store a basin map in HDF5, whole or not at all (:func:`rotorjax._io.atomic_h5`).
    Attractor points are padded with NaN to the longest cycle (or cloud).
    """
    n = max([len(a.points) for a in b.attractors] or [1])
    pts = np.full((len(b.attractors), n, 4), np.nan)
    for j, a in enumerate(b.attractors):
        pts[j, : len(a.points)] = a.points
    with atomic_h5(path) as f:
        f.attrs["format"] = BASINS_FORMAT
        f.attrs["format_version"] = BASINS_FORMAT_VERSION
        f.attrs["title"] = title
        f.attrs["spec"] = spec_json
        f.attrs["model"] = b.model
        f.attrs["components"] = ",".join(b.components)
        f.attrs["failed_fraction"] = b.failed_fraction
        f.attrs["complete"] = True
        for k, v in environment_attrs().items():
            f.attrs[k] = v
        f.create_dataset("x", data=np.asarray(b.x))
        f.create_dataset("y", data=np.asarray(b.y))
        f.create_dataset("label", data=np.asarray(b.label), compression="gzip")
        f.create_dataset("fractions", data=np.asarray(b.fractions))
        f.create_dataset("period", data=np.array([a.period for a in b.attractors], int))
        f.create_dataset("count", data=np.array([a.count for a in b.attractors], int))
        f.create_dataset("kind", data=np.array([a.kind for a in b.attractors], dtype="S"))
        f.create_dataset("points", data=pts)
        f.create_dataset("final_section", data=np.asarray(b.final_section), compression="gzip")
        g = f.create_group("params")
        for k, v in b.params.as_dict().items():
            g.create_dataset(k, data=np.asarray(v, float))


def _check_same_spec(path: str, stored: str, spec: dict) -> None:
    """Refuse a basin map not made from ``spec``, naming the first key that differs."""
    if not stored:
        raise ValueError(
            f"{path}: the basin map does not store its spec, so it cannot be kept as this "
            "spec's; redo it with force=True, or write another file"
        )
    diff = spec_difference(json.loads(stored), spec)
    if diff:
        raise ValueError(
            f"{path}: made from another spec ({diff}); redo it with force=True, or write "
            "another file"
        )


def read_basins(path: str, *, spec: dict | None = None) -> Basins:
    """Read a basin map written by :func:`write_basins` (``rotorjax basins --out``).

    **Arguments:**

    - `path`: the HDF5 file.
    - `spec`: the spec (the parsed TOML, as JSON data) the map must have been made from,
      e.g. to keep an existing map instead of recomputing it; ``None``: not checked.

    **Returns:**

    The :class:`Basins`.

    **Raises:**

    ``FileNotFoundError`` for a missing file; ``ValueError`` naming the file for one that is
    not HDF5, not a basin map, or of a format version this rotorjax does not read
    (:func:`rotorjax._io.check_format`); with ``spec``, for a map made from another spec
    (the first key that differs named) or one without its spec.
    """
    with open_checked(path, BASINS_FORMAT, BASINS_FORMAT_VERSION, "basins") as f:
        if spec is not None:
            _check_same_spec(path, str(f.attrs.get("spec", "")), spec)
        atts = []
        for j in range(len(f["period"])):
            p = int(f["period"][j])
            pts = np.asarray(f["points"][j])
            pts = pts[:p] if p > 0 else pts[np.all(np.isfinite(pts), axis=-1)]
            atts.append(
                Attractor(
                    period=p, points=pts, count=int(f["count"][j]), kind=f["kind"][j].decode()
                )
            )
        return Basins(
            components=tuple(str(f.attrs["components"]).split(",")),
            x=np.asarray(f["x"]),
            y=np.asarray(f["y"]),
            label=np.asarray(f["label"]),
            attractors=tuple(atts),
            fractions=np.asarray(f["fractions"]),
            failed_fraction=float(f.attrs["failed_fraction"]),
            final_section=np.asarray(f["final_section"]),
            params=Params(**{k: float(f["params"][k][()]) for k in f["params"]}),
            model=str(f.attrs["model"]),
        )
