"""Opening rotorjax files: one format and version policy for every kind of file.

Every rotorjax HDF5 file (a run, an atlas, a sweep, a basin map, a branch) carries two root
attributes: ``format`` (its kind, e.g. ``"rotorjax-atlas"``) and ``format_version`` (an
integer, bumped when the layout changes). A reader states the versions it reads; one
function (:func:`check_format`) holds the policy and the wording of each refusal:

- a file of another kind: ``<path>: not a rotorjax <what> file (format ..., expected ...)``;
- no ``format_version``: ``<path>: damaged <what> file (no format_version attribute)``;
- a version not read: ``<path>: <what> format version <v>, this rotorjax reads <versions>``,
  with ``(written by a newer rotorjax)`` when it is newer than all of them.

:func:`open_checked` opens a path and applies it; with ``pieces`` it also opens a job still
being made (its :class:`~rotorjax._io.PieceStore` assembled in memory, :func:`open_result`).
"""

from __future__ import annotations

import os
from collections.abc import Callable

import h5py

from .paths import open_h5
from .pieces import PieceStore

#: ``assemble(f, store)``: writes a whole file of one kind from its layout and pieces.
Assemble = Callable[[h5py.File, PieceStore], None]


def check_format(path, f: h5py.File, fmt: str, what: str, readable) -> int:
    """Check an open file's kind and version against what a reader reads.

    **Arguments:**

    - `path`: the file's path, named in the errors.
    - `f`: the open file (on disk, or an unfinished job assembled in memory).
    - `fmt`: the ``format`` attribute it must have, e.g. ``"rotorjax-atlas"``.
    - `what`: the kind of file in words, e.g. ``"atlas"``.
    - `readable`: the ``format_version`` values this reader reads.

    **Returns:**

    The file's ``format_version``.

    **Raises:**

    ``ValueError`` naming the file: another kind of file, no version, or a version not in
    ``readable`` (the wordings are in the module docstring).
    """
    path = os.fspath(path)
    found = f.attrs.get("format")
    if found != fmt:
        raise ValueError(f"{path}: not a rotorjax {what} file (format {found!r}, expected {fmt!r})")
    if "format_version" not in f.attrs:
        raise ValueError(f"{path}: damaged {what} file (no format_version attribute)")
    version = int(f.attrs["format_version"])
    readable = tuple(int(v) for v in readable)
    if version not in readable:
        newer = " (written by a newer rotorjax)" if version > max(readable, default=0) else ""
        raise ValueError(
            f"{path}: {what} format version {version}, this rotorjax reads "
            f"{', '.join(map(str, readable))}{newer}"
        )
    return version


def open_result(path, assemblers: dict[str, Assemble]) -> h5py.File:
    """Open a file that a long job makes piece by piece, finished or not.

    **Arguments:**

    - `path`: the final file's path.
    - `assemblers`: the layout's ``format`` attribute -> the function that assembles a
      file of that kind (:meth:`rotorjax._io.PieceStore.partial`).

    **Returns:**

    The finished file ``path`` (read-only) if there is one; else, for a job still being
    made, the in-memory assembly of its pieces. The caller closes it.

    **Raises:**

    ``FileNotFoundError`` when there is neither; ``ValueError`` naming the path for a
    directory, a file that is not HDF5, or pieces of a kind not in ``assemblers``. A job
    that finishes while it is read (its pieces removed once the file is in place) gives
    the finished file, never an error.
    """
    path = os.fspath(path)
    store = PieceStore(path)
    for _ in range(_TRIES):
        if os.path.exists(path):
            return open_h5(path)
        if not store.started:
            continue  # the writer may have renamed the file into place since: look again
        try:
            return _assembled(store, assemblers)
        except (FileNotFoundError, ValueError):
            # the writer's final rename, then its clean-up of the pieces, ran while they
            # were read: the file is whole now (read it), unless the pieces are still
            # there (then the error is the pieces' own)
            if not os.path.exists(path) and store.started:
                raise
    raise FileNotFoundError(f"{path}: no such file")


#: How often :func:`open_result` looks again when the writer moves a file from its pieces
#: into place while it reads (each look finds the file, the pieces, or neither).
_TRIES = 3


def _assembled(store: PieceStore, assemblers: dict[str, Assemble]) -> h5py.File:
    """The in-memory assembly of a job's pieces, by the assembler of its kind."""
    with store.layout() as layout:
        fmt = layout.attrs.get("format")
    if fmt not in assemblers:
        raise ValueError(f"{store.dir}: pieces of an unknown kind of file ({fmt!r})")
    return store.partial(assemblers[fmt])


def open_checked(
    path,
    fmt: str,
    version: int | None = None,
    what: str = "rotorjax",
    *,
    readable=None,
    pieces: dict[str, Assemble] | None = None,
) -> h5py.File:
    """Open a rotorjax HDF5 file for reading, its kind and version checked.

    **Arguments:**

    - `path`: the file.
    - `fmt`: the ``format`` attribute it must have.
    - `version`: the newest version this reader reads; every version from 1 up to it is
      read (used when ``readable`` is not given).
    - `what`: the kind of file in words (``"run"``, ``"branch"``, ...), named in errors.
    - `readable`: the versions read, when they are not simply ``1 .. version``.
    - `pieces`: for a file made piece by piece, ``{fmt: assemble}`` so that a job still
      being made is read from its pieces (:func:`open_result`).

    **Returns:**

    The open ``h5py.File`` (use it in a ``with`` block); its version is
    ``int(f.attrs["format_version"])``.

    **Raises:**

    ``FileNotFoundError`` for a missing path; ``ValueError`` naming the file for one that
    is not HDF5, of another kind, or of a version not read (:func:`check_format`).
    """
    if readable is None:
        if version is None:
            raise TypeError("open_checked needs the newest version read, or readable")
        readable = tuple(range(1, int(version) + 1))
    f = open_h5(path) if pieces is None else open_result(path, pieces)
    try:
        check_format(path, f, fmt, what, readable)
    except BaseException:
        f.close()
        raise
    return f
