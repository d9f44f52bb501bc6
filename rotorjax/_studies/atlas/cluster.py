"""Dask clusters from a ``[cluster]`` table: a batch queue (dask-jobqueue) or a local one.

One code path builds both: the cluster object is made empty, then sized the same way,
``scale(jobs * processes)`` workers or ``adapt(minimum=..., maximum=...)`` (in workers,
``processes`` per job). A local cluster is a ``LocalCluster`` whose "job" is ``processes``
worker processes of ``cores / processes`` threads each, so a spec tried on one machine runs
unchanged (but ``kind``) on a queue.
"""

from __future__ import annotations

from ..._specs import ClusterSpec

#: ``kind`` -> the dask-jobqueue class.
JOBQUEUE_CLASSES = {
    "slurm": "SLURMCluster",
    "pbs": "PBSCluster",
    "sge": "SGECluster",
    "lsf": "LSFCluster",
}


def jobqueue_options(spec: ClusterSpec) -> dict:
    """The keyword arguments of the dask-jobqueue class for ``spec`` (a batch queue)."""
    kw: dict = {
        "cores": spec.cores,
        "processes": spec.processes,
        "memory": spec.memory,
        "walltime": spec.walltime,
        "name": "rotorjax",
        "job_name": "rotorjax-atlas",
        "job_extra_directives": list(spec.job_directives),
        "job_script_prologue": list(spec.prologue),
    }
    if spec.kind == "lsf":  # LSF's walltime is HH:MM
        kw["walltime"] = ":".join(spec.walltime.split(":")[:2])
    for key in ("queue", "account", "python", "interface", "local_directory"):
        value = getattr(spec, key)
        if value:
            kw[key] = value
    return kw


def _empty_cluster(spec: ClusterSpec):
    """The cluster object of ``spec`` with no workers yet."""
    if spec.kind == "local":
        from distributed import LocalCluster

        kw = {}
        if spec.memory:
            kw["memory_limit"] = _per_worker(spec.memory, spec.processes)
        if spec.local_directory:
            kw["local_directory"] = spec.local_directory
        return LocalCluster(
            n_workers=0,
            threads_per_worker=max(1, spec.cores // spec.processes),
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            **kw,
        )
    try:
        import dask_jobqueue
    except ImportError:
        raise ValueError(
            f"cluster.kind: {spec.kind!r} needs dask-jobqueue (pip install 'rotorjax[dask]')"
        ) from None
    return getattr(dask_jobqueue, JOBQUEUE_CLASSES[spec.kind])(**jobqueue_options(spec))


def _per_worker(memory: str, processes: int) -> str:
    """A job's memory shared among its worker processes (``"16GB"``, 2 -> ``"8000MB"``)."""
    from dask.utils import parse_bytes

    return f"{parse_bytes(memory) // processes // 10**6}MB"


def make_cluster(spec: ClusterSpec):
    """Build and size the Dask cluster of a ``[cluster]`` table.

    **Arguments:**

    - `spec`: a :class:`~rotorjax._specs.ClusterSpec` (:func:`rotorjax._specs.parse_cluster`).

    **Returns:**

    The cluster (a ``distributed.LocalCluster`` or a dask-jobqueue cluster), scaled to
    ``jobs`` jobs or adaptive between ``adaptive`` jobs; the caller closes it.

    **Raises:**

    ``ValueError`` when a batch-queue kind is asked for without dask-jobqueue installed.
    """
    cluster = _empty_cluster(spec)
    try:
        if spec.adaptive is not None:
            lo, hi = spec.adaptive
            cluster.adapt(minimum=lo * spec.processes, maximum=hi * spec.processes)
        else:
            cluster.scale(spec.workers)
    except BaseException:
        cluster.close()
        raise
    return cluster
