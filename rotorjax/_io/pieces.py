"""Long jobs committed piece by piece, assembled into the final file by one atomic rename.

Why this design (issue 15). An HDF5 file modified in place is not crash safe: the library
rewrites its metadata (object headers, heaps, the superblock) at flush and close, and a
process killed during those last writes leaves a file HDF5 cannot open ("addr overflow"),
losing every chunk already in it. No HDF5 call makes an in-place update atomic (SWMR keeps
readers consistent while the writer lives, not after it dies). So nothing committed is ever
modified in place:

- ``<out>.parts/layout.h5``: what the job is (spec, grid, coordinates, the result fields),
  written once, atomically (:func:`~rotorjax._io.atomic_h5`);
- ``<out>.parts/piece-<i>.h5``: the results of piece ``i`` (an atlas chunk, a sweep step),
  each written atomically. A piece file present is a piece done;
- at the end the final file ``<out>`` is assembled from the layout and the pieces into
  ``<out>.part``, fsync-ed and renamed over ``<out>``; only then is ``<out>.parts`` removed.

A kill at any system call leaves committed pieces whole: before the final rename ``<out>``
is absent or still the previous file (so ``--force`` replaces an old atlas only once the new
one is complete), after it ``<out>`` is complete, and a ``.parts`` directory left over from a
kill during the clean-up holds nothing the final file lacks. Readers (``open_atlas``,
``atlas info``) see an unfinished job through :meth:`PieceStore.partial`, an in-memory file
with the final layout; a resume continues from the pieces present.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
from collections.abc import Callable

import h5py
import numpy as np

from .atomic import PART, atomic_h5, fsync_dir
from .paths import open_h5

SUFFIX = ".parts"
LAYOUT = "layout.h5"
_PIECE = re.compile(r"^piece-(\d{7})\.h5$")


class PieceStore:
    """PieceStore(path): the pieces of the file ``path`` while it is being made."""

    def __init__(self, path):
        self.path = os.fspath(path)
        self.dir = self.path + SUFFIX
        self.layout_path = os.path.join(self.dir, LAYOUT)

    # -- state ------------------------------------------------------------------------------
    @property
    def started(self) -> bool:
        """A layout was committed: an unfinished job (or the left-over of a finished one)."""
        return not os.path.islink(self.dir) and os.path.isfile(self.layout_path)

    def _check_dir(self) -> None:
        """Refuse to write pieces through a symbolic link (outside the paths given)."""
        if os.path.islink(self.dir):
            raise ValueError(
                f"{self.dir}: is a symbolic link; rotorjax writes the pieces only in a "
                "directory of its own: remove the link or choose another output file"
            )
        if os.path.lexists(self.dir) and not os.path.isdir(self.dir):
            raise ValueError(
                f"{self.dir}: is a file, not the directory of the pieces of {self.path}; "
                "remove it or choose another output file"
            )

    def piece_path(self, index: int) -> str:
        return os.path.join(self.dir, f"piece-{int(index):07d}.h5")

    def count(self) -> int:
        """How many pieces are committed (0 without a layout: pieces a half-finished clean-up
        left behind belong to no run)."""
        if not self.started:
            return 0
        return sum(1 for name in os.listdir(self.dir) if _PIECE.match(name))

    def done(self, count: int) -> np.ndarray:
        """``(count,)`` bool: which pieces are committed (none without a layout)."""
        out = np.zeros(count, bool)
        if self.started:
            for name in os.listdir(self.dir):
                m = _PIECE.match(name)
                if m and int(m.group(1)) < count:
                    out[int(m.group(1))] = True
        return out

    def leftover(self) -> bool:
        """The pieces are what the finished file was assembled from (a kill during the
        clean-up after the final rename), not a new run: their layout's ``run_id`` attribute
        is the file's."""
        if not (self.started and os.path.exists(self.path)):
            return False
        try:
            with self.layout() as layout, open_h5(self.path) as f:
                rid = layout.attrs.get("run_id")
                return rid is not None and rid == f.attrs.get("run_id")
        except (OSError, ValueError):
            return False

    # -- writing ----------------------------------------------------------------------------
    def start(self, write_layout: Callable[[h5py.File], None]) -> None:
        """Create the directory and commit the layout (``write_layout(f)`` fills it).

        Whatever the directory held before belongs to no run (a run is started only once
        its layout is committed; a clean-up killed half-way can leave pieces behind): it is
        cleared first, so stale pieces are never counted as this run's. A symbolic link in
        its place is refused (``ValueError``), never followed."""
        self._check_dir()
        if os.path.isdir(self.dir):
            shutil.rmtree(self.dir)
        os.mkdir(self.dir)
        fsync_dir(os.path.dirname(os.path.abspath(self.dir)) or ".")
        with atomic_h5(self.layout_path) as f:
            write_layout(f)

    def commit(self, index: int, arrays: dict, attrs: dict | None = None) -> None:
        """Commit piece ``index``: one dataset per entry of ``arrays``, atomically."""
        self._check_dir()
        with atomic_h5(self.piece_path(index)) as f:
            for k, v in (attrs or {}).items():
                f.attrs[k] = v
            for name, arr in arrays.items():
                f.create_dataset(name, data=np.asarray(arr))

    def finish(self, assemble: Callable[[h5py.File, PieceStore], None]) -> None:
        """Assemble the final file (``assemble(f, store)`` writes it), rename it into place,
        then remove the pieces."""
        with atomic_h5(self.path) as f:
            assemble(f, self)
        self.discard()

    def discard(self) -> None:
        """Remove the pieces (and any stale temporary files among them). The layout goes
        first: a removal killed half-way never leaves something that looks like a run. A
        symbolic link in place of the directory is left alone: nothing is removed through it."""
        if os.path.islink(self.dir):
            return
        with contextlib.suppress(OSError):
            os.remove(self.layout_path)
        if os.path.isdir(self.dir):
            fsync_dir(self.dir)
        shutil.rmtree(self.dir, ignore_errors=True)
        with contextlib.suppress(OSError):
            os.remove(self.path + PART)

    # -- reading ----------------------------------------------------------------------------
    @contextlib.contextmanager
    def layout(self):
        """The layout file, read-only."""
        with open_h5(self.layout_path) as f:
            yield f

    def load(self, index: int) -> dict[str, np.ndarray]:
        """The arrays of one committed piece."""
        with open_h5(self.piece_path(index)) as f:
            return {name: np.asarray(f[name][()]) for name in f}

    def partial(self, assemble: Callable[[h5py.File, PieceStore], None]) -> h5py.File:
        """The file as it would be assembled now (from the pieces present), in memory: what
        readers of an unfinished job open. The caller closes it."""
        name = f"rotorjax-partial-{id(self)}-{os.getpid()}.h5"
        f = h5py.File(name, "w", driver="core", backing_store=False)
        try:
            assemble(f, self)
        except BaseException:
            f.close()
            raise
        return f


