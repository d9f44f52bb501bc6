"""Where an atlas's chunks run: this process (one thread per local JAX device) or a Dask
cluster, and the progress shown while they do.

A runner is a function ``run(todo)`` that takes ``[(index, (start, stop)), ...]`` and yields
``(index, results)`` in the order chunks finish; the caller commits each as it comes. Results
always come back to the calling process, which alone writes the file.
"""

from __future__ import annotations

import json
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

import jax

from ..._engine import require_x64
from ..._specs import parse_spec
from .lanes import compute_chunk


class Progress:
    """A tqdm bar on a terminal, one line per chunk otherwise, nothing when quiet."""

    def __init__(self, total: int, initial: int, num_chunks: int, quiet: bool, stream=None):
        self.stream = sys.stderr if stream is None else stream
        self.total, self.done, self.num_chunks = total, initial, num_chunks
        self.initial, self.t0, self.quiet = initial, time.perf_counter(), quiet
        self.chunks = 0
        self.bar = None
        if not quiet and getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm  # optional: only on a terminal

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


def local_runner(spec, chunk_size, analyse_fn, devices):
    """Yield ``(index, results)`` as chunks finish, one worker thread per device."""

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
    try:
        require_x64()
    except RuntimeError as err:
        raise RuntimeError(f"dask worker: {err}; start the workers with JAX_ENABLE_X64=1") from None
    spec = parse_spec(json.loads(spec_json))
    return compute_chunk(spec, start, stop, chunk_size, analyse_fn)


def dask_runner(spec, chunk_size, analyse_fn, scheduler):
    """Yield ``(index, results)`` as chunks finish on a Dask cluster: a ``LocalCluster`` of
    worker processes (``scheduler="local"``) or the scheduler at ``"tcp://host:port"``."""

    def run(todo):
        from distributed import Client, LocalCluster, as_completed  # optional: pip install dask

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


def check_dask(scheduler: str) -> None:
    """Refuse a Dask scheduler when Dask is not installed, before any work."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ValueError(
            f"scheduler {scheduler}: Dask is not installed (pip install 'rotorjax[dask]')"
        ) from None
