"""One file written whole or not at all: write under a temporary name, fsync, rename."""

from __future__ import annotations

import contextlib
import os

import h5py

#: The suffix of a file being written (never read as a result).
PART = ".part"


def fsync_dir(path: str) -> None:
    """``fsync`` the directory holding ``path`` (or ``path`` itself if it is a directory), so
    that a rename or a new entry in it survives a power loss, not only a killed process."""
    d = path if os.path.isdir(path) else (os.path.dirname(os.path.abspath(path)) or ".")
    try:
        fd = os.open(d, os.O_RDONLY)
    except OSError:  # a platform without directory descriptors
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _fsync_file(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_h5(path: str):
    """atomic_h5(path) -> context manager yielding an ``h5py.File`` open for writing

    The file is written as ``path + ".part"``; when the block ends without an exception it
    is closed, ``fsync``-ed and renamed to ``path`` (``os.replace``: atomic on POSIX), and the
    directory is ``fsync``-ed. An exception removes the temporary file and leaves ``path`` as
    it was. A process killed at any moment leaves ``path`` either absent, as it was, or
    complete; at worst a stale ``.part`` file, which the next write replaces.
    """
    path = os.fspath(path)
    tmp = path + PART
    if os.path.exists(tmp):
        os.remove(tmp)
    f = h5py.File(tmp, "w")
    try:
        yield f
    except BaseException:
        f.close()
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise
    f.close()
    _fsync_file(tmp)
    os.replace(tmp, path)
    fsync_dir(path)
