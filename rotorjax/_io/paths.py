"""Paths checked before any work, and HDF5 files opened with a clear error.

The checks here are about the file system only (exists, is a directory, writable, is HDF5);
what a rotorjax file must contain (its format and version) is :mod:`rotorjax._io.opening`.
"""

from __future__ import annotations

import os
import stat

import h5py


def check_input_file(path, what: str = "file") -> str:
    """check_input_file(path, what="file") -> path

    Refuse, naming the path, anything but an existing readable regular file: a missing path
    (``FileNotFoundError``), a directory or an unreadable file (``ValueError``)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such {what}")
    if os.path.isdir(path):
        raise ValueError(f"{path}: is a directory, not a {what}")
    if not os.access(path, os.R_OK):
        raise ValueError(f"{path}: cannot read this {what} (permission denied)")
    return path


#: The files rotorjax keeps beside an output ``<out>`` while it writes it: the lock
#: (:mod:`.lock`), the pieces of a long job (:mod:`.pieces`) and the temporary file of a
#: write (:mod:`.atomic`). None of them is ever written through a link.
SIBLINGS = (".lock", ".parts", ".part")
#: The first bytes of the figure formats matplotlib writes, by file suffix.
FIGURE_MAGIC = {
    ".png": (b"\x89PNG\r\n\x1a\n",),
    ".pdf": (b"%PDF",),
    ".jpg": (b"\xff\xd8",),
    ".jpeg": (b"\xff\xd8",),
    ".eps": (b"%!PS",),
    ".ps": (b"%!PS",),
    ".svg": (b"<?xml", b"<svg"),
}
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


def same_path(a, b) -> bool:
    """Whether two paths name the same file: the same resolved path (symbolic links and
    relative parts followed), or, when both exist, the same file (a hard link)."""
    a, b = os.fspath(a), os.fspath(b)
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def file_kind(path) -> str | None:
    """What an existing file is, in words, for a refusal: ``"a rotorjax atlas file (format
    'rotorjax-atlas')"``, ``"an HDF5 file of another kind (format None)"``, ``"a PNG
    image"``, ``"not an HDF5 file"``; ``None`` when nothing is there.

    **Arguments:**

    - `path`: the path.

    **Returns:**

    The description, or ``None`` for a missing path.
    """
    path = os.fspath(path)
    if not os.path.lexists(path):
        return None
    if os.path.islink(path) and not os.path.exists(path):
        return "a dangling symbolic link"
    head = _head(path)
    if head.startswith(_HDF5_MAGIC):
        fmt = hdf5_format(path)
        if isinstance(fmt, str) and fmt.startswith("rotorjax-"):
            return f"a rotorjax {fmt[len('rotorjax-') :]} file (format {fmt!r})"
        return f"an HDF5 file of another kind, format {fmt!r}"
    for suffix, magics in FIGURE_MAGIC.items():
        if any(head.lstrip().startswith(m) for m in magics):
            return f"a {suffix[1:].upper()} image"
    return "not a rotorjax file: not HDF5"


def _head(path: str, size: int = 64) -> bytes:
    """The first bytes of a file (empty when it cannot be read)."""
    try:
        with open(path, "rb") as fh:
            return fh.read(size)
    except OSError:
        return b""


def hdf5_format(path) -> object:
    """The ``format`` root attribute of an HDF5 file (``None`` without one, or when the
    file cannot be opened)."""
    try:
        with h5py.File(os.fspath(path), "r", locking=False) as f:
            fmt = f.attrs.get("format")
    except (OSError, TypeError, ValueError):
        return None
    return fmt.decode() if isinstance(fmt, bytes) else fmt


def _check_siblings(path: str) -> None:
    """Refuse an output whose lock, pieces or temporary file (:data:`SIBLINGS`) is a
    symbolic link (rotorjax would write through it, outside the paths given), or a lock
    that is not a plain file of its own."""
    for suffix in SIBLINGS:
        side = path + suffix
        if os.path.islink(side):
            raise ValueError(
                f"{side}: is a symbolic link; rotorjax never writes through one beside an "
                "output: remove the link or choose another output file"
            )
    lock = path + ".lock"
    if os.path.lexists(lock):
        st = os.lstat(lock)
        if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1:
            raise ValueError(
                f"{lock}: is not a rotorjax lock file (a special file or a hard link to "
                "another file); remove it or choose another output file"
            )


def check_output(path, *, inputs=(), fmt: str | None = None, what: str = "", replace=None):
    """check_output(path, *, inputs=(), fmt=None, what="", replace=None) -> path

    Refuse an output path before any work, by the one discipline of every file rotorjax
    writes.

    **Arguments:**

    - `path`: the output file.
    - `inputs`: files it must not be (e.g. the spec it is made from, another output of the
      same command), compared resolved (:func:`same_path`).
    - `fmt`: the ``format`` attribute of the file to be written (``"rotorjax-atlas"``);
      an existing file at ``path`` that is not a rotorjax file of this format is never
      replaced, ``force`` or not.
    - `what`: that kind of file in words (``"atlas"``), for the messages.
    - `replace`: ``False``: an existing file of the kind is refused (the remedy,
      ``force=True``, is named); ``True``: it may be replaced; ``None``: the caller decides
      (a job that resumes).

    **Returns:**

    ``path``.

    **Raises:**

    ``ValueError`` naming the path and the reason: an empty path, a directory, a missing
    or unwritable parent directory, one of ``inputs``, a lock/pieces/temporary file
    beside it that is a symbolic link, an existing file of another kind;
    ``FileExistsError`` for an existing file of the kind with ``replace=False``.
    """
    path = os.fspath(path)
    if not path:
        raise ValueError("the output path is empty")
    if os.path.isdir(path):
        raise ValueError(f"{path}: is a directory; give a file name for the output")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise ValueError(f"{path}: the output directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{path}: the output directory {parent} is not writable")
    for other in inputs:
        if other is not None and same_path(path, other):
            raise ValueError(
                f"{path}: is the input {os.fspath(other)} itself; choose another output"
            )
    _check_siblings(path)
    if fmt is not None and _holds_something(path):
        _check_replace(path, fmt, what or fmt, replace)
    return path


def _holds_something(path: str) -> bool:
    """Whether a file is there that a write would destroy (an empty file holds nothing)."""
    try:
        return os.lstat(path).st_size > 0 or not os.path.isfile(path)
    except FileNotFoundError:
        return False


def _check_replace(path: str, fmt: str, what: str, replace) -> None:
    """An existing output: of another kind, never replaced; of its kind, only if ``replace``."""
    found = hdf5_format(path) if _head(path).startswith(_HDF5_MAGIC) else None
    if found != fmt:
        raise ValueError(
            f"{path} is not a rotorjax {what} ({file_kind(path)}); rotorjax does not replace "
            "it, with force=True or not: choose another output file"
        )
    if replace is False:
        raise FileExistsError(f"{path}: a rotorjax {what} exists; overwrite it with force=True")


def check_figure(path, *, inputs=(), replace: bool = False) -> str:
    """check_figure(path, *, inputs=(), replace=False) -> path

    Refuse a figure's path before any work (:func:`check_output`'s checks): an existing
    file that is not an image of the format the suffix names (an HDF5 result, a record,
    another format) is never replaced; an existing image only with ``replace``.

    **Arguments:**

    - `path`: the figure file (``.png``, ``.pdf``, ``.svg``, ...).
    - `inputs`: files it must not be (the command's data and other outputs).
    - `replace`: whether an existing image may be replaced (``force=True``).

    **Returns:**

    ``path``.

    **Raises:**

    ``ValueError`` as :func:`check_output`, and for an existing file of another kind;
    ``FileExistsError`` for an existing image without ``replace``.
    """
    path = check_output(path, inputs=inputs)
    if not _holds_something(path):
        return path
    suffix = os.path.splitext(path)[1].lower()
    magics = FIGURE_MAGIC.get(suffix)
    head = _head(path).lstrip()
    if head.startswith(_HDF5_MAGIC) or (magics and not any(head.startswith(m) for m in magics)):
        raise ValueError(
            f"{path} is not {f'a {suffix[1:].upper()} image' if magics else 'a figure'} "
            f"({file_kind(path)}); "
            "rotorjax does not replace it with a figure, with force=True or not: choose "
            "another figure file"
        )
    if not replace:
        raise FileExistsError(f"{path}: a figure exists; overwrite it with force=True")
    return path


def open_h5(path, mode: str = "r") -> h5py.File:
    """open_h5(path, mode="r") -> h5py.File

    Open an HDF5 file; a missing path is a ``FileNotFoundError``, a directory or a file that
    is not HDF5 a ``ValueError``, each naming the path. Read-only opens take no lock, so a
    file another process writes can be inspected."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file")
    if os.path.isdir(path):
        raise ValueError(f"{path}: is a directory, not an HDF5 file")
    try:
        if mode == "r":
            try:
                return h5py.File(path, mode, locking=False)
            except (TypeError, OSError):  # no locking option, or opened here with a lock
                pass
        return h5py.File(path, mode)
    except OSError as err:
        raise ValueError(f"{path}: not a readable HDF5 file ({err})") from None
