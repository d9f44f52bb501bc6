"""The atlas file: its layout, its assembly from the committed chunks, its checks.

An atlas is made piece by piece (:class:`rotorjax._io.PieceStore`): :func:`layout_writer`
writes the layout once the first chunk's fields are known, each chunk is committed as a
piece, and :func:`assemble` writes the final file (or the in-memory view of an unfinished
run) from them. The schema is in :mod:`rotorjax._studies.atlas`; the format and version
policy is :func:`rotorjax._io.check_format`'s.
"""

from __future__ import annotations

import json
import time
import uuid

import h5py
import numpy as np

from ..._analysis import MOTION_LABELS, motion_label
from ..._engine import STATUS_LABELS
from ..._io import (
    PieceStore,
    check_done,
    check_format,
    copy_layout,
    environment_attrs,
    open_result,
    write_netcdf_view,
)
from ..._model import PARAM_NAMES
from ..._specs import AtlasSpec, parse_spec
from ..sweeps import SWEEP_FORMAT, assemble_sweep
from .cf import netcdf_variables
from .lanes import FIELD_SCHEMA, chunk_bounds

FORMAT = "rotorjax-atlas"
#: Version 2 (issue 13): the ``flags``, ``settling_rate`` and ``period_tolerance`` fields, the
#: ``unsettled`` motion code, exponents from a generic tangent basis. Version 1 files are
#: read (without those fields) but not resumed: their verdicts came from the old classifier.
FORMAT_VERSION = 2
READABLE_VERSIONS = (1, 2)
#: Chunked, compressed storage (issue 20, :func:`storage`) changed no name, shape or dtype:
#: it is not a layout change, and files written before it (contiguous) read the same.
#: The label of a rotor whose chunk is not computed yet (motion code 0).
NOT_COMPUTED = "not computed"


#: Uncompressed bytes of one HDF5 chunk of a result dataset: small enough that a slice of
#: the grid (one B0 row) reads little more than itself, large enough to compress well.
CHUNK_BYTES = 128 * 2**10
#: Datasets (results, grid parameters) of more elements than this are chunked and compressed.
COMPRESS_ABOVE = 4096


