"""Reading an atlas: the file (finished, or an unfinished run's pieces) as an
``xarray.Dataset`` over the grid, and a summary of its progress and motions.

A large file on disk opens lazily (:data:`LAZY_BYTES`): every variable is a dask array whose
blocks read their part of the HDF5 datasets when computed, so selecting a slice (one B0 row)
reads only the chunks holding it, and :func:`atlas_info` streams the motion codes block by
block. Memory then scales with the slice, not the file.
"""

from __future__ import annotations

import json
import os

import numpy as np

from ..._analysis import INCONSISTENT, Flag
from ..._engine import STATUS_LABELS
from ..._io import PieceStore, open_h5
from ..._specs import parse_spec
from ..sweeps import SWEEP_FORMAT, open_sweep
from .cf import variable_attrs
from .file import NOT_COMPUTED, check_atlas_file, motion_name, open_file
from .lanes import FIELD_SCHEMA

#: A finished file on disk whose results take more bytes than this opens lazily by default.
LAZY_BYTES = 256 * 2**20
#: The uncompressed bytes of one dask block of a lazily opened variable.
BLOCK_BYTES = 8 * 2**20
#: Lanes read at a time by :func:`atlas_info`.
INFO_BLOCK = 2**18


def motion_names(motion, period) -> np.ndarray:
    """The motion labels (``"period 2"``, :data:`NOT_COMPUTED`, ...) of arrays of motion codes
    and periods, as an object array of their shape (one label per distinct pair computed)."""
    motion, period = np.asarray(motion), np.asarray(period)
    if motion.size == 0:
        return np.empty(motion.shape, dtype=object)
    pairs, inverse = np.unique(
        np.stack([motion.reshape(-1), period.reshape(-1)]), axis=1, return_inverse=True
    )
    names = np.array([motion_name(c, p) for c, p in pairs.T.tolist()], dtype=object)
    return names[np.asarray(inverse).reshape(-1)].reshape(motion.shape)


#: A lazy read is at most this many contiguous runs of lanes (else it reads wider runs).
MAX_RUNS = 4096


def _axis_index(k, n: int) -> np.ndarray | None:
    """One axis of a key as the sorted indices it selects (``None``: not a plain key)."""
    if isinstance(k, int | np.integer):
        return np.array([int(k) % n])
    if isinstance(k, slice):
        idx = np.arange(n)[k]
        return idx if k.step is None or k.step > 0 else None
    idx = np.arange(n)[np.asarray(k)]
    return idx if idx.ndim == 1 and np.all(np.diff(idx) > 0) else None


