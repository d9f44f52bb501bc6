"""The ``[cluster]`` table: where an atlas's chunks run when they run on a Dask cluster.

A spec file may carry a ``[cluster]`` table (or a separate TOML file holds one) describing a
batch-queue cluster (dask-jobqueue: SLURM, PBS, SGE, LSF) or a local one; it is not part of
the atlas's identity (a run may be resumed on another cluster). Keys::

    [cluster]
    kind = "slurm"            # "local", "slurm", "pbs", "sge" or "lsf"
    cores = 8                 # cores per job (threads of its workers, all together)
    processes = 1             # Dask worker processes per job (cores are shared among them)
    memory = "16GB"           # memory per job
    walltime = "02:00:00"     # per job (batch queues only)
    jobs = 4                  # a fixed number of jobs (0: none, e.g. for job_script()), or:
    adaptive = { minimum = 0, maximum = 20 }   # jobs started and stopped with the work
    queue = "compute"         # optional: partition / queue, account, extra directives,
    account = "proj42"        #   the lines run before the worker (module load ...), the
    job_directives = ["--gres=gpu:1"]           #   python of the nodes, network interface,
    prologue = ["module load python/3.12"]      #   the workers' scratch directory
    python = "/opt/venv/bin/python"
    interface = "ib0"
    local_directory = "/scratch/$USER"
    devices = 1               # JAX CPU devices each worker process exposes
    cache = "~/.cache/rotorjax/jax"             # JAX compilation cache on the workers ("0": off)
"""

from __future__ import annotations

import re

import equinox as eqx

from .spec import check_integer, check_table, reject_unknown, spec_error

#: The kinds of cluster a ``[cluster]`` table builds.
CLUSTER_KINDS = ("local", "slurm", "pbs", "sge", "lsf")
CLUSTER_KEYS = (
    "kind", "cores", "processes", "memory", "walltime", "jobs", "adaptive", "queue",
    "account", "job_directives", "prologue", "python", "interface", "local_directory",
    "devices", "cache",
)  # fmt: skip
_MEMORY = re.compile(r"^\s*\d+(\.\d+)?\s*([kKMGTP]i?B|B)\s*$")
_WALLTIME = re.compile(r"^(\d+-)?\d{1,3}:\d{2}(:\d{2})?$")


class ClusterSpec(eqx.Module):
    """A validated ``[cluster]`` table (:func:`parse_cluster`): the Dask cluster an atlas
    runs on. ``adaptive`` is ``None`` (a fixed ``jobs``) or ``(minimum, maximum)`` jobs."""

    kind: str = eqx.field(static=True)
    cores: int = eqx.field(static=True, default=1)
    processes: int = eqx.field(static=True, default=1)
    memory: str = eqx.field(static=True, default="")
    walltime: str = eqx.field(static=True, default="01:00:00")
    jobs: int = eqx.field(static=True, default=1)
    adaptive: tuple | None = eqx.field(static=True, default=None)
    queue: str = eqx.field(static=True, default="")
    account: str = eqx.field(static=True, default="")
    job_directives: tuple = eqx.field(static=True, default=())
    prologue: tuple = eqx.field(static=True, default=())
    python: str = eqx.field(static=True, default="")
    interface: str = eqx.field(static=True, default="")
    local_directory: str = eqx.field(static=True, default="")
    devices: int = eqx.field(static=True, default=1)
    cache: str = eqx.field(static=True, default="")

    @property
    def workers(self) -> int:
        """The worker processes of the fixed-size cluster (``jobs * processes``)."""
        return self.jobs * self.processes


def _string(where: str, value) -> str:
    if not isinstance(value, str):
        spec_error(where, f"must be a string, got {value!r}")
    return value


def _strings(where: str, value) -> tuple:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        spec_error(where, f"must be a list of strings, got {value!r}")
    return tuple(value)


