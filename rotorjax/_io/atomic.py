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


def _claim(tmp: str) -> None:
    """Create the temporary file afresh, never through a symbolic link: whatever is at
    ``tmp`` (a stale temporary file, a link someone left there) is removed, not followed,
    and the new file is made with ``O_EXCL | O_NOFOLLOW``."""
    if os.path.isdir(tmp) and not os.path.islink(tmp):
        raise ValueError(
            f"{tmp}: is a directory; remove it (rotorjax writes its temporary file there)"
        )
    with contextlib.suppress(FileNotFoundError):
        os.remove(tmp)
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
    os.close(os.open(tmp, flags, 0o644))


@contextlib.contextmanager
def atomic_h5(path: str):
    """atomic_h5(path) -> context manager yielding an ``h5py.File`` open for writing

    The file is written as ``path + ".part"``; when the block ends without an exception it
    is closed, ``fsync``-ed and renamed to ``path`` (``os.replace``: atomic on POSIX), and the
    directory is ``fsync``-ed. An exception removes the temporary file and leaves ``path`` as
    it was. A process killed at any moment leaves ``path`` either absent, as it was, or
    complete; at worst a stale ``.part`` file, which the next write replaces (removed, never
    followed if it is a symbolic link).
    """
    path = os.fspath(path)
    tmp = path + PART
    _claim(tmp)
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
