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

from .errors import checked, checking, report, reports_all, spec_error, stop_if_errors
from .reference import NO_DEFAULT, REQUIRED, Key, Section, SpecReference, names
from .spec import check_integer, check_table, reject_unknown

#: The kinds of cluster a ``[cluster]`` table builds.
CLUSTER_KINDS = ("local", "slurm", "pbs", "sge", "lsf")
#: The ``[cluster]`` table.
CLUSTER_TABLE = (
    Key("kind", "string", REQUIRED, f"one of {', '.join(CLUSTER_KINDS)}"),
    Key("cores", "integer", 1, "cores per job: the threads of its workers, all together"),
    Key("processes", "integer", 1, "Dask worker processes per job (at most `cores`)"),
    Key("memory", "string", NO_DEFAULT,
        "memory per job, e.g. `\"16GB\"` or `\"4GiB\"` (required for a batch queue)"),
    Key("walltime", "string", "01:00:00", "per job, `HH:MM:SS` (batch queues only)"),
    Key("jobs", "integer", 1, "a fixed number of jobs (0: none, e.g. for `job_script()`)"),
    Key("adaptive", "table", NO_DEFAULT,
        "instead of `jobs`: `{ minimum = 0, maximum = 20 }` jobs, started and stopped with "
        "the work"),
    Key("queue", "string", NO_DEFAULT, "the partition or queue"),
    Key("account", "string", NO_DEFAULT, "the account charged"),
    Key("job_directives", "list of strings", (), "extra scheduler lines, e.g. `--gres=gpu:1`"),
    Key("prologue", "list of strings", (), "shell lines run before the worker (`module load ...`)"),
    Key("python", "string", NO_DEFAULT, "the python of the nodes"),
    Key("interface", "string", NO_DEFAULT, "the network interface of the workers, e.g. `ib0`"),
    Key("local_directory", "string", NO_DEFAULT, "the workers' scratch directory"),
    Key("devices", "integer", 1, "JAX CPU devices each worker process exposes"),
    Key("cache", "string", NO_DEFAULT,
        "the workers' JAX compilation cache (default `$ROTORJAX_CACHE` or "
        "`~/.cache/rotorjax/jax`; `\"0\"`: off)"),
)  # fmt: skip
CLUSTER_KEYS = names(CLUSTER_TABLE)
#: The ``[cluster.adaptive]`` table.
ADAPTIVE_TABLE = (
    Key("minimum", "integer", 0, "the fewest jobs at once (>= 0)"),
    Key("maximum", "integer", REQUIRED, "the most jobs at once (>= minimum, >= 1)"),
)
_MEMORY = re.compile(r"^\s*(\d+(\.\d+)?)\s*([kKMGTP]i?B|B)\s*$")
#: The largest count of each key of a ``[cluster]`` table: beyond them a table is a typo,
#: not a cluster (``jobs`` bounds ``adaptive`` too).
CLUSTER_BOUNDS = {"cores": 10_000, "processes": 10_000, "jobs": 100_000, "devices": 1000}
#: The most workers (``jobs * processes``) a table may ask for.
MAX_WORKERS = 100_000
#: The most memory per job a table may ask for, in bytes (64 TiB).
MAX_MEMORY = 64 * 2**40
_UNITS = {"B": 1, "kB": 10**3, "KB": 10**3, "MB": 10**6, "GB": 10**9, "TB": 10**12,
          "PB": 10**15, "KiB": 2**10, "kiB": 2**10, "MiB": 2**20, "GiB": 2**30,
          "TiB": 2**40, "PiB": 2**50}  # fmt: skip


def _memory(where: str, value) -> str:
    """A memory like ``"16GB"``, at most :data:`MAX_MEMORY`."""
    text = _checked_string(where, value, _MEMORY, "like '16GB' or '4GiB'")
    m = _MEMORY.match(text)
    size = float(m.group(1)) * _UNITS[m.group(3)]
    if size > MAX_MEMORY:
        spec_error(where, f"must be at most 64TiB per job, got {text!r}")
    if size < 2**20:
        spec_error(where, f"must be at least 1MiB per job, got {text!r}")
    return text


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


@reports_all
def _adaptive(where: str, value) -> tuple[int, int]:
    table = check_table(where, value)
    reject_unknown(where, table, names(ADAPTIVE_TABLE))
    if "maximum" not in table:
        report(f"{where}.maximum", "missing (the most jobs at once)")
    lo = checked(
        check_integer, f"{where}.minimum", table.get("minimum", 0), 0, CLUSTER_BOUNDS["jobs"]
    )
    stop_if_errors()
    hi = check_integer(f"{where}.maximum", table["maximum"], max(lo, 1), CLUSTER_BOUNDS["jobs"])
    return lo, hi


