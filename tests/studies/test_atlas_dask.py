"""The Dask path: plain ``dask scheduler`` / ``dask worker`` processes on 127.0.0.1 (no
``JAX_ENABLE_X64`` in their environment), a worker SIGKILLed mid-run, a client killed and
resumed, a scheduler that goes away, a worker that cannot import rotorjax, and the
``[cluster]`` table (a LocalCluster through the same code path as a batch queue, the SLURM
job script). Every file is compared with the local runner's, dataset by dataset, bit for bit.
"""

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from types import SimpleNamespace

import pytest

pytest.importorskip("distributed")

from helpers import (  # noqa: E402
    ROOT,
    assert_same_results,
    fake_analyse,
    first_chunk_fails_analyse,
    slow_fake_analyse,
)
from helpers import SPEC as GRID  # noqa: E402

from rotorjax import ClusterError, make_cluster, parse_cluster  # noqa: E402
from rotorjax._io import PieceStore  # noqa: E402
from rotorjax._studies.atlas import open_atlas, run_atlas  # noqa: E402

SPEC = {
    "model": "coupled",
    "grid": {"r": 3.5, "he": 0.05, "hi": 0.0, "B0": [0.03, 0.045], "B1": [0.06, 0.179]},
    "integration": {"transient_cycles": 20, "record_cycles": 40},
    "analysis": {"lyapunov": "largest", "section_points_kept": 8, "max_period": 8},
}
CHUNK = 8  # GRID has 192 rotors: 24 chunks of 0.3 s (slow_fake_analyse)


def _env(pythonpath: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    env.update(PYTHONPATH=pythonpath, JAX_PLATFORMS="cpu", ROTORJAX_CACHE="0")
    return env


def _start(cmd, log, env, cwd):
    # cwd: not the checkout, whose rotorjax `python -m` would put first on sys.path
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=cwd)


@contextlib.contextmanager
def dask_processes(tmp_path, workers=2, pythonpath=None):
    """A ``dask scheduler`` and ``workers`` plain ``dask worker`` processes (no nanny: the
    process is the worker); every process is killed at the end, whatever happened."""
    from distributed import Client

    env = _env(f"{ROOT}{os.pathsep}{ROOT / 'tests'}")
    wenv = env if pythonpath is None else _env(pythonpath)
    procs = []
    log = open(tmp_path / "dask.log", "wb")  # closed in finally
    try:
        sfile = tmp_path / "scheduler.json"
        dask = [sys.executable, "-m", "dask"]
        procs.append(
            _start(
                [*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                 "--scheduler-file", str(sfile)],
                log, env, tmp_path,
            )
        )  # fmt: skip
        deadline = time.monotonic() + 60
        while not sfile.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(sfile.read_text())["address"]
        for i in range(workers):
            procs.append(
                _start(
                    [*dask, "worker", address, "--nthreads", "1", "--no-nanny",
                     "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{i}"],
                    log, wenv, tmp_path,
                )
            )  # fmt: skip
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(workers, timeout=60)
        yield SimpleNamespace(address=address, scheduler=procs[0], workers=procs[1:])
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)
        log.close()


def kill_when(out, pieces, proc):
    """A thread that SIGKILLs ``proc`` once ``out`` has ``pieces`` committed chunks; its
    ``.count`` records how many there were at the kill."""
    store = PieceStore(str(out))

    def watch():
        deadline = time.monotonic() + 120
        while store.count() < pieces and time.monotonic() < deadline:
            time.sleep(0.02)
        watcher.count = store.count()
        os.kill(proc.pid, signal.SIGKILL)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.count = None
    watcher.start()
    return watcher


@pytest.fixture(scope="module")
def local_file(tmp_path_factory):
    """The reference: GRID through the local runner (in this process)."""
    path = tmp_path_factory.mktemp("local") / "local.h5"
    run_atlas(GRID, str(path), chunk_size=CHUNK, quiet=True, analyse_fn=fake_analyse)
    return path


@pytest.mark.slow
def test_local_cluster_matches_local_run(tmp_path):
    """The real analysis on a LocalCluster whose workers have no JAX_ENABLE_X64."""
    here, there = tmp_path / "local.h5", tmp_path / "dask.h5"
    run_atlas(SPEC, str(here), chunk_size=2, quiet=True)
    report = run_atlas(SPEC, str(there), chunk_size=2, quiet=True, scheduler="local")
    assert report.complete and report.computed == 4 and report.num_chunks == 2
    assert_same_results(here, there)
    assert open_atlas(str(there)).attrs["complete"]


def test_bad_scheduler_address_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="scheduler tcp://127.0.0.1:1: cannot connect"):
        run_atlas(SPEC, str(tmp_path / "x.h5"), quiet=True, scheduler="tcp://127.0.0.1:1")


