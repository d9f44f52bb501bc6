"""The file layer (rotorjax._io): whole-or-nothing writes, one writer per output, and atlases
that survive a kill at any system call (issue 15).

The fault injection uses strace's ``inject`` (``pwrite64`` and ``rename`` killed with SIGKILL
at a chosen call): the child writes an atlas with a cheap deterministic stand-in for the
analysis, so each try costs an interpreter start, not a compilation."""

import os
import pathlib
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest
from helpers import assert_same_results

from rotorjax._io import WriterBusy, WriterLock, atomic_h5
from rotorjax._studies.atlas import atlas_info, open_atlas, run_atlas

HERE = pathlib.Path(__file__).resolve().parent

# The writer killed in these tests: run_atlas with this file's ``spec`` and ``fake`` analysis
# (argv: mode, out, r, seconds to sleep per chunk).
CHILD = textwrap.dedent(
    f"""
    import sys
    sys.path[:0] = [{str(HERE)!r}, {str(HERE.parent)!r}]  # this folder, and tests/ (helpers)
    import jax
    jax.config.update("jax_enable_x64", True)
    from rotorjax._studies.atlas import run_atlas
    import test_io

    mode, out, r = sys.argv[1], sys.argv[2], float(sys.argv[3])
    test_io.DELAY = float(sys.argv[4]) if len(sys.argv) > 4 else 0.0
    run_atlas(test_io.spec(r), out, chunk_size=2, quiet=True, analyse_fn=test_io.fake,
              resume=mode == "resume", force=mode == "force")
    """
)
#: Seconds the fake analysis sleeps per chunk (set in the child, to make runs overlap).
DELAY = 0.0

ENV = {**os.environ, "JAX_PLATFORMS": "cpu"}


@pytest.fixture(scope="module")
def child(tmp_path_factory):
    path = tmp_path_factory.mktemp("child") / "child.py"
    path.write_text(CHILD)
    return str(path)


def spec(r=3.5):
    """The atlas every test here writes: 12 rotors, chunks of 2."""
    return {
        "model": "coupled",
        "grid": {"r": r, "he": 0.05, "hi": 0.0, "B0": [0.02, 0.03, 0.04],
                 "B1": [0.1, 0.2, 0.3, 0.4]},
        "integration": {"transient_cycles": 10, "record_cycles": 4},
        "analysis": {"lyapunov": "largest", "section_points_kept": 4},
    }  # fmt: skip


def fake(model, params, y0, *, transient_cycles, record_cycles, **kw):
    """A cheap deterministic stand-in for rotorjax.analyse."""
    from types import SimpleNamespace

    time.sleep(DELAY)
    B0, B1, he = (np.asarray(getattr(params, n)) for n in ("B0", "B1", "he"))
    n = B0.shape[0]
    k = np.arange(4)[None, :, None]
    sec = np.asarray(y0)[:, None, :] + (B0 + B1 + he)[:, None, None] * k
    return SimpleNamespace(
        motion=1 + (np.round(B1 * 50).astype(int) % 5), period=np.ones(n, int),
        margin=B1 - B0, lyapunov=(B1 - B0)[:, None], section=sec,
        final_state=sec[:, -1], status=np.zeros(n, int), num_steps=np.full(n, 100),
    )  # fmt: skip


def resume_here(out, r=3.5):
    return run_atlas(spec(r), str(out), chunk_size=2, quiet=True, analyse_fn=fake, resume=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "ref.h5"
    run_atlas(spec(), str(out), chunk_size=2, quiet=True, analyse_fn=fake)
    return out


# ---------------------------------------------------------------------------------------------


def test_atomic_h5_is_whole_or_nothing(tmp_path):
    path = tmp_path / "x.h5"
    with atomic_h5(str(path)) as f:
        f["a"] = np.arange(3)
    with pytest.raises(RuntimeError):
        with atomic_h5(str(path)) as f:
            f["a"] = np.arange(5)
            raise RuntimeError("killed half-way")
    with h5py.File(path) as f:
        assert f["a"][()].tolist() == [0, 1, 2]
    assert sorted(os.listdir(tmp_path)) == ["x.h5"]


def test_a_second_writer_is_refused_and_a_dead_ones_lock_does_not_block(tmp_path):
    out = str(tmp_path / "a.h5")
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys, time\nfrom rotorjax._io import WriterLock\n"
         "WriterLock(sys.argv[1]).acquire()\nprint('locked', flush=True)\ntime.sleep(120)", out],
        stdout=subprocess.PIPE, text=True, env=ENV,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(WriterBusy, match=rf"a\.h5: another rotorjax run .*pid {holder.pid}"):
            WriterLock(out).acquire()
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert os.path.exists(out + ".lock")  # left behind by the killed holder ...
    with WriterLock(out):  # ... and no obstacle
        pass
    assert not os.path.exists(out + ".lock")


