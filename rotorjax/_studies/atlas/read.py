"""Reading an atlas: the file (finished, or an unfinished run's pieces) as an
``xarray.Dataset`` over the grid, and a summary of its progress and motions."""

from __future__ import annotations

import json
import os

import numpy as np

from ..._analysis import INCONSISTENT, Flag
from ..._engine import STATUS_LABELS
from ..._io import PieceStore
from ..._specs import parse_spec
from ..sweeps import SWEEP_FORMAT, open_sweep
from .file import NOT_COMPUTED, check_atlas_file, motion_name, open_file
from .lanes import FIELD_SCHEMA


def open_atlas(path: str):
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

    **Returns:**

    An ``xarray.Dataset``; ``ds.attrs["complete"]`` and ``ds.attrs["chunks_done"]`` tell the
    progress, the other attributes are the file's (spec, model, versions, device, ...).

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
        check_atlas_file(path, f)
        try:
            spec = parse_spec(json.loads(f.attrs["spec"]))
        except (ValueError, TypeError) as err:
            raise ValueError(f"{path}: the stored spec cannot be read ({err})") from None
        shape, dims = spec.shape, spec.dims
        if json.loads(f.attrs["shape"]) != list(shape):
            raise ValueError(f"{path}: damaged atlas (shape attribute disagrees with the spec)")
        n, cs = int(f.attrs["num_lanes"]), int(f.attrs["chunk_size"])
        done_chunks = np.asarray(f["done"][:], bool)
        lane_done = np.repeat(done_chunks, cs)[:n]
        coords: dict = {}
        for axis in spec.axes:
            if axis.zipped:
                coords[axis.name] = (axis.name, axis.labels())
            for m, v in zip(axis.members, axis.values, strict=True):
                coords[m] = (axis.name, np.array(v))
        coords["ic"] = ("ic", [k for k, _ in spec.initial_conditions])
        data: dict = {"y0": (("ic", "state"), spec.initial_states())}
        for name in f["results"]:
            if name not in FIELD_SCHEMA:
                continue
            dtype, fill, tail = FIELD_SCHEMA[name]
            arr = np.asarray(f["results"][name][:])
            mask = lane_done.reshape((n,) + (1,) * (arr.ndim - 1))
            arr = np.where(mask, arr, np.asarray(fill, dtype=arr.dtype))
            data[name] = ((*dims, *tail), arr.reshape(*shape, *arr.shape[1:]))
        for group in ("params", "grid"):
            if group not in f:
                continue
            for k in f[group]:
                if k in coords:
                    continue
                data[k] = (dims[:-1], np.asarray(f[group][k][:]))
        labels = json.loads(f.attrs.get("motion_labels", "{}"))
        attrs = {
            k: (v.item() if hasattr(v, "item") else v)
            for k, v in f.attrs.items()
            if k not in ("dims", "shape", "fields")
        }
    motion = data["motion"][1].reshape(-1)
    period = data["period"][1].reshape(-1) if "period" in data else np.zeros_like(motion)
    cache: dict = {}
    names = []
    for c, p in zip(motion.tolist(), period.tolist(), strict=True):
        key = (c, p)
        if key not in cache:
            cache[key] = motion_name(c, p)
        names.append(cache[key])
    data["motion_label"] = (dims, np.array(names, dtype=object).reshape(shape))
    attrs["complete"] = bool(attrs.get("complete", False))
    attrs["chunks_done"] = int(done_chunks.sum())
    attrs["motion_codes"] = json.dumps(labels)
    attrs["source_file"] = path
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    if "status" in ds:
        ds["status"].attrs["labels"] = json.dumps(STATUS_LABELS)
    ds["motion"].attrs["labels"] = json.dumps(labels)
    return ds


def atlas_info(path: str) -> dict:
    """Summarise an atlas file: what it is, how far it got, what motions it found.

    **Arguments:**

    - `path`: the atlas file (finished, or an unfinished run's pieces).

    **Returns:**

    A dict: ``path``, ``title``, ``model``, ``dims`` (name -> size), the progress
    (``complete``, ``chunks_done`` of ``num_chunks``, ``rotors_done`` of ``num_rotors``,
    ``new_run_chunks``: chunks committed by a run now under way, else ``None``),
    ``motion_counts`` (label -> rotors, most frequent first), ``flag_counts`` (verdict
    flag -> rotors) and ``inconsistent`` (rotors whose checks disagree; ``None`` for a file
    without flags), and the environment (``rotorjax_version``, ``device``, ``created``).

    **Raises:**

    As :func:`open_atlas`.
    """
    ds = open_atlas(path)
    n = int(np.prod([ds.sizes[d] for d in ds["motion"].dims]))
    store = PieceStore(path)
    running = (
        store.count() if (store.started and os.path.exists(path) and not store.leftover()) else None
    )
    cs, nc = int(ds.attrs["chunk_size"]), int(ds.attrs["num_chunks"])
    with open_file(path) as f:
        done = np.asarray(f["done"][:], bool)
    lanes_done = int(np.repeat(done, cs)[:n].sum())
    labels = ds["motion_label"].values.reshape(-1)
    counts: dict[str, int] = {}
    for lab in labels:
        if lab != NOT_COMPUTED:
            counts[lab] = counts.get(lab, 0) + 1
    flag_counts: dict[str, int] = {}
    inconsistent = None
    if "flags" in ds:
        computed = labels != NOT_COMPUTED
        flags = np.asarray(ds["flags"].values).reshape(-1)[computed]
        for bit in Flag:
            count = int(np.count_nonzero(flags & int(bit)))
            if count:
                flag_counts[bit.name] = count
        inconsistent = int(np.count_nonzero(flags & int(INCONSISTENT)))
    return {
        "path": path,
        "title": ds.attrs.get("title", ""),
        "model": ds.attrs.get("model", ""),
        "dims": {d: int(ds.sizes[d]) for d in ds["motion"].dims},
        "complete": bool(ds.attrs["complete"]),
        "chunks_done": int(done.sum()),
        "num_chunks": nc,
        "rotors_done": lanes_done,
        "num_rotors": n,
        "motion_counts": dict(sorted(counts.items(), key=lambda kv: -kv[1])),
        "inconsistent": inconsistent,
        "new_run_chunks": running,
        "flag_counts": flag_counts,
        "rotorjax_version": ds.attrs.get("rotorjax_version", ""),
        "device": ds.attrs.get("device", ""),
        "created": ds.attrs.get("created", ""),
    }