class LazyField:
    """A dataset of an atlas file on disk, read on demand in the grid's shape.

    ``LazyField(path, name, shape, dtype, flat, tail)``: ``shape`` is the variable's (the
    grid's axes, then ``tail`` trailing axes of the field); ``flat``: the dataset is stored
    per lane, ``(num_lanes, ...)`` in C order over the grid (the results), else in the
    grid's shape (the parameters). Indexing reads only the runs of lanes the key selects
    (one B0 row of a ``(damping, B0, B1, ic)`` grid: one run per damping value); each read
    opens the file, so the object pickles and serves dask's threads."""

    def __init__(self, path: str, name: str, shape, dtype, flat: bool, tail: int = 0):
        self.path, self.name, self.flat = path, name, flat
        self.shape = tuple(int(n) for n in shape)
        self.dtype, self.ndim = np.dtype(dtype), len(self.shape)
        self.grid = self.shape[: self.ndim - tail]

    def __getitem__(self, key):
        key = key if isinstance(key, tuple) else (key,)
        if any(k is Ellipsis or k is None for k in key):
            return self[(slice(None),) * self.ndim][key]
        key = key + (slice(None),) * (self.ndim - len(key))
        ints = tuple(i for i, k in enumerate(key) if isinstance(k, int | np.integer))
        g = len(self.grid)
        idx = [_axis_index(k, n) for k, n in zip(key[:g], self.grid, strict=True)]
        if any(i is None for i in idx):  # reversed or unsorted: read the box, then index
            box = tuple(slice(None) for _ in self.grid)
            return self[box][key]
        arr = self._read_box(idx)[(slice(None),) * g + key[g:]]
        return arr.squeeze(axis=tuple(i for i in ints if i < g))

    def _read_box(self, idx: list) -> np.ndarray:
        """The values at the product of the sorted grid indices ``idx``, read as contiguous
        runs: the axes from ``t`` on are read whole (runs of ``prod(grid[t:])`` lanes)."""
        grid = self.grid
        tail = self.shape[len(grid) :]
        if any(len(i) == 0 for i in idx):
            return np.empty((*[len(i) for i in idx], *tail), self.dtype)
        t = len(grid)
        while t > 0 and len(idx[t - 1]) == grid[t - 1]:
            t -= 1  # trailing axes taken whole
        while t > 0 and np.prod([len(i) for i in idx[:t]]) > MAX_RUNS:
            t -= 1  # too many runs: read one more axis whole
        outer = [len(i) for i in idx[:t]]
        run = int(np.prod(grid[t:], dtype=np.int64))
        starts = (
            np.ravel_multi_index(np.meshgrid(*idx[:t], indexing="ij"), grid[:t]).reshape(-1)
            if t
            else np.zeros(1, np.int64)
        )
        with open_h5(self.path) as f:
            ds = f[self.name]
            if self.flat:
                parts = [ds[int(s) * run : int(s) * run + run] for s in starts]
            else:
                parts = [ds[np.unravel_index(int(s), grid[:t])] for s in starts] if t else [ds[()]]
        arr = np.stack([np.asarray(p) for p in parts]).reshape((*outer, *grid[t:], *tail))
        for axis in range(t, len(grid)):
            if len(idx[axis]) != grid[axis]:
                arr = np.take(arr, idx[axis], axis=axis)
        return arr


def _lazy(path: str, name: str, shape, dtype, flat: bool, tail: int = 0):
    """A dask array over one dataset of the file (blocks of about :data:`BLOCK_BYTES`,
    split along the grid's axes, whole along the field's own)."""
    import dask.array as da
    from dask.array.core import normalize_chunks

    field = LazyField(path, name, shape, dtype, flat, tail)
    chunks = normalize_chunks(
        ("auto",) * len(field.grid) + (-1,) * tail,
        field.shape,
        limit=BLOCK_BYTES,
        dtype=field.dtype,
    )
    token = f"{os.path.abspath(path)}:{os.stat(path).st_mtime_ns}:{name}"
    return da.from_array(
        field,
        chunks=chunks,
        lock=False,
        asarray=True,
        name=f"rotorjax-atlas-{abs(hash(token)):x}",
        meta=np.empty((0,) * field.ndim, field.dtype),
    )


def _decide_lazy(path: str, f, lazy) -> bool:
    """Lazy when asked (or, by default, when the results exceed :data:`LAZY_BYTES`), for a
    finished file on disk only: an unfinished run is assembled in memory anyway."""
    on_disk = os.path.isfile(path)  # open_file opened it, not the pieces
    if lazy is None:
        size = sum(ds.size * ds.dtype.itemsize for ds in f["results"].values())
        lazy = size > LAZY_BYTES
    return bool(lazy) and on_disk