def test_two_concurrent_runs_one_proceeds_the_other_is_refused(tmp_path, child, reference):
    out = tmp_path / "a.h5"
    run = subprocess.Popen(
        [sys.executable, child, "run", str(out), "3.5", "0.3"], env=ENV, stderr=subprocess.PIPE
    )
    try:
        deadline = time.time() + 120
        while not os.path.exists(f"{out}.lock") and time.time() < deadline:
            time.sleep(0.05)
        t0 = time.time()
        for kw in ({}, {"resume": True}, {"force": True}):
            with pytest.raises(WriterBusy, match=f"pid {run.pid}"):
                run_atlas(spec(), str(out), chunk_size=2, quiet=True, analyse_fn=fake, **kw)
        assert time.time() - t0 < 5  # refused at once, nothing computed
    finally:
        assert run.wait(timeout=300) == 0, run.stderr.read()
    assert atlas_info(str(out))["complete"]
    assert_same_results(reference, out)


def test_force_keeps_the_previous_atlas_until_the_new_one_is_complete(tmp_path, child):
    out = tmp_path / "a.h5"
    run_atlas(spec(3.5), str(out), chunk_size=2, quiet=True, analyse_fn=fake)
    run = subprocess.Popen([sys.executable, child, "force", str(out), "3.0", "0.5"], env=ENV)
    try:
        deadline = time.time() + 120
        while not os.path.exists(f"{out}.parts/piece-0000000.h5") and time.time() < deadline:
            time.sleep(0.05)
    finally:
        run.send_signal(signal.SIGKILL)
        run.wait()
    old = open_atlas(str(out))  # the previous atlas, whole and readable
    assert old.attrs["complete"] and float(old["r"].max()) == 3.5
    info = atlas_info(str(out))
    assert info["complete"] and info["new_run_chunks"] >= 1
    report = run_atlas(spec(3.0), str(out), chunk_size=2, quiet=True, analyse_fn=fake, resume=True)
    assert report.complete and float(open_atlas(str(out))["r"].max()) == 3.0
    assert not os.path.exists(f"{out}.parts")


# ---------------------------------------------------------------------------------------------
# Kills at exact system calls (strace inject)
# ---------------------------------------------------------------------------------------------

STRACE = shutil.which("strace")


def _strace_works() -> bool:
    if STRACE is None:
        return False
    r = subprocess.run([STRACE, "-qq", "-o", os.devnull, "true"], capture_output=True)
    return r.returncode == 0


needs_strace = pytest.mark.skipif(
    not _strace_works(),
    reason="strace is not installed or ptrace is not permitted here (.ci/run installs it)",
)
CALLS = "pwrite64,rename,renameat,renameat2"


def _count(child, mode, out, cwd):
    log = os.path.join(cwd, "count.txt")
    subprocess.run(
        [STRACE, "-f", "-qq", "-e", f"trace={CALLS}", "-o", log,
         sys.executable, child, mode, str(out), "3.5"],
        check=True, env=ENV, cwd=cwd,
    )  # fmt: skip
    with open(log) as fh:
        lines = [line for line in fh if "pwrite64(" in line or "rename" in line]
    return sum("pwrite64(" in x for x in lines), sum("rename" in x for x in lines)


