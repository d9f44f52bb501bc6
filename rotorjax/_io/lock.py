"""One writer per output file: an advisory ``flock`` on ``<out>.lock``.

The lock is held by an open file descriptor, so the kernel releases it when the process
ends, however it ends (``kill -9`` included): a stale lock file never blocks the next run.
The file records the holder's pid, host and start time, for the refusal message.
"""

from __future__ import annotations

import json
import os
import socket
import time

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None


class WriterBusy(RuntimeError):
    """Another process is writing the same output."""


class WriterLock:
    """WriterLock(path): ``with WriterLock(out): ...`` holds ``out + ".lock"`` exclusively.

    Acquiring fails at once (no waiting) with :class:`WriterBusy`, whose message names the
    file and the process holding it. Re-entrant within one object only.
    """

    def __init__(self, path: str):
        self.path = os.fspath(path)
        self.lock_path = self.path + ".lock"
        self.fd = None

    def _holder(self) -> str:
        try:
            with open(self.lock_path, encoding="utf-8") as fh:
                info = json.loads(fh.read() or "{}")
        except (OSError, ValueError):
            return "another process"
        pid, host, since = info.get("pid"), info.get("host"), info.get("since")
        return f"pid {pid} on {host}, since {since}" if pid else "another process"

    def acquire(self) -> WriterLock:
        if self.fd is not None or fcntl is None:
            return self
        while True:
            fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                raise WriterBusy(
                    f"{self.path}: another rotorjax run is writing it ({self._holder()}); "
                    "wait for it to finish, or choose another output"
                ) from None
            # the holder before us may have removed the file after we opened it: then our
            # lock is on a dead inode and a newcomer could lock a new file; start again
            try:
                same = os.stat(self.lock_path).st_ino == os.fstat(fd).st_ino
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