def open_atlas(path: str, lazy: bool | None = None):
    """Read an atlas file (or an unfinished run's pieces) as a Dataset over its grid.

    The dimensions are the grid axes then ``ic`` (a zipped axis is one dimension, labelled
    ``"he=0.05,hi=0"``, with one coordinate per member); every per-lane result is a variable
    over them (``lyapunov`` adds ``exponent``, ``section`` adds ``point, state``);
    ``motion_label`` holds the motion names (e.g. ``"period 2"``); the dimensionless
    parameters ``r, he, hi, B0, B1, mu`` (and a physical grid's ``L, d, ...``) are variables
    or coordinates. Rotors of chunks not yet computed are NaN / motion 0 (``"not
    computed"``). Select by value, e.g. ``ds.sel(B0=0.045, B1=0.18, method="nearest")``.
    A bifurcation-sweep file (:func:`rotorjax.run_sweep`) opens the same way
    (:func:`rotorjax.open_sweep`), with the swept parameter, ``direction`` and ``ic`` among
    its dimensions.

    **Arguments:**

    - `path`: the atlas file (made by :func:`rotorjax.run_atlas`).
    - `lazy`: dask-backed variables that read the file when computed (``ds.sel(...)
      .load()`` reads only the selected rotors' HDF5 chunks), or numpy arrays read now.
      Default: lazy for a finished file whose results exceed :data:`LAZY_BYTES` (256 MiB);
      an unfinished run's pieces are always read into memory.

    **Returns:**

    An ``xarray.Dataset``; ``ds.attrs["complete"]`` and ``ds.attrs["chunks_done"]`` tell the
    progress, ``ds.attrs["lazy"]`` whether it reads on demand, the other attributes are the
    file's (spec, model, versions, device, ...).

    **Raises:**

    ``FileNotFoundError`` when there is neither the file nor its pieces; ``ValueError``
    naming the file for one that is not an atlas, is damaged or has a format version this
    rotorjax does not read.
    """
    import xarray as xr  # optional: the readers' dependency

    with open_file(path) as f:
        is_sweep = f.attrs.get("format") == SWEEP_FORMAT
    if is_sweep:  # bifurcation sweeps share the reader (dims: the swept parameter, ic, ...)
        return open_sweep(path)
    with open_file(path) as f:
        spec, lane_done, done_chunks = _checked(path, f)
        lazy = _decide_lazy(path, f, lazy)
        data = _variables(path, f, spec, lane_done, lazy)
        labels = json.loads(f.attrs.get("motion_labels", "{}"))
        status_labels = json.loads(f.attrs.get("status_labels", json.dumps(STATUS_LABELS)))
        attrs = {
            k: (v.item() if hasattr(v, "item") else v)
            for k, v in f.attrs.items()
            if k not in ("dims", "shape", "fields")
        }
    data["motion_label"] = (spec.dims, _labels(path, data, lazy))
    attrs["complete"] = bool(attrs.get("complete", False))
    attrs["chunks_done"] = int(done_chunks.sum())
    attrs["motion_codes"] = json.dumps(labels)
    attrs["source_file"] = path
    attrs["lazy"] = lazy
    ds = xr.Dataset(data, coords=_coords(spec), attrs=attrs)
    for name in ds.variables:  # the CF attributes, as the file's netCDF-4 view has them
        ds.variables[name].attrs.update(variable_attrs(str(name), labels, status_labels))
    return ds


def _checked(path: str, f):
    """The checked file's spec, which lanes are computed, and which chunks are done."""
    check_atlas_file(path, f)
    try:
        spec = parse_spec(json.loads(f.attrs["spec"]))
    except (ValueError, TypeError) as err:
        raise ValueError(f"{path}: the stored spec cannot be read ({err})") from None
    if json.loads(f.attrs["shape"]) != list(spec.shape):
        raise ValueError(f"{path}: damaged atlas (shape attribute disagrees with the spec)")
    n, cs = int(f.attrs["num_lanes"]), int(f.attrs["chunk_size"])
    done_chunks = np.asarray(f["done"][:], bool)
    return spec, np.repeat(done_chunks, cs)[:n], done_chunks


def _coords(spec) -> dict:
    coords: dict = {}
    for axis in spec.axes:
        if axis.zipped:
            coords[axis.name] = (axis.name, axis.labels())
        for m, v in zip(axis.members, axis.values, strict=True):
            coords[m] = (axis.name, np.array(v))
    coords["ic"] = ("ic", [k for k, _ in spec.initial_conditions])
    return coords


def _variables(path: str, f, spec, lane_done: np.ndarray, lazy: bool) -> dict:
    """The results (over the grid; rotors not computed hold the fill value) and the grid's
    parameters, as numpy arrays or (``lazy``) dask arrays."""
    shape, dims = spec.shape, spec.dims
    coords = _coords(spec)
    data: dict = {"y0": (("ic", "state"), spec.initial_states())}
    for name in f["results"]:
        if name not in FIELD_SCHEMA:
            continue
        dtype, fill, tail = FIELD_SCHEMA[name]
        ds = f["results"][name]
        full = (*shape, *ds.shape[1:])
        if lazy:
            arr = _lazy(path, ds.name, full, ds.dtype, True, ds.ndim - 1)
        else:
            arr = np.asarray(ds[:]).reshape(full)
        if not lane_done.all():
            mask = lane_done.reshape(shape + (1,) * (ds.ndim - 1))
            arr = _where(lazy)(mask, arr, np.asarray(fill, dtype=ds.dtype))
        data[name] = ((*dims, *tail), arr)
    for group in ("params", "grid"):
        for k in f[group] if group in f else ():
            if k in coords:
                continue
            ds = f[group][k]
            eager = not lazy or ds.ndim == 0
            arr = np.asarray(ds[()]) if eager else _lazy(path, ds.name, ds.shape, ds.dtype, False)
            data[k] = (dims[:-1], arr)
    return data