def _adaptive(where: str, value) -> tuple[int, int]:
    table = check_table(where, value)
    reject_unknown(where, table, ("minimum", "maximum"))
    if "maximum" not in table:
        spec_error(f"{where}.maximum", "missing (the most jobs at once)")
    lo = check_integer(f"{where}.minimum", table.get("minimum", 0), 0)
    hi = check_integer(f"{where}.maximum", table["maximum"], max(lo, 1))
    return lo, hi


def parse_cluster(table, where: str = "cluster") -> ClusterSpec:
    """Validate a ``[cluster]`` table (the keys are in :mod:`rotorjax._specs.cluster`).

    **Arguments:**

    - `table`: the parsed TOML table.
    - `where`: its name in errors (``"cluster"``).

    **Returns:**

    A :class:`ClusterSpec`.

    **Raises:**

    ``ValueError`` naming the key: an unknown key or kind, a count out of range, a memory
    that is not ``"<number><unit>"`` (``"16GB"``), a walltime that is not ``"HH:MM:SS"``,
    ``jobs`` together with ``adaptive``, a batch queue without ``memory``.
    """
    table = check_table(where, table)
    reject_unknown(where, table, CLUSTER_KEYS)
    if "kind" not in table:
        spec_error(f"{where}.kind", f"missing (one of {', '.join(CLUSTER_KINDS)})")
    kind = table["kind"]
    if kind not in CLUSTER_KINDS:
        spec_error(f"{where}.kind", f"must be one of {', '.join(CLUSTER_KINDS)}, got {kind!r}")
    kw: dict = {"kind": kind}
    kw["cores"] = check_integer(f"{where}.cores", table.get("cores", 1), 1)
    kw["processes"] = check_integer(f"{where}.processes", table.get("processes", 1), 1)
    if kw["processes"] > kw["cores"]:
        spec_error(f"{where}.processes", f"must be at most cores ({kw['cores']})")
    if "jobs" in table and "adaptive" in table:
        spec_error(f"{where}.jobs", "give either jobs (a fixed count) or adaptive, not both")
    kw["jobs"] = check_integer(f"{where}.jobs", table.get("jobs", 1), 0)
    if "adaptive" in table:
        kw["adaptive"] = _adaptive(f"{where}.adaptive", table["adaptive"])
    if "memory" in table:
        kw["memory"] = _string(f"{where}.memory", table["memory"])
        if not _MEMORY.match(kw["memory"]):
            spec_error(f"{where}.memory", f"must be like '16GB' or '4GiB', got {kw['memory']!r}")
    elif kind != "local":
        spec_error(f"{where}.memory", f"missing (the memory of one {kind} job, e.g. '16GB')")
    if "walltime" in table:
        kw["walltime"] = _string(f"{where}.walltime", table["walltime"])
        if not _WALLTIME.match(kw["walltime"]):
            spec_error(f"{where}.walltime", f"must be HH:MM:SS, got {kw['walltime']!r}")
    for key in ("queue", "account", "python", "interface", "local_directory", "cache"):
        if key in table:
            kw[key] = _string(f"{where}.{key}", table[key])
    for key in ("job_directives", "prologue"):
        if key in table:
            kw[key] = _strings(f"{where}.{key}", table[key])
    kw["devices"] = check_integer(f"{where}.devices", table.get("devices", 1), 1)
    return ClusterSpec(**kw)


def load_cluster(path: str) -> ClusterSpec:
    """Read the ``[cluster]`` table of a TOML file (a spec, or a file of its own).

    **Arguments:**

    - `path`: the TOML file.

    **Returns:**

    A :class:`ClusterSpec` (:func:`parse_cluster`).

    **Raises:**

    ``FileNotFoundError`` for a missing file; ``ValueError`` naming the file for invalid
    TOML or a file without a ``[cluster]`` table, naming the key for an invalid one.
    """
    from .._io import load_toml

    def parse(data: dict) -> ClusterSpec:
        if "cluster" not in data:
            spec_error("cluster", "missing table")
        return parse_cluster(data["cluster"])

    return load_toml(path, parse)
