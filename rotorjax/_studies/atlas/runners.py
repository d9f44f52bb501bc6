"""Where an atlas's chunks run: this process (one thread per local JAX device) or a Dask
cluster, and the progress shown while they do.

A runner is a function ``run(todo)`` that takes ``[(index, (start, stop)), ...]`` and yields
``(index, results)`` in the order chunks finish; the caller commits each as it comes. Results
always come back to the calling process, which alone writes the file.
"""

from __future__ import annotations

import hashlib
import json
import os
from concurrent.futures import FIRST_COMPLETED, CancelledError, ThreadPoolExecutor, wait
from contextlib import nullcontext
from typing import NamedTuple

import jax

from ..._engine import require_x64, share_targets
from ..._io import Progress
from ..._setup import setup_jax
from ..._specs import ClusterSpec, parse_spec
from ..._version import __version__
from .cluster import make_cluster
from .lanes import chunk_bounds, compute_chunk


class ChunkProgress:
    """The progress of an atlas run (:class:`rotorjax._io.Progress`, in rotors): a tqdm bar
    on a terminal, one line per committed chunk otherwise, nothing when quiet. Chunks run
    ``at_once`` at a time and are committed as they finish, in any order, so each line says
    which chunk it was, how many are done and how many run at once."""

    def __init__(self, total: int, initial: int, num_chunks: int, quiet: bool, stream, at_once):
        self.num_chunks, self.at_once = num_chunks, at_once
        self.progress = Progress(
            "atlas", total, "rotor", quiet=quiet, stream=stream, initial=initial, every=True
        )

    def update(self, lanes: int, index: int, done_chunks: int) -> None:
        """Chunk ``index`` (of ``lanes`` rotors) was committed; ``done_chunks`` are done now,
        those of earlier runs included."""
        if self.at_once is None:
            when = "; chunks run on the cluster, in any order"
        elif self.at_once > 1:
            when = f"; chunks run {self.at_once} at a time, in any order"
        else:
            when = ""  # one at a time: in order
        self.progress.update(
            lanes,
            f"chunk {index + 1}/{self.num_chunks} committed ({done_chunks} of "
            f"{self.num_chunks} done{when})",
        )

    def close(self) -> None:
        self.progress.close()


def splits_chunks(num_chunks: int, num_devices: int) -> bool:
    """Whether the local runner splits every chunk of an atlas of ``num_chunks`` chunks over
    its ``num_devices`` devices (fewer chunks than devices), rather than running each whole
    on one worker. A property of the atlas, not of the chunks left to compute: a resume
    with one chunk left runs it as the others ran, through the same compiled program."""
    return num_chunks < num_devices


#: Chunks in flight at least in the local runner: while one is analysed and committed, the
#: next one integrates (JAX releases the interpreter while it computes).
IN_FLIGHT = 2


def _schedule(pool, todo, task, targets, width):
    """Run ``task((index, bounds, device))`` for the chunks of ``todo`` on ``pool``, at most
    ``width`` at once, yielding each result as it finishes. After a failure no new chunk
    starts; those in flight finish and are yielded, then the first failure is raised."""
    queue = list(todo)
    running = set()
    failed = None  # the first chunk that raised
    slot = 0
    while running or (queue and failed is None):
        while queue and failed is None and len(running) < width:
            index, bounds = queue.pop(0)
            device = targets[slot % len(targets)] if len(targets) > 1 else None
            slot += 1
            running.add(pool.submit(task, (index, bounds, device)))
        finished, running = wait(running, return_when=FIRST_COMPLETED)
        for fut in finished:
            if fut.exception() is None:
                yield fut.result()
            elif failed is None:
                failed = fut
    if failed is not None:
        failed.result()