def _where(lazy: bool):
    if lazy:
        import dask.array as da

        return da.where
    return np.where


class LabelField:
    """The motion labels of a lazily opened atlas, computed from the motion codes and
    periods of the rotors a key selects (:class:`LazyField` reads them)."""

    def __init__(self, motion: LazyField, period: LazyField | None):
        self.motion, self.period = motion, period
        self.shape, self.ndim, self.dtype = motion.shape, motion.ndim, np.dtype(object)

    def __getitem__(self, key):
        codes = self.motion[key]
        periods = np.zeros_like(codes) if self.period is None else self.period[key]
        return motion_names(codes, periods)


def _labels(path: str, data: dict, lazy: bool):
    """The motion labels over the grid (read on demand when lazy)."""
    motion = data["motion"][1]
    period = data["period"][1] if "period" in data else None
    if not lazy:
        return motion_names(motion, np.zeros_like(motion) if period is None else period)
    import dask.array as da

    def field(name):
        return LazyField(path, f"/results/{name}", motion.shape, "i8", True)

    labels = LabelField(field("motion"), field("period") if period is not None else None)
    token = f"{os.path.abspath(path)}:{os.stat(path).st_mtime_ns}:motion_label"
    return da.from_array(
        labels,
        chunks=motion.chunks,
        lock=False,
        asarray=False,
        name=f"rotorjax-atlas-{abs(hash(token)):x}",
        meta=np.empty((0,) * motion.ndim, object),
    )


def atlas_info(path: str) -> dict:
    """Summarise an atlas file: what it is, how far it got, what motions it found.

    The motion codes, periods and flags are read block by block (:data:`INFO_BLOCK` rotors
    at a time), so a file of any size is summarised in bounded memory.

    **Arguments:**

    - `path`: the atlas file (finished, or an unfinished run's pieces).

    **Returns:**

    A dict: ``path``, ``title``, ``model``, ``dims`` (name -> size), the progress
    (``complete``, ``chunks_done`` of ``num_chunks``, ``rotors_done`` of ``num_rotors``,
    ``new_run_chunks``: chunks committed by a run now under way, else ``None``),
    ``motion_counts`` (label -> rotors, most frequent first), ``flag_counts`` (verdict
    flag -> rotors) and ``inconsistent`` (rotors whose checks disagree; ``None`` for a file
    without flags), the environment (``rotorjax_version``, ``device``, ``created``) and
    ``profile``: where the wall time of the run that finished the file went, by stage
    (``None`` for a file written before profiles were stored).

    **Raises:**

    As :func:`open_atlas`.
    """
    with open_file(path) as f:
        if f.attrs.get("format") == SWEEP_FORMAT:
            return _sweep_info(path)
        spec, lane_done, done = _checked(path, f)
        counts, flag_counts, inconsistent = _count_motions(f, lane_done)
        attrs = {k: f.attrs.get(k, "") for k in ("title", "model", "rotorjax_version")}
        attrs |= {k: f.attrs.get(k, "") for k in ("device", "created")}
        attrs["profile"] = json.loads(f.attrs["profile"]) if "profile" in f.attrs else None
        complete = bool(f.attrs["complete"])
    return _summary(
        path, attrs, dict(zip(spec.dims, spec.shape, strict=True)), complete, done,
        int(lane_done.sum()), counts, flag_counts, inconsistent,
    )  # fmt: skip


