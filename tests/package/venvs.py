"""Virtual environments for the packaging tests: fresh, outside the checkout, yet able to
import the dependencies of the environment the tests run in.

``python -m venv --system-site-packages`` is not enough for that: it makes the new
environment see the *base* interpreter's site-packages, so when the tests themselves run in
a virtual environment (where ``pip install -e ".[test]"`` put jax, h5py, ...) the new one
lacks them. :func:`isolated_venv` makes a plain environment instead and lists, in a ``.pth``
file of its site-packages, the directories the running interpreter imports from
(``sys.path``), the checkout excluded. A ``.pth`` line is a plain directory appended after
the environment's own site-packages: what is installed into the new environment (the wheel
under test) comes first, and the ``.pth`` files of those directories (an editable install's
path hook) are not run.

Standard library only: the regression test runs this module from a throwaway environment
that has nothing else.
"""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

#: The repository checkout: nothing under it is made importable in a new environment.
ROOT = pathlib.Path(__file__).resolve().parents[2]
#: The file, in the new environment's site-packages, listing the outer directories.
PTH_NAME = "_outer_environment.pth"


def clean_env() -> dict:
    """The process environment without anything pointing at the checkout."""
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "PYTHONHOME"}}
    env["MPLBACKEND"] = "Agg"
    return env


def dependency_paths(path=None, root=ROOT) -> list[str]:
    """The directories of ``path`` (default ``sys.path``) that exist, outside ``root``, in
    order and without repeats: where the running interpreter finds its dependencies."""
    out: list[str] = []
    root = pathlib.Path(root).resolve()
    for entry in sys.path if path is None else path:
        if not entry or not os.path.isdir(entry):
            continue  # '' (the current directory), zip files that are absent, path hooks
        resolved = pathlib.Path(entry).resolve()
        if resolved == root or resolved.is_relative_to(root):
            continue
        if str(resolved) not in out:
            out.append(str(resolved))
    return out


def isolated_venv(where, *, pip: bool = True, paths=None) -> pathlib.Path:
    """Make a virtual environment at ``where`` that imports what this interpreter imports
    (:func:`dependency_paths`), except the checkout; returns its ``python``.

    ``pip``: install pip into it (``ensurepip``, a few seconds), to install a wheel with.
    ``paths``: the directories to list instead of :func:`dependency_paths`.
    """
    where = pathlib.Path(where)
    args = [sys.executable, "-m", "venv", *([] if pip else ["--without-pip"]), str(where)]
    subprocess.run(args, check=True, env=clean_env(), capture_output=True, text=True)
    python = where / "bin" / "python"
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True, env=clean_env(), capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    lines = dependency_paths() if paths is None else [str(p) for p in paths]
    (pathlib.Path(purelib) / PTH_NAME).write_text("".join(f"{p}\n" for p in lines))
    return python


if __name__ == "__main__":  # python venvs.py DIR: the regression test's entry
    print(isolated_venv(sys.argv[1], pip=False))
