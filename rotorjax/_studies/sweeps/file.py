"""The sweep file (``format = "rotorjax-sweep"``): a sweep run step by step into HDF5,
resumable, and read back as an ``xarray.Dataset``.

A run is a :class:`rotorjax._io.PieceStore`: a layout, then one piece per step of
:func:`~.bifurcation.sweep_steps` as it finishes; the final file has datasets
``(D, V, I, ...)`` and a ``done`` flag per step. A killed run resumes at the first step not
committed.
"""

from __future__ import annotations

import json
import os
import uuid

import numpy as np

from ..._analysis import motion_label
from ..._io import (
    NetcdfVariable,
    PieceStore,
    WriterLock,
    check_done,
    check_input_file,
    check_output,
    copy_layout,
    environment_attrs,
    open_checked,
    write_netcdf_view,
)
from ..._model import PARAM_NAMES
from ..._specs import spec_difference
from .bifurcation import FIELDS, Sweep, directions_of, sweep_steps
from .spec import SweepSpec, load_sweep_spec, parse_sweep_spec

SWEEP_FORMAT = "rotorjax-sweep"
SWEEP_FORMAT_VERSION = 1
#: The state's components (the ``component`` coordinate; stored from the netCDF-4 view on).
COMPONENTS = ("u", "u'", "v", "v'")
#: The trailing dimensions of the result fields that have them.
SWEEP_TAILS = {"section": ("k", "component"), "final_state": ("component",)}


class _SweepFile:
    """The durable store of a sweep (:class:`rotorjax._io.PieceStore`): a layout, then one
    piece per step of :func:`sweep_steps` as it finishes; the final file has datasets
    ``(D, V, I, ...)`` and a ``done`` flag per step. A killed run resumes at the first step
    not committed."""

    def __init__(self, path: str, spec: SweepSpec, steps):
        self.path, self.spec, self.steps = path, spec, steps
        self.store = PieceStore(path)
        self._done = self.store.done(len(steps))

    def _layout(self, first_shapes: dict):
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

    def finish(self):
        """Nothing to do: the file is already whole."""


def assemble_sweep(f, store) -> None:
    """Write a sweep file from its layout and the steps committed so far (steps not done hold
    NaN / 0): the final file, or the in-memory view of an unfinished run."""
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
    f.create_dataset("component", data=np.array(COMPONENTS, dtype="S"))
    write_netcdf_view(f, *_netcdf_variables(f))


def _netcdf_variables(f) -> tuple[list[NetcdfVariable], dict[str, int]]:
    """The netCDF-4 view of an assembled sweep file (:func:`rotorjax._io.write_netcdf_view`):
    :func:`open_sweep`'s variables and coordinates by name, dimensions and values, and the
    stored root datasets (``values``, ``directions``, ``y0``, ``done``) on their dimensions."""
    p = str(f.attrs["parameter"])
    dims3 = ("direction", p, "ic")
    sizes = {"direction": len(f["directions"]), p: len(f["values"]), "ic": len(f["ic"])}
    sizes |= {"k": f["results/section"].shape[3], "component": len(COMPONENTS)}
    sizes["step"] = len(f["done"])
    V = NetcdfVariable
    out = [
        V("direction", "/directions", ("direction",)),
        V(p, "/values", (p,)),
        V("ic", "/ic", ("ic",)),
        V("component", "/component", ("component",)),
        V("initial_state", "/y0", ("ic", "component")),
        V("directions", "/directions", ("direction",)),
        V("values", "/values", (p,)),
        V("y0", "/y0", ("ic", "component")),
        V("done", "/done", ("step",)),
    ]
    out += [V(k, ds.name, dims3 + SWEEP_TAILS.get(k, ())) for k, ds in f["results"].items()]
    out += [V(k, ds.name, (p,)) for k, ds in f["params"].items() if k != p]
    return out, sizes


def _jsonable(obj):
    """Plain JSON data (numpy values as lists) of a spec dict."""
    return json.loads(json.dumps(obj, default=lambda o: np.asarray(o).tolist()))