def _killed(child, mode, out, call, when, cwd):
    r = subprocess.run(
        [STRACE, "-f", "-qq", "-o", os.devnull, "-e", f"trace={call}",
         "-e", f"inject={call}:signal=KILL:when={when}",
         sys.executable, child, mode, str(out), "3.5"],
        env=ENV, cwd=cwd, capture_output=True,
    )  # fmt: skip
    return r.returncode


def _check_after_kill(out, reference):
    """Whatever a kill left: readable (or nothing there yet), resumable to the reference."""
    if os.path.exists(out) or os.path.exists(f"{out}.parts/layout.h5"):
        info = atlas_info(str(out))
        assert info["num_rotors"] == 12
        if os.path.exists(out):  # a file under the final name is a finished file
            assert info["complete"]
    report = resume_here(out)
    assert report.complete
    assert_same_results(reference, out)
    assert not os.path.exists(f"{out}.parts")


def _spread(n):
    """The first write, two inside, and each of the last four (the final file's metadata)."""
    return sorted({1, n // 3, (2 * n) // 3, n - 3, n - 2, n - 1, n} - {0})


@pytest.mark.slow
@needs_strace
def test_a_kill_at_any_write_of_a_run_loses_no_committed_work(tmp_path, child, reference):
    writes, renames = _count(child, "run", tmp_path / "count.h5", str(tmp_path))
    assert writes > 20 and renames == 8  # the layout, 6 chunks, the final file
    cases = [("pwrite64", k) for k in _spread(writes)]
    cases += [("rename,renameat,renameat2", k) for k in (1, 7, 8)]  # layout, last piece, file
    for i, (call, when) in enumerate(cases):
        out = tmp_path / f"run{i}.h5"
        code = _killed(child, "run", out, call, when, str(tmp_path))
        assert code != 0, f"{call} #{when}: the run was not killed"
        _check_after_kill(out, reference)


@pytest.mark.slow
@needs_strace
def test_a_kill_at_any_write_of_a_resume_loses_no_committed_work(tmp_path, child, reference):
    # an interrupted run: killed at the write half-way through
    base = tmp_path / "base"
    base.mkdir()
    writes, _ = _count(child, "run", base / "count.h5", str(base))
    assert _killed(child, "run", base / "a.h5", "pwrite64", writes // 2, str(base)) != 0
    assert os.path.exists(base / "a.h5.parts" / "layout.h5")
    probe = tmp_path / "probe"
    shutil.copytree(base, probe)
    writes, _ = _count(child, "resume", probe / "a.h5", str(probe))
    for when in _spread(writes):
        work = tmp_path / f"resume{when}"
        shutil.copytree(base, work)
        code = _killed(child, "resume", work / "a.h5", "pwrite64", when, str(work))
        assert code != 0, f"pwrite64 #{when}: the resume was not killed"
        _check_after_kill(work / "a.h5", reference)


def test_pieces_left_by_a_half_finished_clean_up_are_never_counted(tmp_path):
    from rotorjax._io import PieceStore

    out = tmp_path / "a.h5"
    store = PieceStore(out)
    store.start(lambda f: f.attrs.__setitem__("format", "test"))
    for i in range(3):
        store.commit(i, {"x": np.full(2, i)})
    os.remove(store.layout_path)  # a discard killed after removing the layout
    assert len([n for n in os.listdir(store.dir) if n.startswith("piece-")]) == 3
    assert not store.started and store.count() == 0 and not store.done(3).any()  # no run's
    store.start(lambda f: f.attrs.__setitem__("format", "test"))  # a new run
    assert store.started and store.count() == 0 and not store.done(3).any()
    store.commit(1, {"x": np.full(2, 7)})
    assert store.done(3).tolist() == [False, True, False]
    assert store.load(1)["x"].tolist() == [7, 7]
    store.discard()
    assert not os.path.exists(store.dir)


def test_the_left_over_of_a_finished_run_is_told_from_a_new_run(tmp_path):
    """Killed after the final rename, before the clean-up: the file is complete, its pieces
    are its own (same run_id). A plain run calls it finished and removes them; a new run's
    pieces (another run_id) are not mistaken for them."""
    # recreate the state a kill during the clean-up leaves: the pieces of this very file
    run = tmp_path / "b.h5"
    run_atlas(spec(), str(run), chunk_size=2, quiet=True, analyse_fn=fake)
    from rotorjax._io import PieceStore

    store = PieceStore(run)
    with h5py.File(run, "r") as f:
        run_id = f.attrs["run_id"]
    store.start(lambda g: g.attrs.__setitem__("run_id", run_id))
    assert store.leftover() and atlas_info(str(run))["new_run_chunks"] is None
    with pytest.raises(FileExistsError, match="finished atlas exists"):
        run_atlas(spec(), str(run), chunk_size=2, quiet=True, analyse_fn=fake)
    assert not os.path.exists(f"{run}.parts")  # cleaned up under the lock
    store.start(lambda g: g.attrs.__setitem__("run_id", "another run"))
    assert not store.leftover() and atlas_info(str(run))["new_run_chunks"] == 0


# ---------------------------------------------------------------------------------------------
# One opener, one version policy (rotorjax._io.opening)
# ---------------------------------------------------------------------------------------------


def _tagged(path, **attrs):
    with h5py.File(path, "w") as f:
        for k, v in attrs.items():
            f.attrs[k] = v
    return str(path)


def test_one_version_policy_names_the_file_and_the_problem(tmp_path):
    from rotorjax._io import open_checked

    other = _tagged(tmp_path / "other.h5", format="rotorjax-run", format_version=1)
    with pytest.raises(ValueError, match=r"other.h5: not a rotorjax sweep file \(format "):
        open_checked(other, "rotorjax-sweep", what="sweep", readable=(1,))
    bare = _tagged(tmp_path / "bare.h5", format="rotorjax-sweep")
    with pytest.raises(ValueError, match="bare.h5: damaged sweep file .no format_version"):
        open_checked(bare, "rotorjax-sweep", what="sweep", readable=(1,))
    newer = _tagged(tmp_path / "newer.h5", format="rotorjax-atlas", format_version=3)
    with pytest.raises(ValueError, match=r"atlas format version 3, this rotorjax reads 1, 2 \("):
        open_checked(newer, "rotorjax-atlas", what="atlas", readable=(1, 2))
    old = _tagged(tmp_path / "old.h5", format="rotorjax-atlas", format_version=1)
    with pytest.raises(ValueError, match=r"old.h5: atlas format version 1, this rotorjax reads 2$"):
        open_checked(old, "rotorjax-atlas", what="atlas", readable=(2,))
    with open_checked(old, "rotorjax-atlas", what="atlas", readable=(1, 2)) as f:
        assert int(f.attrs["format_version"]) == 1


def test_open_checked_keeps_its_positional_form(tmp_path):
    """``open_checked(path, fmt, version, what)`` reads every version up to ``version``."""
    from rotorjax._io import open_checked

    path = _tagged(tmp_path / "b.h5", format="rotorjax-branch", format_version=1)
    with open_checked(path, "rotorjax-branch", 2, "branch") as f:
        assert f.attrs["format"] == "rotorjax-branch"
    newer = _tagged(tmp_path / "n.h5", format="rotorjax-branch", format_version=3)
    with pytest.raises(
        ValueError, match=r"version 3, this rotorjax reads 1, 2 \(written by a newer"
    ):
        open_checked(newer, "rotorjax-branch", 2, "branch")


def test_every_reader_uses_the_policy(tmp_path):
    """Runs, atlases, sweeps and basin maps refuse a newer file in the same words."""
    import rotorjax as rj

    readers = {
        "rotorjax-run": (rj.read_run, "run"),
        "rotorjax-atlas": (open_atlas, "atlas"),
        "rotorjax-sweep": (rj.open_sweep, "sweep"),
        "rotorjax-basins": (rj.read_basins, "basins"),
    }
    for fmt, (read, what) in readers.items():
        path = _tagged(tmp_path / f"{what}.h5", format=fmt, format_version=99)
        with pytest.raises(ValueError, match=f"{what}.h5: {what} format version 99, this rotorjax"):
            read(path)