def local_runner(spec, chunk_size, analyse_fn, devices):
    """Yield ``(index, results)`` as chunks finish: one worker thread per device, and at
    least :data:`IN_FLIGHT`, so that the analysis and the commit of a chunk overlap the
    integration of the next.

    With at least as many chunks in the atlas as devices, each chunk runs whole on one
    worker (its lanes are not split again over the devices: a wider batch a call, fewer
    threads than cores never); with fewer, each chunk is split over all of them
    (:func:`splits_chunks`: decided from the atlas's chunks, not from those left in
    ``todo``, so that a resume compiles nothing new). On the CPU every worker uses
    the first device (:func:`rotorjax._engine.devices.share_targets`): one compiled program
    for all.

    When a chunk fails, no new chunk starts; those in flight finish and are committed, then
    the first failure is raised (``resume=True`` computes the rest). When the run is
    interrupted (``KeyboardInterrupt``) the chunks in flight are not waited for: it stops at
    once, keeping what was committed.
    """
    # no placement where a worker runs on the default device anyway (every CPU worker): a
    # call placed with ``jax.default_device`` is another entry of JAX's compilation cache
    # than the same call unplaced (a zoom, a rerun on one device, the library's own calls)
    default = jax.devices()[0] if devices else None
    targets = [None if t == default else t for t in share_targets(devices)]
    width = max(len(devices), IN_FLIGHT)
    num_chunks = len(chunk_bounds(spec.num_lanes, chunk_size))

    def run(todo):
        todo = list(todo)
        split = None if splits_chunks(num_chunks, len(devices)) else 1

        def task(item):
            index, (start, stop), device = item
            place = nullcontext() if device is None else jax.default_device(device)
            with place:
                return index, compute_chunk(spec, start, stop, chunk_size, analyse_fn, split)

        pool = ThreadPoolExecutor(max_workers=width)
        drained = False  # whether every chunk started has finished
        try:
            yield from _schedule(pool, todo, task, targets, width)
            drained = True
        except Exception:  # a chunk failed: _schedule waited for the others
            drained = True
            raise
        finally:
            # interrupted (Ctrl-C), or the caller stopped reading: the chunks in flight are
            # not waited for (nothing would commit them); those queued never start
            pool.shutdown(wait=drained, cancel_futures=True)

    return run


class ClusterError(RuntimeError):
    """A Dask cluster could not run an atlas: a worker that cannot run rotorjax (package
    missing or of another version), a chunk whose task failed or whose workers kept dying, a
    scheduler that went away. The message is one line naming the worker (or scheduler) and
    the cause; the chunks committed before it stay, and ``resume=True`` finishes the run."""


class WorkerSetup(NamedTuple):
    """What a task sets up on its worker before computing (so plain ``dask worker``
    processes run rotorjax): the client's rotorjax version (a worker's must match), the JAX
    CPU devices per worker process and the compilation cache (``""``: the worker's
    ``$ROTORJAX_CACHE`` or ``~/.cache/rotorjax/jax``; ``"0"``: off)."""

    version: str
    devices: int = 1
    cache: str = ""


_PREPARED: list = []  # the setup this worker process made (once per process)


def prepare_worker(setup: WorkerSetup) -> None:
    """Set float64, the device count and the compilation cache in this (worker) process,
    once (:func:`rotorjax.setup_jax`); a rotorjax of another version than the client's is
    refused."""
    if __version__ != setup.version:
        raise RuntimeError(f"rotorjax {__version__} here, the client runs {setup.version}")
    if not _PREPARED:
        setup_jax(devices=setup.devices, cache=setup.cache or None)
        _PREPARED.append(setup)
    require_x64()


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):  # not inside a Dask worker
        return "(not a dask worker)"


def _dask_task(spec_json, start, stop, chunk_size, analyse_fn, setup: WorkerSetup):
    """One chunk on a Dask worker: a pure function of its arguments (a retried task, after
    its worker died, gives the same bits)."""
    try:
        prepare_worker(setup)
    except Exception as err:  # reported as one line naming the worker
        raise ClusterError(f"dask worker {_worker_name()}: cannot run rotorjax ({err})") from None
    spec = parse_spec(json.loads(spec_json))
    return compute_chunk(spec, start, stop, chunk_size, analyse_fn)


def _probe(version: str):
    """A function run on every worker before any task (``Client.run``): ``None``, or why
    the worker cannot run rotorjax. Defined inside a function, so Dask ships its code by
    value: it runs on a worker without rotorjax too."""

    def probe():
        try:
            import rotorjax
        except Exception as err:  # any failure to import is the answer
            return f"import rotorjax failed: {type(err).__name__}: {err}"
        found = getattr(rotorjax, "__version__", "?")
        if found != version:
            return f"rotorjax {found} on the worker, the client runs {version}"
        return None

    return probe


def check_workers(client) -> None:
    """Refuse, before any task, a cluster with a worker that cannot run rotorjax (one line
    naming the worker and the cause). Workers that join later are checked by their tasks."""
    answers = client.run(_probe(__version__))
    for address, problem in sorted(answers.items()):
        if problem:
            raise ClusterError(f"dask worker {address}: cannot run rotorjax ({problem})")


def _task_key(spec_json: str, chunk_size: int, analyse_fn, index: int, bounds) -> str:
    """A key naming a chunk's task by everything it depends on: the same chunk submitted
    again (a resumed client, a second client) is the same task."""
    fn = "" if analyse_fn is None else getattr(analyse_fn, "__qualname__", repr(analyse_fn))
    fn = f"{getattr(analyse_fn, '__module__', '')}.{fn}"
    text = json.dumps([spec_json, chunk_size, fn, list(bounds), __version__])
    return f"rotorjax-chunk-{hashlib.sha256(text.encode()).hexdigest()[:16]}-{index}"