def run_sweep(
    spec: SweepSpec | dict | str,
    out: str,
    *,
    resume: bool = False,
    force: bool = False,
    progress=None,
) -> Sweep:
    """Run a sweep specification into an HDF5 file, step by step, resumable.

    **Arguments:**

    - `spec`: a :class:`SweepSpec`, a dict (parsed TOML) or the path of a TOML file
      (:func:`load_sweep_spec`).
    - `out`: the HDF5 file to write (format ``rotorjax-sweep``).
    - `resume`: finish an unfinished run of ``out`` made from the same spec (its done steps
      are read back, not recomputed); a finished file is read back whole.
    - `force`: start again whatever is there (a previous ``out`` stays until the new one
      is complete).
    - `progress`: ``callable(n)`` called with the number of lanes finished.

    **Returns:**

    The :class:`Sweep` (the same as :func:`rotorjax.bifurcation` would return).

    **Raises:**

    - ``FileExistsError``: ``out`` (or an unfinished run of it) exists and neither
      ``resume`` nor ``force`` is given.
    - ``ValueError``: an invalid spec or output path; on ``resume``, a stored spec that
      differs.
    - ``rotorjax.WriterBusy``: another process is writing ``out``.
    """
    spec_path = None
    if isinstance(spec, str | os.PathLike):
        spec_path = check_input_file(spec, "spec file")
        spec = load_sweep_spec(spec_path)
    elif isinstance(spec, dict):
        spec = parse_sweep_spec(spec)

    out = check_output(
        out, inputs=[spec_path] if spec_path else [], fmt=SWEEP_FORMAT, what="sweep file"
    )
    steps = sweep_steps(spec.mode, len(spec.values), spec.values_per_step)
    with WriterLock(out):
        store = _store_for(out, spec, steps, resume, force)
        sweep = spec.run(store=store, progress=progress)
        store.finish()
    return sweep


def _store_for(out: str, spec: SweepSpec, steps, resume: bool, force: bool):
    """Where a run of ``spec`` into ``out`` keeps its steps, from what ``out`` and its
    pieces hold and what was asked: a new or resumed :class:`_SweepFile`, a finished file
    read back (:class:`_FinishedSweep`), or a refusal."""
    if PieceStore(out).leftover():
        PieceStore(out).discard()
    store = _SweepFile(out, spec, steps)
    new = json.loads(json.dumps(_jsonable(spec.data)))
    if store.store.started:
        if force:
            store.store.discard()
            return _SweepFile(out, spec, steps)
        if not resume:
            raise FileExistsError(
                f"{out}: an unfinished run exists ({store.store.dir}); finish it with "
                "resume=True or start again with force=True"
            )
        with store.store.layout() as f:
            stored = json.loads(f.attrs["spec"])
        diff = spec_difference(stored, new)
        if diff:
            raise ValueError(
                f"{out}: the unfinished run was made from another spec ({diff}); "
                "start again with force=True"
            )
    elif os.path.exists(out):
        if resume:
            with open_sweep_file(out) as f:
                stored = json.loads(f.attrs["spec"])
            diff = spec_difference(stored, new)
            if diff:
                raise ValueError(
                    f"{out}: made from another spec ({diff}); overwrite it with force=True"
                )
            return _FinishedSweep(out, steps)
        if not force:
            raise FileExistsError(
                f"{out}: exists (finish it with resume=True, redo it with force=True)"
            )
        # --force: the previous file stays until the new one is complete
    return store


def open_sweep_file(path: str):
    """The sweep file at ``path`` (finished, or an unfinished run's pieces), checked: its
    format and version (:func:`rotorjax._io.check_format`) and its datasets."""
    f = open_checked(
        path,
        SWEEP_FORMAT,
        what="sweep",
        readable=(SWEEP_FORMAT_VERSION,),
        pieces={SWEEP_FORMAT: assemble_sweep},
    )
    try:
        for key in ("values", "ic", "results", "done", "params"):
            if key not in f:
                raise ValueError(f"{path}: damaged sweep file ({key!r} missing)")
        check_done(path, f, "sweep file")
    except BaseException:
        f.close()
        raise
    return f


def open_sweep(path: str):
    """Read a sweep file (or an unfinished run's pieces) as a Dataset.

    **Arguments:**

    - `path`: the sweep file (made by :func:`run_sweep`).

    **Returns:**

    An ``xarray.Dataset`` with dims ``(direction, <parameter>, ic, k, component)``:
    variables ``section``, ``final_state``, ``status``, ``amplitude``, ``period``,
    ``lyapunov``, ``motion``, ``motion_label``, ``initial_state`` and the parameters along
    the path (``r, he, hi, B0, B1, mu``). Steps not yet computed are NaN / motion 0;
    ``attrs["complete"]`` tells whether every step is.

    **Raises:**

    ``FileNotFoundError`` when there is neither the file nor its pieces; ``ValueError``
    naming the file for one that is not a sweep, is damaged or has a format version this
    rotorjax does not read.
    """
    import xarray as xr  # optional: the readers' dependency

    with open_sweep_file(path) as f:
        p = str(f.attrs["parameter"])
        dirs = [d.decode() for d in f["directions"][:]]
        ics = [d.decode() for d in f["ic"][:]]
        values = np.asarray(f["values"][:])
        dims3 = ("direction", p, "ic")
        data = {
            k: (dims3 + SWEEP_TAILS.get(k, ()), np.asarray(f["results"][k][...]))
            for k in f["results"]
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
        coords={"direction": dirs, p: values, "ic": ics, "component": list(COMPONENTS)},
        attrs=attrs,
    )