def storage(shape, dtype) -> dict:
    """The ``create_dataset`` options of an atlas dataset: chunked along its first axis (rows
    of ``CHUNK_BYTES``), gzip-compressed with the byte shuffle, when it is large."""
    shape = tuple(int(n) for n in shape)
    if not shape or int(np.prod(shape)) <= COMPRESS_ABOVE:
        return {}
    row = int(np.prod(shape[1:], dtype=np.int64)) * np.dtype(dtype).itemsize
    rows = max(1, min(shape[0], CHUNK_BYTES // max(row, 1)))
    return {
        "chunks": (rows, *shape[1:]),
        "compression": "gzip",
        "compression_opts": 4,
        "shuffle": True,
    }


def motion_tables() -> dict[int, str]:
    """The motion code -> name table stored with every atlas (0 = not computed)."""
    return {0: NOT_COMPUTED, **{int(k): str(v) for k, v in MOTION_LABELS.items()}}


def motion_name(code: int, period: int) -> str:
    """The label of one rotor's motion (``"period 2"``), or :data:`NOT_COMPUTED`."""
    if code == 0:
        return NOT_COMPUTED
    try:
        return str(motion_label(int(code), int(period)))
    except ValueError:  # a code this version does not know
        return f"code {int(code)}"


def layout_writer(spec: AtlasSpec, chunk_size: int, first: dict, source: str):
    """The function writing an atlas's layout: every attribute, coordinate and parameter of
    the final file, and the schema of its result fields (from the first chunk computed)."""

    def write(f: h5py.File) -> None:
        n = spec.num_lanes
        bounds = chunk_bounds(n, chunk_size)
        a = f.attrs
        a["format"] = FORMAT
        a["format_version"] = FORMAT_VERSION
        a["spec"] = json.dumps(spec.to_dict())
        a["spec_source"] = source or ""
        a["title"] = spec.title
        a["model"] = spec.model
        a["kind"] = spec.kind
        a["dims"] = json.dumps(list(spec.dims))
        a["shape"] = json.dumps(list(spec.shape))
        a["num_lanes"] = n
        a["chunk_size"] = chunk_size
        a["num_chunks"] = len(bounds)
        a["complete"] = False
        a["motion_labels"] = json.dumps(motion_tables())
        a["status_labels"] = json.dumps(STATUS_LABELS)
        a["fields"] = json.dumps(sorted(first))
        a["result_fields"] = json.dumps(
            {name: list(arr.shape[1:]) for name, arr in sorted(first.items())}
        )
        a["created"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        a["run_id"] = uuid.uuid4().hex  # tells this run's pieces from a later run's
        for k, v in environment_attrs().items():
            a[k] = v
        c = f.create_group("coords")
        for axis in spec.axes:
            for m, v in zip(axis.members, axis.values, strict=True):
                c.create_dataset(m, data=np.array(v)).attrs["dim"] = axis.name
            if axis.zipped:
                c.create_dataset(axis.name, data=np.array(axis.labels(), dtype="S"))
                c[axis.name].attrs["dim"] = axis.name
        c.create_dataset("ic", data=np.array([k for k, _ in spec.initial_conditions], "S"))
        c["ic"].attrs["dim"] = "ic"
        c.create_dataset("y0", data=spec.initial_states())
        g = f.create_group("params")
        for k, v in spec.params().broadcast(spec.shape[:-1]).as_dict().items():
            v = np.asarray(v)
            g.create_dataset(k, data=v, **storage(v.shape, v.dtype))
        extra = {k: v for k, v in spec.grid_values().items() if k not in PARAM_NAMES}
        if extra:
            g = f.create_group("grid")
            for k, v in extra.items():
                g.create_dataset(k, data=v)

    return write


def assemble(f: h5py.File, store: PieceStore) -> None:
    """Write the atlas file from its layout and the chunks committed so far: every result
    field ``(num_lanes, ...)`` (chunks not done hold the fill value), ``done``,
    ``complete``, and the netCDF-4 view at the root (:mod:`.cf`). The same function writes
    the final file and the in-memory view of an unfinished run."""
    with store.layout() as layout:
        copy_layout(layout, f)
    n, cs, nc = (int(f.attrs[k]) for k in ("num_lanes", "chunk_size", "num_chunks"))
    schema = json.loads(f.attrs["result_fields"])
    r = f.create_group("results")
    for name, tail in schema.items():
        dtype, fill, _ = FIELD_SCHEMA[name]
        r.create_dataset(
            name, shape=(n, *tail), dtype=dtype, fillvalue=fill, **storage((n, *tail), dtype)
        )
    done = store.done(nc)
    for index in np.flatnonzero(done):
        start, stop = index * cs, min(n, (index + 1) * cs)
        for name, arr in store.load(int(index)).items():
            r[name][start:stop] = arr
    f.create_dataset("done", data=done.astype(np.uint8))
    f.attrs["complete"] = bool(done.all())
    write_netcdf_view(f, *netcdf_variables(f, parse_spec(json.loads(f.attrs["spec"]))))


def check_chunk(path: str, schema: dict, out: dict) -> None:
    """A chunk must carry exactly the fields, with the row shapes, the layout names."""
    for name, arr in out.items():
        if name not in schema:
            raise ValueError(f"{path}: no dataset results/{name} for this analysis")
        if list(arr.shape[1:]) != list(schema[name]):
            raise ValueError(
                f"{path}: results/{name} has rows {tuple(schema[name])}, got {arr.shape[1:]}"
            )


def check_atlas_file(path: str, f: h5py.File, resume: bool = False) -> None:
    """Refuse an open file that is not a readable atlas (:func:`rotorjax._io.check_format`),
    or a damaged one, with a ``ValueError`` naming the file and the problem. ``resume``:
    also refuse a version made by an older classifier."""
    version = check_format(path, f, FORMAT, "atlas", READABLE_VERSIONS)
    if resume and version != FORMAT_VERSION:
        raise ValueError(
            f"{path}: atlas format version {version} was made by an older rotorjax whose "
            f"classifier differs; it can be read but not resumed (start again with force=True)"
        )
    for key in ("spec", "num_lanes", "chunk_size", "num_chunks", "complete", "dims", "shape"):
        if key not in f.attrs:
            raise ValueError(f"{path}: damaged atlas (attribute {key!r} missing)")
    for key in ("done", "results", "coords", "params", "results/motion", "results/status"):
        if key not in f:
            raise ValueError(f"{path}: damaged atlas ({key!r} missing)")
    n, nc = int(f.attrs["num_lanes"]), int(f.attrs["num_chunks"])
    if f["done"].shape != (nc,):
        raise ValueError(f"{path}: damaged atlas (done has shape {f['done'].shape}, want {nc})")
    for name in f["results"]:
        if f["results"][name].shape[:1] != (n,):
            raise ValueError(f"{path}: damaged atlas (results/{name} does not have {n} rows)")
    check_done(path, f, "atlas")


def open_file(path: str) -> h5py.File:
    """The atlas (or sweep) at ``path``, unchecked: the finished file, or the in-memory view
    of an unfinished run's pieces."""
    return open_result(path, {FORMAT: assemble, SWEEP_FORMAT: assemble_sweep})