@pytest.mark.slow
def test_worker_killed_mid_run_gives_the_same_file(tmp_path, local_file):
    out = tmp_path / "a.h5"
    with dask_processes(tmp_path) as cluster:
        victim = cluster.workers[1]
        watcher = kill_when(out, 4, victim)
        report = run_atlas(
            GRID, str(out), chunk_size=CHUNK, quiet=True, scheduler=cluster.address,
            analyse_fn=slow_fake_analyse,
        )  # fmt: skip
        watcher.join(timeout=10)
        assert victim.wait(timeout=10) == -signal.SIGKILL
        assert watcher.count < 24  # killed mid-run
    assert report.complete and report.computed == 192
    assert_same_results(local_file, out)


@pytest.mark.slow
def test_failed_chunk_keeps_the_chunks_being_computed(tmp_path, local_file):
    """Chunk 0 fails at once while the other worker computes chunk 1: chunk 1 (and any
    other already under way) is committed, no new chunk starts, and resume finishes."""
    out = tmp_path / "a.h5"
    with dask_processes(tmp_path) as cluster:
        with pytest.raises(ClusterError, match=r"chunk 0 failed on the cluster.*this chunk fails"):
            run_atlas(
                GRID, str(out), chunk_size=CHUNK, quiet=True, scheduler=cluster.address,
                analyse_fn=first_chunk_fails_analyse,
            )  # fmt: skip
        store = PieceStore(str(out))
        kept = store.count()
        assert 1 <= kept <= 16, kept  # the chunks under way (a few), not all 23 others
        report = run_atlas(
            GRID, str(out), resume=True, quiet=True, scheduler=cluster.address,
            analyse_fn=slow_fake_analyse,
        )  # fmt: skip
    assert report.complete and report.computed == 192 - kept * CHUNK
    assert_same_results(local_file, out)


CLIENT = """
import sys
sys.path[:0] = [{root!r}, {tests!r}]
import jax
jax.config.update("jax_enable_x64", True)
from helpers import SPEC, slow_fake_analyse
from rotorjax import run_atlas
run_atlas(SPEC, {out!r}, chunk_size={chunk}, quiet=True, scheduler={address!r},
          analyse_fn=slow_fake_analyse)
"""


@pytest.mark.slow
def test_client_killed_then_resumed_on_the_cluster(tmp_path, local_file):
    out = tmp_path / "a.h5"
    with dask_processes(tmp_path) as cluster:
        code = CLIENT.format(
            root=str(ROOT), tests=str(ROOT / "tests"), out=str(out), chunk=CHUNK,
            address=cluster.address,
        )  # fmt: skip
        client = subprocess.Popen([sys.executable, "-c", code], env=_env(str(ROOT)), cwd=tmp_path)
        watcher = kill_when(out, 4, client)
        watcher.join(timeout=120)
        assert client.wait(timeout=10) == -signal.SIGKILL
        assert not out.exists() and 4 <= PieceStore(str(out)).count() < 24
        report = run_atlas(
            GRID, str(out), resume=True, quiet=True, scheduler=cluster.address,
            analyse_fn=slow_fake_analyse,
        )  # fmt: skip
    assert report.complete and 0 < report.computed < 192
    assert_same_results(local_file, out)


@pytest.mark.slow
def test_scheduler_gone_is_a_clear_error_and_the_file_resumes(tmp_path, local_file):
    out = tmp_path / "a.h5"
    with dask_processes(tmp_path, workers=1) as cluster:
        kill_when(out, 2, cluster.scheduler)
        t0 = time.monotonic()
        with pytest.raises(ClusterError, match=r"scheduler tcp://.*connection was lost.*resume"):
            run_atlas(
                GRID, str(out), chunk_size=CHUNK, quiet=True, scheduler=cluster.address,
                analyse_fn=slow_fake_analyse,
            )  # fmt: skip
        assert time.monotonic() - t0 < 60
    kept = PieceStore(str(out)).count()
    assert 2 <= kept < 24
    report = run_atlas(GRID, str(out), resume=True, quiet=True, analyse_fn=fake_analyse)
    assert report.complete and report.computed <= 192 - kept * CHUNK
    assert_same_results(local_file, out)


@pytest.mark.slow
def test_worker_without_rotorjax_is_a_one_line_error(tmp_path):
    broken = tmp_path / "broken" / "rotorjax"
    broken.mkdir(parents=True)
    (broken / "__init__.py").write_text("raise ImportError('broken install')\n")
    with dask_processes(tmp_path, workers=1, pythonpath=str(broken.parent)) as cluster:
        with pytest.raises(ClusterError) as err:
            run_atlas(GRID, str(tmp_path / "a.h5"), quiet=True, scheduler=cluster.address)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith("dask worker tcp://127.0.0.1:")
    assert "cannot run rotorjax (import rotorjax failed: ImportError: broken install)" in message