def _checked_string(where: str, value, pattern, form: str) -> str:
    """A string of the form ``pattern`` (``form`` says it in errors)."""
    text = _string(where, value)
    if not pattern.match(text):
        spec_error(where, f"must be {form}, got {text!r}")
    return text


def _counts(table: dict, where: str, kw: dict) -> None:
    """The counts of a ``[cluster]`` table into ``kw`` (each problem reported), each within
    :data:`CLUSTER_BOUNDS`."""
    for key, lo in (("cores", 1), ("processes", 1), ("jobs", 0), ("devices", 1)):
        with checking():
            kw[key] = check_integer(f"{where}.{key}", table.get(key, 1), lo, CLUSTER_BOUNDS[key])
    if "processes" in kw and "cores" in kw and kw["processes"] > kw["cores"]:
        report(f"{where}.processes", f"must be at most cores ({kw['cores']})")
    jobs = kw.get("jobs", 1) if "adaptive" not in table else None
    if jobs is not None and "processes" in kw and jobs * kw["processes"] > MAX_WORKERS:
        report(
            f"{where}.jobs",
            f"jobs x processes must be at most {MAX_WORKERS} workers, got "
            f"{jobs} x {kw['processes']}",
        )
    if "jobs" in table and "adaptive" in table:
        report(f"{where}.jobs", "give either jobs (a fixed count) or adaptive, not both")
    if "adaptive" in table:
        kw["adaptive"] = checked(_adaptive, f"{where}.adaptive", table["adaptive"])


@reports_all
def parse_cluster(table, where: str = "cluster") -> ClusterSpec:
    """Validate a ``[cluster]`` table (the keys are in :mod:`rotorjax._specs.cluster`).

    **Arguments:**

    - `table`: the parsed TOML table.
    - `where`: its name in errors (``"cluster"``).

    **Returns:**

    A :class:`ClusterSpec`.

    **Raises:**

    A ``ValueError`` (:class:`SpecError`) listing every problem, each naming its key: an
    unknown key or kind, a count out of range, a memory that is not ``"<number><unit>"``
    (``"16GB"``), a walltime that is not ``"HH:MM:SS"``, ``jobs`` together with
    ``adaptive``, a batch queue without ``memory``.
    """
    table = check_table(where, table)
    reject_unknown(where, table, CLUSTER_KEYS)
    kind = table.get("kind")
    if "kind" not in table:
        report(f"{where}.kind", f"missing (one of {', '.join(CLUSTER_KINDS)})")
    elif kind not in CLUSTER_KINDS:
        report(f"{where}.kind", f"must be one of {', '.join(CLUSTER_KINDS)}, got {kind!r}")
    kw: dict = {"kind": kind}
    _counts(table, where, kw)
    if "memory" in table:
        kw["memory"] = checked(_memory, f"{where}.memory", table["memory"])
    elif kind in CLUSTER_KINDS and kind != "local":
        report(f"{where}.memory", f"missing (the memory of one {kind} job, e.g. '16GB')")
    if "walltime" in table:
        kw["walltime"] = checked(
            _checked_string, f"{where}.walltime", table["walltime"], _WALLTIME, "HH:MM:SS"
        )
    for key in ("queue", "account", "python", "interface", "local_directory", "cache"):
        if key in table:
            kw[key] = checked(_string, f"{where}.{key}", table[key])
    for key in ("job_directives", "prologue"):
        if key in table:
            kw[key] = checked(_strings, f"{where}.{key}", table[key])
    stop_if_errors()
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


#: The reference of the ``[cluster]`` table (docs/guides/spec-reference.md).
CLUSTER_REFERENCE = SpecReference(
    "Cluster tables",
    "rotorjax atlas run SPEC --out A.h5 --cluster FILE",
    "Where an atlas's chunks run: a batch-queue cluster (dask-jobqueue: SLURM, PBS, SGE, "
    "LSF) or a local one ([cluster guide](cluster.md)). The table is a `[cluster]` table "
    "of an atlas spec, or of a file of its own given with `--cluster`; it is not part of "
    "the atlas's identity (a run may be resumed on another cluster).",
    (
        Section("cluster", "The cluster.", CLUSTER_TABLE),
        Section("cluster.adaptive", "Jobs started and stopped with the work.", ADAPTIVE_TABLE),
    ),
)