def _count_motions(f, lane_done: np.ndarray):
    """Rotors per motion label, per flag, and inconsistent, over the computed rotors, read
    :data:`INFO_BLOCK` at a time."""
    r = f["results"]
    pairs: dict[tuple[int, int], int] = {}
    flag_counts: dict[str, int] = {}
    has_flags = "flags" in r
    inconsistent = 0 if has_flags else None
    for lo in range(0, lane_done.size, INFO_BLOCK):
        hi = min(lane_done.size, lo + INFO_BLOCK)
        motion = np.asarray(r["motion"][lo:hi])
        period = np.asarray(r["period"][lo:hi]) if "period" in r else np.zeros_like(motion)
        keep = lane_done[lo:hi] & (motion != 0)
        if not keep.any():
            continue
        uniq, count = np.unique(np.stack([motion[keep], period[keep]]), axis=1, return_counts=True)
        for (c, p), k in zip(uniq.T.tolist(), count.tolist(), strict=True):
            pairs[(c, p)] = pairs.get((c, p), 0) + k
        if has_flags:
            flags = np.asarray(r["flags"][lo:hi])[keep]
            for bit in Flag:
                k = int(np.count_nonzero(flags & int(bit)))
                if k:
                    flag_counts[bit.name] = flag_counts.get(bit.name, 0) + k
            inconsistent += int(np.count_nonzero(flags & int(INCONSISTENT)))
    counts: dict[str, int] = {}
    for (c, p), k in pairs.items():
        label = motion_name(c, p)
        counts[label] = counts.get(label, 0) + k
    flag_counts = {bit.name: flag_counts[bit.name] for bit in Flag if bit.name in flag_counts}
    return counts, flag_counts, inconsistent


def _summary(path, attrs, dims, complete, done, lanes_done, counts, flag_counts, inconsistent):
    """The dict :func:`atlas_info` returns."""
    store = PieceStore(path)
    running = (
        store.count() if (store.started and os.path.exists(path) and not store.leftover()) else None
    )
    return {
        "path": path,
        "title": attrs.get("title", ""),
        "model": attrs.get("model", ""),
        "dims": {d: int(n) for d, n in dims.items()},
        "complete": bool(complete),
        "chunks_done": int(done.sum()),
        "num_chunks": int(done.size),
        "rotors_done": int(lanes_done),
        "num_rotors": int(np.prod(list(dims.values()), dtype=np.int64)),
        "motion_counts": dict(sorted(counts.items(), key=lambda kv: -kv[1])),
        "inconsistent": inconsistent,
        "new_run_chunks": running,
        "flag_counts": flag_counts,
        "rotorjax_version": attrs.get("rotorjax_version", ""),
        "device": attrs.get("device", ""),
        "created": attrs.get("created", ""),
        "profile": attrs.get("profile"),
    }


def _sweep_info(path: str) -> dict:
    """:func:`atlas_info` of a bifurcation-sweep file (read whole: sweeps are small)."""
    ds = open_sweep(path)
    with open_file(path) as f:
        done = np.asarray(f["done"][:], bool)
    cs = int(ds.attrs["chunk_size"])
    dims = {d: int(ds.sizes[d]) for d in ds["motion"].dims}
    n = int(np.prod(list(dims.values()), dtype=np.int64))
    lanes_done = int(np.repeat(done, cs)[:n].sum())
    labels = ds["motion_label"].values.reshape(-1)
    counts: dict[str, int] = {}
    for lab in labels[labels != NOT_COMPUTED]:
        counts[lab] = counts.get(lab, 0) + 1
    flag_counts: dict[str, int] = {}
    inconsistent = None
    if "flags" in ds:
        flags = np.asarray(ds["flags"].values).reshape(-1)[labels != NOT_COMPUTED]
        for bit in Flag:
            k = int(np.count_nonzero(flags & int(bit)))
            if k:
                flag_counts[bit.name] = k
        inconsistent = int(np.count_nonzero(flags & int(INCONSISTENT)))
    attrs = {k: ds.attrs.get(k, "") for k in ("title", "model", "rotorjax_version")}
    attrs |= {k: ds.attrs.get(k, "") for k in ("device", "created")}
    return _summary(
        path, attrs, dims, ds.attrs["complete"], done, lanes_done, counts, flag_counts,
        inconsistent,
    )  # fmt: skip
