"""Atlases: every point of a parameter grid integrated, analysed, classified and stored.

The paper's Fig. 4 (section 5 of the seed paper) made a batch job. A spec
(:mod:`rotorjax._spec`) gives the grid; the grid is flattened to lanes (C order over the
dimensions, ``ic`` last) and cut into equal chunks; each chunk is one vmapped call of
``rotorjax.analyse``; chunks run concurrently on the local devices (or as tasks of a Dask
cluster) and are committed to one HDF5 file as they finish.

File schema (``format = "rotorjax-atlas"``, ``format_version = 2``)::

    /                 attrs: format, format_version, spec (canonical JSON), spec_source (the
                      TOML text, if any), title, model, kind, dims, shape (JSON), num_lanes,
                      chunk_size, num_chunks, complete, motion_labels, status_labels (JSON
                      code -> label), fields (JSON), created, rotorjax/jax/diffrax versions,
                      device
    /coords/<name>    one per grid axis member (attr dim = its axis); zipped axes also get
                      /coords/<axis> (labels "he=0.05,hi=0"); /coords/ic (names), /coords/y0
    /params/<p>       r, he, hi, B0, B1, mu on the grid (shape without ic): the dimensionless
                      values; physical grids add /grid/<key> (L, d, m, E, T0, e, omega, ...)
    /results/<field>  (num_lanes, ...) per lane: motion, period, period_residual, margin,
                      flags, settling_rate, period_tolerance (the verdict's qualifiers,
                      see rotorjax.Flag), lyapunov (k, largest first),
                      lyapunov_transient_max, sum_residual, spread, dimension,
                      section (K, 4), final_state (4), status, num_steps, spectrum_peaks
                      (P, 3) if computed
    /done             (num_chunks,) uint8: 1 once the chunk's results are on disk

Crash safety (:mod:`rotorjax._io`): nothing committed is modified in place. While a run
goes, its layout and each finished chunk are separate files in ``<out>.parts/``, each
written whole under a temporary name and renamed; at the end the atlas is assembled into
``<out>.part`` and renamed over ``<out>``. A process killed at any system call (``kill -9``
included) loses at most the chunk in flight: ``open_atlas`` and ``atlas info`` read an
unfinished run from its pieces, ``--resume`` computes the rest, and ``<out>`` exists only
complete. ``--force`` keeps the previous ``<out>`` until the new one replaces it. One process
at a time writes an output (a ``flock`` on ``<out>.lock``, released by the kernel when the
process dies); a second is refused at once.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import uuid
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

import equinox as eqx
import h5py
import numpy as np

from .._engine import STATUS_LABELS
from .._io import (
    PieceStore,
    WriterLock,
    check_input_file,
    check_output,
    copy_layout,
    open_result,
)
from .._model import PARAM_NAMES, Params
from .._specs import AtlasSpec, load_spec, parse_spec, spec_difference

FORMAT = "rotorjax-atlas"
#: Version 2 (issue 13): the ``flags``, ``settling_rate`` and ``period_tolerance`` fields, the
#: ``unsettled`` motion code, exponents from a generic tangent basis. Version 1 files are
#: read (without those fields) but not resumed: their verdicts came from the old classifier.
FORMAT_VERSION = 2
READABLE_VERSIONS = (1, 2)

#: Per-lane result fields: (name, dtype, fill value, trailing dimension names).
RESULT_FIELDS = (
    ("motion", "i8", 0, ()),
    ("period", "i8", 0, ()),
    ("period_residual", "f8", np.nan, ()),
    ("margin", "f8", np.nan, ()),
    ("flags", "i8", 0, ()),
    ("settling_rate", "f8", np.nan, ()),
    ("period_tolerance", "f8", np.nan, ()),
    ("lyapunov", "f8", np.nan, ("exponent",)),
    ("lyapunov_transient_max", "f8", np.nan, ()),
    ("sum_residual", "f8", np.nan, ()),
    ("spread", "f8", np.nan, ()),
    ("dimension", "f8", np.nan, ()),
    ("section", "f8", np.nan, ("point", "state")),
    ("final_state", "f8", np.nan, ("state",)),
    ("status", "i8", -1, ()),
    ("num_steps", "i8", 0, ()),
    ("spectrum_peaks", "f8", np.nan, ("peak", "peak_field")),
)
_FIELD = {name: (dtype, fill, dims) for name, dtype, fill, dims in RESULT_FIELDS}
NOT_COMPUTED = "not computed"

#: Working memory per chunk the automatic chunk size aims at, bytes.
CHUNK_MEMORY = 512 * 2**20
MAX_CHUNK = 4096


def motion_tables() -> dict[int, str]:
    """The motion code -> name table stored with every atlas (0 = not computed)."""
    from .._analysis import MOTION_LABELS

    return {0: NOT_COMPUTED, **{int(k): str(v) for k, v in MOTION_LABELS.items()}}


def _label(code: int, period: int) -> str:
    if code == 0:
        return NOT_COMPUTED
    from .._analysis import motion_label

    try:
        return str(motion_label(int(code), int(period)))
    except ValueError:  # a code this version does not know
        return f"code {int(code)}"


# ---------------------------------------------------------------------------------------------
# Lanes and chunks
# ---------------------------------------------------------------------------------------------


def lane_inputs(spec: AtlasSpec) -> tuple[Params, np.ndarray]:
    """lane_inputs(spec) -> (params, y0)

    The grid flattened to lanes: ``Params`` with fields of shape ``(num_lanes,)`` and initial
    states ``(num_lanes, 4)``, in C order over ``spec.dims`` (``ic`` last).
    """
    shape = spec.shape
    p = spec.params().broadcast(shape[:-1])
    flat = {
        n: np.broadcast_to(np.asarray(getattr(p, n))[..., None], shape).reshape(-1)
        for n in PARAM_NAMES
    }
    y0 = np.broadcast_to(spec.initial_states(), (*shape, 4)).reshape(-1, 4)
    return Params(**flat), np.ascontiguousarray(y0)


def auto_chunk_size(spec: AtlasSpec, num_devices: int = 1) -> int:
    """auto_chunk_size(spec, num_devices=1) -> lanes per chunk

    Sized so one chunk's working set (recorded samples, running exponents, sections) stays
    under ``CHUNK_MEMORY``, at most ``MAX_CHUNK``, with at least two chunks per device when
    the grid allows (crash granularity, device balance); chunks are then equalised.
    """
    a, it = spec.analysis, spec.integration
    samples = a.samples_per_cycle if a.spectrum else 1
    per_lane = 8 * it.record_cycles * (4 * (samples + 1) + a.num_exponents * 2) + 8 * 4096
    cap = max(1, min(MAX_CHUNK, CHUNK_MEMORY // per_lane))
    n = spec.num_lanes
    cap = min(cap, max(1, math.ceil(n / (2 * max(num_devices, 1)))))
    chunks = math.ceil(n / cap)
    return math.ceil(n / chunks)


def check_budget(spec: AtlasSpec, out: str) -> None:
    """Refuse, before any work, an atlas that cannot fit: its grid's inputs in memory, one
    lane's working set in memory, the file on the disk that will hold ``out``
    (:mod:`rotorjax._budget`; ``ROTORJAX_ALLOW_LARGE=1`` lifts the limits)."""
    from .._io import check_disk, check_memory

    a, it = spec.analysis, spec.integration
    lanes = float(np.prod(spec.shape, dtype=float))
    check_memory("grid", f"the inputs of {lanes:.3g} rotors", lanes * 8 * (len(PARAM_NAMES) + 6))
    samples = a.samples_per_cycle if a.spectrum else 1
    per_lane = 8.0 * it.record_cycles * (4 * (samples + 1) + a.num_exponents * 2)
    check_memory("integration.record_cycles", "the working set of one rotor", per_lane)
    kept = min(a.section_points_kept, it.record_cycles)
    peaks = 2 * a.num_peaks * 3 if a.spectrum else 0
    per_row = 8.0 * (kept * 4 + 4 + a.num_exponents + peaks + 16)
    check_disk("grid", f"the atlas of {lanes:.3g} rotors", lanes * per_row, out)


def chunk_bounds(num_lanes: int, chunk_size: int) -> list[tuple[int, int]]:
    """The ``(start, stop)`` lanes of every chunk."""
    return [(s, min(s + chunk_size, num_lanes)) for s in range(0, num_lanes, chunk_size)]


def _default_analyse():
    from .._analysis import analyse

    return analyse


def compute_chunk(
    spec: AtlasSpec,
    start: int,
    stop: int,
    chunk_size: int,
    analyse_fn: Callable | None = None,
) -> dict[str, np.ndarray]:
    """compute_chunk(spec, start, stop, chunk_size, analyse_fn=None) -> {field: array}

    Analyse lanes ``start:stop`` in one vmapped call (padded to ``chunk_size`` lanes with
    copies of the first, so every chunk reuses one compilation). Returns the result fields
    as numpy arrays with ``stop - start`` leading rows.
    """
    analyse = _default_analyse() if analyse_fn is None else analyse_fn
    params, y0 = lane_inputs(spec)
    idx = np.arange(start, start + chunk_size)
    idx = np.where(idx < stop, idx, start)
    p = Params(**{n: np.asarray(getattr(params, n))[idx] for n in PARAM_NAMES})
    result = analyse(
        spec.model,
        p,
        y0[idx],
        transient_cycles=spec.integration.transient_cycles,
        record_cycles=spec.integration.record_cycles,
        integrator=spec.integration.integrator(chunk_size=chunk_size),
        **spec.analysis.kwargs(),
    )
    count = stop - start
    out = {}
    for name, (dtype, _, dims) in _FIELD.items():
        value = getattr(result, name, None)
        if value is None:
            continue
        arr = np.asarray(value)[:count]
        arr = arr.reshape(count, *arr.shape[1:])
        if arr.ndim != 1 + len(dims):
            raise ValueError(
                f"analyse returned {name} of shape {arr.shape}, expected {1 + len(dims)} axes"
            )
        out[name] = arr.astype(dtype)
    for name in ("motion", "period", "status"):
        if name not in out:
            raise ValueError(f"analyse returned no {name!r}")
    return out


# ---------------------------------------------------------------------------------------------
# The file
# ---------------------------------------------------------------------------------------------


def _environment() -> dict[str, str]:
    from .._io import environment_attrs

    return environment_attrs()


def _layout_writer(spec: AtlasSpec, chunk_size: int, first: dict, source: str):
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
        for k, v in _environment().items():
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
            g.create_dataset(k, data=np.asarray(v))
        extra = {k: v for k, v in spec.grid_values().items() if k not in PARAM_NAMES}
        if extra:
            g = f.create_group("grid")
            for k, v in extra.items():
                g.create_dataset(k, data=v)

    return write


def _assemble(f: h5py.File, store: PieceStore) -> None:
    """Write the atlas file from its layout and the chunks committed so far: every result
    field ``(num_lanes, ...)`` (chunks not done hold the fill value), ``done`` and
    ``complete``. The same function writes the final file and the in-memory view of an
    unfinished run."""
    with store.layout() as layout:
        copy_layout(layout, f)
    n, cs, nc = (int(f.attrs[k]) for k in ("num_lanes", "chunk_size", "num_chunks"))
    schema = json.loads(f.attrs["result_fields"])
    r = f.create_group("results")
    for name, tail in schema.items():
        dtype, fill, _ = _FIELD[name]
        r.create_dataset(name, shape=(n, *tail), dtype=dtype, fillvalue=fill)
    done = store.done(nc)
    for index in np.flatnonzero(done):
        start, stop = index * cs, min(n, (index + 1) * cs)
        for name, arr in store.load(int(index)).items():
            r[name][start:stop] = arr
    f.create_dataset("done", data=done.astype(np.uint8))
    f.attrs["complete"] = bool(done.all())


def _check_chunk(path: str, schema: dict, out: dict) -> None:
    """A chunk must carry exactly the fields, with the row shapes, the layout names."""
    for name, arr in out.items():
        if name not in schema:
            raise ValueError(f"{path}: no dataset results/{name} for this analysis")
        if list(arr.shape[1:]) != list(schema[name]):
            raise ValueError(
                f"{path}: results/{name} has rows {tuple(schema[name])}, got {arr.shape[1:]}"
            )


def _check_atlas_file(path: str, f: h5py.File, resume: bool = False) -> None:
    if f.attrs.get("format") != FORMAT:
        raise ValueError(f"{path}: not a rotorjax atlas (no format = {FORMAT!r} attribute)")
    version = int(f.attrs.get("format_version", -1))
    if version not in READABLE_VERSIONS:
        raise ValueError(
            f"{path}: atlas format version {version}, this rotorjax reads "
            f"{', '.join(map(str, READABLE_VERSIONS))}"
        )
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


def _open_h5(path: str) -> h5py.File:
    """The atlas (or sweep) at ``path``: the finished file, or the in-memory view of an
    unfinished run's pieces."""
    from .sweeps import assemble_sweep

    return open_result(path, {FORMAT: _assemble, "rotorjax-sweep": assemble_sweep})