# -- the [cluster] table ------------------------------------------------------------------------

SLURM = {
    "kind": "slurm",
    "cores": 8,
    "processes": 2,
    "memory": "16GB",
    "walltime": "02:30:00",
    "queue": "compute",
    "account": "proj42",
    "jobs": 3,
    "prologue": ["module load python/3.12"],
    "job_directives": ["--gres=gpu:1"],
}


def test_slurm_job_script_has_the_resources_and_the_worker_command():
    pytest.importorskip("dask_jobqueue")
    cluster = make_cluster(parse_cluster({**SLURM, "jobs": 0}))  # no sbatch here: no jobs
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    for line in (
        "#SBATCH --cpus-per-task=8",
        "#SBATCH --mem=15G",  # 16 GB (10^9) in GiB, as dask-jobqueue writes it
        "#SBATCH -t 02:30:00",
        "#SBATCH -p compute",
        "#SBATCH -A proj42",
        "#SBATCH --gres=gpu:1",
        "module load python/3.12",
    ):
        assert line in script, (line, script)
    assert "-m distributed.cli.dask_worker tcp://" in script
    worker = next(line for line in script.splitlines() if "dask_worker" in line)
    for option in ("--nthreads 4", "--nworkers 2", "--memory-limit 7.45GiB"):
        assert option in worker, (option, worker)  # 8 cores, 16 GB over 2 processes
    assert "JAX_ENABLE_X64" not in script  # the task sets float64 itself


@pytest.mark.parametrize(
    "table, key",
    [
        ({**SLURM, "cores": 0}, "cluster.cores"),
        ({**SLURM, "core": 8}, "cluster.core"),
        ({**SLURM, "kind": "slurmm"}, "cluster.kind"),
        ({**SLURM, "memory": "lots"}, "cluster.memory"),
        ({k: v for k, v in SLURM.items() if k != "memory"}, "cluster.memory"),
        ({**SLURM, "walltime": "2h"}, "cluster.walltime"),
        ({**SLURM, "adaptive": {"maximum": 4}}, "cluster.jobs"),
        ({"kind": "local", "adaptive": {"minimum": 1}}, "cluster.adaptive.maximum"),
        ({**SLURM, "processes": 9}, "cluster.processes"),
        ({**SLURM, "prologue": "module load x"}, "cluster.prologue"),
    ],
)
def test_malformed_cluster_table_is_refused_naming_the_key(tmp_path, table, key):
    with pytest.raises(ValueError, match=rf"^{key}: "):
        parse_cluster(table)
    with pytest.raises(ValueError, match=rf"^{key}: "):  # the spec's own [cluster], before work
        run_atlas({**GRID, "cluster": table}, str(tmp_path / "x.h5"), quiet=True)
    assert not (tmp_path / "x.h5.parts").exists()


@pytest.mark.slow
def test_cluster_table_drives_a_local_cluster(tmp_path, local_file):
    """The code path of a batch queue (make_cluster, scale) on a LocalCluster: two "jobs" of
    one single-threaded worker; the spec's own [cluster] table is used when asked."""
    out = tmp_path / "a.h5"
    table = {"kind": "local", "cores": 1, "processes": 1, "jobs": 2, "memory": "2GB"}
    report = run_atlas(
        {**GRID, "cluster": table}, str(out), chunk_size=CHUNK, quiet=True,
        analyse_fn=slow_fake_analyse, cluster="spec",
    )  # fmt: skip
    assert report.complete and report.computed == 192
    assert_same_results(local_file, out)


def test_cluster_and_scheduler_together_are_refused(tmp_path):
    with pytest.raises(ValueError, match="scheduler local and a cluster table"):
        run_atlas(GRID, str(tmp_path / "x.h5"), scheduler="local", cluster={"kind": "local"})


def test_cli_cluster_file_with_a_bad_key_is_one_line_naming_it(tmp_path, capsys):
    from rotorjax._cli import main

    spec, table = tmp_path / "spec.toml", tmp_path / "cluster.toml"
    spec.write_text("[grid]\nr = 3.5\nB0 = [0.03]\nB1 = [0.06]\n")
    table.write_text('[cluster]\nkind = "slurm"\ncores = 8\nmemory = "16GB"\nwalltim = "1:00"\n')
    code = main(
        ["atlas", "run", str(spec), "--out", str(tmp_path / "a.h5"), "--cluster", str(table)]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err
    assert "cluster.walltim: unknown key" in err and str(table) in err
