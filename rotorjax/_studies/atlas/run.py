"""Running an atlas: decide what is left to do, compute it chunk by chunk, assemble the file.

:func:`run_atlas` checks everything before any work (the spec, the output path, the budget,
the scheduler), locks the output, and then:

1. decides where the run starts (:func:`_start`): a new run, the pieces of an unfinished
   one (``resume``), a finished file left as it is, or a refusal;
2. computes the chunks not done with a runner (:mod:`.runners`), committing each as it
   finishes (:func:`_compute_chunks`);
3. assembles the final file once every chunk is done.
"""

from __future__ import annotations

import json
import os
import sys
import time
import tomllib
from collections.abc import Callable
from typing import NamedTuple

import equinox as eqx
import jax
import numpy as np

from ..._engine import require_x64
from ..._io import PieceStore, Profile, WriterLock, check_input_file, check_output, span
from ..._specs import (
    AtlasSpec,
    ClusterSpec,
    load_cluster,
    load_spec,
    parse_cluster,
    parse_spec,
    spec_difference,
)
from .file import FORMAT, assemble, check_atlas_file, check_chunk, layout_writer, open_file
from .lanes import auto_chunk_size, check_budget, chunk_bounds
from .runners import IN_FLIGHT, ChunkProgress, check_dask, dask_runner, local_runner


class AtlasReport(eqx.Module):
    """What one call of :func:`run_atlas` did.

    - ``path``: the atlas file;
    - ``num_lanes``: the rotors of the grid; ``computed``: those computed by this call;
    - ``num_chunks``, ``chunk_size``: how the lanes were cut;
    - ``seconds``: the time this call spent computing;
    - ``complete``: whether the file now holds every chunk (else ``--resume`` finishes it);
    - ``profile``: where this call's wall time went, by stage
      (:meth:`rotorjax._io.Profile.summary`; also stored in the finished file).
    """

    path: str = eqx.field(static=True)
    num_lanes: int = eqx.field(static=True)
    computed: int = eqx.field(static=True)
    num_chunks: int = eqx.field(static=True)
    chunk_size: int = eqx.field(static=True)
    seconds: float = eqx.field(static=True)
    complete: bool = eqx.field(static=True)
    profile: dict | None = eqx.field(static=True, default=None)


class _Options(NamedTuple):
    """What :func:`run_atlas` was asked for, once checked."""

    source: str
    resume: bool
    force: bool
    chunk_size: int | None
    scheduler: str | None
    quiet: bool
    stream: object
    analyse_fn: Callable | None
    devices: list
    cluster: ClusterSpec | None = None
    profile: Profile | None = None


class _Start(NamedTuple):
    """Where a run starts: its chunk size (``None``: not decided yet) and the chunks already
    committed (``None``: none), or the report of a finished file left as it is."""

    chunk_size: int | None
    done: np.ndarray | None
    finished: AtlasReport | None = None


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
    cluster: ClusterSpec | dict | str | None = None,
    started: float | None = None,
) -> AtlasReport:
    """Compute an atlas into an HDF5 file: the atlas of section 5 / Fig. 4 of the seed paper.

    Every point of the spec's grid is integrated, analysed and classified, chunk by chunk;
    each chunk is committed as it finishes, so a killed run loses at most the chunk in
    flight and ``resume`` finishes it. The file schema is in :mod:`rotorjax._studies.atlas`.

    **Arguments:**

    - `spec`: an :class:`AtlasSpec`, a dict (parsed TOML) or the path of a TOML file.
    - `out`: the HDF5 file to write.
    - `resume`: finish an unfinished run of ``out`` (its stored spec must equal ``spec``);
      a finished file is left as it is.
    - `force`: start again whatever is there (a previous ``out`` stays until the new one
      is complete).
    - `chunk_size`: lanes per chunk (default :func:`auto_chunk_size`; on resume the file's).
    - `scheduler`: ``None`` (this process, one thread per local JAX device), ``"local"``
      (a Dask ``LocalCluster`` of worker processes) or a Dask scheduler address
      ``"tcp://host:port"``; the results come back here and this process writes the file.
    - `quiet`: no progress output (else a tqdm bar on a terminal, one line per chunk
      otherwise).
    - `stream`: where progress goes (default stderr).
    - `analyse_fn`: the analysis of one chunk (default ``rotorjax.analyse``).
    - `devices`: the JAX devices of the local runner (default all local devices).
    - `cluster`: the Dask cluster to build and run on: a :class:`~rotorjax._specs.ClusterSpec`,
      a ``[cluster]`` table (dict) or the path of a TOML file holding one (a batch queue via
      dask-jobqueue, or a local cluster; see ``docs/guides/cluster.md``), or ``"spec"``:
      the spec's own ``[cluster]`` table. A spec's table is used only when asked (without
      ``cluster`` the run is local, and one line on ``stream`` says the table is ignored).
    - `started`: the ``time.time()`` the job began, for the profile's ``startup`` stage
      (default: this call; the command line gives its process's start).

    **Returns:**

    An :class:`AtlasReport`.

    **Raises:**

    - ``FileExistsError``: ``out`` (or an unfinished run of it) exists and neither
      ``resume`` nor ``force`` is given.
    - ``ValueError``: an invalid spec, output path, chunk size, scheduler or cluster
      table; a grid over the memory or disk budget; on ``resume``, a stored spec or chunk
      size that differs.
    - ``rotorjax.ClusterError``: a cluster worker that cannot run rotorjax, a failed task,
      a lost scheduler (the chunks committed stay; ``resume`` finishes the run).
    - ``rotorjax.WriterBusy``: another process is writing ``out``.
    """
    require_x64()
    with Profile(started) as profile:
        return _run_atlas(
            spec, out, resume, force, chunk_size, scheduler, quiet, stream, analyse_fn,
            devices, cluster, profile,
        )  # fmt: skip


