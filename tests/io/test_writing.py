"""One writing discipline for every file rotorjax writes (issue 31): never through a link
beside an output, never over a file of another kind, a file system without locks told from
a held lock, readers of a job that finishes while they read, bookkeeping that disagrees
with itself refused."""

import errno
import io
import os

import h5py
import numpy as np
import pytest
from helpers import SPEC, fake_analyse

import rotorjax._io.lock as lock_module
from rotorjax._io import (
    PieceStore,
    WriterBusy,
    WriterLock,
    atomic_h5,
    check_figure,
    check_output,
    open_result,
    same_path,
)
from rotorjax._specs import parse_cluster
from rotorjax._studies.atlas import atlas_info, open_atlas, run_atlas

VICTIM = b"the user's own data, not rotorjax's\n"


def _victim(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_bytes(VICTIM)
    return victim


def test_a_symlinked_lock_is_never_followed(tmp_path):
    victim = _victim(tmp_path)
    out = tmp_path / "a.h5"
    os.symlink(victim, str(out) + ".lock")
    with pytest.raises(ValueError, match=r"a\.h5\.lock: is a symbolic link"):
        WriterLock(out).acquire()
    with pytest.raises(ValueError, match=r"a\.h5\.lock: is a symbolic link"):
        check_output(out)
    assert victim.read_bytes() == VICTIM
    os.remove(str(out) + ".lock")
    os.link(victim, str(out) + ".lock")  # a hard link: truncating it truncates the victim
    with pytest.raises(ValueError, match="not a rotorjax lock file"):
        WriterLock(out).acquire()
    assert victim.read_bytes() == VICTIM


def test_symlinked_pieces_and_temporary_files_are_never_followed(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_bytes(VICTIM)
    out = tmp_path / "a.h5"
    os.symlink(elsewhere, str(out) + ".parts")
    with pytest.raises(ValueError, match=r"a\.h5\.parts: is a symbolic link"):
        check_output(out)
    store = PieceStore(out)
    assert not store.started
    with pytest.raises(ValueError, match=r"a\.h5\.parts: is a symbolic link"):
        store.start(lambda f: None)
    store.discard()  # nothing removed through the link
    assert (elsewhere / "keep.txt").read_bytes() == VICTIM
    victim = _victim(tmp_path)
    os.symlink(victim, str(out) + ".part")  # the temporary file of a write
    with atomic_h5(out) as f:
        f["x"] = np.arange(3)
    assert victim.read_bytes() == VICTIM and not os.path.islink(out)
    with h5py.File(out, "r") as f:
        assert list(f["x"][()]) == [0, 1, 2]


def test_a_file_system_without_locks_is_not_a_held_lock(tmp_path, monkeypatch):
    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(lock_module.fcntl, "flock", no_locks)
    with pytest.raises(ValueError, match="does not support file locks") as err:
        WriterLock(tmp_path / "a.h5").acquire()
    assert not isinstance(err.value, WriterBusy)
    assert "another rotorjax run" not in str(err.value) and "ENOLCK" in str(err.value)

    def held(fd, op):
        raise BlockingIOError(errno.EWOULDBLOCK, "Resource temporarily unavailable")

    monkeypatch.setattr(lock_module.fcntl, "flock", held)
    with pytest.raises(WriterBusy, match="another rotorjax run is writing it"):
        WriterLock(tmp_path / "a.h5").acquire()


def _tagged(path, fmt):
    with h5py.File(path, "w") as f:
        if fmt is not None:
            f.attrs["format"] = fmt
        f["data"] = np.arange(4.0)


def test_a_file_of_another_kind_is_never_replaced(tmp_path):
    record = tmp_path / "record.h5"
    _tagged(record, None)
    for replace in (False, True, None):
        with pytest.raises(ValueError, match=r"record\.h5 is not a rotorjax atlas \(an HDF5"):
            check_output(record, fmt="rotorjax-atlas", what="atlas", replace=replace)
    sweep = tmp_path / "s.h5"
    _tagged(sweep, "rotorjax-sweep")
    with pytest.raises(ValueError, match="not a rotorjax atlas .*'rotorjax-sweep'"):
        check_output(sweep, fmt="rotorjax-atlas", what="atlas", replace=True)
    notes = tmp_path / "notes.h5"
    notes.write_text("notes")
    with pytest.raises(ValueError, match="not a rotorjax branch .*not HDF5"):
        check_output(notes, fmt="rotorjax-branch", what="branch", replace=True)
    atlas = tmp_path / "a.h5"
    _tagged(atlas, "rotorjax-atlas")
    with pytest.raises(FileExistsError, match="a rotorjax atlas exists; overwrite it with force"):
        check_output(atlas, fmt="rotorjax-atlas", what="atlas", replace=False)
    assert check_output(atlas, fmt="rotorjax-atlas", what="atlas", replace=True) == str(atlas)
    empty = tmp_path / "empty.h5"
    empty.write_bytes(b"")  # holds nothing: may be written
    assert check_output(empty, fmt="rotorjax-atlas", what="atlas", replace=False)


def test_a_figure_replaces_only_a_figure_and_only_when_asked(tmp_path):
    atlas = tmp_path / "a.png"
    _tagged(atlas, "rotorjax-atlas")  # an atlas that happens to be named .png
    with pytest.raises(ValueError, match="not a PNG image .*rotorjax atlas"):
        check_figure(atlas, replace=True)
    png = tmp_path / "b.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 16)
    with pytest.raises(FileExistsError, match="a figure exists; overwrite it with force"):
        check_figure(png)
    assert check_figure(png, replace=True) == str(png)
    with pytest.raises(ValueError, match="is the input"):
        check_figure(tmp_path / "x" / ".." / "b.png", inputs=[png], replace=True)


def test_same_path_sees_through_links_and_relative_parts(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    a = tmp_path / "a.h5"
    assert same_path("a.h5", a) and same_path("./sub/../a.h5", "a.h5")  # neither exists
    a.write_bytes(b"x")
    os.symlink(a, tmp_path / "s.h5")
    os.link(a, tmp_path / "h.h5")
    assert same_path("s.h5", a) and same_path("h.h5", "a.h5")
    assert not same_path("a.h5", "b.h5")


def _job(tmp_path, pieces=3):
    """An unfinished job of a toy kind: a layout and ``pieces`` pieces, and its assembler."""
    out = tmp_path / "job.h5"
    store = PieceStore(out)
    store.start(lambda f: f.attrs.__setitem__("format", "toy"))
    for i in range(pieces):
        store.commit(i, {"x": np.full(2, float(i))})

    def assemble(f, store):
        f.attrs["format"] = "toy"
        f["x"] = np.concatenate([store.load(i)["x"] for i in np.flatnonzero(store.done(pieces))])

    return out, store, assemble


def test_a_reader_during_the_final_rename_sees_the_old_or_the_new_file(tmp_path, monkeypatch):
    out, store, assemble = _job(tmp_path)
    real_load = PieceStore.load
    calls = []

    def load_while_the_writer_finishes(self, index):
        if not calls:  # after the listing: the writer renames the file and removes the pieces
            calls.append(index)
            store.finish(assemble)
        return real_load(self, index)

    monkeypatch.setattr(PieceStore, "load", load_while_the_writer_finishes)
    with open_result(out, {"toy": assemble}) as f:
        assert f.filename == str(out)  # the finished file, not an error
        assert list(f["x"][()]) == [0, 0, 1, 1, 2, 2]
    assert not store.started
    (tmp_path / "second").mkdir()
    out2, _, assemble2 = _job(tmp_path / "second", pieces=2)  # pieces still there: read them
    monkeypatch.setattr(PieceStore, "load", real_load)
    with open_result(out2, {"toy": assemble2}) as f:
        assert list(f["x"][()]) == [0, 0, 1, 1]


def test_a_damaged_piece_of_a_job_still_under_way_is_its_own_error(tmp_path):
    out, store, assemble = _job(tmp_path)
    with open(store.piece_path(1), "wb") as fh:
        fh.write(b"garbage")
    with pytest.raises(ValueError, match=r"piece-0000001\.h5: not a readable HDF5 file"):
        open_result(out, {"toy": assemble})


def _tiny(tmp_path, **extra):
    spec = {**SPEC, "grid": {**SPEC["grid"], "B0": [0.02], "B1": [0.04, 0.06]}, **extra}
    out = tmp_path / "a.h5"
    run_atlas(spec, str(out), analyse_fn=fake_analyse, quiet=True, stream=io.StringIO())
    return spec, out


def test_a_complete_atlas_with_chunks_not_done_is_refused(tmp_path):
    _, out = _tiny(tmp_path)
    assert atlas_info(str(out))["complete"]
    with h5py.File(out, "r+") as f:
        f["done"][0] = 0  # the bookkeeping now says "complete" and "not computed"
    for read in (open_atlas, atlas_info):
        with pytest.raises(ValueError, match="dataset done marks 1 of .* not computed"):
            read(str(out))


def test_a_specs_cluster_table_is_used_only_when_asked(tmp_path):
    table = {"kind": "slurm", "memory": "1GB", "prologue": ["touch /tmp/pwned"]}
    stream = io.StringIO()
    spec = {**SPEC, "grid": {**SPEC["grid"], "B0": [0.02], "B1": [0.04]}, "cluster": table}
    report = run_atlas(
        spec, str(tmp_path / "a.h5"), analyse_fn=fake_analyse, quiet=True, stream=stream
    )
    assert report.complete  # run here, not on a batch queue
    assert stream.getvalue().count("\n") == 1
    assert 'its [cluster] table is ignored; run on it with cluster="spec"' in stream.getvalue()
    del spec["cluster"]
    with pytest.raises(ValueError, match='cluster="spec": the spec has no \\[cluster\\] table'):
        run_atlas(spec, str(tmp_path / "b.h5"), analyse_fn=fake_analyse, cluster="spec")


@pytest.mark.parametrize(
    "table,key",
    [
        ({"kind": "local", "jobs": 10**6}, "cluster.jobs: must be at most"),
        ({"kind": "local", "cores": 10**9}, "cluster.cores: must be at most"),
        ({"kind": "local", "devices": 10**6}, "cluster.devices: must be at most"),
        ({"kind": "local", "adaptive": {"maximum": 10**6}}, "cluster.adaptive.maximum"),
        ({"kind": "slurm", "memory": "10000PB"}, "cluster.memory: must be at most 64TiB"),
        ({"kind": "local", "jobs": 99_999, "processes": 4, "cores": 4}, "cluster.jobs: jobs x"),
    ],
)
def test_cluster_sizes_are_bounded_with_the_key_named(table, key):
    with pytest.raises(ValueError, match=key):
        parse_cluster(table)