def copy_layout(layout: h5py.File, f: h5py.File) -> None:
    """Copy every attribute and object of a layout file into ``f``."""
    for k, v in layout.attrs.items():
        f.attrs[k] = v
    for name in layout:
        layout.copy(name, f)


def check_done(path, f: h5py.File, what: str) -> None:
    """Refuse a file made from pieces whose bookkeeping disagrees with itself: its ``done``
    dataset (one flag per piece) and its ``complete`` attribute.

    **Arguments:**

    - `path`: the file, named in the error.
    - `f`: the open file (on disk, or assembled in memory).
    - `what`: its kind in words (``"atlas"``).

    **Raises:**

    ``ValueError`` naming the file and the dataset: ``done`` holding values other than 0
    and 1, or ``complete`` true with pieces marked not done (or false with none missing).
    """
    done = np.asarray(f["done"][()])
    if done.size and not np.isin(done, (0, 1)).all():
        raise ValueError(f"{path}: damaged {what} (dataset done holds values other than 0 and 1)")
    complete = bool(f.attrs.get("complete", False))
    if complete != bool(done.all()):
        missing = int(done.size - np.count_nonzero(done))
        raise ValueError(
            f"{path}: damaged {what}: dataset done marks {missing} of {done.size} pieces not "
            f"computed, but its attribute complete is {complete}"
        )
