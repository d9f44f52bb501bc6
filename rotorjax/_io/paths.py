"""Paths checked before any work, and HDF5 files opened with a clear error.

The checks here are about the file system only (exists, is a directory, writable, is HDF5);
what a rotorjax file must contain (its format and version) is :mod:`rotorjax._io.opening`.
"""

from __future__ import annotations

import os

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


def check_output(path, *, inputs=()) -> str:
    """check_output(path, *, inputs=()) -> path

    Refuse an output path before any work: a directory, a missing or unwritable parent
    directory, or the same file as one of ``inputs`` (e.g. the spec it is made from). Each
    refusal is a ``ValueError`` naming the path and the reason."""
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
        other = os.fspath(other)
        if os.path.exists(path) and os.path.exists(other) and os.path.samefile(path, other):
            raise ValueError(f"{path}: is the input {other} itself; choose another output")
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