def _run_atlas(
    spec, out, resume, force, chunk_size, scheduler, quiet, stream, analyse_fn, devices,
    cluster, profile,
) -> AtlasReport:  # fmt: skip
    """:func:`run_atlas` inside its profile."""
    source = ""
    spec_path = None
    table = None  # the spec's own [cluster] table
    if isinstance(spec, str | os.PathLike):
        spec_path = check_input_file(spec, "spec file")
        spec = load_spec(spec_path)
        with open(spec_path, encoding="utf-8", errors="replace") as fh:
            source = fh.read()
        table = tomllib.loads(source).get("cluster")
    elif isinstance(spec, dict):
        table = spec.get("cluster")
        spec = parse_spec(spec)
    if not isinstance(spec, AtlasSpec):
        raise ValueError(f"spec must be an AtlasSpec, a dict or a TOML path, got {spec!r}")
    out = check_output(out, inputs=[spec_path] if spec_path else [], fmt=FORMAT, what="atlas")
    check_budget(spec, out)
    if chunk_size is not None and not (
        isinstance(chunk_size, int) and not isinstance(chunk_size, bool) and chunk_size > 0
    ):
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    cluster = _cluster(cluster, scheduler, table, spec_path or "the spec", stream)
    if scheduler is not None or cluster is not None:
        check_dask(scheduler or f"cluster.kind {cluster.kind}")
    devices = list(jax.local_devices()) if devices is None else list(devices)
    opts = _Options(
        source, resume, force, chunk_size, scheduler, quiet, stream, analyse_fn, devices,
        cluster, profile,
    )  # fmt: skip
    with WriterLock(out):
        return _run_locked(spec, out, opts)


def _cluster(cluster, scheduler: str | None, table, source: str, stream) -> ClusterSpec | None:
    """The cluster to build: the one asked for (``"spec"``: the spec's own ``[cluster]``
    table), else none. A spec's table is used only when asked: without ``cluster``, one
    line on ``stream`` (default stderr) says it is ignored and how to use it."""
    if cluster is not None and scheduler is not None:
        raise ValueError(f"scheduler {scheduler} and a cluster table: give one of them")
    if cluster is None:
        if table is not None:
            print(
                f'{source}: its [cluster] table is ignored; run on it with cluster="spec"',
                file=stream or sys.stderr,
            )
        return None
    if isinstance(cluster, ClusterSpec):
        return cluster
    if isinstance(cluster, str) and cluster == SPEC_CLUSTER:
        if table is None:
            raise ValueError(f'cluster="spec": {source} has no [cluster] table')
        return parse_cluster(table)
    if isinstance(cluster, dict):
        return parse_cluster(cluster)
    if isinstance(cluster, str | os.PathLike):
        return load_cluster(check_input_file(cluster, "cluster file"))
    raise ValueError(f"cluster must be a ClusterSpec, a table or a TOML path, got {cluster!r}")


#: The ``cluster`` value that runs an atlas on its spec's own ``[cluster]`` table.
SPEC_CLUSTER = "spec"


def _run_locked(spec: AtlasSpec, out: str, opts: _Options) -> AtlasReport:
    """:func:`run_atlas` once the output is locked: decide what is left to do, compute it
    chunk by chunk into the pieces, assemble the file."""
    store = PieceStore(out)
    start = _start(spec, out, store, opts)
    if start.finished is not None:
        return start.finished
    chunk_size = start.chunk_size
    if chunk_size is None:
        distributed = opts.scheduler is not None or opts.cluster is not None
        chunk_size = auto_chunk_size(spec, 1 if distributed else len(opts.devices))
    chunk_size = min(chunk_size, spec.num_lanes)
    bounds = chunk_bounds(spec.num_lanes, chunk_size)
    done = np.zeros(len(bounds), bool) if start.done is None else start.done
    t0 = time.perf_counter()
    computed = _compute_chunks(spec, out, store, chunk_size, bounds, done, opts)
    complete = bool(np.all(done))
    if complete:
        with span("write"):
            store.finish(_assemble_with(opts.profile))
    return AtlasReport(
        path=out,
        num_lanes=spec.num_lanes,
        computed=computed,
        num_chunks=len(bounds),
        chunk_size=chunk_size,
        seconds=time.perf_counter() - t0,
        complete=complete,
        profile=None if opts.profile is None else opts.profile.summary(),
    )