def _connect(scheduler: str | None, cluster_spec: ClusterSpec | None, tasks: int):
    """The client (and the cluster this process started, or ``None``)."""
    from distributed import Client  # optional: pip install dask

    if scheduler is not None and scheduler != "local":
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as err:
            raise ValueError(f"scheduler {scheduler}: cannot connect ({err})") from None
    if cluster_spec is None:  # "local": one single-threaded worker process per core
        cluster_spec = ClusterSpec(kind="local", jobs=min(max(tasks, 1), os.cpu_count() or 1))
    if cluster_spec.adaptive is None and cluster_spec.jobs == 0:
        raise ValueError("cluster.jobs: 0 jobs would compute nothing (give jobs >= 1)")
    cluster = make_cluster(cluster_spec)
    try:
        return Client(cluster, timeout="30s"), cluster
    except BaseException:
        cluster.close()
        raise


def _result(fut, index: int, where: str):
    """A finished task's result, or a :class:`ClusterError` in one line."""
    from distributed import KilledWorker

    try:
        return fut.result()
    except ClusterError:
        raise
    except CancelledError:
        raise ClusterError(
            f"scheduler {where}: the connection was lost (chunk {index} not computed); "
            "the chunks committed so far are kept: finish the run with resume=True"
        ) from None
    except KilledWorker as err:
        raise ClusterError(f"chunk {index}: its workers kept dying ({err})") from None
    except Exception as err:  # a task's failure, reported in one line
        raise ClusterError(
            f"chunk {index} failed on the cluster ({type(err).__name__}: {err})"
        ) from err


def _drain(client, futures: dict, where: str):
    """After a chunk failed: cancel the tasks not started yet and yield ``(index, results)``
    of those that finish (already finished or being computed), so that no computed chunk is
    lost; failures among them are dropped (the first one is raised). With the scheduler
    gone, nothing is left to wait for."""
    from distributed import as_completed

    busy = set()
    if client.status == "running":
        try:
            busy = {key for keys in client.processing().values() for key in keys}
        except Exception:  # the scheduler went away meanwhile: nothing is computing
            busy = set()
    keep = [f for f in futures if f.status == "finished" or f.key in busy]
    for fut in set(futures) - set(keep):
        fut.cancel()
    for fut in as_completed(keep):
        try:
            result = _result(fut, futures[fut], where)
        except ClusterError:
            continue
        fut.release()
        yield futures[fut], result


def dask_runner(spec, chunk_size, analyse_fn, scheduler, cluster_spec=None):
    """Yield ``(index, results)`` as chunks finish on a Dask cluster: one built from a
    ``[cluster]`` table (``cluster_spec``), a ``LocalCluster`` of worker processes
    (``scheduler="local"``) or the scheduler at ``"tcp://host:port"``.

    Each chunk is a pure task with a key of its own (:func:`_task_key`): Dask reruns the
    task of a worker that died, and a client that resubmits gets the same task. When a
    chunk fails, the tasks not started yet are cancelled, those being computed finish and
    are committed (:func:`_drain`), then the failure is raised."""

    def run(todo):
        from distributed import as_completed

        client, cluster = _connect(scheduler, cluster_spec, len(todo))
        where = scheduler if scheduler not in (None, "local") else client.scheduler.address
        setup = WorkerSetup(
            __version__,
            cluster_spec.devices if cluster_spec else 1,
            cluster_spec.cache if cluster_spec else "",
        )
        try:
            check_workers(client)
            spec_json = json.dumps(spec.to_dict())
            futures = {}
            for index, bounds in todo:
                key = _task_key(spec_json, chunk_size, analyse_fn, index, bounds)
                fut = client.submit(
                    _dask_task, spec_json, *bounds, chunk_size, analyse_fn, setup, key=key
                )
                futures[fut] = index
            failed = None
            for fut in as_completed(list(futures)):
                index = futures.pop(fut)
                try:
                    result = _result(fut, index, where)
                except ClusterError as err:
                    failed = err
                    break
                fut.release()  # the cluster keeps no result the file has
                yield index, result
            if failed is not None:
                yield from _drain(client, futures, where)
                raise failed
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    return run


def check_dask(scheduler: str) -> None:
    """Refuse a Dask scheduler when Dask is not installed, before any work."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ValueError(
            f"scheduler {scheduler}: Dask is not installed (pip install 'rotorjax[dask]')"
        ) from None