# ---------------------------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------------------------


class AtlasReport(eqx.Module):
    """What :func:`run_atlas` did: ``path``, ``num_lanes``, ``computed`` (lanes this call),
    ``num_chunks``, ``chunk_size``, ``seconds`` and whether the file is ``complete``."""

    path: str = eqx.field(static=True)
    num_lanes: int = eqx.field(static=True)
    computed: int = eqx.field(static=True)
    num_chunks: int = eqx.field(static=True)
    chunk_size: int = eqx.field(static=True)
    seconds: float = eqx.field(static=True)
    complete: bool = eqx.field(static=True)


class _Progress:
    """A tqdm bar on a terminal, one line per chunk otherwise, nothing when quiet."""

    def __init__(self, total: int, initial: int, num_chunks: int, quiet: bool, stream=None):
        self.stream = sys.stderr if stream is None else stream
        self.total, self.done, self.num_chunks = total, initial, num_chunks
        self.initial, self.t0, self.quiet = initial, time.perf_counter(), quiet
        self.chunks = 0
        self.bar = None
        if not quiet and getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm

            self.bar = tqdm(
                total=total, initial=initial, unit="rotor", file=self.stream, desc="atlas"
            )

    def update(self, lanes: int, index: int) -> None:
        self.done += lanes
        self.chunks += 1
        if self.quiet:
            return
        if self.bar is not None:
            self.bar.update(lanes)
            return
        elapsed = time.perf_counter() - self.t0
        rate = (self.done - self.initial) / elapsed if elapsed > 0 else float("nan")
        left = self.total - self.done
        eta = time.strftime("%H:%M:%S", time.gmtime(left / rate)) if rate > 0 else "?"
        print(
            f"atlas: chunk {index + 1}/{self.num_chunks} committed, "
            f"{self.done}/{self.total} rotors, {rate:.3g} rotors/s, ETA {eta}",
            file=self.stream,
            flush=True,
        )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _local_runner(spec, chunk_size, analyse_fn, devices):
    """Yield ``(index, results)`` as chunks finish, one worker thread per device."""
    import jax

    def task(item):
        index, (start, stop), device = item
        if device is None:
            return index, compute_chunk(spec, start, stop, chunk_size, analyse_fn)
        with jax.default_device(device):
            return index, compute_chunk(spec, start, stop, chunk_size, analyse_fn)

    def run(todo):
        if len(devices) <= 1:
            for index, bounds in todo:
                yield task((index, bounds, None))
            return
        with ThreadPoolExecutor(max_workers=len(devices)) as pool:
            queue = list(todo)
            running = set()
            slot = 0
            try:
                while queue or running:
                    while queue and len(running) < len(devices):
                        index, bounds = queue.pop(0)
                        device = devices[slot % len(devices)]
                        slot += 1
                        running.add(pool.submit(task, (index, bounds, device)))
                    finished, running = wait(running, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        yield fut.result()
            finally:
                for fut in running:
                    fut.cancel()

    return run


def _dask_task(spec_json: str, start: int, stop: int, chunk_size: int, analyse_fn=None):
    """One chunk on a Dask worker (the worker needs ``JAX_ENABLE_X64=1`` in its environment)."""
    from .._engine import require_x64

    try:
        require_x64()
    except RuntimeError as err:
        raise RuntimeError(f"dask worker: {err}; start the workers with JAX_ENABLE_X64=1") from None
    spec = parse_spec(json.loads(spec_json))
    return compute_chunk(spec, start, stop, chunk_size, analyse_fn)


def _dask_runner(spec, chunk_size, analyse_fn, scheduler):
    def run(todo):
        from distributed import Client, LocalCluster, as_completed

        cluster = None
        if scheduler == "local":
            cluster = LocalCluster(
                n_workers=min(max(len(todo), 1), os.cpu_count() or 1),
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                env={"JAX_ENABLE_X64": "1"},
            )
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as err:
                raise ValueError(f"scheduler {scheduler}: cannot connect ({err})") from None
        try:
            spec_json = json.dumps(spec.to_dict())
            futures = {}
            for index, (start, stop) in todo:
                fut = client.submit(
                    _dask_task, spec_json, start, stop, chunk_size, analyse_fn, pure=False
                )
                futures[fut] = index
            for fut in as_completed(list(futures)):
                yield futures[fut], fut.result()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    return run


def _check_dask(scheduler: str) -> None:
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ValueError(
            f"scheduler {scheduler}: Dask is not installed (pip install 'rotorjax[dask]')"
        ) from None


def run_atlas(
    spec: AtlasSpec | dict | str,
    out: str,
    *,
    resume: bool = False,
    force: bool = False,
    chunk_size: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
    stream=None,
    analyse_fn: Callable | None = None,
    devices=None,
) -> AtlasReport:
    """run_atlas(spec, out, *, resume=False, force=False, chunk_size=None, scheduler=None,
    quiet=False, stream=None, analyse_fn=None, devices=None) -> AtlasReport

    Compute an atlas into the HDF5 file ``out``.

    - ``spec``: an :class:`AtlasSpec`, a dict or the path of a TOML file;
    - ``resume``: finish an unfinished file (its stored spec must equal ``spec``); a finished
      one is left as it is; ``force``: overwrite whatever is there. Without either, an
      existing ``out`` is refused (``FileExistsError``);
    - ``chunk_size``: lanes per chunk (default :func:`auto_chunk_size`; on resume the file's);
    - ``scheduler``: ``None`` (this process, one thread per local JAX device), ``"local"``
      (a Dask ``LocalCluster`` of worker processes) or a Dask scheduler address
      ``"tcp://host:port"``; the results come back here and this process writes the file;
    - ``quiet``: no progress output (else a tqdm bar on a terminal, one line per chunk
      otherwise, on ``stream``, default stderr);
    - ``analyse_fn``: the analysis (default ``rotorjax.analyse``); ``devices``: the JAX
      devices used by the local runner (default all local devices).

    The atlas of section 5 / Fig. 4 of the seed paper. The file schema is in the module
    docstring.
    """
    import jax

    from .._engine import require_x64

    require_x64()
    source = ""
    spec_path = None
    if isinstance(spec, str | os.PathLike):
        spec_path = check_input_file(spec, "spec file")
        spec = load_spec(spec_path)
        with open(spec_path, encoding="utf-8", errors="replace") as fh:
            source = fh.read()
    elif isinstance(spec, dict):
        spec = parse_spec(spec)
    if not isinstance(spec, AtlasSpec):
        raise ValueError(f"spec must be an AtlasSpec, a dict or a TOML path, got {spec!r}")
    out = check_output(out, inputs=[spec_path] if spec_path else [])
    check_budget(spec, out)
    if chunk_size is not None and not (
        isinstance(chunk_size, int) and not isinstance(chunk_size, bool) and chunk_size > 0
    ):
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    if scheduler is not None:
        _check_dask(scheduler)
    devices = list(jax.local_devices()) if devices is None else list(devices)
    with WriterLock(out):
        return _run_locked(
            spec, out, source, resume, force, chunk_size, scheduler, quiet, stream,
            analyse_fn, devices,
        )  # fmt: skip


def _run_locked(
    spec, out, source, resume, force, chunk_size, scheduler, quiet, stream, analyse_fn, devices
) -> AtlasReport:
    """:func:`run_atlas` once the output is locked: decide what is left to do, compute it
    chunk by chunk into the pieces, assemble the file."""
    canonical = spec.to_dict()
    store = PieceStore(out)
    done = None
    if store.leftover():
        store.discard()
    if store.started:  # an unfinished run (or the left-over of a finished one's clean-up)
        if force:
            store.discard()
        elif resume:
            with store.layout() as f:
                stored_spec = json.loads(f.attrs["spec"])
                stored = int(f.attrs["chunk_size"])
                nc = int(f.attrs["num_chunks"])
            diff = spec_difference(stored_spec, json.loads(json.dumps(canonical)))
            if diff:
                raise ValueError(
                    f"{out}: the unfinished run was started from another spec ({diff}); "
                    "start again with force=True, or write another file"
                )
            if chunk_size is not None and chunk_size != stored:
                raise ValueError(
                    f"chunk_size: the run was started with chunk size {stored}, got "
                    f"{chunk_size} (leave it out to resume)"
                )
            chunk_size = stored
            done = store.done(nc)
        else:
            k = store.count()
            raise FileExistsError(
                f"{out}: an unfinished run of this atlas exists ({store.dir}, {k} chunks "
                "committed); finish it with resume=True or start again with force=True"
            )
    if done is None and os.path.exists(out):
        if resume:
            with _open_h5(out) as f:
                _check_atlas_file(out, f)
                finished = bool(f.attrs["complete"])
                stored_spec = json.loads(f.attrs["spec"])
            diff = spec_difference(stored_spec, json.loads(json.dumps(canonical)))
            if diff:
                raise ValueError(
                    f"{out}: the stored spec differs from this one ({diff}); "
                    "start again with force=True, or write another file"
                )
            if not finished:
                raise ValueError(
                    f"{out}: an unfinished atlas written in place by an older rotorjax; "
                    "it can be read but not resumed (start again with force=True)"
                )
            with _open_h5(out) as f:
                n, cs = int(f.attrs["num_lanes"]), int(f.attrs["chunk_size"])
                nc = int(f.attrs["num_chunks"])
            if chunk_size is not None and chunk_size != cs:
                raise ValueError(
                    f"chunk_size: the file was made with chunk size {cs}, got {chunk_size} "
                    "(leave it out to resume)"
                )
            return AtlasReport(
                path=out, num_lanes=n, computed=0, num_chunks=nc, chunk_size=cs,
                seconds=0.0, complete=True,
            )  # fmt: skip
        if not force:
            with _open_h5(out) as f:
                finished = bool(f.attrs.get("complete", False))
            what = "a finished atlas" if finished else "an unfinished atlas"
            raise FileExistsError(
                f"{out}: {what} exists; finish it with resume=True or overwrite it with force=True"
            )
        # --force: the previous file stays until the new one is complete (the final rename)
    if chunk_size is None:
        chunk_size = auto_chunk_size(spec, 1 if scheduler else len(devices))
    chunk_size = min(chunk_size, spec.num_lanes)
    bounds = chunk_bounds(spec.num_lanes, chunk_size)
    if done is None:
        done = np.zeros(len(bounds), bool)
    todo = [(i, b) for i, b in enumerate(bounds) if not done[i]]
    initial = sum(b[1] - b[0] for i, b in enumerate(bounds) if done[i])
    if scheduler is None:
        runner = _local_runner(spec, chunk_size, analyse_fn, devices)
    else:
        runner = _dask_runner(spec, chunk_size, analyse_fn, scheduler)
    t0 = time.perf_counter()
    progress = _Progress(spec.num_lanes, initial, len(bounds), quiet, stream)
    computed = 0
    schema = None
    if store.started:
        with store.layout() as f:
            schema = json.loads(f.attrs["result_fields"])
    try:
        for index, result in runner(todo):
            start, stop = bounds[index]
            if schema is None:
                store.start(_layout_writer(spec, chunk_size, result, source))
                schema = {name: list(arr.shape[1:]) for name, arr in result.items()}
            _check_chunk(out, schema, result)
            store.commit(index, result)
            done[index] = True
            computed += stop - start
            progress.update(stop - start, index)
    finally:
        progress.close()
    complete = bool(np.all(done))
    if complete:
        store.finish(_assemble)
    return AtlasReport(
        path=out,
        num_lanes=spec.num_lanes,
        computed=computed,
        num_chunks=len(bounds),
        chunk_size=chunk_size,
        seconds=time.perf_counter() - t0,
        complete=complete,
    )


# ---------------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------------


def _decode(values) -> list[str]:
    return [v.decode() if isinstance(v, bytes) else str(v) for v in values]


def open_atlas(path: str):
    """open_atlas(path) -> xarray.Dataset

    Read an atlas file. The dimensions are the grid axes then ``ic`` (a zipped axis is one
    dimension, labelled ``"he=0.05,hi=0"``, with one coordinate per member); every per-lane
    result is a variable over them (``lyapunov`` adds ``exponent``, ``section`` adds
    ``point, state``); ``motion_label`` holds the motion names (e.g. ``"period 2"``); the
    dimensionless parameters ``r, he, hi, B0, B1, mu`` (and a physical grid's ``L, d, ...``)
    are variables or coordinates. Rotors of chunks not yet computed are NaN / motion 0
    (``"not computed"``); ``ds.attrs["complete"]`` and ``ds.attrs["chunks_done"]`` tell the
    progress. Select by value, e.g. ``ds.sel(B0=0.045, B1=0.18, method="nearest")``.

    A bifurcation-sweep file (:func:`rotorjax.run_sweep`) opens the same way, with the swept
    parameter, ``direction`` and ``ic`` among its dimensions.

    A file that is not an atlas, is damaged or has another format version raises a
    ``ValueError`` naming the file and the problem.
    """
    import xarray as xr

    with _open_h5(path) as f:
        is_sweep = f.attrs.get("format") == "rotorjax-sweep"
    if is_sweep:  # bifurcation sweeps share the reader (dims: the swept parameter, ic, ...)
        from .sweeps import open_sweep

        return open_sweep(path)
    with _open_h5(path) as f:
        _check_atlas_file(path, f)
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
            if name not in _FIELD:
                continue
            dtype, fill, tail = _FIELD[name]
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
            cache[key] = _label(c, p)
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
    """atlas_info(path) -> dict

    A summary of an atlas file: title, model, dims and shape, progress (chunks and rotors
    done, ``complete``), counts per motion kind over the rotors computed, environment.
    """
    ds = open_atlas(path)
    n = int(np.prod([ds.sizes[d] for d in ds["motion"].dims]))
    store = PieceStore(path)
    running = (
        store.count() if (store.started and os.path.exists(path) and not store.leftover()) else None
    )
    cs, nc = int(ds.attrs["chunk_size"]), int(ds.attrs["num_chunks"])
    with _open_h5(path) as f:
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
        from .._analysis import INCONSISTENT, Flag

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
