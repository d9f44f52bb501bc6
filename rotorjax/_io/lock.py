"""One writer per output file: an advisory ``flock`` on ``<out>.lock``.

The lock is held by an open file descriptor, so the kernel releases it when the process
ends, however it ends (``kill -9`` included): a stale lock file never blocks the next run.
The file records the holder's pid, host and start time, for the refusal message.
"""

from __future__ import annotations

import errno
import json
import os
import socket
import stat
import time

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None


_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
#: ``flock`` errors meaning another process holds the lock.
_HELD = {errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES}
#: ``flock`` errors meaning the file system has no locks (NFS without its lock service,
#: some FUSE and network file systems).
_NO_LOCKS = {errno.ENOLCK, errno.ENOSYS, errno.EOPNOTSUPP, errno.EINVAL}


class WriterBusy(RuntimeError):
    """Another process is writing the same output."""


class WriterLock:
    """WriterLock(path): ``with WriterLock(out): ...`` holds ``out + ".lock"`` exclusively.

    Acquiring fails at once (no waiting) with :class:`WriterBusy`, whose message names the
    file and the process holding it. Re-entrant within one object only. The lock file is
    never opened through a symbolic link, nor used when it is a hard link to another file;
    a file system without locks (``ENOLCK``) is a ``ValueError`` of its own, naming it.
    """

    def __init__(self, path: str):
        self.path = os.fspath(path)
        self.lock_path = self.path + ".lock"
        self.fd = None

    def _holder(self) -> str:
        try:
            fd = os.open(self.lock_path, os.O_RDONLY | _NOFOLLOW)
            with os.fdopen(fd, encoding="utf-8") as fh:
                info = json.loads(fh.read(4096) or "{}")
        except (OSError, ValueError):
            return "another process"
        if not isinstance(info, dict):
            return "another process"
        pid, host, since = info.get("pid"), info.get("host"), info.get("since")
        return f"pid {pid} on {host}, since {since}" if pid else "another process"

    def _open(self) -> int:
        """The lock file's descriptor: created if missing, never through a symbolic link
        (``O_NOFOLLOW``), and only a plain file with no other name (a hard link to another
        file would be truncated)."""
        try:
            fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT | _NOFOLLOW | _CLOEXEC, 0o644)
        except OSError as err:
            if err.errno == errno.ELOOP or os.path.islink(self.lock_path):
                raise ValueError(
                    f"{self.lock_path}: is a symbolic link; rotorjax never writes through "
                    "one: remove the link or choose another output file"
                ) from None
            raise ValueError(
                f"{self.lock_path}: cannot create the lock file of {self.path} "
                f"({err.strerror or err})"
            ) from None
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1:
            os.close(fd)
            raise ValueError(
                f"{self.lock_path}: is not a rotorjax lock file (a special file or a hard "
                "link to another file); remove it or choose another output file"
            )
        return fd

    def _lock(self, fd: int) -> None:
        """Take the lock on ``fd`` without waiting: :class:`WriterBusy` when another
        process holds it, a ``ValueError`` naming the file system when it has no locks."""
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            os.close(fd)
            if err.errno in _HELD:
                raise WriterBusy(
                    f"{self.path}: another rotorjax run is writing it ({self._holder()}); "
                    "wait for it to finish, or choose another output"
                ) from None
            where = os.path.dirname(os.path.abspath(self.lock_path))
            if err.errno in _NO_LOCKS:
                raise ValueError(
                    f"{self.lock_path}: the file system of {where} does not support file "
                    f"locks ({errno.errorcode.get(err.errno, err.errno)}), so rotorjax cannot "
                    "make sure one run at a time writes the output; write it on a local "
                    "disk (e.g. /tmp or a node's scratch) and copy it, or ask for locking "
                    "(an NFS lock service) on this one"
                ) from None
            raise ValueError(
                f"{self.lock_path}: cannot lock the output {self.path} ({err.strerror or err})"
            ) from None

    def acquire(self) -> WriterLock:
        if self.fd is not None or fcntl is None:
            return self
        while True:
            fd = self._open()
            self._lock(fd)
            # the holder before us may have removed the file after we opened it: then our
            # lock is on a dead inode and a newcomer could lock a new file; start again
            try:
                same = os.lstat(self.lock_path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        info = {"pid": os.getpid(), "host": socket.gethostname(), "since": time.strftime("%c")}
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps(info).encode())
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.remove(self.lock_path)  # under the lock: nobody else holds this inode
        except OSError:
            pass
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)
        self.fd = None

    def __enter__(self) -> WriterLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