def _assemble_with(profile: Profile | None):
    """:func:`assemble`, then the profile of this run so far stored as the ``profile``
    attribute (JSON) of the final file."""

    def write(f, store):
        assemble(f, store)
        if profile is not None:
            f.attrs["profile"] = json.dumps(profile.summary())

    return write


def _start(spec: AtlasSpec, out: str, store: PieceStore, opts: _Options) -> _Start:
    """Where the run starts, from what ``out`` and its pieces hold and what was asked."""
    canonical = json.loads(json.dumps(spec.to_dict()))
    if store.leftover():
        store.discard()
    start = _Start(opts.chunk_size, None)
    if store.started:  # an unfinished run (or the left-over of a finished one's clean-up)
        start = _from_pieces(out, store, canonical, opts)
    if start.done is None and os.path.exists(out):
        if opts.resume:
            return _Start(None, None, _finished(out, canonical, opts.chunk_size))
        if not opts.force:
            with open_file(out) as f:
                finished = bool(f.attrs.get("complete", False))
            what = "a finished atlas" if finished else "an unfinished atlas"
            raise FileExistsError(
                f"{out}: {what} exists; finish it with resume=True or overwrite it with force=True"
            )
        # --force: the previous file stays until the new one is complete (the final rename)
    return start


def _from_pieces(out: str, store: PieceStore, canonical: dict, opts: _Options) -> _Start:
    """An unfinished run's pieces: discarded (``force``), resumed (``resume``: same spec,
    same chunk size) or a refusal."""
    if opts.force:
        store.discard()
        return _Start(opts.chunk_size, None)
    if not opts.resume:
        raise FileExistsError(
            f"{out}: an unfinished run of this atlas exists ({store.dir}, {store.count()} "
            "chunks committed); finish it with resume=True or start again with force=True"
        )
    with store.layout() as f:
        stored_spec = json.loads(f.attrs["spec"])
        stored = int(f.attrs["chunk_size"])
        nc = int(f.attrs["num_chunks"])
    diff = spec_difference(stored_spec, canonical)
    if diff:
        raise ValueError(
            f"{out}: the unfinished run was started from another spec ({diff}); "
            "start again with force=True, or write another file"
        )
    if opts.chunk_size is not None and opts.chunk_size != stored:
        raise ValueError(
            f"chunk_size: the run was started with chunk size {stored}, got "
            f"{opts.chunk_size} (leave it out to resume)"
        )
    return _Start(stored, store.done(nc))


def _finished(out: str, canonical: dict, chunk_size: int | None) -> AtlasReport:
    """A resume of an existing file: a finished atlas of the same spec is left as it is."""
    with open_file(out) as f:
        check_atlas_file(out, f)
        finished = bool(f.attrs["complete"])
        stored_spec = json.loads(f.attrs["spec"])
    diff = spec_difference(stored_spec, canonical)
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
    with open_file(out) as f:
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


def _compute_chunks(spec, out, store, chunk_size, bounds, done, opts: _Options) -> int:
    """Compute the chunks not ``done`` and commit each as it finishes (the layout with the
    first); ``done`` is updated in place. Returns the number of lanes computed."""
    todo = [(i, b) for i, b in enumerate(bounds) if not done[i]]
    initial = sum(b[1] - b[0] for i, b in enumerate(bounds) if done[i])
    at_once = None  # on a cluster: as many as it has workers for
    if opts.scheduler is None and opts.cluster is None:
        runner = local_runner(spec, chunk_size, opts.analyse_fn, opts.devices)
        at_once = min(max(len(opts.devices), IN_FLIGHT), len(todo))
    else:
        runner = dask_runner(spec, chunk_size, opts.analyse_fn, opts.scheduler, opts.cluster)
    progress = ChunkProgress(spec.num_lanes, initial, len(bounds), opts.quiet, opts.stream, at_once)
    computed = 0
    schema = None
    if store.started:
        with store.layout() as f:
            schema = json.loads(f.attrs["result_fields"])
    try:
        for index, result in runner(todo):
            start, stop = bounds[index]
            with span("write"):
                if schema is None:
                    store.start(layout_writer(spec, chunk_size, result, opts.source))
                    schema = {name: list(arr.shape[1:]) for name, arr in result.items()}
                check_chunk(out, schema, result)
                store.commit(index, result)
            done[index] = True
            computed += stop - start
            progress.update(stop - start, index, int(sum(done)))
    finally:
        progress.close()
    return computed
